"""Yaw-controller node: a managed (lifecycle) node running the P or the LQG core.

    yaw_controller --ros-args -r __node:=yaw_lqg -p controller:=lqg [-p initial_state:=active]

It answers exchange step k once it has the gyro (sensor_msgs/Imu), the driver's front-steer
command and both rear corners' steering states of step k; a step still incomplete when a
later one is complete is passed over (logged). Configured but inactive it keeps computing —
the estimator tracks the rear angle actually applied — and publishes only its signals
(Ψ̇des, ΔΨ̇, β̂); active, it also publishes the rear-steer command. On activation it takes
over from the command in force (bumpless) and, if the previous controller left the latest
step unanswered, answers it at once, so a swap never leaves the rear corners waiting.
"""

from __future__ import annotations

import math
import time
from pathlib import Path

from geometry_msgs.msg import Vector3Stamped
from rclpy.clock import Clock, ClockType
from rclpy.lifecycle import Node as LifecycleNode
from rclpy.lifecycle import State, TransitionCallbackReturn
from rclpy.subscription import Subscription
from sensor_msgs.msg import Imu, JointState, MultiDOFJointState
from std_msgs.msg import String

from acm_vehicle_model import contract, ros_io
from acm_vehicle_model.params import ParameterError
from acm_vehicle_model.wire import SteerCommand

from .controllers import ControllerInput, ControllerOutput, YawController, create, warm_up
from .gains import Design

INITIAL_STATES = ("unconfigured", "inactive", "active")
JOIN_SETTLE_TIME = 0.3  # s wall, see try_step


