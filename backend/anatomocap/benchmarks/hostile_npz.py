"""Memory of the API process while it refuses a hostile detections ``.npz`` (issue 16, finding 1).

A "zip bomb" npz: one ``keypoints.npy`` member of zeros, deflated about 1000:1, so a 20 MB upload declares
about 20 GiB. The benchmark serves the app in a child process (``anatomocap serve``'s API on SQLite), uploads
the file as a clinician and samples the child's resident memory (``/proc/PID/status`` VmRSS) every 10 ms
from before the upload until the answer; it prints the baseline, the peak and the answer.

    python -m anatomocap.benchmarks.hostile_npz [--megabytes 20] [--record]

:func:`write_zeros_npz` builds such a file in well under a second per GiB: a deflate block of 16 MiB of zeros
ends with a full flush (byte-aligned, no back references across it), so the same compressed block is
written again and again; the CRC-32 of the zeros is computed once per block size and combined
(``crc32_combine`` of zlib, written out here because Python's ``zlib`` lacks it).
"""

from __future__ import annotations

import argparse
import io
import math
import os
import struct
import zipfile
import zlib
from pathlib import Path

import numpy as np
import numpy.lib.format as npy_format

_BLOCK_BYTES = 16 << 20
_CRC_POLY = 0xEDB88320


def _gf2_times(matrix: list[int], vector: int) -> int:
    total, row = 0, 0
    while vector:
        if vector & 1:
            total ^= matrix[row]
        vector >>= 1
        row += 1
    return total


def _gf2_square(matrix: list[int]) -> list[int]:
    return [_gf2_times(matrix, matrix[n]) for n in range(32)]


def crc32_combine(crc1: int, crc2: int, len2: int) -> int:
    """CRC-32 of A ‖ B from crc(A), crc(B) and len(B) (zlib's ``crc32_combine``, same algorithm)."""
    if len2 <= 0:
        return crc1
    odd = [_CRC_POLY] + [1 << n for n in range(31)]
    even = _gf2_square(odd)
    odd = _gf2_square(even)
    while True:
        even = _gf2_square(odd)
        if len2 & 1:
            crc1 = _gf2_times(even, crc1)
        len2 >>= 1
        if not len2:
            break
        odd = _gf2_square(even)
        if len2 & 1:
            crc1 = _gf2_times(odd, crc1)
        len2 >>= 1
        if not len2:
            break
    return crc1 ^ crc2


def write_zeros_npz(path: Path, name: str, shape: tuple[int, ...], dtype: str = "<f4") -> int:
    """Write an ``.npz`` with one honest ``name.npy`` member of zeros (zip64, deflated); returns its size.

    Every field is true (sizes, CRC), so numpy reads it back as an array of ``shape`` of zeros.
    """
    header = io.BytesIO()
    npy_format.write_array_header_1_0(header, {"descr": dtype, "fortran_order": False, "shape": shape})
    head = header.getvalue()
    data_bytes = math.prod(shape) * np.dtype(dtype).itemsize
    compressor = zlib.compressobj(9, zlib.DEFLATED, -15)
    prefix = compressor.compress(head) + compressor.flush(zlib.Z_FULL_FLUSH)
    block = compressor.compress(bytes(_BLOCK_BYTES)) + compressor.flush(zlib.Z_FULL_FLUSH)
    n_blocks, rest = divmod(data_bytes, _BLOCK_BYTES)
    suffix = compressor.compress(bytes(rest)) + compressor.flush()
    crc = zlib.crc32(head)
    run_crc, run_len, count = zlib.crc32(bytes(_BLOCK_BYTES)), _BLOCK_BYTES, n_blocks
    while count:  # the CRC of n_blocks blocks of zeros, by doubling
        if count & 1:
            crc = crc32_combine(crc, run_crc, run_len)
        run_crc, run_len = crc32_combine(run_crc, run_crc, run_len), run_len * 2
        count >>= 1
    crc = crc32_combine(crc, zlib.crc32(bytes(rest)), rest)
    uncompressed = len(head) + data_bytes
    compressed = len(prefix) + len(block) * n_blocks + len(suffix)
    member = f"{name}.npy".encode()
    zip64 = struct.pack("<HHQQ", 1, 16, uncompressed, compressed)
    local = struct.pack("<IHHHHHIIIHH", 0x04034B50, 45, 0, 8, 0, 0x21, crc, 0xFFFFFFFF, 0xFFFFFFFF,
                        len(member), len(zip64)) + member + zip64
    with open(path, "wb") as out:
        out.write(local)
        out.write(prefix)
        for _ in range(n_blocks):
            out.write(block)
        out.write(suffix)
        directory_offset = out.tell()
        central = struct.pack("<IHHHHHHIIIHHHHHII", 0x02014B50, 45, 45, 0, 8, 0, 0x21, crc, 0xFFFFFFFF,
                              0xFFFFFFFF, len(member), len(zip64), 0, 0, 0, 0, 0) + member + zip64
        out.write(central)
        end64_offset = out.tell()
        out.write(struct.pack("<IQHHIIQQQQ", 0x06064B50, 44, 45, 45, 0, 0, 1, 1, len(central), directory_offset))
        out.write(struct.pack("<IIQI", 0x07064B50, 0, end64_offset, 1))
        out.write(struct.pack("<IHHHHIIH", 0x06054B50, 0, 0, 1, 1, len(central), directory_offset, 0))
        return out.tell()


