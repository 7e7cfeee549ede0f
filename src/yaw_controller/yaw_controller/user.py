"""A slot for the user's own controller: ``--controller package.module:Class``.

The user writes a class with a constructor taking a ``UserContext`` and one method,
``step(inp: UserInput)``, returning the rear angle [rad] (a float) or ``(rear, front
correction)`` (a ``UserCommand`` or any pair of floats), or — a class with
``acts_on_torques = True``, with the full corner — ``(rear, front correction, torques)``, the
four corners' wheel-torque changes [N·m] added to the driver's requests. ``UserController``
hosts it behind the ``YawController`` interface, so the controller node and the in-process
simulation (``simulate_cores``) drive it like P and LQG. The host does what the built-in
laws do around their law — input validation, Ψ̇des from δf alone and ΔΨ̇, saturation at the
rear actuator's limit, the torque changes' rate, the bumpless handover — and isolates the
user's code:

- a step that raises, returns a non-finite number or something that is not a command, or
  overruns its budget is a *failed step*: the host repeats the last command (rear and
  front correction); after ``HOLD_TIME`` of consecutive failed steps the command fades to
  neutral with the handover time constant (a controller that keeps failing is treated
  like a dead one, whose rear corners go to neutral); the next good step continues from
  the command in force and fades to the user's (bumpless, like a swap);
- every failed step is an event (``take_events``) that the node records as a wall-clock
  fallback (the run exits 5, "degraded") and the in-process run puts in its result;
- the budget (default ``DEFAULT_BUDGET`` = 1 ms a step of CPU time), the waiting and the
  wall-time limits are enforced while the step runs: ``step_watchdog`` cuts it off (it says
  what counts and how).
"""

from __future__ import annotations

import importlib
import math
import re
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np

from acm_vehicle_model.exchange import CornerReport
from acm_vehicle_model.params import VehicleParams

from .controllers import (
    S_SPEED,
    ControllerInput,
    ControllerOutput,
    YawController,
    schedule,
    speed_fade,
)
from .gains import Design
from .stability import V_TORQUE_STEP, stability_vector
from .step_watchdog import DEFAULT_BUDGET, StepOverrun, Watchdog

HOLD_TIME = 0.1  # s of consecutive failed steps during which the last command is held
KINDS = ("raised", "non_finite", "bad_output", "overrun")

# ASCII identifiers: the node's name is made from it, and ROS names are ASCII.
_SPEC = re.compile(r"^[A-Za-z_]\w*(\.[A-Za-z_]\w*)*:[A-Za-z_]\w*$", re.ASCII)


class UserControllerError(ValueError):
    """A user controller that cannot be named, imported or constructed (one line)."""


@dataclass(frozen=True)
class UserContext:
    """What the user's class is constructed with."""

    name: str  # the spec, "package.module:Class"
    params: VehicleParams  # the run's vehicle (geometry, tires, μ, speed, dt)
    design: Design  # the built-in laws' design at the run's speed: p_gain, reference, LQG
    dt: float  # exchange period [s]
    speed: float  # forward speed [m/s]
    max_angle: float  # rear actuator's limit [rad]: the host saturates the command there
    budget: float  # CPU time a step may take [s] (step_watchdog says what else counts)


@dataclass(frozen=True, slots=True)
class UserInput:
    """What the built-in laws see at exchange step k (all finite: the host checks)."""

    step: int  # exchange step k
    t: float  # sim time t_k [s]
    yaw_rate: float  # gyro Ψ̇ [rad/s]
    front_command: float  # driver's δf(t_k) [rad]
    rear_angle: float  # applied δr, mean of the rear corners' reported angles [rad]
    yaw_rate_desired: float  # Ψ̇des = Kr/(1 + τr s)·δf, from δf alone [rad/s]
    yaw_rate_error: float  # ΔΨ̇ = Ψ̇ − Ψ̇des [rad/s]
    # The reference speed [m/s]: the rear wheels' (full corner; the host fades the commands
    # out towards standstill as the built-in laws', docs/control.md), else the run's.
    speed: float = math.nan
    # A class that acts on the torques (full corner): the four corners' states of step k
    # (FL..RR: angle, forces, spin, health bits, friction estimate μ̂) and the driver's
    # wheel-torque requests of step k [N·m]; empty for any other class.
    corners: tuple[CornerReport, ...] = ()
    requests: tuple[float, ...] = ()


