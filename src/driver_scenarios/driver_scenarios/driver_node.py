"""Driver node: plays a manoeuvre from the library as the front-steer command.

Each /clock tick of the lockstep (step k) is answered with δf(t_k) on the front-steer topic,
stamped t_k; the front corner modules apply it from step k+1 on. A closed-loop manoeuvre
(``closed_loop``: a course and the path-following driver) answers the odometry of step k
instead, from that state (parameters ``course``: a course file, "" for the scenario's
built-in; ``driver_file``): it carries the step as the tick does, and one delivery per step
is what the graph's speed is made of. With the full corner (``longitudinal``) it answers the
odometry too, with the four corners' wheel-torque requests besides δf
(``longitudinal.torque_driver``: the manoeuvre's pedals, else speed holding).
"""

from __future__ import annotations

import dataclasses
import time

from nav_msgs.msg import Odometry
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from acm_ros import codecs, guard, runtime
from acm_vehicle_model.exchange import ChassisState, SteerCommand
from acm_vehicle_model.protocol import contract

from . import manoeuvres
from .closed_loop import ClosedLoop
from .longitudinal import TorqueDriver, front_toe, toe_angles, torque_driver


class DriverNode(Node):
    def __init__(self) -> None:
        super().__init__("driver")
        params = runtime.declare_vehicle_params(self)
        scenario = str(self.declare_parameter("scenario", "lane_change").value)
        self.manoeuvre = manoeuvres.get(scenario)
        course = str(self.declare_parameter("course", "").value)
        driver_file = str(self.declare_parameter("driver_file", "").value)
        self.driver = None
        if isinstance(self.manoeuvre, ClosedLoop):
            self.manoeuvre = dataclasses.replace(self.manoeuvre, course_file=course,
                                                 driver_file=driver_file)
            self.driver = self.manoeuvre.driver(params)
        # noop: middleware ceiling (acm-sim bench), the same messages with constants.
        self.noop = bool(self.declare_parameter("noop", False).value)
        self.dt_ns = params.simulation.dt_ns
        self.last_step = -1
        self.finished = False
        self.exit_code = 0
        self.pub = self.create_publisher(
            JointState, contract.FRONT_STEER_CMD.name, runtime.qos(contract.LOCKSTEP_QOS))
        self.clock_io = codecs.ClockIO()
        self.command_io = codecs.CommandIO(contract.FRONT_STEER_JOINT, wheels=("fl", "fr"))
        self.torques: TorqueDriver | None = None
        if bool(self.declare_parameter("longitudinal", False).value):
            # the full corner: the wheel-torque requests in the same message
            self.torques = torque_driver(self.manoeuvre, params)
            self.driver_io = codecs.DriverCommandIO()
        self.from_state = self.driver is not None or self.torques is not None
        # what it answers: the odometry where it steers or drives from the state, else /clock
        heard = contract.ODOM if self.from_state else contract.CLOCK
        self.idle = runtime.IdleWatch(self, f"{heard.name} from the chassis")
        if self.from_state:
            self.odom_io = codecs.OdometryIO()
            subs = [self.create_subscription(Odometry, contract.ODOM.name, self.on_odom,
                                             runtime.qos(contract.LOCKSTEP_QOS), raw=True)]
        else:
            subs = [self.create_subscription(Clock, contract.CLOCK.name, self.on_clock,
                                             runtime.qos(contract.CLOCK_QOS), raw=True)]
        self.guard = guard.RunGuard(self)
        self.ready = guard.ReadyAnnouncer(self, subs, on_ready=self.idle.touch)

    def on_clock(self, data: bytes) -> None:
        self.idle.touch()
        step = round(self.clock_io.decode_ns(data) / self.dt_ns)
        if step <= self.last_step or self.guard.refused is not None:
            return
        self.last_step = step
        angle = 0.0 if self.noop else self.manoeuvre.front_steer(step * self.dt_ns * 1e-9)
        self.publish_front(SteerCommand(step, angle))

    def on_odom(self, data: bytes) -> None:
        self.idle.touch()
        state = self.odom_io.decode(data, self.dt_ns)
        if state.step <= self.last_step or self.guard.refused is not None:
            return
        self.answer(state)

    def answer(self, state: ChassisState) -> None:
        """Step k from its state."""
        self.last_step = state.step
        if self.noop:
            angle = 0.0
        elif self.driver is not None:
            angle = self.driver.steer(state)
        else:
            angle = self.manoeuvre.front_steer(state.step * self.dt_ns * 1e-9)
        command = SteerCommand(state.step, angle)
        if self.torques is None:
            self.publish_front(command)
            return
        requests = (0.0,) * 4 if self.noop else self.torques(state.step, state)
        left, right = toe_angles(angle, self.toe(state.step))
        self.pub.publish(self.driver_io.encode(command, left, right, requests, self.dt_ns))


    def toe(self, step: int) -> float:
        return 0.0 if self.noop else front_toe(self.manoeuvre, step * self.dt_ns * 1e-9)

    def publish_front(self, command: SteerCommand) -> None:
        """The front axle's command; each wheel's own angle too where the manoeuvre toes
        them in (maximum toe braking)."""
        toe = self.toe(command.step)
        if toe == 0.0:
            self.pub.publish(self.command_io.encode(command, self.dt_ns))
        else:
            left, right = toe_angles(command.angle, toe)
            self.pub.publish(self.command_io.encode_wheels(command, left, right, self.dt_ns))

    def destroy_node(self) -> None:
        """Stopped after the chassis: its commands reach every reader (the recorder) first."""
        pubs = [(contract.FRONT_STEER_CMD.name, self.pub)]
        t0 = time.monotonic()
        runtime.warn_unacked(self, runtime.wait_for_acks(pubs), time.monotonic() - t0)
        super().destroy_node()


def main(args: list[str] | None = None) -> None:
    raise SystemExit(runtime.run_node(DriverNode, args))