def write_detections_bomb(path: Path, shape: tuple[int, int, int, int]) -> int:
    """A detections ``.npz`` that keeps the contract: ``keypoints`` of ``shape`` (C, F, K, 3) of deflated
    zeros, and true camera names, keypoint names and frame rate. Returns the file's size."""
    write_zeros_npz(path, "keypoints", shape)
    small = {"camera_names": np.array([f"cam_{i:02d}" for i in range(1, shape[0] + 1)]),
             "keypoint_names": np.array([f"kp{i}" for i in range(shape[2])]), "frame_rate": np.float64(50.0)}
    with zipfile.ZipFile(path, "a") as archive:
        for name, array in small.items():
            with archive.open(f"{name}.npy", "w") as member:
                npy_format.write_array(member, array)
    return path.stat().st_size


def write_directory_bomb(path: Path, n_entries: int) -> int:
    """A zip whose central directory lists ``n_entries`` entries, all the same stored one-byte member
    ``a.npy`` (51 bytes each in the directory): cheap to send, costly to open with
    ``zipfile``, which makes an object of every entry. Returns the file's size."""
    name, data = b"a.npy", b"x"
    crc = zlib.crc32(data)
    local = struct.pack("<IHHHHHIIIHH", 0x04034B50, 20, 0, 0, 0, 0, crc, 1, 1, len(name), 0) + name + data
    entry = struct.pack("<IHHHHHHIIIHHHHHII", 0x02014B50, 20, 20, 0, 0, 0, 0, crc, 1, 1, len(name), 0, 0, 0, 0,
                        0, 0) + name
    count = min(n_entries, 0xFFFF)
    with open(path, "wb") as out:
        out.write(local)
        out.write(entry * n_entries)
        out.write(struct.pack("<IHHHHIIH", 0x06054B50, 0, 0, count, count, len(entry) * n_entries, len(local),
                              0))
        return out.tell()


def hostile_detections(path: Path, megabytes: float) -> tuple[int, int]:
    """A detections bomb of about ``megabytes`` MB: keypoints (8, F, 40, 3) of zeros; returns
    (file bytes, declared unpacked bytes)."""
    frames = int(megabytes * 1e6 * 1032 / (8 * 40 * 3 * 4))
    shape = (8, frames, 40, 3)
    return write_detections_bomb(path, shape), math.prod(shape) * 4


def _prepare(data_dir: Path) -> tuple[Path, list[str], str]:
    """A migrated SQLite database with a lab, its manager and clinician; the SIMULATED procedural scene's
    calibration (4 cameras) to make a trial on. Returns the calibration file, its cameras and the users'
    password."""
    import secrets

    from anatomocap.db.enums import Role
    from anatomocap.db.migrate import upgrade_database
    from anatomocap.db.session import Database
    from anatomocap.pipeline.simulate import PROCEDURAL, simulate_scene_from, write_scene
    from anatomocap.services import labs, users
    from anatomocap.services.auth import Passwords
    from anatomocap.settings import Settings

    settings = Settings(data_dir=data_dir)
    upgrade_database(settings.database_url)
    database = Database.from_settings(settings)
    password = secrets.token_urlsafe(16)
    passwords = Passwords(1, 8, 1)
    try:
        with database.sessions() as db:
            lab = labs.create_lab(db, None, "hostile-upload lab").id
            for name, role in (("manager", Role.lab_manager), ("clinician", Role.clinician)):
                users.create_user(db, passwords, None, username=name, password=password, role=role, lab_id=lab)
    finally:
        database.dispose()
    scene = simulate_scene_from(PROCEDURAL, n_cameras=4, seed=3)
    files = write_scene(scene, data_dir.parent / "scene", {"source": PROCEDURAL, "cameras": 4, "seed": 3})
    return files.calibration, list(scene.rig.names), password


