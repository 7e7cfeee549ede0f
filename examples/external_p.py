"""A controller process that follows the topic contract (docs/user_controllers.md), written
against rclpy and the standard messages alone — none of this project's modules — as a
stand-in for one in another language. It runs the P law, δr = P·(Ψ̇ − Ψ̇des), and gives
the bits of `--controller p`:

    acm-sim run lane_change --mu 0.07 --external-controller ext_p
    # acm-sim prints: graph on ROS_DOMAIN_ID=N (enclave /acm_sim/run_ID), then, within 60 s:
    ROS_DOMAIN_ID=N FASTDDS_BUILTIN_TRANSPORTS=SHM python examples/external_p.py \\
        --ros-args --enclave /acm_sim/run_ID -r __node:=ext_p

It ends by itself 10 s after the last input (or on Ctrl-C).
"""

from __future__ import annotations

import math
import sys
import time

import rclpy
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import Imu, JointState, MultiDOFJointState
from std_msgs.msg import String

DT_NS = 5_000_000  # exchange period (200 Hz)
P_GAIN = 1.3  # s
KR, TAU_R = 7.9963, 0.1  # Ψ̇des = Kr/(1 + τr s)·δf at 90 km/h
MAX_ANGLE = 0.0873  # rad, the rear actuator's limit
LOCKSTEP = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)
READY = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100,
                   reliability=ReliabilityPolicy.RELIABLE,
                   durability=DurabilityPolicy.TRANSIENT_LOCAL)


def step_of(stamp: object) -> int:
    return round((stamp.sec * 1_000_000_000 + stamp.nanosec) / DT_NS)  # type: ignore[attr-defined]


class ExternalP(Node):
    def __init__(self) -> None:
        super().__init__("ext_p")
        self.inputs: dict[int, dict[str, float]] = {}
        self.next_step = 0
        self.desired = 0.0  # Ψ̇des of the step to answer
        self.a = math.exp(-DT_NS * 1e-9 / TAU_R)
        self.last_input = time.monotonic()
        self.pub = self.create_publisher(JointState, "/yaw_controller/rear_steer_cmd", LOCKSTEP)
        self.ready_pub = self.create_publisher(String, "/acm_sim/ready", READY)
        self.subs = [
            self.create_subscription(Imu, "/vehicle/imu",
                                     lambda m: self.store(m, "r", m.angular_velocity.z),
                                     LOCKSTEP),
            self.create_subscription(JointState, "/driver/front_steer_cmd",
                                     lambda m: self.store(m, "front", m.position[0]), LOCKSTEP),
        ]
        for corner in ("rl", "rr"):
            self.subs.append(self.create_subscription(
                MultiDOFJointState, f"/corner/{corner}/state",
                lambda m, c=corner: self.store(m, c, 2.0 * math.atan2(
                    m.transforms[0].rotation.z, m.transforms[0].rotation.w)), LOCKSTEP))
        self.announced = False
        self.create_timer(0.01, self.announce)

    def announce(self) -> None:
        """Ready once every input has a matched publisher: step 0 waits for this."""
        if not self.announced and all(s.get_publisher_count() > 0 for s in self.subs):
            self.ready_pub.publish(String(data=self.get_name()))
            self.announced = True

    def store(self, msg: object, key: str, value: float) -> None:
        self.last_input = time.monotonic()
        step = step_of(msg.header.stamp)  # type: ignore[attr-defined]
        if step >= self.next_step:
            self.inputs.setdefault(step, {})[key] = value
        while True:
            complete = [s for s, v in self.inputs.items() if len(v) == 4]
            if not complete:
                return
            self.answer(min(complete))  # a later complete step: the earlier input was lost

    def answer(self, step: int) -> None:
        v = self.inputs.pop(step)
        for old in [s for s in self.inputs if s < step]:
            del self.inputs[old]
        error = v["r"] - self.desired
        # The built-in law's arithmetic, in its order (+ 0.0: its handover offset, none here).
        command = max(-MAX_ANGLE, min(MAX_ANGLE, P_GAIN * error + 0.0))
        self.desired = self.a * self.desired + (1.0 - self.a) * KR * v["front"]
        msg = JointState()
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(step * DT_NS, 1_000_000_000)
        msg.name = ["rear_steer"]
        msg.position = [command]
        self.pub.publish(msg)
        self.next_step = step + 1


def main() -> int:
    rclpy.init(args=sys.argv)
    node = ExternalP()
    try:
        while rclpy.ok() and (not node.announced or time.monotonic() - node.last_input < 10.0):
            rclpy.spin_once(node, timeout_sec=0.1)
    except KeyboardInterrupt:
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
