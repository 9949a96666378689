"""`server/openapi_doc.py`: the OpenAPI document names every refusal the request rules give,
each as an ErrorReply, and the control token's security scheme exactly when one is required."""

from __future__ import annotations

import pytest

from server.access import AccessPolicy
from server.app import Settings, create_app
from server.openapi_doc import ERROR_REF, SECURITY_SCHEME, complete
from tests.server.conftest import s3_noisy

CHANGING = ("post", "put", "patch", "delete")


def _doc(access: AccessPolicy) -> dict:
    return create_app(Settings(scenario=s3_noisy(), viser_port=None, access=access)).openapi()


@pytest.fixture(scope="module")
def docs() -> dict[str, dict]:
    return {"open": _doc(AccessPolicy()), "token": _doc(AccessPolicy("a-token-for-docs"))}


def _operations(doc: dict):
    for path, ops in doc["paths"].items():
        for method, op in ops.items():
            yield path, method, op


@pytest.mark.parametrize("which", ["open", "token"])
def test_every_refusal_is_documented_as_an_error_reply(docs, which):
    doc = docs[which]
    assert "HTTPValidationError" not in doc["components"]["schemas"]
    seen_body = 0
    for path, method, op in _operations(doc):
        codes = set(op["responses"])
        for code, resp in op["responses"].items():
            if code.startswith("4"):
                assert resp["content"] == {"application/json": {"schema": ERROR_REF}}, (path, code)
        if "requestBody" in op:
            seen_body += 1
            assert {"400", "413", "422"} <= codes, (path, method, codes)
        if op.get("parameters"):
            assert "422" in codes, (path, method)
        if method in CHANGING:
            assert "403" in codes, (path, method)
            assert ("401" in codes) == (which == "token"), (path, method)
            assert (op.get("security") == [{SECURITY_SCHEME: []}]) == (which == "token")
        else:
            assert "401" not in codes and "403" not in codes and "security" not in op
        if method == "post":
            assert "415" in codes, path
    assert seen_body >= 12  # the actions and the plan request
    assert ("securitySchemes" in doc["components"]) == (which == "token")


def test_endpoint_answers_are_kept(docs):
    paths = docs["open"]["paths"]
    assert "404" in paths["/api/actions/scenario"]["post"]["responses"]  # no such bundled one
    assert "409" in paths["/api/actions/resume"]["post"]["responses"]
    assert "404" in paths["/api/plans/{jid}"]["delete"]["responses"]
    assert "202" in paths["/api/plans"]["post"]["responses"]
    assert "text/csv" in paths["/api/deliverables/survey.csv"]["get"]["responses"]["200"]["content"]


def test_a_document_without_the_error_shape_is_refused():
    with pytest.raises(ValueError, match="ErrorReply"):
        complete({"paths": {}, "components": {"schemas": {}}, "info": {}}, AccessPolicy())
