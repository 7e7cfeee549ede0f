"""Yaw-controller node: a managed (lifecycle) node running one controller core (P, LQG, the
zero-sideslip feedforward, 4WS, H∞) or a user's (``-p controller:=package.module:Class``).

    yaw_controller --ros-args -r __node:=yaw_lqg -p controller:=lqg [-p initial_state:=active]

It answers exchange step k once it has the gyro (sensor_msgs/Imu), the driver's front-steer
command and both rear corners' steering states of step k; a step still incomplete when a later
one is complete is passed over (a wall-clock fallback, recorded). Configured but inactive it
keeps computing — the estimator tracks the rear angle actually applied — and publishes only its
signals (Ψ̇des, ΔΨ̇, β̂); active, it also publishes the rear-steer command, and with
``front_correction`` (a graph with a four-wheel-steering controller) the front correction Δδf,
which the front corners add to the driver's δf.

Handovers, all bumpless (the command starts from the one in force and fades to the law):
- scheduled (``schedule``, the launcher's ``--swap-at``): the node makes its own lifecycle
  transition at the exchange step, before answering it; an activation takes over from the
  previous controller's command of the step before, which it waits for. Sim time only: the
  graph gives the in-process bits.
- requested (``/<node>/change_state``, ``acm-sim swap-controller``): at whatever step the
  request arrives; the pending step is answered at once if the previous controller left it.
- cold join (``join``: started into a running graph): it lets the history arrive up to the
  step /clock shows, replays it through the core (the estimator and Ψ̇des start from what
  happened) and takes over from the rear angle the corners report.

Its pure logic (the core from the parameters, schedule, step inputs, handovers): ``node_core``.
"""

from __future__ import annotations

import math
import time

from geometry_msgs.msg import Vector3Stamped
from rclpy.clock import Clock, ClockType
from rclpy.lifecycle import Node as LifecycleNode
from rclpy.lifecycle import State, TransitionCallbackReturn
from rclpy.subscription import Subscription
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import Imu, JointState, MultiDOFJointState
from std_msgs.msg import String

from acm_ros import codecs, guard, runtime
from acm_vehicle_model.exchange import SteerCommand
from acm_vehicle_model.params import ParameterError
from acm_vehicle_model.protocol import contract

from . import node_core, step_watchdog, user
from .controllers import ControllerOutput, YawController
from .node_core import PREVIOUS, PREVIOUS_CORRECTION

INITIAL_STATES = ("unconfigured", "inactive", "active")
# s wall: a joining controller lets the topics' history arrive once its subscriptions
# have all matched (the history comes right after matching: a few ms of SHM transfers).
JOIN_SETTLE_TIME, JOIN_HISTORY_TIMEOUT = 0.1, 3.0  # join_lockstep, history_came


