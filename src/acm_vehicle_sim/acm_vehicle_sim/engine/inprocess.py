"""In-process simulation: the same corner, chassis, driver and controller cores as the node
graph, called in the order of the lockstep exchange, with the same one-step actuation delay
(compiled, in ``engine``; the constants come from the very objects the nodes build).

Step k:  chassis publishes state k  ->  driver answers with δf(t_k)  ->  each corner advances
its actuator with the command of step k-1 and answers with its forces for state k  ->  the
yaw controller answers with δr(t_k) from the gyro, δf(t_k) and the rear angle of step k  ->
the chassis integrates to k+1 with the corner forces held.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from acm_corner_modules.corner_module import CornerModule
from acm_corner_modules.faults import Fault
from acm_vehicle_model.actuator import corrected_command
from acm_vehicle_model.corners import CORNERS, Corner, axle_angle
from acm_vehicle_model.geometry import steer_angle_on_wire
from acm_vehicle_model.params import VehicleParams
from acm_vehicle_model.reference_model import N_KR_MODEL
from acm_vehicle_model.results import RunResult
from acm_vehicle_model.rigid_body import chassis_params, initial_state
from acm_vehicle_model.series import series_digest
from acm_vehicle_sim.chassis.core import ChassisSim, GyroNoise
from driver_scenarios.closed_loop import closed_loop_driver, is_closed_loop
from driver_scenarios.longitudinal import (
    friction,
    front_toe,
    pedal_requests,
    road,
    start_speed,
    toe_angles,
    torque_driver,
)
from driver_scenarios.manoeuvres import Manoeuvre, crosswind, spec
from driver_scenarios.speed_hold import SpeedHold
from yaw_controller import step_watchdog, user
from yaw_controller.controllers import (
    CONTROLLERS,
    ControllerInput,
    YawController,
    create,
    gain_size,
    rear_wheel_speed,
)
from yaw_controller.gains import Design
from yaw_controller.stability import N_STABILITY, STABILITY_LAWS

from . import batch
from .batch import Batch, Vehicle, pad_stack
from .lockstep import N_CONTROL


@dataclass(frozen=True)
class Swap:
    """Hot-standby swap: ``controller`` becomes active at the first step with t >= ``time``."""

    time: float
    controller: str


@dataclass(frozen=True)
class RunConfig:
    params: VehicleParams
    manoeuvre: Manoeuvre
    duration: float
    gyro_noise_std: float = 0.0
    noise_seed: int = 0
    controller: str | None = None  # active from the start: "p", "lqg", "module:Class" or None
    swaps: Sequence[Swap] = field(default_factory=tuple)
    design: Design | None = None
    handover_time: float = 0.1
    faults: Sequence[tuple[Corner, Fault]] = field(default_factory=tuple)
    standby: Sequence[str] = field(default_factory=tuple)  # inactive unless swapped in
    plant: str = "simple"  # acm_vehicle_model.plant.PLANTS
    # User controllers ("package.module:Class", yaw_controller.user): the CPU time a step
    # may take [s] (what else counts: yaw_controller.step_watchdog), and where their modules are
    # looked up first.
    step_budget: float = step_watchdog.DEFAULT_BUDGET
    controller_path: tuple[str, ...] = ()
    # The full corner (docs/corner.md): on for a manoeuvre that drives or brakes, or asked
    # for; its ABS and traction control.
    longitudinal: bool = False
    abs_on: bool = True
    tcs_on: bool = True
    # Every controller of the run tracks the friction-bounded reference
    # (yaw_controller.stability.rate_bound) instead of the thesis's linear one (the stability
    # laws always do).
    bounded_reference: bool = False

    @property
    def full_corner(self) -> bool:
        return self.longitudinal or bool(getattr(self.manoeuvre, "longitudinal", False))

    @property
    def steps(self) -> int:
        return round(self.duration / self.params.simulation.dt)

    def front_commands(self) -> np.ndarray:
        """The driver's δf at every step, t_k = k·dt_ns (as the driver node evaluates it)."""
        dt_ns = self.params.simulation.dt_ns
        return np.array([self.manoeuvre.front_steer(k * dt_ns * 1e-9)
                         for k in range(self.steps + 1)])

    def front_toes(self) -> np.ndarray:
        """The driver's front toe at every step (``longitudinal.front_toe``)."""
        dt_ns = self.params.simulation.dt_ns
        return np.array([front_toe(self.manoeuvre, k * dt_ns * 1e-9)
                         for k in range(self.steps + 1)])

    @property
    def wheel_torques(self) -> bool:
        """Whether a controller of the run acts on the wheel torques (a stability law)."""
        return any(acts_on_torques(name, self.controller_path) for name in self.controllers)

    @property
    def controllers(self) -> list[str]:
        """Every controller of the run, in start order."""
        names = [] if self.controller is None else [self.controller]
        for name in (*(swap.controller for swap in self.swaps), *self.standby):
            if name not in names:
                names.append(name)
        return names


