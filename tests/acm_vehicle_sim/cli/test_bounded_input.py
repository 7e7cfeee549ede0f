"""Bounded input: every absurd argument of `acm-sim` is one line and exit 2, before anything
starts (the nodes' own refusals are in tests/acm_vehicle_sim/graph/test_nodes.py)."""

from __future__ import annotations

import subprocess
import time
from pathlib import Path

import pytest

from acm_vehicle_model.params import ParameterError, load
from acm_vehicle_sim.graph.options import check_run_length
from tests.helpers import acm_sim


def refused(proc: subprocess.CompletedProcess[str], *needles: str) -> None:
    assert proc.returncode == 2, (proc.returncode, proc.stderr)
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("acm-sim: error: "), proc.stderr
    for needle in needles:
        assert needle in lines[0], lines[0]


@pytest.mark.parametrize(("argv", "needle"), [
    (["--duration", "1e7"], "limited to"),
    (["--duration", "1e308"], "limited to"),
    (["--duration", "1e-9"], "shorter than one exchange step"),
    (["--gyro-noise", "nan"], "--gyro-noise"),
    (["--seed", "-1"], "--seed"),
    (["--fault", "2:rl:offset:1e308"], "exceeds the actuator's range"),
    (["--swap-at", "30:lqg"], "after the end of the run"),
    (["--controller", "esc"], "needs the full corner"),  # held speed: no wheel torques
    (["--controller", "p", "--swap-at", "4:icc"], "needs the full corner"),
    (["--bounded-reference", "--controller", "p"], "friction estimate"),
])
def test_absurd_numbers_are_refused_in_one_line(argv: list[str], needle: str) -> None:
    t0 = time.monotonic()
    refused(acm_sim("simulate", "lane_change", *argv), needle)
    assert time.monotonic() - t0 < 30  # refused up front, not after 24 GB of series


@pytest.mark.parametrize(("argv", "needle"), [
    (["--timeout", "-1"], "--timeout"),
    (["--timeout", "nan"], "--timeout"),
    (["--domain-id", "-1"], "--domain-id"),
    (["--domain-id", "500"], "--domain-id"),
    (["--kill-at", "3"], "no active controller is running"),
    (["--controller", "p", "--start-at", "4:lqg"], "controller p is active then"),
    (["--controller", "p", "--swap-at", "0:lqg"], "lands on step 0"),
    (["--controller", "p", "--swap-at", "3.999:lqg", "--swap-at", "4:p"], "same step 800"),
    (["--controller", "p", "--kill-at", "3", "--swap-at", "4:lqg"], "put swaps first"),
    (["--controller", "p", "--kill-at", "3", "--start-at", "4:tv"], "needs the full corner"),
])
def test_bad_run_options_are_refused_before_the_graph_starts(
        argv: list[str], needle: str, tmp_path: Path) -> None:
    refused(acm_sim("run", "lane_change", *argv, "--out", str(tmp_path)), needle)
    assert not (tmp_path / "runs").exists()


def test_an_existing_bag_is_refused_before_the_graph_starts(tmp_path: Path) -> None:
    (tmp_path / "bag").mkdir()
    refused(acm_sim("run", "straight", "--bag", str(tmp_path / "bag"), "--out",
                    str(tmp_path / "out")), "exists already")
    assert not (tmp_path / "out").exists()


def test_the_soak_and_long_runs_stay_admitted() -> None:
    params = load(None)
    check_run_length("--sim-time", 3600.0, params)
    check_run_length("--sim-time", 6 * 3600.0, params)
    with pytest.raises(ParameterError, match="limited to"):
        check_run_length("--duration", 1e7, params)


@pytest.mark.parametrize("content", [
    b"body: " + b"[" * 50000 + b"]" * 50000 + b"\n",  # deeply nested
    b"body:\n  mass: [[[\n",  # a YAML error: PyYAML's message has several lines
    "body:\n  mass: {value: 1500}\n".encode("utf-16"),
    bytes(range(256)) * 4,
])
def test_unreadable_vehicle_files_are_named_in_one_line(content: bytes,
                                                        tmp_path: Path) -> None:
    path = tmp_path / "car.yaml"
    path.write_bytes(content)
    refused(acm_sim("simulate", "straight", "--vehicle", str(path)), str(path))


@pytest.mark.parametrize("command", [["run", "straight", "--duration", "1"], ["evaluate"],
                                     ["design"], ["soak", "--sim-time", "1"]])
def test_an_unwritable_out_is_refused_up_front(command: list[str]) -> None:
    refused(acm_sim(*command, "--out", "/sys/acm-sim-out"), "/sys/acm-sim-out",
            "cannot write")


def test_acm_sim_is_on_path_and_refuses_bad_cli_input() -> None:
    proc = subprocess.run(["acm-sim", "simulate", "lane_change", "--mu", "0"],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2
    assert "--mu: must be a finite number > 0" in proc.stderr
    proc = subprocess.run(["acm-sim", "run", "slalom"], capture_output=True, text=True,
                          timeout=60)
    assert proc.returncode == 2
    assert "scenario: unknown 'slalom'" in proc.stderr and "Traceback" not in proc.stderr
