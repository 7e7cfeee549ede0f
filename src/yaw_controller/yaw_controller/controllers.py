"""The yaw-rate controllers as pure, steppable cores (the nodes only wire topics to them).

Both read, at exchange step k, the gyro yaw rate, the driver's front-steer command and the
rear-wheel angle the corner modules report, and return the rear-steer command for step k
(applied by the rear corners from step k+1 on). See ``design.py`` for the sign conventions.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from acm_vehicle_model.exchange import CornerReport
from acm_vehicle_model.jit import kernel
from acm_vehicle_model.params import VehicleParams
from acm_vehicle_model.reference_model import N_KR_MODEL, kr_at, reference_update

from .gains import (
    FB_FRONT,
    FF_FRONT_R,
    FF_FRONT_RDOT,
    FF_INV_TAU,
    FF_RATIO,
    FF_REAR_R,
    FF_REAR_RDOT,
    N_FEEDFORWARD,
    Design,
)
from .stability import (
    C_FN,
    C_FX,
    C_FY,
    C_HEALTH,
    C_MU,
    C_OMEGA,
    C_REQUEST,
    C_STEER,
    ESC_LAW,
    ICC_LAW,
    N_CORNER_IN,
    N_STABILITY,
    STABILITY_LAWS,
    TV_LAW,
    V_BOUNDED,
    V_HEADING_MAX,
    V_IZ,
    V_K_HEADING,
    V_MU_GIVEN,
    V_SPEED,
    allocate,
    allocate_icc,
    beta_bound,
    beta_update,
    error_rate,
    esc_engaged,
    lateral_force,
    rate_bound,
    release,
    stability_vector,
    vehicle_friction,
    yaw_moment,
)

Array = npt.NDArray[np.float64]


@dataclass(frozen=True, slots=True)
class ControllerInput:
    step: int
    yaw_rate: float  # gyro r [rad/s]
    front_command: float  # driver's δf [rad]
    rear_angle: float  # applied δr, mean of the rear corners' reported angles [rad]
    # The speed the rear wheels measure (the full corner: the faster one's Ω·R_e) [m/s];
    # NaN at held speed, where the controllers act at their design speed throughout.
    wheel_speed: float = math.nan
    # The four corners' states (FL..RR) of this step, and the driver's wheel-torque requests
    # of this step [N·m] (the full corner; zeros at held speed): the stability laws' inputs.
    corners: Sequence[CornerReport] = ()
    requests: Sequence[float] = ()


@dataclass(frozen=True, slots=True)
class ControllerOutput:
    step: int
    rear_command: float  # δr [rad]
    yaw_rate_desired: float  # Ψ̇des [rad/s]
    yaw_rate_error: float  # ΔΨ̇ = Ψ̇ − Ψ̇des [rad/s]
    beta_estimate: float | None  # β̂ [rad] (LQG only)
    # Δδf [rad] the front corners add to the driver's δf from step k+1 (four-wheel-steering
    # laws); 0 for the rear-only laws, whose graph publishes none.
    front_correction: float = 0.0
    # ΔT_i [N·m] each corner adds to the driver's torque request from step k+1 (FL..RR; the
    # stability laws, and any law while a handover from one fades them out).
    torques: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)
    # The car's friction estimate μ̂ the law used (NaN: one that reads none).
    friction: float = math.nan


# Control laws as the kernel selects them (ESC_LAW, TV_LAW, ICC_LAW: ``stability``).
P_LAW, LQG_LAW, FF_LAW, FWS_LAW, HINF_LAW = 0, 1, 2, 3, 4
# Controller memory besides the LQG estimate (float64 vector, these indices): Ψ̇des, the
# fading handover offsets and last raw commands of the rear command and the front correction,
# the reference speed (NaN until the wheels measure one); the stability laws' body-slip and
# friction estimates, ESC's engagement, the four torque changes in force (S_TORQUE..+3) and
# ICC's steering offsets on the front and the rear (S_STEER, +1) and its heading error, the
# last yaw-rate error and its filtered rate (NaN: none yet), and the offsets' share of the
# last raw commands (S_STEER_APPLIED, +1: front, rear).
S_DESIRED, S_OFFSET, S_RAW, S_FRONT_OFFSET, S_FRONT_RAW, S_SPEED = range(6)
S_BETA, S_MU, S_ACTIVE, S_TORQUE, S_STEER, S_HEADING = 6, 7, 8, 9, 13, 15
S_ERROR, S_ERROR_RATE, S_STEER_APPLIED = 16, 17, 18
N_MEMORY = 20

# Towards standstill every law fades out (docs/control.md#towards-standstill): its commands
# scale with (v − FADE_OFF)/(FADE_ON − FADE_OFF) clamped to [0, 1], v the reference speed:
# the faster rear wheel's speed, falling no faster than MAX_DECELERATION (a locked wheel
# does not stop the car; ABS controllers estimate their reference speed the same way).
FADE_OFF, FADE_ON = 2.0, 5.0  # [m/s]
MAX_DECELERATION = 15.0  # [m/s²], beyond what any tire gives


def rear_wheel_speed(reports: Sequence[CornerReport], params: VehicleParams) -> float:
    """``ControllerInput.wheel_speed`` from the four corners' reports (FL..RR) of the full
    corner: the faster rear wheel's Ω·R_e [m/s]."""
    assert params.wheel is not None
    return float(max(reports[2].wheel_speed, reports[3].wheel_speed)
                 * params.wheel.rolling_radius)