def acts_on_torques(name: str, path: Sequence[str] = ()) -> bool:
    """Whether controller ``name`` commands wheel-torque changes (ESC, TV, ICC, a user
    class that says so; its module looked up first in ``path``)."""
    if user.is_user_spec(name):
        return user.acts_on_torques(name, path)
    return name in CONTROLLERS and CONTROLLERS[name].law in STABILITY_LAWS


def make_controllers(config: RunConfig) -> dict[str, YawController]:
    if not config.controllers:
        return {}
    torques = [n for n in config.controllers if acts_on_torques(n, config.controller_path)]
    if torques and not config.full_corner:
        raise ValueError(f"controller {torques[0]}: acts on the wheel torques, so it needs "
                         "the full corner (--longitudinal, or a scenario that drives or "
                         "brakes)")
    design = config.design
    if design is None:
        from yaw_controller.schedule import run_design
        design = run_design(config.params, config.controllers, free_speed=config.full_corner)
    limit = config.params.actuator_rear.max_angle
    return {name: user.host(name, design, config.params, max_angle=limit,
                            handover_time=config.handover_time, budget=config.step_budget,
                            path=config.controller_path)
            if user.is_user_spec(name) else
            create(name, design, max_angle=limit, handover_time=config.handover_time,
                   params=config.params, bounded=config.bounded_reference)
            for name in config.controllers}


def vehicle(config: RunConfig, controllers: dict[str, YawController], *,
            front: np.ndarray | None = None) -> Vehicle:
    """The engine's inputs for one run, taken from the very objects the nodes use
    (``front``: the driver's δf per step, if the caller has evaluated it already)."""
    params = config.params
    steps, dt_ns = config.steps, params.simulation.dt_ns
    corners = corner_modules(config)
    noise = GyroNoise(config.gyro_noise_std, config.noise_seed)
    names = list(controllers)
    cores = list(controllers.values())
    hosted = [name for name in names if user.is_user_spec(name)]
    if hosted:  # Python code of the user's: it cannot run in the compiled engine
        raise ValueError(f"the compiled engine runs P and LQG only, not {hosted[0]!r} "
                         "(simulate_cores does)")
    n = max((c.n for c in cores), default=0)
    grid = max((c.speeds_kmh.shape[0] for c in cores), default=0)

    full = config.full_corner
    toe: dict[str, Any] = ({"toe": config.front_toes()}
                           if hasattr(config.manoeuvre, "toe_at") else {})
    return Vehicle(
        chassis=chassis_params(params, crosswind(config.manoeuvre),
                               road(config.manoeuvre) if full else None),
        corners=np.array([c.packed for c in corners]),
        actuators=np.array([(c.actuator.gain, c.actuator.max_step, c.actuator.max_angle)
                            for c in corners]),
        x0=np.array(initial_state(params, start_speed(config.manoeuvre) if full else None)),
        front=front if front is not None else config.front_commands(),
        yaw_noise=np.array([noise.sample()[2] for _ in range(steps + 1)]) if noise.std > 0.0
        else np.zeros(steps + 1),
        fault_kind=np.array([c.fault.kind.code for c in corners]),
        fault_value=np.array([c.fault.value for c in corners]),
        fault_step=np.array([c.fault_step for c in corners]),
        law=np.array([c.law for c in cores], dtype=np.int64),
        n_estimate=np.array([c.n for c in cores], dtype=np.int64),
        gains=pad_stack([c.gains for c in cores], shape=(gain_size(n),)),
        table=pad_stack([c.table for c in cores], shape=(grid, gain_size(n))),
        speeds_kmh=pad_stack([c.speeds_kmh for c in cores], fill=math.nan, shape=(grid,)),
        kr_model=np.array([c.kr_model for c in cores]).reshape(-1, N_KR_MODEL),
        ref=np.array([(c.ref_a, c.design.reference.kr, c.decay, c.max_angle, c.max_correction,
                       c.design.dt) for c in cores]).reshape(-1, 6),
        handovers=np.array(handovers(config, names, dt_ns), dtype=np.int64).reshape(-1, 3),
        stability=np.array([c.sv for c in cores]).reshape(-1, N_STABILITY),
        fault_health=np.array([c.fault.health for c in corners], dtype=np.int64),
        dt_ns=dt_ns,
        substeps=params.simulation.physics_substeps,
        **(full_corner_inputs(config, corners) if full else {}),
        **toe,
    )


