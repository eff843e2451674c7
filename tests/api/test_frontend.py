"""The built front end served by the API: its files, the page for any of its routes, and /api untouched."""

from __future__ import annotations

import warnings

from fastapi import FastAPI

from anatomocap.api.problems import install_problem_handlers
from anatomocap.api.routes.frontend import install_frontend

with warnings.catch_warnings():
    warnings.filterwarnings("ignore", message="Using `httpx` with `starlette.testclient`")
    from fastapi.testclient import TestClient


def _app(dist) -> TestClient:
    app = FastAPI()
    install_problem_handlers(app)

    @app.get("/api/v1/health")
    def health() -> dict:
        return {"ok": True}

    install_frontend(app, dist)
    return TestClient(app)


def test_routes_of_the_page_answer_its_index_and_assets_are_served(tmp_path):
    (tmp_path / "assets").mkdir()
    (tmp_path / "index.html").write_text("<div id=root></div>")
    (tmp_path / "assets" / "app.js").write_text("console.log(1)")
    (tmp_path / "favicon.svg").write_text("<svg/>")
    (tmp_path.parent / "secret.txt").write_text("not for the web")
    client = _app(tmp_path)
    for path in ("/", "/trials/12/review?frame=40&camera=cam03", "/subjects"):
        response = client.get(path)
        assert response.status_code == 200 and response.text == "<div id=root></div>", path
        # Its own agent cluster: the 3D viewer (another port) then draws in another process of the browser.
        assert response.headers["origin-agent-cluster"] == "?1", path
    assert client.get("/assets/app.js").text == "console.log(1)"
    assert client.get("/favicon.svg").text == "<svg/>"
    assert "not for the web" not in client.get("/%2e%2e/secret.txt").text
    assert client.get("/api/v1/health").json() == {"ok": True}
    missing = client.get("/api/v1/no-such-route")
    assert missing.status_code == 404 and missing.headers["content-type"].startswith("application/problem+json")


def test_without_a_build_the_page_says_how_to_make_one(tmp_path):
    response = _app(tmp_path / "dist").get("/")
    assert response.status_code == 503 and "npm run build" in response.text
