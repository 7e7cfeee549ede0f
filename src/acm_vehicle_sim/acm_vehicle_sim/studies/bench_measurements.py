"""The measurements of `acm-sim bench` (docs/performance.md), one function per part, each
returning its figures as a plain dict (``bench.bench`` picks the parts and their sizes and
prints the figures): the machine, one controller step, the in-process engine and CommonRoad's
model, batch sweeps, `acm-sim sweep` embedded and on a local Dask cluster, the node graph
(full, noop ceiling, untuned) and under load, the multibody plant against the simple one.
"""

from __future__ import annotations

import contextlib
import math
import os
import platform
import resource
import statistics
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np

from acm_vehicle_model.corners import CORNERS
from acm_vehicle_model.exchange import CornerReport
from acm_vehicle_model.params import VehicleParams, load
from acm_vehicle_sim.engine.inprocess import RunConfig, simulate
from acm_vehicle_sim.graph.dds import TUNING_ENV
from acm_vehicle_sim.graph.forkserver import ENV as FORKSERVER_ENV
from acm_vehicle_sim.graph.options import RunOptions
from acm_vehicle_sim.graph.run import run_graph
from driver_scenarios.manoeuvres import get
from yaw_controller.controllers import CONTROLLERS, ControllerInput, corner_inputs, create
from yaw_controller.gains import Design
from yaw_controller.stability import STABILITY_LAWS, allocate_icc, stability_vector

from .dask_cluster import local_cluster
from .sweep.rows import sweep
from .sweep.scenarios import grid

ICE = 0.07


def machine() -> dict[str, Any]:
    cpu = ""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return {"cpu": cpu, "cores": os.cpu_count(), "python": platform.python_version(),
            "load_average_1min": os.getloadavg()[0]}


def stability_inputs(params: VehicleParams, n: int) -> list[ControllerInput]:
    """``n`` controller inputs with every corner's state, from the series of the sine with
    dwell under ICC (coasting, 270° hand-wheel: forces at the friction limit; μ̂ 0.9, the
    driver coasting), repeated as needed."""
    from acm_vehicle_sim.studies.standard_tests import SPEED, ratio_of
    from driver_scenarios.manoeuvres.sine_with_dwell import SineWithDwellCoasting

    at = params.with_overrides(speed=SPEED, mu=0.9)
    m = SineWithDwellCoasting(amplitude=math.radians(270.0) / ratio_of(at))
    result = simulate(RunConfig(at, m, m.duration, controller="icc"))
    col = result.column
    rows = [[col(f"{c.label}_{f}") for f in ("steer_angle", "normal_force", "lateral_force",
                                              "longitudinal_force", "wheel_speed")]
            for c in CORNERS]
    out = []
    for k in range(n):
        i = k % len(result.series)
        corners = [CornerReport(k, r[0][i], 0.0, r[1][i], r[2][i], r[3][i], r[4][i], 0.0, 0,
                                0.9) for r in rows]
        out.append(ControllerInput(k, float(col("r")[i]), float(result.front[i]),
                                   0.5 * (corners[2].steer_angle + corners[3].steer_angle),
                                   SPEED, corners, (0.0,) * 4))
    return out


def controller_steps(gains: Design, params: VehicleParams, n: int) -> dict[str, Any]:
    """Per-call time of ``YawController.step`` [µs] on a realistic input sequence: the
    thesis's laws on random small inputs, the stability laws (which read every corner) on
    the sine with dwell's (``stability_inputs``); and ICC's allocation alone
    (``allocation_icc``)."""
    out: dict[str, Any] = {}
    rng = np.random.default_rng(0)
    plain = [ControllerInput(k, float(r), float(f), float(d)) for k, (r, f, d) in
             enumerate(rng.normal(0.0, 0.01, size=(n, 3)).tolist())]
    corners = stability_inputs(params, n)
    for kind in CONTROLLERS:
        core = create(kind, gains, max_angle=params.actuator_rear.max_angle, params=params)
        inputs = corners if core.law in STABILITY_LAWS else plain
        core.step(inputs[0])
        times = []
        clock = time.perf_counter_ns
        for inp in inputs:
            t0 = clock()
            core.step(inp)
            times.append(clock() - t0)
        us = np.asarray(times) * 1e-3
        out[kind] = {"median_us": float(np.median(us)), "p99_us": float(np.percentile(us, 99)),
                     "calls": n}
    out["allocation_icc"] = allocation_steps(params, corners)
    return out


