"""Regression tests of the second independent probe of the service (issue #34), each named after its finding."""

from __future__ import annotations

import hashlib
import json
import os
import re
import subprocess
import sys
import threading
import time
import tomllib
from pathlib import Path

import httpx
import pytest
import tomli_w
from sqlalchemy import select

from anatomocap.api.app import create_app
from anatomocap.core.camera import Camera
from anatomocap.core.errors import InvalidCalibration
from anatomocap.db.models import Upload, Video
from anatomocap.io import calibration_toml
from anatomocap.io.calibration_qca import parse_calibration_qca
from anatomocap.services.login_throttle import LoginThrottle, ThrottleLimits
from anatomocap.settings import Settings
from tests.api.conftest import API, PASSWORD, TestClient, assert_problem, make_settings
from tests.api.live_server import free_port, live_server, wait_for
from tests.api.trial_files import make_trial, video_bytes
from tests.processes import serve_process, settings_environment

#: Beyond PostgreSQL's INTEGER (the id columns) and beyond 64 bits (SQLite's).
HUGE = (2**40, 2**70)
DB_INT_BOUNDS = {"minimum": -(2**31), "maximum": 2**31 - 1}


def _id_parameters(document: dict) -> list[tuple[str, str, dict]]:
    """(method, path, parameter) of every path or query parameter that names a record (``id``, ``*_id``)."""
    found = []
    for path, operations in document["paths"].items():
        for method, operation in operations.items():
            for parameter in operation.get("parameters", []):
                if parameter["in"] in ("path", "query") and re.fullmatch(r"(\w+_)?id", parameter["name"]):
                    found.append((method, path, parameter))
    return found


def _integer_schema(parameter: dict) -> dict | None:
    schema = parameter["schema"]
    for candidate in (schema, *schema.get("anyOf", [])):
        if candidate.get("type") == "integer":
            return candidate
    return None


def test_finding_2_every_id_parameter_is_a_bounded_integer(app):
    """One type for every id: each path and query parameter naming a record is an integer the id columns hold
    (PostgreSQL's INTEGER, 32 bits), so a larger one is a validation error, never an overflow in the database."""
    parameters = _id_parameters(app.openapi())
    assert len(parameters) > 50
    unbounded = [(method, path, p["name"]) for method, path, p in parameters
                 if p["name"] != "upload_id" and {k: (_integer_schema(p) or {}).get(k) for k in DB_INT_BOUNDS}
                 != DB_INT_BOUNDS]
    assert unbounded == []


def test_finding_2_ids_beyond_64_bits_are_validation_errors_on_every_read(world, app):
    """Every GET with an id in its path, and every id filter of a list, answers an id beyond the id columns
    (2⁴⁰: PostgreSQL's INTEGER; 2⁷⁰: 64 bits) with 422 ``validation-error`` (was 500 on the coverage map, the
    kinematics files and ``GET /rigs?lab_id=`` on SQLite, and on every id between 2³¹ and 2⁶³ on PostgreSQL)."""
    calls = set()
    for method, path, parameter in _id_parameters(app.openapi()):
        if method != "get" or _integer_schema(parameter) is None:
            continue
        for huge in HUGE:
            concrete = re.sub(r"\{[^}]+\}", str(huge), path.removeprefix(API))
            params = {parameter["name"]: huge} if parameter["in"] == "query" else None
            calls.add((concrete, tuple((params or {}).items())))
    assert any("coverage.png" in path for path, _ in calls) and any(q == (("lab_id", 2**40),) for _, q in calls)
    for path, query in sorted(calls):
        assert_problem(world.call("admin", "GET", path, params=dict(query) or None), 422, "validation-error")


def _uploaded_video(world, scene, base: str) -> tuple[str, bytes]:
    """A trial's resumable upload of cam01's video with all its bytes sent: its URL path and the bytes."""
    trial = make_trial(world, scene)
    video = video_bytes()
    opened = world.call("clinician_a", "POST", f"/trials/{trial['id']}/videos/cam01/uploads",
                        json={"size_bytes": len(video), "content_type": "video/mp4",
                              "sha256": hashlib.sha256(video).hexdigest()})
    assert opened.status_code == 201, opened.text
    path = f"{API}/trials/{trial['id']}/videos/cam01/uploads/{opened.json()['id']}"
    chunk = {"Content-Type": "application/octet-stream", "Content-Range": f"bytes 0-{len(video) - 1}/{len(video)}"}
    sent = httpx.patch(f"{base}{path}", content=video, timeout=30, headers=world.headers("clinician_a") | chunk)
    assert sent.status_code == 200, sent.text
    return path, video


