"""``acm-sim``: run the ACM vehicle through the node graph or in-process.

    acm-sim run SCENARIO [--mu MU] [--speed-kmh V] [--rate HZ] [--duration S] [--json]
                         [--controller none|p|lqg] [--swap-at T:NAME ...]
                         [--kill-at T[:NAME]] [--start-at T:NAME]
    acm-sim simulate SCENARIO [same options; --swap-at only]
    acm-sim swap-controller NAME --domain-id N
    acm-sim evaluate [--json] [--out DIR]
    acm-sim design [--out DIR]
    acm-sim demo
    acm-sim calibrate
"""

from __future__ import annotations

import argparse
import json
import math
import os
import signal
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from acm_corner_modules.corner_module import Fault
from acm_vehicle_model.corners import CORNERS, Corner
from acm_vehicle_model.params import ParameterError, VehicleParams, load
from driver_scenarios import manoeuvres
from yaw_controller.controllers import CONTROLLERS
from yaw_controller.gains import Design

from .inprocess import RunConfig, Swap, simulate
from .launcher import (
    SAFE_DDS_ENV,
    Graph,
    LaunchError,
    NodeSpec,
    domain_id,
    ros_environment,
    wait_for,
)
from .results import RunResult

if TYPE_CHECKING:
    from .supervisor import Supervisor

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
    p.add_argument("--controller", choices=("none", *CONTROLLERS), default="none",
                   help="yaw controller active from the start")
    p.add_argument("--swap-at", type=_event("--swap-at", need_name=True), action="append",
                   default=[], metavar="T:NAME",
                   help="hot-standby swap to controller NAME at sim time T (repeatable)")
    p.add_argument("--design", type=Path, help="design file from `acm-sim design`")
    p.add_argument("--fault", type=_fault, action="append", default=[],
                   metavar="T:CORNER:KIND[:VALUE]",
                   help="actuator fault from sim time T: stuck, free, offset:RAD, "
                        "reduced_rate:FACTOR (repeatable)")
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
    run.add_argument("--bag", type=Path,
                     help="record every topic to this rosbag2 directory (default: the run's "
                          "directory/bag)")
    run.add_argument("--no-bag", action="store_true", help="do not record")
    run.add_argument("--bag-storage", choices=("mcap", "sqlite3"), default="mcap")
    run.add_argument("--noop", action="store_true",
                     help="middleware ceiling: every node sends its messages with the model "
                          "and the control law replaced by constants (see acm-sim bench)")
    run.add_argument("--rtf", type=_positive("--rtf"),
                     help="pace the graph to at most RTF x real time (default: flat out)")
    run.add_argument("--kill-at", type=_event("--kill-at", need_name=False), action="append",
                     default=[], metavar="T[:NAME]",
                     help="SIGKILL controller NAME (default: the active one) at sim time T")
    run.add_argument("--start-at", type=_event("--start-at", need_name=True), action="append",
                     default=[], metavar="T:NAME",
                     help="start controller NAME as a new process at sim time T (it takes over)")
    sim = sub.add_parser("simulate", help="run the same configuration in-process")
    _add_run_options(sim)
    demo = sub.add_parser("demo", help="lane change on dry and ice through the graph")
    demo.add_argument("--out", type=Path, default=DEFAULT_OUT)
    demo.add_argument("--json", action="store_true")
    sub.add_parser("calibrate", help="solve the tire load factor for the thesis's Kr")
    swap = sub.add_parser("swap-controller", help="activate controller NAME in a running graph")
    swap.add_argument("name", choices=CONTROLLERS)
    swap.add_argument("--domain-id", type=int, required=True, help="the run's ROS_DOMAIN_ID")
    ev = sub.add_parser("evaluate", help="the thesis's four-run evaluation (section 7.4)")
    ev.add_argument("--out", type=Path, default=DEFAULT_OUT)
    ev.add_argument("--json", action="store_true")
    ev.add_argument("--inprocess", action="store_true",
                    help="nonlinear runs in-process instead of through the graph")
    soak = sub.add_parser("soak", help="long graph run: memory and step rate over time")
    soak.add_argument("--sim-time", type=_positive("--sim-time"), default=3600.0,
                      help="sim time [s] (default: one hour)")
    soak.add_argument("--controller", choices=("none", *CONTROLLERS), default="lqg")
    soak.add_argument("--out", type=Path, default=DEFAULT_OUT)
    soak.add_argument("--json", action="store_true")
    bench = sub.add_parser("bench", help="performance: graph, ceiling, in-process, batch, "
                                         "controller step (one invocation)")
    bench.add_argument("--json", action="store_true")
    bench.add_argument("--smoke", action="store_true",
                       help="every part once at a tiny size (checks the command, not speed)")
    bench.add_argument("--out", type=Path, default=DEFAULT_OUT / "bench")
    des = sub.add_parser("design", help="write the design figures and the design file")
    des.add_argument("--out", type=Path, default=DEFAULT_OUT / "design")
    return parser


