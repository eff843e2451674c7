"""Subjects, sessions, rigs and trials: CRUD, pagination, filters, conflicts, the audit trail."""

from __future__ import annotations

from sqlalchemy import event

from tests.api.calibration_files import ring_toml
from tests.api.conftest import assert_problem


def test_subjects_pagination_and_filters(world):
    codes = ["P-07", "P-03", "C_12", "P-01", "C-02", "X%1", "P-05"]
    for code in codes[:5] + codes[6:]:
        assert world.call("clinician_a", "POST", "/subjects", json={"code": code}).status_code == 201
    assert_problem(
        world.call("clinician_a", "POST", "/subjects", json={"code": codes[5]}), 422, "validation-error"
    )
    expected = sorted(codes[:5] + codes[6:])
    seen = []
    for offset in range(0, 7, 4):
        page = world.call("clinician_a", "GET", "/subjects", params={"limit": 4, "offset": offset}).json()
        assert page["total"] == 6 and page["limit"] == 4 and page["offset"] == offset
        seen += [s["code"] for s in page["items"]]
    assert seen == expected
    found = world.call("clinician_a", "GET", "/subjects", params={"code": "p-0"}).json()
    assert [s["code"] for s in found["items"]] == ["P-01", "P-03", "P-05", "P-07"] and found["total"] == 4
    underscore = world.call("clinician_a", "GET", "/subjects", params={"code": "_"}).json()
    assert [s["code"] for s in underscore["items"]] == ["C_12"]
    assert world.call("clinician_a", "GET", "/subjects", params={"code": "%"}).json()["total"] == 0
    assert world.call("clinician_b", "GET", "/subjects", params={"code": "P"}).json()["total"] == 0


def test_a_pages_total_is_counted_only_where_its_window_does_not_tell_it(world, app):
    for code in ("S1", "S2", "S3", "S4", "S5", "S6"):
        assert world.call("clinician_a", "POST", "/subjects", json={"code": code}).status_code == 201
    statements = []
    event.listen(app.state.database.engine, "before_cursor_execute", lambda *args: statements.append(args[2]))
    # (limit, offset): items, total, whether a count was needed (a full window, or an empty one past the start)
    for (limit, offset), items, counted in [((4, 0), 4, True), ((4, 4), 2, False), ((3, 3), 3, True),
                                            ((6, 0), 6, True), ((7, 0), 6, False), ((5, 6), 0, True),
                                            ((5, 60), 0, True), ((2, 5), 1, False)]:
        statements.clear()
        page = world.call("clinician_a", "GET", "/subjects", params={"limit": limit, "offset": offset}).json()
        assert (len(page["items"]), page["total"]) == (items, 6), (limit, offset)
        assert any("count(" in statement.lower() for statement in statements) is counted, (limit, offset)
    empty = world.call("clinician_b", "GET", "/subjects").json()
    assert empty["items"] == [] and empty["total"] == 0


def test_subject_crud(world):
    body = {
        "code": "S01",
        "sex": "female",
        "height_m": 1.68,
        "mass_kg": 61.5,
        "birth_year": 1987,
        "notes": "left-handed",
    }
    created = world.call("clinician_a", "POST", "/subjects", json=body)
    assert created.status_code == 201
    subject = created.json()
    assert body.items() <= subject.items()
    assert created.headers["location"].endswith(f"/api/v1/subjects/{subject['id']}")
    assert_problem(
        world.call("clinician_a", "POST", "/subjects", json={"code": "S01"}), 409, "duplicate-code"
    )
    assert world.call("clinician_b", "POST", "/subjects", json={"code": "S01"}).status_code == 201

    patched = world.call(
        "clinician_a", "PATCH", f"/subjects/{subject['id']}", json={"mass_kg": 63.0, "height_m": None}
    )
    assert patched.status_code == 200
    assert patched.json() == {**subject, "mass_kg": 63.0, "height_m": None}
    assert_problem(
        world.call("clinician_a", "PATCH", f"/subjects/{subject['id']}", json={"code": None}),
        422,
        "validation-error",
    )
    world.call("clinician_a", "POST", "/subjects", json={"code": "S02"})
    assert_problem(
        world.call("clinician_a", "PATCH", f"/subjects/{subject['id']}", json={"code": "S02"}),
        409,
        "duplicate-code",
    )
    assert world.call("clinician_a", "GET", f"/subjects/{subject['id']}").json()["code"] == "S01"

    session = world.call(
        "clinician_a", "POST", "/sessions", json={"subject_id": subject["id"], "date": "2024-01-10"}
    ).json()
    assert_problem(world.call("clinician_a", "DELETE", f"/subjects/{subject['id']}"), 409, "in-use")
    assert world.call("clinician_a", "DELETE", f"/sessions/{session['id']}").status_code == 204
    assert world.call("clinician_a", "DELETE", f"/subjects/{subject['id']}").status_code == 204
    assert_problem(world.call("clinician_a", "GET", f"/subjects/{subject['id']}"), 404, "not-found")

    log = world.call(
        "manager_a", "GET", "/audit-log", params={"target_type": "subject", "target_id": subject["id"]}
    ).json()
    assert [e["action"] for e in log["items"]] == ["delete", "update", "create"]
    assert log["items"][1]["details"]["fields"] == ["height_m", "mass_kg"]
    assert all(e["user_id"] == world.user_ids["clinician_a"] for e in log["items"])
    assert (
        world.call(
            "manager_b", "GET", "/audit-log", params={"target_type": "subject", "target_id": subject["id"]}
        ).json()["total"]
        == 0
    )


