#!/usr/bin/env bash
# Create (or refresh) .venv with the pinned ROS 2 Jazzy wheels, numpy, scipy, the test
# tools and latent_control itself (editable). Idempotent: a stamp file holding the hash
# of setup.py and this script skips the install when nothing changed.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
VENV="${LATENT_CONTROL_VENV:-$ROOT/.venv}"
PYTHON="${PYTHON:-python3}"
EXTRAS="${LATENT_CONTROL_EXTRAS:-wheels,test}"
STAMP="$VENV/.latent_control_stamp"
HASH="$(cat "$ROOT/setup.py" "$ROOT/pyproject.toml" "$ROOT/scripts/setup_env.sh" | sha256sum | cut -c1-16)-$EXTRAS"

if [ -x "$VENV/bin/python" ] && [ -f "$STAMP" ] && [ "$(cat "$STAMP")" = "$HASH" ]; then
  exit 0
fi
echo "[setup_env] preparing $VENV (extras: $EXTRAS)"
if [ ! -x "$VENV/bin/python" ]; then
  "$PYTHON" -m venv "$VENV"
fi
# setuptools 68.1.2: colcon-core 0.21.3 needs < 80, and >= 72 makes colcon test run nothing.
pip_quiet() {
  # pip warns about every unreachable find-links location here; keep its real messages.
  local status=0
  "$VENV/bin/python" -m pip install -q --disable-pip-version-check "$@" > "$VENV/pip.log" 2>&1 \
    || status=$?
  grep -v "is ignored: it is neither a file nor a directory" "$VENV/pip.log" || true
  return $status
}
pip_quiet 'setuptools==68.1.2' 'wheel==0.42.0'
# --no-build-isolation: build with the pinned setuptools above (PEP 660 editable install,
# console scripts in .venv/bin) instead of downloading the newest one.
pip_quiet --no-build-isolation -e "$ROOT[$EXTRAS]"
"$VENV/bin/python" -c 'import rclpy, numpy, scipy, latent_control' \
  || { echo "[setup_env] import check failed" >&2; exit 1; }
for exe in sim_driver recorder model policy model_policy demonstrator latent-control-demo; do
  [ -x "$VENV/bin/$exe" ] || { echo "[setup_env] console script $exe missing" >&2; exit 1; }
done
echo "$HASH" > "$STAMP"
echo "[setup_env] ready"
