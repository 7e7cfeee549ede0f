"""Corner-module node: one process per wheel (``-p corner:=fl|fr|rl|rr``).

Subscribes to the chassis odometry and to its axle's steering command; publishes its steering
joint state (sensor_msgs/JointState) and tire forces (geometry_msgs/WrenchStamped in its wheel
frame). The state of step k is answered once the command of step k-1 has arrived (front: from
the driver, always; rear: from the yaw controller when ``wait_for_rear_command`` is set), or
after ``command_timeout`` wall seconds: then the front holds its last command and the rear
goes to neutral, and the miss is counted and logged. After such a miss the module stops
waiting (the car drives on) until a command arrives again.
"""

from __future__ import annotations

import time

from nav_msgs.msg import Odometry
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from sensor_msgs.msg import JointState

from acm_vehicle_model import contract, ros_io
from acm_vehicle_model.corners import Corner
from acm_vehicle_model.wire import ChassisState, SteerCommand

from .corner_module import CornerModule


class CornerNode(Node):
    def __init__(self) -> None:
        super().__init__("corner_module")
        label = str(self.declare_parameter("corner", "").value)
        self.corner = Corner.parse(label)
        params = ros_io.declare_vehicle_params(self)
        self.command_timeout = float(self.declare_parameter("command_timeout", 1.0).value)
        wait_rear = bool(self.declare_parameter("wait_for_rear_command", False).value)
        self.waits_for_command = self.corner.is_front or wait_rear
        self.dt_ns = params.simulation.dt_ns
        self.module = CornerModule(params, self.corner)
        self.missed_commands = 0
        self.command_lost = False

        c = self.corner.label
        lockstep = ros_io.qos(contract.LOCKSTEP_QOS)
        self.joint_pub = self.create_publisher(
            JointState, contract.corner_steer_state(c).name, lockstep)
        self.wrench_pub = self.create_publisher(
            ros_io.WrenchStamped, contract.corner_tire_wrench(c).name, lockstep)
        cmd_topic = contract.FRONT_STEER_CMD if self.corner.is_front else contract.REAR_STEER_CMD
        self.command_source = cmd_topic.publisher
        # Raw CDR in and out (ros_io.RawCodec): the same float64 bits, a fraction of the cost.
        self.odom_io = ros_io.OdometryIO()
        self.command_io = ros_io.CommandIO(
            contract.FRONT_STEER_JOINT if self.corner.is_front else contract.REAR_STEER_JOINT)
        self.report_io = ros_io.CornerReportIO(c)
        self.create_subscription(JointState, cmd_topic.name, self.on_command, lockstep, raw=True)
        self.create_subscription(Odometry, contract.ODOM.name, self.on_odom, lockstep, raw=True)
        self.commands: dict[int, SteerCommand] = {}
        self.pending: ChassisState | None = None
        self.pending_since = 0.0
        self.create_timer(0.05, self.check_timeout, clock=Clock(clock_type=ClockType.STEADY_TIME))

    def on_command(self, data: bytes) -> None:
        command = self.command_io.decode(data, self.dt_ns)
        self.commands[command.step] = command
        if self.command_lost:
            self.command_lost = False
            self.get_logger().info(f"steering commands from the {self.command_source} again "
                                   f"(step {command.step})")
        self.try_answer()

    def on_odom(self, data: bytes) -> None:
        self.pending = self.odom_io.decode(data, self.dt_ns)
        self.pending_since = time.monotonic()
        self.try_answer()

    def try_answer(self, *, timed_out: bool = False) -> None:
        state = self.pending
        if state is None:
            return
        if state.step > 0:
            command = self.commands.pop(state.step - 1, None)
            if command is not None:
                self.module.set_command(command.angle)
            elif self.waits_for_command and not self.command_lost and not timed_out:
                return  # wait for the command of the previous step
            elif self.waits_for_command:
                self.missed_commands += 1
                if not self.corner.is_front:
                    self.module.set_command(0.0)  # rear: neutral without a controller
                if not self.command_lost:
                    self.command_lost = True
                    policy = "holding last command" if self.corner.is_front else "rear to neutral"
                    self.get_logger().error(
                        f"no steering command for step {state.step - 1} from the "
                        f"{self.command_source} within {self.command_timeout:g} s ({policy}; "
                        f"not waiting until commands return)")
            for old in [s for s in self.commands if s < state.step - 1]:
                del self.commands[old]
        self.pending = None
        report = self.module.step(state)
        joint, wrench = self.report_io.encode(report, self.dt_ns)
        self.joint_pub.publish(joint)
        self.wrench_pub.publish(wrench)

    def check_timeout(self) -> None:
        waited = time.monotonic() - self.pending_since
        if self.pending is not None and waited > self.command_timeout:
            self.try_answer(timed_out=True)


def main(args: list[str] | None = None) -> None:
    raise SystemExit(ros_io.run_node(CornerNode, args))
