"""The reference study's reported values, each with where in the paper it comes from.

Sensors 2020, 20, 4468 (*Hybrid reinforcement learning for a NAO robot on an oscillating
platform*), Section 4 and Table 1. The paper reports its figures as plots and a few numbers in
the text; only the numbers it states are here, never values read off a plot.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class PaperValue:
    """One number the paper reports: value, unit ("" for a fraction or a count), source."""

    value: float
    unit: str
    where: str
    note: str = ""


# ---- the trained hybrid controller (HGP + DQN(λ)), the paper's "our method" -----------------
COP_ERROR_M = PaperValue(
    0.0125,
    "m",
    "Table 1 (ZMP error, our method); Sec. 4.2: 'The average CoP error of our work was 0.0125 m'",
    "from the learning experiments of Figs. 4-5 (f_x = f_y = 0.0333 Hz, 20 deg), "
    "measured CoP; the paper does not say whether it is the error at ±30 deg",
)
SUCCESS_RATE_30DEG = PaperValue(1.0, "", "Table 1: success rate (0.0333 Hz, ±30 deg) 100 %")
MAX_ANGLE_DEG = PaperValue(38.0, "deg", "Table 1: maximum angle ±38 deg")
TABLE1_MAX_FREQUENCY_HZ = PaperValue(
    0.0333, "Hz", "Table 1: maximum frequency 0.0333 Hz", "the training frequency of Fig. 4"
)
PLATFORM_DOF = PaperValue(2, "", "Table 1: DoF of the platform 2")
BANDWIDTH_FY_MAX_HZ = PaperValue(
    0.25, "Hz", "Sec. 4.2 on Fig. 8: 'The maximum f_y was 0.25 Hz' (100 % success)"
)
BANDWIDTH_FX_MAX_HZ = PaperValue(
    0.21, "Hz", "Sec. 4.2 on Fig. 8: 'while the maximum f_x was 0.21 Hz' (100 % success)"
)
BANDWIDTH_FY_AT_FX_0_1_HZ = PaperValue(
    0.009,
    "Hz",
    "Sec. 4.2 on Fig. 8: 'With the increase of f_x, from 0 to 0.1 Hz, the f_y was decreased "
    "significantly from 0.25 to 0.009 Hz, after which it gradually reduced to zero'",
    "the largest f_y with 100 % success at f_x = 0.1 Hz",
)
BANDWIDTH_FX_AT_FY_0_009_HZ = PaperValue(
    0.1, "Hz", "Sec. 4.2 on Fig. 8: the f_x at which the 100 % area's f_y has fallen to 0.009 Hz"
)


@dataclass(frozen=True)
class PaperCurve:
    """A curve the paper describes in words: its stated points, in order, joined by lines."""

    points: tuple[tuple[float, float], ...]
    unit: str
    where: str
    note: str = ""


# The border of Fig. 8's 100 % area (its "red area") as (f_x, f_y) points from the text: f_y
# 0.25 Hz at f_x = 0, 0.009 Hz at f_x = 0.1 Hz, then "gradually reduced to zero" by the
# largest f_x, 0.21 Hz. Between these points the text says nothing: they are joined by lines.
BANDWIDTH_FULL_BOUNDARY = PaperCurve(
    (
        (0.0, BANDWIDTH_FY_MAX_HZ.value),
        (BANDWIDTH_FX_AT_FY_0_009_HZ.value, BANDWIDTH_FY_AT_FX_0_1_HZ.value),
        (BANDWIDTH_FX_MAX_HZ.value, 0.0),
    ),
    "Hz",
    "Sec. 4.2 on Fig. 8: 'The maximum f_y was 0.25 Hz, while the maximum f_x was 0.21 Hz ... "
    "With the increase of f_x, from 0 to 0.1 Hz, the f_y was decreased significantly from "
    "0.25 to 0.009 Hz, after which it gradually reduced to zero'",
    "(f_x, f_y) points of the 100 % area's border read from the text, not off the plot; the "
    "curve between them is not stated and is drawn as straight lines",
)
MAX_PITCH_DEG = PaperValue(
    38.0, "deg", "Sec. 4.2 on Fig. 9a,b: m_y 'reaches 38 deg if both frequencies are small'"
)
MAX_ROLL_DEG = PaperValue(
    32.0, "deg", "Sec. 4.2 on Fig. 9c,d: 'm_x equals to 32 deg for small frequencies'"
)
MIN_PITCH_DEG = PaperValue(13.0, "deg", "Sec. 4.2 on Fig. 9: 'm_y reduces smoothly to 13 deg'")
MIN_ROLL_DEG = PaperValue(10.5, "deg", "Sec. 4.2 on Fig. 9: m_x 'reduced to 10.5 deg at an end'")
FIG6_FALL_ABOVE_HZ = PaperValue(
    0.0588,
    "Hz",
    "Sec. 4.2 on Fig. 6: 'The robot fell down if the frequency of the platform was larger "
    "than 0.0588 Hz'",
)

# ---- Wu's method [21], as the paper's Table 1 quotes it (a 1-DoF platform) ------------------
WU_COP_ERROR_M = PaperValue(0.025, "m", "Table 1 (ZMP error, Wu's method)")
WU_SUCCESS_RATE_30DEG = PaperValue(0.82, "", "Table 1: success rate (0.0333 Hz, ±30 deg) 82 %")
WU_MAX_ANGLE_DEG = PaperValue(30.0, "deg", "Table 1: maximum angle ±30 deg (Wu)")
WU_MAX_FREQUENCY_HZ = PaperValue(0.25, "Hz", "Table 1: maximum frequency 0.25 Hz (Wu)")
WU_PLATFORM_DOF = PaperValue(1, "", "Table 1: DoF of the platform 1 (Wu)")

# ---- the experiments' settings --------------------------------------------------------------
TRAINING_MAGNITUDE_DEG = PaperValue(
    20.0,
    "deg",
    "Sec. 4.2 on Fig. 4: 'The maximum rotating magnitudes of the platform along x-axis and "
    "y-axis were both 20 deg'",
    "Figs. 6-9 test 'the trained controller obtained from Figure 4' and state no magnitude of "
    "their own: we take the training magnitude",
)
TRAINING_FREQUENCY_HZ = PaperValue(
    0.0333, "Hz", "Sec. 4.2: 'the trained controller ... under the condition of f_y = f_x = 0.0333'"
)
TABLE1_MAGNITUDE_DEG = PaperValue(30.0, "deg", "Table 1: success rate (0.0333 Hz, ±30 deg)")
SCAN_FREQUENCIES = PaperValue(
    6, "", "Sec. 4.2: 'tested under 6 different fixed rotating frequencies'; Figs. 6-7 captions: "
    "'f_x is ranging from 0.0333 to 0.25 Hz'"
)  # fmt: skip
SCAN_SAMPLES = PaperValue(
    100, "", "Sec. 4.2: 'We extracted 100 sampling points from each of these experiments'"
)
MAP_GRID_HZ = PaperValue(
    0.27, "Hz", "Sec. 4.2 on Fig. 8: 'f_y and f_x both range from 0 to 0.27 Hz'"
)
ISO_SUCCESS_RATES = PaperValue(
    0.6, "", "Sec. 4.2: 'the area of success rate ranging from 60% to 100%' (Fig. 8)"
)
# The paper's stable region [X ± 0.01, Y ± 0.005] m (Sec. 4.1); its X is our lateral y.
STABLE_REGION_LATERAL_M = PaperValue(0.010, "m", "Sec. 4.1: stable region [0.065 ± 0.01, ...]")
STABLE_REGION_FORE_AFT_M = PaperValue(0.005, "m", "Sec. 4.1: stable region [..., 0.116 ± 0.005]")

# The frequency grid of the maps (Figs. 8-9) and of `harness bandwidth` / `magnitude` by
# default: 0 to 0.27 Hz in steps of 0.01 Hz on both axes (28 x 28 cells), as start:stop:step.
FREQUENCY_GRID = "0:0.27:0.01"
