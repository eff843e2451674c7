"""``/api/v1/detector-models``: register a checkpoint by upload (validated, checksummed, stored), list, read,
enable/disable; lab managers and admins change, lab members read, other labs see nothing."""

from __future__ import annotations

from pathlib import Path

from anatomocap.core.markerset import KEYPOINTS67
from anatomocap.io._files import file_sha256
from tests.api.conftest import assert_problem
from tests.api.detector_checkpoints import checkpoint17, checkpoint67  # noqa: F401  (fixtures)


def _register(world, path: Path, name: str = "lab model", user: str = "manager_a", media="application/octet-stream",
              **params):
    with open(path, "rb") as f:
        return world.call(user, "POST", "/detector-models", params={"name": name, "filename": path.name, **params},
                          content=f.read(), headers={"Content-Type": media})


def _stored_files(storage) -> list[Path]:
    folder = storage.root / "detector-models"
    return sorted(folder.iterdir()) if folder.exists() else []


def test_register_list_get_enable_disable_and_lab_scoping(world, storage, checkpoint67):  # noqa: F811
    response = _register(world, checkpoint67)
    assert response.status_code == 201, response.text
    model = response.json()
    assert model["checksum"] == file_sha256(checkpoint67)
    assert model["keypoint_names"] == list(KEYPOINTS67) and model["kind"] == "keypoint-rcnn"
    assert model["lab_id"] == world.lab_ids["A"] and model["is_enabled"] is True
    assert response.headers["location"].endswith(f"/api/v1/detector-models/{model['id']}")
    [stored] = _stored_files(storage)
    assert file_sha256(stored) == model["checksum"]

    assert world.call("clinician_a", "GET", f"/detector-models/{model['id']}").json() == model
    listed = world.call("clinician_a", "GET", "/detector-models").json()
    assert listed["total"] == 1 and listed["items"][0]["id"] == model["id"]
    assert world.call("manager_b", "GET", "/detector-models").json()["total"] == 0
    assert_problem(world.call("manager_b", "GET", f"/detector-models/{model['id']}"), 404, "not-found")
    assert_problem(world.call("manager_b", "POST", f"/detector-models/{model['id']}/disable"), 404, "not-found")
    assert_problem(world.call("clinician_a", "POST", f"/detector-models/{model['id']}/disable"), 403, "forbidden")
    assert_problem(_register(world, checkpoint67, name="mine", user="clinician_a"), 403, "forbidden")

    disabled = world.call("manager_a", "POST", f"/detector-models/{model['id']}/disable")
    assert disabled.status_code == 200 and disabled.json()["is_enabled"] is False
    assert world.call("clinician_a", "GET", "/detector-models", params={"enabled": "true"}).json()["total"] == 0
    enabled = world.call("manager_a", "POST", f"/detector-models/{model['id']}/enable")
    assert enabled.json()["is_enabled"] is True

    bundled = _register(world, checkpoint67, name="bundled", user="admin")
    assert bundled.status_code == 201 and bundled.json()["lab_id"] is None
    assert world.call("clinician_b", "GET", "/detector-models").json()["total"] == 1
    assert_problem(world.call("manager_b", "POST", f"/detector-models/{bundled.json()['id']}/disable"), 404,
                   "not-found")
    assert world.client.get("/api/v1/detector-models").status_code == 401


def test_bad_files_and_duplicate_names_store_nothing(world, storage, checkpoint67, checkpoint17, tmp_path):  # noqa: F811
    junk = tmp_path / "junk.pt"
    junk.write_bytes(b"not a checkpoint" * 100)
    problem = assert_problem(_register(world, junk), 422, "invalid-checkpoint")
    assert "junk" not in problem["detail"] or "checkpoint" in problem["detail"]
    assert_problem(_register(world, checkpoint17), 422, "invalid-checkpoint")
    assert _stored_files(storage) == []
    assert world.call("manager_a", "GET", "/detector-models").json()["total"] == 0

    assert _register(world, checkpoint67, name="same").status_code == 201
    assert_problem(_register(world, checkpoint67, name="same"), 409, "conflict")
    assert len(_stored_files(storage)) == 1
    assert world.call("manager_a", "GET", "/detector-models").json()["total"] == 1
    assert_problem(_register(world, junk, name="t", media="text/html"), 415, "unsupported-media-type")
