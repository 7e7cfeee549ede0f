"""The multibody plant: the car as MuJoCo bodies and joints (docs/multibody.md).

Bodies: the sprung body on six joints (slides X, Y, Z in the earth frame, then hinges yaw,
pitch, roll: MuJoCo applies a body's joints in order, so the angles are the thesis's Z-Y-X
Euler angles and the 12 body states read off directly), and per corner a wheel body
(unsprung mass) on a slide joint along the body's z axis with the suspension spring and
damper (MuJoCo joint stiffness/damping; damping implicit). An axle's anti-roll bar is a fixed
tendon s_left − s_right with a stiffness. Contacts are off: the road is the plane z = 0 and
the tire's vertical spring F_z = k_t·(r0 − z_wheel) − c_t·ż_wheel acts on the wheel at every
MuJoCo step (``applied_forces``), as do the corners' lateral forces (held over the exchange
step, along each wheel's heading Ψ + δ at its contact point), the roll-centre (jacking) force
pairs and the drive force that holds the forward speed (constant speed, as in the simple
plant). With the full corner (a ``Road``: free speed) the drive force goes: each corner's
F_x acts along its wheel's heading at the contact point, the drag −½ρC_dA|v|v_x along the
body's x axis through the CG, and gravity is the road's (MuJoCo's gravity tilted by the
grade and bank, as the simple plant's). Semi-implicit Euler, ``multibody.timestep`` per
step.

What the corners get (``wheels``, one row per corner, ``W_*``): the contact point, its
velocity in the hub frame (x along the body's heading in the road plane: the wheel frame
before steering), the tire's vertical load and the wheel's inclination γ (body roll plus the
camber gain times the suspension travel).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

import mujoco
import numpy as np
import numpy.typing as npt

from .aero import W_ARM, W_HEIGHT, W_SPEED, Crosswind, crosswind_force, crosswind_params
from .corners import CORNERS
from .exchange import ChassisState, WheelState
from .geometry import Vec3, euler_to_matrix
from .jit import kernel
from .params import Multibody, ParameterError, VehicleParams, check_multibody
from .plant import DivergenceError
from .rigid_body import N_STATES, Road, corner_inputs, drag_constant
from .vehicle import constants

Array = npt.NDArray[np.float64]

# qpos / qvel layout (one DOF per joint).
Q_X, Q_Y, Q_Z, Q_YAW, Q_PITCH, Q_ROLL = range(6)
Q_SUSPENSION = 6  # FL, FR, RL, RR travel s_i (> 0: wheel up towards the body) [m]
NQ = Q_SUSPENSION + 4
JOINT_STATES = ("s_fl", "s_fr", "s_rl", "s_rr", "ds_fl", "ds_fr", "ds_rl", "ds_rr")

# Per-corner constants of ``applied_forces`` (rows FL..RR).
G_X, G_Y, G_HUB_Z, G_RADIUS, G_FREE_RADIUS, G_K_TIRE, G_C_TIRE, G_JACK, G_CAMBER, G_SIDE = (
    range(10))
N_GEOMETRY = 10
# Vehicle constants of ``applied_forces``.
V_CG_HEIGHT, V_MASS, V_SPEED, V_SPEED_TIME, V_GRAVITY, V_FREE, V_DRAG = range(7)
SPEED_TIME_CONSTANT = 0.02  # [s] of the drive force's speed feedback (on top of the exact part)
# One row per corner of what the corners receive.
W_X, W_Y, W_Z, W_VX, W_VY, W_LOAD, W_INCLINATION = range(7)
N_WHEEL = 7
# What ``applied_forces`` holds per corner: (δ, F_y) of the corners' last report.
L_STEER, L_LATERAL, L_LONGITUDINAL = 0, 2, 3  # columns of the loads rows (δ, F_N, F_y[, F_x])

# A state beyond these is a numerical blow-up, not a manoeuvre
# (docs/multibody.md#bounds-a-blow-up-stops-the-run).
MAX_ANGLE = 1.0  # roll and pitch [rad]
MAX_TRAVEL = 0.25  # suspension travel [m]


# MuJoCo's warnings (a non-finite or huge qpos/qvel/qacc, after which it resets the state)
# come here instead of its stderr print, so a blow-up reads as one line (``_check``).
_mujoco_warnings: list[str] = []


def _keep_warning(text: str) -> None:
    _mujoco_warnings.append(" ".join(text.split()))


@dataclass(frozen=True)
class Layout:
    """The numbers the model is built from (also what docs and tests check)."""

    sprung_mass: float
    sprung_cg: Vec3  # relative to the vehicle's CG, body frame [m]
    sprung_inertia: Vec3  # about the sprung CG [kg*m^2]
    wheel_centres: tuple[Vec3, ...]  # relative to the vehicle's CG at static equilibrium [m]
    static_loads: tuple[float, ...]  # tire load per corner at rest [N]
    spring_preloads: tuple[float, ...]  # suspension spring force per corner at rest [N]
    free_radii: tuple[float, ...]  # unloaded tire radius per corner [m]


def layout(params: VehicleParams) -> Layout:
    mb = _multibody(params)
    radius = loaded_radius(params)
    body, g = params.body, params.environment.gravity
    centres, loads, preloads, masses, radii = [], [], [], [], []
    for c, geom in zip(CORNERS, constants(params).corners, strict=True):
        x, y, _ = geom.position
        m_u = mb.unsprung_mass_front if c.is_front else mb.unsprung_mass_rear
        centres.append((x, y, radius - body.cg_height))
        loads.append(geom.static_load)
        preloads.append(geom.static_load - m_u * g)
        masses.append(m_u)
        radii.append(radius + geom.static_load / mb.tire_vertical_stiffness)
    m_s = body.mass - sum(masses)
    # The vehicle's CG stays where the body section puts it: the sprung CG moves to balance
    # the wheels, and the sprung inertia is the vehicle's minus what the wheels carry.
    wheels = list(zip(masses, centres, strict=True))
    sx = -sum(m * p[0] for m, p in wheels) / m_s
    sz = -sum(m * p[2] for m, p in wheels) / m_s
    jxx = body.inertia_xx - sum(m * (p[1] ** 2 + p[2] ** 2) for m, p in wheels)
    jyy = body.inertia_yy - sum(m * (p[0] ** 2 + p[2] ** 2) for m, p in wheels)
    jzz = body.inertia_zz - sum(m * (p[0] ** 2 + p[1] ** 2) for m, p in wheels)
    jxx -= m_s * sz ** 2
    jyy -= m_s * (sx ** 2 + sz ** 2)
    jzz -= m_s * sx ** 2
    for name, j in (("inertia_xx", jxx), ("inertia_yy", jyy), ("inertia_zz", jzz)):
        if j <= 0.0:
            raise ParameterError(
                f"body.{name}: the wheels (multibody.unsprung_mass_*) carry all of it; the "
                f"sprung body would have {j:g} kg*m^2")
    return Layout(m_s, (sx, 0.0, sz), (jxx, jyy, jzz), tuple(centres), tuple(loads),
                  tuple(preloads), tuple(radii))


def _multibody(params: VehicleParams) -> Multibody:
    return check_multibody(params)


def loaded_radius(params: VehicleParams) -> float:
    """The wheel's loaded radius (the wheel section's, which check_multibody requires)."""
    check_multibody(params)
    assert params.wheel is not None
    return params.wheel.loaded_radius


def mjcf(params: VehicleParams, road: Road | None = None) -> str:
    """The MuJoCo model (MJCF) of the vehicle (on ``road``: its gravity, the free speed's)."""
    mb = _multibody(params)
    lay = layout(params)
    body, g = params.body, params.environment.gravity
    wheels = []
    for i, c in enumerate(CORNERS):
        susp = params.suspension_front if c.is_front else params.suspension_rear
        m_u = mb.unsprung_mass_front if c.is_front else mb.unsprung_mass_rear
        x, y, z = lay.wheel_centres[i]
        # Spring force on the wheel −k·(s − s_ref): the preload at s = 0 (static equilibrium).
        springref = -lay.spring_preloads[i] / susp.stiffness
        # A wheel's own inertia (a 0.3 m, 20 kg disc spun about y); it rides with the body.
        wheels.append(f"""
      <body name="{c.label}_wheel" pos="{x!r} {y!r} {z!r}">
        <joint name="{c.label}_suspension" type="slide" axis="0 0 1"
               stiffness="{susp.stiffness!r}" damping="{susp.damping!r}"
               springref="{springref!r}"/>
        <inertial pos="0 0 0" mass="{m_u!r}" diaginertia="0.5 0.9 0.5"/>
      </body>""")
    tendons = []
    for axle, left, right in (("front", "fl", "fr"), ("rear", "rl", "rr")):
        stiffness = getattr(mb, f"anti_roll_stiffness_{axle}")
        track = 2.0 * (body.half_track_front if axle == "front" else body.half_track_rear)
        if stiffness > 0.0:
            # Roll stiffness K_φ [N·m/rad] as a spring on s_left − s_right: K_φ / track².
            tendons.append(f"""
    <fixed name="anti_roll_{axle}" stiffness="{stiffness / track ** 2!r}" springlength="0">
      <joint joint="{left}_suspension" coef="1"/>
      <joint joint="{right}_suspension" coef="-1"/>
    </fixed>""")
    sx, sy, sz = lay.sprung_cg
    jx, jy, jz = lay.sprung_inertia
    # (held speed: the string as before, so the model is the same bits)
    gravity = f"0 0 {-g!r}" if road is None else " ".join(repr(a) for a in road.gravity(g))
    return f"""<mujoco model="acm_vehicle">
  <compiler angle="radian"/>
  <option timestep="{mb.timestep!r}" integrator="Euler" gravity="{gravity}">
    <flag contact="disable" constraint="disable" warmstart="disable"/>
  </option>
  <worldbody>
    <body name="chassis" pos="0 0 {body.cg_height!r}">
      <joint name="X" type="slide" axis="1 0 0"/>
      <joint name="Y" type="slide" axis="0 1 0"/>
      <joint name="Z" type="slide" axis="0 0 1"/>
      <joint name="yaw" type="hinge" axis="0 0 1"/>
      <joint name="pitch" type="hinge" axis="0 1 0"/>
      <joint name="roll" type="hinge" axis="1 0 0"/>
      <inertial pos="{sx!r} {sy!r} {sz!r}" mass="{lay.sprung_mass!r}"
                diaginertia="{jx!r} {jy!r} {jz!r}"/>{''.join(wheels)}
    </body>
  </worldbody>
  <tendon>{''.join(tendons)}
  </tendon>
</mujoco>
"""


def geometry_table(params: VehicleParams, road: Road | None = None) -> tuple[Array, Array]:
    """(per-corner constants (4, N_GEOMETRY), vehicle constants) of ``applied_forces``
    (``road``: the free speed's, with the drag and without the drive)."""
    mb = _multibody(params)
    lay = layout(params)
    body, radius = params.body, loaded_radius(params)
    rows = []
    for i, c in enumerate(CORNERS):
        x, y, z = lay.wheel_centres[i]
        half_track = body.half_track_front if c.is_front else body.half_track_rear
        h_rc = mb.roll_centre_height_front if c.is_front else mb.roll_centre_height_rear
        gain = mb.camber_gain_front if c.is_front else mb.camber_gain_rear
        rows.append((x, y, z, radius, lay.free_radii[i], mb.tire_vertical_stiffness,
                     mb.tire_vertical_damping, h_rc / half_track, gain, math.copysign(1.0, y)))
    free = (1.0, drag_constant(params)) if road is not None else (0.0, 0.0)
    vehicle = np.array([body.cg_height, body.mass, params.simulation.speed,
                        SPEED_TIME_CONSTANT, params.environment.gravity, *free])
    return np.array(rows), vehicle


@kernel
def applied_forces(geo: Array, veh: Array, qpos: Array, qvel: Array, loads: Array,
                   qfrc: Array, wheels: Array, external: Array) -> None:
    """Generalised forces ``qfrc`` of the tires (vertical spring, lateral force of the
    corners' ``loads`` rows (δ, ·, F_y[, F_x])), the roll-centre force pairs and the drive
    (with free speed: the drag instead), for the state (``qpos``, ``qvel``); the corners' view
    of that state into ``wheels`` (4, N_WHEEL) and the sum of the road's and the drive's (the
    drag's) forces, body axes, into ``external`` (3,).
    """
    free = veh[V_FREE] != 0.0
    yaw, pitch, roll = qpos[Q_YAW], qpos[Q_PITCH], qpos[Q_ROLL]
    cy, sy = math.cos(yaw), math.sin(yaw)
    (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = euler_to_matrix(roll, pitch, yaw)
    # Joint axes in the earth frame (the hinges turn about the vehicle's CG).
    ay = (0.0, 0.0, 1.0)
    ap = (-sy, cy, 0.0)
    ar = (r00, r10, r20)
    dyaw, dpitch, droll = qvel[Q_YAW], qvel[Q_PITCH], qvel[Q_ROLL]
    wx = dpitch * ap[0] + droll * ar[0]
    wy = dpitch * ap[1] + droll * ar[1]
    wz = dyaw + droll * ar[2]
    vx_e, vy_e, vz_e = qvel[Q_X], qvel[Q_Y], qvel[Q_Z]
    cgz = veh[V_CG_HEIGHT] + qpos[Q_Z]

    for j in range(NQ):
        qfrc[j] = 0.0
    fx_total = 0.0  # along the body's x axis, every force but the drive's
    ex = ey = ez = 0.0  # the road's forces, earth frame
    for i in range(4):
        s, ds = qpos[Q_SUSPENSION + i], qvel[Q_SUSPENSION + i]
        bx, by = geo[i, G_X], geo[i, G_Y]
        bz = geo[i, G_HUB_Z] + s  # wheel centre, body frame
        cz = bz - geo[i, G_RADIUS]  # the wheel's point at the road at rest
        # Wheel centre and contact point relative to the CG, earth frame.
        hx = r00 * bx + r01 * by + r02 * bz
        hy = r10 * bx + r11 * by + r12 * bz
        hz = r20 * bx + r21 * by + r22 * bz
        px = r00 * bx + r01 * by + r02 * cz
        py = r10 * bx + r11 * by + r12 * cz
        pz = r20 * bx + r21 * by + r22 * cz
        # Velocities: v + ω × r + ṡ·z_body.
        h_dz = vz_e + (wx * hy - wy * hx) + ds * r22
        c_dx = vx_e + (wy * pz - wz * py) + ds * r02
        c_dy = vy_e + (wz * px - wx * pz) + ds * r12
        wheel_height = cgz + hz
        # Tire vertical spring and damper, pushing only.
        deflection = geo[i, G_FREE_RADIUS] - wheel_height
        load = 0.0
        if deflection > 0.0:
            load = geo[i, G_K_TIRE] * deflection - geo[i, G_C_TIRE] * h_dz
            if load < 0.0:
                load = 0.0
        # The corner's lateral force along the wheel's heading Ψ + δ, in the road plane.
        heading = yaw + loads[i, L_STEER]
        f_lat = loads[i, L_LATERAL]
        ch, sh = math.cos(heading), math.sin(heading)
        if free:
            f_lon = loads[i, L_LONGITUDINAL]
            fx = f_lon * ch - f_lat * sh
            fy = f_lon * sh + f_lat * ch
        else:
            fx = -f_lat * sh
            fy = f_lat * ch
        fz = load
        # Point force on the wheel at the contact point: J^T F.
        qfrc[Q_X] += fx
        qfrc[Q_Y] += fy
        qfrc[Q_Z] += fz
        ex += fx
        ey += fy
        ez += fz
        mx = py * fz - pz * fy
        my = pz * fx - px * fz
        mz = px * fy - py * fx
        qfrc[Q_YAW] += mx * ay[0] + my * ay[1] + mz * ay[2]
        qfrc[Q_PITCH] += mx * ap[0] + my * ap[1] + mz * ap[2]
        qfrc[Q_ROLL] += mx * ar[0] + my * ar[1] + mz * ar[2]
        # Roll centre at h_rc: the links carry F_y·h_rc/c of vertical force between body and
        # wheel (geometric load transfer); on the joint: the wheel pushed down, the body up.
        jack = -geo[i, G_SIDE] * geo[i, G_JACK] * f_lat
        qfrc[Q_SUSPENSION + i] += fx * r02 + fy * r12 + fz * r22 - jack
        fx_total += fx * r00 + fy * r10 + fz * r20
        # The corners' view.
        wheels[i, W_X] = qpos[Q_X] + px
        wheels[i, W_Y] = qpos[Q_Y] + py
        wheels[i, W_Z] = cgz + pz
        wheels[i, W_VX] = cy * c_dx + sy * c_dy
        wheels[i, W_VY] = -sy * c_dx + cy * c_dy
        wheels[i, W_LOAD] = load
        wheels[i, W_INCLINATION] = roll - geo[i, G_SIDE] * geo[i, G_CAMBER] * s

    # Drive: what keeps v̇x = 0 in the body frame, m (q vz − r vy) − ΣF_x, plus a feedback
    # on the speed error for what the wheels' own motion adds.
    m, g = veh[V_MASS], veh[V_GRAVITY]
    u = r00 * vx_e + r10 * vy_e + r20 * vz_e
    v = r01 * vx_e + r11 * vy_e + r21 * vz_e
    w = r02 * vx_e + r12 * vy_e + r22 * vz_e
    q = r01 * wx + r11 * wy + r21 * wz
    r = r02 * wx + r12 * wy + r22 * wz
    if free:  # no drive: the drag, along the body's x axis
        drive = -veh[V_DRAG] * math.sqrt(u * u + v * v + w * w) * u
    else:
        fx_total += -m * g * r20
        drive = m * (q * w - r * v) - fx_total - m * (u - veh[V_SPEED]) / veh[V_SPEED_TIME]
    qfrc[Q_X] += drive * r00
    qfrc[Q_Y] += drive * r10
    qfrc[Q_Z] += drive * r20
    external[0] = ex * r00 + ey * r10 + ez * r20 + drive
    external[1] = ex * r01 + ey * r11 + ez * r21
    external[2] = ex * r02 + ey * r12 + ez * r22


@kernel
def body_point_force(qpos: Array, arm: float, height: float, side: float,
                     qfrc: Array) -> None:
    """Add to ``qfrc`` the generalised forces of a road-frame side force ``side`` (+ = left,
    horizontal, ⟂ to the heading) acting on the sprung body at (``arm``, 0, ``height``)
    from the CG in body axes: the crosswind at its centre of pressure."""
    yaw, pitch, roll = qpos[Q_YAW], qpos[Q_PITCH], qpos[Q_ROLL]
    cy, sy = math.cos(yaw), math.sin(yaw)
    cp, sp = math.cos(pitch), math.sin(pitch)
    (r00, _, r02), (r10, _, r12), (r20, _, r22) = euler_to_matrix(roll, pitch, yaw)
    px = r00 * arm + r02 * height
    py = r10 * arm + r12 * height
    pz = r20 * arm + r22 * height
    fx, fy = -side * sy, side * cy
    qfrc[Q_X] += fx
    qfrc[Q_Y] += fy
    mx, my, mz = -pz * fy, pz * fx, px * fy - py * fx
    qfrc[Q_YAW] += mz
    qfrc[Q_PITCH] += -sy * mx + cy * my
    qfrc[Q_ROLL] += cy * cp * mx + sy * cp * my - sp * mz


@kernel
def body_state(veh: Array, qpos: Array, qvel: Array, out: Array) -> None:
    """The 12 body states of the simple plant's layout (X, Y, Z, Φ, Θ, Ψ, body-frame v, ω)
    and the joint states (travel, travel rate per corner) into ``out`` (12 + 8)."""
    yaw, pitch, roll = qpos[Q_YAW], qpos[Q_PITCH], qpos[Q_ROLL]
    cp, sp = math.cos(pitch), math.sin(pitch)
    cr, sr = math.cos(roll), math.sin(roll)
    (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = euler_to_matrix(roll, pitch, yaw)
    out[0], out[1], out[2] = qpos[Q_X], qpos[Q_Y], veh[V_CG_HEIGHT] + qpos[Q_Z]
    out[3], out[4], out[5] = roll, pitch, yaw
    vx_e, vy_e, vz_e = qvel[Q_X], qvel[Q_Y], qvel[Q_Z]
    out[6] = r00 * vx_e + r10 * vy_e + r20 * vz_e
    out[7] = r01 * vx_e + r11 * vy_e + r21 * vz_e
    out[8] = r02 * vx_e + r12 * vy_e + r22 * vz_e
    dyaw, dpitch, droll = qvel[Q_YAW], qvel[Q_PITCH], qvel[Q_ROLL]
    # Body rates of Z-Y-X Euler angles.
    out[9] = droll - dyaw * sp
    out[10] = dpitch * cr + dyaw * cp * sr
    out[11] = -dpitch * sr + dyaw * cp * cr
    for i in range(4):
        out[12 + i] = qpos[Q_SUSPENSION + i]
        out[16 + i] = qvel[Q_SUSPENSION + i]


class MultibodyPlant:
    """The vehicle in MuJoCo behind the ``Plant`` interface, with the per-wheel state."""

    kind = "multibody"

    def __init__(self, params: VehicleParams, wind: Crosswind | None = None,
                 road: Road | None = None, start_speed: float | None = None) -> None:
        mb = _multibody(params)
        self._wind = crosswind_params(params, wind)
        self._windy = bool(self._wind[W_SPEED] != 0.0)
        mujoco.set_mju_user_warning(_keep_warning)
        self.model = mujoco.MjModel.from_xml_string(mjcf(params, road))
        self.data = mujoco.MjData(self.model)
        self.geo, self.veh = geometry_table(params, road)
        self.substeps = round(params.simulation.dt_ns / round(mb.timestep * 1e9))
        self.dt = params.simulation.dt
        self.step = 0
        self.data.qvel[Q_X] = params.simulation.speed if start_speed is None else start_speed
        # Views into MuJoCo's arrays, taken once (each attribute access builds a new one).
        self._qpos, self._qvel = self.data.qpos, self.data.qvel
        self._qfrc = self.data.qfrc_applied
        self._full = np.empty(N_STATES + len(JOINT_STATES))
        self.wheels = np.empty((4, N_WHEEL))
        self._held = np.zeros((4, 3 if road is None else 4))
        self._external = np.zeros(3)
        self._mass = params.body.mass
        self._static = np.array(layout(params).static_loads)
        self._refresh()

    def _refresh(self) -> None:
        # The wheels' view and the body state of the current step (forces of the held loads).
        applied_forces(self.geo, self.veh, self._qpos, self._qvel, self._held, self._qfrc,
                       self.wheels, self._external)
        body_state(self.veh, self._qpos, self._qvel, self._full)
        self._check()

    @property
    def state(self) -> Array:
        return self._full[:N_STATES]

    @property
    def digest_state(self) -> Array:
        """The body's 12 states and the 8 joint states (``JOINT_STATES``)."""
        return self._full

    def corner_inputs(self) -> ChassisState:
        position, orientation, velocity, omega = corner_inputs(self.state)
        return ChassisState(self.step, position, orientation, velocity, omega)

    def wheel_states(self) -> tuple[WheelState, ...]:
        return tuple(
            WheelState(self.step, (w[W_X], w[W_Y], w[W_Z]), (w[W_VX], w[W_VY]), w[W_LOAD],
                       w[W_INCLINATION])
            for w in self.wheels.tolist())

    def integrate(self, loads: Array) -> None:
        held = self._held
        held[:, :] = loads
        m, d = self.model, self.data
        # The crosswind's side force of this step's state, held like the corners' forces.
        side = crosswind_force(self._wind, self.state) if self._windy else 0.0
        for _ in range(self.substeps):
            applied_forces(self.geo, self.veh, self._qpos, self._qvel, held, self._qfrc,
                           self.wheels, self._external)
            if side != 0.0:
                body_point_force(self._qpos, self._wind[W_ARM], self._wind[W_HEIGHT], side,
                                 self._qfrc)
            mujoco.mj_step(m, d)
        self.step += 1
        self._refresh()

    def specific_force(self, loads: Array) -> Vec3:
        """(ΣF)/m of the road's and the drive's forces at the current state, body axes (as the
        simple plant's); ``loads`` are the ones held, already in the forces."""
        f = self._external / self._mass
        return (float(f[0]), float(f[1]), float(f[2]))

    def _check(self) -> None:
        if _mujoco_warnings:
            text = _mujoco_warnings[-1].split(". ")[0].rstrip(".")
            _mujoco_warnings.clear()
            dof = re.search(r"DOF (\d+)", text)
            if dof is not None and int(dof.group(1)) < self.model.nv:
                joint = self.model.dof_jntid[int(dof.group(1))]
                text += f" ({mujoco.mj_id2name(self.model, mujoco.mjtObj.mjOBJ_JOINT, joint)})"
            raise DivergenceError(f"step {self.step}: MuJoCo: {text}")
        full = self._full
        if not np.isfinite(full).all() or not np.isfinite(self.wheels).all():
            bad = next((name for name, v in zip(DIGEST_NAMES, full, strict=True)
                        if not math.isfinite(v)), "wheel state")
            raise DivergenceError(f"step {self.step}: {bad} is not finite")
        for name, index, bound in (("roll", 3, MAX_ANGLE), ("pitch", 4, MAX_ANGLE)):
            if abs(full[index]) > bound:
                raise DivergenceError(f"step {self.step}: {name} {full[index]:.3g} rad is "
                                      f"beyond ±{bound:g} rad")
        for i, c in enumerate(CORNERS):
            s = full[N_STATES + i]
            if abs(s) > MAX_TRAVEL:
                raise DivergenceError(f"step {self.step}: suspension travel of {c.label} "
                                      f"{s:.3g} m is beyond ±{MAX_TRAVEL:g} m")


DIGEST_NAMES: tuple[str, ...] = (
    "X", "Y", "Z", "roll", "pitch", "yaw", "vx", "vy", "vz", "p", "q", "r", *JOINT_STATES)
