"""Corner-module node: one process per wheel (``-p corner:=fl|fr|rl|rr``).

Subscribes to the chassis odometry — on the multibody plant (``plant:=multibody``) to the
wheels' contact states (/vehicle/wheels) instead, of which it takes its own entry — and to
its axle's steering command; publishes, once per step, its state
(sensor_msgs/MultiDOFJointState: the steering joint's angle and rate with the tire's lateral
and normal force) and its health (diagnostic_msgs/DiagnosticArray on /diagnostics).

Lockstep: the state of step k is answered once the command of step k-1 has arrived (front:
from the driver, always; rear: from the yaw controller when ``wait_for_rear_command`` is set),
or after ``command_timeout`` wall seconds; after such a miss the module stops waiting (the car
drives on) until a command arrives again. What a missing command *does* is the core's sim-time
watchdog (``command_max_age``, ``front_hold_time``; see corner_module.py). ``fault`` (runtime
parameter, ``KIND[:VALUE][@T]``) injects an actuator fault. Without any input for
``idle_timeout`` wall seconds (the chassis is gone) the node exits with code 4.
"""

from __future__ import annotations

import math
import time
from typing import Generic, TypeVar

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from nav_msgs.msg import Odometry
from rcl_interfaces.msg import SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState, MultiDOFJointState

from acm_ros import codecs, guard, messages, runtime
from acm_vehicle_model.actuator import corrected_command
from acm_vehicle_model.corners import Corner
from acm_vehicle_model.exchange import ChassisState, CornerReport, SteerCommand, WheelState
from acm_vehicle_model.plant import PLANTS
from acm_vehicle_model.protocol import contract

from .corner_module import CornerModule, CornerStatus, warm_up
from .corner_wheel import ENERGIES, W_MU
from .faults import Fault, health_names

DIAGNOSTICS_PERIOD_STEPS = 200  # also on every change

Item = TypeVar("Item")


class Inbox(Generic[Item]):
    """One input the answer to a state may wait for (the steering commands; a front corner's
    corrections): what came in, by step; whether anything has; and whether the node stopped
    waiting for it after a timeout (``lost``, until the next one comes in)."""

    def __init__(self, what: str, waits: bool, first_step: int) -> None:
        self.what = what  # for the log, e.g. "steering commands from the driver"
        self.waits = waits
        self.first_step = first_step  # -1: from the first that comes in
        self.by_step: dict[int, Item] = {}
        self.seen = False
        self.lost = False

    def expects(self, step: int) -> bool:
        """Whether the answer to the state of ``step`` waits for this input (see
        ``first_step``)."""
        if not self.waits:
            return False
        return step >= self.first_step if self.first_step >= 0 else self.seen

    def put(self, step: int, item: Item) -> bool:
        """Keep ``item`` of ``step``; True if the node had stopped waiting (it is back)."""
        self.by_step[step] = item
        self.seen = True
        back, self.lost = self.lost, False
        return back

    def take(self, step: int) -> Item | None:
        """The item of ``step`` (None if none came), dropped with every older one."""
        item = self.by_step.pop(step, None)
        for old in [s for s in self.by_step if s < step]:
            del self.by_step[old]
        return item