@kernel
def speed_fade(s: Array, wheel_speed: float, dt: float) -> float:
    """The share of its commands a law gives at the reference speed the wheels measure
    (``wheel_speed`` NaN: none measured, the whole); updates it in ``s``."""
    if math.isnan(wheel_speed):
        return 1.0
    last = s[S_SPEED]
    v = wheel_speed if math.isnan(last) else max(wheel_speed, last - MAX_DECELERATION * dt)
    s[S_SPEED] = v
    return min(1.0, max(0.0, (v - FADE_OFF) / (FADE_ON - FADE_OFF)))


# A law's gains as one vector (``law_gains``; the kernels index it, a schedule interpolates
# it whole): the static gain on ΔΨ̇, the feedforward gains (``Feedforward.vector``), then for
# an estimate of n states L (n), beta_row (n), Bd (n × 2) and Ad (n × n), row by row.
G_STATIC, G_FF = 0, 1
G_ESTIMATE = G_FF + N_FEEDFORWARD


def gain_size(n: int) -> int:
    """The length of the gain vector of a law with an estimate of ``n`` states."""
    return G_ESTIMATE + 4 * n + n * n


@kernel
def schedule_gains(gains: Array, table: Array, speeds_kmh: Array, speed: float) -> None:
    """``gains`` ← the table's rows (one per grid speed, NaN-padded beyond the grid) at
    ``speed`` [m/s]: ``schedule.scheduled_design``'s interpolation, its arithmetic in its
    order — linear in km/h between grid speeds, the end rows beyond the grid."""
    kmh = speed * 3.6
    last = 0
    while last + 1 < speeds_kmh.shape[0] and not math.isnan(speeds_kmh[last + 1]):
        last += 1
    for i in range(last + 1):
        if abs(kmh - speeds_kmh[i]) < 1e-9:  # on the grid: its design
            gains[:] = table[i]
            return
    clamped = min(max(kmh, speeds_kmh[0]), speeds_kmh[last])
    hi = 0
    while speeds_kmh[hi] < clamped:
        hi += 1
    if speeds_kmh[hi] == clamped:
        gains[:] = table[hi]
        return
    lo = max(hi - 1, 0)
    w = (clamped - speeds_kmh[lo]) / (speeds_kmh[hi] - speeds_kmh[lo])
    for i in range(gains.shape[0]):
        gains[i] = (1.0 - w) * table[lo, i] + w * table[hi, i]


@kernel
def schedule(gains: Array, table: Array, speeds_kmh: Array, kr_model: Array, kr: float,
             s: Array) -> float:
    """At the reference speed in ``s`` (``speed_fade``'s) the table's gains into ``gains``
    and Kr there (``kr_at``; ``kr_model`` NaN: ``kr``); with no table or no speed measured
    (held speed) ``gains`` as they are and ``kr``."""
    v = s[S_SPEED]
    if speeds_kmh.shape[0] == 0 or math.isnan(speeds_kmh[0]) or math.isnan(v):
        return kr
    schedule_gains(gains, table, speeds_kmh, v)
    return kr if math.isnan(kr_model[0]) else kr_at(kr_model, v)


