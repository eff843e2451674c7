"""Regression tests of the second independent probe (issue #34) on the 3D viewer, each named after its finding:
the real viser review viewer beside a real API, as ``tests/viewer/conftest.py`` serves them."""

from __future__ import annotations

import time

import httpx
import pytest
import websockets.asyncio.server
from websockets.exceptions import ConnectionClosed, InvalidStatus
from websockets.sync.client import connect

from anatomocap.viewer.handshake import HandshakeNotHooked, checked_handshake
from anatomocap.viewer.probe import PROTOCOL, cookie_header

#: The probe's count of websockets left open without a cookie.
PROBE_SOCKETS = 32


def _still_open_after(websockets_: list, wait_s: float) -> int:
    """How many of ``websockets_`` the viewer has not closed within ``wait_s`` (reading what it sends)."""
    deadline, open_count = time.monotonic() + wait_s, 0
    for websocket in websockets_:
        try:
            while True:
                websocket.recv(timeout=max(0.01, deadline - time.monotonic()))
        except TimeoutError:
            open_count += 1
        except ConnectionClosed:
            pass
        websocket.close()
    return open_count


def test_finding_5_websockets_without_a_cookie_are_refused_at_the_handshake(reviewed):
    """32 websockets to a trial without a session cookie, none sending viser's first camera message: each is
    refused in the opening handshake, 403 with the reason (were all opened, and 32 of 32 still open after
    25 s with viser's opening frame sent)."""
    url = f"ws://127.0.0.1:{reviewed.viewer.port}/trials/{reviewed.trial_id}"
    opened, refused = [], []
    for _ in range(PROBE_SOCKETS):
        try:
            opened.append(connect(url, subprotocols=[PROTOCOL], open_timeout=20))
        except InvalidStatus as refusal:
            refused.append((refusal.response.status_code, refusal.response.body.decode()))
    still_open = _still_open_after(opened, 3.0)
    assert not opened, f"{len(opened)} of {PROBE_SOCKETS} opened without a cookie, {still_open} open after 3 s"
    assert len(refused) == PROBE_SOCKETS
    assert all(status == 403 and "not logged in" in body for status, body in refused), refused[0]


def test_finding_7_viewer_sends_no_server_header(reviewed):
    """The viewer's page, a refused handshake and an accepted websocket carry no ``Server`` header (was
    ``Python/3.11 websockets/16.1.1``)."""
    port = reviewed.viewer.port
    page = httpx.get(f"http://127.0.0.1:{port}/", timeout=30)
    assert page.status_code == 200 and "server" not in page.headers, dict(page.headers)
    url = f"ws://127.0.0.1:{port}/trials/{reviewed.trial_id}"
    try:
        connect(url, subprotocols=[PROTOCOL], open_timeout=20).close()
        refused_headers = {}  # opened: the finding-5 test names that failure
    except InvalidStatus as refusal:
        refused_headers = dict(refusal.response.headers)
    assert "Server" not in refused_headers, refused_headers
    browser = reviewed.login(reviewed.admin, reviewed.password)
    with connect(url, subprotocols=[PROTOCOL], additional_headers={"Cookie": cookie_header(browser)},
                 open_timeout=20) as websocket:
        assert websocket.response.status_code == 101
        assert "Server" not in websocket.response.headers, dict(websocket.response.headers)


def test_finding_5_the_viewer_does_not_run_without_its_handshake_check():
    """Should viser stop starting its server through ``websockets.asyncio.server.serve``, the hook finds no
    server to check and says so, instead of a viewer running unchecked; the function is put back either way."""
    serve = websockets.asyncio.server.serve

    async def allow(_connection, _request):
        return None

    with pytest.raises(HandshakeNotHooked, match="cannot be installed"):
        with checked_handshake(allow):
            assert websockets.asyncio.server.serve is not serve
    assert websockets.asyncio.server.serve is serve
