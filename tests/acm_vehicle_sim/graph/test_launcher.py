"""The launcher's environment for the nodes, without starting one."""

from __future__ import annotations

from pathlib import Path

from acm_vehicle_model.protocol.contract import FASTDDS_PROFILE
from acm_vehicle_sim.graph.dds import ros_environment
from tests.helpers import run_options


def test_tuning_defaults_yield_to_the_callers_choice() -> None:
    env = ros_environment(7, base={})
    assert env["ACM_SIM_SCHED"] == "batch"
    assert env["FASTRTPS_DEFAULT_PROFILES_FILE"] == str(FASTDDS_PROFILE)
    assert FASTDDS_PROFILE.is_file()
    env = ros_environment(7, base={"ACM_SIM_SCHED": "normal",
                                   "FASTRTPS_DEFAULT_PROFILES_FILE": ""})
    assert env["ACM_SIM_SCHED"] == "normal" and "FASTRTPS_DEFAULT_PROFILES_FILE" not in env


def test_a_scripted_kill_the_run_never_reached_is_a_fallback(tmp_path: Path) -> None:
    """A kill still pending when the graph ended (a run flat out passed its sim time before
    the launcher saw it) is reported, not dropped: the run is degraded (exit 5)."""
    from acm_vehicle_sim.graph.script import Script

    options = run_options("lane_change", "--controller", "4ws", "--kill-at", "2",
                          "--duration", "6", out=tmp_path)
    script = Script.plan(options)
    (event,) = script.missed(options.config)
    assert event["kind"] == "script_missed" and event["step"] == 1200
    assert "--kill-at 2:4ws did not land" in event["detail"]
    script.pending.clear()  # the kill landed
    assert script.missed(options.config) == []