class UserCommand(NamedTuple):
    """The commands of one step (a plain float means the rear angle alone)."""

    rear: float  # δr [rad], applied by the rear corners from step k+1
    front_correction: float = 0.0  # Δδf [rad] added to the driver's δf from step k+1
    # ΔT_i [N·m] each corner adds to the driver's request from step k+1 (FL..RR; a class
    # with ``acts_on_torques = True``): > 0 drives more or brakes less
    torques: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)


@dataclass(frozen=True)
class Failure:
    step: int
    kind: str  # one of KINDS
    detail: str


def is_user_spec(name: str | None) -> bool:
    return name is not None and ":" in name


def check_spec(name: str) -> str:
    if not _SPEC.match(name):
        raise UserControllerError(f"controller {name!r}: expected 'package.module:Class' "
                                  "(Python identifiers)")
    return name


def node_name(name: str) -> str:
    """The controller node's name: ``yaw_<name>``, a user spec's '.' and ':' as '_'."""
    return "yaw_" + re.sub(r"\W", "_", name)


def _one_line(text: str, limit: int = 200) -> str:
    text = " ".join(text.split())
    return text if len(text) <= limit else text[:limit - 3] + "..."


def load_class(name: str, path: Sequence[str] = ()) -> type:
    """The class ``name`` names, its module imported with the directories ``path`` first on
    ``sys.path`` (UserControllerError naming it, whatever the import raised)."""
    module_name, _, attr = check_spec(name).partition(":")
    for directory in reversed(path):
        if directory and directory not in sys.path:
            sys.path.insert(0, directory)
    try:
        module = importlib.import_module(module_name)
    except BaseException as exc:  # the user's module may raise anything as it loads
        if isinstance(exc, KeyboardInterrupt):
            raise
        raise UserControllerError(f"controller {name!r}: cannot import {module_name!r}: "
                                  f"{type(exc).__name__}: {_one_line(str(exc))}") from None
    cls = getattr(module, attr, None)
    if not isinstance(cls, type):
        raise UserControllerError(f"controller {name!r}: module {module_name!r} "
                                  f"({getattr(module, '__file__', '?')}) has no class {attr!r}")
    if not callable(getattr(cls, "step", None)):
        raise UserControllerError(f"controller {name!r}: class {attr!r} has no method step")
    return cls


def construct(cls: type, context: UserContext) -> Any:
    try:
        return cls(context)
    except BaseException as exc:
        if isinstance(exc, KeyboardInterrupt):
            raise
        raise UserControllerError(f"controller {context.name!r}: {cls.__name__}(context) "
                                  f"raised {type(exc).__name__}: {_one_line(str(exc))}"
                                  ) from None


def _number(value: object) -> bool:
    return isinstance(value, int | float | np.floating | np.integer) and not isinstance(
        value, bool)


def command_of(value: object) -> tuple[float, ...] | str:
    """(rear, front correction[, the four torque changes]) from what a user step returned,
    or why it is no command."""
    if isinstance(value, bool):
        return f"returned a bool ({value!r}), not an angle"
    if isinstance(value, int | float):
        return float(value), 0.0
    if isinstance(value, tuple | list) and len(value) == 2 \
            and all(_number(v) for v in value):
        return float(value[0]), float(value[1])
    if isinstance(value, tuple | list) and len(value) == 3 and _number(value[0]) \
            and _number(value[1]) and isinstance(value[2], tuple | list | np.ndarray) \
            and len(value[2]) == 4 and all(_number(v) for v in value[2]):
        return float(value[0]), float(value[1]), *(float(v) for v in value[2])
    if isinstance(value, np.generic) and value.dtype.kind in "fiu":  # np.float32, np.int64
        return float(value), 0.0
    return f"returned {_one_line(repr(value), 80)} ({type(value).__name__}), not a command"