@kernel
def control_step(law: int, g: Array, n: int, z: Array, s: Array, ref_a: float,
                 ref_kr: float, decay: float, max_angle: float, max_correction: float,
                 yaw_rate: float, front_command: float, rear_angle: float, fade: float = 1.0,
                 bound: float = math.inf) -> tuple[float, float, float, float, float]:
    """One step of any law: (δr, Δδf, Ψ̇des, ΔΨ̇, β̂); updates ``z`` and ``s`` in place;
    the law's own commands scaled by ``fade`` (``speed_fade``; the handover offsets not).
    ``g``: the law's gains (``law_gains``), ``n`` the size of its estimate ``z``.

    P: δr = P·ΔΨ̇ (the static gain = P). LQG: δr = −L ẑ, β̂ = beta_row · ẑ, then
    ẑ ← Ad ẑ + Bd (δr_applied, ΔΨ̇). H∞: the same update with Bd = (0, b), L = c, and
    δr = −(c x + d ΔΨ̇) (the static gain = −d). FF: δr = k_ff·δf. 4WS: both axles from the
    single-track inverse of (β ≡ 0, Ψ̇des) and the front's yaw-rate feedback
    (``gains.Feedforward``). Every law adds its fading handover offsets; δr saturates at
    ±max_angle, Δδf at ±max_correction (0 for the rear-only laws unless a 4WS handover is
    fading out); β̂ is NaN but for LQG. ``bound``: the friction bound on the reference
    (``stability.rate_bound``; inf: the thesis's linear reference, bit for bit). ESC and
    torque vectoring steer nothing; ICC steers as 4WS does, on the bounded reference.
    """
    desired = s[S_DESIRED]
    error = yaw_rate - desired
    desired_next = reference_update(ref_a, ref_kr, desired, front_command)
    desired_next = max(-bound, min(bound, desired_next))
    raw_front = 0.0
    beta = math.nan
    if law == LQG_LAW or law == HINF_LAW:
        lq, beta_row = G_ESTIMATE, G_ESTIMATE + n
        bd, ad = G_ESTIMATE + 2 * n, G_ESTIMATE + 4 * n
        raw = 0.0 if law == LQG_LAW else g[G_STATIC] * error
        beta = 0.0
        for i in range(n):
            raw -= g[lq + i] * z[i]
            beta += g[beta_row + i] * z[i]
        z_next = np.empty(n)
        for i in range(n):
            acc = g[bd + 2 * i] * rear_angle + g[bd + 2 * i + 1] * error
            for j in range(n):
                acc += g[ad + i * n + j] * z[j]
            z_next[i] = acc
        z[:] = z_next
        if law == HINF_LAW:
            beta = math.nan
    elif law == FF_LAW:
        raw = g[G_FF + FF_RATIO] * front_command
    elif law == ESC_LAW or law == TV_LAW:
        raw = 0.0
    elif law == FWS_LAW or law == ICC_LAW:
        # the reference the commands act on (from step k+1) and its rate
        target = max(-bound, min(bound, ref_kr * front_command))
        rate = (target - desired_next) * g[G_FF + FF_INV_TAU]
        raw = g[G_FF + FF_REAR_R] * desired_next + g[G_FF + FF_REAR_RDOT] * rate
        raw_front = (g[G_FF + FF_FRONT_R] * desired_next + g[G_FF + FF_FRONT_RDOT] * rate
                     - front_command - g[G_FF + FB_FRONT] * error)
    else:
        raw = g[G_STATIC] * error
    s[S_DESIRED] = desired_next
    raw *= fade
    raw_front *= fade
    s[S_RAW] = raw
    s[S_FRONT_RAW] = raw_front
    command = raw + s[S_OFFSET]
    s[S_OFFSET] *= decay
    command = max(-max_angle, min(max_angle, command))
    correction = raw_front + s[S_FRONT_OFFSET]
    s[S_FRONT_OFFSET] *= decay
    correction = max(-max_correction, min(max_correction, correction))
    return command, correction, desired, error, beta


