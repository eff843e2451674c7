"""A check on the viewer's websocket opening handshake, and no ``Server`` header, for viser's server.

viser (1.1.1) has no handshake hook: its ``WebsockServer`` calls ``websockets.asyncio.server.serve`` in its
server thread with a ``process_request`` of its own (it serves the client's files and lets websocket
upgrades through) and websockets' default ``Server: Python/3.x websockets/…`` header. A client was checked
only once viser counted it as connected — after its first camera message — so a websocket that never sent
one stayed open unchecked (issue 34, finding 5). :func:`checked_handshake` wraps that one call while a
``viser.ViserServer`` is made: every request viser's ``process_request`` would let through to the websocket
handshake goes through ``check`` first, whose response (say 403 with the reason) refuses it before the
websocket opens, and the server sends no ``Server`` header (finding 7).
"""

from __future__ import annotations

import contextlib
import inspect
import threading
from collections.abc import Awaitable, Callable, Iterator

import websockets.asyncio.server
from websockets.asyncio.server import ServerConnection
from websockets.http11 import Request, Response

#: ``check(connection, request)``: None lets the handshake go on; a response refuses it.
HandshakeCheck = Callable[[ServerConnection, Request], Awaitable[Response | None]]

_SERVE = websockets.asyncio.server.serve
#: One server made at a time (the wrapper is in place while it starts).
_INSTALLING = threading.Lock()


class HandshakeNotHooked(RuntimeError):
    """viser made no websockets server where :func:`checked_handshake` wraps it (its internals changed): the
    viewer would run unchecked, so it does not run."""


@contextlib.contextmanager
def checked_handshake(check: HandshakeCheck) -> Iterator[None]:
    """While the block makes (and so starts) a ``viser.ViserServer``, its websockets server runs ``check`` on
    every opening handshake that viser's own ``process_request`` lets through, and sends no ``Server`` header.

    Raises:
        HandshakeNotHooked: the block started no websockets server through ``websockets.asyncio.server.serve``.
    """
    hooked: list[object] = []

    def serve(handler, *args, process_request=None, **kwargs):
        async def checked(connection: ServerConnection, request: Request) -> Response | None:
            response = process_request(connection, request) if process_request is not None else None
            if inspect.isawaitable(response):
                response = await response
            return response if response is not None else await check(connection, request)

        hooked.append(handler)
        return _SERVE(handler, *args, process_request=checked, **(kwargs | {"server_header": None}))

    with _INSTALLING:
        websockets.asyncio.server.serve = serve
        try:
            yield
        finally:
            websockets.asyncio.server.serve = _SERVE
    if not hooked:
        raise HandshakeNotHooked("viser did not start its server through websockets.asyncio.server.serve: the "
                                 "viewer's handshake check cannot be installed (is viser newer than 1.1?)")