def allocation_steps(params: VehicleParams, inputs: list[ControllerInput]) -> dict[str, Any]:
    """Per-call time of ICC's allocation (``stability.allocate_icc``) [µs] on ``inputs``,
    and its iterations: a moment of 3 kN·m asked at every step, from torques and offsets
    of 0 (a cold start each call: the solver's worst case)."""
    sv = stability_vector(params)
    out = np.zeros(4)
    times, iterations = [], []
    clock = time.perf_counter_ns
    for inp in inputs:
        ci = corner_inputs(inp.corners, inp.requests)
        last, steer = np.zeros(4), np.zeros(2)
        t0 = clock()
        iterations.append(allocate_icc(sv, ci, 3000.0, 0.0, last, steer, 0.0, out))
        times.append(clock() - t0)
    us = np.asarray(times[1:]) * 1e-3  # the first call loads the kernel
    return {"median_us": float(np.median(us)), "p99_us": float(np.percentile(us, 99)),
            "calls": len(us), "iterations_max": int(max(iterations)),
            "exchange_period_us": params.simulation.dt * 1e6}


def inprocess(params: VehicleParams, gains: Design, duration: float, reps: int,
              plant: str = "simple", longitudinal: bool = False) -> dict[str, Any]:
    """The compiled engine's lane change on ice with LQG (``longitudinal``: the full
    corner, the driver holding the speed)."""
    config = RunConfig(params.with_overrides(mu=ICE), get("lane_change"), duration,
                       controller="lqg", design=gains, plant=plant, longitudinal=longitudinal)
    simulate(config)  # caches loaded
    walls = [simulate(config).wall_time_s for _ in range(reps)]
    wall = statistics.median(walls)
    return {"scenario": "lane_change, μ = 0.07, LQG" + (", full corner" if longitudinal
                                                         else ""),
            "sim_time_s": duration, "wall_time_s": wall, "real_time_factor": duration / wall,
            "repetitions": reps}


def commonroad(duration: float) -> dict[str, Any]:
    from acm_vehicle_sim.engine.commonroad_mb import run_lane_change

    run = run_lane_change(duration=duration)
    return {"model": "CommonRoad MB (commonroad-vehicle-models, BMW 320i), RK4 1 kHz",
            "sim_time_s": run.sim_time_s, "wall_time_s": run.wall_time_s,
            "real_time_factor": run.real_time_factor, "yaw_rate_peak_deg_s":
            run.yaw_rate_peak_deg_s}


def batch(params: VehicleParams, sizes: tuple[int, ...], duration: float) -> list[dict[str, Any]]:
    manoeuvre = get("lane_change")
    designs: dict[float, Design] = {}
    sweep(params, manoeuvre, grid(15), duration=duration, designs=designs)  # warm
    rows = []
    for n in sizes:
        result = sweep(params, manoeuvre, grid(n), duration=duration,
                             designs=designs)
        wall = result.pack_time_s + result.run_time_s
        rows.append({"scenarios": n, "wall_time_s": wall, "engine_time_s": result.run_time_s,
                     "aggregate_real_time_factor": n * result.sim_time_s / wall,
                     "ms_per_scenario": 1e3 * wall / n})
    return rows


def sweep_once(out: Path, n: int, scheduler: str | None = None,
               workers: int | None = None) -> dict[str, Any]:
    """One `acm-sim sweep` of ``sweep.scenarios.grid(n)`` lane changes into a scratch directory
    (``workers``: local processes, 0 this one, None the command's default)."""
    import shutil
    import tempfile

    from .sweep import execute, tasks

    plan = tasks.Plan(grid(n), [], None, tasks.DEFAULT_CHUNK)
    out.mkdir(parents=True, exist_ok=True)
    scratch = Path(tempfile.mkdtemp(prefix=f"sweep-{n}-", dir=out))
    try:
        execute.start(scratch, plan)
        o = execute.execute(scratch, plan, scheduler=scheduler, workers=workers,
                              quiet=True)
    finally:
        shutil.rmtree(scratch, ignore_errors=True)
    local = 0 if scheduler else execute.local_workers(len(plan.tasks()), workers)
    return {"scenarios": n, "scheduler": scheduler, "local_workers": local,
            "wall_time_s": o.wall_time_s,
            "runs_time_s": o.tasks_time_s, "sim_time_s": o.sim_time_s,
            "aggregate_real_time_factor": o.sim_time_s / o.tasks_time_s,
            "aggregate_real_time_factor_with_outputs": o.sim_time_s / o.wall_time_s,
            "ms_per_scenario": 1e3 * o.tasks_time_s / n,
            "cpu_ms_per_scenario": 1e3 * o.cpu_time_s / n,
            # this process's peak resident memory so far (Linux: kB): bounded by the chunks
            "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0,
            # what the machine's cores give if the CPU time were the whole cost (no other load)
            "cpu_bound_real_time_factor": o.sim_time_s / (o.cpu_time_s / (os.cpu_count() or 1))}


