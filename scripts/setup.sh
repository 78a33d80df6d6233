#!/usr/bin/env bash
# Idempotent set-up of a Debian 12 machine (run as root, or with sudo available) for leela_docking:
#   1. the Debian ROS 1 packages (apt-get only when one is missing),
#   2. .venv   - PyPI packages on the system Python 3 (system site packages, so rospy is visible),
#   3. .venv38 - Python 3.8 from pyenv for the ROS-free core (as on ROS Noetic), if present,
#   4. .ws     - a catkin workspace whose src/leela_docking links to this repository, built with
#                catkin_make (devel space only),
#   5. (only with --bench, as bench/* call it) the bench's peers into .venv.
# Every PyPI package is installed at the exact version of its lock file (requirements*.lock,
# written by scripts/lock.sh from the ranges in requirements*.txt) and checked against it.
# Each stage prints one line; its full log is in .ws/logs/setup-<stage>.log. A re-run with nothing
# changed only compares hash stamps and takes about a second.
set -euo pipefail

WITH_BENCH=0
for arg in "$@"; do
  case "$arg" in
    --bench) WITH_BENCH=1 ;;
    *) echo "usage: bash scripts/setup.sh [--bench]" >&2; exit 2 ;;
  esac
done

REPO="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
WS="$REPO/.ws"
LOGS="$WS/logs"
VENV="$REPO/.venv"
VENV38="$REPO/.venv38"
SYS_PY=/usr/bin/python3
mkdir -p "$LOGS"

APT_PACKAGES=(
  catkin catkin-lint python3-catkin-pkg ros-core-python-dev
  python3-rospy python3-actionlib python3-actionlib-msgs libactionlib-msgs-dev
  python3-tf2-ros
  python3-rostest python3-roslaunch python3-rosmaster python3-rostopic python3-rosnode
  python3-rosparam python3-rosunit
  topic-tools python3-topic-tools
  python3-geometry-msgs libgeometry-msgs-dev python3-nav-msgs libnav-msgs-dev
  python3-sensor-msgs libsensor-msgs-dev python3-std-msgs libstd-msgs-dev
  python3-std-srvs ros-std-srvs    # marker_detector's enable_detections (std_srvs/SetBool)
  python3-visualization-msgs libvisualization-msgs-dev
  python3-move-base-msgs libmove-base-msgs-dev
  python3-diagnostic-updater python3-diagnostic-msgs libdiagnostic-msgs-dev
  ros-message-generation ros-message-runtime python3-genpy python3-genmsg
  ros-robot-state-publisher
  python3-venv python3-pip python3-yaml
  poppler-utils
  cmake make g++ util-linux coreutils
)

# --- helpers ---------------------------------------------------------------------------------
stage() { printf 'setup: %-8s %s\n' "$1" "$2"; }

# run_logged NAME CMD...: run CMD with all output to the stage's log; on failure show its tail.
run_logged() {
  local name="$1"; shift
  local log="$LOGS/setup-$name.log"
  if ! "$@" >>"$log" 2>&1; then
    stage "$name" "FAILED (log: $log)"
    echo "----- last lines of $log -----" >&2
    tail -n 40 "$log" >&2
    exit 1
  fi
}

hash_of() {  # hash of the named files' contents and names (missing files count as empty)
  local f
  for f in "$@"; do
    printf '%s\n' "$f"
    if [ -f "$f" ]; then cat "$f"; fi
  done | sha256sum | cut -d' ' -f1
}

as_root() {
  if [ "$(id -u)" = 0 ]; then "$@"
  elif command -v sudo >/dev/null 2>&1; then sudo "$@"
  else echo "setup: need root (or sudo) to run: $*" >&2; return 1
  fi
}

# One set-up at a time per checkout: other shells may run tests from the same tree.
exec 9>"$WS/.setup.lock"
if ! flock -n 9; then
  stage lock "waiting for another setup.sh in this checkout"
  flock -w 1800 9