class CornerNode(Node):
    def __init__(self) -> None:
        super().__init__("corner_module")
        label = str(self.declare_parameter("corner", "").value)
        self.corner = Corner.parse(label)
        params = runtime.declare_vehicle_params(self)
        self.plant = str(self.declare_parameter("plant", "simple").value)
        if self.plant not in PLANTS:
            raise ValueError(f"plant: {self.plant!r} is not one of {', '.join(PLANTS)}")
        # The state it answers for: the body's odometry (simple plant: the corner computes its
        # contact from it), or its wheel's entry of the plant's wheel states (multibody).
        self.input_topic = contract.WHEELS if self.plant == "multibody" else contract.ODOM
        self.command_timeout = runtime.positive_parameter(self, "command_timeout", 1.0)
        self.idle = runtime.IdleWatch(self, f"{self.input_topic.name} from the chassis")
        wait_rear = bool(self.declare_parameter("wait_for_rear_command", False).value)
        self.waits_for_command = self.corner.is_front or wait_rear
        # The first step whose answer waits for the command of the step before: 1 when a
        # controller (or the driver) commands from step 0, k + 1 for a controller scheduled
        # to start at step k, -1 = from the first command that arrives (a process started
        # later, a standby swapped in by hand).
        self.command_from = 1 if self.corner.is_front else int(
            self.declare_parameter("rear_command_from_step", 1).value)
        # A front corner in a graph with a four-wheel-steering controller also waits for the
        # active controller's correction of the step before (from the step after the first
        # activation, like the rear's command), and steers the driver's δf plus it.
        self.waits_for_correction = self.corner.is_front and bool(
            self.declare_parameter("wait_for_front_correction", False).value)
        self.correction_from = int(self.declare_parameter("front_correction_from_step", 1).value)
        self.corrections: Inbox[float] = Inbox("front corrections from the yaw controller",
                                               self.waits_for_correction, self.correction_from)
        self.dt_ns = params.simulation.dt_ns
        # The full corner (docs/corner.md): its wheel drives and brakes, on the driver's
        # wheel-torque request of the step before; ``friction`` the road's μ under it (0:
        # the vehicle's).
        self.longitudinal = bool(self.declare_parameter("longitudinal", False).value)
        friction = runtime.float_parameter(self, "friction", 0.0)
        self.module = CornerModule(
            params, self.corner,
            command_max_age=runtime.float_parameter(self, "command_max_age", 0.05),
            front_hold_time=runtime.float_parameter(self, "front_hold_time", 1.0),
            longitudinal=self.longitudinal,
            abs_on=bool(self.declare_parameter("abs", True).value),
            tcs_on=bool(self.declare_parameter("traction_control", True).value),
            friction=friction if friction > 0.0 else None)
        self.torques: Inbox[float] = Inbox("wheel-torque requests from the driver",
                                           self.longitudinal, 1)
        # In a graph with a controller that acts on the wheel torques (ESC, torque
        # vectoring, ICC): the active controller's change of each step, added to the driver's
        # request (from the step after the first activation, like the correction).
        self.torque_changes: Inbox[float] = Inbox(
            "wheel-torque changes from the yaw controller",
            self.longitudinal and bool(self.declare_parameter("wait_for_torque_change",
                                                              False).value),
            int(self.declare_parameter("torque_change_from_step", 1).value))
        self.module.set_fault(Fault.parse(str(self.declare_parameter("fault", "none").value)))
        # noop: middleware ceiling (acm-sim bench), the same messages with constants.
        self.noop = bool(self.declare_parameter("noop", False).value)
        self.add_on_set_parameters_callback(self.on_parameters)
        self.finished = False
        self.exit_code = 0

        c = self.corner.label
        lockstep = runtime.qos(contract.LOCKSTEP_QOS)
        self.state_pub = self.create_publisher(
            MultiDOFJointState, contract.corner_state(c).name, lockstep)
        self.diag_pub = self.create_publisher(DiagnosticArray, contract.DIAGNOSTICS.name, 10)
        cmd_topic = contract.FRONT_STEER_CMD if self.corner.is_front else contract.REAR_STEER_CMD
        self.command_source = cmd_topic.publisher
        self.commands: Inbox[SteerCommand] = Inbox(
            f"steering commands from the {self.command_source}", self.waits_for_command,
            self.command_from)
        # Raw CDR in and out (codecs.RawCodec): the same float64 bits, a fraction of the cost.
        self.odom_io = codecs.OdometryIO()
        self.wheels_io = codecs.WheelsIO()
        self.index = int(self.corner)  # its entry in a wheels message
        # its own wheel's angle where the command addresses the wheels one by one
        self.command_io = codecs.CommandIO(
            contract.FRONT_STEER_JOINT if self.corner.is_front else contract.REAR_STEER_JOINT,
            corner=c, wheels=("fl", "fr") if self.corner.is_front else ("rl", "rr"))
        self.report_io = codecs.CornerStateIO(c, self.module.geometry.position,
                                              self.longitudinal)
        command_sub = self.create_subscription(JointState, cmd_topic.name, self.on_command,
                                               lockstep, raw=True)
        subs = [command_sub]
        if self.longitudinal:  # the torque requests come in the driver's command
            self.torque_io = codecs.DriverCommandIO()
            if not self.corner.is_front:
                subs.append(self.create_subscription(
                    JointState, contract.FRONT_STEER_CMD.name, self.on_torque, lockstep,
                    raw=True))
        if self.torque_changes.waits:
            self.change_io = codecs.TorqueChangeIO()
            self.create_subscription(JointState, contract.WHEEL_TORQUES.name,
                                     self.on_torque_change, lockstep, raw=True)
        if self.waits_for_correction:
            self.correction_io = codecs.CommandIO(contract.FRONT_CORRECTION_JOINT)
            self.create_subscription(JointState, contract.FRONT_CORRECTION.name,
                                     self.on_correction, lockstep, raw=True)
        if self.plant == "multibody":
            state_sub = self.create_subscription(MultiDOFJointState, contract.WHEELS.name,
                                                 self.on_wheels, lockstep, raw=True)
        else:
            state_sub = self.create_subscription(Odometry, contract.ODOM.name, self.on_odom,
                                                 lockstep, raw=True)
        self.guard = guard.RunGuard(self)
        self.fallbacks = guard.FallbackLog(self)
        # Ready once it hears the chassis and, if it waits for them, its commands' source.
        commanded_from_start = self.waits_for_command and self.command_from == 1
        self.ready = guard.ReadyAnnouncer(
            self, [state_sub, *subs[:1 if commanded_from_start else 0], *subs[1:]],
            on_ready=self.idle.touch)
        self.pending: ChassisState | WheelState | None = None
        self.pending_since = 0.0
        self.last_status: tuple[str, str, int, int, int, int] | None = None
        self.create_timer(0.05, self.check_timeout, clock=Clock(clock_type=ClockType.STEADY_TIME))
        # Kernels loaded now, not at the first lockstep step; last, so that DDS discovers the
        # endpoints above while this takes its ≈ 0.3 s of CPU.
        warm_up(params, self.plant)

    def on_parameters(self, changes: list[Parameter]) -> SetParametersResult:
        for change in changes:
            if change.name == "fault":
                try:
                    self.module.set_fault(Fault.parse(str(change.value)))
                except ValueError as exc:
                    return SetParametersResult(successful=False, reason=str(exc))
                self.get_logger().warning(f"fault injected: {change.value}")
        return SetParametersResult(successful=True)

    def on_command(self, data: bytes) -> None:
        self.idle.touch()
        command = self.command_io.decode(data, self.dt_ns)
        if self.longitudinal and self.corner.is_front:  # both stored before the answer
            step, requests = self.torque_io.decode_torques(data, self.dt_ns)
            self.note(self.torques, step, requests[self.index])
        self.heard(self.commands, command.step, command)

    def on_torque(self, data: bytes) -> None:
        self.idle.touch()
        step, requests = self.torque_io.decode_torques(data, self.dt_ns)
        self.heard(self.torques, step, requests[self.index])

    def on_torque_change(self, data: bytes) -> None:
        self.idle.touch()
        step, changes = self.change_io.decode(data, self.dt_ns)
        self.heard(self.torque_changes, step, changes[self.index])

    def on_correction(self, data: bytes) -> None:
        self.idle.touch()
        correction = self.correction_io.decode(data, self.dt_ns)
        self.heard(self.corrections, correction.step, correction.angle)

    def heard(self, inbox: Inbox[Item], step: int, item: Item) -> None:
        self.note(inbox, step, item)
        self.try_answer()

    def note(self, inbox: Inbox[Item], step: int, item: Item) -> None:
        if inbox.put(step, item):
            self.get_logger().info(f"{inbox.what} again (step {step})")

    def on_odom(self, data: bytes) -> None:
        self.idle.touch()
        self.pending = self.odom_io.decode(data, self.dt_ns)
        self.pending_since = time.monotonic()
        self.try_answer()

    def on_wheels(self, data: bytes) -> None:
        self.idle.touch()
        self.pending = self.wheels_io.decode(data, self.dt_ns, self.index)
        self.pending_since = time.monotonic()
        self.try_answer()

    def try_answer(self, *, timed_out: bool = False) -> None:
        state = self.pending
        if state is None or self.guard.refused is not None:
            return
        if state.step > 0:
            previous = state.step - 1
            commands, corrections = self.commands, self.corrections
            if previous not in commands.by_step and commands.expects(state.step) \
                    and not commands.lost and not timed_out:
                return  # wait for the command of the previous step
            # And for the controller's correction of it, and the driver's torque request.
            if self.awaits(corrections, state.step, timed_out, "correction_timeout",
                           "steering the driver's command alone until corrections return"):
                return
            if self.awaits(self.torques, state.step, timed_out, "torque_timeout",
                           "not waiting until they return (watchdog: no torque)"):
                return
            if self.awaits(self.torque_changes, state.step, timed_out, "torque_change_timeout",
                           "the driver's requests alone until changes return"):
                return
            torque = self.torques.take(previous)
            change = self.torque_changes.take(previous)
            if torque is not None:
                if change is not None and change != 0.0:
                    if math.isfinite(change):
                        torque = torque + change
                    else:
                        self.module.rejected_commands += 1
                self.module.set_torque_request(torque, previous)
            correction = corrections.take(previous)
            command = commands.take(previous)
            if command is not None:
                self.module.set_command(corrected_command(
                    command.angle, 0.0 if correction is None else correction), command.step)
            elif commands.expects(state.step):
                self.module.missed_commands += 1
                if not commands.lost:
                    commands.lost = True
                    self.fallbacks.record(
                        state.step - 1, "command_timeout",
                        f"no steering command from the {self.command_source} within "
                        f"{self.command_timeout:g} s wall; not waiting until commands return "
                        "(watchdog: "
                        f"{'hold, then neutral' if self.corner.is_front else 'rear to neutral'})")
        self.pending = None
        if self.noop:
            report = CornerReport(state.step, 0.0, 0.0, 0.0, 0.0)
        elif isinstance(state, WheelState):
            report = self.module.step_wheel(state)
        else:
            report = self.module.step(state)
        self.state_pub.publish(self.report_io.encode(report, self.dt_ns))
        self.report_status(state.step)

    def awaits(self, inbox: Inbox[Item], step: int, timed_out: bool, kind: str,
               then: str) -> bool:
        """Whether the answer to ``step`` still waits for ``inbox``'s item of the step before;
        after a timeout it stops waiting, with one fallback record (``kind``: what it does
        ``then``) until the input returns."""
        previous = step - 1
        if previous in inbox.by_step or not inbox.expects(step):
            return False
        if not inbox.lost and not timed_out:
            return True
        if not inbox.lost:
            inbox.lost = True
            self.fallbacks.record(previous, kind, f"no {inbox.what} within "
                                  f"{self.command_timeout:g} s wall; {then}")
        return False

    def report_status(self, step: int) -> None:
        status = self.module.status(step)
        key = (status.fallback, status.fault, status.rejected_commands,
               status.saturated_commands, status.missed_commands, status.health)
        if key == self.last_status and step % DIAGNOSTICS_PERIOD_STEPS:
            return
        if key != self.last_status and self.last_status is not None:
            if status.fallback and status.fallback != self.last_status[0]:
                self.get_logger().warning(
                    f"watchdog at step {step}: command {status.command_age:.3f} s old, "
                    f"fallback {status.fallback}")
        self.last_status = key
        # Canonical bytes: a plain publish leaves earlier samples' bytes in the CDR padding.
        self.diag_pub.publish(codecs.canonical_bytes(self.diagnostics(step, status)))

    def diagnostics(self, step: int, s: CornerStatus) -> DiagnosticArray:
        level = DiagnosticStatus.OK
        message = "ok"
        if s.fault != "none":
            level, message = DiagnosticStatus.ERROR, f"actuator fault: {s.fault}"
        elif s.fallback and not self.commands.expects(step):
            message = "no controller active: neutral"  # the nominal rear state
        elif s.fallback:
            level = DiagnosticStatus.ERROR if s.fallback == "neutral" else DiagnosticStatus.WARN
            message = f"no valid command: {s.fallback}"
        elif s.rejected_commands or s.saturated_commands:
            level, message = DiagnosticStatus.WARN, "invalid commands seen"
        age = f"{s.command_age:.4f}" if math.isfinite(s.command_age) else "inf"
        array = DiagnosticArray()
        array.header.stamp = messages.stamp(step * self.dt_ns)
        array.status = [DiagnosticStatus(
            level=level, name=f"acm/corner_{self.corner.label}", message=message,
            hardware_id=f"acm_{self.corner.label}",
            values=[KeyValue(key=k, value=v) for k, v in (
                ("fallback", s.fallback or "none"), ("fault", s.fault),
                ("command_age_s", age),
                ("rejected_commands", str(s.rejected_commands)),
                ("saturated_commands", str(s.saturated_commands)),
                ("missed_commands", str(s.missed_commands)),
                ("health", " ".join(health_names(s.health)) or "ok"),
                *self.wheel_values())])]
        return array

    def wheel_values(self) -> list[tuple[str, str]]:
        """The full corner's energies so far [J] (corner_wheel.ENERGIES) and its slip
        control's friction estimate; nothing at held speed."""
        if not self.longitudinal:
            return []
        wheel = self.module.wheel
        return [*((f"{name}_energy_J", f"{wheel[index]:.1f}")
                  for name, index in ENERGIES.items()),
                ("friction_estimate", f"{wheel[W_MU]:.3f}")]

    def destroy_node(self) -> None:
        """Stopped after the chassis: its states reach every reader (the recorder) first."""
        t0 = time.monotonic()
        unacked = runtime.wait_for_acks(
            [(contract.corner_state(self.corner.label).name, self.state_pub)])
        runtime.warn_unacked(self, unacked, time.monotonic() - t0)
        super().destroy_node()

    def check_timeout(self) -> None:
        waited = time.monotonic() - self.pending_since
        if self.pending is not None and waited > self.command_timeout:
            self.try_answer(timed_out=True)


def main(args: list[str] | None = None) -> None:
    raise SystemExit(runtime.run_node(CornerNode, args))
