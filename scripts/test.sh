#!/usr/bin/env bash
# Runs every check of leela_docking after scripts/setup.sh, one after another, and ends with the
# line "N passed, M failed" (exit 1 on any failure, or when no test ran at all).
#
#   bash scripts/test.sh                 everything below
#   bash scripts/test.sh unit            pytest test/unit with the main venv (ROS visible)
#   bash scripts/test.sh py38            pytest the ROS-free unit tests with Python 3.8
#   bash scripts/test.sh vermin          minimum-Python-version check (3.8) of src nodes bench scripts
#   bash scripts/test.sh lint            catkin_lint and ruff (ruff.toml) over src nodes bench scripts test
#   bash scripts/test.sh ruff            ruff alone
#   bash scripts/test.sh integration     rostest, then integration_pytest
#   bash scripts/test.sh rostest         each test/integration/*.test through rostest
#   bash scripts/test.sh integration_pytest
#                                        pytest test/integration/ros_graph: tests that start a ROS graph of their
#                                        own (roslaunch); not rostest nodes, so not in a *.test file
#   bash scripts/test.sh PATH...         a *.test file through rostest, anything else through pytest
#
# Convention: unit tests that import rospy or generated messages live in test/unit/test_ros_*.py;
# the Python 3.8 stage leaves those out. test/integration/*.py are rostest nodes (each named by a
# *.test file); a test that launches ROS itself goes in test/integration/ros_graph/ instead. Set
# LEELA_ROSTEST_TIMEOUT (s, default 600) to change the time limit of one rostest file (and of the
# integration_pytest stage).
set -uo pipefail

REPO="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$REPO"

bash "$REPO/scripts/setup.sh" || { echo "test: setup failed"; echo "0 passed, 1 failed"; exit 1; }
# shellcheck disable=SC1091
source "$REPO/scripts/env.sh"

