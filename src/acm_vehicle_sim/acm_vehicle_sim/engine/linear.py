"""The lockstep loop on the *linear* model (thesis section 7.4.1, Fig. 7.11).

The minimal realisation, discretised by zero-order hold at the exchange period, replaces the
chassis and the tires; actuators, controllers and the one-step actuation delay are the very
same cores as in the nonlinear runs. The path is integrated kinematically from Ψ̇ and β.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from acm_vehicle_model.actuator import ActuatorStep, corrected_command
from yaw_controller.controllers import ControllerInput
from yaw_controller.design import zoh
from yaw_controller.linearize import LinearModel

from .inprocess import RunConfig, make_controllers


@dataclass
class LinearRun:
    t: np.ndarray
    yaw_rate: np.ndarray
    beta: np.ndarray
    front: np.ndarray  # applied road-wheel angle δf
    rear: np.ndarray  # applied δr
    x: np.ndarray
    y: np.ndarray
    mu: float
    controller: str | None


def simulate_linear(config: RunConfig, lin: LinearModel) -> LinearRun:
    params = config.params
    dt = params.simulation.dt
    m = lin.minimal
    ad, bd = zoh(np.asarray(m.A), np.asarray(m.B), dt)
    c = np.asarray(m.C)
    front_act = ActuatorStep.create(params.actuator_front, dt)
    rear_act = ActuatorStep.create(params.actuator_rear, dt)
    controllers = make_controllers(config)
    controller = controllers.get(config.controller) if config.controller else None
    x = np.zeros(m.nstates)
    front = rear = 0.0
    front_cmd = rear_cmd = 0.0
    speed = params.simulation.speed
    psi = px = py = 0.0
    rows = []
    for k in range(config.steps + 1):
        t = k * params.simulation.dt_ns * 1e-9
        if k > 0:  # the corners advance with the commands of step k-1
            front = front_act.advance(front, front_cmd)
            rear = rear_act.advance(rear, rear_cmd)
        beta, r = (c @ x).tolist()
        rows.append((t, r, beta, front, rear, px, py))
        front_cmd = config.manoeuvre.front_steer(t)
        if controller is not None:
            out = controller.step(ControllerInput(k, r, front_cmd, rear))
            rear_cmd = out.rear_command
            front_cmd = corrected_command(front_cmd, out.front_correction)
        x = ad @ x + bd @ np.array([front, rear])
        px += speed * math.cos(psi + beta) * dt
        py += speed * math.sin(psi + beta) * dt
        psi += r * dt
    a = np.asarray(rows)
    return LinearRun(a[:, 0], a[:, 1], a[:, 2], a[:, 3], a[:, 4], a[:, 5], a[:, 6],
                     params.environment.friction_coefficient, config.controller)
