"""The 3-D view's public port: the Origin check on its websocket, in front of Viser.

Viser's websocket server takes no origin rule (its `websockets.serve` call passes neither
`origins` nor a request hook we could give it), so any web page the operator opens could open
the scene's websocket and press the panel's buttons. The gate listens on the 3-D view's port
instead; Viser listens on loopback only, on a port of its own, and the gate relays to it:

- a websocket handshake from a browser page of another origin (its `Origin` header, the same
  rule as REST actions, server.access.foreign_origin) is refused with 403 before the upgrade
  (RFC 6455 §10.2); one from the view's own page, an origin given with --allow-origin, or a
  client that is not a browser page (no `Origin`) is relayed to Viser, message for message,
  until either side closes (the close code and reason pass through);
- plain HTTP (the Viser client's files) is fetched from Viser and answered as Viser answers.

Viser's own port is one that browsers refuse to open (a "bad port" of the Fetch standard,
`inner_port()`), so a web page cannot go round the gate to Viser even on this machine; when
every such port is taken (many services on one machine) it falls back to any free port, with a
warning.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import socket
import threading

import httpx
import websockets
from websockets.asyncio.client import connect
from websockets.asyncio.server import ServerConnection, serve
from websockets.datastructures import Headers
from websockets.http11 import Request, Response

from server.access import AccessPolicy, foreign_origin

log = logging.getLogger("drilltwin.scene_gate")
MAX_MESSAGE_BYTES = 50 * 1024 * 1024  # as Viser's own server (large scene messages)
PORT_TRIES = 100  # the next free port when the asked one is busy (as Viser does)
# Unprivileged ports on the Fetch standard's "bad port" list: no browser connects to them
# (https://fetch.spec.whatwg.org/#port-blocking), so Viser's own websocket is out of web pages' reach.
BROWSER_BLOCKED_PORTS = (1719, 1720, 1723, 2049, 3659, 4045, 4190, 5060, 5061, 6000, 6566)
BROWSER_BLOCKED_PORTS += (6665, 6666, 6667, 6668, 6669, 6679, 6697, 10080)
PASSED_HEADERS = ("content-type", "content-encoding", "cache-control", "etag", "last-modified")


def inner_port() -> int:
    """A free loopback port for Viser that browsers will not open (0: none is free, any port)."""
    for port in BROWSER_BLOCKED_PORTS:
        with socket.socket() as probe:
            try:
                probe.bind(("127.0.0.1", port))
            except OSError:
                continue
        return port
    return 0


class SceneGate:
    """Listen on (host, port) and relay the 3-D view to Viser at 127.0.0.1:`viser_port`."""

    def __init__(self, host: str, port: int, viser_port: int, policy: AccessPolicy):
        self.host = host
        self.asked_port = port
        self.upstream = f"127.0.0.1:{viser_port}"
        self.policy = policy
        self.port: int | None = None  # bound, once started
        self._loop: asyncio.AbstractEventLoop | None = None
        self._stop: asyncio.Event | None = None
        self._thread: threading.Thread | None = None
        self._ready = threading.Event()
        self._error: BaseException | None = None
        self._http: httpx.AsyncClient | None = None

    # ------------------------------------------------------------------ life
    def start(self, timeout_s: float = 15.0) -> int:
        """Start listening (in a thread of its own); returns the bound port."""
        self._thread = threading.Thread(target=self._run, name="scene-gate", daemon=True)
        self._thread.start()
        if not self._ready.wait(timeout_s):
            raise RuntimeError("the 3-D view's port did not open in time")
        if self._error is not None:
            raise RuntimeError(f"the 3-D view's port did not open: {self._error}")
        assert self.port is not None
        return self.port

    def stop(self, timeout_s: float = 5.0) -> None:
        if self._loop is not None and self._stop is not None:
            self._loop.call_soon_threadsafe(self._stop.set)
        if self._thread is not None:
            self._thread.join(timeout_s)

    def _run(self) -> None:
        try:
            asyncio.run(self._serve())
        except BaseException as exc:  # reported to start(); the thread ends
            self._error = exc
            self._ready.set()

    async def _serve(self) -> None:
        self._loop = asyncio.get_running_loop()
        self._stop = asyncio.Event()
        port = self.asked_port
        for _ in range(PORT_TRIES):
            try:
                server = await serve(
                    self._relay,
                    self.host,
                    port,
                    process_request=self._gate,
                    select_subprotocol=lambda _conn, offered: next(iter(offered), None),
                    max_size=MAX_MESSAGE_BYTES,
                    compression=None,
                )
                break
            except OSError:
                if port == 0:
                    raise
                port += 1
        else:
            raise OSError(f"no free port from {self.asked_port}")
        async with server, httpx.AsyncClient(base_url=f"http://{self.upstream}") as http:
            self._http = http
            self.port = server.sockets[0].getsockname()[1]
            self._ready.set()
            await self._stop.wait()

    # ------------------------------------------------------------------ requests
    async def _gate(self, connection: ServerConnection, request: Request) -> Response | None:
        """Refuse a foreign origin's websocket (403); answer plain HTTP from Viser."""
        headers = {k.lower(): v for k, v in request.headers.raw_items()}
        if headers.get("upgrade", "").lower() == "websocket":
            foreign = foreign_origin(self.policy, headers, "http")
            if foreign is None:
                return None  # the handshake goes on, then _relay
            return connection.respond(
                403, f"origin: the 3-D view from {foreign} is not allowed (see --allow-origin)\n"
            )
        return await self._from_viser(request, headers)

    async def _from_viser(self, request: Request, headers: dict[str, str]) -> Response:
        want = {k: v for k, v in headers.items() if k in ("accept", "accept-encoding")}
        assert self._http is not None
        try:
            async with self._http.stream("GET", request.path, headers=want) as got:
                body = b"".join([chunk async for chunk in got.aiter_raw()])
        except httpx.HTTPError as exc:
            return Response(502, "Bad Gateway", Headers(), f"3-D view: {exc}\n".encode())
        passed = Headers([(k, v) for k, v in got.headers.items() if k.lower() in PASSED_HEADERS])
        passed["Content-Length"] = str(len(body))
        return Response(got.status_code, got.reason_phrase, passed, body)

    async def _relay(self, client: ServerConnection) -> None:
        """Pipe messages between the browser and Viser until either side closes."""
        offered = [client.subprotocol] if client.subprotocol else None
        try:
            upstream = await connect(
                f"ws://{self.upstream}/",
                subprotocols=offered,
                max_size=MAX_MESSAGE_BYTES,
                compression=None,
                open_timeout=10,
            )
        except (OSError, websockets.exceptions.WebSocketException) as exc:
            log.warning("3-D view: Viser did not take the connection (%s)", exc)
            await client.close(1011, "the 3-D view is not available")
            return
        async with upstream:
            pumps = [
                asyncio.create_task(_pump(client, upstream)),
                asyncio.create_task(_pump(upstream, client)),
            ]
            await asyncio.wait(pumps, return_when=asyncio.FIRST_COMPLETED)
            for task in pumps:
                task.cancel()
            await asyncio.gather(*pumps, return_exceptions=True)
            for side, other in ((client, upstream), (upstream, client)):
                if side.close_code is not None:  # the side that closed: its code to the other
                    await other.close(_sendable(side.close_code), side.close_reason or "")
            await client.close()


def _sendable(code: int) -> int:
    """A close code that may be sent (1005, 1006 and 1015 only describe a closed connection)."""
    return (
        code if code in (1000, 1001, 1002, 1003) or 1007 <= code <= 1014 or code >= 3000 else 1000
    )


async def _pump(source, sink) -> None:
    with contextlib.suppress(websockets.exceptions.ConnectionClosed):
        async for message in source:
            await sink.send(message)