@kernel
def take_over(s: Array, previous_command: float, previous_correction: float) -> None:
    """Becoming active at step k (node and engine alike): the first commands continue from
    ``previous_command`` and ``previous_correction`` — the active one's commands of step
    k-1, NaN if there is none — and the offsets to our own law fade out (``control_step``)."""
    # ICC's own memory restarts: a standby's heading error and steering offsets were
    # another law's and never applied (the offsets leave its raw commands)
    s[S_RAW] -= s[S_STEER_APPLIED + 1]
    s[S_FRONT_RAW] -= s[S_STEER_APPLIED]
    s[S_STEER] = s[S_STEER + 1] = s[S_STEER_APPLIED] = s[S_STEER_APPLIED + 1] = 0.0
    s[S_HEADING] = 0.0
    s[S_OFFSET] = previous_command - s[S_RAW] if math.isfinite(previous_command) else 0.0
    s[S_FRONT_OFFSET] = (previous_correction - s[S_FRONT_RAW]
                         if math.isfinite(previous_correction) else 0.0)


@kernel
def controller_step(law: int, g: Array, n: int, z: Array, s: Array, sv: Array, ci: Array,
                    torques: Array, ref_a: float, ref_kr: float, decay: float,
                    max_angle: float, max_correction: float, yaw_rate: float,
                    front_command: float, rear_angle: float, fade: float, speed: float,
                    dt: float) -> tuple[float, float, float, float, float]:
    """``control_step`` with the friction-bounded reference where asked (``sv[V_BOUNDED]``,
    and always for the stability laws) and the stability laws' torque changes into
    ``torques`` (FL..RR [N·m]; any other law returns torques a handover left to zero at the
    actuators' rate). ``sv``: ``stability.stability_vector``; ``ci``: the corners' inputs
    (``stability.C_*``, NaN where a plant has none); ``speed`` the reference speed v̂ (NaN:
    held, the run's). β̂ is the LQG's estimate, or the stability laws' kinematic one."""
    stability = law == ESC_LAW or law == TV_LAW or law == ICC_LAW
    # the reference speed v̂ of ``speed_fade`` (a locked wheel does not fool it), else held
    v = sv[V_SPEED] if math.isnan(speed) or math.isnan(s[S_SPEED]) else s[S_SPEED]
    mu = math.nan
    bound = math.inf
    if stability or sv[V_BOUNDED] != 0.0:
        mu = vehicle_friction(sv, ci)
        s[S_MU] = mu
        bound = rate_bound(sv, mu, v)
    command, correction, desired, error, beta = control_step(
        law, g, n, z, s, ref_a, ref_kr, decay, max_angle, max_correction, yaw_rate,
        front_command, rear_angle, fade, bound)
    last = s[S_TORQUE:S_TORQUE + 4]
    if not stability:
        if last[0] != 0.0 or last[1] != 0.0 or last[2] != 0.0 or last[3] != 0.0:
            release(sv, last, torques)
            last[:] = torques
        else:
            torques[:] = 0.0
        return command, correction, desired, error, beta
    if math.isnan(ci[0, C_FN]):  # no corner states (held speed): no torques
        release(sv, last, torques)
        last[:] = torques
        return command, correction, desired, error, math.nan
    s[S_BETA] = beta_update(sv, ci, s[S_BETA], yaw_rate, v, dt)
    s[S_ERROR_RATE] = error_rate(sv, s[S_ERROR_RATE], error, s[S_ERROR], dt)
    s[S_ERROR] = error
    # (ICC has the heading error's integral instead of the rate's damping)
    damping = s[S_ERROR_RATE] if law != ICC_LAW else 0.0
    moment, excess = yaw_moment(sv, error, damping, s[S_BETA], beta_bound(sv, mu))
    if law == ICC_LAW:
        # the total yaw moment that gives Ψ̈ = dΨ̇des/dt plus the corrections of the yaw
        # rate's and the heading's errors (∫ΔΨ̇: a disturbance's moment is made up for in
        # full), and the lateral force as it is (the 4WS law steers the car's path)
        heading = max(-sv[V_HEADING_MAX], min(sv[V_HEADING_MAX], s[S_HEADING] + error * dt))
        s[S_HEADING] = heading if fade > 0.0 else 0.0
        target = sv[V_IZ] * ((s[S_DESIRED] - desired) / dt - sv[V_K_HEADING] * heading) + moment
        steer = s[S_STEER:S_STEER + 2]
        allocate_icc(sv, ci, target, lateral_force(ci), last, steer, command, torques)
        for i in range(4):
            torques[i] *= fade
        finite(torques, steer, s)
        last[:] = torques
        s[S_STEER_APPLIED], s[S_STEER_APPLIED + 1] = fade * steer[0], fade * steer[1]
        s[S_RAW] += fade * steer[1]
        s[S_FRONT_RAW] += fade * steer[0]
        command = max(-max_angle, min(max_angle, command + fade * steer[1]))
        return command, correction + fade * steer[0], desired, error, s[S_BETA]
    engaged = True
    if law == ESC_LAW:
        engaged = esc_engaged(sv, s[S_ACTIVE] != 0.0, error, excess, v)
        s[S_ACTIVE] = 1.0 if engaged else 0.0
    if engaged and fade > 0.0:
        allocate(law, sv, ci, moment * fade, last, torques, moment * yaw_rate < 0.0)
    else:
        release(sv, last, torques)
    finite(torques, s[S_STEER:S_STEER + 2], s)
    last[:] = torques
    return command, correction, desired, error, s[S_BETA]