def test_finding_1_concurrent_completions_of_one_upload_one_succeeds_the_others_are_closed(
        world, app, scene, storage, monkeypatch):
    """Four ``POST …/complete`` of the same upload at once: exactly one 200, the others 409 ``upload-closed``
    (were 500: each moved the part, the later ones found it gone), and the stored video is the whole upload."""
    finish_part = storage.finish_part

    def slow_finish(*args, **kwargs):  # widens the window between the status check and the part's move
        time.sleep(0.3)
        return finish_part(*args, **kwargs)

    with live_server(app) as base:
        path, video = _uploaded_video(world, scene, base)
        monkeypatch.setattr(storage, "finish_part", slow_finish)
        answers: dict[int, httpx.Response] = {}

        def complete(index: int) -> None:
            answers[index] = httpx.post(f"{base}{path}/complete", headers=world.headers("clinician_a"), timeout=30)

        threads = [threading.Thread(target=complete, args=(index,)) for index in range(4)]
        for thread in threads:
            thread.start()
        for thread in threads:
            thread.join()
        statuses = sorted(answer.status_code for answer in answers.values())
        assert statuses == [200, 409, 409, 409], [answer.text for answer in answers.values()]
        for answer in answers.values():
            if answer.status_code == 409:
                assert_problem(answer, 409, "upload-closed")
        state = httpx.get(f"{base}{path}", headers=world.headers("clinician_a"), timeout=30).json()
    assert state["status"] == "complete"
    trial_id = path.split("/")[-5]
    videos = world.call("clinician_a", "GET", f"/trials/{trial_id}/inputs").json()["videos"]
    assert [(v["camera"], v["checksum"], v["size_bytes"]) for v in videos] == [
        ("cam01", hashlib.sha256(video).hexdigest(), len(video))]
    with app.state.database.sessions() as db:
        stored = db.scalars(select(Video)).one()
        assert not storage.exists(db.get_one(Upload, state["id"]).temp_path)
    assert storage.local_path(stored.path).read_bytes() == video


def test_finding_1_a_completion_that_fails_for_a_retryable_reason_gives_the_upload_back(
        world, app, scene, storage, monkeypatch):
    """The claim a completion takes is released when it fails for a reason the client can retry (here the
    storage failing to move the part): the upload stays open with its bytes, and completing again succeeds."""
    finish_part = storage.finish_part

    def failing_finish(*args, **kwargs):
        raise OSError(28, "No space left on device")

    with live_server(app) as base:
        path, video = _uploaded_video(world, scene, base)
        monkeypatch.setattr(storage, "finish_part", failing_finish)
        failed = httpx.post(f"{base}{path}/complete", headers=world.headers("clinician_a"), timeout=30)
        assert failed.status_code >= 500
        state = httpx.get(f"{base}{path}", headers=world.headers("clinician_a"), timeout=30).json()
        assert (state["status"], state["offset"]) == ("open", len(video))
        monkeypatch.setattr(storage, "finish_part", finish_part)
        done = httpx.post(f"{base}{path}/complete", headers=world.headers("clinician_a"), timeout=30)
        assert done.status_code == 200, done.text
        assert done.json()["checksum"] == hashlib.sha256(video).hexdigest()


def _qca_camera(serial: str, right: int = 1087, k1: str = "-0.064") -> str:
    """A Qualisys ``.qca.txt`` camera element (1088 × 1920 px, 1500 px focal length)."""
    return (f'<camera active="1" model="Miqus Video" serial="{serial}" viewrotation="0">'
            f'<fov_video bottom="1919" left="0" right="{right}" top="0"/>'
            '<transform r11="1" r12="0" r13="0" r21="0" r22="1" r23="0" r31="0" r32="0" r33="1" x="100" '
            'y="-2000" z="1500"/><intrinsic centerPointU="34816" centerPointV="61440" focalLengthU="96000" '
            f'focalLengthV="96064" radialDistortion1="{k1}" radialDistortion2="0.128" radialDistortion3="0" '
            'tangentalDistortion1="0.0064" tangentalDistortion2="-0.0032" skew="0.0"/></camera>')


