"""Chassis node: the clock master of the lockstep exchange.

Publishes /clock, odometry and the gyro (sensor_msgs/Imu) for step k — on the multibody plant
(``plant:=multibody``) also the four wheels' contact states (/vehicle/wheels), the corners'
input there — waits for all four corner modules' answers of step k (bounded wall time, then an
error naming the corner), integrates to step k+1 and repeats. At the end it writes the
recorded time series and the digest to ``result_file`` and exits. A plant that diverges
(``plant.DivergenceError``) stops the run: one error line naming the step and the quantity,
exit code 3, and the state that diverged is never published.

Before its publishers go away the node waits (at most ``runtime.ACK_TIMEOUT_S``) until every
reliable reader has acknowledged everything it published: the chassis is the first node of a
run to exit, and a reader that is behind (the bag recorder on a loaded machine) loses for
good whatever it had not yet received from a writer that no longer exists. The corners and
the driver do the same when they are stopped after it.
"""

from __future__ import annotations

import math
import sys
import time

from nav_msgs.msg import Odometry
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.publisher import Publisher
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import Imu, MultiDOFJointState
from std_msgs.msg import String

from acm_ros import codecs, guard, runtime
from acm_vehicle_model.corners import CORNERS
from acm_vehicle_model.exchange import CornerReport
from acm_vehicle_model.plant import DIVERGED, PLANTS, DivergenceError
from acm_vehicle_model.protocol import contract
from acm_vehicle_model.results import RunResult
from driver_scenarios import manoeuvres
from driver_scenarios.longitudinal import road, start_speed

from .core import ChassisSim, warm_up

PACE_SLACK_S = 0.05  # --rtf: how far behind its schedule the graph may run to catch up
# At exit: how long to wait for every reliable reader to acknowledge what was published (a
# reader that is gone for good, e.g. a SIGKILLed controller still matched, costs this once).