class UserController(YawController):
    """The host of a user's class (see the module docstring)."""

    def __init__(self, name: str, design: Design, params: VehicleParams, *,
                 max_angle: float, handover_time: float = 0.1, budget: float = DEFAULT_BUDGET,
                 path: Sequence[str] = ()) -> None:
        super().__init__(design, max_angle=max_angle, handover_time=handover_time)
        self.name = name
        self.watchdog = Watchdog(budget)
        self.dt = design.dt
        self.hold_steps = round(HOLD_TIME / design.dt)
        cls = load_class(name, path)
        self.steers_front = bool(getattr(cls, "steers_front", False))
        self.acts_on_torques = bool(getattr(cls, "acts_on_torques", False))
        # the torque changes move at most by the actuators' step (the brake's rate)
        self.torque_step = float(stability_vector(params)[V_TORQUE_STEP])
        self.torques = (0.0, 0.0, 0.0, 0.0)  # in force: the host's last output
        self.context = UserContext(name, params, design, design.dt, params.simulation.speed,
                                   max_angle, budget)
        self.user = construct(cls, self.context)
        self.desired = 0.0  # Ψ̇des of the step to answer (from δf up to the step before)
        self.command = (0.0, 0.0)  # (δr, Δδf) in force: the host's last output
        self.offset = (0.0, 0.0)  # fading handover offset
        self.anchor: tuple[float, float] | None = None  # continue from this at the next answer
        self.failed_in_a_row = 0
        self.failures: list[Failure] = []  # not yet taken by take_events
        self.counts = dict.fromkeys(KINDS, 0)
        self.first: dict[str, Failure] = {}

    # --- the YawController interface ------------------------------------------------------
    def step(self, inp: ControllerInput) -> ControllerOutput:
        if not all(math.isfinite(v) for v in (inp.yaw_rate, inp.front_command, inp.rear_angle)):
            self.rejected_inputs += 1  # as the built-in laws: skip, keep the state, repeat
            return self._output(inp.step, self.command,
                                0.0 if self.last is None else self.last.yaw_rate_error)
        desired = self.desired
        error = inp.yaw_rate - desired
        fade = speed_fade(self.s, float(inp.wheel_speed), self.dt)
        kr = self.design.reference.kr
        if self.table.shape[0]:  # free speed: Kr at the speed measured, as the built-in laws
            kr = schedule(self.gains, self.table, self.speeds_kmh, self.kr_model, kr, self.s)
        # reference_update's arithmetic in Python, in its order (the same bits, a test; a
        # call into the compiled kernel from Python costs more than the whole step).
        self.desired = self.ref_a * desired + (1.0 - self.ref_a) * kr * float(inp.front_command)
        speed = float(self.s[S_SPEED]) if math.isfinite(self.s[S_SPEED]) else self.context.speed
        wheels = self.acts_on_torques and bool(inp.corners)
        user_input = UserInput(inp.step, inp.step * self.dt, float(inp.yaw_rate),
                               float(inp.front_command), float(inp.rear_angle), desired, error,
                               speed, tuple(inp.corners) if wheels else (),
                               tuple(float(t) for t in inp.requests) if wheels else ())
        answer = self._ask(user_input)
        if answer is None:
            self.failed_in_a_row += 1
            if self.failed_in_a_row > self.hold_steps:  # held long enough: fade to neutral
                self.command = (self.command[0] * self.decay, self.command[1] * self.decay)
                self.torques = self._towards((0.0, 0.0, 0.0, 0.0))
            self.anchor = self.command  # the next good step continues from here
        else:
            asked = answer[2:6] if wheels and len(answer) == 6 else (0.0, 0.0, 0.0, 0.0)
            self.torques = self._towards(tuple(fade * t for t in asked))
            self.failed_in_a_row = 0
            # a class that does not steer the front has no correction of its own (its graph
            # carries none); a 4WS correction it took over still fades out
            raw = (fade * self._clip(answer[0]),
                   fade * self._clip_front(answer[1]) if self.steers_front else 0.0)
            if self.anchor is not None:
                self.offset = (self.anchor[0] - raw[0], self.anchor[1] - raw[1])
                self.anchor = None
            self.command = (self._clip(raw[0] + self.offset[0]),
                            self._clip_front(raw[1] + self.offset[1]))
            self.offset = (self.offset[0] * self.decay, self.offset[1] * self.decay)
        return self._output(inp.step, self.command, error, desired)

    def handover(self, previous_command: float | None,
                 previous_front_correction: float | None = None,
                 previous_torques: Sequence[float] | None = None) -> None:
        """Becoming active: continue from the commands in force (the rear-only laws' front
        correction is 0), fade to the user's law (the torque changes at the actuators' rate)."""
        self.torques = (0.0, 0.0, 0.0, 0.0) if previous_torques is None else tuple(
            float(t) for t in previous_torques)  # type: ignore[assignment]
        if previous_command is None or not math.isfinite(previous_command):
            self.anchor = None
            self.offset = (0.0, 0.0)
            return
        front = (previous_front_correction if previous_front_correction is not None
                 and math.isfinite(previous_front_correction) else 0.0)
        self.anchor = (float(previous_command), float(front))

    # --- isolation ------------------------------------------------------------------------
    def _ask(self, inp: UserInput) -> tuple[float, ...] | None:
        """The user's commands for ``inp``, or None after recording why not."""
        try:
            value = self.watchdog.call(self.user.step, inp)
        except StepOverrun:
            self._fail(inp.step, "overrun", "cut off after " + self._used_text())
            return None
        except BaseException as exc:
            if isinstance(exc, KeyboardInterrupt):
                raise
            self._fail(inp.step, "raised", f"{type(exc).__name__}: {_one_line(str(exc))}")
            return None
        if self.watchdog.over(self.watchdog.used):  # judged once it returned
            self._fail(inp.step, "overrun", "took " + self._used_text())
            return None
        command = command_of(value)
        if isinstance(command, str):
            self._fail(inp.step, "bad_output", command)
            return None
        if not all(math.isfinite(v) for v in command):
            self._fail(inp.step, "non_finite", f"returned {command!r}")
            return None
        return command

    def _used_text(self) -> str:
        cpu, own, wall = self.watchdog.used
        w = self.watchdog
        return (f"{cpu / 1e6:.3f} ms CPU, {(own - cpu) / 1e6:.3f} ms waiting, {wall / 1e6:.3f} "
                f"ms wall (limits {w.budget_ns / 1e6:g} ms CPU, {w.block_ns / 1e6:g} ms "
                f"waiting, {w.wall_ns / 1e6:g} ms wall)")

    def _fail(self, step: int, kind: str, detail: str) -> None:
        action = ("holding the last command" if self.failed_in_a_row < self.hold_steps
                  else "fading to neutral")
        failure = Failure(step, kind, f"{self.name}: {detail}; {action}")
        self.counts[kind] += 1
        self.first.setdefault(kind, failure)
        self.failures.append(failure)

    def take_events(self) -> list[Failure]:
        """The failed steps since the last call (each a wall-clock fallback)."""
        out, self.failures = self.failures, []
        return out

    def summary(self) -> str:
        """One line: the failed steps per kind (empty if none)."""
        parts = [f"{kind} {n} (first at step {self.first[kind].step})"
                 for kind, n in self.counts.items() if n]
        return f"user controller {self.name}: failed steps: " + ", ".join(parts) if parts else ""

    # --- helpers --------------------------------------------------------------------------
    def _clip(self, value: float) -> float:
        return max(-self.max_angle, min(self.max_angle, value))

    def _towards(self, target: Sequence[float]) -> tuple[float, float, float, float]:
        """The torque changes in force moved towards ``target`` by at most a step each."""
        step = self.torque_step
        a, b, c, d = (now + max(-step, min(step, want - now))
                      for now, want in zip(self.torques, target, strict=True))
        return a, b, c, d

    def _clip_front(self, value: float) -> float:
        """Δδf within the design's correction bound (0.5°)."""
        return max(-self.max_correction, min(self.max_correction, value))

    def _output(self, step: int, command: tuple[float, float], error: float,
                desired: float | None = None) -> ControllerOutput:
        self.last = ControllerOutput(step, command[0],
                                     self.desired if desired is None else desired, error, None,
                                     front_correction=command[1], torques=self.torques)
        return self.last


def steers_front(name: str, path: Sequence[str] = ()) -> bool:
    """Whether user controller ``name`` commands a front correction: its class says so with
    ``steers_front = True`` (the graph then carries the correction topic, and the front
    corners wait for it; without it, a correction it returns is not applied)."""
    return bool(getattr(load_class(name, path), "steers_front", False))


def acts_on_torques(name: str, path: Sequence[str] = ()) -> bool:
    """Whether user controller ``name`` commands wheel-torque changes: its class says so
    with ``acts_on_torques = True`` (it then needs the full corner; the graph carries the
    torque changes, and every corner waits for them)."""
    return bool(getattr(load_class(name, path), "acts_on_torques", False))


def host(name: str, design: Design, params: VehicleParams, *, max_angle: float,
         handover_time: float = 0.1, budget: float = DEFAULT_BUDGET,
         path: Sequence[str] = ()) -> UserController:
    """The host of user controller ``name`` (UserControllerError if it cannot be loaded)."""
    return UserController(name, design, params, max_angle=max_angle,
                          handover_time=handover_time, budget=budget, path=path)
