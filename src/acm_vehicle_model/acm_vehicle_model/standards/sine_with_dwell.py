"""Sine with dwell: the ESC performance criteria of FMVSS 126 S5.2 (lateral stability) and
S5.3 (responsiveness), UN R140 §5.2.1–5.2.3, from a recorded run.

With s = the direction of the first steer lobe (+1 left), ψ̇ the yaw rate and T0 the end of
steer (the first sample after the dwell's last quarter where the steer is back at zero):

- ψ̇_peak: the first peak of −s·ψ̇ after the steering-wheel angle changes sign (the first
  local maximum of −s·ψ̇ > 0 after the first sample with s·δ < 0; NaN if there is none —
  the car kept turning the first way, i.e. spun out of the first lobe — and then the ratios
  are NaN and the lateral-stability criterion fails);
- ratio(T0 + 1.00 s) = −s·ψ̇(T0 + 1.00) / ψ̇_peak ≤ 35 % (S5.2.1);
- ratio(T0 + 1.75 s) = −s·ψ̇(T0 + 1.75) / ψ̇_peak ≤ 20 % (S5.2.2);
- lateral displacement 1.07 s after the beginning of steer (BOS: the first time |δ_hw|
  reaches 5°), of the CG relative to its straight path at BOS (origin the CG at BOS, axis the
  heading ψ(BOS)): D = s·(−sin ψ_B·(X − X_B) + cos ψ_B·(Y − Y_B)) ≥ 1.83 m for a vehicle of
  GVWR ≤ 3 500 kg (S5.3.1), ≥ 1.52 m above (S5.3.2; the GVWR from the vehicle file),
  required for amplitudes ≥ 5·A (A: the hand-wheel angle at 0.3 g of the slowly increasing
  steer), the standard's S5.3;
- ``rate_limited``: the commanded road-wheel rate exceeds the front actuator's max_rate
  (the standard's steering robot reaches 270° of hand-wheel at 0.7 Hz, ≈ 1 190 °/s; the ACM
  actuator 40 °/s road-wheel): then the car did not get the standard's input, and the verdict
  is marked, not dropped.

Values between samples are linearly interpolated.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from ..params import check_dimensions
from ..results import RunResult
from .signals import Array, first_crossing, front_steer, peak_rate, steering_ratio

RATIO_LIMIT_1S = 0.35  # S5.2.1: ψ̇(T0 + 1.00 s) / ψ̇_peak
RATIO_LIMIT_175S = 0.20  # S5.2.2: ψ̇(T0 + 1.75 s) / ψ̇_peak
RATIO_TIMES = (1.00, 1.75)  # s after T0
DISPLACEMENT_LIMIT = 1.83  # m, S5.3.1: GVWR ≤ 3 500 kg
DISPLACEMENT_LIMIT_HEAVY = 1.52  # m, S5.3.2: GVWR > 3 500 kg
HEAVY_GVWR = 3500.0  # kg
DISPLACEMENT_TIME = 1.07  # s after BOS
BOS_ANGLE = math.radians(5.0)  # hand-wheel: the beginning of steer
DISPLACEMENT_FROM = 5.0  # × A: the amplitudes the responsiveness criterion applies to


@dataclass(frozen=True)
class SineWithDwellVerdict:
    amplitude_hw_deg: float  # hand-wheel amplitude of the run
    amplitude_over_a: float  # amplitude / A (NaN without A)
    end_of_steer_s: float  # T0
    yaw_rate_peak_deg_s: float  # ψ̇_peak (−s·ψ̇, > 0)
    ratio_1s: float
    ratio_175s: float
    beginning_of_steer_s: float  # BOS
    lateral_displacement_m: float  # at BOS + 1.07 s
    displacement_required: bool  # amplitude ≥ 5·A
    steer_rate_peak_deg_s: float  # commanded road-wheel
    max_rate_deg_s: float  # front actuator
    rate_limited: bool
    ratio_1s_limit: float = RATIO_LIMIT_1S
    ratio_175s_limit: float = RATIO_LIMIT_175S
    displacement_limit_m: float = DISPLACEMENT_LIMIT

    @property
    def lateral_stability(self) -> bool:
        """S5.2: both yaw-rate ratios within their limits (equal passes)."""
        return self.ratio_1s <= self.ratio_1s_limit and self.ratio_175s <= self.ratio_175s_limit

    @property
    def responsiveness(self) -> bool:
        """S5.3: the lateral displacement, where required."""
        return (not self.displacement_required
                or self.lateral_displacement_m >= self.displacement_limit_m)

    @property
    def passed(self) -> bool:
        return self.lateral_stability and self.responsiveness

    def to_dict(self) -> dict[str, Any]:
        return {**asdict(self), "lateral_stability": self.lateral_stability,
                "responsiveness": self.responsiveness, "passed": self.passed}


def displacement_limit(gvwr: float) -> float:
    """The responsiveness criterion's lateral displacement [m] for a GVWR [kg]."""
    return DISPLACEMENT_LIMIT if gvwr <= HEAVY_GVWR else DISPLACEMENT_LIMIT_HEAVY