fi

# --- 1. apt ------------------------------------------------------------------------------------
missing=()
for p in "${APT_PACKAGES[@]}"; do
  if ! dpkg-query -W -f='${db:Status-Abbrev}' "$p" 2>/dev/null | grep -q '^ii'; then
    missing+=("$p")
  fi
done
if [ "${#missing[@]}" -eq 0 ]; then
  stage apt "ok (${#APT_PACKAGES[@]} packages present)"
else
  : >"$LOGS/setup-apt.log"
  stage apt "installing ${#missing[@]}: ${missing[*]}"
  export DEBIAN_FRONTEND=noninteractive
  run_logged apt as_root apt-get update
  run_logged apt as_root env DEBIAN_FRONTEND=noninteractive \
    apt-get install -y --no-install-recommends "${missing[@]}"
  stage apt "ok (installed ${#missing[@]})"
fi

# --- 2. main venv ------------------------------------------------------------------------------
# Made from the system Python with its site packages: rospy, actionlib and tf2_ros come from
# Debian, the rest from PyPI. Reinstalled only when a requirements or lock file changes.
#
# pip_stage NAME DIR PYTHON STAMP "REQUIREMENTS..." "LOCKS..." [venv options...]: make the venv
# DIR if missing, then pip install -r each requirements file -c each lock file, and check that
# every package they need is installed at its pin (scripts/pins.py; it fails, naming them, when a
# requirement was added without running scripts/lock.sh).
pip_stage() {
  local name="$1" dir="$2" py="$3" stamp="$2/$4" reqs=() locks=() args=() f want; shift 4
  read -r -a reqs <<<"$1"; read -r -a locks <<<"$2"; shift 2
  for f in "${reqs[@]}" "${locks[@]}"; do
    if [ ! -f "$REPO/$f" ]; then stage "$name" "FAILED: $f missing (bash scripts/lock.sh writes the locks)"; exit 1; fi
  done
  want="$(hash_of "${reqs[@]/#/$REPO/}" "${locks[@]/#/$REPO/}" "$REPO/scripts/pins.py"
          "$py" -c 'import sys; print(sys.version)')"
  want="$(printf '%s' "$want" | sha256sum | cut -d' ' -f1)"
  if [ -x "$dir/bin/python" ] && [ -f "$stamp" ] && [ "$(cat "$stamp")" = "$want" ]; then
    stage "$name" "ok ($dir up to date)"
    return
  fi
  : >"$LOGS/setup-$name.log"
  stage "$name" "installing ${reqs[*]} (pinned by ${locks[*]}) into $dir"
  if [ ! -x "$dir/bin/python" ]; then
    run_logged "$name" "$py" -m venv "$@" "$dir"
  fi
  for f in "${reqs[@]}"; do args+=(-r "$REPO/$f"); done
  for f in "${locks[@]}"; do args+=(-c "$REPO/$f"); done
  rm -f "$stamp"
  run_logged "$name" "$dir/bin/python" -m pip install --disable-pip-version-check "${args[@]}"
  args=()
  for f in "${locks[@]}"; do args+=(--lock "$REPO/$f"); done
  run_logged "$name" "$dir/bin/python" "$REPO/scripts/pins.py" check "${args[@]}" "${reqs[@]/#/$REPO/}"
  echo "$want" >"$stamp"
  stage "$name" "ok ($("$dir/bin/python" -c 'import sys; print("Python %d.%d.%d" % sys.version_info[:3])'), as pinned)"
}

pip_stage venv "$VENV" "$SYS_PY" .requirements.sha256 requirements.txt requirements.lock \
  --system-site-packages

# --- 3. Python 3.8 venv (the robots run ROS Noetic on Python 3.8) -----------------------------
PYENV_ROOT_DIR="$(pyenv root 2>/dev/null || echo "${PYENV_ROOT:-$HOME/.pyenv}")"
PY38="$PYENV_ROOT_DIR/versions/3.8.18/bin/python"
if [ -x "$PY38" ]; then
  pip_stage venv38 "$VENV38" "$PY38" .requirements.sha256 requirements-py38.txt requirements-py38.lock
