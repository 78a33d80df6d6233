#!/usr/bin/env bash
# Writes a station's markers as PDF and PNG at exact physical size, to print at 100 % / actual
# size (src/leela_docking/tools/marker_sheet.py). Run from anywhere after `bash scripts/setup.sh`:
#   bash scripts/marker_sheet.sh [--station room301] [--stations-file config/stations.yaml]
#                                [--page A4] [--orientation auto] [--dpi 600] [--out-dir DIR]
# Writes DIR/marker_sheet_<station>.pdf and .png (DIR defaults to the current directory);
# --help lists every option.
set -euo pipefail

REPO="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
PY="$REPO/.venv/bin/python3"
if [ ! -x "$PY" ]; then
  echo "marker_sheet: $PY missing: run bash scripts/setup.sh first" >&2
  exit 1
fi
PYTHONPATH="$REPO/src${PYTHONPATH:+:$PYTHONPATH}" exec "$PY" -m leela_docking.tools.marker_sheet "$@"
