"""HTTP-level answers of the live service that no endpoint gives: unknown paths, methods an
endpoint does not take, OPTIONS, HEAD — refusals as JSON `{"ok": false, "detail": ...}`, the
shape every refusal has (see server.schema.ErrorReply), with `Allow` on 405 and OPTIONS; HEAD
answers as GET does, without the body.
"""

from __future__ import annotations

import contextlib

from fastapi import FastAPI, Request
from fastapi.responses import JSONResponse, Response
from starlette.exceptions import HTTPException as StarletteHTTPException
from starlette.routing import Match, Route

API_PREFIX = "/api"


def allowed_methods(app: FastAPI, path: str) -> set[str]:
    """The methods the app's endpoints take at `path` (with HEAD for GET, and OPTIONS);
    empty when no endpoint has that path."""
    scope = {"type": "http", "path": path, "method": "GET", "root_path": ""}
    methods: set[str] = set()
    for route in app.router.routes:
        if isinstance(route, Route) and route.matches(scope)[0] in (Match.FULL, Match.PARTIAL):
            methods |= set(route.methods or ())
    if not path.startswith(API_PREFIX) and not methods:
        methods = {"GET", "HEAD"}  # the rig-floor page's static files
    if "GET" in methods:
        methods.add("HEAD")  # answered by HeadAsGet
    return methods | {"OPTIONS"} if methods else methods


def _allow(methods: set[str]) -> str:
    return ", ".join(sorted(methods))


async def http_error(request: Request, exc: StarletteHTTPException) -> JSONResponse:
    """404 and 405 (and any other HTTP error) as JSON; 405 with the methods the path takes."""
    app: FastAPI = request.app
    path = request.url.path
    methods = allowed_methods(app, path)
    if path.startswith(API_PREFIX) and not methods:
        return JSONResponse({"ok": False, "detail": f"no endpoint {path} (see /docs)"}, 404)
    if exc.status_code == 405 or (methods and request.method not in methods):
        return JSONResponse(
            {"ok": False, "detail": f"{request.method} is not allowed on {path}"},
            405,
            headers={"Allow": _allow(methods)},
        )
    return JSONResponse(
        {"ok": False, "detail": str(exc.detail)}, exc.status_code, headers=exc.headers
    )


class OptionsAnswer:
    """ASGI middleware: OPTIONS answers 204 with `Allow` (404 for a path with no endpoint)."""

    def __init__(self, app):
        self.app = app

    async def __call__(self, scope, receive, send) -> None:
        if scope["type"] != "http" or scope["method"] != "OPTIONS":
            await self.app(scope, receive, send)
            return
        methods = allowed_methods(scope["app"], scope["path"])  # Starlette sets scope["app"]
        if methods:
            response = Response(status_code=204, headers={"Allow": _allow(methods)})
        else:
            response = JSONResponse(
                {"ok": False, "detail": f"no endpoint {scope['path']} (see /docs)"}, 404
            )
        await response(scope, receive, send)


class _HeadDone(Exception):
    """Raised into the endpoint when it sends more body after HEAD's answer went out."""


class HeadAsGet:
    """ASGI middleware: HEAD on an endpoint that takes GET answers as GET does — the same status
    and headers (Content-Length included), no body. A streaming endpoint (the live feed) is
    stopped after its first chunk, so a HEAD never holds a stream open."""

    def __init__(self, app):
        self.app = app

    async def __call__(self, scope, receive, send) -> None:
        if scope["type"] != "http" or scope["method"] != "HEAD":
            await self.app(scope, receive, send)
            return
        path = scope["path"]
        if not path.startswith(API_PREFIX) or "GET" not in allowed_methods(scope["app"], path):
            await self.app(scope, receive, send)  # static files answer HEAD themselves
            return
        done = False

        async def head_send(message) -> None:
            nonlocal done
            if done:
                raise _HeadDone
            if message["type"] == "http.response.body":
                done = True
                message = {"type": "http.response.body", "body": b"", "more_body": False}
            await send(message)

        # a copy of the scope: the server keeps its own, still HEAD (it writes no body then)
        with contextlib.suppress(_HeadDone):
            await self.app(dict(scope, method="GET"), receive, head_send)
