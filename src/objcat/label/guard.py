"""What every request must pass before the app sees it: a Host header naming this server
(so that a web page elsewhere cannot reach the dataset through DNS rebinding) and a body
no larger than an operation needs (so that a client cannot fill the server's memory).

Starlette's TrustedHostMiddleware splits the Host header at the first ``:``, which turns
a browser's ``[::1]:8765`` into ``[``; here a bracketed IPv6 literal is read as one name.
"""

from __future__ import annotations

import json

MAX_BODY_BYTES = 1 << 20
"""An operation is a few hundred bytes; a megabyte leaves room for thousands of planes."""


def host_name(header: str) -> str:
    """The name part of a Host header: ``[::1]:8765`` -> ``::1``, ``a.b:80`` -> ``a.b``."""
    header = header.strip().lower()
    if header.startswith("["):
        end = header.find("]")
        return header[1:end] if end > 0 else ""
    return header.split(":", 1)[0]


class RequestGuard:
    """ASGI middleware: 400 for a foreign Host header, 413 for a body over ``max_body``."""

    def __init__(self, app, allowed_hosts: list[str], max_body: int = MAX_BODY_BYTES):
        self.app = app
        self.allowed = {h.strip().lower().strip("[]") for h in allowed_hosts}  # bare names
        self.max_body = max_body

    async def __call__(self, scope, receive, send):
        if scope["type"] not in ("http", "websocket"):
            return await self.app(scope, receive, send)
        headers = {k.decode("latin-1").lower(): v.decode("latin-1")
                   for k, v in scope.get("headers", [])}
        if "*" not in self.allowed and host_name(headers.get("host", "")) not in self.allowed:
            return await _reply(send, 400, "invalid Host header")
        length = headers.get("content-length")
        if length is not None and (not length.isdigit() or int(length) > self.max_body):
            return await _reply(send, 413, f"request body over {self.max_body} bytes")
        seen = 0

        async def limited_receive():
            nonlocal seen
            message = await receive()
            if message["type"] == "http.request":
                seen += len(message.get("body", b""))
                if seen > self.max_body:
                    raise BodyTooLarge
            return message

        try:
            await self.app(scope, limited_receive, send)
        except BodyTooLarge:
            await _reply(send, 413, f"request body over {self.max_body} bytes")


class BodyTooLarge(Exception):
    """A chunked body grew past the limit while it was being read."""


async def _reply(send, status: int, message: str) -> None:
    body = json.dumps({"error": message}).encode()
    await send({"type": "http.response.start", "status": status,
                "headers": [(b"content-type", b"application/json"),
                            (b"content-length", str(len(body)).encode())]})
    await send({"type": "http.response.body", "body": body})