@kernel
def finite(torques: Array, steer: Array, s: Array) -> None:
    """Non-finite outputs (a corner state or request that is not a number) become zero, and
    the estimates restart: one bad input never poisons the controller's memory."""
    bad = not math.isfinite(s[S_BETA])
    for i in range(4):
        bad = bad or not math.isfinite(torques[i])
    for j in range(2):
        bad = bad or not math.isfinite(steer[j])
    if bad:
        torques[:] = 0.0
        steer[:] = 0.0
        s[S_BETA] = 0.0
        s[S_HEADING] = 0.0


NO_CORNERS = np.full((4, N_CORNER_IN), math.nan)  # read only: a law that reads none
NO_CORNERS.flags.writeable = False


def corner_inputs(corners: Sequence[CornerReport], requests: Sequence[float]) -> Array:
    """The stability laws' per-corner inputs (``stability.C_*``) from the corner states and
    the driver's requests of a step (NaN rows where there are none: held speed)."""
    ci = np.full((4, N_CORNER_IN), math.nan)
    for i, r in enumerate(corners):
        ci[i, C_STEER], ci[i, C_FX], ci[i, C_FY], ci[i, C_FN] = (
            r.steer_angle, r.longitudinal_force, r.lateral_force, r.normal_force)
        ci[i, C_MU], ci[i, C_HEALTH], ci[i, C_OMEGA] = r.friction, r.health, r.wheel_speed
        ci[i, C_REQUEST] = requests[i] if requests else 0.0
    return ci


def law_gains(name: str, law: int, design: Design) -> tuple[int, list[float]]:
    """(n, the gain vector) of ``law`` in ``design`` (ValueError if it lacks them)."""
    ff = design.feedforward
    if ff is None and law in (FF_LAW, FWS_LAW, ICC_LAW):
        raise ValueError(f"controller {name}: the design has no feedforward gains (a design "
                         "file from before them: rerun `acm-sim design`)")
    ffc = ff.vector() if ff is not None else [0.0] * N_FEEDFORWARD
    static = design.p_gain
    estimate: list[Any] = [[], [], [], []]  # L, beta_row, Bd (n × 2), Ad (n × n)
    if law == LQG_LAW:
        estimate = [design.lq_gain, design.beta_row, design.estimator_b, design.estimator_a]
    elif law == HINF_LAW:
        h = design.hinf
        if h is None:
            raise ValueError("controller hinf: the design has no H∞ controller (a design "
                             "file from before it: rerun `acm-sim design`)")
        static = -h.d
        estimate = [h.c, [0.0] * len(h.b), [(0.0, b) for b in h.b], h.a]
    n = len(estimate[0])
    gains = [static, *ffc, *(float(v) for part in estimate
                             for v in np.asarray(part, dtype=np.float64).ravel())]
    assert len(gains) == gain_size(n)
    return n, gains