else
  stage venv38 "SKIPPED: no Python 3.8.18 at $PY38 - the core is NOT tested under Python 3.8 here"
fi

# --- 4. catkin workspace -----------------------------------------------------------------------
mkdir -p "$WS/src"
if [ "$(readlink "$WS/src/leela_docking" 2>/dev/null)" != "../.." ]; then
  rm -rf "$WS/src/leela_docking"
  ln -s ../.. "$WS/src/leela_docking"
fi
# The stand-ins of the optional detectors' message packages (apriltag_ros, fiducial_msgs), which
# Debian lacks: test/msg_packages/README.md. Each its own link, as catkin looks for no package
# inside another; links to a stand-in that is gone are removed.
for link in "$WS"/src/*; do
  if [ -L "$link" ] && [[ "$(readlink "$link")" == ../../test/msg_packages/* ]] && [ ! -e "$link" ]; then
    rm -f "$link"
  fi
done
for pkg in "$REPO"/test/msg_packages/*/; do
  name="$(basename "$pkg")"
  [ -f "$pkg/package.xml" ] || continue
  if [ "$(readlink "$WS/src/$name" 2>/dev/null)" != "../../test/msg_packages/$name" ]; then
    rm -rf "$WS/src/$name"
    ln -s "../../test/msg_packages/$name" "$WS/src/$name"
  fi
done
# What the build depends on: manifests, interface files, the node and test lists, the paths.
shopt -s nullglob
inputs=("$REPO/package.xml" "$REPO/CMakeLists.txt" "$REPO/setup.py"
        "$REPO"/msg/*.msg "$REPO"/srv/*.srv "$REPO"/action/*.action
        "$REPO"/test/msg_packages/*/package.xml "$REPO"/test/msg_packages/*/CMakeLists.txt
        "$REPO"/test/msg_packages/*/msg/*.msg "$REPO"/test/msg_packages/*/srv/*.srv)
lists="$(cd "$REPO" && ls -1 nodes test/integration 2>/dev/null || true)"
shopt -u nullglob
want="$( { hash_of "${inputs[@]}"; echo "$lists"; echo "$REPO $VENV"; } | sha256sum | cut -d' ' -f1)"
stamp="$WS/.build.sha256"
if [ -f "$WS/devel/setup.bash" ] && [ -f "$stamp" ] && [ "$(cat "$stamp")" = "$want" ]; then
  stage catkin "ok ($WS/devel up to date)"
else
  : >"$LOGS/setup-catkin.log"
  stage catkin "catkin_make in $WS"
  force=()
  if [ -f "$WS/build/CMakeCache.txt" ]; then force=(--force-cmake); fi
  # PYTHON_EXECUTABLE is the venv's interpreter (itself /usr/bin/python3 with the venv's
  # packages): catkin writes it into the devel-space wrappers of the nodes, which roslaunch finds
  # before nodes/, so the nodes run with the PyPI packages (OpenCV) as well as rospy.
  rm -f "$stamp"
  run_logged catkin env PATH="$VENV/bin:$PATH" catkin_make -C "$WS" "${force[@]}" \
    -DPYTHON_EXECUTABLE="$VENV/bin/python3" -DCATKIN_ENABLE_TESTING=ON
  echo "$want" >"$stamp"
  stage catkin "ok (built $WS/devel)"
fi

# --- 5. the bench's peers (bench/*: bash scripts/setup.sh --bench) -----------------------------
if [ "$WITH_BENCH" = 1 ]; then
  pip_stage bench "$VENV" "$SYS_PY" .bench-requirements.sha256 requirements-bench.txt \
    "requirements.lock requirements-bench.lock"
fi
