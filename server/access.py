"""Who may control the rig: the control token, the Origin check and JSON-only actions.

Reads (every GET, the rig-floor display, the live feed, the 3-D view) are open. Control
(every other method under /api/: POST /api/actions/..., starting a plan; the Viser panel's
buttons) is guarded:

- a **token** is required whenever the service listens beyond loopback or a token is configured
  (`--token`, or the environment variable DRILLTWIN_TOKEN); listening beyond loopback without
  one, a random token is generated and printed at start-up. REST clients send it as
  `Authorization: Bearer <token>` (or `X-Drilltwin-Token: <token>`); the Viser panel asks for it
  once per browser tab.
- **Origin**: a browser request whose `Origin` is not the service's own (or one given with
  `--allow-origin`) is refused, so another web page the operator opens cannot press buttons.
- **JSON only**: a POST's body must be `application/json` (a plain HTML form cannot send it
  cross-origin without the browser asking first), even when the action takes no fields.

Refusals: 401 (no or wrong token), 403 (foreign origin), 415 (not JSON), each with a message.
A request that no endpoint takes (an unknown path, a method the path does not take) is left to
the app's 404 or 405: it cannot change anything.
"""

from __future__ import annotations

import hmac
import ipaddress
import os
import secrets
from dataclasses import dataclass, field
from urllib.parse import urlsplit

from server.http_errors import allowed_methods

TOKEN_ENV = "DRILLTWIN_TOKEN"
TOKEN_HEADER = "x-drilltwin-token"
API_PREFIX = "/api/"
READ_METHODS = frozenset({"GET", "HEAD", "OPTIONS"})
MIN_TOKEN_CHARS = 8


def is_loopback(host: str) -> bool:
    """True when `host` (as given to --host) only accepts connections from this machine."""
    h = host.strip().strip("[]").lower()
    if h == "localhost":
        return True
    try:
        return ipaddress.ip_address(h).is_loopback
    except ValueError:
        return False  # a name that may resolve anywhere: treat as beyond loopback


@dataclass(frozen=True)
class AccessPolicy:
    """The control rules of one service: the token (None: not required) and allowed origins."""

    token: str | None = None
    generated: bool = False  # the token was generated at start-up (print it)
    allowed_origins: frozenset[str] = field(default_factory=frozenset)

    @property
    def token_required(self) -> bool:
        return self.token is not None

    def token_ok(self, given: str | None) -> bool:
        """Constant-time check of a presented token (always True when none is required)."""
        if self.token is None:
            return True
        if not given:
            return False
        return hmac.compare_digest(given.encode(), self.token.encode())


def make_policy(
    host: str,
    token: str | None = None,
    allowed_origins: list[str] | tuple[str, ...] = (),
    env: dict[str, str] | None = None,
) -> AccessPolicy:
    """The policy for a service listening on `host`: an explicit token, else DRILLTWIN_TOKEN,
    else a generated one when `host` is beyond loopback, else none.

    Raises ValueError for a token that is too short to be one."""
    env = os.environ if env is None else env
    given = token if token is not None else env.get(TOKEN_ENV) or None
    origins = frozenset(normalise_origin(o) for o in allowed_origins)
    if given is not None:
        given = given.strip()
        if len(given) < MIN_TOKEN_CHARS:
            raise ValueError(f"--token: a token needs at least {MIN_TOKEN_CHARS} characters")
        return AccessPolicy(given, False, origins)
    if not is_loopback(host):
        return AccessPolicy(secrets.token_urlsafe(24), True, origins)
    return AccessPolicy(None, False, origins)


def normalise_origin(origin: str) -> str:
    """`scheme://host[:port]`, lower case, default ports dropped (as browsers send Origin)."""
    u = urlsplit(origin.strip())
    if not u.scheme or not u.hostname:
        raise ValueError(f"--allow-origin: '{origin}' is not an origin like http://host:port")
    port = u.port
    default = {"http": 80, "https": 443}.get(u.scheme.lower())
    host = u.hostname.lower()
    if ":" in host:
        host = f"[{host}]"
    return f"{u.scheme.lower()}://{host}" + ("" if port in (None, default) else f":{port}")


