"""Linearisation of the nonlinear model core (the thesis's linmod + minreal, section 5.8).

Numerical Jacobians (central differences) of the *same* continuous vehicle model that the
simulator integrates, at straight-ahead driving at the configured speed; wheel angles as
inputs (the actuators are not part of the design model, as in the thesis).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import control
import numpy as np
from numpy.typing import NDArray

from acm_vehicle_model.chassis import N_STATES, STATE_NAMES, ChassisModel, initial_state
from acm_vehicle_model.params import VehicleParams
from acm_vehicle_model.reference import vehicle_derivative

Array = NDArray[np.float64]
INPUTS = ("delta_f", "delta_r")  # front pair, rear pair [rad]
OUTPUTS = ("beta", "yaw_rate")  # [rad], [rad/s]


@dataclass(frozen=True)
class LinearModel:
    full: control.StateSpace  # 12 states; inputs δf, δr; outputs β, r
    wheels: control.StateSpace  # 12 states; inputs δ_FL..δ_RR; outputs β, r
    minimal: control.StateSpace  # minreal of ``full``
    operating_point: Array

    @property
    def dc_gain_yaw(self) -> float:
        """Steady-state yaw-rate gain from front steer, r/δf [1/s]."""
        return float(np.real(control.dcgain(self.minimal[1, 0])))


def _jacobian(f: Callable[[Array], Sequence[float]], x0: Array, h: float) -> Array:
    cols = []
    for i in range(len(x0)):
        dx = np.zeros_like(x0)
        dx[i] = h
        cols.append((np.asarray(f(x0 + dx)) - np.asarray(f(x0 - dx))) / (2.0 * h))
    return np.array(cols).T


def linearize(params: VehicleParams, *, step: float = 1e-6, tol: float = 1e-7) -> LinearModel:
    model = ChassisModel(params)
    x0 = np.array(initial_state(params))
    u0 = np.zeros(4)
    a = _jacobian(lambda x: vehicle_derivative(model, x.tolist(), u0.tolist()), x0, step)
    b4 = _jacobian(lambda u: vehicle_derivative(model, x0.tolist(), u.tolist()), u0, step)
    vx = x0[STATE_NAMES.index("vx")]
    c = np.zeros((2, N_STATES))
    c[0, STATE_NAMES.index("vy")] = 1.0 / vx  # β = atan(vy/vx), vy = 0 at the operating point
    c[1, STATE_NAMES.index("r")] = 1.0
    b = np.column_stack([b4[:, 0] + b4[:, 1], b4[:, 2] + b4[:, 3]])
    full = control.ss(a, b, c, np.zeros((2, 2)), inputs=list(INPUTS), outputs=list(OUTPUTS),
                      states=list(STATE_NAMES))
    wheels = control.ss(a, b4, c, np.zeros((2, 4)))
    minimal = control.minreal(full, tol=tol, verbose=False)
    return LinearModel(full=full, wheels=wheels, minimal=minimal, operating_point=x0)
