#!/usr/bin/env bash
# Refreshes the exact pins of every PyPI package (transitive dependencies included) that
# scripts/setup.sh and bench/ install:
#
#   bash scripts/lock.sh          all three lock files
#   bash scripts/lock.sh main     requirements.lock and requirements-bench.lock (.venv, bench/*)
#   bash scripts/lock.sh py38     requirements-py38.lock (.venv38)
#
# Each venv is resolved afresh in a throw-away venv made like setup.sh's (the system Python with
# its site packages for .venv, pyenv's 3.8.18 for .venv38) from the human-edited ranges in
# requirements*.txt, without the old pins: pip takes the newest versions the ranges allow. Then
# scripts/pins.py writes what got installed. requirements-bench.lock holds only what the bench
# adds on top of requirements.lock. Review the diff, run bash scripts/test.sh (setup reinstalls
# the venvs whose lock changed) and commit the lock files with the change that needed them.
set -euo pipefail

REPO="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
SYS_PY=/usr/bin/python3
PYENV_ROOT_DIR="$(pyenv root 2>/dev/null || echo "${PYENV_ROOT:-$HOME/.pyenv}")"
PY38="$PYENV_ROOT_DIR/versions/3.8.18/bin/python"
TMP="$(mktemp -d /tmp/leela_lock.XXXXXX)"
trap 'rm -rf "$TMP"' EXIT
PIP=(-m pip install --disable-pip-version-check -q)

say() { printf 'lock: %s\n' "$*"; }

# header REQUIREMENTS PYTHON CONSTRAINTS: the comment at the top of a lock file.
header() {
  cat <<EOF
# Exact pins for $1 ($("$2" -c 'import sys; print("Python %d.%d.%d" % sys.version_info[:3])')),
# written by \`bash scripts/lock.sh\` - do not edit: change $1 and run it again.
# scripts/setup.sh installs with: pip install -r $1 $3
EOF
}

lock_main() {
  local venv="$TMP/main" py="$TMP/main/bin/python"
  say "resolving requirements.txt in a fresh venv of $SYS_PY (system site packages)"
  "$SYS_PY" -m venv --system-site-packages "$venv"
  "$py" "${PIP[@]}" -r "$REPO/requirements.txt"
  { header requirements.txt "$py" "-c requirements.lock"; "$py" "$REPO/scripts/pins.py" freeze "$REPO/requirements.txt"; } \
    >"$TMP/requirements.lock"
  say "resolving requirements-bench.txt on top of it"
  "$py" "${PIP[@]}" -r "$REPO/requirements-bench.txt" -c "$TMP/requirements.lock"
  { header requirements-bench.txt "$py" "-c requirements.lock -c requirements-bench.lock"
    echo "# Only what the bench adds to requirements.lock (bench/* install into .venv)."
    "$py" "$REPO/scripts/pins.py" freeze --exclude "$TMP/requirements.lock" "$REPO/requirements-bench.txt"
  } >"$TMP/requirements-bench.lock"
  "$py" "$REPO/scripts/pins.py" check --lock "$TMP/requirements.lock" "$REPO/requirements.txt" >/dev/null
  "$py" "$REPO/scripts/pins.py" check --lock "$TMP/requirements.lock" --lock "$TMP/requirements-bench.lock" \
    "$REPO/requirements-bench.txt" >/dev/null
  cp "$TMP/requirements.lock" "$TMP/requirements-bench.lock" "$REPO/"
  say "wrote requirements.lock ($(grep -c '==' "$REPO/requirements.lock") pins), requirements-bench.lock ($(grep -c '==' "$REPO/requirements-bench.lock") pins)"
}

lock_py38() {
  if [ ! -x "$PY38" ]; then
    echo "lock: no Python 3.8.18 at $PY38 (pyenv install 3.8.18): requirements-py38.lock not refreshed" >&2
    return 1
  fi
  local venv="$TMP/py38" py="$TMP/py38/bin/python"
  say "resolving requirements-py38.txt in a fresh venv of $PY38"
  "$PY38" -m venv "$venv"
  "$py" "${PIP[@]}" -r "$REPO/requirements-py38.txt"
  { header requirements-py38.txt "$py" "-c requirements-py38.lock"; "$py" "$REPO/scripts/pins.py" freeze "$REPO/requirements-py38.txt"; } \
    >"$TMP/requirements-py38.lock"
  "$py" "$REPO/scripts/pins.py" check --lock "$TMP/requirements-py38.lock" "$REPO/requirements-py38.txt" >/dev/null
  cp "$TMP/requirements-py38.lock" "$REPO/"
  say "wrote requirements-py38.lock ($(grep -c '==' "$REPO/requirements-py38.lock") pins)"
}

if [ "$#" -eq 0 ]; then set -- main py38; fi
for what in "$@"; do
  case "$what" in
    main) lock_main ;;
    py38) lock_py38 ;;
    *) echo "usage: bash scripts/lock.sh [main] [py38]" >&2; exit 2 ;;
  esac
done
