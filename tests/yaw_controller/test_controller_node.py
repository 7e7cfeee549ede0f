"""The yaw-controller node's lockstep bookkeeping, driven in-process: which exchange steps it
answers when inputs arrive late, twice, or never (the maths is in tests/yaw_controller/)."""

from __future__ import annotations

import contextlib
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
import rclpy

from acm_vehicle_model.params import load
from yaw_controller.controller_node import JOIN_SETTLE_TIME, YawControllerNode
from yaw_controller.design import design

pytestmark = pytest.mark.graph  # starts ROS nodes (tests/README.md)

INPUTS = ("r", "front", "rl", "rr")


@contextlib.contextmanager
def node_with(tmp_path: Path, *params: str) -> Iterator[YawControllerNode]:
    """A configured controller node (``-p`` ``params``) in this process (see ros_context)."""
    design_file = tmp_path / "design.json"
    design(load(None)).save(design_file)
    args = ["--ros-args", "-p", f"design_file:={design_file}"]
    rclpy.init(args=[*args, *(part for p in params for part in ("-p", p))])
    node = YawControllerNode()
    try:
        node.trigger_configure()
        yield node
    finally:
        node.destroy_node()
        rclpy.shutdown()


@pytest.fixture
def controller(tmp_path: Path, ros_context: None) -> Iterator[YawControllerNode]:
    with node_with(tmp_path, "controller:=p", "join:=true") as node:
        node.trigger_activate()
        node.ready.ready = True  # as if its subscriptions had matched (no graph here)
        yield node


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


@pytest.fixture
def standby(tmp_path: Path, ros_context: None) -> Iterator[YawControllerNode]:
    """An inactive LQG with a scheduled takeover at step 5 from another controller."""
    with node_with(tmp_path, "controller:=lqg",
                   "schedule:=['5:active:from']") as node:
        yield node


def test_a_scheduled_takeover_waits_for_the_command_it_takes_over(
        standby: YawControllerNode, monkeypatch: pytest.MonkeyPatch) -> None:
    sent: list[tuple[int, float]] = []
    monkeypatch.setattr(standby, "publish_command",
                        lambda out: sent.append((out.step, out.rear_command)))
    for step in range(5):
        feed(standby, step)
    assert standby.next_step == 5 and not standby.active and not sent
    feed(standby, 5)
    assert standby.next_step == 5  # step 5 needs the command of step 4 it takes over from
    standby.store(5, "previous", 0.01)
    assert standby.active and standby.next_step == 6
    assert sent == [(5, pytest.approx(0.01, abs=1e-6))]  # starts from the command in force
