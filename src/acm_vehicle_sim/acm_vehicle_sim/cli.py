"""``acm-sim``: run the ACM vehicle through the node graph or in-process.

    acm-sim run SCENARIO [--mu MU] [--speed-kmh V] [--rate HZ] [--duration S] [--json]
    acm-sim simulate SCENARIO [same options]
    acm-sim demo
    acm-sim calibrate
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from acm_vehicle_model.corners import CORNERS
from acm_vehicle_model.params import ParameterError, VehicleParams, load
from driver_scenarios import manoeuvres

from .inprocess import RunConfig, simulate
from .launcher import Graph, LaunchError, NodeSpec, domain_id, ros_environment, wait_for
from .results import RunResult

DEFAULT_OUT = Path("out")


def _positive(name: str) -> Any:
    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name}: {text!r} is not a number") from None
        if not math.isfinite(value) or value <= 0.0:
            raise argparse.ArgumentTypeError(f"{name}: must be a finite number > 0, got {text}")
        return value
    return parse


def _add_run_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("scenario", help=f"one of: {', '.join(manoeuvres.SCENARIOS)}")
    p.add_argument("--mu", type=_positive("--mu"), help="friction coefficient (dry 0.7, ice 0.07)")
    p.add_argument("--speed-kmh", type=_positive("--speed-kmh"), help="forward speed [km/h]")
    p.add_argument("--rate", type=_positive("--rate"), help="exchange rate [Hz] (default 200)")
    p.add_argument("--duration", type=_positive("--duration"), help="sim time [s]")
    p.add_argument("--vehicle", type=Path, help="vehicle parameter file (default: packaged V70)")
    p.add_argument("--gyro-noise", type=float, default=0.0, help="gyro noise std [rad/s]")
    p.add_argument("--seed", type=int, default=0, help="seed of the gyro noise")
    p.add_argument("--json", action="store_true", help="print one JSON object")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="acm-sim", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="command", required=True)
    run = sub.add_parser("run", help="run through the ROS 2 node graph (one process per node)")
    _add_run_options(run)
    run.add_argument("--out", type=Path, default=DEFAULT_OUT, help="output root (logs, results)")
    run.add_argument("--domain-id", type=int, help="ROS_DOMAIN_ID (default: a free one)")
    run.add_argument("--timeout", type=float, default=600.0, help="wall-time limit [s]")
    sim = sub.add_parser("simulate", help="run the same configuration in-process")
    _add_run_options(sim)
    demo = sub.add_parser("demo", help="lane change on dry and ice through the graph")
    demo.add_argument("--out", type=Path, default=DEFAULT_OUT)
    demo.add_argument("--json", action="store_true")
    sub.add_parser("calibrate", help="solve the tire load factor for the thesis's Kr")
    return parser


def configure(args: argparse.Namespace) -> RunConfig:
    manoeuvre = manoeuvres.get(args.scenario)
    params: VehicleParams = load(args.vehicle).with_overrides(
        mu=args.mu,
        speed=None if args.speed_kmh is None else args.speed_kmh / 3.6,
        exchange_rate=args.rate,
    )
    if not math.isfinite(args.gyro_noise) or args.gyro_noise < 0.0:
        raise ParameterError(f"--gyro-noise: must be >= 0 rad/s, got {args.gyro_noise}")
    return RunConfig(params, manoeuvre, args.duration or manoeuvre.duration,
                     gyro_noise_std=args.gyro_noise, noise_seed=args.seed)


def node_specs(config: RunConfig, args: argparse.Namespace, result_file: Path) -> list[NodeSpec]:
    p = config.params
    common: dict[str, object] = {
        "use_sim_time": True,
        "mu": p.environment.friction_coefficient,
        "speed": p.simulation.speed,
        "exchange_rate": p.simulation.exchange_rate,
    }
    if args.vehicle is not None:
        common["vehicle_file"] = str(args.vehicle.resolve())
    corners = [NodeSpec(f"corner_{c.label}", "acm_corner_modules", "corner_module",
                        {**common, "corner": c.label}) for c in CORNERS]
    driver = NodeSpec("driver", "driver_scenarios", "driver",
                      {**common, "scenario": config.manoeuvre.name})
    chassis = NodeSpec("chassis", "acm_vehicle_sim", "chassis", {
        **common,
        "scenario": config.manoeuvre.name,
        "duration": config.duration,
        "result_file": str(result_file),
        "gyro_noise_std": config.gyro_noise_std,
        "noise_seed": config.noise_seed,
        "expected_nodes": [s.name for s in (*corners, driver)],
    })
    return [*corners, driver, chassis]


def run_graph(config: RunConfig, args: argparse.Namespace) -> RunResult:
    stamp = time.strftime("%Y%m%d-%H%M%S")
    mu = config.params.environment.friction_coefficient
    unique = time.monotonic_ns() % 1_000_000
    run_dir = args.out / "runs" / f"{stamp}-{config.manoeuvre.name}-mu{mu:g}-{unique:06d}"
    run_dir.mkdir(parents=True, exist_ok=True)
    result_file = run_dir / "result.npz"
    specs = node_specs(config, args, result_file.resolve())
    with domain_id(args.domain_id) as domain:
        graph = Graph(run_dir, ros_environment(domain))
        try:
            processes = [graph.start(s) for s in specs]
            chassis = processes[-1]
            wait_for(graph, chassis, processes[:-1], args.timeout)
        finally:
            graph.stop()
    data = np.load(result_file)
    return RunResult(series=data["series"], digest=str(data["digest"]),
                     wall_time_s=_wall_time(chassis.log_path), scenario=config.manoeuvre.name,
                     mode="graph", mu=config.params.environment.friction_coefficient,
                     speed=config.params.simulation.speed,
                     rate_hz=config.params.simulation.exchange_rate)


def _wall_time(log_path: Path) -> float:
    for line in log_path.read_text(errors="replace").splitlines():
        if line.startswith("done "):
            return float(line.split("wall_t=")[1].split()[0])
    return math.nan


def print_summary(summary: dict[str, Any], as_json: bool) -> None:
    if as_json:
        print(json.dumps(summary))
        return
    rows = [
        ("scenario", f"{summary['scenario']} ({summary['mode']})"),
        ("mu / speed", f"{summary['mu']:g} / {summary['speed_kmh']:.1f} km/h"),
        ("front steer peak", f"{summary['front_steer_peak_deg']:.4f} deg"),
        ("yaw-rate peak", f"{summary['yaw_rate_peak_deg_s']:.4f} deg/s"),
        ("body slip peak", f"{summary['beta_peak_deg']:.4f} deg"),
        ("lateral offset (final Y)", f"{summary['lateral_offset_m']:.4f} m"),
        ("friction use peak F/R",
         "{front:.3f} / {rear:.3f}".format(**summary["friction_use_peak"])),
        ("axles at friction limit", ", ".join(summary["axles_at_friction_limit"]) or "none"),
    ]
    if summary["steady_state_yaw_gain"] is not None:
        rows.append(("steady-state yaw gain", f"{summary['steady_state_yaw_gain']:.4f} 1/s"))
    rtf = summary["sim_time_s"] / summary["wall_time_s"] if summary["wall_time_s"] else math.nan
    rows += [
        ("steps / sim time", f"{summary['steps']} / {summary['sim_time_s']:.3f} s"),
        ("wall time", f"{summary['wall_time_s']:.3f} s (real-time factor {rtf:.1f}x)"),
        ("digest", summary["digest"]),
    ]
    width = max(len(k) for k, _ in rows)
    for key, value in rows:
        print(f"{key:<{width}}  {value}")


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        if args.command == "calibrate":
            return calibrate()
        if args.command == "demo":
            return demo(args)
        config = configure(args)
        result = run_graph(config, args) if args.command == "run" else simulate(config)
        print_summary(result.summarize(), args.json)
        return 0
    except (ParameterError, ValueError, LaunchError) as exc:
        print(f"acm-sim: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("acm-sim: interrupted; all nodes stopped", file=sys.stderr)
        return 130


def calibrate() -> int:
    from .calibrate import THESIS_KR, calibrate_load_factor, steady_state_yaw_gain

    params = load()
    print(f"steady-state yaw gain now: {steady_state_yaw_gain(params):.5f} 1/s "
          f"(target Kr = {THESIS_KR})")
    factor = calibrate_load_factor(params)
    print(f"tire.cornering_stiffness_load_factor for Kr: {factor:.4f}")
    return 0


def demo(args: argparse.Namespace) -> int:
    summaries = []
    for mu in (0.7, 0.07):
        run_args = build_parser().parse_args(
            ["run", "lane_change", "--mu", str(mu), "--out", str(args.out)])
        config = configure(run_args)
        print(f"== lane change at 90 km/h, mu = {mu:g}, through the node graph ==", flush=True)
        summary = run_graph(config, run_args).summarize()
        print_summary(summary, as_json=False)
        summaries.append(summary)
    if args.json:
        print(json.dumps(summaries))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
