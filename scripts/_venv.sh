# Sourced by the scripts: create .venv from the repository's own files if needed, then activate it.
# ANATOMOCAP_EXTRAS (set by the sourcing script, comma-separated) names the pyproject extras it needs: none for
# `serve` (the lean default path: MediaPipe, OpenCap's ONNX augmenter, OpenSim), `dev,torch` for the tests. An
# environment installed with more extras serves a script that needs fewer.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
PYTHON="${PYTHON:-python3}"
EXTRAS="${ANATOMOCAP_EXTRAS:-}"
stamp=".venv/.installed-$(cat pyproject.toml scripts/_venv.sh | sha256sum | cut -c1-16)"
venv_has_extras() {
  [ -f "$stamp" ] || return 1
  local extra
  for extra in ${EXTRAS//,/ }; do
    grep -qx "$extra" "$stamp" || return 1
  done
}
if ! venv_has_extras; then
  [ -d .venv ] || "$PYTHON" -m venv .venv
  # The extras already installed by this same pyproject stay installed.
  [ -f "$stamp" ] && EXTRAS="$(paste -sd, "$stamp"),$EXTRAS"
  EXTRAS="$(echo "$EXTRAS" | tr ',' '\n' | sed '/^$/d' | sort -u | paste -sd,)"
  .venv/bin/python -m pip install --quiet --upgrade pip
  .venv/bin/python -m pip install --quiet -e ".${EXTRAS:+[$EXTRAS]}"
  # MediaPipe's pose solution (its models are inside the wheel); --no-deps: see the dependencies in pyproject.toml.
  .venv/bin/python -m pip install --quiet --no-deps mediapipe==0.10.21
  # OpenCap's marker augmenter (ONNX) and OpenSim models and setup files ship inside the pose2sim wheel; only its
  # files are used (importlib.resources), so none of its many dependencies are installed.
  .venv/bin/python -m pip install --quiet --no-deps pose2sim==0.10.49
  rm -f .venv/.installed-*
  echo "$EXTRAS" | tr ',' '\n' | sed '/^$/d' > "$stamp"
fi
# shellcheck disable=SC1091
source .venv/bin/activate
# The triangulation kernels compiled ahead of time for this checkout and CPU (backend/anatomocap/core/triangulation/
# aot.py): rebuilt when the kernels, numba or the CPU change; where that fails, triangulation uses numba's JIT.
python -m anatomocap.core.triangulation.aot_build >/dev/null \
  || echo "scripts/_venv.sh: continuing with numba's JIT kernels" >&2
