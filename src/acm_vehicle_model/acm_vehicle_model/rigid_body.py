"""6-DOF rigid body of the chassis (thesis sections 5.3, 5.6, 5.7) at constant forward speed.

State x = (X, Y, Z, Φ, Θ, Ψ, vx, vy, vz, p, q, r): earth-frame position of the CG, Z-Y-X Euler
angles, body-frame velocity and body-frame angular velocity. Newton–Euler in the body frame
with the ω× terms (eq. 5.2):

    m (v̇ + ω × v) = Σ F_i + m g_body,    J ω̇ + ω × (J ω) = Σ r_i × F_i

Wheel forces act in the road plane (lateral force F_y,i ⟂ to the wheel heading Ψ + δ_i) and
vertically (normal force F_N,i); they are projected into body axes with the exact rotation
Rx(Φ)ᵀ Ry(Θ)ᵀ. The thesis prints a small-angle version of that projection (section 5.3) in
which the sign of the F_c sin δ · sin Θ term in F_z differs and cross terms are dropped.

Constant forward speed (as in the thesis): v̇x = 0 is imposed; the longitudinal force that this
takes is supplied by the corner modules' drives and acts through the CG (no pitch moment).

Free speed (the full corner, docs/corner.md; ``ROAD`` constants, flag P_FREE): each corner's
load has a fourth column, its longitudinal force F_x along the wheel heading; v̇x follows from
the forces, the aerodynamic drag −½ρC_dA·|v|·vx acts along the body's x axis through the CG,
and gravity is the road's: a plane road of grade θ_g (rising along earth X) and bank φ_b
(rising to earth +Y) is the flat road z = 0 under the gravity g_road = g·(−sin θ_g,
−cos θ_g sin φ_b, −cos θ_g cos φ_b), rotated into body axes with the full R(Φ,Θ,Ψ)ᵀ.
Without the flag every force and every line of the held-speed equations is as it was.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from .aero import N_WIND, W_ARM, W_HEIGHT, W_SPEED, Crosswind, crosswind_force, crosswind_params
from .corners import CornerGeometry, corner_params
from .exchange import ChassisState
from .geometry import Quat, Vec3, euler_to_quaternion
from .jit import kernel
from .params import VehicleParams, required
from .vehicle import constants

STATE_NAMES: tuple[str, ...] = (
    "X", "Y", "Z", "roll", "pitch", "yaw", "vx", "vy", "vz", "p", "q", "r",
)
N_STATES = len(STATE_NAMES)
State = tuple[float, ...]
Array = npt.NDArray[np.float64]
AIR_DENSITY = 1.2  # [kg/m³] where the vehicle file has no aerodynamics section (ISA, rounded)


@dataclass(frozen=True, slots=True)
class WheelLoad:
    """What the chassis needs from one corner: its steering angle and tire forces."""

    steer_angle: float
    normal_force: float
    lateral_force: float


def initial_state(params: VehicleParams, speed: float | None = None) -> State:
    """Straight-ahead static equilibrium at the configured speed (or at ``speed`` [m/s]:
    a free-speed run that starts at another, from rest for instance)."""
    v = params.simulation.speed if speed is None else speed
    return (0.0, 0.0, params.body.cg_height, 0.0, 0.0, 0.0, v, 0.0, 0.0, 0.0, 0.0, 0.0)


# The chassis constants as the compiled kernels take them (float64 vector, these indices),
# followed by the four contact points (x, y, z) relative to the CG, FL..RR.
P_MASS, P_JX, P_JY, P_JZ, P_WEIGHT, P_GRAVITY = range(6)
P_CONTACTS = 6
P_WIND = P_CONTACTS + 12  # then the crosswind's constants (aero.N_WIND; all 0: no wind)
# Then free speed: its flag, ½ρC_dA [kg/m] and the road's gravity (earth axes) [m/s²].
P_FREE = P_WIND + N_WIND
P_DRAG, P_ROAD_G = P_FREE + 1, P_FREE + 2
N_CHASSIS_PARAMS = P_ROAD_G + 3
# One row per corner: (δ, F_N, F_y), the corner's report as the chassis integrates it; a
# fourth column F_x [N] along the wheel heading where the speed is free.
L_STEER, L_NORMAL, L_LATERAL, L_LONGITUDINAL = range(4)


@dataclass(frozen=True)
class Road:
    """The road of a free-speed run: grade θ_g (tan: 0.10 is 10 %) and bank φ_b [rad]."""

    grade: float = 0.0
    bank: float = 0.0

    def gravity(self, g: float) -> tuple[float, float, float]:
        """g_road in earth axes [m/s²]."""
        theta = math.atan(self.grade)
        return (-g * math.sin(theta), -g * math.cos(theta) * math.sin(self.bank),
                -g * math.cos(theta) * math.cos(self.bank))


@kernel
def road_forces(loads: Array, out: Array) -> None:
    """Each corner's force in the road frame (x along the heading, z up): the lateral force
    F_y ⟂ to the wheel heading Ψ + δ (and F_x along it, if ``loads`` has the column), and
    F_N; (4, 3) ``out``. Held over a step (ZOH)."""
    longitudinal = loads.shape[1] > L_LONGITUDINAL
    for i in range(4):
        delta, f_lateral = loads[i, L_STEER], loads[i, L_LATERAL]
        cd, sd = math.cos(delta), math.sin(delta)
        if longitudinal:
            f_x = loads[i, L_LONGITUDINAL]
            out[i, 0] = f_x * cd - f_lateral * sd
            out[i, 1] = f_x * sd + f_lateral * cd
        else:
            out[i, 0] = -f_lateral * sd
            out[i, 1] = f_lateral * cd
        out[i, 2] = loads[i, L_NORMAL]


@kernel
def wind_force(cp: Array, x: Array, out: Array) -> None:
    """Row 4 of the road-frame forces ``out``: the crosswind's side force for state ``x``
    (left as it is without wind: ``derivative_into`` reads it only with wind)."""
    if cp[P_WIND + W_SPEED] != 0.0:
        out[4, 0] = 0.0
        out[4, 1] = crosswind_force(cp[P_WIND:], x)
        out[4, 2] = 0.0


@kernel
def road_gravity(cp: Array, roll: float, pitch: float, yaw: float) -> Vec3:
    """The road's gravity (free speed) in body axes: R(Φ,Θ,Ψ)ᵀ g_road [m/s²]."""
    gx, gy, gz = cp[P_ROAD_G], cp[P_ROAD_G + 1], cp[P_ROAD_G + 2]
    cphi, sphi = math.cos(roll), math.sin(roll)
    cth, sth = math.cos(pitch), math.sin(pitch)
    cpsi, spsi = math.cos(yaw), math.sin(yaw)
    e0 = cpsi * gx + spsi * gy  # into the heading frame, then through pitch and roll
    e1 = -spsi * gx + cpsi * gy
    h0 = cth * e0 - sth * gz
    h2 = sth * e0 + cth * gz
    return h0, cphi * e1 + sphi * h2, -sphi * e1 + cphi * h2


