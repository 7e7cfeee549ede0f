"""The desired yaw rate (thesis eq. 7.2): Ψ̇des = Kr / (1 + τr·s) · δf.

Discretised exactly for a front-steer command held over the controller step (zero-order
hold): r_des[k+1] = a·r_des[k] + (1 − a)·Kr·δf[k], a = exp(−dt/τr).

Kr depends on the speed (``reference_for``): the nominal car's linear steady-state yaw-rate
gain at v, scaled so that at the thesis's 90 km/h it is the thesis's Kr = 7.9963 1/s exactly.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from .jit import kernel
from .params import VehicleParams
from .vehicle import constants

THESIS_KR = 7.9963  # 1/s, thesis eq. 7.2
THESIS_TAU_R = 0.1  # s
THESIS_SPEED = 25.0  # m/s (90 km/h): the speed the thesis's Kr belongs to


@dataclass(frozen=True)
class ReferenceParams:
    kr: float = THESIS_KR
    tau_r: float = THESIS_TAU_R

    def __post_init__(self) -> None:
        for name in ("kr", "tau_r"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise ValueError(f"{name}: expected a number, got {value!r}")
        if not (math.isfinite(self.kr) and self.kr > 0.0):
            raise ValueError(f"kr: must be > 0 1/s, got {self.kr!r}")
        if not (math.isfinite(self.tau_r) and self.tau_r > 0.0):
            raise ValueError(f"tau_r: must be > 0 s, got {self.tau_r!r}")


def axle_cornering_stiffnesses(params: VehicleParams) -> tuple[float, float]:
    """(C_f, C_r) [N/rad]: each axle's two tires' cornering stiffness at their static loads
    (the linear single-track model's)."""
    k = constants(params)
    return k.front_cornering_stiffness, k.rear_cornering_stiffness


def single_track_yaw_gain(params: VehicleParams, speed: float) -> float:
    """Steady-state r/δf [1/s] of the linear single-track model of ``params`` at ``speed``:
    v / (L + K_us·v²), K_us = m (b/C_f − a/C_r) / L [rad·s²/m], C_f, C_r the axles' cornering
    stiffnesses at their static loads (a, b: CG to the front and rear axle)."""
    k_us = constants(params).understeer_gradient
    return speed / (params.body.wheelbase + k_us * speed * speed)


def reference_for(params: VehicleParams, tau_r: float = THESIS_TAU_R) -> ReferenceParams:
    """The reference at the speed of ``params``: Kr(v) = THESIS_KR · G(v) / G(90 km/h) with G
    the single-track gain (``single_track_yaw_gain``) — THESIS_KR itself at 90 km/h."""
    speed = params.simulation.speed
    if speed == THESIS_SPEED:
        return ReferenceParams(THESIS_KR, tau_r)
    scale = single_track_yaw_gain(params, speed) / single_track_yaw_gain(params, THESIS_SPEED)
    return ReferenceParams(THESIS_KR * scale, tau_r)


# Kr at any speed, as the kernels take it (``kr_model``): Kr at THESIS_SPEED, G there, the
# wheelbase, the understeer gradient, THESIS_SPEED.
N_KR_MODEL = 5


def kr_model(params: VehicleParams) -> list[float]:
    """``reference_for``'s Kr(v) of the vehicle ``params`` as numbers for ``kr_at`` (which
    gives its very bits at every speed)."""
    return [THESIS_KR, single_track_yaw_gain(params, THESIS_SPEED), params.body.wheelbase,
            constants(params).understeer_gradient, THESIS_SPEED]


@kernel
def kr_at(model: npt.NDArray[np.float64], speed: float) -> float:
    """Kr(``speed``) [1/s] of ``kr_model`` (``reference_for``'s arithmetic, in its order)."""
    kr: float = model[0]
    if speed == model[4]:
        return kr
    gain: float = speed / (model[2] + model[3] * speed * speed)  # single_track_yaw_gain
    g90: float = model[1]
    return kr * (gain / g90)


@kernel
def reference_update(a: float, kr: float, value: float, front_steer: float) -> float:
    """Ψ̇des of the next step from this step's Ψ̇des and front-steer command (a = e^(−dt/τr))."""
    return a * value + (1.0 - a) * kr * front_steer


class DesiredYawRate:
    def __init__(self, params: ReferenceParams, dt: float) -> None:
        self.params = params
        self.a = math.exp(-dt / params.tau_r)
        self.value = 0.0

    def update(self, front_steer: float) -> None:
        """Advance one step with the front-steer command of the step just answered."""
        self.value = reference_update(self.a, self.params.kr, self.value, float(front_steer))


def desired_yaw_rate(
    params: ReferenceParams, dt: float, front_steer: Iterable[float]
) -> list[float]:
    """Ψ̇des at every step for a sequence of per-step front-steer commands."""
    ref = DesiredYawRate(params, dt)
    out = []
    for delta in front_steer:
        out.append(ref.value)
        ref.update(delta)
    return out