def _qca(*cameras: str) -> str:
    return f"<?xml version='1.0'?><calibration><cameras>{''.join(cameras)}</cameras></calibration>"


def test_finding_3_a_calibration_is_refused_beyond_the_rigs_camera_limit_and_plausible_lenses(world, scene,
                                                                                          monkeypatch):
    """The rig's limit (64 cameras, as ``PUT /rigs/{id}/cameras``): a calibration TOML of 1,000 cameras,
    distortion [1e300, 1e300, 0, 0] or an image of 1e9 × 1e9 px is a 422 ``invalid-calibration`` naming the
    limit (were 201: the rig got 1,000 cameras and its camera map took 16 s), at once and with nothing
    stored; the same limits hold for a Qualisys ``.qca.txt``."""
    rig = world.call("manager_a", "POST", "/rigs", json={"name": "empty"}).json()
    document = tomllib.loads(scene.files.calibration.read_text())
    first = next(key for key, table in document.items() if key != "metadata" and isinstance(table, dict))

    def upload(changed: dict):
        return world.call("manager_a", "POST", "/calibrations", data={"rig_id": str(rig["id"])},
                          files={"file": ("calib.toml", tomli_w.dumps(changed).encode(), "application/toml")})

    built = []

    def counted_camera(**fields):
        built.append(fields["name"])
        return Camera(**fields)

    many = {f"c{index:04d}": {**document[first], "name": f"c{index:04d}"} for index in range(1000)}
    monkeypatch.setattr(calibration_toml, "Camera", counted_camera)
    problem = assert_problem(upload(many), 422, "invalid-calibration")
    assert built == []  # refused from the count of camera tables, before any camera is built
    assert "1000 cameras" in problem["detail"] and "at most 64" in problem["detail"]
    assert (problem["cameras"], problem["max_cameras"]) == (1000, 64)
    for field, value, limit in (("distortions", [1e300, 1e300, 0.0, 0.0], "1000"),
                                ("size", [1e9, 1e9], "16384")):
        hostile = {**document, first: {**document[first], field: value}}
        problem = assert_problem(upload(hostile), 422, "invalid-calibration")
        assert limit in problem["detail"] and problem["camera"] == document[first]["name"], problem
    shown = world.call("manager_a", "GET", f"/rigs/{rig['id']}").json()
    assert shown["cameras"] == [] and world.call("manager_a", "GET", "/calibrations").json()["total"] == 0
    assert upload(document).status_code == 201  # the scene's own calibration is within every limit

    for text, limit in ((_qca(*(_qca_camera(f"s{index}") for index in range(65))), "at most 64"),
                        (_qca(_qca_camera("a", right=99_999), _qca_camera("b")), "16384"),
                        (_qca(_qca_camera("a", k1="1e300"), _qca_camera("b")), "1000")):
        with pytest.raises(InvalidCalibration, match=limit):
            parse_calibration_qca(text, source="calib.qca.txt")
    assert len(parse_calibration_qca(_qca(*(_qca_camera(f"s{index}") for index in range(64))))) == 64


@pytest.mark.parametrize("password", ["12345678", "aaaaaaaa", "password1", "qwertyuiop", "new.clinician2024"])
def test_finding_6_common_passwords_are_refused(world, password):
    """Common, trivial and username-derived passwords are a 422 ``weak-password`` saying why (zxcvbn's
    feedback), and the password is not echoed; a passphrase is accepted."""
    body = {"username": "new.clinician", "password": password, "role": "clinician"}
    problem = assert_problem(world.call("manager_a", "POST", "/users", json=body), 422, "weak-password")
    assert "too easy to guess" in problem["detail"] and problem["warning"] + "".join(problem["suggestions"])
    assert password not in json.dumps(problem)
    body["password"] = "ledger ferry spoon quietly"
    assert world.call("manager_a", "POST", "/users", json=body).status_code == 201


