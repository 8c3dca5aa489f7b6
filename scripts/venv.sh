# Sourced by scripts/run and scripts/test: create or refresh .venv from the pinned requirements.
# Idempotent: pip runs only when requirements.txt, setup.py, setup.cfg or the Python changed.
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
VENV="${ASRC_VENV:-$ROOT/.venv}"

# DDS discovery stays on this machine unless the user says otherwise.
export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"

pick_python() {
  for py in python3.11 python3.12 python3.10 python3; do
    if command -v "$py" >/dev/null 2>&1 &&
       "$py" -c 'import sys; sys.exit(not (3, 10) <= sys.version_info[:2] <= (3, 12))'; then
      echo "$py"; return 0
    fi
  done
  echo "asrc_ros: error: need Python 3.10, 3.11 or 3.12 (the ROS 2 Jazzy wheels exist for these)" >&2
  return 1
}

if [ ! -x "$VENV/bin/python" ]; then
  PY="$(pick_python)"
  echo "asrc_ros: creating $VENV with $("$PY" --version)" >&2
  "$PY" -m venv "$VENV" || {
    echo "asrc_ros: error: '$PY -m venv' failed; on Debian/Ubuntu: apt-get install python3-venv" >&2
    exit 1
  }
fi

STAMP="$VENV/.asrc_ros-stamp"
WANT="$(cat "$ROOT/requirements.txt" "$ROOT/setup.py" "$ROOT/setup.cfg" | sha256sum | cut -d' ' -f1)-$("$VENV/bin/python" -VV | sha256sum | cut -c1-16)"
if [ "$(cat "$STAMP" 2>/dev/null || true)" != "$WANT" ] || [ ! -x "$VENV/bin/asrc_run" ]; then
  echo "asrc_ros: installing pinned requirements into $VENV" >&2
  "$VENV/bin/python" -m pip install --quiet --disable-pip-version-check -r "$ROOT/requirements.txt"
  "$VENV/bin/python" -m pip install --quiet --disable-pip-version-check --no-deps \
    --no-build-isolation -e "$ROOT"
  echo "$WANT" > "$STAMP"
fi
# the kernels built ahead of time for their current source (core/kernels/aot.py: about a minute once,
# then a check of a fraction of a second), so that no process pays numba's start
ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST "$VENV/bin/python" -m asrc_ros.core.loop.prebuild >&2
# the package's bytecode: pip compiles what it installs, but not an editable install, and with
# PYTHONDONTWRITEBYTECODE=1 (common in containers) every command would compile it again
"$VENV/bin/python" -m compileall -q -j 0 "$ROOT/asrc_ros" >/dev/null
# The editable install puts no data files under the prefix: lay out what `ros2 run` and
# `ros2 launch` look for (the ament index marker, share/asrc_ros, lib/asrc_ros), pointing
# into this checkout so that edits show at once.
SHARE="$VENV/share"
mkdir -p "$SHARE/ament_index/resource_index/packages" "$SHARE/asrc_ros" "$VENV/lib/asrc_ros"
: > "$SHARE/ament_index/resource_index/packages/asrc_ros"
ln -sfn "$ROOT/package.xml" "$SHARE/asrc_ros/package.xml"
for dir in config launch; do            # real folders: ros2 launch does not walk into links
  [ -L "$SHARE/asrc_ros/$dir" ] && rm "$SHARE/asrc_ros/$dir"
  mkdir -p "$SHARE/asrc_ros/$dir"
  find "$SHARE/asrc_ros/$dir" -maxdepth 1 -type l -delete
  for f in "$ROOT/$dir"/*; do
    [ -f "$f" ] && ln -sfn "$f" "$SHARE/asrc_ros/$dir/$(basename "$f")"
  done
done
for exe in "$ROOT"/resource/exec/*; do
  ln -sfn "$exe" "$VENV/lib/asrc_ros/$(basename "$exe")"
done
PYTHON="$VENV/bin/python"
export PATH="$VENV/bin:$PATH"
# ... and on loopback alone: under LOCALHOST, the package's Fast DDS profile (asrc_ros/dds.py),
# exported for the ros2 commands too (our own processes set it up by themselves)
eval "$(PYTHONPATH="$ROOT${PYTHONPATH:+:$PYTHONPATH}" "$PYTHON" -c 'from asrc_ros.dds import main; main()')"