def test_sessions(world):
    first = world.call("clinician_a", "POST", "/subjects", json={"code": "S01"}).json()["id"]
    second = world.call("clinician_a", "POST", "/subjects", json={"code": "S02"}).json()["id"]
    for subject_id, date, condition in (
        (first, "2024-01-10", "baseline"),
        (first, "2024-03-02", "post-op"),
        (second, "2024-02-15", "baseline, crutches"),
    ):
        response = world.call(
            "clinician_a",
            "POST",
            "/sessions",
            json={"subject_id": subject_id, "date": date, "condition": condition},
        )
        assert response.status_code == 201
    listed = world.call("clinician_a", "GET", "/sessions").json()
    assert [s["date"] for s in listed["items"]] == ["2024-03-02", "2024-02-15", "2024-01-10"]
    by_subject = world.call("clinician_a", "GET", "/sessions", params={"subject_id": first}).json()
    assert {s["subject_id"] for s in by_subject["items"]} == {first} and by_subject["total"] == 2
    window = world.call(
        "clinician_a", "GET", "/sessions", params={"date_from": "2024-02-01", "date_to": "2024-02-29"}
    ).json()
    assert [s["condition"] for s in window["items"]] == ["baseline, crutches"]
    assert world.call("clinician_a", "GET", "/sessions", params={"condition": "BASE"}).json()["total"] == 2
    session_id = listed["items"][0]["id"]
    patched = world.call(
        "clinician_a", "PATCH", f"/sessions/{session_id}", json={"assistive_device": "walker"}
    )
    assert patched.json()["assistive_device"] == "walker" and patched.json()["condition"] == "post-op"
    assert_problem(
        world.call("clinician_a", "POST", "/sessions", json={"subject_id": first, "date": "yesterday"}),
        422,
        "validation-error",
    )


def test_rigs_and_cameras(world):
    assert_problem(
        world.call("manager_a", "POST", "/rigs", json={"name": "ring", "cameras": ["a", "b", "a"]}),
        422,
        "duplicate-camera",
    )
    rig = world.call("manager_a", "POST", "/rigs", json={"name": "ring", "cameras": ["c2", "c1"]}).json()
    assert [(c["name"], c["index"]) for c in rig["cameras"]] == [("c2", 0), ("c1", 1)]
    assert_problem(world.call("manager_a", "POST", "/rigs", json={"name": "ring"}), 409, "duplicate-name")
    assert world.call("manager_b", "POST", "/rigs", json={"name": "ring"}).status_code == 201
    replaced = world.call(
        "manager_a", "PUT", f"/rigs/{rig['id']}/cameras", json={"cameras": ["cam_a", "cam_b", "cam_c"]}
    ).json()
    assert [c["name"] for c in replaced["cameras"]] == ["cam_a", "cam_b", "cam_c"]
    renamed = world.call("manager_a", "PATCH", f"/rigs/{rig['id']}", json={"name": "ring 2"}).json()
    assert renamed["name"] == "ring 2" and len(renamed["cameras"]) == 3
    assert world.call("clinician_a", "GET", "/rigs", params={"name": "RING"}).json()["total"] == 1

    upload = world.call(
        "manager_a",
        "POST",
        "/calibrations",
        data={"rig_id": rig["id"]},
        files={"file": ("c.toml", ring_toml(), "application/toml")},
    )
    assert upload.status_code == 201
    assert_problem(
        world.call("manager_a", "PUT", f"/rigs/{rig['id']}/cameras", json={"cameras": ["x", "y"]}),
        409,
        "rig-calibrated",
    )
    assert_problem(world.call("manager_a", "DELETE", f"/rigs/{rig['id']}"), 409, "in-use")
    assert world.call("manager_a", "DELETE", f"/calibrations/{upload.json()['id']}").status_code == 204
    assert world.call("manager_a", "DELETE", f"/rigs/{rig['id']}").status_code == 204