@kernel
def derivative_into(cp: Array, x: Array, forces: Array, out: Array) -> None:
    """ẋ into ``out`` for the state ``x``, the chassis constants ``cp`` and the corners'
    road-frame forces (``road_forces``)."""
    roll, pitch, yaw = x[3], x[4], x[5]
    vx, vy, vz, p, q, r = x[6], x[7], x[8], x[9], x[10], x[11]
    cphi, sphi = math.cos(roll), math.sin(roll)
    cth, sth = math.cos(pitch), math.sin(pitch)
    cpsi, spsi = math.cos(yaw), math.sin(yaw)

    fx = fy = fz = 0.0
    mx = my = mz = 0.0
    # The corners' forces, then (row 4, if there is wind) the crosswind's at its centre of
    # pressure; without wind the sums are the four corners' alone, bit for bit.
    windy = cp[P_WIND + W_SPEED] != 0.0
    for i in range(5 if windy else 4):
        # Road frame -> body frame: Rx(Φ)ᵀ Ry(Θ)ᵀ.
        rx_, ry_, rz_ = forces[i, 0], forces[i, 1], forces[i, 2]
        gx = cth * rx_ - sth * rz_
        gz = sth * rx_ + cth * rz_
        bx = gx
        by = cphi * ry_ + sphi * gz
        bz = -sphi * ry_ + cphi * gz
        if i < 4:
            j = P_CONTACTS + 3 * i
            px, py, pz = cp[j], cp[j + 1], cp[j + 2]
        else:
            px, py, pz = cp[P_WIND + W_ARM], 0.0, cp[P_WIND + W_HEIGHT]
        fx += bx
        fy += by
        fz += bz
        mx += py * bz - pz * by
        my += pz * bx - px * bz
        mz += px * by - py * bx

    free = cp[P_FREE] != 0.0
    if free:
        # The road's gravity in body axes; the drag along body x.
        m = cp[P_MASS]
        gbx, gby, gbz = road_gravity(cp, roll, pitch, yaw)
        fx += m * gbx
        fy += m * gby
        fz += m * gbz
        speed = math.sqrt(vx * vx + vy * vy + vz * vz)
        fx -= cp[P_DRAG] * speed * vx
    else:
        # Gravity in body axes: Rx(Φ)ᵀ Ry(Θ)ᵀ (0, 0, −m g).
        w = cp[P_WEIGHT]
        fx += w * sth
        fy += -w * cth * sphi
        fz += -w * cth * cphi

    m = cp[P_MASS]
    vx_dot = fx / m - (q * vz - r * vy) if free else 0.0
    vy_dot = fy / m - (r * vx - p * vz)
    vz_dot = fz / m - (p * vy - q * vx)
    jx, jy, jz = cp[P_JX], cp[P_JY], cp[P_JZ]
    p_dot = (mx - (jz - jy) * q * r) / jx
    q_dot = (my - (jx - jz) * r * p) / jy
    r_dot = (mz - (jy - jx) * p * q) / jz

    # Euler-angle kinematics (Z-Y-X) and earth-frame velocity v_XYZ = R v_xyz (eq. 5.3).
    tth = sth / cth
    r00, r01, r02 = cpsi * cth, cpsi * sth * sphi - spsi * cphi, cpsi * sth * cphi + spsi * sphi
    r10, r11, r12 = spsi * cth, spsi * sth * sphi + cpsi * cphi, spsi * sth * cphi - cpsi * sphi
    r20, r21, r22 = -sth, cth * sphi, cth * cphi
    out[0] = r00 * vx + r01 * vy + r02 * vz
    out[1] = r10 * vx + r11 * vy + r12 * vz
    out[2] = r20 * vx + r21 * vy + r22 * vz
    out[3] = p + (q * sphi + r * cphi) * tth
    out[4] = q * cphi - r * sphi
    out[5] = (q * sphi + r * cphi) / cth
    out[6] = vx_dot
    out[7] = vy_dot
    out[8] = vz_dot
    out[9] = p_dot
    out[10] = q_dot
    out[11] = r_dot