def test_finding_7_answers_carry_security_headers(world):
    """The API, its errors and the front end's pages say nosniff, may not be framed, and carry a
    Content-Security-Policy that keeps the page to its own origin (framing only the 3D viewer's port); the
    API's documentation page may load Swagger UI from its CDN."""
    answers = [world.call("admin", "GET", "/labs"), world.client.get(f"{API}/health"),
               world.client.get(f"{API}/no-such-route"), world.client.get("/trials/1/review")]
    for response in answers:
        assert response.headers["x-content-type-options"] == "nosniff"
        assert response.headers["x-frame-options"] == "DENY"
        policy = response.headers["content-security-policy"]
        assert "default-src 'self'" in policy and "script-src 'self';" in policy
        assert "frame-ancestors 'none'" in policy and "frame-src 'none'" in policy
    docs = world.client.get(f"{API}/docs").headers["content-security-policy"]
    assert "https://cdn.jsdelivr.net" in docs and "frame-ancestors 'none'" in docs


def test_finding_7_the_viewer_may_be_framed(tmp_path, database_url):
    """With a viewer port, the pages' policy frames that port on any host (the viewer's address is the
    page's host: ``routes.review.viewer_url``) and nothing else."""
    app = create_app(make_settings(tmp_path / "data", database_url, viewer_port=8123))
    try:
        with TestClient(app) as client:
            assert "frame-src http://*:8123;" in client.get("/").headers["content-security-policy"]
    finally:
        app.state.database.dispose()


@pytest.mark.parametrize("body", [b'{"code": "S\xff\xfe01"}', '{"code": "S01"}'.encode("utf-16"),
                                  '{"code": "S01"}'.encode("utf-32")])
def test_finding_7_a_body_that_is_not_json_is_invalid_json(world, body):
    """A JSON body that is not UTF-8 text (invalid bytes; UTF-16 or UTF-32, with their byte-order
    marks) is 400 ``invalid-json`` (UTF-16 and UTF-32 were read as JSON), and nothing is created."""
    response = world.call("clinician_a", "POST", "/subjects", content=body,
                          headers={"Content-Type": "application/json"})
    assert "not acceptable JSON" in assert_problem(response, 400, "invalid-json")["detail"]
    assert world.call("clinician_a", "GET", "/subjects").json()["total"] == 0


@pytest.mark.parametrize(("route", "filename", "shown"), [("/detector-models", "lab model.pt", "lab model.pt"),
                                                          ("/augmenter-models", "lab augmenter.pt", "lab augmenter.pt"),
                                                          ("/augmenter-models", None, "augmenter.pt")])
def test_finding_7_a_refused_checkpoint_is_named_as_uploaded(world, route, filename, shown):
    """A refused checkpoint's 422 names the uploaded file (or the route's default name), never the temporary
    file it was written to, and its title fits both kinds of checkpoint."""
    params = {"name": "junk"} | ({"filename": filename} if filename else {})
    response = world.call("manager_a", "POST", route, params=params, content=b"not a zip" * 10,
                          headers={"Content-Type": "application/octet-stream"})
    problem = assert_problem(response, 422, "invalid-checkpoint")
    assert problem["source"] == shown and problem["detail"].startswith(f"{shown}: ")
    assert problem["title"] == "Invalid checkpoint" and "obj-" not in response.text


def test_finding_7_the_embedded_broker_is_owner_only(tmp_path):
    """The embedded broker's SQLite file is 0600 like the database (its messages name jobs), however wide
    the umask."""
    import stat

    from anatomocap.services.queue import celery_app
    from anatomocap.settings import Settings

    settings = Settings(data_dir=tmp_path / "data")
    settings.data_dir.mkdir(mode=0o700)
    previous = os.umask(0o022)
    try:
        app = celery_app(settings)
        with app.connection_for_write() as connection:
            connection.default_channel.queue_declare("probe")  # kombu creates its tables
    finally:
        os.umask(previous)
    assert stat.S_IMODE((settings.data_dir / "broker.db").stat().st_mode) == 0o600


@pytest.mark.parametrize("route", ["/detector-models", "/augmenter-models"])
def test_finding_8_registering_a_model_without_torch_names_the_extra(world, storage, monkeypatch, route):
    """A model upload to an install without torch is a 501 naming the ``torch`` extra, refused before the body
    is stored."""
    monkeypatch.setitem(sys.modules, "torch", None)  # an install without the extra: find_spec answers None
    monkeypatch.setitem(sys.modules, "torchvision", None)
    response = world.call("manager_a", "POST", route, params={"name": "lab model", "filename": "lab.pt"},
                          content=b"PK" + b"\0" * 100, headers={"Content-Type": "application/octet-stream"})
    problem = assert_problem(response, 501, "extra-not-installed")
    assert problem["extra"] == "torch" and problem["missing"] == ["torch", "torchvision"]
    assert "pip install -e '.[torch]'" in problem["detail"]
    assert not (storage.root / "detector-models").exists() or not any((storage.root / "detector-models").iterdir())


