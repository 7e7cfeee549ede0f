"""Stability control through the node graph: real processes over DDS (shared memory only)
give the in-process run's bits with the controllers that act on the wheel torques — every
corner's state and the driver's requests into the controllers, one torque-change message
per step to the corners — and a killed one leaves the corners to the driver's requests."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from acm_vehicle_model.protocol import contract
from acm_vehicle_sim.engine.inprocess import simulate
from acm_vehicle_sim.graph.run import run_graph
from tests.helpers import run_options

pytestmark = pytest.mark.graph  # starts ROS nodes (tests/README.md)


@pytest.mark.parametrize("argv", [
    ("mu_split_braking", "--speed-kmh", "100", "--duration", "3", "--controller", "p",
     "--swap-at", "1.2:icc", "--standby", "esc"),
    # FMVSS 126 as the standard runs it, at 200° hand-wheel (rate-limited steer), ESC
    ("sine_with_dwell_coasting:amplitude=0.2", "--controller", "esc", "--standby", "icc",
     "--duration", "4.5"),
    ("straight_braking:pedal=0.35", "--speed-kmh", "100", "--duration", "2.5",
     "--controller", "icc", "--swap-at", "1.8:esc", "--fault", "0:rl:dead",
     "--plant", "multibody"),
    ("mu_split_braking", "--speed-kmh", "100", "--duration", "2.5", "--controller",
     "tests.user_toys:EasesTheYawingSide", "--swap-at", "2.2:tv"),  # a user class's torques
    # the bounded reference without a torque law: the controllers read every corner's μ̂
    ("mu_split_braking", "--speed-kmh", "100", "--duration", "3", "--controller", "p",
     "--bounded-reference", "--swap-at", "1.5:4ws"),
])
def test_the_stability_laws_through_the_graph_are_the_in_process_run(
        tmp_path: Path, argv: tuple[str, ...]) -> None:
    options = run_options(*argv, out=tmp_path)
    graph = run_graph(options)
    inproc = simulate(options.config)
    assert graph.digest == inproc.digest
    # none but a user class's scripted failure, at the step the in-process run has it
    assert [(f["step"], f["kind"]) for f in graph.fallbacks] == [
        (f["step"], f["kind"]) for f in inproc.fallbacks]
    assert graph.bag is not None
    from bag_tools.bag_reader import read_messages

    if not options.config.wheel_torques:
        return  # no torque changes in this graph
    dt_ns = options.config.params.simulation.dt_ns
    changes = {(msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec) // dt_ns:
               list(msg.effort) for topic, _, msg in read_messages(graph.bag)
               if topic == contract.WHEEL_TORQUES.name}
    # one message per step from the active controller, whichever law (P's are zeros): the
    # in-process run's changes
    assert sorted(changes) == list(range(options.config.steps + 1))
    assert np.array_equal(np.array([changes[k] for k in sorted(changes)]),
                          inproc.control[:, 7:11])


def test_a_killed_stability_controller_leaves_the_driver_braking(tmp_path: Path) -> None:
    """ICC killed at 1.5 s while braking on the μ-split: the corners stop waiting for its
    torque changes after their timeout, record it, and take the driver's requests alone;
    the run completes degraded (exit 5's fallbacks)."""
    options = run_options("mu_split_braking", "--speed-kmh", "100", "--duration", "3",
                          "--controller", "icc", "--kill-at", "1.5", out=tmp_path)
    graph = run_graph(options)
    kinds = {f["kind"] for f in graph.fallbacks}
    assert "torque_change_timeout" in kinds, graph.fallbacks
    assert len(graph.series) == options.config.steps + 1
