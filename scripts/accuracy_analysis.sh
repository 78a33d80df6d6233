#!/usr/bin/env bash
# The detector's accuracy analysis (thesis Table 6.3, Figs 6.7, 6.8, 6.10 on rendered images, or
# on recorded images with known poses). Run from anywhere:
#
#   bash scripts/accuracy_analysis.sh [--out-dir DIR] [--quick] [--docs] [--only range,distance,speed]
#   bash scripts/accuracy_analysis.sh --images FOLDER [--station NAME] [--out-dir DIR]
#
# Default DIR: .ws/accuracy. --docs copies accuracy.md and images/accuracy_*.png into docs/.
# The full run takes about 10 minutes on one core, --quick about one. Options: --help.
set -euo pipefail
REPO="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bash "$REPO/scripts/setup.sh" >&2
export PYTHONPATH="$REPO/src${PYTHONPATH:+:$PYTHONPATH}"
export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MPLBACKEND=Agg
exec "$REPO/.venv/bin/python3" -m leela_docking.analysis.accuracy "$@"
