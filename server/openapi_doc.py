"""The OpenAPI document of the live service names every answer the service can give.

An endpoint documents its own answers (`documented(409, 503, ok=...)`); `complete` adds, by
rule, the refusals that come from the service's request rules rather than from an endpoint:

- a request body: 400 (malformed JSON), 413 (larger than server.limits.MAX_BODY_BYTES),
  422 (a field is invalid); a POST also 415 (the body is not JSON, see server.access);
- a changing request under /api/ (any method but GET, HEAD and OPTIONS): 403 (another origin)
  and, when this service requires a control token, 401 and the `controlToken` security scheme;
- every 4xx answer is an ErrorReply (`{"ok": false, "detail": ...}`), FastAPI's own 422 shape
  included, since the service answers every refusal in that one shape.

Answers outside any operation — 404 for a path with no endpoint, 405 with `Allow` for a method
the path does not take, OPTIONS (204 with `Allow`), HEAD (as GET, no body) — are described in
the document's description (server/http_errors.py gives them).
"""

from __future__ import annotations

from fastapi import FastAPI

from server.access import API_PREFIX, READ_METHODS, AccessPolicy
from server.limits import MAX_BODY_BYTES
from server.schema import ErrorReply

ERROR_REF = {"$ref": "#/components/schemas/ErrorReply"}
SECURITY_SCHEME = "controlToken"

WHY = {
    400: "malformed JSON",
    401: "no or wrong control token (send 'Authorization: Bearer <token>')",
    403: "the request comes from another origin",
    404: "no such resource (named in `detail`)",
    409: "not allowed now (the reason)",
    413: f"the body is larger than {MAX_BODY_BYTES:,} bytes",
    415: "the body is not application/json",
    422: "a field is invalid (named in `detail`; each in `errors`)",
    503: "the session is not running or did not answer in time",
}

HTTP_LEVEL = (
    '\n\nEvery refusal is an ErrorReply (`{"ok": false, "detail": ...}`). A path with no '
    "endpoint answers 404; a method a path does not take answers 405 with `Allow`; OPTIONS "
    "answers 204 with `Allow`; HEAD answers as GET does, without the body."
)


def documented(*codes: int, ok: dict | None = None) -> dict:
    """OpenAPI `responses` for an endpoint: its 200 and each refusal it can answer with."""
    out: dict = {200: ok} if ok else {}
    out.update({c: {"model": ErrorReply, "description": WHY[c]} for c in codes})
    return out


def _refusal(code: int) -> dict:
    return {"description": WHY[code], "content": {"application/json": {"schema": ERROR_REF}}}


def _rule_codes(path: str, method: str, op: dict, policy: AccessPolicy) -> list[int]:
    """The refusals the service's request rules give this operation."""
    codes: list[int] = []
    if "requestBody" in op:
        codes += [400, 413, 422]
    if op.get("parameters"):
        codes.append(422)
    changing = method.upper() not in READ_METHODS and path.startswith(API_PREFIX)
    if changing:
        codes.append(403)
        if policy.token_required:
            codes.append(401)
    if changing and method.upper() == "POST":
        codes.append(415)
    return codes


def complete(doc: dict, policy: AccessPolicy) -> dict:
    """`doc` (FastAPI's OpenAPI document) with the rule refusals added to every operation,
    every 4xx an ErrorReply, and the control token's security scheme when one is required."""
    if "ErrorReply" not in doc.get("components", {}).get("schemas", {}):
        raise ValueError("the OpenAPI document lacks the ErrorReply schema")
    for path, ops in doc["paths"].items():
        for method, op in ops.items():
            responses = op.setdefault("responses", {})
            for code in _rule_codes(path, method, op, policy):
                responses.setdefault(str(code), _refusal(code))
            for code, resp in responses.items():
                if code.startswith("4"):
                    resp["content"] = {"application/json": {"schema": ERROR_REF}}
                    if int(code) in WHY:
                        resp["description"] = WHY[int(code)]
            if "401" in responses and policy.token_required:
                op["security"] = [{SECURITY_SCHEME: []}]
    schemas = doc["components"]["schemas"]
    for unused in ("HTTPValidationError", "ValidationError"):
        schemas.pop(unused, None)
    if policy.token_required:
        doc["components"]["securitySchemes"] = {
            SECURITY_SCHEME: {
                "type": "http",
                "scheme": "bearer",
                "description": "the control token (printed at start-up, or --token / "
                "DRILLTWIN_TOKEN); X-Drilltwin-Token: <token> works too",
            }
        }
    doc["info"]["description"] = doc["info"].get("description", "") + HTTP_LEVEL
    return doc


def install(app: FastAPI, policy: AccessPolicy) -> None:
    """Serve `complete(...)` of the app's document at /openapi.json (built once)."""
    build = app.openapi
    built: list[dict] = []

    def openapi() -> dict:
        if not built:
            built.append(complete(build(), policy))
        return built[0]

    app.openapi = openapi  # type: ignore[method-assign]