class YawControllerNode(LifecycleNode):
    def __init__(self) -> None:
        super().__init__("yaw_controller")
        self.kind = str(self.declare_parameter("controller", "lqg").value)
        self.initial_state = str(self.declare_parameter("initial_state", "unconfigured").value)
        if self.initial_state not in INITIAL_STATES:
            raise ValueError(f"initial_state: {self.initial_state!r} is not one of "
                             f"{', '.join(INITIAL_STATES)}")
        self.design_file = str(self.declare_parameter("design_file", "").value)
        self.p_gain = runtime.float_parameter(self, "p_gain", 1.3)
        self.kr = runtime.float_parameter(self, "kr", 0.0)  # 0: Kr(v) of the vehicle
        self.tau_r = runtime.float_parameter(self, "tau_r", 0.1)
        self.handover_time = runtime.float_parameter(self, "handover_time", 0.1)
        # A user controller's CPU time per step [s]; where its module is looked up first
        self.step_budget = runtime.float_parameter(self, "step_budget",
                                                   step_watchdog.DEFAULT_BUDGET)
        self.controller_path = str(self.declare_parameter("controller_path", "").value)
        self.schedule = node_core.parse_schedule(
            [s for s in self.declare_parameter("schedule", [""]).value if s])
        self.join = bool(self.declare_parameter("join", False).value)
        # 4WS in the graph: the active controller, any law, publishes a front correction.
        self.front_correction = bool(self.declare_parameter("front_correction", False).value)
        # The full corner: the rear corners' states carry their wheels' spin (the speed fade).
        self.longitudinal = bool(self.declare_parameter("longitudinal", False).value)
        # A graph with a controller that acts on the wheel torques: every corner's state and
        # the driver's requests come in, the active controller publishes its changes.
        self.wheel_torques = bool(self.declare_parameter("wheel_torques", False).value)
        # The friction-bounded reference instead of the thesis's (the stability laws always).
        self.bounded_reference = bool(self.declare_parameter("bounded_reference", False).value)
        # Either reads every corner's state (its friction estimate) and the driver's requests.
        self.reads_corners = self.wheel_torques or self.bounded_reference
        self.params = runtime.declare_vehicle_params(self)
        # noop: middleware ceiling (acm-sim bench): the same messages, the law replaced by 0.
        self.noop = bool(self.declare_parameter("noop", False).value)
        self.dt_ns = self.params.simulation.dt_ns
        self.core: YawController | None = None
        self.active = self.finished = False
        self.exit_code = 0
        self.idle = runtime.IdleWatch(self, "the lockstep inputs (gyro, driver, rear corners)",
                                     start=False)
        self.guard = guard.RunGuard(self, nameless=not self.join)  # guard.RunGuard.foreign
        self.fallbacks = guard.FallbackLog(self)
        self.inputs: dict[int, dict[str, float]] = {}
        self.next_step: int | None = None
        self.first_input: float | None = None
        self.clock_at_join: int | None = None  # the step /clock showed as a joiner came
        self.last_report = 0.0  # report_waiting
        self.last_output: ControllerOutput | None = None
        self.last_command_seen: SteerCommand | None = None
        self.last_correction_seen: SteerCommand | None = None
        self.last_torques_seen: tuple[int, tuple[float, ...]] | None = None
        self.command_sub: Subscription | None = None  # watch_commands
        self.torques_sub: Subscription | None = None
        self.correction_sub: Subscription | None = None
        self.scheduled_handover: float | None = None  # set while a scheduled activation runs
        self.scheduled_correction = math.nan
        self.scheduled_torques: tuple[float, ...] | None = None
        self.catching_up, self.replayed = False, 0  # a joiner replaying the history

    # --- lifecycle ---------------------------------------------------------------------------
    def on_configure(self, state: State) -> TransitionCallbackReturn:
        try:
            self.core = self.make_core()
        except (ParameterError, ValueError) as exc:
            self.get_logger().error(f"configure failed: {exc}")
            return TransitionCallbackReturn.FAILURE
        lockstep = runtime.qos(contract.LOCKSTEP_QOS)
        self.command_pub = self.create_lifecycle_publisher(
            JointState, contract.REAR_STEER_CMD.name, lockstep)
        self.correction_pub = self.create_lifecycle_publisher(
            JointState, contract.FRONT_CORRECTION.name, lockstep) if self.front_correction \
            else None
        self.torques_pub = self.create_lifecycle_publisher(
            JointState, contract.WHEEL_TORQUES.name, lockstep) if self.wheel_torques else None
        self.signal_pub = self.create_publisher(
            Vector3Stamped, contract.controller_signals(self.get_name()).name, lockstep)
        self.active_pub = self.create_publisher(
            String, contract.ACTIVE_CONTROLLER.name, runtime.qos(contract.LATCHED_QOS))
        # Raw CDR in and out (codecs.RawCodec): the same float64 bits, a fraction of the cost.
        self.imu_io = codecs.ImuIO()
        self.front_io = codecs.CommandIO(contract.FRONT_STEER_JOINT, wheels=("fl", "fr"))
        self.rear_io = codecs.CommandIO(contract.REAR_STEER_JOINT)
        self.correction_io = codecs.CommandIO(contract.FRONT_CORRECTION_JOINT)
        corners = ("fl", "fr", "rl", "rr") if self.reads_corners else ("rl", "rr")
        self.corner_io = {c: codecs.CornerStateIO(c, longitudinal=self.longitudinal)
                          for c in corners}
        self.driver_io = codecs.DriverCommandIO()
        self.torques_io = codecs.TorqueChangeIO()
        self.rolling_radius = (self.params.wheel.rolling_radius
                               if self.longitudinal and self.params.wheel is not None else None)
        self.signal_io = codecs.Vector3IO()
        subs = [
            self.create_subscription(Imu, contract.IMU.name, self.on_imu, lockstep, raw=True),
            self.create_subscription(JointState, contract.FRONT_STEER_CMD.name, self.on_front,
                                     lockstep, raw=True)]
        self.watch_commands(True)
        for corner in corners:
            subs.append(self.create_subscription(
                MultiDOFJointState, contract.corner_state(corner).name,
                lambda data, c=corner: self.on_rear_angle(c, data), lockstep, raw=True))
        self.ready = guard.ReadyAnnouncer(self, subs, on_ready=self.idle.touch)
        self.idle.start()
        if self.join:  # /clock is transient local, depth 1: the step the graph is at
            self.clock_io = codecs.ClockIO()
            self.create_subscription(ClockMsg, contract.CLOCK.name, self.on_clock,
                                     runtime.qos(contract.SIM_TIME_QOS), raw=True)
            self.create_timer(0.05, self.try_step,
                              clock=Clock(clock_type=ClockType.STEADY_TIME))  # JOIN_SETTLE_TIME
        self.get_logger().info(f"configured: {self.core.name} controller, "
                               f"dt = {self.params.simulation.dt:g} s")
        return TransitionCallbackReturn.SUCCESS

    def watch_commands(self, on: bool) -> None:
        """Follow the rear-steer command in force while inactive (to take over from it); the
        active controller knows its own, and leaves its messages undelivered to itself."""
        if on and self.command_sub is None:
            self.command_sub = self.create_subscription(
                JointState, contract.REAR_STEER_CMD.name, self.on_rear_command,
                runtime.qos(contract.LOCKSTEP_QOS), raw=True)
            if self.wheel_torques:
                self.torques_sub = self.create_subscription(
                    JointState, contract.WHEEL_TORQUES.name, self.on_torque_changes,
                    runtime.qos(contract.LOCKSTEP_QOS), raw=True)
            if self.front_correction:
                self.correction_sub = self.create_subscription(
                    JointState, contract.FRONT_CORRECTION.name, self.on_front_correction,
                    runtime.qos(contract.LOCKSTEP_QOS), raw=True)
        elif not on and self.command_sub is not None:
            self.destroy_subscription(self.command_sub)
            self.command_sub = None
            if self.correction_sub is not None:
                self.destroy_subscription(self.correction_sub)
                self.correction_sub = None
            if self.torques_sub is not None:
                self.destroy_subscription(self.torques_sub)
                self.torques_sub = None

    def make_core(self) -> YawController:
        return node_core.make_core(
            self.kind, self.params, design_file=self.design_file, p_gain=self.p_gain,
            kr=self.kr, tau_r=self.tau_r, handover_time=self.handover_time,
            step_budget=self.step_budget, controller_path=self.controller_path,
            free_speed=self.longitudinal, bounded=self.bounded_reference)

    def on_activate(self, state: State) -> TransitionCallbackReturn:
        assert self.core is not None
        result = super().on_activate(state)
        if self.scheduled_handover is not None:  # take over the commands of the step before
            self.core.handover(self.scheduled_handover, self.scheduled_correction,
                               self.scheduled_torques)
            self.scheduled_handover = None
            pending = None
        else:
            previous = self.last_command_seen
            correction = self.last_correction_seen
            torques = self.last_torques_seen
            self.core.handover(None if previous is None else previous.angle,
                               None if correction is None else correction.angle,
                               None if torques is None else torques[1])
            out = self.last_output  # answered at once if the previous controller left it
            pending = out if out is not None and (previous is None or previous.step < out.step) \
                else None
        self.active = True
        self.watch_commands(False)
        self.announce(self.get_name())
        if pending is not None:
            self.publish_command(pending)
        return result

    def on_deactivate(self, state: State) -> TransitionCallbackReturn:
        self.active = False
        self.watch_commands(True)
        self.announce("none")
        return super().on_deactivate(state)

    def announce(self, name: str) -> None:
        self.active_pub.publish(String(data=name))
        state = "active" if name != "none" else "inactive"
        if self.next_step is None:
            self.get_logger().info(f"{state} from its first step")
        else:
            t = self.next_step * self.dt_ns * 1e-9
            self.get_logger().info(f"{state} from step {self.next_step} (sim t = {t:.3f} s)")

    # --- lockstep inputs -----------------------------------------------------------------
    def store(self, step: int, key: str, value: float) -> None:
        self.idle.touch()
        if self.next_step is not None and step < self.next_step:
            return  # a step already answered or passed over (late history)
        self.inputs.setdefault(step, {})[key] = value
        self.try_step()

    def on_imu(self, data: bytes) -> None:
        step, yaw_rate = self.imu_io.decode_yaw_rate(data, self.dt_ns)
        self.store(step, "r", yaw_rate)

    def on_front(self, data: bytes) -> None:
        cmd = self.front_io.decode(data, self.dt_ns)
        if self.reads_corners:  # the driver's requests, stored before they complete a step
            step, requests = self.driver_io.decode_torques(data, self.dt_ns)
            for i, torque in enumerate(requests):
                self.store(step, f"{node_core.REQUESTS}_{i}", torque)
            self.store(step, node_core.REQUESTS, 0.0)
        self.store(cmd.step, "front", cmd.angle)

    def on_rear_angle(self, corner: str, data: bytes) -> None:
        report = self.corner_io[corner].decode(data, self.dt_ns)
        if self.rolling_radius is not None:  # first: the angle may complete the step
            self.store(report.step, f"{corner}_speed", report.wheel_speed * self.rolling_radius)
        if self.reads_corners:
            for key, value in node_core.corner_values(corner, report):
                self.store(report.step, key, value)
        self.store(report.step, corner, report.steer_angle)

    def on_torque_changes(self, data: bytes) -> None:
        step, changes = self.torques_io.decode(data, self.dt_ns)
        if self.last_torques_seen is None or step >= self.last_torques_seen[0]:
            self.last_torques_seen = (step, changes)
        if node_core.takes_over(self.schedule, step + 1):
            for i, change in enumerate(changes):
                self.store(step + 1, f"{node_core.PREVIOUS_TORQUES}_{i}", change)
            self.store(step + 1, node_core.PREVIOUS_TORQUES, 0.0)

    def on_rear_command(self, data: bytes) -> None:
        cmd = self.rear_io.decode(data, self.dt_ns)
        if self.last_command_seen is None or cmd.step >= self.last_command_seen.step:
            self.last_command_seen = cmd
        if node_core.takes_over(self.schedule, cmd.step + 1):
            self.store(cmd.step + 1, PREVIOUS, cmd.angle)  # what a scheduled takeover needs

    def on_front_correction(self, data: bytes) -> None:
        cmd = self.correction_io.decode(data, self.dt_ns)
        if self.last_correction_seen is None or cmd.step >= self.last_correction_seen.step:
            self.last_correction_seen = cmd
        if node_core.takes_over(self.schedule, cmd.step + 1):
            self.store(cmd.step + 1, PREVIOUS_CORRECTION, cmd.angle)

    def complete_steps(self) -> list[int]:
        return node_core.complete_steps(self.inputs, self.schedule, self.active,
                                        self.front_correction, self.wheel_torques,
                                        self.reads_corners)

    def try_step(self) -> None:
        if self.guard.refused is not None or self.core is None:
            return
        if self.next_step is None:
            if not self.join:
                self.next_step = 0  # started with the run: every step from the first
            elif not self.join_lockstep():
                return
        while True:
            complete = self.complete_steps()
            if not complete:
                return
            # The earliest complete step, not one still waiting for inputs that will never
            # come (node_core.pop_step says why): go on from it rather than wait forever.
            step = min(complete)
            if step > self.next_step:
                self.fallbacks.record(self.next_step, "passed_over",
                                      f"inputs of steps {self.next_step}..{step - 1} "
                                      f"incomplete while step {step} is complete; resuming")
            values = node_core.pop_step(self.inputs, step)
            self.run_schedule(step, values)
            if node_core.stale(self.inputs, step, self.catching_up):
                assert self.core is not None
                self.last_output = self.core.step(node_core.core_input(step, values))
                self.replayed += 1
            else:
                if self.catching_up:
                    self.take_over(step, values)
                self.answer(step, values)
            self.next_step = step + 1

    def join_lockstep(self) -> bool:
        """A cold join: once the subscriptions have matched and the history had time to
        arrive, start from its oldest complete step; the steps the graph has already passed
        are replayed (``catching_up``: computed, not sent), so the estimator and Ψ̇des start
        from what happened, and the first command sent takes over from the rear angle in
        force then."""
        if self.first_input is None:
            if not self.ready.ready:  # every subscription matched
                return False
            self.first_input = time.monotonic()
        if time.monotonic() - self.first_input < JOIN_SETTLE_TIME or not self.history_came():
            return False
        complete = sorted(self.complete_steps())
        if not complete:
            self.report_waiting()
            return False
        self.next_step = complete[0]
        self.catching_up = True
        return True

    def on_clock(self, data: bytes) -> None:
        if self.clock_at_join is None:
            self.clock_at_join = self.clock_io.decode_ns(data) // self.dt_ns

    def history_came(self) -> bool:
        """The history came up to the step the graph was at as this node came (it comes in
        bursts: a joiner once took over at step 212 of 500), or JOIN_HISTORY_TIMEOUT passed."""
        newest = node_core.newest_inputs(self.inputs)["r"]
        if node_core.reaches(newest, self.clock_at_join):
            return True
        if newest is None or time.monotonic() - (self.first_input or 0.0) < JOIN_HISTORY_TIMEOUT:
            return False
        self.get_logger().warning(f"history up to step {newest} only (the graph was at step "
                                  f"{self.clock_at_join}); joining from it")
        self.clock_at_join = newest
        return True

    def take_over(self, step: int, v: dict[str, float]) -> None:
        """The first step a joining controller answers live: fade from the command in force
        (a live controller's, else the corners' angle on its way to neutral)."""
        assert self.core is not None
        self.catching_up = False
        in_force = node_core.in_force(self.last_command_seen, step, v)
        correction = self.last_correction_seen
        torques = self.last_torques_seen
        if self.active:
            self.core.handover(in_force, correction.angle if correction is not None
                               and correction.step >= step - 1 else None,
                               torques[1] if torques is not None and torques[0] >= step - 1
                               else None)
        self.get_logger().info(
            f"joined the lockstep at step {step} after replaying {self.replayed} steps of "
            f"history; taking over from {math.degrees(in_force):.4f} deg")

    def run_schedule(self, step: int, values: dict[str, float]) -> None:
        """Scheduled lifecycle transitions take effect at their step, before it is answered
        (one of a step passed over, at the next step answered)."""
        for due in sorted(s for s in self.schedule if s <= step):
            state, takes_over = self.schedule.pop(due)
            if state == "active" and not self.active:
                self.scheduled_handover, self.scheduled_correction = \
                    node_core.scheduled_handover(values, self.last_command_seen, takes_over)
                self.scheduled_torques = node_core.previous_torques(values) if takes_over \
                    else None
                self.trigger_activate()
                self.scheduled_handover = None
            elif state == "inactive" and self.active:
                self.trigger_deactivate()

    def report_waiting(self) -> None:
        """Inputs arrive but never a whole step (a topic not matched?): say which, every 2 s."""
        now = time.monotonic()
        if self.first_input is None or now - max(self.first_input, self.last_report) < 2.0:
            return
        self.last_report = now
        newest = node_core.newest_inputs(self.inputs)
        self.get_logger().warning(f"no step with all four inputs yet; newest step per input: "
                                  f"{newest}")

    def answer(self, step: int, v: dict[str, float]) -> None:
        assert self.core is not None
        rejected = self.core.rejected_inputs
        out = (ControllerOutput(step, 0.0, 0.0, 0.0, None) if self.noop else
               self.core.step(node_core.core_input(step, v)))
        if self.core.rejected_inputs != rejected:  # the core holds its state and command
            self.get_logger().error(f"non-finite input at step {step}: {v}; holding")
        if isinstance(self.core, user.UserController):
            self.record_user_failures(self.core)
        self.last_output = out
        if self.active:
            self.publish_command(out)
        beta = 0.0 if out.beta_estimate is None else out.beta_estimate
        self.signal_pub.publish(self.signal_io.encode(step * self.dt_ns, out.yaw_rate_desired,
                                                      out.yaw_rate_error, beta))

    def record_user_failures(self, core: user.UserController) -> None:
        """Each failed step of a user controller is a wall-clock fallback (the run exits 5);
        the log says the first of each kind, the count per kind comes as the node ends."""
        for failure in core.take_events():
            self.fallbacks.record(failure.step, failure.kind, failure.detail,
                                  log=core.first[failure.kind] is failure)

    def destroy_node(self) -> None:
        if isinstance(self.core, user.UserController) and self.core.summary():
            self.get_logger().warning(self.core.summary())
        super().destroy_node()

    def publish_command(self, out: ControllerOutput) -> None:
        self.command_pub.publish(
            self.rear_io.encode(SteerCommand(out.step, out.rear_command), self.dt_ns))
        if self.correction_pub is not None:
            self.correction_pub.publish(self.correction_io.encode(
                SteerCommand(out.step, out.front_correction), self.dt_ns))
        if self.torques_pub is not None:
            self.torques_pub.publish(self.torques_io.encode(out.step, out.torques, self.dt_ns))


def main(args: list[str] | None = None) -> None:
    raise SystemExit(runtime.run_node(_create, args))


def _create() -> YawControllerNode:
    node = YawControllerNode()
    if node.initial_state in ("inactive", "active"):
        if node.trigger_configure() != TransitionCallbackReturn.SUCCESS:
            raise ValueError(f"{node.get_name()}: configuration failed (see log)")
        if node.initial_state == "active":
            node.trigger_activate()
    return node
