"""The full corner through the node graph: real processes over DDS (shared memory only) give
the in-process run's bits, wheels included; the driver's torque requests are one message per
step, the corner states carry F_x and the spin."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from acm_vehicle_model.corners import CORNERS
from acm_vehicle_model.protocol import contract
from acm_vehicle_sim.engine.inprocess import simulate
from acm_vehicle_sim.graph.run import run_graph
from tests.helpers import acm_sim, assert_bag_sane, run_options

pytestmark = pytest.mark.graph  # starts ROS nodes (tests/README.md)


def test_straight_braking_through_the_graph_is_the_in_process_run_and_its_bag(
        tmp_path: Path) -> None:
    argv = ("straight_braking", "--speed-kmh", "100", "--duration", "6",
            "--fault", "1.5:rr:brake_stuck")
    options = run_options(*argv, out=tmp_path)
    graph = run_graph(options)
    inproc = simulate(options.config)
    assert graph.digest == inproc.digest  # the digest covers the four wheel speeds
    assert np.array_equal(graph.series, inproc.series)
    assert abs(graph.column("vx")[-1]) < 0.05  # stopped (the body still pitches back)
    assert graph.bag is not None and assert_bag_sane(graph.bag) > 8 * options.config.steps
    from bag_tools.bag_reader import read_messages

    torques, spins, energies, health = [], [], {}, []
    for topic, _, msg in read_messages(graph.bag):
        if topic == contract.FRONT_STEER_CMD.name:  # the torques ride in the driver's command
            torques.append(list(msg.effort[3:]))
        elif topic == contract.corner_state("fl").name:
            spins.append((msg.wrench[0].force.x, msg.twist[1].angular.y))
        elif topic == contract.corner_state("rr").name:
            assert msg.joint_names[2] == contract.health_entry("rr")
            health.append(msg.transforms[2].translation.x)
        elif topic == contract.DIAGNOSTICS.name:
            for status in msg.status:
                energies[status.name] = {v.key: v.value for v in status.values}
    assert len(torques) == options.config.steps + 1  # one driver message per step
    fault_step = options.config.params.simulation.step_at(1.5)
    assert set(health[:fault_step]) == {0.0} and set(health[fault_step:]) == {16.0}
    assert min(t[0] for t in torques) < -1000.0  # the brake pedal, front share
    fx, omega = np.array(spins).T
    assert np.array_equal(fx, graph.column("fl_longitudinal_force"))
    assert np.array_equal(omega, graph.column("fl_wheel_speed"))
    # Each corner reports its energies: the brake's heat, and some regeneration before ABS.
    front = energies["acm/corner_fl"]
    assert float(front["brake_energy_J"]) > 10_000.0
    assert float(front["regenerated_energy_J"]) > 0.0
    assert energies["acm/corner_rr"]["health"] == "brake_stuck"
    # The bag gives the free speed's figures of the run, and bag-tools' report draws them.
    from bag_tools.analysis import bag_metrics
    from bag_tools.report import write_report

    figures = bag_metrics(graph.bag)["longitudinal"]
    assert figures == graph.summarize()["longitudinal"] == inproc.summarize()["longitudinal"]
    assert figures["speed_start_kmh"] == pytest.approx(100.0) and figures["mfdd_m_s2"] > 5.0
    report, pngs = write_report([graph.bag], tmp_path / "report")
    assert {"speed.png", "wheels.png"} <= {p.name for p in pngs}
    assert "MFDD (m/s²)" in report.read_text(encoding="utf-8")


def test_every_free_speed_scenario_through_the_graph_matches_in_process(
        tmp_path: Path) -> None:
    for argv in (("mu_split_braking", "--speed-kmh", "100", "--duration", "2.5"),
                 ("lane_change", "--longitudinal", "--duration", "3"),
                 ("braking_in_turn", "--duration", "4"),  # speed held, then the pedal
                 ("acceleration", "--mu", "0.07", "--duration", "3"),  # from rest
                 ("parked_on_grade", "--duration", "1.5"),
                 ("banked_road", "--controller", "lqg", "--duration", "2"),
                 ("straight_braking:pedal=0.0,toe=0.1", "--controller", "p",
                  "--duration", "2"),  # each front wheel addressed: maximum toe
                 ("mu_split_braking:mu_left=0.3,mu_right=0.1", "--controller", "p",
                  "--duration", "20"),  # to standstill: the controller fades out
                 ("iso3888_2_coasting", "--speed-kmh", "60", "--duration", "2"),
                 ("straight_braking", "--plant", "multibody", "--duration", "3"),
                 ("acceleration", "--plant", "multibody", "--mu", "0.07", "--duration", "2")):
        options = run_options(*argv, "--no-bag", out=tmp_path / argv[0])
        graph = run_graph(options)
        assert graph.digest == simulate(options.config).digest, argv
        assert graph.series.shape[1] > 12 + 4 * len(CORNERS)


def test_the_full_corner_refuses_what_it_cannot_run_with_one_line() -> None:
    for argv, message in ((["lane_change", "--no-abs"], "only with the full corner"),
                          (["straight_braking:pedal=2"], "pedal must be in [0, 1]"),
                          (["parked_on_grade:grade=2"], "grade must be in [-1, 1]"),
                          (["banked_road:bank=-0.6"], "bank must be in [-0.5, 0.5] rad"),
                          (["acceleration:start_speed=-1"], "start_speed must be in [0, 100]"),
                          (["acceleration:start=-1"], "start must be >= 0 s"),
                          (["lane_change", "--fault", "1:fr:motor_failed"],
                           "needs the full corner (--longitudinal)"),
                          (["lane_change", "--fault", "1:fr:dead:3"], "dead takes no value"),
                          (["lane_change", "--fault", "1:fr:dead"], "needs the full corner"),
                          (["parked_on_grade:start_speed=-1"], "start_speed must be in")):
        proc = acm_sim("run", *argv, "--no-bag")
        assert proc.returncode == 2 and message in proc.stderr, proc.stderr
        assert len(proc.stderr.splitlines()) == 1 and "Traceback" not in proc.stderr
