"""Stored files as responses: Starlette's ``FileResponse`` with a small file read by the route's thread.

Starlette's ``FileResponse`` opens, reads and closes its file from the event loop, each step a hop to the
thread pool and back (stat and open, wrap, one read per 64 KiB, close: four for the review page's 48 KB
report, five for its 125 KB markers document), and FastAPI has already run the route in a worker thread
where the same reads cost nothing more. Under the review page's load those hops were a large part of what
the report and the markers cost the API process (issue #34).
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from fastapi.responses import FileResponse
from starlette.datastructures import Headers
from starlette.types import Receive, Scope, Send

#: Files up to this size (bytes) are read when the response is made and sent from memory in one message.
MEMORY_BYTES = 1 << 20


class StoredFileResponse(FileResponse):
    """``FileResponse`` of ``path``, answering exactly as it does (status, headers: content-type, -length,
    -disposition, last-modified, etag, accept-ranges; ranges; HEAD), made in the route's worker thread.

    A regular file of at most ``MEMORY_BYTES`` is read here, with its ``stat`` from the same open file, and a
    plain GET of it is answered from memory; larger files and requests with a ``Range`` header go Starlette's
    way (streamed in chunks, from the ``stat`` taken here).

    Raises:
        OSError: the file cannot be opened (``FileNotFoundError`` where storage lost it).
    """

    def __init__(self, path: str | os.PathLike[str], **kwargs: Any) -> None:
        content = None
        with Path(path).open("rb") as file:
            stat_result = os.fstat(file.fileno())
            if stat_result.st_size <= MEMORY_BYTES:
                content = file.read()
        super().__init__(path, stat_result=stat_result, **kwargs)
        self._content = content

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if (self._content is None or scope["type"] != "http" or scope["method"].upper() != "GET"
                or "range" in Headers(scope=scope)):
            await super().__call__(scope, receive, send)
            return
        await send({"type": "http.response.start", "status": self.status_code, "headers": self.raw_headers})
        await send({"type": "http.response.body", "body": self._content, "more_body": False})
        if self.background is not None:
            await self.background()