def end_of_steer(t: Array, steer: Array) -> float:
    """T0: the first sample after the last nonzero steer (NaN if the steer never ends)."""
    nonzero = np.nonzero(steer != 0.0)[0]
    if len(nonzero) == 0 or nonzero[-1] + 1 >= len(t):
        return math.nan
    return float(t[nonzero[-1] + 1])


def yaw_rate_peak(t: Array, steer: Array, r: Array, direction: float) -> float:
    """ψ̇_peak: the first peak of −s·ψ̇ after the steer changes sign (see the module)."""
    s = 1.0 if direction >= 0.0 else -1.0
    changed = np.nonzero(s * steer < 0.0)[0]
    if len(changed) == 0:
        return math.nan
    y = -s * r[int(changed[0]):]
    for i in range(1, len(y) - 1):
        if y[i] > 0.0 and y[i] >= y[i - 1] and y[i] > y[i + 1]:
            return float(y[i])
    return math.nan


def evaluate(t: Array, steer: Array, r: Array, x: Array, y: Array, yaw: Array, *,
             ratio: float, max_rate: float, a_hw: float | None = None,
             t0: float | None = None, gvwr: float = HEAVY_GVWR) -> SineWithDwellVerdict:
    """The verdict of one sine-with-dwell run from its columns: ``steer`` the road-wheel
    steer [rad] per sample (hand-wheel = · ``ratio``), ``r`` [rad/s], ``x``, ``y`` [m] and
    ``yaw`` [rad] of the CG; ``max_rate`` the front actuator's [rad/s], ``a_hw`` the
    hand-wheel angle A [rad] at 0.3 g (None: no responsiveness criterion), ``t0`` the end of
    steer (None: from ``steer``), ``gvwr`` [kg] the vehicle's (``displacement_limit``)."""
    hand = steer * ratio
    k = int(np.argmax(np.abs(hand)))
    amplitude = float(abs(hand[k]))
    direction = 0.0
    bos_i = np.nonzero(np.abs(hand) >= BOS_ANGLE)[0]
    if len(bos_i):
        direction = 1.0 if hand[int(bos_i[0])] > 0.0 else -1.0
    s = direction or 1.0
    end = end_of_steer(t, steer) if t0 is None else t0
    peak = yaw_rate_peak(t, steer, r, s)
    ratios = [float(-s * np.interp(end + dt, t, r) / peak) if end + dt <= t[-1] else math.nan
              for dt in RATIO_TIMES]
    bos = first_crossing(t, s * hand, BOS_ANGLE)
    displacement = math.nan
    if math.isfinite(bos) and bos + DISPLACEMENT_TIME <= t[-1]:
        xb, yb, psi = (float(np.interp(bos, t, v)) for v in (x, y, yaw))
        xe, ye = (float(np.interp(bos + DISPLACEMENT_TIME, t, v)) for v in (x, y))
        displacement = s * (-math.sin(psi) * (xe - xb) + math.cos(psi) * (ye - yb))
    rate = peak_rate(t, steer)
    required = a_hw is not None and amplitude >= DISPLACEMENT_FROM * a_hw * (1.0 - 1e-9)
    return SineWithDwellVerdict(
        amplitude_hw_deg=math.degrees(amplitude),
        amplitude_over_a=amplitude / a_hw if a_hw else math.nan,
        end_of_steer_s=end,
        yaw_rate_peak_deg_s=math.degrees(peak),
        ratio_1s=ratios[0],
        ratio_175s=ratios[1],
        beginning_of_steer_s=bos,
        lateral_displacement_m=displacement,
        displacement_required=required,
        steer_rate_peak_deg_s=math.degrees(rate),
        max_rate_deg_s=math.degrees(max_rate),
        rate_limited=rate > max_rate * (1.0 + 1e-9),
        displacement_limit_m=displacement_limit(gvwr),
    )


def evaluate_result(result: RunResult, a_hw: float | None = None) -> SineWithDwellVerdict:
    """``evaluate`` on a run (in-process, graph or bag): the driver's command as the steer,
    the GVWR from the run's vehicle file."""
    col = result.column
    gvwr = check_dimensions(result.params).gross_vehicle_weight_rating
    return evaluate(col("t"), front_steer(result), col("r"), col("X"), col("Y"), col("yaw"),
                    ratio=steering_ratio(result),
                    max_rate=result.params.actuator_front.max_rate, a_hw=a_hw, gvwr=gvwr)
