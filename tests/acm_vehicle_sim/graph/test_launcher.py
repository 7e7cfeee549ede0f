"""The launcher's environment for the nodes, without starting one."""

from __future__ import annotations

from acm_vehicle_model.protocol.contract import FASTDDS_PROFILE
from acm_vehicle_sim.graph.dds import ros_environment


def test_tuning_defaults_yield_to_the_callers_choice() -> None:
    env = ros_environment(7, base={})
    assert env["ACM_SIM_SCHED"] == "batch"
    assert env["FASTRTPS_DEFAULT_PROFILES_FILE"] == str(FASTDDS_PROFILE)
    assert FASTDDS_PROFILE.is_file()
    env = ros_environment(7, base={"ACM_SIM_SCHED": "normal",
                                   "FASTRTPS_DEFAULT_PROFILES_FILE": ""})
    assert env["ACM_SIM_SCHED"] == "normal" and "FASTRTPS_DEFAULT_PROFILES_FILE" not in env