class YawControllerNode(LifecycleNode):
    def __init__(self) -> None:
        super().__init__("yaw_controller")
        self.kind = str(self.declare_parameter("controller", "lqg").value)
        self.initial_state = str(self.declare_parameter("initial_state", "unconfigured").value)
        if self.initial_state not in INITIAL_STATES:
            raise ValueError(f"initial_state: {self.initial_state!r} is not one of "
                             f"{', '.join(INITIAL_STATES)}")
        self.design_file = str(self.declare_parameter("design_file", "").value)
        self.p_gain = float(self.declare_parameter("p_gain", 1.3).value)
        self.kr = float(self.declare_parameter("kr", 7.9963).value)
        self.tau_r = float(self.declare_parameter("tau_r", 0.1).value)
        self.handover_time = float(self.declare_parameter("handover_time", 0.1).value)
        self.params = ros_io.declare_vehicle_params(self)
        # noop: middleware ceiling (acm-sim bench): the same messages, the law replaced by 0.
        self.noop = bool(self.declare_parameter("noop", False).value)
        self.dt_ns = self.params.simulation.dt_ns
        self.core: YawController | None = None
        self.active = False
        self.finished = False
        self.exit_code = 0
        self.idle = ros_io.IdleWatch(self)
        self.inputs: dict[int, dict[str, float]] = {}
        self.next_step: int | None = None
        self.first_input: float | None = None
        self.last_report = 0.0  # report_waiting
        self.last_output: ControllerOutput | None = None
        self.last_command_seen: SteerCommand | None = None
        self.command_sub: Subscription | None = None

    # --- lifecycle ---------------------------------------------------------------------------
    def on_configure(self, state: State) -> TransitionCallbackReturn:
        try:
            self.core = self.make_core()
        except (ParameterError, ValueError) as exc:
            self.get_logger().error(f"configure failed: {exc}")
            return TransitionCallbackReturn.FAILURE
        lockstep = ros_io.qos(contract.LOCKSTEP_QOS)
        self.command_pub = self.create_lifecycle_publisher(
            JointState, contract.REAR_STEER_CMD.name, lockstep)
        self.signal_pub = self.create_publisher(
            Vector3Stamped, contract.controller_signals(self.get_name()).name, lockstep)
        self.active_pub = self.create_publisher(
            String, contract.ACTIVE_CONTROLLER.name, ros_io.qos(contract.LATCHED_QOS))
        # Raw CDR in and out (ros_io.RawCodec): the same float64 bits, a fraction of the cost.
        self.imu_io = ros_io.ImuIO()
        self.front_io = ros_io.CommandIO(contract.FRONT_STEER_JOINT)
        self.rear_io = ros_io.CommandIO(contract.REAR_STEER_JOINT)
        self.corner_io = {c: ros_io.CornerStateIO(c) for c in ("rl", "rr")}
        self.signal_io = ros_io.Vector3IO()
        self.create_subscription(Imu, contract.IMU.name, self.on_imu, lockstep, raw=True)
        self.create_subscription(JointState, contract.FRONT_STEER_CMD.name, self.on_front,
                                 lockstep, raw=True)
        self.watch_commands(True)
        for corner in ("rl", "rr"):
            self.create_subscription(
                MultiDOFJointState, contract.corner_state(corner).name,
                lambda data, c=corner: self.on_rear_angle(c, data), lockstep, raw=True)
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
                ros_io.qos(contract.LOCKSTEP_QOS), raw=True)
        elif not on and self.command_sub is not None:
            self.destroy_subscription(self.command_sub)
            self.command_sub = None

    def make_core(self) -> YawController:
        if self.design_file:
            gains = Design.load(Path(self.design_file))
            if abs(gains.dt - self.params.simulation.dt) > 1e-12:
                raise ValueError(f"design_file: designed for dt = {gains.dt:g} s, the graph "
                                 f"runs at {self.params.simulation.dt:g} s")
        else:  # design from the vehicle file (imports python-control: slower start)
            from .design import design
            from .reference_model import ReferenceParams
            gains = design(self.params, ref=ReferenceParams(self.kr, self.tau_r),
                           p_gain=self.p_gain)
        core = create(self.kind, gains, max_angle=self.params.actuator_rear.max_angle,
                      handover_time=self.handover_time)
        warm_up(self.kind, gains, self.params)  # kernel loaded now, not at the first step
        return core

    def on_activate(self, state: State) -> TransitionCallbackReturn:
        assert self.core is not None
        result = super().on_activate(state)
        previous = self.last_command_seen
        self.core.handover(None if previous is None else previous.angle)
        self.active = True
        self.watch_commands(False)
        self.announce(self.get_name())
        out = self.last_output
        if out is not None and (previous is None or previous.step < out.step):
            self.publish_command(out)  # the previous controller left this step unanswered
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
        self.store(cmd.step, "front", cmd.angle)

    def on_rear_angle(self, corner: str, data: bytes) -> None:
        report = self.corner_io[corner].decode(data, self.dt_ns)
        self.store(report.step, corner, report.steer_angle)

    def on_rear_command(self, data: bytes) -> None:
        cmd = self.rear_io.decode(data, self.dt_ns)
        if self.last_command_seen is None or cmd.step >= self.last_command_seen.step:
            self.last_command_seen = cmd

    def try_step(self) -> None:
        if self.next_step is None:
            # A controller that joins a running graph first receives the topics' history
            # (transient-local): let it arrive, then start at the newest step instead of
            # replaying seconds of the past. At the start of a run only step 0 exists.
            if self.first_input is None:
                self.first_input = time.monotonic()
            if time.monotonic() - self.first_input < JOIN_SETTLE_TIME:
                return
            complete = [s for s, v in self.inputs.items() if len(v) == 4]
            if not complete:
                self.report_waiting()
                return
            self.next_step = max(complete)
            self.inputs = {s: v for s, v in self.inputs.items() if s >= self.next_step}
            self.get_logger().info(f"joined the lockstep at step {self.next_step}")
        while True:
            complete = [s for s, v in self.inputs.items() if len(v) == 4]
            if not complete:
                return
            # Each topic arrives in order (reliable), so once a later step is complete, the
            # inputs still missing for the steps before it will never come (lost, or sent
            # while nobody answered): go on from it rather than wait for them forever.
            step = min(complete)
            if step > self.next_step:
                self.get_logger().warning(
                    f"inputs of steps {self.next_step}..{step - 1} incomplete; resuming")
            values = self.inputs.pop(step)
            for old in [s for s in self.inputs if s < step]:
                del self.inputs[old]
            self.answer(step, values)
            self.next_step = step + 1

    def report_waiting(self) -> None:
        """Inputs arrive but never a whole step (a topic not matched?): say which, every 2 s."""
        now = time.monotonic()
        if self.first_input is None or now - max(self.first_input, self.last_report) < 2.0:
            return
        self.last_report = now
        newest = {key: max((s for s, v in self.inputs.items() if key in v), default=None)
                  for key in ("r", "front", "rl", "rr")}
        self.get_logger().warning(f"no step with all four inputs yet; newest step per input: "
                                  f"{newest}")

    def answer(self, step: int, v: dict[str, float]) -> None:
        assert self.core is not None
        if not all(math.isfinite(x) for x in v.values()):
            self.get_logger().error(f"non-finite input at step {step}: {v}; holding")
            return
        out = (ControllerOutput(step, 0.0, 0.0, 0.0, None) if self.noop else
               self.core.step(ControllerInput(step, v["r"], v["front"], 0.5 * (v["rl"] + v["rr"]))))
        self.last_output = out
        if self.active:
            self.publish_command(out)
        beta = 0.0 if out.beta_estimate is None else out.beta_estimate
        self.signal_pub.publish(self.signal_io.encode(step * self.dt_ns, out.yaw_rate_desired,
                                                      out.yaw_rate_error, beta))

    def publish_command(self, out: ControllerOutput) -> None:
        self.command_pub.publish(
            self.rear_io.encode(SteerCommand(out.step, out.rear_command), self.dt_ns))


def main(args: list[str] | None = None) -> None:
    raise SystemExit(ros_io.run_node(_create, args))


def _create() -> YawControllerNode:
    node = YawControllerNode()
    if node.initial_state in ("inactive", "active"):
        if node.trigger_configure() != TransitionCallbackReturn.SUCCESS:
            raise ValueError(f"{node.get_name()}: configuration failed (see log)")
        if node.initial_state == "active":
            node.trigger_activate()
    return node
