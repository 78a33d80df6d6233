"""The thesis' own numbers (chapter 6), to compare with: Table 6.3 and the statements about
Figs 6.7, 6.8 and 6.10 (SPEC 3). Distances in metres, marker sides in metres.

Table 6.3 was an orientational measurement ("orientační měření") on the real webcam: d_min is
where the detector detects the marker "periodically", d_max where it detects it in about 50 % of
the frames (thesis 6.1.5).
"""
from __future__ import annotations

from typing import Dict, Tuple

# marker side h (m) -> (d_min, d_max) (m), Table 6.3
TABLE_6_3_ALVAR: Dict[float, Tuple[float, float]] = {
    0.030: (0.045, 1.65), 0.035: (0.055, 1.75), 0.040: (0.063, 2.08), 0.050: (0.075, 2.50),
    0.060: (0.090, 3.06), 0.070: (0.105, 3.71), 0.080: (0.119, 4.30), 0.100: (0.148, 5.36),
}
TABLE_6_3_APRILTAG: Dict[float, Tuple[float, float]] = {
    0.030: (0.043, 1.63), 0.035: (0.050, 1.75), 0.040: (0.057, 2.17), 0.050: (0.075, 2.65),
    0.060: (0.089, 3.33), 0.070: (0.103, 3.86), 0.080: (0.116, 4.33), 0.100: (0.140, 5.28),
}
# The sizes the analysis measures (SPEC 6 / the issue): 30, 40, 50, 60, 80, 100 mm.
TABLE_SIZES = (0.030, 0.040, 0.050, 0.060, 0.080, 0.100)

# Fig 6.7 (d = 0.2-2 m, straight on): distance error < 1 cm under 1 m.
FIG_6_7_MAX_ERROR_BELOW_1M = 0.01          # m
# Fig 6.8: orientation error about 5 deg near, more than 10 deg far.
FIG_6_8_NEAR_ERROR_DEG = 5.0
FIG_6_8_FAR_ERROR_DEG = 10.0
# Fig 6.10: detection degrades above this camera angular speed.
FIG_6_10_LIMIT = 0.15                      # rad/s
# The thesis' camera: 720p webcam at 14 Hz (SPEC 3).
FRAME_RATE = 14.0                          # Hz


def alvar_range(size: float) -> Tuple[float, float]:
    """Table 6.3's Alvar (d_min, d_max) for a marker side ``size`` (m); nan, nan if not listed."""
    return _lookup(TABLE_6_3_ALVAR, size)


def apriltag_range(size: float) -> Tuple[float, float]:
    """Table 6.3's AprilTag (d_min, d_max) for a marker side ``size`` (m); nan, nan if not listed."""
    return _lookup(TABLE_6_3_APRILTAG, size)


def _lookup(table, size):
    for h, v in table.items():
        if abs(h - size) < 1e-6:
            return v
    return float("nan"), float("nan")