def _fault(text: str) -> tuple[Corner, Fault]:
    head, _, rest = text.partition(":")
    corner, _, kind = rest.partition(":")
    try:
        return Corner.parse(corner), Fault.parse(f"{kind}@{head}")
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"--fault {text}: {exc}") from None


def _event(flag: str, *, need_name: bool) -> Any:
    def parse(text: str) -> tuple[float, str | None]:
        head, _, name = text.partition(":")
        try:
            t = float(head)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{flag}: {text!r} is not T[:NAME]") from None
        if not math.isfinite(t) or t < 0.0:
            raise argparse.ArgumentTypeError(f"{flag}: time must be >= 0 s, got {head}")
        if name and name not in CONTROLLERS:
            raise argparse.ArgumentTypeError(
                f"{flag}: unknown controller {name!r}; choose one of {', '.join(CONTROLLERS)}")
        if need_name and not name:
            raise argparse.ArgumentTypeError(f"{flag}: expected T:NAME, got {text!r}")
        return t, name or None
    return parse


def configure(args: argparse.Namespace) -> RunConfig:
    manoeuvre = manoeuvres.get(args.scenario)
    params: VehicleParams = load(args.vehicle).with_overrides(
        mu=args.mu,
        speed=None if args.speed_kmh is None else args.speed_kmh / 3.6,
        exchange_rate=args.rate,
    )
    if not math.isfinite(args.gyro_noise) or args.gyro_noise < 0.0:
        raise ParameterError(f"--gyro-noise: must be >= 0 rad/s, got {args.gyro_noise}")
    gains = Design.load(args.design) if args.design is not None else None
    return RunConfig(params, manoeuvre, args.duration or manoeuvre.duration,
                     gyro_noise_std=args.gyro_noise, noise_seed=args.seed,
                     controller=None if args.controller == "none" else args.controller,
                     swaps=tuple(Swap(t, name) for t, name in args.swap_at), design=gains,
                     faults=tuple(args.fault))