REPO = Path(__file__).resolve().parents[2]


def _lab_api_process(env: dict[str, str], port: int, log: Path) -> subprocess.Popen:
    """docker-compose.yml's api command, on a loopback port."""
    yaml = pytest.importorskip("yaml", reason="PyYAML parses docker-compose.yml")
    command = list(yaml.safe_load((REPO / "docker-compose.yml").read_text())["services"]["api"]["command"])
    command[command.index("--host") + 1], command[command.index("--port") + 1] = "127.0.0.1", str(port)
    with open(log, "ab") as output:
        return subprocess.Popen([sys.executable, "-m", *command], env={**os.environ, **env}, stdout=output,
                                stderr=subprocess.STDOUT, start_new_session=True)


def _served(launch: str, settings: Settings, folder: Path, port: int) -> subprocess.Popen:
    log = folder / f"{launch}.log"
    env = settings_environment(settings)
    if launch == "lab deployment":
        return _lab_api_process(env, port, log)
    return serve_process(settings.data_dir, port, env, log, "--no-example")


@pytest.mark.parametrize("launch", ["lab deployment", "anatomocap serve"])
def test_finding_4_forwarded_for_from_a_local_peer_is_not_the_client(launch, settings, tmp_path):
    """The API as docker-compose.yml and ``anatomocap serve`` run it, tried from 127.0.0.1 with a new
    ``X-Forwarded-For`` each time: the login limit counts the real peer, so the 21st wrong login from this
    address is 429 ``login-throttled`` (scope ``address``) whatever the header says (was never throttled:
    uvicorn believed the header from 127.0.0.1)."""
    port = free_port()
    server = _served(launch, settings, tmp_path, port)
    base = f"http://127.0.0.1:{port}{API}"
    try:
        def healthy() -> bool:
            assert server.poll() is None, (tmp_path / f"{launch}.log").read_text()
            try:
                return httpx.get(f"{base}/health", timeout=5).status_code == 200
            except httpx.TransportError:
                return False

        wait_for(healthy, 90, "the API server")
        statuses = []
        for attempt in range(settings.login_address_attempts + 1):
            answer = httpx.post(f"{base}/auth/token", data={"username": f"guess{attempt}", "password": "wrong"},
                                headers={"X-Forwarded-For": f"203.0.113.{attempt + 1}"}, timeout=30)
            statuses.append(answer.status_code)
        assert statuses == [401] * settings.login_address_attempts + [429], statuses
        assert answer.json()["scope"] == "address"
    finally:
        os.killpg(server.pid, 15)
        server.wait(timeout=60)
    dockerfile = re.search(r"^CMD (\[.*\])$", (REPO / "Dockerfile").read_text(), re.M)
    assert {"--no-proxy-headers", "--no-server-header"} <= set(json.loads(dockerfile.group(1)))  # the image's


def test_finding_4_a_trusted_proxy_names_the_client(tmp_path, database_url):
    """With ``ANATOMOCAP_TRUSTED_PROXIES`` naming the proxy, the client is the rightmost ``X-Forwarded-For``
    address that is not a trusted proxy (a client cannot choose it by prefixing the header); a peer that is
    not a trusted proxy is counted as itself; a setting that is not an address or a network is refused."""
    app = create_app(make_settings(tmp_path / "data", database_url, trusted_proxies="127.0.0.1, 10.1.0.0/16"))
    try:
        proxy = TestClient(app, client=("127.0.0.1", 40000))
        for attempt in range(20):  # spoofed first entries, one real client behind two trusted proxies
            answer = proxy.post(f"{API}/auth/token", data={"username": f"guess{attempt}", "password": "wrong"},
                                headers={"X-Forwarded-For": f"203.0.113.{attempt + 1}, 198.51.100.7, 10.1.2.3"})
            assert answer.status_code == 401, answer.text
        refused = proxy.post(f"{API}/auth/token", data={"username": "guess", "password": "wrong"},
                             headers={"X-Forwarded-For": "198.51.100.7"})
        assert assert_problem(refused, 429, "login-throttled")["scope"] == "address"
        other = proxy.post(f"{API}/auth/token", data={"username": "guess", "password": "wrong"},
                           headers={"X-Forwarded-For": "198.51.100.8"})
        assert other.status_code == 401
        untrusted = TestClient(app, client=("192.0.2.50", 40000))
        for attempt in range(20):
            untrusted.post(f"{API}/auth/token", data={"username": f"guess{attempt}", "password": "wrong"},
                           headers={"X-Forwarded-For": f"203.0.113.{attempt + 1}"})
        assert untrusted.post(f"{API}/auth/token", data={"username": "x", "password": "wrong"}).status_code == 429
    finally:
        app.state.database.dispose()
    with pytest.raises(ValueError, match="'\\*' is not an IP address or network"):
        Settings(data_dir=tmp_path, trusted_proxies="10.0.0.1,*")
    assert Settings(data_dir=tmp_path, trusted_proxies=" 10.0.0.7/24 ,::1").trusted_proxy_networks == [
        "10.0.0.0/24", "::1"]