class ChassisNode(Node):
    def __init__(self) -> None:
        super().__init__("chassis")
        params = runtime.declare_vehicle_params(self)
        duration = runtime.float_parameter(self, "duration", 10.0)
        if not math.isfinite(duration) or duration <= 0.0:
            raise ValueError(f"duration: must be > 0 s, got {duration!r}")
        self.result_file = str(self.declare_parameter("result_file", "").value)
        self.scenario = str(self.declare_parameter("scenario", "").value)
        self.step_timeout = runtime.positive_parameter(self, "step_timeout", 10.0)
        self.startup_timeout = runtime.positive_parameter(self, "startup_timeout", 60.0)
        self.expected_nodes = [
            n for n in self.declare_parameter("expected_nodes", [""]).value if n]
        # Nodes that answer a step: step 0 waits until each has announced that it can.
        self.ready_nodes = [n for n in self.declare_parameter("ready_nodes", [""]).value if n]
        # > 0: never run faster than this multiple of real time (0 = as fast as possible).
        self.rtf = runtime.float_parameter(self, "real_time_factor", 0.0)
        if not math.isfinite(self.rtf) or self.rtf < 0.0:
            raise ValueError(f"real_time_factor: must be >= 0, got {self.rtf!r}")
        noise = runtime.float_parameter(self, "gyro_noise_std", 0.0)
        seed = int(self.declare_parameter("noise_seed", 0).value)
        self.plant = str(self.declare_parameter("plant", "simple").value)
        if self.plant not in PLANTS:
            raise ValueError(f"plant: {self.plant!r} is not one of {', '.join(PLANTS)}")
        self.params = params
        self.steps = round(duration / params.simulation.dt)
        # The plant drives through the scenario's wind, if it has one (side_wind); with the
        # full corner (``longitudinal``) its speed is free, on the scenario's road.
        manoeuvre = manoeuvres.get(self.scenario) if self.scenario else None
        wind = manoeuvres.crosswind(manoeuvre) if manoeuvre is not None else None
        self.longitudinal = bool(self.declare_parameter("longitudinal", False).value)
        self.sim = ChassisSim(params, steps=self.steps, gyro_noise_std=noise, noise_seed=seed,
                              plant=self.plant, wind=wind,
                              road=road(manoeuvre) if self.longitudinal else None,
                              start_speed=start_speed(manoeuvre) if self.longitudinal else None)
        # noop: middleware ceiling (acm-sim bench), the same messages with constants (the state
        # stays the initial one, nothing is integrated or recorded).
        self.noop = bool(self.declare_parameter("noop", False).value)
        self.noop_state = self.sim.wire_state()
        self.noop_wheels = self.sim.plant.wheel_states()  # None: a plant without (simple)
        self.noop_step = 0
        self.dt_ns = params.simulation.dt_ns

        lockstep = runtime.qos(contract.LOCKSTEP_QOS)
        self.clock_pub = self.create_publisher(ClockMsg, contract.CLOCK.name,
                                               runtime.qos(contract.CLOCK_QOS))
        self.odom_pub = self.create_publisher(Odometry, contract.ODOM.name, lockstep)
        self.imu_pub = self.create_publisher(Imu, contract.IMU.name, lockstep)
        # A plant with wheel states (multibody): the corners' input, after the odometry (which
        # they then do not read).
        self.wheels_pub = (self.create_publisher(MultiDOFJointState, contract.WHEELS.name,
                                                 lockstep)
                           if self.noop_wheels is not None else None)
        # Whose subscribers must all be there before step 0: the corners' input topic.
        self.corner_input = (contract.ODOM.name, self.odom_pub) if self.wheels_pub is None \
            else (contract.WHEELS.name, self.wheels_pub)
        # Per step: the corner reports received so far, by corner index.
        self.reports: dict[int, dict[int, CornerReport]] = {}
        # Raw CDR in and out (codecs.RawCodec): the same float64 bits, a fraction of the cost.
        self.report_io = [codecs.CornerStateIO(c.label, longitudinal=self.longitudinal)
                          for c in CORNERS]
        for c in CORNERS:
            self.create_subscription(
                MultiDOFJointState, contract.corner_state(c.label).name,
                lambda data, i=int(c): self.on_report(i, data), lockstep, raw=True)
        self.announced: set[str] = set()
        self.create_subscription(String, contract.READY.name,
                                 lambda msg: self.announced.add(msg.data),
                                 runtime.qos(contract.READY_QOS))
        self.guard = guard.RunGuard(self)
        try:  # kernels loaded now, not at the first step; after the endpoints: see corner_node
            warm_up(params, self.plant)
        except DivergenceError:
            pass  # the throwaway's made-up loads; the run's own plant reports its divergence
        self.odom_io = codecs.OdometryIO()
        self.wheels_io = codecs.WheelsIO()
        self.imu_io = codecs.ImuIO()
        self.clock_io = codecs.ClockIO()
        self.started = False
        self.finished = False
        self.exit_code = 0
        self.t_start = time.monotonic()
        self.t_wait = time.monotonic()
        self.t_run = 0.0
        self.t_pace = 0.0  # wall time of sim time 0 on the --rtf schedule
        self.last_progress = 0.0
        self.last_waiting = time.monotonic()  # "waiting for: ..." at start-up, every 2 s
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(0.05, self.watchdog, clock=steady)
        self.paced_step_due = False
        if self.rtf > 0.0:
            self.create_timer(0.001, self.publish_when_due, clock=steady)

    # --- start-up: wait (bounded) until the graph is there -------------------------------
    def graph_ready(self) -> list[str]:
        missing = []
        names = {n for n, _ in self.get_node_names_and_namespaces()}
        missing += [f"node {n!r}" for n in self.expected_nodes if n not in names]
        missing += [f"{n!r} ready" for n in self.ready_nodes
                    if n in names and n not in self.announced]
        for c in CORNERS:
            topic = contract.corner_state(c.label).name
            if self.count_publishers(topic) < 1:
                missing.append(f"publisher of {topic}")
        topic, corner_input = self.corner_input
        if corner_input.get_subscription_count() < len(CORNERS):
            missing.append(f"{len(CORNERS)} subscribers of {topic}")
        return missing

    def watchdog(self) -> None:
        now = time.monotonic()
        if not self.started:
            missing = self.graph_ready()
            if not self.guard.check():
                return  # a foreign publisher: refused (exit 6) before step 0
            if not missing:
                self.started = True
                self.t_run = self.t_pace = now
                print("started: every node ready, step 0 published", flush=True)
                self.publish_step()
            elif now - self.t_start > self.startup_timeout:
                self.fail(f"graph not ready after {self.startup_timeout:g} s: missing "
                          + ", ".join(missing))
            elif now - self.last_waiting >= 2.0:
                self.last_waiting = now
                print(f"waiting for: {', '.join(missing)}", flush=True)
            return
        if self.finished:
            return
        if now - self.t_wait > self.step_timeout:
            k = self.current_step
            reports = self.reports.get(k, {})
            silent = [f"corner_{c.label}" for c in CORNERS if int(c) not in reports]
            self.fail(f"corner module(s) {', '.join(silent)} did not answer step {k} "
                      f"(t = {k * self.dt_ns * 1e-9:.3f} s) within {self.step_timeout:g} s")
        elif now - self.last_progress >= 1.0:
            self.last_progress = now
            sim_t = self.current_step * self.dt_ns * 1e-9
            print(f"progress sim_t={sim_t:.3f} wall_t={now - self.t_run:.3f} "
                  f"end_t={self.steps * self.dt_ns * 1e-9:.3f}", flush=True)

    def fail(self, message: str) -> None:
        self.get_logger().error(message)
        print(f"error: {message}", file=sys.stderr, flush=True)
        self.exit_code = contract.EXIT_STOPPED
        self.finished = True

    # --- the lockstep ----------------------------------------------------------------------
    def publish_step(self) -> None:
        sim = self.sim
        self.t_wait = time.monotonic()
        if self.noop:
            ns = self.noop_step * self.dt_ns
            self.clock_pub.publish(self.clock_io.encode(ns))
            self.odom_pub.publish(self.odom_io.encode(self.noop_state, ns))
            if self.wheels_pub is not None and self.noop_wheels is not None:
                self.wheels_pub.publish(self.wheels_io.encode(self.noop_wheels, ns))
            self.imu_pub.publish(self.imu_io.encode(ns, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)))
            return
        ns = sim.time_ns
        self.clock_pub.publish(self.clock_io.encode(ns))
        # What the lockstep waits on goes out first: the corners' input, then the gyro (the
        # controllers'); on the multibody plant the odometry is for the recorder only, last.
        if self.wheels_pub is None:
            self.odom_pub.publish(self.odom_io.encode(sim.wire_state(), ns))
        else:
            wheels = sim.plant.wheel_states()
            assert wheels is not None  # the multibody plant's
            self.wheels_pub.publish(self.wheels_io.encode(wheels, ns))
        imu = sim.imu()
        self.imu_pub.publish(self.imu_io.encode(ns, imu.angular_velocity, imu.linear_acceleration))
        if self.wheels_pub is not None:
            self.odom_pub.publish(self.odom_io.encode(sim.wire_state(), ns))

    def on_report(self, index: int, data: bytes) -> None:
        report = self.report_io[index].decode(data, self.dt_ns)
        self.reports.setdefault(report.step, {})[index] = report
        self.try_advance()

    def try_advance(self) -> None:
        k = self.current_step
        received = self.reports.get(k, {})
        if self.finished or len(received) < len(CORNERS):
            return
        reports = [received[i] for i in range(len(CORNERS))]
        del self.reports[k]
        for old in [s for s in self.reports if s < k]:
            del self.reports[old]
        if self.noop:
            self.noop_step += 1
            if k >= self.steps:
                self.finish()
            else:
                self.publish_step()
            return
        self.sim.record(reports)
        if k >= self.steps:
            self.finish()
            return
        try:
            self.sim.advance(reports)
        except DivergenceError as exc:  # nothing of the diverged state is published
            self.fail(f"{DIVERGED}: {exc}")
            return
        if self.rtf > 0.0:
            self.paced_step_due = True
            self.publish_when_due()
        else:
            self.publish_step()

    @property
    def current_step(self) -> int:
        return self.noop_step if self.noop else self.sim.step

    def publish_when_due(self) -> None:
        if not self.paced_step_due:
            return
        now = time.monotonic()
        due = self.t_pace + self.sim.time_ns * 1e-9 / self.rtf
        if now >= due:
            # At most rtf x real time, also after a stall (a node waiting out a wall-clock
            # timeout): the schedule slips instead of catching up faster than rtf.
            self.t_pace += max(0.0, now - due - PACE_SLACK_S)
            self.paced_step_due = False
            self.publish_step()

    def finish(self) -> None:
        wall = time.monotonic() - self.t_run
        if not self.guard.check(force=True):
            return  # a foreign publisher appeared since the last check: no result (exit 6)
        if self.result_file:
            try:
                self.save_result(wall)
            except OSError as exc:  # a full disk: one line naming the file, exit 2
                self.get_logger().error(f"cannot write {self.result_file}: {exc.strerror}")
                print(f"error: cannot write {self.result_file}: {exc.strerror}", flush=True)
                self.exit_code = 2
                self.finished = True
                return
        print(f"done steps={self.steps} wall_t={wall:.3f} digest={self.sim.digest}", flush=True)
        self.finished = True

    # --- exit: the readers get everything before the writers go ----------------------------
    def step_publishers(self) -> list[tuple[str, Publisher]]:
        pubs = [(contract.CLOCK.name, self.clock_pub), (contract.ODOM.name, self.odom_pub),
                (contract.IMU.name, self.imu_pub)]
        if self.wheels_pub is not None:
            pubs.append((contract.WHEELS.name, self.wheels_pub))
        return pubs

    def destroy_node(self) -> None:
        t0 = time.monotonic()
        unacked = runtime.wait_for_acks(self.step_publishers()) if self.started else []
        runtime.warn_unacked(self, unacked, time.monotonic() - t0)
        super().destroy_node()

    def save_result(self, wall: float) -> None:
        RunResult(
            series=self.sim.series(), digest=self.sim.digest, wall_time_s=wall,
            scenario=self.scenario, mode="graph", params=self.params,
            mu=self.params.environment.friction_coefficient,
            speed=self.params.simulation.speed,
            rate_hz=self.params.simulation.exchange_rate, plant=self.plant,
        ).save(self.result_file)


def main(args: list[str] | None = None) -> None:
    raise SystemExit(runtime.run_node(ChassisNode, args))