def node_specs(config: RunConfig, args: argparse.Namespace, result_file: Path) -> list[NodeSpec]:
    p = config.params
    # No use_sim_time: every node stamps from the exchange step, none reads its ROS clock, so
    # none needs a /clock subscription (one delivery per node and step saved).
    common: dict[str, object] = {
        "noop": bool(getattr(args, "noop", False)),
        "mu": p.environment.friction_coefficient,
        "speed": p.simulation.speed,
        "exchange_rate": p.simulation.exchange_rate,
    }
    if args.vehicle is not None:
        common["vehicle_file"] = str(args.vehicle.resolve())
    with_controller = bool(config.controllers) or bool(getattr(args, "start_at", []))
    faults = {corner: fault for corner, fault in config.faults}
    corners = [NodeSpec(f"corner_{c.label}", "acm_corner_modules", "corner_module",
                        {**common, "corner": c.label,
                         "wait_for_rear_command": with_controller and not c.is_front,
                         "fault": _fault_param(faults.get(c))})
               for c in CORNERS]
    controllers = [controller_spec(name, config, args, common,
                                   "active" if name == config.controller else "inactive")
                   for name in config.controllers]
    driver = NodeSpec("driver", "driver_scenarios", "driver",
                      {**common, "scenario": config.manoeuvre.name})
    chassis = NodeSpec("chassis", "acm_vehicle_sim", "chassis", {
        **common,
        "scenario": config.manoeuvre.name,
        "duration": config.duration,
        "result_file": str(result_file),
        "gyro_noise_std": config.gyro_noise_std,
        "noise_seed": config.noise_seed,
        "real_time_factor": getattr(args, "rtf", None) or 0.0,
        "expected_nodes": [s.name for s in (*corners, driver, *controllers)],
    })
    return [*corners, driver, *controllers, chassis]


def _fault_param(fault: Fault | None) -> str:
    if fault is None:
        return "none"
    value = f":{fault.value!r}" if fault.kind.value in ("offset", "reduced_rate") else ""
    return f"{fault.kind.value}{value}@{fault.start!r}"


def recorder_spec(config: RunConfig, args: argparse.Namespace, bag: Path) -> NodeSpec:
    """The bag recorder; it creates the node ``recorder_ready`` once it has matched every
    publisher of step 0, and the chassis waits for that before it starts."""
    p = config.params
    parameters: dict[str, object] = {
        "bag_path": str(bag), "storage": getattr(args, "bag_storage", "mcap"),
        "ready_node": "recorder_ready", "scenario": config.manoeuvre.name,
        "mu": p.environment.friction_coefficient, "speed": p.simulation.speed,
        "exchange_rate": p.simulation.exchange_rate,
        "controller": config.controller or "none", "duration": config.duration,
    }
    if getattr(args, "vehicle", None) is not None:
        parameters["vehicle_file"] = str(args.vehicle.resolve())
    return NodeSpec("recorder", "bag_tools", "recorder", parameters)


def controller_spec(name: str, config: RunConfig, args: argparse.Namespace,
                    common: dict[str, object], initial_state: str) -> NodeSpec:
    parameters: dict[str, object] = {**common, "controller": name,
                                     "initial_state": initial_state}
    if getattr(args, "design", None) is not None:
        parameters["design_file"] = str(args.design.resolve())
    return NodeSpec(controller_node_name(name), "yaw_controller", "yaw_controller", parameters)


def controller_node_name(name: str) -> str:
    return f"yaw_{name}"


