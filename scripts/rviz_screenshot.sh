#!/usr/bin/env bash
# Runs the simulation with rviz on a virtual screen (Xvfb, software OpenGL) and saves a
# screenshot of the docking in progress:  bash scripts/rviz_screenshot.sh [OUT.png] [WAIT_S] [ARG:=VALUE ...]
# Any ARG:=VALUE after WAIT_S goes to leela_docking_simulation.launch after the defaults below (the
# last value wins), e.g. the two robots in config/leela_docking_fleet.rviz, both docked at 50 s:
#   bash scripts/rviz_screenshot.sh docs/images/rviz_two_robots.png 50 robots:=2 real_time_factor:=4.0 charge_time:=600
# Installs rviz, xvfb, x11-apps (xwd) and imagemagick when missing (Debian 12, as root).
set -euo pipefail
REPO="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
OUT="${1:-$REPO/docs/images/rviz_docking.png}"
WAIT="${2:-14}"
missing=()
for p in rviz xvfb x11-apps imagemagick; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ "${#missing[@]}" -gt 0 ]; then
  echo "rviz_screenshot: installing ${missing[*]}"
  apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
fi
bash "$REPO/scripts/setup.sh"
# shellcheck disable=SC1091
source "$REPO/scripts/env.sh"
DISPLAY_NUM=:$((90 + RANDOM % 9))
Xvfb "$DISPLAY_NUM" -screen 0 1280x800x24 >/dev/null 2>&1 &
XVFB=$!
PORT="$(/usr/bin/python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')"
export DISPLAY="$DISPLAY_NUM" LIBGL_ALWAYS_SOFTWARE=1 ROS_MASTER_URI="http://127.0.0.1:$PORT"
roslaunch -p "$PORT" leela_docking leela_docking_simulation.launch rviz:=true headless:=true \
  cycles:=1 real_time_factor:=1.0 "${@:3}" >"$ROS_LOG_DIR/rviz_screenshot.log" 2>&1 &
LAUNCH=$!
trap 'kill $LAUNCH 2>/dev/null; sleep 2; kill $XVFB 2>/dev/null' EXIT
sleep "$WAIT"
mkdir -p "$(dirname "$OUT")"
xwd -root -silent -display "$DISPLAY_NUM" | convert xwd:- "$OUT"
echo "rviz_screenshot: wrote $OUT"
