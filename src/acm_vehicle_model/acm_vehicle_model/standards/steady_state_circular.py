"""ISO 4138:2012 (steady-state circular driving behaviour, open loop), the constant-speed
method with a slowly increasing steer: the understeer and sideslip gradients, values only.

ISO 4138 §3 definitions, at each quasi-steady sample (constant speed V, path radius
R = V/ψ̇, V = |(vx, vy)|, lateral acceleration a_y = v̇y + r·vx, ``signals``):

- mean steer angle δ = δ_H / i_s (the hand-wheel angle over the overall ratio: the driver's
  road-wheel command here); Ackermann steer angle δ_A = L/R = L·ψ̇/V (L the wheelbase);
- understeer gradient U = d(δ − L/R)/d(a_y) [rad/(m/s²); × 180/π · g: deg/g]
  (> 0 understeer);
- steer-angle gradient dδ/da_y, sideslip-angle gradient dβ/da_y [rad/(m/s²)]
  (β = atan(vy/vx); < 0: the rear swings out less than the path turns, the usual sign).

Each gradient is the slope of a least-squares line over a_y in [``ay_low``, ``ay_high``]
(the linear range by default) and, ``local``, over ±``half_width`` m/s² around given a_y
values, where the run reaches them. Signs are taken from the steer (a right-hand run gives
the same values).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from ..results import RunResult
from .signals import Array, front_steer, lateral_acceleration

G = 9.80665  # m/s², for deg/g (standard gravity, ISO 4138)


def _slope(x: Array, y: Array) -> float:
    if len(x) < 2 or float(np.ptp(x)) == 0.0:
        return math.nan
    return float(np.polyfit(x, y, 1)[0])


@dataclass(frozen=True)
class CircularGradients:
    ay_low: float
    ay_high: float
    ay_max: float  # the largest |a_y| reached [m/s²]
    understeer_gradient: float  # rad/(m/s²)
    understeer_gradient_deg_g: float
    steer_gradient: float  # dδ/da_y, rad/(m/s²)
    sideslip_gradient: float  # dβ/da_y, rad/(m/s²)
    sideslip_gradient_deg_g: float
    local: list[dict[str, float]]  # a_y, U, dβ/da_y (rad/(m/s²)) around each a_y

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


def gradients(steer: Array, r: Array, vx: Array, vy: Array, ay: Array, beta: Array, *,
              wheelbase: float, ay_low: float = 0.5, ay_high: float = 4.0,
              local_ay: tuple[float, ...] = (1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0),
              half_width: float = 0.5) -> CircularGradients:
    """ISO 4138's gradients from quasi-steady samples (see the module)."""
    s = 1.0 if float(np.sum(steer)) >= 0.0 else -1.0
    speed = np.hypot(vx, vy)
    a = s * ay
    delta_excess = s * steer - s * wheelbase * r / speed  # δ − L/R
    b = s * beta
    sel = (a >= ay_low) & (a <= ay_high)
    u = _slope(a[sel], delta_excess[sel])
    local = []
    for level in local_ay:
        near = np.abs(a - level) <= half_width
        if near.sum() >= 2 and float(np.ptp(a[near])) > half_width:
            local.append({"ay": level, "understeer_gradient": _slope(a[near], delta_excess[near]),
                          "sideslip_gradient": _slope(a[near], b[near])})
    beta_grad = _slope(a[sel], b[sel])
    return CircularGradients(
        ay_low=ay_low, ay_high=ay_high, ay_max=float(np.max(a)),
        understeer_gradient=u, understeer_gradient_deg_g=math.degrees(u) * G,
        steer_gradient=_slope(a[sel], s * steer[sel]),
        sideslip_gradient=beta_grad, sideslip_gradient_deg_g=math.degrees(beta_grad) * G,
        local=local)


def evaluate_result(result: RunResult, *, ay_low: float = 0.5, ay_high: float = 4.0,
                    settle: float = 0.0) -> CircularGradients:
    """``gradients`` of a slowly-increasing-steer run (samples after ``settle`` s)."""
    col = result.column
    t = col("t")
    ay = lateral_acceleration(t, col("vx"), col("vy"), col("r"))
    keep = t >= settle
    return gradients(front_steer(result)[keep], col("r")[keep], col("vx")[keep],
                     col("vy")[keep], ay[keep], col("beta")[keep],
                     wheelbase=result.params.body.wheelbase, ay_low=ay_low, ay_high=ay_high)