def run_graph(config: RunConfig, args: argparse.Namespace,
              monitor: Callable[[Graph], None] | None = None) -> RunResult:
    stamp = time.strftime("%Y%m%d-%H%M%S")
    mu = config.params.environment.friction_coefficient
    unique = time.monotonic_ns() % 1_000_000
    run_dir = args.out / "runs" / f"{stamp}-{config.manoeuvre.name}-mu{mu:g}-{unique:06d}"
    run_dir.mkdir(parents=True, exist_ok=True)
    result_file = run_dir / "result.npz"
    design_file = getattr(args, "design", None)
    if design_file is None and (config.controllers or getattr(args, "start_at", [])):
        # Designed once here, so every controller process starts without python-control.
        from yaw_controller.design import design as compute_design
        design_file = run_dir / "design.json"
        (config.design or compute_design(config.params)).save(design_file)
    args = argparse.Namespace(**{**vars(args), "design": design_file})
    specs = node_specs(config, args, result_file.resolve())
    bag = None
    if not getattr(args, "no_bag", True):
        bag = (args.bag or run_dir / "bag").resolve()
        specs.insert(0, recorder_spec(config, args, bag))
        specs[-1].parameters["expected_nodes"].append("recorder_ready")  # type: ignore[union-attr]
    script = Script.from_args(config, args)
    with domain_id(args.domain_id) as domain:
        env = ros_environment(domain)
        graph = Graph(run_dir, env)
        print(f"acm-sim: graph on ROS_DOMAIN_ID={domain}, logs in {run_dir}", file=sys.stderr,
              flush=True)
        supervisor = None
        try:
            if script.events:
                from .supervisor import Supervisor
                os.environ.update({k: env[k] for k in (*SAFE_DDS_ENV, "ROS_DOMAIN_ID")})
                supervisor = Supervisor(config.params.simulation.dt_ns)
            processes = [graph.start(s) for s in specs]
            chassis = processes[-1]
            if bag is not None:
                print(f"acm-sim: recording to {bag}", file=sys.stderr, flush=True)
            def tick() -> None:
                if supervisor is not None:
                    script.tick(supervisor, graph, config, args)
                if monitor is not None:
                    monitor(graph)

            def pause(seconds: float) -> None:
                if supervisor is None or not script.events:
                    time.sleep(seconds)
                else:  # wake at the next event's sim time, not up to 10 ms (many steps) late
                    supervisor.wait_until(script.events[0][0], seconds)

            wait_for(graph, chassis, timeout=args.timeout, tick=tick,
                     expendable=script.expendable, pause=pause)
        finally:
            graph.stop()
            if supervisor is not None:
                supervisor.close()
    data = np.load(result_file)
    rear = np.zeros((0, 2))
    if supervisor is not None and supervisor.rear_commands:
        rear = np.asarray(supervisor.rear_commands, dtype=np.float64)
    return RunResult(series=data["series"], digest=str(data["digest"]),
                     wall_time_s=_wall_time(chassis.log_path), scenario=config.manoeuvre.name,
                     mode="graph", params=config.params,
                     mu=config.params.environment.friction_coefficient,
                     speed=config.params.simulation.speed,
                     rate_hz=config.params.simulation.exchange_rate,
                     controller=config.controller, events=script.log, rear_commands=rear,
                     bag=bag)


@dataclass
class Script:
    """Scripted controller events of a graph run, executed as sim time passes them."""

    events: list[tuple[float, str, str | None]]  # (sim time, action, controller)
    active: str | None
    expendable: set[str] = field(default_factory=set)
    log: list[dict[str, Any]] = field(default_factory=list)

    @classmethod
    def from_args(cls, config: RunConfig, args: argparse.Namespace) -> Script:
        events = [(s.time, "swap", s.controller) for s in config.swaps]
        events += [(t, "kill", name) for t, name in getattr(args, "kill_at", [])]
        events += [(t, "start", name) for t, name in getattr(args, "start_at", [])]
        script = cls(sorted(events, key=lambda e: e[0]), config.controller)
        script.expendable = {controller_node_name(n) for _, a, n in events if a == "kill" and n}
        if any(a == "kill" and n is None for _, a, n in events):
            script.expendable |= {controller_node_name(n) for n in CONTROLLERS}
        return script

    def tick(self, supervisor: Supervisor, graph: Graph, config: RunConfig,
             args: argparse.Namespace) -> None:
        while self.events and supervisor.sim_time >= self.events[0][0]:
            t, action, name = self.events.pop(0)
            sim = supervisor.sim_time
            if action == "swap":
                assert name is not None
                old = None if self.active is None else controller_node_name(self.active)
                supervisor.swap(old, controller_node_name(name))
                self.active = name
            elif action == "kill":
                victim = name or self.active
                if victim is None:
                    raise LaunchError(f"--kill-at {t:g}: no controller is active")
                process = graph.find(controller_node_name(victim))
                os.killpg(process.popen.pid, signal.SIGKILL)
                if victim == self.active:
                    self.active = None
                name = victim
            else:
                assert name is not None
                common = node_specs(config, args, Path(os.devnull))[0].parameters
                common = {k: v for k, v in common.items()
                          if k not in ("corner", "wait_for_rear_command")}
                graph.start(controller_spec(name, config, args, common, "active"))
                self.active = name
            self.log.append({"action": action, "controller": name, "at_s": t,
                             "sim_time_s": round(sim, 6), "wall": time.time()})
            print(f"acm-sim: {action} {name} at sim t = {sim:.3f} s", file=sys.stderr,
                  flush=True)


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
        ("linear demand peak F/R",
         "{front:.3f} / {rear:.3f}".format(**summary["linear_demand_peak"])),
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