RUN_DIR="$REPO/.ws/test_runs/$(date +%Y%m%d-%H%M%S)-$$"
mkdir -p "$RUN_DIR"
# Keep the last 10 runs' logs, and any younger than two hours (another test.sh may still be
# writing into its own: deleting it would fail that run).
ls -1d "$REPO"/.ws/test_runs/*/ 2>/dev/null | head -n -10 | while read -r old; do
  if [ -n "$(find "$old" -maxdepth 0 -mmin +120)" ]; then rm -rf "$old"; fi
done
ROSTEST_TIMEOUT="${LEELA_ROSTEST_TIMEOUT:-600}"
PASSED=0
FAILED=0
SKIPPED=0
FAILED_NAMES=()

note() { printf 'test: %-28s %s\n' "$1" "$2"; }

# count NAME PASSED FAILED SKIPPED: add one stage's counts to the totals.
count() {
  PASSED=$((PASSED + $2)); FAILED=$((FAILED + $3)); SKIPPED=$((SKIPPED + $4))
  if [ "$3" -gt 0 ]; then FAILED_NAMES+=("$1"); fi
}

# junit_counts FILE: "passed failed skipped" from a JUnit XML file (0 0 0 when unreadable).
junit_counts() {
  /usr/bin/python3 - "$1" <<'EOF'
import sys
import xml.etree.ElementTree as ET
try:
    root = ET.parse(sys.argv[1]).getroot()
except Exception:
    print(0, 0, 0)
    sys.exit(0)
suites = [root] if root.tag == "testsuite" else root.findall("testsuite")
tests = failures = skipped = 0
for s in suites:
    tests += int(s.get("tests", 0))
    failures += int(s.get("failures", 0)) + int(s.get("errors", 0))
    skipped += int(s.get("skipped", s.get("skips", 0)))
print(max(tests - failures - skipped, 0), failures, skipped)
EOF
}

# run_pytest NAME CMD...: one pytest run (CMD ends in "-m pytest ARGS"), output in the run dir.
run_pytest() {
  local name="$1"; shift
  local log="$RUN_DIR/$name.log" xml="$RUN_DIR/$name.xml" rc p f s
  "$@" -q -p no:cacheprovider --junitxml="$xml" >"$log" 2>&1
  rc=$?
  read -r p f s < <(junit_counts "$xml")
  if [ "$rc" -eq 5 ]; then
    note "$name" "FAILED: no tests collected"
    f=1
  elif [ "$rc" -ne 0 ] && [ "$f" -eq 0 ]; then
    note "$name" "FAILED: pytest exit code $rc (log: $log)"
    f=1
  else
    note "$name" "$p passed, $f failed, $s skipped"
  fi
  if [ "$f" -gt 0 ]; then tail -n 30 "$log" | sed 's/\x1b\[[0-9;]*m//g; s/^/    /'; fi
  count "$name" "$p" "$f" "$s"
}

stage_unit() {  # [paths...]: pytest with the main venv, ROS and the devel space visible
  if [ "$#" -eq 0 ]; then set -- test/unit; fi
  run_pytest "pytest" "$REPO/.venv/bin/python" -m pytest "$@"
}

stage_py38() {
  if [ ! -x "$REPO/.venv38/bin/python" ]; then
    note "pytest-py38" "SKIPPED: no .venv38 (pyenv Python 3.8.18 missing) - core NOT tested on 3.8"
    return
  fi
  # No ROS environment: only the pure core from src/, as on a machine without catkin.
  run_pytest "pytest-py38" env -u ROS_PACKAGE_PATH -u CMAKE_PREFIX_PATH -u ROS_MASTER_URI \
    PYTHONPATH="$REPO/src" "$REPO/.venv38/bin/python" -m pytest test/unit \
    --ignore-glob='test/unit/test_ros_*.py'
}

stage_vermin() {
  local log="$RUN_DIR/vermin.log" dirs=() d
  for d in src nodes bench scripts; do [ -d "$d" ] && dirs+=("$d"); done
  # --violations: report only what needs a Python newer than 3.8, and exit 1 if anything does.
  if "$REPO/.venv/bin/vermin" -q --target=3.8- --no-tips --violations "${dirs[@]}" \
      >"$log" 2>&1; then
    note "vermin (3.8)" "ok"
    count "vermin" 1 0 0
  else
    note "vermin (3.8)" "FAILED"
    sed 's/^/    /' "$log" | tail -n 30
    count "vermin" 0 1 0
  fi
}

stage_catkin_lint() {
  local log="$RUN_DIR/catkin_lint.log"
  # Inside the workspace, so the package sits in a folder of its own name.
  if (cd "$REPO/.ws/src" && catkin_lint --strict -W1 --pkg leela_docking) >"$log" 2>&1; then
    note "catkin_lint" "ok"
    count "catkin_lint" 1 0 0
  else
    note "catkin_lint" "FAILED"
    sed 's/^/    /' "$log" | tail -n 30
    count "catkin_lint" 0 1 0
  fi
}

stage_ruff() {  # pyflakes and pycodestyle (ruff.toml); nodes/ are named there (no .py suffix)
  local log="$RUN_DIR/ruff.log" dirs=() d
  for d in src nodes bench scripts test; do [ -d "$d" ] && dirs+=("$d"); done
  if "$REPO/.venv/bin/ruff" check --no-fix --output-format concise "${dirs[@]}" >"$log" 2>&1; then
    note "ruff" "ok ($("$REPO/.venv/bin/ruff" check --show-files "${dirs[@]}" | wc -l) files)"
    count "ruff" 1 0 0
  else
    note "ruff" "FAILED"
    sed 's/^/    /' "$log" | tail -n 30
    count "ruff" 0 1 0
  fi
}

stage_lint() { stage_catkin_lint; stage_ruff; }

# run_rostest FILE: one .test file, with its own master on a free port (rostest's default).
run_rostest() {
  local file="$1" name log rc tests errors failures result p f
  name="rostest $(basename "$file")"
  log="$RUN_DIR/rostest-$(basename "$file" .test).log"
  timeout -k 15 "$ROSTEST_TIMEOUT" rostest --results-base-dir "$RUN_DIR/rostest-results" \
    "$REPO/.ws/src/leela_docking/${file#"$REPO"/}" >"$log" 2>&1
  rc=$?
  # The summary rostest prints last, without its colours.
  tests="$(sed 's/\x1b\[[0-9;]*m//g' "$log" | sed -n 's/^ \* TESTS: \([0-9]*\).*/\1/p' | tail -n1)"
  errors="$(sed 's/\x1b\[[0-9;]*m//g' "$log" | sed -n 's/^ \* ERRORS: \([0-9]*\).*/\1/p' | tail -n1)"
  failures="$(sed 's/\x1b\[[0-9;]*m//g' "$log" | sed -n 's/^ \* FAILURES: \([0-9]*\).*/\1/p' | tail -n1)"
  result="$(sed 's/\x1b\[[0-9;]*m//g' "$log" | sed -n 's/^ \* RESULT: \([A-Z]*\).*/\1/p' | tail -n1)"
  tests="${tests:-0}"; errors="${errors:-0}"; failures="${failures:-0}"
  f=$((errors + failures))
  p=$((tests - f)); [ "$p" -lt 0 ] && p=0
  if [ "$rc" -eq 124 ] || [ "$rc" -eq 137 ]; then
    note "$name" "FAILED: timed out after ${ROSTEST_TIMEOUT}s (log: $log)"
    [ "$f" -eq 0 ] && f=1
  elif [ "$rc" -ne 0 ] || [ "$result" != "SUCCESS" ] || [ "$tests" -eq 0 ]; then
    note "$name" "FAILED: $p passed, $f failed, exit code $rc (log: $log)"
    [ "$f" -eq 0 ] && f=1
  else
    note "$name" "$p passed, 0 failed"
  fi
  if [ "$f" -gt 0 ]; then tail -n 30 "$log" | sed 's/\x1b\[[0-9;]*m//g; s/^/    /'; fi
  count "$name" "$p" "$f" 0
}

