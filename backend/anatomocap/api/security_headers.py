"""Security headers on every answer of the API and the review pages (OWASP's secure headers).

``X-Content-Type-Options: nosniff`` (a download is never run as a script or page), ``X-Frame-Options: DENY``
and CSP ``frame-ancestors 'none'`` (no page of the service is framed elsewhere), and a Content-Security-Policy
that lets the built front end load only its own scripts, styles, images, videos (also ``blob:``) and API, and
frame only the 3D viewer (``anatomocap viewer``, same host, its own port: ``routes/review.viewer_url``).
The API's interactive documentation loads Swagger UI from its CDN, so it gets a policy of its own.
"""

from __future__ import annotations

from starlette.types import ASGIApp, Message, Receive, Scope, Send


def page_policy(viewer_port: int | None) -> str:
    """The Content-Security-Policy of the API and the front end; the viewer's port, if any, may be framed."""
    frame_src = f"http://*:{viewer_port}" if viewer_port is not None else "'none'"
    return ("default-src 'self'; script-src 'self'; style-src 'self' 'unsafe-inline'; "
            "img-src 'self' data: blob:; media-src 'self' blob:; connect-src 'self'; "
            f"frame-src {frame_src}; object-src 'none'; base-uri 'self'; form-action 'self'; "
            "frame-ancestors 'none'")


#: FastAPI's Swagger UI page: its script and styles from jsDelivr, an inline start-up script, and its icon.
DOCS_POLICY = ("default-src 'self'; script-src 'self' 'unsafe-inline' https://cdn.jsdelivr.net; "
               "style-src 'self' https://cdn.jsdelivr.net; img-src 'self' data: https://fastapi.tiangolo.com; "
               "object-src 'none'; base-uri 'self'; frame-ancestors 'none'")


class SecurityHeaders:
    """ASGI middleware adding the headers to every HTTP answer (streamed ones too) that does not set them."""

    def __init__(self, app: ASGIApp, *, viewer_port: int | None, docs_path: str) -> None:
        self.app = app
        self.docs_path = docs_path
        self.headers = {b"x-content-type-options": b"nosniff", b"x-frame-options": b"DENY"}
        self.page_policy = page_policy(viewer_port).encode()

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        policy = DOCS_POLICY.encode() if scope["path"] == self.docs_path else self.page_policy
        added = {**self.headers, b"content-security-policy": policy}

        async def send_with_headers(message: Message) -> None:
            if message["type"] == "http.response.start":
                present = {name.lower() for name, _ in message.get("headers", [])}
                message["headers"] = [*message.get("headers", []),
                                      *((name, value) for name, value in added.items() if name not in present)]
            await send(message)

        await self.app(scope, receive, send_with_headers)
