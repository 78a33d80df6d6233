"""Tolerances of the unit tests that follow from how a value is computed (imported by the tests;
not a test module itself)."""
import math
import sys

EPS = sys.float_info.epsilon  # 2.2e-16, float64

# An angle that is an acos near 1 - a rotation's angle from (trace(A^T B) - 1) / 2, an axis' tilt
# from one matrix entry - is ill-conditioned at 0: acos(1 - x) ~ sqrt(2 x), so the rounding of the
# cosine, a few eps, becomes an angle of ~sqrt(eps), not ~eps. A rotation compared with itself
# gives 1 - c between 0 and 6 eps (the 3x3 product, the trace and cos/sin of the entries round;
# the worst of 20 000 random rotations here; numpy 1.24's matmul gives 1 eps where numpy 2.x gives
# 0 for the same matrix, i.e. 1.2e-6 deg instead of 0). 16 eps leaves room for other summation
# orders: two equal rotations are less than this apart.
ACOS_ZERO_RAD = math.sqrt(2 * 16 * EPS)          # 8.4e-8 rad
ACOS_ZERO_DEG = math.degrees(ACOS_ZERO_RAD)      # 4.8e-6 deg
