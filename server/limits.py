"""Request limits of the live service: how large a request body may be.

Scenario documents are small (the bundled ones are under 3 kB; a scenario's text fields are
bounded in sim_core.config), so a body above MAX_BODY_BYTES is refused with 413 before it is
read into memory — whether it says its length (Content-Length) or streams it in chunks.
"""

from __future__ import annotations

from server.access import send_json_error
from sim_core.config import MAX_SCENARIO_FILE_BYTES

MAX_BODY_BYTES = MAX_SCENARIO_FILE_BYTES  # a scenario as YAML text, at most as large as a file
# The longest scenario YAML text a body takes (characters): even with every character escaped
# in JSON (a surrogate pair, "\\ud83d\\ude00": 12 bytes) such a body stays under MAX_BODY_BYTES,
# so a longer text is refused as that field (422), never as a too-large body (413). A bundled
# scenario is under 3,000 characters.
MAX_YAML_CHARS = (MAX_BODY_BYTES - 1_000) // 12


class _TooLarge(Exception):
    pass


class BodyLimit:
    """ASGI middleware: 413 for a request body larger than `max_bytes`."""

    def __init__(self, app, max_bytes: int = MAX_BODY_BYTES):
        self.app = app
        self.max_bytes = max_bytes

    async def __call__(self, scope, receive, send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        message = f"body: larger than {self.max_bytes:,} bytes"
        for k, v in scope["headers"]:
            if k.lower() == b"content-length":
                try:
                    too_big = int(v) > self.max_bytes
                except ValueError:
                    too_big = False
                if too_big:
                    await send_json_error(send, 413, message)
                    return
        seen = 0
        over = False  # the body passed the limit: whatever the app answers becomes a 413
        replaced = False

        async def counted_receive():
            nonlocal seen, over
            msg = await receive()
            if msg["type"] == "http.request":
                seen += len(msg.get("body", b""))
                if seen > self.max_bytes:
                    over = True
                    raise _TooLarge
            return msg

        async def guarded_send(msg):
            nonlocal replaced
            if not over:
                await send(msg)
            elif msg["type"] == "http.response.start" and not replaced:
                replaced = True
                await send_json_error(send, 413, message)

        try:
            await self.app(scope, counted_receive, guarded_send)
        except _TooLarge:
            if not replaced:
                await send_json_error(send, 413, message)
