"""Single nodes, each a process or a participant of its own: the executables resolve like
`ros2 run` and refuse bad parameters in one line, ROS users' integers are numbers, a
hand-started corner says what it waits for and exits when idle, nominal diagnostics."""

from __future__ import annotations

import os
import signal
import subprocess
import time
from pathlib import Path

import pytest
import rclpy

from acm_vehicle_model.params import ParameterError
from acm_vehicle_model.protocol import contract
from acm_vehicle_sim.graph.dds import domain_id, ros_environment, shm_cleaned
from acm_vehicle_sim.graph.launcher import resolve_executable

pytestmark = pytest.mark.graph  # starts ROS nodes (tests/README.md)

EXECUTABLES = [
    ("acm_corner_modules", "corner_module", ["-p", "corner:=xx"], "corner: 'xx' is not one of"),
    ("acm_corner_modules", "corner_module", ["-p", "corner:=fl", "-p", "command_timeout:=-1.0"],
     "command_timeout: must be a finite number > 0"),
    ("acm_corner_modules", "corner_module", ["-p", "corner:=rl", "-p", "fault:=melted"],
     "fault: unknown kind 'melted'"),
    ("driver_scenarios", "driver", ["-p", "scenario:=nope"], "scenario: unknown 'nope'"),
    ("acm_vehicle_sim", "chassis", ["-p", "duration:=-1.0"], "duration: must be > 0 s"),
    ("acm_vehicle_sim", "chassis", ["-p", "mu:=-0.5"], "mu: must be > 0 (or 0 = from the"),
    ("acm_vehicle_sim", "chassis", ["-p", "vehicle_file:=/nonexistent.yaml"],
     "cannot read vehicle parameter file"),
    ("yaw_controller", "yaw_controller", ["-p", "initial_state:=running"],
     "initial_state: 'running' is not one of"),
    ("bag_tools", "recorder", ["-p", "bag_path:=/tmp/acm-never-created", "-p", "storage:=zip"],
     "storage: 'zip' is not one of mcap, sqlite3"),
]


@pytest.mark.parametrize(("package", "exe", "ros_args", "message"), EXECUTABLES)
def test_executables_resolve_like_ros2_run_and_refuse_bad_parameters(
    package: str, exe: str, ros_args: list[str], message: str, tmp_path: Path
) -> None:
    path = resolve_executable(package, exe)
    assert path.parent == Path(os.environ["AMENT_PREFIX_PATH"].split(":")[0]).parent / (
        package) / "lib" / package or path.parts[-3:] == ("lib", package, exe)
    with domain_id() as domain, shm_cleaned():
        proc = subprocess.run([str(path), "--ros-args", *ros_args], env=ros_environment(domain),
                              capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2, proc.stderr
    assert message in proc.stderr
    assert "Traceback" not in proc.stderr


def test_a_node_refuses_an_unknown_scheduling_policy() -> None:
    env = {**os.environ, "FASTDDS_BUILTIN_TRANSPORTS": "SHM", "ROS_DOMAIN_ID": "101",
           "ACM_SIM_SCHED": "fifo"}
    proc = subprocess.run([str(resolve_executable("driver_scenarios", "driver"))], env=env,
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2
    assert "ACM_SIM_SCHED: 'fifo' is not one of batch, normal" in proc.stderr


@pytest.mark.parametrize(("module", "cls", "params"), [
    ("acm_corner_modules.corner_node", "CornerNode",
     ["corner:=rl", "speed:=25", "mu:=1", "command_timeout:=2", "front_hold_time:=1",
      "command_max_age:=0", "idle_timeout:=30"]),
    ("driver_scenarios.driver_node", "DriverNode", ["speed:=25", "exchange_rate:=200"]),
    ("acm_vehicle_sim.chassis.node", "ChassisNode",
     ["duration:=2", "step_timeout:=5", "real_time_factor:=1", "gyro_noise_std:=0"]),
    ("yaw_controller.controller_node", "YawControllerNode",
     ["p_gain:=2", "kr:=8", "tau_r:=1", "handover_time:=0"]),
    ("bag_tools.recorder_node", "RecorderNode",
     ["flush_period:=1", "discovery_period:=1", "drain_idle:=1", "drain_timeout:=3",
      "idle_timeout:=30"]),
])
def test_every_float_parameter_takes_an_integer(module: str, cls: str, params: list[str],
                                                ros_context: None, tmp_path: Path) -> None:
    import importlib

    if cls == "RecorderNode":
        params = [*params, f"bag_path:={tmp_path / 'bag'}"]
    args = ["--ros-args", *(part for p in params for part in ("-p", p))]
    handlers = {sig: signal.getsignal(sig) for sig in (signal.SIGINT, signal.SIGTERM)}
    rclpy.init(args=args)
    try:
        node = getattr(importlib.import_module(module), cls)()
        for p in params:
            name, value = p.split(":=")
            got = node.get_parameter(name).value
            if value.isdigit() and name not in ("corner",):
                assert isinstance(got, int | float) and float(got) == float(value), (name, got)
        node.destroy_node()
    finally:
        rclpy.shutdown()
        for sig, handler in handlers.items():  # the recorder installs its own
            signal.signal(sig, handler)


def test_a_float_parameter_refuses_a_string(ros_context: None) -> None:
    from acm_ros.runtime import float_parameter

    rclpy.init(args=["--ros-args", "-p", "speed:=fast"])
    try:
        node = rclpy.create_node("probe")
        with pytest.raises(ParameterError, match="speed: expected a number"):
            float_parameter(node, "speed", 0.0)
        node.destroy_node()
    finally:
        rclpy.shutdown()


def test_a_hand_started_corner_says_what_it_waits_for_and_exits_when_idle() -> None:
    with domain_id() as domain, shm_cleaned():
        env = ros_environment(domain)
        t0 = time.monotonic()
        proc = subprocess.run(
            [str(resolve_executable("acm_corner_modules", "corner_module")), "--ros-args",
             "-p", "corner:=fl", "-p", "idle_timeout:=6"],
            capture_output=True, text=True, env=env, timeout=60)
    assert proc.returncode == contract.EXIT_IDLE, proc.stdout + proc.stderr
    out = proc.stdout + proc.stderr
    assert "waiting for /vehicle/odom from the chassis" in out
    assert time.monotonic() - t0 < 30


def test_rear_neutral_without_a_controller_is_nominal(ros_context: None) -> None:
    from diagnostic_msgs.msg import DiagnosticStatus

    from acm_corner_modules.corner_module import CornerStatus
    from acm_corner_modules.corner_node import CornerNode

    neutral = CornerStatus("neutral", "none", float("inf"), 0, 0, 0)
    for waits, level in ((False, DiagnosticStatus.OK), (True, DiagnosticStatus.ERROR)):
        rclpy.init(args=["--ros-args", "-p", "corner:=rr", "-p",
                         f"wait_for_rear_command:={str(waits).lower()}"])
        try:
            node = CornerNode()
            (status,) = node.diagnostics(10, neutral).status
            assert status.level == level, (waits, status)
            node.destroy_node()
        finally:
            rclpy.shutdown()


