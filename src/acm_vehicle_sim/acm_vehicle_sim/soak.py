"""`acm-sim soak`: a long graph run (straight driving, the lane change every 20 s) that
samples every node's memory and the lockstep rate, to show that neither drifts.

Memory is the resident set of each node process (its whole process tree: the ROS wheels
re-launch Python once), sampled once per wall second; growth is measured from the end of a
warm-up (10 % of the run, at most 60 s of sim time) to the end. The step rate comes from the
chassis's progress lines, per window of about one wall second.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from .launcher import Graph, descendants, parse_progress


def rss_kib(pid: int) -> int:
    """Resident memory of a process and its descendants [KiB]."""
    total = 0
    for p in descendants(pid):
        try:
            for line in Path(f"/proc/{p}/status").read_text().splitlines():
                if line.startswith("VmRSS:"):
                    total += int(line.split()[1])
        except OSError:
            continue
    return total


class Sampler:
    def __init__(self) -> None:
        self.samples: dict[str, list[tuple[float, float, int]]] = {}  # node -> (wall, sim, KiB)
        self.progress: list[tuple[float, float]] = []  # (wall, sim)
        self._next = 0.0

    def __call__(self, graph: Graph) -> None:
        now = time.monotonic()
        if now < self._next:
            return
        self._next = now + 1.0
        chassis = graph.find("chassis")
        line = _last_progress(chassis.log_path)
        if line is None:
            return
        p = parse_progress(line)
        if not self.progress or p["wall_t"] > self.progress[-1][0]:
            self.progress.append((p["wall_t"], p["sim_t"]))
        for process in graph.processes:
            rss = rss_kib(process.popen.pid) if process.popen.poll() is None else 0
            if rss > 0:  # 0: the process is exiting (its memory is already gone)
                self.samples.setdefault(process.spec.name, []).append((now, p["sim_t"], rss))

    def report(self, sim_time: float, dt: float) -> dict[str, object]:
        warm = min(60.0, 0.1 * sim_time)
        memory = {}
        for name, rows in self.samples.items():
            after = [r for r in rows if r[1] >= warm]
            if len(after) < 2:
                continue
            start, end = after[0][2], after[-1][2]
            memory[name] = {"rss_after_warmup_mib": start / 1024, "rss_end_mib": end / 1024,
                            "growth_pct": 100.0 * (end - start) / start}
        prog = np.array(self.progress)
        rates = np.diff(prog[:, 1]) / np.diff(prog[:, 0]) / dt if len(prog) > 2 else np.array([])
        steady = rates[prog[1:, 1] >= warm] if len(rates) else rates
        return {
            "sim_time_s": sim_time,
            "warmup_sim_s": warm,
            "memory": memory,
            "max_growth_pct": max((m["growth_pct"] for m in memory.values()), default=0.0),
            "steps_per_s": {
                "mean": float(np.mean(steady)) if len(steady) else None,
                "p5": float(np.percentile(steady, 5)) if len(steady) else None,
                "p95": float(np.percentile(steady, 95)) if len(steady) else None,
            },
        }


def _last_progress(path: Path) -> str | None:
    from .launcher import progress_line

    return progress_line(path)


def soak(args: argparse.Namespace) -> int:
    from .cli import build_parser, configure, run_graph

    argv = ["run", "soak", "--duration", str(args.sim_time), "--controller", args.controller,
            "--out", str(args.out), "--timeout", str(max(600.0, 10.0 * args.sim_time))]
    run_args = build_parser().parse_args(argv)
    sampler = Sampler()
    config = configure(run_args)
    result = run_graph(config, run_args, monitor=sampler)
    report = {**sampler.report(args.sim_time, config.params.simulation.dt),
              "wall_time_s": result.wall_time_s,
              "steps": int(len(result.series) - 1), "digest": result.digest}
    if args.json:
        print(json.dumps(report))
    else:
        print(json.dumps(report, indent=1))
    return 0
