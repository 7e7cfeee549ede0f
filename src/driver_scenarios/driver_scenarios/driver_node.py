"""Driver node: plays a manoeuvre from the library as the front-steer command.

Each /clock tick of the lockstep (step k) is answered with δf(t_k) on the front-steer topic,
stamped t_k; the front corner modules apply it from step k+1 on.
"""

from __future__ import annotations

from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from acm_vehicle_model.exchange import SteerCommand
from acm_vehicle_model.protocol import codecs, contract
from acm_vehicle_model.shell import guard, runtime

from . import manoeuvres


class DriverNode(Node):
    def __init__(self) -> None:
        super().__init__("driver")
        params = runtime.declare_vehicle_params(self)
        scenario = str(self.declare_parameter("scenario", "lane_change").value)
        self.manoeuvre = manoeuvres.get(scenario)
        # noop: middleware ceiling (acm-sim bench), the same messages with constants.
        self.noop = bool(self.declare_parameter("noop", False).value)
        self.dt_ns = params.simulation.dt_ns
        self.last_step = -1
        self.finished = False
        self.exit_code = 0
        self.idle = runtime.IdleWatch(self, f"{contract.CLOCK.name} from the chassis")
        self.pub = self.create_publisher(
            JointState, contract.FRONT_STEER_CMD.name, runtime.qos(contract.LOCKSTEP_QOS))
        self.clock_io = codecs.ClockIO()
        self.command_io = codecs.CommandIO(contract.FRONT_STEER_JOINT)
        clock_sub = self.create_subscription(Clock, contract.CLOCK.name, self.on_clock,
                                             runtime.qos(contract.CLOCK_QOS), raw=True)
        self.guard = guard.RunGuard(self)
        self.ready = guard.ReadyAnnouncer(self, [clock_sub], on_ready=self.idle.touch)

    def on_clock(self, data: bytes) -> None:
        self.idle.touch()
        step = round(self.clock_io.decode_ns(data) / self.dt_ns)
        if step <= self.last_step or self.guard.refused is not None:
            return
        self.last_step = step
        angle = 0.0 if self.noop else self.manoeuvre.front_steer(step * self.dt_ns * 1e-9)
        self.pub.publish(self.command_io.encode(SteerCommand(step, angle), self.dt_ns))


def main(args: list[str] | None = None) -> None:
    raise SystemExit(runtime.run_node(DriverNode, args))
