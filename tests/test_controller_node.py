"""The yaw-controller node's lockstep bookkeeping, driven in-process: which exchange steps it
answers when inputs arrive late, twice, or never (the maths is in test_control_design)."""

from __future__ import annotations

import time
from collections.abc import Iterator
from pathlib import Path

import pytest
import rclpy

from acm_vehicle_model.params import load
from acm_vehicle_sim.launcher import domain_id, ros_environment
from yaw_controller.controller_node import JOIN_SETTLE_TIME, YawControllerNode
from yaw_controller.design import design

INPUTS = ("r", "front", "rl", "rr")


@pytest.fixture
def controller(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Iterator[YawControllerNode]:
    design_file = tmp_path / "design.json"
    design(load(None)).save(design_file)
    with domain_id() as domain:
        for key, value in ros_environment(domain).items():
            if key.startswith(("FASTDDS_", "ROS_")):
                monkeypatch.setenv(key, value)
        rclpy.init(args=["--ros-args", "-p", "controller:=p", "-p",
                         f"design_file:={design_file}"])
        node = YawControllerNode()
        try:
            node.trigger_configure()
            node.trigger_activate()
            yield node
        finally:
            node.destroy_node()
            rclpy.shutdown()


def feed(node: YawControllerNode, step: int, keys: tuple[str, ...] = INPUTS) -> None:
    for key in keys:
        node.store(step, key, 0.0)


def test_an_input_lost_for_good_is_passed_over_not_waited_for(
        controller: YawControllerNode, monkeypatch: pytest.MonkeyPatch) -> None:
    answered: list[int] = []
    monkeypatch.setattr(controller, "answer", lambda step, _values: answered.append(step))
    for step in (8, 9, 10):  # history of a running graph (transient-local)
        feed(controller, step)
    assert answered == []  # still settling
    time.sleep(JOIN_SETTLE_TIME + 0.05)
    controller.try_step()
    assert answered == [10]  # joins at the newest complete step, not replaying the past
    feed(controller, 11, ("r", "front", "rl"))  # rr of step 11 never comes
    assert answered == [10]  # it may still: wait
    feed(controller, 12)
    # Every topic arrives in order, so with step 12 complete rr of 11 is lost for good.
    assert answered == [10, 12]
    feed(controller, 11, ("rr",))  # a late copy of a passed step changes nothing
    feed(controller, 13, ("rr", "rl", "front", "r"))
    assert answered == [10, 12, 13]
    assert not controller.inputs