def same_origin(origin: str, host_header: str | None, scheme: str) -> bool:
    """Does the browser's Origin name the host the request was sent to?"""
    if not host_header:
        return False
    try:
        return normalise_origin(origin) == normalise_origin(f"{scheme}://{host_header}")
    except ValueError:
        return False


def presented_token(headers: dict[str, str]) -> str | None:
    """The token a request presents: `Authorization: Bearer …` or `X-Drilltwin-Token`."""
    auth = headers.get("authorization", "")
    scheme, _, value = auth.partition(" ")
    if scheme.lower() == "bearer" and value.strip():
        return value.strip()
    return headers.get(TOKEN_HEADER) or None


def foreign_origin(policy: AccessPolicy, headers: dict[str, str], scheme: str) -> str | None:
    """The other web origin a browser request comes from ("another site" when the browser
    does not name it), or None when it comes from the origin it is sent to, from one given with
    --allow-origin, or from no browser page. `headers` are lower-case names → values; a request
    without `Origin` is not foreign unless the browser says it is cross-site."""
    origin = headers.get("origin")
    if origin is not None and origin != "null":
        ok = same_origin(origin, headers.get("host"), scheme)
        try:
            ok = ok or normalise_origin(origin) in policy.allowed_origins
        except ValueError:
            ok = False
        if not ok:
            return origin
    elif origin == "null" or headers.get("sec-fetch-site") == "cross-site":
        return "another site"
    return None


def refusal(policy: AccessPolicy, method: str, path: str, headers: dict[str, str], scheme: str):
    """Why an action request is refused, as (HTTP status, message), or None when allowed.

    `headers` are lower-case names → values. Every request that can change something (any
    method but GET, HEAD and OPTIONS) under /api/ is guarded: the rig-floor actions and any
    other control endpoint (such as starting a plan), present or to come."""
    if method in READ_METHODS or not path.startswith(API_PREFIX):
        return None
    foreign = foreign_origin(policy, headers, scheme)
    if foreign:
        return 403, f"origin: actions from {foreign} are not allowed (see --allow-origin)"
    ctype = headers.get("content-type", "").split(";")[0].strip().lower()
    # a POST is what an HTML form (or any "simple" cross-site request) can send; other methods
    # need the browser's preflight, so the body rule is for POSTs
    if method == "POST" and ctype != "application/json":
        return 415, (
            "content-type: actions take a JSON body (Content-Type: application/json; "
            "{} for actions without fields)"
        )
    if not policy.token_ok(presented_token(headers)):
        what = "a wrong" if presented_token(headers) else "no"
        return 401, (
            f"token: {what} control token; send 'Authorization: Bearer <token>' (the token is "
            "printed when the service starts, or set with --token / DRILLTWIN_TOKEN)"
        )
    return None


class ActionGuard:
    """ASGI middleware applying `refusal` to every request before the app sees it."""

    def __init__(self, app, policy: AccessPolicy):
        self.app = app
        self.policy = policy

    async def __call__(self, scope, receive, send) -> None:
        if scope["type"] == "http" and _routed(scope):
            headers = {
                k.decode("latin-1").lower(): v.decode("latin-1") for k, v in scope["headers"]
            }
            got = refusal(
                self.policy, scope["method"], scope["path"], headers, scope.get("scheme", "http")
            )
            if got is not None:
                await send_json_error(send, got[0], got[1], bearer=got[0] == 401)
                return
        await self.app(scope, receive, send)


def _routed(scope) -> bool:
    """Does an endpoint take this method at this path? A request none takes changes nothing:
    the app answers it (404, or 405 with `Allow`) rather than the guard."""
    return scope["method"] in allowed_methods(scope["app"], scope["path"])


async def send_json_error(send, status: int, message: str, bearer: bool = False) -> None:
    """Answer a plain ASGI request with `{"detail": message}` and `status`."""
    import json

    body = json.dumps({"ok": False, "detail": message}).encode()
    headers = [(b"content-type", b"application/json"), (b"content-length", str(len(body)).encode())]
    if bearer:
        headers.append((b"www-authenticate", b'Bearer realm="drilltwin"'))
    await send({"type": "http.response.start", "status": status, "headers": headers})
    await send({"type": "http.response.body", "body": body})
