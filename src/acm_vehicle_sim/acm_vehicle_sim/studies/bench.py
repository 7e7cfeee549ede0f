"""`acm-sim bench`: every performance figure of the project from one invocation.

- graph: the full node graph (4 corners, chassis, driver, LQG controller, bag recorder) on the
  10 s ice lane change at 100, 200, 500 and 1000 Hz exchange: lockstep steps/s, real-time
  factor, and whether its digest equals the in-process run's;
- ceiling: the same processes and messages with the model and the control law replaced by
  constants (``acm-sim run --noop``), at the default rate; the full graph's share of it;
- untuned: the full graph at the default rate without the launcher's throughput defaults
  (``dds.TUNING_ENV``: SCHED_BATCH, the Fast DDS writer profile), as the baseline;
- exec'd: the same with every node exec'd as its own executable, not forked by the fork
  server (``ACM_SIM_FORKSERVER=off``), as the baseline;
- in-process: the same lane change through the compiled engine, and CommonRoad's multi-body
  model (BMW 320i, RK4 at 1 kHz) on the same manoeuvre, as the peer baseline;
- batch: N = 1, 10, 100, 1000 sweeps over μ × speed × controller: aggregate real-time factor
  and wall time per scenario;
- sweeps: ``acm-sim sweep`` of N = 1000, 3000 and 10 000 lane changes (μ × speed ×
  controller, the run metrics, digests and replay commands written to sweep.csv): aggregate
  real-time factor of the runs and of the whole command (+ sweep.csv, heat maps, summary), a
  linear fit of the wall time in N; the 10 000 in one process; then the 10 000 embedded and
  through a local Dask cluster (a scheduler and two one-thread workers on 127.0.0.1),
  alternating: the cluster's throughput over the embedded one (``--sweeps``: this part
  alone);
- controller: one step of P and LQG (Kalman update included) through the Python API the
  node calls, median and 99th percentile;
- under load: with four busy-loop processes on the machine's cores, consecutive default
  graph runs (ice lane change, LQG, recorder), tuned and untuned: how many give the
  in-process digest with no wall-clock fallback ("bit-identical under load: 10/10").

``--plant multibody`` measures the multibody plant against the simple one instead, in the same
invocation: the in-process lane change on each (real-time factors and their ratio), and the
full graph on each in alternating order (simple, multibody, multibody, simple, ...: the
second of two back-to-back graph runs tends to be the faster), median steps/s and the ratio.

Timings are wall-clock on a machine that should be otherwise idle; ``--smoke`` runs every
part once at a tiny size but the Dask comparison (for CI: it checks that the command works,
not the figures; `--sweeps --smoke` includes the cluster).

Each part is measured by a function of ``bench_measurements``; here the parts and their sizes
are picked, and the figures printed (or written as JSON).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from acm_vehicle_model.params import load
from yaw_controller.design import design

from .bench_measurements import (
    batch,
    commonroad,
    controller_steps,
    execd,
    graph,
    graph_full_corner,
    inprocess,
    machine,
    multibody,
    sweeps,
    under_load,
    untuned,
)
from .startup import print_startup, time_to_first_step

SWEEP_SIZES = (1000, 3000, 10_000)
RATES_HZ = (100.0, 200.0, 500.0, 1000.0)
BATCH_SIZES = (1, 10, 100, 1000)


def bench(out: Path, *, smoke: bool, as_json: bool, plant: str = "simple",
          sweeps_only: bool = False) -> int:
    duration = 1.0 if smoke else 10.0
    params = load(None)
    gains = design(params, with_hinf=True)
    report: dict[str, Any] = {"machine": machine(), "smoke": smoke}
    if sweeps_only:
        report["sweeps"] = sweeps(out, (10, 40) if smoke else SWEEP_SIZES,
                                  pairs=1 if smoke else 2, processes=not smoke)
        if as_json:
            print(json.dumps(report))
        else:
            print_sweeps(report["sweeps"])
        return 0
    if plant == "multibody":
        report["multibody"] = multibody(params, gains, duration, reps=1 if smoke else 5,
                                        pairs=1 if smoke else 3, out=out)
        if as_json:
            print(json.dumps(report))
        else:
            print_multibody(report)
        return 0
    report["controller_step"] = controller_steps(gains, params, 200 if smoke else 20000)
    report["inprocess"] = inprocess(params, gains, duration, 1 if smoke else 5)
    report["inprocess_full_corner"] = inprocess(params, gains, duration, 1 if smoke else 5,
                                                longitudinal=True)
    report["inprocess_full_corner"]["over_held"] = (
        report["inprocess_full_corner"]["real_time_factor"]
        / report["inprocess"]["real_time_factor"])
    report["commonroad_mb"] = commonroad(duration)
    report["inprocess"]["speedup_vs_commonroad_mb"] = (
        report["inprocess"]["real_time_factor"] / report["commonroad_mb"]["real_time_factor"])
    report["batch"] = batch(params, (1, 10) if smoke else BATCH_SIZES, duration)
    report["sweeps"] = sweeps(out, (10, 40) if smoke else SWEEP_SIZES,
                              processes=not smoke, dask=not smoke)
    rates = (200.0,) if smoke else RATES_HZ
    report["graph"] = [graph(r, duration, noop=False, out=out) for r in rates]
    ceiling = graph(200.0, duration, noop=True, out=out)
    full = next(g for g in report["graph"] if g["rate_hz"] == 200.0)
    report["ceiling"] = {**ceiling, "full_over_ceiling": full["steps_per_s"]
                         / ceiling["steps_per_s"]}
    # (runs three times as long: a 2000-step run's rate varies by ±10 % from run to run)
    report["graph_full_corner"] = graph_full_corner(3.0 * duration, 1 if smoke else 5, out)
    with untuned():
        baseline = graph(200.0, duration, noop=False, out=out)
    report["untuned"] = {**baseline, "full_over_untuned": full["steps_per_s"]
                         / baseline["steps_per_s"]}
    with execd():
        baseline = graph(200.0, duration, noop=False, out=out)
    report["execd"] = {**baseline, "forked_over_execd": full["steps_per_s"]
                       / baseline["steps_per_s"]}
    report["under_load"] = under_load(1 if smoke else 10, duration, out)
    report["time_to_first_step"] = time_to_first_step(0 if smoke else 5)
    if as_json:
        print(json.dumps(report))
    else:
        print_report(report)
        print_startup(report["time_to_first_step"])
    return 0


def print_multibody(r: dict[str, Any]) -> None:
    m, mb = r["machine"], r["multibody"]
    print(f"machine: {m['cpu']}, {m['cores']} cores, Python {m['python']}, "
          f"load {m['load_average_1min']:.2f}")
    i = mb["inprocess"]
    print("in-process lane change, μ = 0.07, LQG:")
    for plant in ("simple", "multibody"):
        print(f"  {plant:>9}: {i[plant]['real_time_factor']:8.0f}x real time "
              f"({i[plant]['wall_time_s'] * 1e3:.1f} ms for {i[plant]['sim_time_s']:g} s)")
    print(f"  multibody / simple: {i['multibody_over_simple']:.4f}")
    f = i["multibody_full_corner"]
    print(f"  multibody with the full corner (speed held): {f['real_time_factor']:.0f}x real "
          f"time ({f['over_held']:.2f} of the held-speed multibody car's)")
    g = mb["graph"]
    print("full graph, same run, 200 Hz (alternating order):")
    for plant, rows in g["runs"].items():
        print(f"  {plant:>9}: " + ", ".join(f"{row['steps_per_s']:.0f}" for row in rows)
              + f" steps/s; median {g['steps_per_s_median'][plant]:.0f}")
    print(f"  multibody / simple: {g['multibody_over_simple']:.2f}; bit-identical to "
          f"in-process: {g['bit_identical_to_inprocess']}")


def print_report(r: dict[str, Any]) -> None:
    m = r["machine"]
    print(f"machine: {m['cpu']}, {m['cores']} cores, Python {m['python']}, "
          f"load {m['load_average_1min']:.2f}")
    print("\ngraph (4 corners + chassis + driver + LQG + recorder), ice lane change:")
    print(f"  {'rate Hz':>8} {'steps':>6} {'wall s':>7} {'steps/s':>8} {'RTF':>6}  bit-identical")
    for g in r["graph"]:
        print(f"  {g['rate_hz']:8.0f} {g['steps']:6d} {g['wall_time_s']:7.2f} "
              f"{g['steps_per_s']:8.0f} {g['real_time_factor']:6.2f}  "
              f"{g['bit_identical_to_inprocess']}")
    c = r["ceiling"]
    print(f"  ceiling (noop, 200 Hz): {c['steps_per_s']:.0f} steps/s; full / ceiling "
          f"{c['full_over_ceiling']:.2f}")
    u = r["untuned"]
    print(f"  untuned (SCHED_OTHER, Fast DDS defaults, 200 Hz): {u['steps_per_s']:.0f} "
          f"steps/s; full / untuned {u['full_over_untuned']:.2f}")
    fc = r["graph_full_corner"]
    print("  with the full corner (speed held), 200 Hz: "
          + ", ".join(f"{x:.2f}" for x in fc["full_over_held"])
          + f" of the held-speed graph's steps/s in alternating pairs; median "
          f"{fc['full_over_held_median']:.2f}; bit-identical: {fc['bit_identical_to_inprocess']}")
    e = r["execd"]
    print(f"  exec'd (no fork server, 200 Hz): {e['steps_per_s']:.0f} steps/s; forked / "
          f"exec'd {e['forked_over_execd']:.2f}")
    i, cr = r["inprocess"], r["commonroad_mb"]
    print(f"\nin-process lane change (engine): {i['real_time_factor']:.0f}x real time "
          f"({i['wall_time_s'] * 1e3:.1f} ms for {i['sim_time_s']:g} s)")
    f = r["inprocess_full_corner"]
    print(f"  the same with the full corner (speed held): {f['real_time_factor']:.0f}x real "
          f"time ({f['over_held']:.2f} of the held-speed car's)")
    print(f"CommonRoad MB, same manoeuvre: {cr['real_time_factor']:.1f}x real time; "
          f"ours is {i['speedup_vs_commonroad_mb']:.0f}x faster")
    print("\nbatch sweeps (μ × speed × controller):")
    print(f"  {'N':>5} {'wall s':>8} {'aggregate RTF':>14} {'ms/scenario':>12}")
    for b in r["batch"]:
        print(f"  {b['scenarios']:5d} {b['wall_time_s']:8.3f} "
              f"{b['aggregate_real_time_factor']:14.0f} {b['ms_per_scenario']:12.3f}")
    print_sweeps(r["sweeps"])
    print("\ncontroller step (YawController.step):")
    for kind, s in r["controller_step"].items():
        print(f"  {kind:>4}: median {s['median_us']:.1f} µs, p99 {s['p99_us']:.1f} µs"
              + (f" ({s['iterations_max']} iterations at most; the exchange period is "
                 f"{s['exchange_period_us']:.0f} µs)" if "iterations_max" in s else ""))
    load = r["under_load"]
    print(f"\nunder load ({load['hogs']} busy loops, load average "
          f"{load['load_average_1min_after']:.1f} after):")
    for label in ("tuned", "untuned"):
        u = load[label]
        print(f"  {label:>7}: bit-identical under load: {u['bit_identical']}/{load['runs']} "
              f"(wall-clock fallbacks {u['wall_clock_fallbacks']}"
              f"{': ' + ', '.join(u['fallback_kinds']) if u['fallback_kinds'] else ''}; "
              f"different without one: {u['silently_different']}; median wall "
              f"{u['wall_time_s_median']:.1f} s)")


def print_sweeps(s: dict[str, Any]) -> None:
    print("\nsweeps (acm-sim sweep: lane changes, μ × speed × controller, run metrics, "
          "digests, replays):")
    print(f"  {'N':>6} {'runs s':>8} {'RTF runs':>9} {'ms/scenario':>12} {'all s':>7} "
          f"{'RTF all':>8} {'CPU ms/sc':>10} {'RTF CPU':>8}")
    for r in [*s["embedded"], s["embedded_one_process"], *s["pairs"]["embedded"],
              *s["pairs"]["dask"]]:
        where = ("  (Dask, 2 local workers)" if r["scheduler"] else
                 f"  ({r['local_workers']} local processes)" if r["local_workers"] else
                 "  (one process, 2 chunks in flight)")
        print(f"  {r['scenarios']:6d} {r['runs_time_s']:8.2f} "
              f"{r['aggregate_real_time_factor']:9.0f} {r['ms_per_scenario']:12.3f} "
              f"{r['wall_time_s']:7.2f} {r['aggregate_real_time_factor_with_outputs']:8.0f} "
              f"{r['cpu_ms_per_scenario']:10.3f} {r['cpu_bound_real_time_factor']:8.0f}" + where)
    one = s["embedded_one_process"]
    print(f"  peak memory of this process after the one-process sweep of {one['scenarios']}: "
          f"{one['peak_rss_mb']:.0f} MB")
    fit = s["linear_fit"]
    print(f"  wall = {fit['fixed_s']:.2f} s + {fit['ms_per_scenario']:.3f} ms x N (largest "
          f"residual {100 * fit['max_relative_residual']:.1f} %)", end="")
    if s["dask"] is None:
        print("; Dask: not measured (--smoke)")
        return
    print(f"; Dask / embedded throughput (medians, alternating): "
          f"{s['dask_over_embedded']:.2f} wall, {s['dask_over_embedded_cpu']:.2f} CPU (after a "
          f"{s['dask']['warm_up_s']:.1f} s warm-up sweep of 30 on the new workers)")

