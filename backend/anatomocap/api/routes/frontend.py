"""The built review front end (``frontend/dist``, made by ``npm run build``), served at ``/``.

Files under ``/assets`` are served as they are; any other path outside ``/api`` answers ``index.html`` so
that the page's own routes (``/trials/12/review?frame=40``) work when opened or reloaded. Without a build,
``/`` says how to make one.
"""

from __future__ import annotations

from pathlib import Path

from fastapi import FastAPI
from fastapi.responses import FileResponse, PlainTextResponse, Response
from fastapi.staticfiles import StaticFiles

from anatomocap.api.problems import ApiProblem
from anatomocap.db.migrate import REPO_ROOT

FRONTEND_DIST = REPO_ROOT / "frontend" / "dist"
#: The page asks for an origin-keyed agent cluster, so that the browser may give it a process of its own, apart
#: from the 3D viewer's origin (same host, another port): the viewer's WebGL drawing then does not hold up the
#: review page's frame steps.
PAGE_HEADERS = {"Origin-Agent-Cluster": "?1"}


def install_frontend(app: FastAPI, dist: Path = FRONTEND_DIST) -> None:
    """Serve ``dist`` (if built) at ``/``; call after the API routers so that they take precedence."""
    index = dist / "index.html"
    if (dist / "assets").is_dir():
        app.mount("/assets", StaticFiles(directory=dist / "assets"), name="frontend-assets")

    @app.get("/{path:path}", include_in_schema=False)
    def frontend_page(path: str) -> Response:
        if path == "api" or path.startswith("api/"):
            raise ApiProblem(404, "not-found", f"no route /{path}")
        if not index.is_file():
            return PlainTextResponse("The front end is not built: run `npm ci && npm run build` in the "
                                     "repository (bash scripts/serve does it for you).", status_code=503)
        candidate = (dist / path).resolve()
        if path and candidate.is_file() and candidate.is_relative_to(dist.resolve()):
            return FileResponse(candidate)
        return FileResponse(index, headers={"Cache-Control": "no-cache", **PAGE_HEADERS})