def sweeps(out: Path, sizes: tuple[int, ...], *, workers: int = 2, pairs: int = 2,
           processes: bool = True, dask: bool = True) -> dict[str, Any]:
    """The sweep figures: embedded at each size (local processes, one per core: the
    default for long sweeps) with a least-squares fit wall = fixed + per-scenario · N; the
    largest in one process; then (``dask``) embedded and a local Dask cluster of ``workers``,
    alternating ``pairs`` times (the machine's other load drifts; medians compared)."""
    # --smoke (``processes`` and ``dask`` False): this process only, the figures' shape
    # without the local processes' and the cluster's start-up (seconds each; the cluster's
    # sweep is tests/acm_vehicle_sim/studies/test_sweep_dask.py's)
    cores = (os.cpu_count() or 1) if processes else 0
    sweep_once(out, 30)  # loads the kernels and the designs once, as any long sweep has
    embedded = [sweep_once(out, n, workers=cores) for n in sizes]
    n = np.array([r["scenarios"] for r in embedded], dtype=float)
    wall = np.array([r["runs_time_s"] for r in embedded])
    per, fixed = np.polyfit(n, wall, 1)
    residual = float(np.max(np.abs(wall - (fixed + per * n)) / wall))
    threads = sweep_once(out, sizes[-1], workers=0)  # this process alone, two chunks in flight
    figures: dict[str, Any] = {
        "embedded": embedded, "embedded_one_process": threads,
        "linear_fit": {"fixed_s": float(fixed), "ms_per_scenario": 1e3 * float(per),
                       "max_relative_residual": residual},
        "cost_per_scenario_ratio": (embedded[-1]["ms_per_scenario"]
                                    / embedded[0]["ms_per_scenario"]),
        "pairs": {"embedded": [], "dask": []}, "dask": None}
    if not dask:
        return figures
    local, remote = figures["pairs"]["embedded"], figures["pairs"]["dask"]
    with local_cluster(workers) as cluster:
        start = time.perf_counter()
        sweep_once(out, 30, scheduler=cluster.address)  # the same warm-up on each worker
        warm = time.perf_counter() - start
        rows = alternating(pairs, "embedded", "dask", lambda mode: sweep_once(
            out, sizes[-1], workers=cores) if mode == "embedded" else sweep_once(
            out, sizes[-1], scheduler=cluster.address))
        local.extend(rows["embedded"])
        remote.extend(rows["dask"])
    local_s = statistics.median(r["runs_time_s"] for r in local)
    remote_s = statistics.median(r["runs_time_s"] for r in remote)
    local_cpu = statistics.median(r["cpu_ms_per_scenario"] for r in local)
    remote_cpu = statistics.median(r["cpu_ms_per_scenario"] for r in remote)
    return {**figures, "dask": {**remote[-1], "workers": workers, "warm_up_s": warm},
            "dask_over_embedded": local_s / remote_s,
            "dask_over_embedded_cpu": local_cpu / remote_cpu}



def ice_lane_change(duration: float, rate: float | None = None,
                    plant: str = "simple", longitudinal: bool = False) -> RunConfig:
    """The graph runs' configuration: the ice lane change with LQG (at ``rate`` Hz;
    ``longitudinal``: the full corner, the driver holding the speed)."""
    return RunConfig(load().with_overrides(mu=ICE, exchange_rate=rate), get("lane_change"),
                     duration, controller="lqg", plant=plant, longitudinal=longitudinal)


@contextlib.contextmanager
def cpu_hogs(n: int = 4) -> Iterator[None]:
    """``n`` busy-loop processes (a loaded machine) while the block runs."""
    hogs = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(n)]
    try:
        yield
    finally:
        for hog in hogs:
            hog.kill()
            hog.wait()


def under_load(runs: int, duration: float, out: Path) -> dict[str, Any]:
    """``runs`` default graph runs, tuned then untuned, with four CPU hogs running."""
    config = ice_lane_change(duration)
    options = RunOptions(config, out=out, timeout=max(600.0, 60 * duration))
    expected = simulate(config).digest
    report: dict[str, Any] = {"runs": runs, "hogs": 4, "load_average_1min_before":
                              os.getloadavg()[0]}
    with cpu_hogs():
        for label, context in (("tuned", contextlib.nullcontext), ("untuned", untuned)):
            identical, silent, walls, fallbacks = 0, 0, [], 0
            kinds: set[str] = set()
            with context():
                for _ in range(runs):
                    result = run_graph(options)
                    clean = not result.fallbacks
                    identical += int(result.digest == expected and clean)
                    # a run that differs must say why (a wall-clock fallback, exit 5)
                    silent += int(result.digest != expected and clean)
                    fallbacks += len(result.fallbacks)
                    kinds |= {f"{e['node']}:{e['kind']}" for e in result.fallbacks}
                    walls.append(result.wall_time_s)
            report[label] = {"bit_identical": identical, "silently_different": silent,
                             "wall_clock_fallbacks": fallbacks,
                             "fallback_kinds": sorted(kinds),
                             "wall_time_s_median": statistics.median(walls)}
    report["load_average_1min_after"] = os.getloadavg()[0]
    return report