def _make_trial(http, base: str, calibration: Path, cameras: list[str], password: str) -> tuple[int, dict[str, str]]:
    def token(user: str) -> dict[str, str]:
        answer = http.post(f"{base}/auth/token", data={"username": user, "password": password})
        return {"Authorization": f"Bearer {answer.raise_for_status().json()['access_token']}"}

    manager, clinician = token("manager"), token("clinician")

    def made(answer) -> dict:
        return answer.raise_for_status().json()

    subject = made(http.post(f"{base}/subjects", json={"code": "H01"}, headers=clinician))
    session = made(http.post(f"{base}/sessions", json={"subject_id": subject["id"], "date": "2024-03-04"},
                             headers=clinician))
    rig = made(http.post(f"{base}/rigs", json={"name": "ring", "cameras": cameras}, headers=manager))
    calib = made(http.post(f"{base}/calibrations", data={"rig_id": str(rig["id"])}, headers=manager,
                           files={"file": ("calib.toml", calibration.read_bytes(), "application/toml")}))
    made(http.post(f"{base}/calibrations/{calib['id']}/activate", headers=manager))
    trial = made(http.post(f"{base}/trials", headers=clinician, json={
        "session_id": session["id"], "rig_id": rig["id"], "kind": "dynamic", "name": "hostile"}))
    return trial["id"], clinician


def measure(megabytes: float, workdir: Path) -> dict:
    """Serve the API (uvicorn, ``anatomocap.api.app:asgi_app``) in a child process, refuse a ``megabytes`` MB
    hostile npz from a clinician, and sample the child's resident memory every 10 ms meanwhile."""
    import socket
    import subprocess
    import sys
    import time

    import httpx

    from anatomocap.benchmarks.memory import PeakRss

    bomb = workdir / "bomb.npz"
    file_bytes, declared = hostile_detections(bomb, megabytes)
    data_dir = workdir / "data"
    calibration, cameras, password = _prepare(data_dir)
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    env = os.environ | {"ANATOMOCAP_DATA_DIR": str(data_dir), "ANATOMOCAP_ARGON2_MEMORY_KIB": "8",
                        "ANATOMOCAP_ARGON2_TIME_COST": "1", "ANATOMOCAP_ARGON2_PARALLELISM": "1"}
    server = subprocess.Popen([sys.executable, "-m", "uvicorn", "--factory", "anatomocap.api.app:asgi_app",
                               "--no-server-header", "--no-proxy-headers", "--host", "127.0.0.1",
                                  "--port", str(port), "--log-level", "warning"], env=env)
    base = f"http://127.0.0.1:{port}/api/v1"
    try:
        with httpx.Client(timeout=120) as http:
            deadline = time.monotonic() + 60
            while True:
                try:
                    if http.get(f"{base}/health").status_code == 200:
                        break
                except httpx.TransportError:
                    pass
                if time.monotonic() > deadline or server.poll() is not None:
                    raise SystemExit("the API did not start")
                time.sleep(0.2)
            trial_id, clinician = _make_trial(http, base, calibration, cameras, password)
            time.sleep(0.5)
            with PeakRss(server.pid) as memory, open(bomb, "rb") as body:
                answer = http.put(f"{base}/trials/{trial_id}/detections", content=body,
                                  headers=clinician | {"Content-Type": "application/octet-stream"})
                time.sleep(0.2)
            stored = http.get(f"{base}/trials/{trial_id}/inputs", headers=clinician).json()
    finally:
        server.terminate()
        server.wait(timeout=30)
    return {"file_mb": file_bytes / 1e6, "declared_gib": declared / (1 << 30), "status": answer.status_code,
            "type": answer.json().get("type"), "baseline_mib": memory.baseline_mib,
            "peak_above_baseline_mib": memory.above_baseline_mib,
            "detections_stored": stored.get("detections") is not None}


def main(argv: list[str] | None = None) -> None:
    import tempfile

    from anatomocap.benchmarks.record import machine_description, record_section, today

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--megabytes", type=float, default=20.0)
    parser.add_argument("--record", action="store_true", help="rewrite this section of docs/benchmarks.md")
    args = parser.parse_args(argv)
    load = os.getloadavg()
    with tempfile.TemporaryDirectory(prefix="hostile-npz-") as tmp:
        figures = measure(args.megabytes, Path(tmp))
    lines = [
        "## Hostile detections .npz: API memory while it is refused",
        "",
        f"Produced by `python -m anatomocap.benchmarks.hostile_npz --megabytes {args.megabytes:g}` on {today()}. "
        f"Machine: {machine_description()}; load average {load[0]:.2f} {load[1]:.2f} {load[2]:.2f} at the start "
        "(the machine is shared).",
        "",
        f"- hostile detections .npz: {figures['file_mb']:.1f} MB on the wire, declaring "
        f"{figures['declared_gib']:.1f} GiB of float32 zeros (8 × F × 40 × 3)",
        f"- answer: {figures['status']} `{figures['type']}`; detections stored afterwards: "
        f"{figures['detections_stored']}",
        f"- API process resident memory: baseline {figures['baseline_mib']:.0f} MiB, peak "
        f"{figures['peak_above_baseline_mib']:+.1f} MiB above it while the upload was received and refused "
        "(goal: < 100 MiB)",
    ]
    print("\n".join(lines))
    if args.record:
        record_section("hostile-npz", "\n".join(lines))


if __name__ == "__main__":
    main()
