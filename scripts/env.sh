# Source me (bash): `source scripts/env.sh` after `bash scripts/setup.sh`.
# Puts the venv's python3 first on PATH (the nodes' `#!/usr/bin/env python3` must find it, not
# pyenv's), sources the catkin devel space, and keeps ROS logs and test results inside the
# repository's gitignored .ws/ instead of ~/.ros.
_leela_repo="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
if [ ! -f "$_leela_repo/.ws/devel/setup.bash" ]; then
  echo "env.sh: $_leela_repo/.ws/devel/setup.bash missing: run bash scripts/setup.sh first" >&2
  return 1 2>/dev/null || exit 1
fi
# catkin's setup.bash reads unset variables; do not let a caller's `set -u` abort it.
case $- in *u*) _leela_nounset=1; set +u ;; *) _leela_nounset=0 ;; esac
# shellcheck disable=SC1091
source "$_leela_repo/.ws/devel/setup.bash"
[ "$_leela_nounset" = 1 ] && set -u
export PATH="$_leela_repo/.venv/bin:$PATH"
export VIRTUAL_ENV="$_leela_repo/.venv"
export ROS_HOME="$_leela_repo/.ws/ros_home"
export ROS_LOG_DIR="$ROS_HOME/log"
export ROS_PYTHON_VERSION=3
export PYTHONUNBUFFERED=1
export LEELA_REPO="$_leela_repo"
mkdir -p "$ROS_LOG_DIR"
unset _leela_repo _leela_nounset
