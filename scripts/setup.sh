#!/usr/bin/env bash
# Set up curriculum-rl in ./.venv: PyTorch first (a pinned CPU build where one is on disk), then
# the project with its development extras and the example task plugin. Idempotent.
set -euo pipefail
cd "$(dirname "$0")/.."

PYTHON=${PYTHON:-python3}
TORCH_SPEC=${TORCH_SPEC:-torch==2.13.0}

"$PYTHON" - <<'PY'
import sys
if sys.version_info < (3, 10):
    sys.exit(f"curriculum-rl needs Python >= 3.10, this is {sys.version.split()[0]}")
PY

[ -x .venv/bin/python ] || "$PYTHON" -m venv .venv
.venv/bin/python -m pip install -q --upgrade pip
# Torch before anything that depends on it, or pip may pull a multi-GB CUDA build.
.venv/bin/python -m pip install -q "$TORCH_SPEC"
.venv/bin/python -m pip install -q -e ".[dev]" -e examples/pointmass -e examples/gym_pendulum

# Offscreen rendering (evaluation videos) needs OSMesa; install it where we may.
if ! ldconfig -p 2>/dev/null | grep -q libOSMesa; then
    if command -v apt-get >/dev/null && [ "$(id -u)" = 0 ]; then
        (apt-get install -y -q libosmesa6 >/dev/null 2>&1 ||
         (apt-get update -q >/dev/null 2>&1 && apt-get install -y -q libosmesa6 >/dev/null 2>&1)) ||
            echo "note: could not install libosmesa6; videos (MUJOCO_GL=osmesa) will be unavailable"
    else
        echo "note: libOSMesa not found; install libosmesa6 for evaluation videos (MUJOCO_GL=osmesa)"
    fi
fi
echo "curriculum-rl is set up in .venv"