class _Clock:
    def __init__(self) -> None:
        self.now = 1000.0

    def __call__(self) -> float:
        return self.now


def test_finding_4_wrong_passwords_from_elsewhere_do_not_lock_the_owner_out(world, app):
    """At the default limits: an attacker's wrong passwords for a known user name lock out only the attacker's
    (account, address) pair (was: the account, its owner's right password refused for 300 s); a distributed
    attack from many addresses is slowed to 30 tries per 300 s for the account, while its owner, from the
    address they signed in from, still signs in."""
    clock = _Clock()
    app.state.login_throttle = LoginThrottle(ThrottleLimits(), clock)
    pair_attempts, account_attempts, window_s = 5, 30, 300  # the defaults (settings.py)

    def login(address: str, password: str):
        client = TestClient(app, client=(address, 50000))
        return client.post(f"{API}/auth/token", data={"username": "clinician_a", "password": password})

    assert login("192.0.2.10", PASSWORD).status_code == 200  # the owner's usual address
    for _ in range(pair_attempts):
        assert_problem(login("198.51.100.1", "wrong password"), 401, "invalid-credentials")
    assert login("192.0.2.10", PASSWORD).status_code == 200
    refused = assert_problem(login("198.51.100.1", PASSWORD), 429, "login-throttled")
    assert refused["scope"] == "account from this address" and refused["retry_after_s"] == 300
    for index in range(2, account_attempts - pair_attempts + 2):  # the rest of the account's 30
        assert_problem(login(f"198.51.100.{index}", "wrong password"), 401, "invalid-credentials")
    slowed = assert_problem(login("198.51.100.200", PASSWORD), 429, "login-throttled")
    assert slowed["scope"] == "account" and slowed["limit"] == account_attempts
    assert login("192.0.2.10", PASSWORD).status_code == 200
    assert login("192.0.2.99", PASSWORD).status_code == 429  # a new address waits for the account's window
    clock.now += window_s + 1
    assert login("192.0.2.99", PASSWORD).status_code == 200
    configured = app.state.settings
    assert (configured.login_pair_attempts, configured.login_account_attempts, configured.login_window_s) == (
        pair_attempts, account_attempts, window_s)


def test_under_load_requests_never_deadlock_on_the_connection_pool(world, app):
    """The lab deployment under load (issue #34): more concurrent requests than pooled connections and worker
    threads are all answered, at once. Before, every worker thread ended up waiting in the pool for a
    connection held by a request that was waiting for a worker thread: 30 s of standstill, then 500s."""
    import asyncio

    headers = world.headers("clinician_a")

    async def load(base: str) -> list[int]:
        async with httpx.AsyncClient(base_url=f"{base}{API}", headers=headers, timeout=60) as http:
            answers = await asyncio.gather(*(http.get(path) for _ in range(40)
                                             for path in ("/subjects", "/trials", "/sessions")))
        return [answer.status_code for answer in answers]

    with live_server(app) as base:
        started = time.monotonic()
        statuses = asyncio.run(load(base))
        elapsed_s = time.monotonic() - started
    assert statuses == [200] * 120
    assert elapsed_s < 20, f"120 concurrent requests took {elapsed_s:.1f} s"
