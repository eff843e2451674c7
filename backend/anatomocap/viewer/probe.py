"""A websocket client of the viewer that is not viser's page, for the tests and the latency benchmark: the
``websockets`` library speaking viser's wire format by hand, so that they see exactly what the viewer sends
to a client, when, and when it closes the websocket."""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import msgspec
import viser
import zstandard
from viser import _messages
from websockets.exceptions import ConnectionClosed, InvalidStatus
from websockets.sync.client import ClientConnection, connect

PROTOCOL = f"viser-v{viser.__version__}"


def open_viewer(port: int, path: str, cookie: str | None, origin: str | None = None) -> ClientConnection:
    """A websocket to the viewer at ``path``, counted as connected by viser once it has sent its first camera
    pose (which it does here)."""
    websocket = connect(f"ws://127.0.0.1:{port}{path}", subprotocols=[PROTOCOL], origin=origin,
                        additional_headers={"Cookie": cookie} if cookie else {}, open_timeout=20)
    pose = _messages.ViewerCameraMessage(wxyz=(1.0, 0.0, 0.0, 0.0), position=(3.0, -3.0, 2.0), fov=1.0, near=0.01,
                                         far=100.0, image_height=600, image_width=800, look_at=(0.0, 0.0, 1.0),
                                         up_direction=(0.0, 0.0, 1.0))
    websocket.send(msgspec.msgpack.encode(pose.as_serializable_dict()))
    return websocket


def handshake_refusal(port: int, path: str, cookie: str | None, origin: str | None = None,
                      timeout_s: float = 20.0) -> tuple[int, str] | None:
    """The HTTP status and body the viewer refuses a websocket's opening handshake at ``path`` with, or None
    if the websocket opened (it is closed again at once)."""
    try:
        websocket = connect(f"ws://127.0.0.1:{port}{path}", subprotocols=[PROTOCOL], origin=origin,
                            additional_headers={"Cookie": cookie} if cookie else {}, open_timeout=timeout_s)
    except InvalidStatus as refused:
        return refused.response.status_code, refused.response.body.decode(errors="replace")
    websocket.close()
    return None


def decode(frame: bytes) -> list[dict]:
    """The messages of one websocket frame of viser's server: 8 bytes msgpack size, 8 bytes compressed size,
    the zstd-compressed msgpack ``{"messages": [...]}``, then the binary buffers (left out here)."""
    size, compressed = int.from_bytes(frame[:8], "little"), int.from_bytes(frame[8:16], "little")
    inner = zstandard.ZstdDecompressor().decompress(frame[16:16 + compressed], max_output_size=size)
    return list(msgspec.msgpack.decode(inner)["messages"])


@dataclass
class Received:
    """What a client received: messages in order, with their arrival times (``time.perf_counter``), and the
    close code and reason if the viewer closed the websocket."""

    messages: list[tuple[float, dict]] = field(default_factory=list)
    close_code: int | None = None
    close_reason: str = ""

    def names(self) -> set[str]:
        return {m["name"] for _, m in self.messages if isinstance(m.get("name"), str)}


def receive(websocket: ClientConnection, until, timeout_s: float, received: Received | None = None) -> Received:
    """Read messages until ``until(received)`` is true, the viewer closes the websocket, or ``timeout_s``."""
    received = received if received is not None else Received()
    deadline = time.monotonic() + timeout_s
    while not until(received) and time.monotonic() < deadline:
        try:
            frame = websocket.recv(timeout=max(0.0, deadline - time.monotonic()))
        except TimeoutError:
            break
        except ConnectionClosed as closed:
            if closed.rcvd is not None:
                received.close_code, received.close_reason = closed.rcvd.code, closed.rcvd.reason
            break
        arrived = time.perf_counter()
        received.messages.extend((arrived, message) for message in decode(frame))
    return received


def selected_position(message: dict, label: str) -> tuple[float, float, float] | None:
    """The position (metres) given to the orange sphere of the selected marker ``label``, if ``message`` is
    that move."""
    if message.get("type") != "SetPositionMessage" or message.get("name") != f"/selected/{label}":
        return None
    return tuple(message["position"])


def cookie_header(client) -> str:
    """The ``Cookie`` header a browser would send with ``client``'s (an ``httpx.Client``) cookies."""
    return "; ".join(f"{k}={v}" for k, v in client.cookies.items())
