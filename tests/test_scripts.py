"""The development scripts' own behaviour, run in a copy of the repository with the generator stubbed."""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

ROOT = Path(__file__).parents[1]
SCHEMA = Path("frontend/src/api/schema.d.ts")

#: Stands in for ``npx --workspace frontend openapi-typescript openapi.json -o FILE``: writes, in the
#: workspace, the committed client (what the generator gives for an unchanged API).
_FAKE_NPX = """#!/usr/bin/env bash
set -euo pipefail
[ "$1 $2 $3 $4 $5" = "--workspace frontend openapi-typescript openapi.json -o" ]
cp "$COMMITTED" "frontend/$6"
"""


def test_finding_9_an_unchanged_api_leaves_the_client_untouched(tmp_path):
    """``scripts/gen-api-client`` on an unchanged API keeps ``schema.d.ts`` as it is, modification time
    included (it was rewritten each time, so every test run rebuilt frontend/dist), and leaves nothing beside
    it; a changed API replaces it."""
    for path in ("scripts/gen-api-client", SCHEMA):
        (tmp_path / path).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(ROOT / path, tmp_path / path)
    (tmp_path / "scripts/_venv.sh").write_text("")  # the caller's Python environment is already set up
    (tmp_path / "node_modules").mkdir()
    bin_dir = tmp_path / "bin"
    bin_dir.mkdir()
    (bin_dir / "npx").write_text(_FAKE_NPX)
    (bin_dir / "npx").chmod(0o755)
    schema = tmp_path / SCHEMA
    os.utime(schema, (1_000_000_000, 1_000_000_000))
    environment = {**os.environ, "PATH": f"{bin_dir}{os.pathsep}{os.environ['PATH']}",
                   "COMMITTED": str(ROOT / SCHEMA)}

    def generate() -> None:
        subprocess.run(["bash", "scripts/gen-api-client"], cwd=tmp_path, env=environment, check=True,
                       capture_output=True, timeout=300)

    generate()
    assert schema.stat().st_mtime == 1_000_000_000 and schema.read_bytes() == (ROOT / SCHEMA).read_bytes()
    assert sorted(p.name for p in schema.parent.iterdir()) == ["schema.d.ts"]
    schema.write_text("// an older client\n")
    generate()
    assert schema.read_bytes() == (ROOT / SCHEMA).read_bytes()
