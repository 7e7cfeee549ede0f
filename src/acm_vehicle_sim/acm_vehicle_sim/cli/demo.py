"""`acm-sim demo`: the lane change on dry road and on ice through the node graph, with the
report of both runs' bags."""

from __future__ import annotations

import json
from pathlib import Path

from acm_vehicle_model.params import load
from acm_vehicle_sim.engine.inprocess import RunConfig
from acm_vehicle_sim.graph.options import RunOptions
from acm_vehicle_sim.graph.run import run_graph
from acm_vehicle_sim.studies.output import print_summary, write_bag_report
from driver_scenarios import manoeuvres


def demo(out: Path, *, as_json: bool) -> int:
    summaries = []
    bags = []
    lane_change = manoeuvres.get("lane_change")
    for mu in (0.7, 0.07):
        config = RunConfig(load().with_overrides(mu=mu), lane_change, lane_change.duration)
        print(f"== lane change at 90 km/h, mu = {mu:g}, through the node graph ==", flush=True)
        result = run_graph(RunOptions(config, out=out))
        summary = result.summarize()
        print_summary(summary, as_json=False)
        summaries.append(summary)
        bags.append(result.bag)
    report = write_bag_report([b for b in bags if b is not None], out / "demo_report")
    if as_json:
        print(json.dumps(summaries))
    print(f"report: {report}")
    return 0