stage_rostest() {
  local files=() t
  shopt -s nullglob
  files=(test/integration/*.test)
  shopt -u nullglob
  if [ "${#files[@]}" -eq 0 ]; then
    note "rostest" "no test/integration/*.test files"
    return
  fi
  for t in "${files[@]}"; do run_rostest "$t"; done
}

# Tests that start their own roslaunch (and master), run by pytest rather than by rostest.
stage_integration_pytest() {
  run_pytest "integration-pytest" timeout -k 15 "$ROSTEST_TIMEOUT" "$REPO/.venv/bin/python" -m pytest test/integration/ros_graph
}

stage_integration() { stage_rostest; stage_integration_pytest; }

if [ "$#" -eq 0 ]; then set -- unit py38 vermin lint integration; fi
for arg in "$@"; do
  case "$arg" in
    unit) stage_unit ;;
    py38) stage_py38 ;;
    vermin) stage_vermin ;;
    lint) stage_lint ;;
    catkin_lint) stage_catkin_lint ;;
    ruff) stage_ruff ;;
    integration) stage_integration ;;
    rostest) stage_rostest ;;
    integration_pytest|integration-pytest) stage_integration_pytest ;;
    *.test) run_rostest "$arg" ;;
    *)
      if [ -e "${arg%%::*}" ]; then stage_unit "$arg"
      else note "$arg" "FAILED: no such stage or path"; count "$arg" 0 1 0
      fi ;;
  esac
done

if [ "${#FAILED_NAMES[@]}" -gt 0 ]; then
  echo "test: failed: ${FAILED_NAMES[*]} (logs in $RUN_DIR)"
fi
if [ $((PASSED + FAILED)) -eq 0 ]; then
  echo "test: no test ran"
  FAILED=1
fi
summary="$PASSED passed, $FAILED failed"
if [ "$SKIPPED" -gt 0 ]; then summary="$summary, $SKIPPED skipped"; fi
echo "$summary"
[ "$FAILED" -eq 0 ]
