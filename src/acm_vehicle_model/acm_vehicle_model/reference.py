"""Fully coupled continuous-time reference of the same model (no exchange, no delay).

The chassis, the four corners' forces and the actuator lags are one ODE, integrated with
scipy's ``solve_ivp`` at tight tolerances; used to measure the error the lockstep exchange
(zero-order hold of forces and commands, one-step actuation delay) adds.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np
from scipy.integrate import solve_ivp

from .corners import CORNERS, corner_forces
from .params import VehicleParams
from .rigid_body import N_STATES, ChassisModel, WheelLoad, initial_state, to_wire

SteerInput = Callable[[float], float]


def _zero(_t: float) -> float:
    return 0.0


def vehicle_derivative(
    model: ChassisModel, x: Sequence[float], wheel_angles: Sequence[float]
) -> tuple[float, ...]:
    """ẋ of the chassis with each corner's forces evaluated at the state itself (no hold).

    ``wheel_angles`` are the road-wheel angles δ_FL..δ_RR [rad]; this is the continuous model
    that the lockstep exchange samples, and the one that is linearised for control design.
    """
    state = tuple(float(v) for v in x)
    wire = to_wire(0, state)
    loads = []
    for geom, pack, delta in zip(model.geometry, model.corner_packs, wheel_angles, strict=True):
        forces = corner_forces(model.params, geom, wire, delta, pack)
        loads.append(WheelLoad(delta, forces.normal_force, forces.lateral_force))
    return model.derivative(state, loads)


def simulate_reference(
    params: VehicleParams,
    front_steer: SteerInput,
    duration: float,
    rear_steer: SteerInput = _zero,
    *,
    rtol: float = 1e-10,
    atol: float = 1e-12,
    max_step: float = 0.01,
) -> tuple[np.ndarray, np.ndarray]:
    """(t, x) with x of shape (len(t), 12 + 4): chassis states, then wheel angles FL..RR."""
    model = ChassisModel(params)
    actuators = [params.actuator_front if c.is_front else params.actuator_rear for c in CORNERS]
    if any(a.time_constant <= 0.0 for a in actuators):
        raise ValueError("actuator time_constant: the continuous reference needs τ > 0")

    def rhs(t: float, y: np.ndarray) -> np.ndarray:
        deltas = [float(v) for v in y[N_STATES:]]
        ddelta = []
        for corner, act, delta in zip(CORNERS, actuators, deltas, strict=True):
            command = front_steer(t) if corner.is_front else rear_steer(t)
            command = max(-act.max_angle, min(act.max_angle, command))
            rate = (command - delta) / act.time_constant
            ddelta.append(max(-act.max_rate, min(act.max_rate, rate)))
        return np.array([*vehicle_derivative(model, y[:N_STATES].tolist(), deltas), *ddelta])

    y0 = np.array([*initial_state(params), 0.0, 0.0, 0.0, 0.0])
    dt = params.simulation.dt
    t_eval = np.arange(round(duration / dt) + 1) * dt
    sol = solve_ivp(rhs, (0.0, float(t_eval[-1])), y0, method="DOP853", t_eval=t_eval,
                    rtol=rtol, atol=atol, max_step=max_step)
    if not sol.success:
        raise RuntimeError(f"reference integration failed: {sol.message}")
    return sol.t, sol.y.T