def corner_modules(config: RunConfig) -> list[CornerModule]:
    """The four corner modules of the run, as the corner nodes build them."""
    full = config.full_corner
    corners = [CornerModule(config.params, c, longitudinal=full, abs_on=config.abs_on,
                            tcs_on=config.tcs_on, friction=friction(config.manoeuvre, c))
               for c in CORNERS]
    for which, fault in config.faults:
        corners[which].set_fault(fault)
    return corners


def full_corner_inputs(config: RunConfig, corners: Sequence[CornerModule]) -> dict[str, Any]:
    """The engine's full-corner inputs: the wheels, the driver's pedal requests per step
    (evaluated as the driver node does; NaN where it holds the speed) and its speed
    holding."""
    params = config.params
    nan = (math.nan,) * 4  # the driver holds the speed at this step
    requests = np.array([pedal_requests(config.manoeuvre, params, k) or nan
                         for k in range(config.steps + 1)])
    hold = SpeedHold.create(params).vector()
    return {"full": 1, "wheels": np.array([c.wheel for c in corners]),
            "wheel_packs": np.array([c.wheel_packed for c in corners]),
            "requests": requests, "hold": hold}


def activations(config: RunConfig) -> list[tuple[int, str, str | None]]:
    """(step, controller, previous or None) of every activation, in order: the initial
    controller at step 0, then each swap at the step of its time (``step_at``), if the
    run gets there."""
    events: list[tuple[int, str, str | None]] = []
    active = config.controller
    if active is not None:
        events.append((0, active, None))
    for swap in sorted(config.swaps, key=lambda s: s.time):
        step = config.params.simulation.step_at(swap.time)
        if step > config.steps:
            break
        events.append((step, swap.controller, active))
        active = swap.controller
    return events


def schedules(config: RunConfig) -> dict[str, list[str]]:
    """Each controller node's ``schedule`` parameter for the swaps of ``activations``."""
    out: dict[str, list[str]] = {name: [] for name in config.controllers}
    for step, name, previous in activations(config):
        if step == 0:
            continue  # the initial controller starts active
        if previous is not None and previous != name:
            out[previous].append(f"{step}:inactive")
        if previous != name:
            out[name].append(f"{step}:active" + (":from" if previous is not None else ""))
    return out


def handovers(config: RunConfig, names: list[str], dt_ns: int) -> list[tuple[int, int, int]]:
    """(step, controller, previous) of every activation as the engine takes them (indices
    into ``names``; -1: none)."""
    return [(step, names.index(name), -1 if previous is None else names.index(previous))
            for step, name, previous in activations(config)]


def simulate(config: RunConfig) -> RunResult:
    """The run ``config`` in-process: compiled (``engine``) on the simple plant, the nodes'
    cores in the lockstep order (``simulate_cores``) on the multibody plant and for a
    closed-loop manoeuvre (its driver steers from the state) and with a user controller
    (``yaw_controller.user``: Python code, not compiled)."""
    if config.plant != "simple" or is_closed_loop(config.manoeuvre) \
            or any(user.is_user_spec(name) for name in config.controllers):
        return simulate_cores(config)
    controllers = make_controllers(config)
    start = time.perf_counter()
    pack = vehicle(config, controllers)
    stacked = Batch.stack([pack])
    series, control = batch.run(stacked)
    series, control = series[0], control[0]
    active = control[:, 0] >= 0
    result = _result(config, series, series_digest(series), start, pack.front,
                     np.column_stack([series[active, 0], control[active]]))
    if config.full_corner:  # the engine leaves the wheels' final states in its inputs
        result.wheels = stacked.arrays["wheels"][0].copy()
    return result