@kernel
def derivative(cp: Array, x: Array, loads: Array) -> Array:
    """ẋ for the state ``x``, the chassis constants ``cp`` and the (4, 3) corner loads."""
    forces = np.empty((5, 3))
    road_forces(loads, forces)
    wind_force(cp, x, forces)
    out = np.empty(N_STATES)
    derivative_into(cp, x, forces, out)
    return out


@kernel
def rk4_into(cp: Array, x: Array, loads: Array, dt: float, substeps: int, forces: Array,
             scratch: Array) -> None:
    """Advance ``x`` in place by ``dt`` with classical RK4 in ``substeps`` steps, corner
    loads and crosswind held (ZOH); work space: ``forces`` (5, 3) and ``scratch`` (5, 12)."""
    h = dt / substeps
    k1, k2, k3, k4, tmp = scratch[0], scratch[1], scratch[2], scratch[3], scratch[4]
    road_forces(loads, forces)
    wind_force(cp, x, forces)
    for _ in range(substeps):
        derivative_into(cp, x, forces, k1)
        for i in range(N_STATES):
            tmp[i] = x[i] + (0.5 * h) * k1[i]
        derivative_into(cp, tmp, forces, k2)
        for i in range(N_STATES):
            tmp[i] = x[i] + (0.5 * h) * k2[i]
        derivative_into(cp, tmp, forces, k3)
        for i in range(N_STATES):
            tmp[i] = x[i] + h * k3[i]
        derivative_into(cp, tmp, forces, k4)
        for i in range(N_STATES):
            x[i] = x[i] + (h / 6.0) * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])


@kernel
def rk4_step(cp: Array, x: Array, loads: Array, dt: float, substeps: int) -> Array:
    """``rk4_into`` on a copy of ``x``: the state after ``dt``."""
    out = x.copy()
    rk4_into(cp, out, loads, dt, substeps, np.empty((5, 3)), np.empty((5, N_STATES)))
    return out