@contextlib.contextmanager
def environment(values: dict[str, str]) -> Iterator[None]:
    """This process's environment (which the graph's nodes inherit) with ``values`` set."""
    saved = {key: os.environ.get(key) for key in values}
    os.environ.update(values)
    try:
        yield
    finally:
        for key, value in saved.items():
            if value is None:
                os.environ.pop(key, None)
            else:
                os.environ[key] = value


def untuned() -> contextlib.AbstractContextManager[None]:
    """The graph started with the middleware and scheduler defaults (``TUNING_ENV`` unset)."""
    return environment(dict.fromkeys(TUNING_ENV, ""))  # empty: ros_environment unsets them


def execd() -> contextlib.AbstractContextManager[None]:
    """The graph's nodes exec'd one by one, not forked by the fork server."""
    return environment({FORKSERVER_ENV: "off"})


def graph(rate: float, duration: float, *, noop: bool, out: Path,
          plant: str = "simple", longitudinal: bool = False) -> dict[str, Any]:
    config = ice_lane_change(duration, rate, plant, longitudinal)
    result = run_graph(RunOptions(config, out=out, noop=noop))
    row: dict[str, Any] = {"rate_hz": rate, "steps": config.steps,
                           "wall_time_s": result.wall_time_s,
                           "steps_per_s": config.steps / result.wall_time_s,
                           "real_time_factor": duration / result.wall_time_s}
    if not noop:
        row["bit_identical_to_inprocess"] = result.digest == simulate(config).digest
    return row


def alternating(pairs: int, first: str, second: str,
                run: Callable[[str], dict[str, Any]]) -> dict[str, list[dict[str, Any]]]:
    """``run`` of each of two modes in ``pairs`` pairs, each pair's order swapped (neither
    always runs on a warmer machine): the rows by mode."""
    rows: dict[str, list[dict[str, Any]]] = {first: [], second: []}
    for i in range(pairs):
        for mode in ((first, second) if i % 2 == 0 else (second, first)):
            rows[mode].append(run(mode))
    return rows


def graph_full_corner(duration: float, pairs: int, out: Path) -> dict[str, Any]:
    """The graph with the full corner against the held-speed graph, 200 Hz, in ``pairs``
    alternating pairs: the median of the per-pair ratios of steps/s."""
    runs = alternating(pairs, "held", "full", lambda mode: graph(
        200.0, duration, noop=False, out=out, longitudinal=mode == "full"))
    ratios = [f["steps_per_s"] / h["steps_per_s"]
              for f, h in zip(runs["full"], runs["held"], strict=True)]
    return {"runs": runs, "full_over_held": ratios,
            "full_over_held_median": statistics.median(ratios),
            "bit_identical_to_inprocess": all(g["bit_identical_to_inprocess"]
                                              for rows in runs.values() for g in rows)}


def multibody(params: VehicleParams, gains: Design, duration: float, *, reps: int, pairs: int,
              out: Path) -> dict[str, Any]:
    """The multibody plant against the simple one, in-process and through the graph."""
    simple = inprocess(params, gains, duration, reps)
    multi = inprocess(params, gains, duration, reps, plant="multibody")
    full = inprocess(params, gains, duration, reps, plant="multibody", longitudinal=True)
    full["over_held"] = full["real_time_factor"] / multi["real_time_factor"]
    runs = alternating(pairs, "simple", "multibody", lambda plant: graph(
        200.0, duration, noop=False, out=out, plant=plant))
    rate = {p: statistics.median(g["steps_per_s"] for g in rows) for p, rows in runs.items()}
    return {"inprocess": {"simple": simple, "multibody": multi,
                          "multibody_over_simple": multi["real_time_factor"]
                          / simple["real_time_factor"], "multibody_full_corner": full},
            "graph": {"runs": runs, "steps_per_s_median": rate,
                      "multibody_over_simple": rate["multibody"] / rate["simple"],
                      "bit_identical_to_inprocess": all(
                          g["bit_identical_to_inprocess"] for rows in runs.values()
                          for g in rows)}}