class YawController:
    """One controller: its gains as the kernel takes them, its memory, input validation and
    the bumpless handover. The subclasses only choose the law."""

    name = "base"
    law = P_LAW
    # Whether the law commands a front correction of its own (the graph then carries the
    # correction topic, and the front corners wait for it).
    steers_front = False

    def __init__(self, design: Design, *, max_angle: float, handover_time: float = 0.1,
                 params: VehicleParams | None = None, bounded: bool = False,
                 friction: float = math.nan) -> None:
        if not (math.isfinite(handover_time) and handover_time >= 0.0):
            raise ValueError(f"handover_time: must be >= 0 s, got {handover_time!r}")
        if not (math.isfinite(max_angle) and max_angle > 0.0):
            raise ValueError(f"max_angle: must be > 0 rad, got {max_angle!r}")
        self.design = design
        self.max_angle = max_angle
        self.ref_a = math.exp(-design.dt / design.reference.tau_r)
        self.decay = math.exp(-design.dt / handover_time) if handover_time > 0.0 else 0.0
        self.n, gains = law_gains(self.name, self.law, design)
        self.gains = np.array(gains, dtype=np.float64)
        # The gain table a free-speed run schedules from (none: these gains throughout).
        table = design.schedule
        self.table = np.zeros((0, len(gains)))
        self.speeds_kmh = np.zeros(0)
        self.kr_model = np.full(N_KR_MODEL, math.nan)
        if table is not None:
            rows = [law_gains(self.name, self.law, d) for d in table.designs]
            if any(n != self.n for n, _ in rows):
                raise ValueError(f"controller {self.name}: the schedule's designs have "
                                 "other estimate sizes than the run's")
            self.table = np.array([row for _, row in rows], dtype=np.float64)
            self.speeds_kmh = np.array(table.speeds_kmh, dtype=np.float64)
            if table.kr_model is not None:
                self.kr_model = np.array(table.kr_model, dtype=np.float64)
        self.z = np.zeros(self.n)  # LQG estimate ẑ (empty for P)
        self.s = np.zeros(N_MEMORY)  # Ψ̇des, handover offsets, last raw commands, speed
        self.s[S_SPEED] = math.nan
        self.s[S_MU] = self.s[S_ERROR] = math.nan
        # The stability laws' constants (and the bounded reference's, for any law).
        if params is None:
            if self.law in STABILITY_LAWS or bounded:
                raise ValueError(f"controller {self.name}: needs the vehicle's parameters")
            self.sv = np.zeros(N_STABILITY)
            self.sv[V_SPEED] = self.sv[V_MU_GIVEN] = math.nan
        else:
            if self.law in STABILITY_LAWS and params.brake is None:
                raise ValueError(f"controller {self.name}: acts on the wheel torques, so it "
                                 "needs the full corner (the vehicle file's motor and brake)")
            self.sv = stability_vector(params, bounded=bounded, friction=friction)
        self.bounded = bounded
        ff = design.feedforward
        # Every law bounds Δδf: a 4WS correction fading out after a handover to P or LQG.
        self.max_correction = ff.max_correction if ff is not None else 0.0
        self.last: ControllerOutput | None = None
        self.rejected_inputs = 0

    def step(self, inp: ControllerInput) -> ControllerOutput:
        if not all(math.isfinite(v) for v in (inp.yaw_rate, inp.front_command, inp.rear_angle)):
            # A non-finite input would poison the reference and the estimate for good: skip
            # the step, keep the state, repeat the last command.
            self.rejected_inputs += 1
            last = self.last
            self.last = ControllerOutput(
                inp.step, 0.0 if last is None else last.rear_command,
                float(self.s[S_DESIRED]), 0.0 if last is None else last.yaw_rate_error,
                None if last is None else last.beta_estimate,
                0.0 if last is None else last.front_correction,
                (0.0, 0.0, 0.0, 0.0) if last is None else last.torques,
                math.nan if last is None else last.friction)
            return self.last
        fade = speed_fade(self.s, float(inp.wheel_speed), self.design.dt)
        kr = schedule(self.gains, self.table, self.speeds_kmh, self.kr_model,
                      self.design.reference.kr, self.s)
        torques = np.zeros(4)
        reads = self.law in STABILITY_LAWS or self.bounded
        ci = corner_inputs(inp.corners, inp.requests) if reads and inp.corners else NO_CORNERS
        command, correction, desired, error, beta = controller_step(
            self.law, self.gains, self.n, self.z, self.s, self.sv, ci, torques, self.ref_a,
            kr, self.decay,
            self.max_angle, self.max_correction, float(inp.yaw_rate),
            float(inp.front_command), float(inp.rear_angle), fade, float(inp.wheel_speed),
            self.design.dt)
        estimate = beta if self.law == LQG_LAW or self.law in STABILITY_LAWS else None
        self.last = ControllerOutput(inp.step, command, desired, error, estimate, correction,
                                     (float(torques[0]), float(torques[1]),
                                      float(torques[2]), float(torques[3])),
                                     float(self.s[S_MU]))
        return self.last


    def handover(self, previous_command: float | None,
                 previous_correction: float | None = None,
                 previous_torques: Sequence[float] | None = None) -> None:
        """Becoming active: start from the commands in force, fade to our own law (the
        torque changes in force move to ours at the actuators' rate)."""
        take_over(self.s, math.nan if previous_command is None else float(previous_command),
                  math.nan if previous_correction is None else float(previous_correction))
        self.s[S_TORQUE:S_TORQUE + 4] = (0.0, 0.0, 0.0, 0.0) if previous_torques is None \
            else tuple(float(t) if math.isfinite(t) else 0.0 for t in previous_torques)


