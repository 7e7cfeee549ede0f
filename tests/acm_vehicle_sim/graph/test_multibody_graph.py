"""The multibody plant through the node graph: the chassis publishes /vehicle/wheels, each
corner answers its own entry (``CornerModule.step_wheel``); real processes over DDS give the
in-process run's digest (``inprocess.simulate_cores``), and a plant that diverges stops the
run with one line."""

from __future__ import annotations

import dataclasses
import json
import re
from pathlib import Path

import numpy as np
import pytest
import yaml

from acm_vehicle_model.params import DEFAULT_VEHICLE_FILE
from acm_vehicle_model.plant import DivergenceError
from acm_vehicle_model.protocol import contract
from acm_vehicle_sim.engine.inprocess import simulate
from acm_vehicle_sim.graph.run import run_graph
from tests.helpers import acm_sim, assert_bag_sane, bag_tools, run_options

pytestmark = pytest.mark.graph  # starts ROS nodes (tests/README.md)

MULTIBODY = ("--plant", "multibody")


def test_a_recorded_multibody_graph_run_gives_the_in_process_digest(tmp_path: Path) -> None:
    """Ice lane change with LQG on the multibody plant (the digest covers the 12 body and the
    8 suspension joint states): graph with its bag and in-process, bit for bit (without a
    bag: the 4WS and closed-loop multibody graph tests)."""
    options = run_options("lane_change", "--mu", "0.07", "--controller", "lqg", *MULTIBODY,
                          "--duration", "4", out=tmp_path)
    first = run_graph(options)
    inproc = simulate(options.config)
    assert first.plant == inproc.plant == "multibody"
    assert first.digest == inproc.digest
    assert np.array_equal(first.series, inproc.series)
    assert first.fallbacks == []
    assert simulate(dataclasses.replace(options.config, plant="simple")).digest != first.digest
    # Recorded: one wheels message per step, every one through the raw codecs.
    assert first.bag is not None
    info = json.loads(bag_tools("info", str(first.bag), "--json").stdout)
    counts = {t["name"]: t["count"] for t in info["topics"]}
    assert counts[contract.WHEELS.name] == counts[contract.ODOM.name] == 801
    run_dir = first.bag.parent
    logs = sorted(run_dir.glob("corner_*.log"))
    assert len(logs) == 4
    for log in [*logs, run_dir / "chassis.log"]:
        assert "codec fallbacks: 0" in log.read_text(), log.name


def test_a_hot_swap_on_the_multibody_plant_has_the_in_process_digest(tmp_path: Path) -> None:
    argv = ["lane_change", "--mu", "0.07", "--controller", "p", "--swap-at", "2.5:lqg",
            *MULTIBODY, "--duration", "3.5"]
    expected = simulate(run_options(*argv, out=tmp_path).config).digest
    proc = acm_sim("run", *argv, "--no-bag", "--json", "--out", str(tmp_path))
    assert proc.returncode == 0, proc.stderr
    s = json.loads(proc.stdout)
    assert s["plant"] == "multibody" and s["digest"] == expected
    assert s["events"][0]["step"] == 500 and s["events"][0]["controller"] == "lqg"
    assert s["wall_clock_fallbacks"] == {"count": 0, "first": []}


def wobbly_vehicle(path: Path) -> Path:
    """The packaged car on the softest springs the file allows, undamped, without anti-roll
    bars: valid, but on μ = 2 the lane change drives a suspension beyond its travel."""
    doc = yaml.safe_load(DEFAULT_VEHICLE_FILE.read_text())
    for axle in ("suspension_front", "suspension_rear"):
        doc[axle]["stiffness"]["value"] = 1001.0
        doc[axle]["damping"]["value"] = 0.0
    for key in ("anti_roll_stiffness_front", "anti_roll_stiffness_rear"):
        doc["multibody"][key]["value"] = 0.0
    path.write_text(yaml.safe_dump(doc))
    return path


def test_a_diverging_plant_stops_the_run_with_one_line_and_a_readable_bag(
        tmp_path: Path) -> None:
    vehicle = wobbly_vehicle(tmp_path / "wobbly.yaml")
    argv = ["lane_change", "--mu", "2.0", *MULTIBODY, "--vehicle", str(vehicle),
            "--duration", "3"]
    with pytest.raises(DivergenceError) as info:  # in-process: the same step, the same words
        simulate(run_options(*argv, out=tmp_path).config)
    why = str(info.value)
    found = re.match(r"step (\d+): suspension travel of (fl|fr|rl|rr) ", why)
    assert found is not None, why
    step = int(found.group(1))
    bag = tmp_path / "bag"
    proc = acm_sim("run", *argv, "--bag", str(bag), "--out", str(tmp_path))
    assert proc.returncode == contract.EXIT_STOPPED, proc.stderr
    assert "Traceback" not in proc.stderr + proc.stdout
    errors = [line for line in proc.stderr.splitlines() if "error" in line]
    assert errors == [f"acm-sim: error: chassis stopped the run: the plant diverged: {why}"]
    # The bag closed (the recorder drained what there was) and reads with the bag tools; the
    # state that diverged was never published, nothing non-finite was.
    assert (bag / "metadata.yaml").is_file()
    info_proc = bag_tools("info", str(bag), "--json")
    assert info_proc.returncode == 0, info_proc.stderr
    counts = {t["name"]: t["count"] for t in json.loads(info_proc.stdout)["topics"]}
    assert counts[contract.WHEELS.name] == counts[contract.ODOM.name] == step
    assert_bag_sane(bag)