def _terminate(signum: int, _frame: object) -> None:
    raise KeyboardInterrupt  # SIGTERM stops the graph the way Ctrl-C does (finally: stop all)


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    signal.signal(signal.SIGTERM, _terminate)
    try:
        if args.command == "calibrate":
            return calibrate()
        if args.command == "demo":
            return demo(args)
        if args.command == "swap-controller":
            return swap_controller(args)
        if args.command == "evaluate":
            from .evaluation import evaluate
            return evaluate(args)
        if args.command == "soak":
            from .soak import soak
            return soak(args)
        if args.command == "bench":
            from .bench import bench
            return bench(args)
        if args.command == "design":
            from .evaluation import write_design
            for line in write_design(load(), args.out):
                print(line)
            return 0
        config = configure(args)
        result = run_graph(config, args) if args.command == "run" else simulate(config)
        if getattr(args, "noop", False):  # nothing was simulated: only the exchange rate
            rate = config.steps / result.wall_time_s
            print(json.dumps({"mode": "graph-noop", "steps": config.steps,
                              "wall_time_s": result.wall_time_s, "steps_per_s": rate})
                  if args.json else f"noop graph: {config.steps} steps in "
                  f"{result.wall_time_s:.3f} s, {rate:.0f} steps/s")
            return 0
        print_summary(result.summarize(), args.json)
        return 0
    except (ParameterError, ValueError, LaunchError) as exc:
        print(f"acm-sim: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("acm-sim: interrupted; all nodes stopped", file=sys.stderr)
        return 130


def swap_controller(args: argparse.Namespace) -> int:
    """Hot swap in a running graph (`acm-sim run` prints its domain id at start)."""
    from .supervisor import Supervisor

    os.environ.update({k: v for k, v in ros_environment(args.domain_id).items()
                       if k in (*SAFE_DDS_ENV, "ROS_DOMAIN_ID")})
    supervisor = Supervisor(load().simulation.dt_ns)
    try:
        deadline = time.monotonic() + 5.0
        while not supervisor.announcements and time.monotonic() < deadline:
            time.sleep(0.05)
        current = supervisor.announcements[-1][2] if supervisor.announcements else "none"
        new = controller_node_name(args.name)
        if current == new:
            print(f"{new} is already active")
            return 0
        supervisor.swap(None if current == "none" else current, new)
        print(f"swapped {current} -> {new} at sim t = {supervisor.sim_time:.3f} s")
        return 0
    finally:
        supervisor.close()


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
    bags = []
    for mu in (0.7, 0.07):
        run_args = build_parser().parse_args(
            ["run", "lane_change", "--mu", str(mu), "--out", str(args.out)])
        config = configure(run_args)
        print(f"== lane change at 90 km/h, mu = {mu:g}, through the node graph ==", flush=True)
        result = run_graph(config, run_args)
        summary = result.summarize()
        print_summary(summary, as_json=False)
        summaries.append(summary)
        bags.append(result.bag)
    report = write_bag_report([b for b in bags if b is not None], args.out / "demo_report")
    if args.json:
        print(json.dumps(summaries))
    print(f"report: {report}")
    return 0


def write_bag_report(bags: list[Path], out: Path) -> Path:
    """The thesis's figures and the metrics table from the runs' bags (bag_tools)."""
    from bag_tools.report import write_report

    out.mkdir(parents=True, exist_ok=True)
    markdown, _ = write_report(bags, out)
    return markdown


if __name__ == "__main__":
    raise SystemExit(main())