def simulate_cores(config: RunConfig, *, rear: np.ndarray | None = None) -> RunResult:
    """The run with the very objects the nodes hold (``ChassisSim`` with the config's plant,
    four ``CornerModule``, the ``YawController`` cores), called in the order of the lockstep
    exchange, each message's fields as they come off the wire. ``rear``: an open-loop rear
    command per step instead of the controllers' (system identification)."""
    params = config.params
    controllers = make_controllers(config)
    names = list(controllers)
    start = time.perf_counter()
    steps = config.steps
    full = config.full_corner
    chassis = ChassisSim(params, steps=steps, gyro_noise_std=config.gyro_noise_std,
                         noise_seed=config.noise_seed, plant=config.plant,
                         wind=crosswind(config.manoeuvre),
                         road=road(config.manoeuvre) if full else None,
                         start_speed=start_speed(config.manoeuvre) if full else None)
    corners = corner_modules(config)
    requests = torque_driver(config.manoeuvre, params) if full else None
    # Closed loop: the driver answers each step from the odometry of that step (its fields as
    # the driver node decodes them), filled in step by step.
    driver = closed_loop_driver(config.manoeuvre, params)
    front = config.front_commands()
    events = {step: (name, previous) for step, name, previous in activations(config)}
    active: str | None = None
    rows: list[list[float]] = []
    for k in range(steps + 1):
        if driver is not None:
            front[k] = driver.steer(chassis.wire_state())
        wheels = chassis.plant.wheel_states()
        if wheels is None:
            state = chassis.wire_state()
            reports = [c.step(state) for c in corners]
        else:
            reports = [c.step_wheel(w) for c, w in zip(corners, wheels, strict=True)]
        reports = [replace(r, steer_angle=steer_angle_on_wire(r.steer_angle))
                   for r in reports]
        chassis.record(reports)
        if k in events:
            name, previous = events[k]
            last = controllers[previous].last if previous is not None else None
            controllers[name].handover(None if last is None else last.rear_command,
                                       None if last is None else last.front_correction,
                                       None if last is None else last.torques)
            active = name
        # the driver's wheel-torque requests of step k, from its odometry (the last step's
        # too, as the driver node sends them: the controllers' outputs of it are recorded)
        asked = requests(k, chassis.wire_state()) if requests is not None \
            else (0.0, 0.0, 0.0, 0.0)
        gyro = chassis.imu().angular_velocity[2]
        inp = ControllerInput(k, gyro, float(front[k]),
                              axle_angle(reports[2].steer_angle, reports[3].steer_angle),
                              rear_wheel_speed(reports, params) if full else math.nan,
                              reports, asked)
        for name in names:
            out = controllers[name].step(inp)
            if name == active:
                rows.append([(k * params.simulation.dt_ns) * 1e-9, names.index(name),
                             out.rear_command,
                             out.yaw_rate_desired, out.yaw_rate_error,
                             math.nan if out.beta_estimate is None else out.beta_estimate,
                             out.front_correction, *out.torques, out.friction])
        if k == steps:
            break
        correction = 0.0 if active is None or rear is not None else \
            controllers[active].last.front_correction  # type: ignore[union-attr]
        toe = front_toe(config.manoeuvre, k * params.simulation.dt_ns * 1e-9)
        own = toe_angles(float(front[k]), toe)
        for c, angle in zip(corners[:2], own, strict=True):
            c.set_command(corrected_command(angle, correction), k)
        if requests is not None:
            changes = (0.0,) * 4 if active is None or rear is not None else \
                controllers[active].last.torques  # type: ignore[union-attr]
            for c, torque, change in zip(corners, asked, changes, strict=True):
                c.set_torque_request(torque + change if change != 0.0 else torque, k)
        if rear is not None:
            for c in corners[2:]:
                c.set_command(float(rear[k]), k)
        elif active is not None:
            command = controllers[active].last
            assert command is not None
            for c in corners[2:]:
                c.set_command(command.rear_command, k)
        chassis.advance(reports)
    result = _result(config, chassis.series(), chassis.digest, start, front,
                     np.array(rows).reshape(-1, 1 + N_CONTROL),
                     fallbacks=user_fallbacks(controllers))
    if full:
        result.wheels = np.array([c.wheel for c in corners])
    return result


def user_fallbacks(controllers: dict[str, YawController]) -> list[dict[str, Any]]:
    """The failed steps of the user controllers, as the graph's nodes record them (each a
    wall-clock fallback of that controller's node), ordered by step."""
    events = [{"step": f.step, "node": user.node_name(name), "kind": f.kind,
               "detail": f.detail, "scripted": False}
              for name, core in controllers.items() if isinstance(core, user.UserController)
              for f in core.take_events()]
    return sorted(events, key=lambda e: (e["step"], e["node"]))


def _result(config: RunConfig, series: np.ndarray, digest: str, start: float,
            front: np.ndarray, control: np.ndarray,
            fallbacks: list[dict[str, Any]] | None = None) -> RunResult:
    """The in-process run's result (``start``: its perf_counter at the beginning)."""
    params = config.params
    return RunResult(
        series=series,
        digest=digest,
        wall_time_s=time.perf_counter() - start,
        scenario=spec(config.manoeuvre),
        mode="inprocess",
        params=params,
        mu=params.environment.friction_coefficient,
        speed=params.simulation.speed,
        rate_hz=params.simulation.exchange_rate,
        controller=config.controller,
        plant=config.plant,
        front=front,
        control=control,
        fallbacks=fallbacks or [],
    )