def test_trials_link_the_active_calibration_at_creation(world):
    subject = world.call("clinician_a", "POST", "/subjects", json={"code": "S01"}).json()
    session = world.call(
        "clinician_a", "POST", "/sessions", json={"subject_id": subject["id"], "date": "2024-05-02"}
    ).json()
    rig = world.call("manager_a", "POST", "/rigs", json={"name": "ring"}).json()
    trial_body = {
        "session_id": session["id"],
        "rig_id": rig["id"],
        "kind": "dynamic",
        "name": "walk 1",
        "frame_rate": 100.0,
    }
    problem = assert_problem(
        world.call("clinician_a", "POST", "/trials", json=trial_body), 409, "no-active-calibration"
    )
    assert problem["rig_id"] == rig["id"]

    calibration_ids = []
    for _ in range(2):
        upload = world.call(
            "manager_a",
            "POST",
            "/calibrations",
            data={"rig_id": rig["id"]},
            files={"file": ("c.toml", ring_toml(), "application/toml")},
        )
        calibration_ids.append(upload.json()["id"])
    world.call("manager_a", "POST", f"/calibrations/{calibration_ids[0]}/activate")
    first = world.call("clinician_a", "POST", "/trials", json=trial_body)
    assert first.status_code == 201
    trial = first.json()
    assert set(trial) == {
        "id",
        "created_at",
        "session_id",
        "calibration_id",
        "rig_id",
        "name",
        "kind",
        "frame_rate",
        "status",
        "notes",
        "created_by_id",
        "subject_id",
        "subject_code",
        "session_date",
        "latest_failure",
    }
    assert {k: v for k, v in trial.items() if k not in ("id", "created_at")} == {
        "session_id": session["id"],
        "subject_id": subject["id"],
        "subject_code": "S01",
        "session_date": "2024-05-02",
        "latest_failure": None,
        "calibration_id": calibration_ids[0],
        "rig_id": rig["id"],
        "name": "walk 1",
        "kind": "dynamic",
        "frame_rate": 100.0,
        "status": "created",
        "notes": "",
        "created_by_id": world.user_ids["clinician_a"],
    }
    world.call("manager_a", "POST", f"/calibrations/{calibration_ids[1]}/activate")
    second = world.call(
        "clinician_a", "POST", "/trials", json=trial_body | {"name": "walk 2", "kind": "static"}
    )
    assert second.json()["calibration_id"] == calibration_ids[1]
    assert (
        world.call("clinician_a", "GET", f"/trials/{first.json()['id']}").json()["calibration_id"]
        == calibration_ids[0]
    )

    by_session = world.call("clinician_a", "GET", "/trials", params={"session_id": session["id"]}).json()
    assert [t["name"] for t in by_session["items"]] == ["walk 2", "walk 1"]
    assert world.call("clinician_a", "GET", "/trials", params={"kind": "static"}).json()["total"] == 1
    assert world.call("clinician_a", "GET", "/trials", params={"status": "created"}).json()["total"] == 2
    assert world.call("clinician_a", "GET", "/trials", params={"status": "processed"}).json()["total"] == 0
    assert (
        world.call("clinician_a", "GET", "/trials", params={"subject_id": subject["id"]}).json()["total"] == 2
    )
    assert_problem(
        world.call("clinician_a", "GET", "/trials", params={"status": "nonsense"}), 422, "validation-error"
    )
    patched = world.call("clinician_a", "PATCH", f"/trials/{first.json()['id']}", json={"frame_rate": 120})
    assert patched.json()["frame_rate"] == 120.0
    assert_problem(
        world.call("clinician_a", "PATCH", f"/trials/{first.json()['id']}", json={"frame_rate": -1}),
        422,
        "validation-error",
    )
    assert_problem(world.call("clinician_a", "DELETE", f"/sessions/{session['id']}"), 409, "in-use")
    assert world.call("clinician_a", "DELETE", f"/trials/{first.json()['id']}").status_code == 204
    assert world.call("clinician_a", "GET", "/trials").json()["total"] == 1
