"""Linearisation of the nonlinear model core (the thesis's linmod + minreal, section 5.8).

Numerical Jacobians (central differences) of the *same* continuous vehicle model that the
simulator integrates, at straight-ahead driving at the configured speed; wheel angles as
inputs (the actuators are not part of the design model, as in the thesis).

``linearize`` takes the simple plant (``acm_vehicle_model.reference``); ``linearize_multibody``
the MuJoCo multibody plant with the tire forces inside the derivative (docs/frequency.md):
what the thesis could not do with ADAMS (its section 8.2).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import control
import numpy as np
from numpy.typing import NDArray

from acm_vehicle_model.corners import (
    CORNERS,
    P_CAMBER,
    P_MU,
    P_RELAXATION,
    P_TIRE,
    corner_params,
    wheel_forces,
)
from acm_vehicle_model.params import VehicleParams
from acm_vehicle_model.reference import vehicle_derivative
from acm_vehicle_model.rigid_body import N_STATES, STATE_NAMES, ChassisModel, initial_state
from acm_vehicle_model.tire import mf_lateral_force_cambered
from acm_vehicle_model.vehicle import constants

Array = NDArray[np.float64]
INPUTS = ("delta_f", "delta_r")  # front pair, rear pair [rad]
OUTPUTS = ("beta", "yaw_rate")  # [rad], [rad/s]


@dataclass(frozen=True)
class LinearModel:
    full: control.StateSpace  # 12 states (multibody: 20 or 24); inputs δf, δr; outputs β, r
    wheels: control.StateSpace  # the same states; inputs δ_FL..δ_RR; outputs β, r
    minimal: control.StateSpace  # minreal of ``full``
    operating_point: Array

    @property
    def dc_gain_yaw(self) -> float:
        """Steady-state yaw-rate gain from front steer, r/δf [1/s]."""
        return float(np.real(control.dcgain(self.minimal[1, 0])))


def _jacobian(f: Callable[[Array], Sequence[float] | Array], x0: Array, h: float) -> Array:
    cols = []
    for i in range(len(x0)):
        dx = np.zeros_like(x0)
        dx[i] = h
        cols.append((np.asarray(f(x0 + dx)) - np.asarray(f(x0 - dx))) / (2.0 * h))
    return np.array(cols).T


def _axle_pairs(b4: Array) -> Array:
    """Input columns δ_FL..δ_RR → (δf, δr): both wheels of an axle steered together."""
    return np.column_stack([b4[:, 0] + b4[:, 1], b4[:, 2] + b4[:, 3]])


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
    b = _axle_pairs(b4)
    full = control.ss(a, b, c, np.zeros((2, 2)), inputs=list(INPUTS), outputs=list(OUTPUTS),
                      states=list(STATE_NAMES))
    wheels = control.ss(a, b4, c, np.zeros((2, 4)))
    minimal = control.minreal(full, tol=tol, verbose=False)
    return LinearModel(full=full, wheels=wheels, minimal=minimal, operating_point=x0)



class MultibodyDerivative:
    """ẋ = f(x, u) of the multibody plant in continuous time, the tire forces inside.

    x = (qpos, qvel) of the MuJoCo model (``multibody.NQ`` each: X, Y, Z offset, yaw, pitch,
    roll, the four suspension travels) and, with a relaxation length σ > 0, the four relaxed
    slip angles α_i; u = δ_FL..δ_RR (road-wheel angles). Per evaluation: the corners' wheel
    state from ``applied_forces`` (loads zero: the wheel state does not depend on them), each
    corner's F_y with the corners' own tire code (kinematic slip from ``wheel_forces``;
    relaxed: F_y = MF(α) by ``mf_lateral_force_cambered``, dα/dt = |v_x|/σ (α_kin − α)),
    ``applied_forces`` again with those loads into ``qfrc_applied``, ``mj_forward`` → qacc.
    MuJoCo's own derivatives (``mjd_transitionFD``) would hold the applied forces constant:
    the tire forces' dependence on the state is the part that matters here.
    """

    def __init__(self, params: VehicleParams) -> None:
        import mujoco

        from acm_vehicle_model import multibody as mb

        self._mj = mujoco
        self._mb = mb
        self.model = mujoco.MjModel.from_xml_string(mb.mjcf(params))
        self.data = mujoco.MjData(self.model)
        self.geo, self.veh = mb.geometry_table(params)
        self.corners = [corner_params(params, geom) for geom in constants(params).corners]
        self.sigma = float(self.corners[0][P_RELAXATION])
        self.nq = mb.NQ
        self.relaxed = self.sigma > 0.0
        self.n_states = 2 * self.nq + (4 if self.relaxed else 0)
        self.speed = params.simulation.speed
        self.dt = params.simulation.dt
        self._wheels = np.zeros((4, mb.N_WHEEL))
        self._loads = np.zeros((4, 3))
        self._qfrc = np.zeros(self.nq)
        self._external = np.zeros(3)
        self._body = np.zeros(N_STATES + 8)

    @property
    def state_names(self) -> list[str]:
        joints = ["X", "Y", "Z", "yaw", "pitch", "roll",
                  *(f"s_{c.label}" for c in CORNERS)]
        names = [*joints, *(f"d{j}" for j in joints)]
        if self.relaxed:
            names += [f"alpha_{c.label}" for c in CORNERS]
        return names

    def operating_point(self) -> Array:
        """Straight ahead at the configured speed, at rest on the springs (qpos = 0 is the
        static equilibrium the model is built around), no slip."""
        x0 = np.zeros(self.n_states)
        x0[self.nq + self._mb.Q_X] = self.speed
        return x0

    def lateral_forces(self, qpos: Array, qvel: Array, alpha: Array | None, steer: Array,
                       slip_rate: Array | None = None) -> Array:
        """The (4, 3) loads rows (δ, ·, F_y) the corners would report for this state, and
        dα/dt into ``slip_rate`` (relaxed model)."""
        mb = self._mb
        wheels, loads = self._wheels, self._loads
        loads[:, :] = 0.0
        mb.applied_forces(self.geo, self.veh, qpos, qvel, loads, self._qfrc, wheels,
                          self._external)
        t = P_TIRE
        for i, cp in enumerate(self.corners):
            vx, vy = float(wheels[i, mb.W_VX]), float(wheels[i, mb.W_VY])
            load, inclination = float(wheels[i, mb.W_LOAD]), float(wheels[i, mb.W_INCLINATION])
            delta = float(steer[i])
            fy, kinematic = wheel_forces(cp, delta, vx, vy, load, inclination, math.nan, self.dt)
            if alpha is not None:
                fy = mf_lateral_force_cambered(float(alpha[i]), inclination, load, cp[P_MU],
                                               cp[t], cp[t + 1], cp[t + 2], cp[t + 3],
                                               cp[t + 4], cp[P_CAMBER])
                if slip_rate is not None:
                    slip_rate[i] = abs(vx) / self.sigma * (kinematic - float(alpha[i]))
            loads[i, 0], loads[i, 2] = delta, fy
        return loads

    def __call__(self, x: Array, u: Array) -> Array:
        nq = self.nq
        qpos, qvel = x[:nq].copy(), x[nq:2 * nq].copy()
        alpha = x[2 * nq:] if self.relaxed else None
        slip_rate = np.zeros(4)
        loads = self.lateral_forces(qpos, qvel, alpha, u, slip_rate)
        self._mb.applied_forces(self.geo, self.veh, qpos, qvel, loads, self._qfrc,
                                self._wheels, self._external)
        d: Any = self.data
        d.qpos[:] = qpos
        d.qvel[:] = qvel
        d.qfrc_applied[:] = self._qfrc
        self._mj.mj_forward(self.model, d)
        parts = [qvel, np.array(d.qacc, dtype=float)]
        if self.relaxed:
            parts.append(slip_rate)
        return np.concatenate(parts)

    def outputs(self, x: Array) -> Array:
        """(β, r): β = atan(v/u) of the body-frame velocity, r the body yaw rate."""
        nq = self.nq
        body = self._body
        self._mb.body_state(self.veh, x[:nq].copy(), x[nq:2 * nq].copy(), body)
        return np.array([math.atan2(body[7], body[6]), body[11]])


def linearize_multibody(params: VehicleParams, *, step: float = 1e-6,
                        tol: float = 1e-7) -> LinearModel:
    """The multibody plant linearised at straight-ahead driving (``MultibodyDerivative``):
    central differences of f and of the outputs, inputs as axle pairs.

    ``full``: the state as MuJoCo holds it (qpos, qvel, the relaxed slips). ``minimal``: X, Y
    and the yaw angle removed first — with the earth-frame velocities (Ẋ, Ẏ) replaced by the
    body-frame ones (u, v = Ẏ − U·Ψ at Ψ = 0) nothing depends on them, they only integrate —
    then ``control.minreal`` (slycot) drops what (β, r) do not see: heave, pitch, the speed
    loop, the left-right differences of the slips.
    """
    f = MultibodyDerivative(params)
    x0 = f.operating_point()
    u0 = np.zeros(4)
    a = _jacobian(lambda x: f(x, u0), x0, step)
    b4 = _jacobian(lambda u: f(x0, u), u0, step)
    c = _jacobian(f.outputs, x0, step)
    names = f.state_names
    full = control.ss(a, _axle_pairs(b4), c, np.zeros((2, 2)), inputs=list(INPUTS),
                      outputs=list(OUTPUTS), states=names)
    wheels = control.ss(a, b4, c, np.zeros((2, 4)))
    # Body-frame velocities: x' = T x with v = Ẏ − U·Ψ (u = Ẋ to first order at Ψ = 0).
    t = np.eye(len(x0))
    t[names.index("dY"), names.index("yaw")] = -f.speed
    t_inv = np.linalg.inv(t)
    a_b, b_b, c_b = t @ a @ t_inv, t @ full.B, c @ t_inv
    drop = [names.index(n) for n in ("X", "Y", "yaw")]
    keep = [i for i in range(len(names)) if i not in drop]
    coupling = max(float(np.max(np.abs(a_b[np.ix_(keep, drop)]))),
                   float(np.max(np.abs(c_b[:, drop]))))
    if coupling > 1e-5 * float(np.max(np.abs(a))):
        raise ValueError(f"linearize_multibody: the model depends on X, Y or the heading "
                         f"(coupling {coupling:.3g}); it cannot drop them")
    reduced = control.ss(a_b[np.ix_(keep, keep)], b_b[keep], c_b[:, keep], np.zeros((2, 2)),
                         inputs=list(INPUTS), outputs=list(OUTPUTS),
                         states=[("u" if n == "dX" else "v" if n == "dY" else n)
                                 for n in (names[i] for i in keep)])
    minimal = control.minreal(reduced, tol=tol, verbose=False)
    return LinearModel(full=full, wheels=wheels, minimal=minimal, operating_point=x0)