class PController(YawController):
    """δr = P·(Ψ̇ − Ψ̇des) (thesis 7.2; P = 1.3 s; thesis signs: δr = P·ΔΨ̇)."""

    name = "p"
    law = P_LAW


class LqgController(YawController):
    """Kalman estimate of the extended error state from ΔΨ̇ and δr; δr = −L ẑ (thesis 7.3)."""

    name = "lqg"
    law = LQG_LAW


class FeedforwardController(YawController):
    """Zero-sideslip feedforward on the rear: δr = k_ff(v)·δf, k_ff the linear single-track
    model's steady-state δr/δf for β = 0 (``gains.Feedforward.ratio``); no feedback."""

    name = "ff"
    law = FF_LAW


class FourWheelSteeringController(YawController):
    """Four-wheel steering: both axles from the single-track model's inverse for β ≡ 0 and
    Ψ̇ = Ψ̇des (the rear keeps β at zero), the front adding yaw-rate-error feedback
    (Ackermann's principle: yaw rate to the front wheels); docs/control.md."""

    name = "4ws"
    law = FWS_LAW
    steers_front = True


class EscController(YawController):
    """Electronic stability control: a corrective yaw moment from the yaw-rate error on the
    friction-bounded reference and the body slip beyond its bound, made by individual wheel
    braking (and the drive cut), engaged with hysteresis (``stability``)."""

    name = "esc"
    law = ESC_LAW


class TorqueVectoringController(YawController):
    """Torque vectoring: the same yaw moment, always engaged, from the in-wheel motors at a
    constant total drive force (``stability``)."""

    name = "tv"
    law = TV_LAW


class IccController(YawController):
    """Integrated chassis control: four-wheel steering on the friction-bounded reference,
    and the yaw moment allocated over the four wheel torques and a steering offset per axle
    within each corner's friction, a corner without drive and brake made up for by the
    others (``stability``)."""

    name = "icc"
    law = ICC_LAW
    steers_front = True


class HinfController(YawController):
    """Mixed-sensitivity H∞ on the rear: δr = −K(z)·ΔΨ̇ (``design.hinf``, docs/control.md)."""

    name = "hinf"
    law = HINF_LAW


CONTROLLERS: dict[str, type[YawController]] = {
    "p": PController, "lqg": LqgController, "ff": FeedforwardController,
    "4ws": FourWheelSteeringController, "hinf": HinfController, "esc": EscController,
    "tv": TorqueVectoringController, "icc": IccController}


def create(name: str, design: Design, *, max_angle: float, handover_time: float = 0.1,
           params: VehicleParams | None = None, bounded: bool = False,
           friction: float = math.nan) -> YawController:
    try:
        cls = CONTROLLERS[name]
    except KeyError:
        raise ValueError(f"controller: unknown {name!r}; choose one of "
                         f"{', '.join(CONTROLLERS)}") from None
    return cls(design, max_angle=max_angle, handover_time=handover_time, params=params,
               bounded=bounded, friction=friction)


def warm_up(name: str, design: Design, params: VehicleParams) -> None:
    """Step a throwaway controller so that its kernel is compiled/loaded before a run."""
    core = create(name, design, max_angle=params.actuator_rear.max_angle,
                  params=params if params.brake is not None else None)
    core.handover(0.0)
    core.step(ControllerInput(0, 0.0, 0.0, 0.0))
    core.step(ControllerInput(1, 0.0, 0.0, 0.0, 20.0))  # the full corner's speed fade