@kernel
def specific_force(cp: Array, x: Array, loads: Array) -> tuple[float, float, float]:
    """What an accelerometer at the CG reads: (ΣF_i)/m in body axes (gravity excluded)."""
    xdot = derivative(cp, x, loads)
    roll, pitch = x[3], x[4]
    vx, vy, vz, p, q, r = x[6], x[7], x[8], x[9], x[10], x[11]
    g = cp[P_GRAVITY]
    cth = math.cos(pitch)
    # Specific force = a − g_body with a = v̇ + ω × v, g_body = (g sΘ, −g cΘ sΦ, −g cΘ cΦ).
    ax = xdot[6] + (q * vz - r * vy)
    ay = xdot[7] + (r * vx - p * vz)
    az = xdot[8] + (p * vy - q * vx)
    if cp[P_FREE] != 0.0:
        gbx, gby, gbz = road_gravity(cp, roll, pitch, x[5])
        return ax - gbx, ay - gby, az - gbz
    return (ax - g * math.sin(pitch), ay + g * cth * math.sin(roll),
            az + g * cth * math.cos(roll))


def drag_constant(params: VehicleParams) -> float:
    """k = ½ρC_dA [kg/m] of free speed: the drag is k·|v|·v_x (ρ of the aerodynamics section,
    AIR_DENSITY without one)."""
    load = required(params.road_load, "road_load", "free speed")
    aero = params.aerodynamics
    density = aero.air_density if aero is not None else AIR_DENSITY
    return 0.5 * density * load.drag_area


def chassis_params(params: VehicleParams, wind: Crosswind | None = None,
                   road: Road | None = None) -> Array:
    """The chassis constants; ``road`` given: free speed on that road (the full corner)."""
    body = params.body
    k = constants(params)
    contacts = [v for geom in k.corners for v in geom.position]
    free: list[float] = [0.0, 0.0, 0.0, 0.0, 0.0]
    if road is not None:
        free = [1.0, drag_constant(params), *road.gravity(params.environment.gravity)]
    return np.array([body.mass, body.inertia_xx, body.inertia_yy, body.inertia_zz, k.weight,
                     params.environment.gravity,
                     *contacts, *crosswind_params(params, wind), *free])


def pack_loads(loads: Sequence[WheelLoad]) -> Array:
    if len(loads) != 4:
        raise ValueError(f"loads: expected one per corner (4), got {len(loads)}")
    return np.array([(w.steer_angle, w.normal_force, w.lateral_force) for w in loads],
                    dtype=np.float64)


class ChassisModel:
    """The body equations for one parameter set (constants packed once for the kernels)."""

    def __init__(self, params: VehicleParams) -> None:
        self.params = params
        self.geometry: tuple[CornerGeometry, ...] = constants(params).corners
        self.packed = chassis_params(params)
        # The corners' constants too, for callers that evaluate their forces per step.
        self.corner_packs = tuple(corner_params(params, g) for g in self.geometry)

    def derivative(self, x: Sequence[float], loads: Sequence[WheelLoad]) -> State:
        """ẋ for the state ``x`` and the four corners' forces."""
        return tuple(derivative(self.packed, _state(x), pack_loads(loads)).tolist())

    def step(self, x: Sequence[float], loads: Sequence[WheelLoad], dt: float,
             substeps: int) -> State:
        """Advance ``dt`` with classical RK4 in ``substeps`` steps, corner forces held (ZOH)."""
        return tuple(rk4_step(self.packed, _state(x), pack_loads(loads), float(dt),
                              int(substeps)).tolist())

    def specific_force(self, x: Sequence[float],
                       loads: Sequence[WheelLoad]) -> tuple[float, float, float]:
        """What an accelerometer at the CG reads: (ΣF_i)/m in body axes (gravity excluded)."""
        return specific_force(self.packed, _state(x), pack_loads(loads))


def _state(x: Sequence[float]) -> Array:
    arr = np.asarray(x, dtype=np.float64)
    if arr.shape != (N_STATES,):
        raise ValueError(f"state: expected {N_STATES} values, got shape {arr.shape}")
    return arr


@kernel
def corner_inputs(x: Array) -> tuple[Vec3, Quat, Vec3, Vec3]:
    """(position, orientation quaternion, linear velocity, angular velocity) of state ``x``:
    what the corner modules receive (the nav_msgs/Odometry fields)."""
    return ((x[0], x[1], x[2]), euler_to_quaternion(x[3], x[4], x[5]), (x[6], x[7], x[8]),
            (x[9], x[10], x[11]))


def to_wire(step: int, x: Sequence[float] | Array) -> ChassisState:
    """The chassis state as published."""
    position, orientation, velocity, omega = corner_inputs(np.asarray(x, dtype=np.float64))
    return ChassisState(step, position, orientation, velocity, omega)
