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
import contextlib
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

from acm_corner_modules.corner_module import CornerModule, Fault
from acm_vehicle_model.corners import CORNERS, Corner
from acm_vehicle_model.params import ParameterError, VehicleParams, load
from acm_vehicle_model.protocol import contract
from acm_vehicle_model.results import RunResult
from acm_vehicle_model.series import N_COLUMNS
from driver_scenarios import manoeuvres
from yaw_controller.controllers import CONTROLLERS
from yaw_controller.gains import Design

from .inprocess import RunConfig, Swap, activations, schedules, simulate
from .launcher import (
    DOMAIN_ID_RANGE,
    SAFE_DDS_ENV,
    Graph,
    LaunchError,
    NodeSpec,
    Process,
    domain_id,
    last_error,
    new_run_id,
    parse_progress,
    progress_line,
    read_fallbacks,
    remove_orphan_shm,
    ros_environment,
    shm_cleaned,
    wait_for,
)

if TYPE_CHECKING:
    from .supervisor import Supervisor

DEFAULT_OUT = Path("out")
# Largest run: its recorded series (N_COLUMNS float64 per step, held by the chassis and the
# in-process engine) stays within this; longer runs are refused before anything starts.
MAX_SERIES_BYTES = 2 * 2**30
MAX_STEPS = MAX_SERIES_BYTES // (8 * N_COLUMNS)
# Ranges of the options the vehicle schema does not check (it checks --mu, --speed-kmh,
# --rate). Documented in README "Options and their ranges".
GYRO_NOISE_MAX = 1.0  # rad/s
TIMEOUT_MAX = 1e6  # s wall
RTF_MAX = 1e4
EVENT_TIME_MAX = 1e7  # s sim (every event must also lie within the run)


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> Any:  # one line, exit 2 (argparse prints usage first)
        print(f"acm-sim: error: {message}", file=sys.stderr)
        raise SystemExit(2)


def _number(name: str, lo: float, hi: float, *, lo_open: bool = True) -> Any:
    """A float option in (lo, hi] (or [lo, hi] with ``lo_open=False``)."""
    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name}: {text!r} is not a number") from None
        below = value <= lo if lo_open else value < lo
        if not math.isfinite(value) or below or value > hi:
            interval = (f"> {lo:g}" if math.isinf(hi) and lo_open
                        else f"in {'(' if lo_open else '['}{lo:g}, {hi:g}]")
            raise argparse.ArgumentTypeError(f"{name}: must be a finite number {interval}, "
                                             f"got {text}")
        return value
    return parse


def _positive(name: str) -> Any:
    return _number(name, 0.0, math.inf)


def _integer(name: str, lo: int, hi: int) -> Any:
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name}: {text!r} is not an integer") from None
        if not lo <= value <= hi:
            raise argparse.ArgumentTypeError(f"{name}: must be in {lo}..{hi}, got {text}")
        return value
    return parse


def _add_run_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("scenario", help=f"one of: {', '.join(manoeuvres.SCENARIOS)}")
    p.add_argument("--mu", type=_positive("--mu"), help="friction coefficient (dry 0.7, ice 0.07)")
    p.add_argument("--speed-kmh", type=_positive("--speed-kmh"), help="forward speed [km/h]")
    p.add_argument("--rate", type=_positive("--rate"), help="exchange rate [Hz] (default 200)")
    p.add_argument("--duration", type=_positive("--duration"), help="sim time [s]")
    p.add_argument("--vehicle", type=Path, help="vehicle parameter file (default: packaged V70)")
    p.add_argument("--gyro-noise", type=_number("--gyro-noise", 0.0, GYRO_NOISE_MAX,
                                                lo_open=False),
                   default=0.0, help="gyro noise std [rad/s]")
    p.add_argument("--seed", type=_integer("--seed", 0, 2**63 - 1), default=0,
                   help="seed of the gyro noise")
    p.add_argument("--controller", choices=("none", *CONTROLLERS), default="none",
                   help="yaw controller active from the start")
    p.add_argument("--swap-at", type=_event("--swap-at", need_name=True), action="append",
                   default=[], metavar="T:NAME",
                   help="hot-standby swap to controller NAME at sim time T (repeatable)")
    p.add_argument("--standby", choices=CONTROLLERS, action="append", default=[],
                   help="run controller NAME as a hot standby (inactive; `acm-sim "
                        "swap-controller NAME` activates it) (repeatable)")
    p.add_argument("--design", type=Path, help="design file from `acm-sim design`")
    p.add_argument("--fault", type=_fault, action="append", default=[],
                   metavar="T:CORNER:KIND[:VALUE]",
                   help="actuator fault from sim time T: stuck, free, offset:RAD, "
                        "reduced_rate:FACTOR (repeatable)")
    p.add_argument("--json", action="store_true", help="print one JSON object")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="acm-sim", description=__doc__,
                     formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    run = sub.add_parser("run", help="run through the ROS 2 node graph (one process per node)")
    _add_run_options(run)
    run.add_argument("--out", type=Path, default=DEFAULT_OUT, help="output root (logs, results)")
    run.add_argument("--domain-id", type=_integer("--domain-id", DOMAIN_ID_RANGE.start,
                                                  DOMAIN_ID_RANGE.stop - 1),
                     help="ROS_DOMAIN_ID (default: a free one); refused if another run holds it")
    run.add_argument("--timeout", type=_number("--timeout", 0.0, TIMEOUT_MAX), default=600.0,
                     help="wall-time limit [s]")
    run.add_argument("--bag", type=Path,
                     help="record every topic to this rosbag2 directory (default: the run's "
                          "directory/bag)")
    run.add_argument("--no-bag", action="store_true", help="do not record")
    run.add_argument("--bag-storage", choices=("mcap", "sqlite3"), default="mcap")
    run.add_argument("--noop", action="store_true",
                     help="middleware ceiling: every node sends its messages with the model "
                          "and the control law replaced by constants (see acm-sim bench)")
    run.add_argument("--rtf", type=_number("--rtf", 0.0, RTF_MAX),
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
    swap.add_argument("--domain-id", type=_integer("--domain-id", DOMAIN_ID_RANGE.start,
                                                   DOMAIN_ID_RANGE.stop - 1),
                      required=True, help="the run's ROS_DOMAIN_ID")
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
        if not math.isfinite(t) or not 0.0 <= t <= EVENT_TIME_MAX:
            raise argparse.ArgumentTypeError(f"{flag}: time must be in [0, {EVENT_TIME_MAX:g}] "
                                             f"s, got {head}")
        if name and name not in CONTROLLERS:
            raise argparse.ArgumentTypeError(
                f"{flag}: unknown controller {name!r}; choose one of {', '.join(CONTROLLERS)}")
        if need_name and not name:
            raise argparse.ArgumentTypeError(f"{flag}: expected T:NAME, got {text!r}")
        return t, name or None
    return parse


def configure(args: argparse.Namespace) -> RunConfig:
    """The run's configuration, every value checked (ParameterError naming the option)."""
    manoeuvre = manoeuvres.get(args.scenario)
    params: VehicleParams = load(args.vehicle).with_overrides(
        mu=args.mu,
        speed=None if args.speed_kmh is None else args.speed_kmh / 3.6,
        exchange_rate=args.rate,
    )
    duration = args.duration or manoeuvre.duration
    check_run_length("--duration", duration, params)
    gains = Design.load(args.design) if args.design is not None else None
    faults = tuple(args.fault)
    for corner, fault in faults:  # the corner module's own check (offset within range)
        try:
            CornerModule(params, corner).set_fault(fault)
        except ValueError as exc:
            raise ParameterError(f"--fault {corner.label}: {exc}") from None
    for flag, times in (("--swap-at", [t for t, _ in args.swap_at]),
                        ("--fault", [f.start for _, f in faults]),
                        ("--kill-at", [t for t, _ in getattr(args, "kill_at", [])]),
                        ("--start-at", [t for t, _ in getattr(args, "start_at", [])])):
        late = [t for t in times if t > duration]
        if late:
            raise ParameterError(f"{flag}: time {late[0]:g} s is after the end of the run "
                                 f"({duration:g} s)")
    return RunConfig(params, manoeuvre, duration,
                     gyro_noise_std=args.gyro_noise, noise_seed=args.seed,
                     controller=None if args.controller == "none" else args.controller,
                     swaps=tuple(Swap(t, name) for t, name in args.swap_at), design=gains,
                     faults=faults, standby=tuple(args.standby))


def check_run_length(flag: str, duration: float, params: VehicleParams) -> None:
    """At least one exchange step; at most MAX_STEPS (the series' memory bound)."""
    dt = params.simulation.dt
    ratio = duration / dt
    steps = round(ratio) if ratio <= MAX_STEPS else MAX_STEPS + 1
    if steps < 1:
        raise ParameterError(f"{flag}: {duration:g} s is shorter than one exchange step "
                             f"(dt = {dt:g} s)")
    if steps > MAX_STEPS:
        raise ParameterError(
            f"{flag}: {duration:g} s is {ratio:.3g} steps at {1 / dt:g} Hz; a run records its "
            f"series in memory and is limited to {MAX_STEPS} steps "
            f"({MAX_STEPS * dt:.0f} s at this rate, {MAX_SERIES_BYTES >> 30} GiB)")


def common_params(config: RunConfig, args: argparse.Namespace) -> dict[str, object]:
    """The parameters every node of the run gets."""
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
    return common


def node_specs(config: RunConfig, args: argparse.Namespace, result_file: Path) -> list[NodeSpec]:
    common = common_params(config, args)
    with_controller = bool(config.controllers) or bool(getattr(args, "start_at", []))
    faults = {corner: fault for corner, fault in config.faults}
    rear: dict[str, object] = {"wait_for_rear_command": with_controller,
                               "rear_command_from_step": rear_command_from_step(config)}
    corners = [NodeSpec(f"corner_{c.label}", "acm_corner_modules", "corner_module",
                        {**common, "corner": c.label, **({} if c.is_front else rear),
                         "fault": _fault_param(faults.get(c))})
               for c in CORNERS]
    schedule = schedules(config)
    controllers = [controller_spec(name, config, args, common,
                                   "active" if name == config.controller else "inactive",
                                   schedule=schedule[name])
                   for name in config.controllers]
    driver = NodeSpec("driver", "driver_scenarios", "driver",
                      {**common, "scenario": config.manoeuvre.name})
    answering = [s.name for s in (*corners, driver, *controllers)]
    chassis = NodeSpec("chassis", "acm_vehicle_sim", "chassis", {
        **common,
        "scenario": config.manoeuvre.name,
        "duration": config.duration,
        "result_file": str(result_file),
        "gyro_noise_std": config.gyro_noise_std,
        "noise_seed": config.noise_seed,
        "real_time_factor": getattr(args, "rtf", None) or 0.0,
        "expected_nodes": list(answering),
        "ready_nodes": answering,
    })
    return [*corners, driver, *controllers, chassis]


def rear_command_from_step(config: RunConfig) -> int:
    """The first step whose rear-corner answer waits for a rear command (the corner node's
    ``rear_command_from_step``): 1 with a controller active from step 0, k + 1 for the first
    one scheduled at step k, -1 (from the first command) for one a shell or --start-at
    brings."""
    first = activations(config)
    return first[0][0] + 1 if first else -1


def _fault_param(fault: Fault | None) -> str:
    if fault is None:
        return "none"
    value = f":{fault.value!r}" if fault.kind.value in ("offset", "reduced_rate") else ""
    return f"{fault.kind.value}{value}@{fault.start!r}"


def step_topics(config: RunConfig, script: Script | None = None) -> list[str]:
    """The topics that carry exactly one message per exchange step in this run."""
    names = contract.per_step_topics()
    if script is None or not any(action != "swap" for _, action, _ in script.events):
        names += [contract.controller_signals(controller_node_name(n)).name
                  for n in config.controllers]
        if config.controller is not None:
            names.append(contract.REAR_STEER_CMD.name)
    return names


def recorder_spec(config: RunConfig, args: argparse.Namespace, bag: Path,
                  script: Script | None = None) -> NodeSpec:
    """The bag recorder; it creates the node ``recorder_ready`` once it has matched every
    publisher of step 0, and the chassis waits for that before it starts. It knows how
    many messages each per-step topic must end with (``expected_steps``)."""
    p = config.params
    parameters: dict[str, object] = {
        "bag_path": str(bag), "storage": getattr(args, "bag_storage", "mcap"),
        "ready_node": "recorder_ready", "scenario": config.manoeuvre.name,
        "mu": p.environment.friction_coefficient, "speed": p.simulation.speed,
        "exchange_rate": p.simulation.exchange_rate,
        "controller": config.controller or "none", "duration": config.duration,
        "expected_steps": config.steps + 1, "expected_topics": step_topics(config, script),
    }
    if getattr(args, "vehicle", None) is not None:
        parameters["vehicle_file"] = str(args.vehicle.resolve())
    return NodeSpec("recorder", "bag_tools", "recorder", parameters)


def controller_spec(name: str, config: RunConfig, args: argparse.Namespace,
                    common: dict[str, object], initial_state: str, *,
                    schedule: Sequence[str] = (), join: bool = False) -> NodeSpec:
    parameters: dict[str, object] = {**common, "controller": name,
                                     "initial_state": initial_state, "join": join}
    if schedule:
        parameters["schedule"] = list(schedule)
    if getattr(args, "design", None) is not None:
        parameters["design_file"] = str(args.design.resolve())
    return NodeSpec(controller_node_name(name), "yaw_controller", "yaw_controller", parameters)


def controller_node_name(name: str) -> str:
    return f"yaw_{name}"


def _run_dir(out: Path, config: RunConfig) -> Path:
    """A new directory for the run's logs, result and bag (checked writable up front)."""
    stamp = time.strftime("%Y%m%d-%H%M%S")
    mu = config.params.environment.friction_coefficient
    unique = time.monotonic_ns() % 1_000_000
    run_dir = out / "runs" / f"{stamp}-{config.manoeuvre.name}-mu{mu:g}-{unique:06d}"
    return writable_dir(run_dir)


def run_graph(config: RunConfig, args: argparse.Namespace,
              monitor: Callable[[Graph], None] | None = None) -> RunResult:
    """Run ``config`` through the node graph. Everything that can be checked is checked
    before a node starts; the result reports every wall-clock fallback (``degraded`` lists
    those no --kill-at scripted: the numbers are then not reproducible)."""
    script = Script.from_args(config, args)
    bag = None
    if not getattr(args, "no_bag", True) and args.bag is not None:
        bag = args.bag.resolve()
        if bag.exists():
            raise LaunchError(f"--bag {args.bag}: exists already (a bag is never overwritten)")
    run_id = new_run_id()
    deaths: list[dict[str, Any]] = []
    with domain_id(args.domain_id) as domain:  # first: a held domain is refused (exit 6)
        run_dir = _run_dir(args.out, config)
        if not getattr(args, "no_bag", True) and bag is None:
            bag = (run_dir / "bag").resolve()
        result_file = run_dir / "result.npz"
        design_file = getattr(args, "design", None)
        if design_file is None and (config.controllers or getattr(args, "start_at", [])):
            # Designed once here, so every controller process starts without python-control.
            from yaw_controller.design import design as compute_design
            design_file = run_dir / "design.json"
            (config.design or compute_design(config.params)).save(design_file)
        args = argparse.Namespace(**{**vars(args), "design": design_file})
        specs = node_specs(config, args, result_file.resolve())
        if bag is not None:
            specs.insert(0, recorder_spec(config, args, bag, script))
            specs[-1].parameters["expected_nodes"].append(  # type: ignore[union-attr]
                "recorder_ready")
        env = ros_environment(domain, run_id=run_id, events_dir=run_dir)
        graph = Graph(run_dir, env)
        print(f"acm-sim: graph on ROS_DOMAIN_ID={domain} (enclave {contract.run_enclave(run_id)}"
              f"), logs in {run_dir}", file=sys.stderr, flush=True)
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
                if supervisor is None or not script.pending:
                    time.sleep(seconds)
                else:  # wake at the next event's sim time, not up to 10 ms (many steps) late
                    supervisor.wait_until(script.pending[0][0], seconds)

            def on_death(process: Process) -> None:
                code = process.popen.returncode
                if not _started(chassis):
                    raise LaunchError(f"node {process.spec.name!r} exited with code {code} "
                                      f"before the run started; its log:\n{process.tail()}",
                                      contract.EXIT_STOPPED)
                if process.spec.name == "recorder" and code == contract.EXIT_BAD_INPUT:
                    raise LaunchError(_unwritable_bag(process, bag))
                step = _sim_step(chassis, config)
                deaths.append({"step": step, "node": process.spec.name, "kind": "node_died",
                               "detail": f"exited with code {code}"})
                print(f"acm-sim: {process.spec.name} died (code {code}) at about step {step}; "
                      "the car drives on", file=sys.stderr, flush=True)

            try:
                wait_for(graph, chassis, timeout=args.timeout, tick=tick,
                         expendable=script.killed, survivable=_survivable, on_death=on_death,
                         pause=pause)
            except LaunchError as exc:
                if deaths and exc.exit_code > contract.EXIT_DEGRADED:
                    exc.exit_code = contract.EXIT_DEGRADED  # the lowest code wins
                raise
        finally:
            graph.stop()
            if supervisor is not None:
                supervisor.close()
            remove_orphan_shm(graph.started_at)  # the supervisor's too, now it is closed
    data = np.load(result_file)
    rear = np.zeros((0, 2))
    if supervisor is not None and supervisor.rear_commands:
        rear = np.asarray(supervisor.rear_commands, dtype=np.float64)
    fallbacks = [*read_fallbacks(run_dir), *deaths, *_bag_fallbacks(graph, bag)]
    fallbacks.sort(key=lambda e: (int(e["step"]), str(e["node"])))
    script.mark_scripted(fallbacks, config)
    return RunResult(series=data["series"], digest=str(data["digest"]),
                     wall_time_s=_wall_time(chassis.log_path), scenario=config.manoeuvre.name,
                     mode="graph", params=config.params,
                     mu=config.params.environment.friction_coefficient,
                     speed=config.params.simulation.speed,
                     rate_hz=config.params.simulation.exchange_rate,
                     controller=config.controller, front=config.front_commands(),
                     events=script.log, rear_commands=rear,
                     bag=bag, fallbacks=fallbacks)


def _survivable(process: Process) -> bool:
    """A controller or the recorder: the car drives on without them."""
    return process.spec.package in ("yaw_controller", "bag_tools")


def _unwritable_bag(recorder: Process, bag: Path | None) -> str:
    return (f"the recorder stopped (its bag cannot be written): {last_error(recorder)}; "
            f"what it flushed is kept: `bag-tools salvage {bag} --out DIR`")


def _started(chassis: Process) -> bool:
    """Whether the chassis has published step 0 (its log says so)."""
    chassis.log.flush()
    text = chassis.log_path.read_text(encoding="utf-8", errors="replace")
    return any(line.startswith("started:") for line in text.splitlines())


def _sim_step(chassis: Process, config: RunConfig) -> int:
    """The step the chassis reported last (its progress line, about once a second)."""
    line = progress_line(chassis.log_path)
    if line is None:
        return 0
    return round(parse_progress(line)["sim_t"] / config.params.simulation.dt)


def _bag_fallbacks(graph: Graph, bag: Path | None) -> list[dict[str, Any]]:
    """The recorder's losses: a killed recorder's bag is salvaged in place; a bag that
    misses messages (its metadata says so) is an event too."""
    if bag is None:
        return []
    try:
        recorder = graph.find("recorder")
    except KeyError:
        return []
    if recorder.popen.returncode == contract.EXIT_BAD_INPUT:  # e.g. the disk filled at close
        raise LaunchError(_unwritable_bag(recorder, bag))
    events: list[dict[str, Any]] = []
    from bag_tools.bag_reader import BagError, custom_data

    if not (bag / "metadata.yaml").is_file():
        from bag_tools.salvage import salvage

        try:
            report = salvage(bag, in_place=True)
            detail = (f"recorder exited with code {recorder.popen.returncode}; bag salvaged: "
                      f"{sum(report.counts.values())} messages kept")
        except BagError as exc:
            detail = f"recorder exited with code {recorder.popen.returncode}; salvage: {exc}"
        print(f"acm-sim: {detail}", file=sys.stderr, flush=True)
        events.append({"step": 0, "node": "recorder", "kind": "bag_salvaged", "detail": detail})
    try:
        data = custom_data(bag)
    except BagError:
        return events
    if data.get("acm.complete") == "false":
        missing = json.loads(data.get("acm.missing", "{}") or "{}")
        expected = int(data.get("acm.expected_steps", "0") or 0)
        first = min((expected - n for n in missing.values()), default=0)
        detail = "bag incomplete: " + ", ".join(f"{t} misses {n}" for t, n in missing.items())
        print(f"acm-sim: {detail}", file=sys.stderr, flush=True)
        events.append({"step": max(0, first), "node": "recorder", "kind": "bag_incomplete",
                       "detail": detail})
    return events


@dataclass
class Script:
    """Scripted controller events of a graph run. Swaps are scheduled in sim time inside the
    controllers (``schedules``); kills and starts are executed here as sim time passes
    them (their effect depends on wall time: a process dies or starts)."""

    events: list[tuple[float, str, str | None]]  # (sim time, action, controller)
    pending: list[tuple[float, str, str]] = field(default_factory=list)  # kills and starts
    killed: set[int] = field(default_factory=set)  # pids the script killed
    log: list[dict[str, Any]] = field(default_factory=list)

    @classmethod
    def from_args(cls, config: RunConfig, args: argparse.Namespace) -> Script:
        """The script, checked against the run before anything starts (LaunchError)."""
        events = [(s.time, "swap", s.controller) for s in config.swaps]
        events += [(t, "kill", name) for t, name in getattr(args, "kill_at", [])]
        events += [(t, "start", name) for t, name in getattr(args, "start_at", [])]
        events.sort(key=lambda e: e[0])
        script = cls(events)
        script.pending = script.check(config)
        dt = config.params.simulation.dt
        for step, name, _ in activations(config)[1 if config.controller else 0:]:
            t = next(t for t, a, n in events if a == "swap" and n == name
                     and config.params.simulation.step_at(t) == step)
            script.log.append({"action": "swap", "controller": name, "at_s": t,
                               "sim_time_s": round(step * dt, 9), "step": step})
        return script

    def check(self, config: RunConfig) -> list[tuple[float, str, str]]:
        """The kills and starts with the controller each acts on. Refused: a swap at step 0
        (that is --controller), two swaps at one step, a swap after a kill or a start (a swap
        is exact in sim time, they are not), a kill with no controller running, a start whose
        node name is taken or while another controller is active (two would command)."""
        running = set(config.controllers)
        active = config.controller
        sim = config.params.simulation
        out: list[tuple[float, str, str]] = []
        swap_steps: set[int] = set()
        for t, action, name in self.events:
            if action == "swap":
                step = sim.step_at(t)
                if step == 0:
                    raise LaunchError(f"--swap-at {t:g}:{name}: lands on step 0; use "
                                      f"--controller {name}")
                if name == active:
                    raise LaunchError(f"--swap-at {t:g}:{name}: {name} is already active then")
                if step in swap_steps:
                    raise LaunchError(f"--swap-at {t:g}:{name}: another swap lands on the same "
                                      f"step {step}")
                if out:
                    raise LaunchError(f"--swap-at {t:g}:{name}: after a --kill-at/--start-at; "
                                      "a swap is scheduled in sim time, a kill or a start "
                                      "happens in wall time: put swaps first")
                swap_steps.add(step)
                active = name
            elif action == "kill":
                victim = name or active
                if victim is None or victim not in running:
                    raise LaunchError(f"--kill-at {t:g}{':' + name if name else ''}: no "
                                      f"{'controller ' + name if name else 'active controller'}"
                                      f" is running then (--controller, --swap-at, --start-at)")
                running.discard(victim)
                if victim == active:
                    active = None
                out.append((t, "kill", victim))
            else:
                assert name is not None
                if name in running:
                    raise LaunchError(f"--start-at {t:g}:{name}: {controller_node_name(name)} "
                                      f"is still running then; --kill-at it first")
                if active is not None:
                    raise LaunchError(f"--start-at {t:g}:{name}: controller {active} is "
                                      f"active then; --kill-at it first")
                running.add(name)
                active = name
                out.append((t, "start", name))
        return out

    def mark_scripted(self, fallbacks: list[dict[str, Any]], config: RunConfig) -> None:
        """Set each fallback's ``scripted``: what a scripted kill explains is each rear
        corner's first command timeout from the step before the kill on; anything else is
        not scripted."""
        for event in fallbacks:
            event["scripted"] = False
        for t, action, _ in self.events:
            if action != "kill":
                continue
            step = config.params.simulation.step_at(t)
            for corner in ("corner_rl", "corner_rr"):
                first = next((e for e in fallbacks if e["node"] == corner and not e["scripted"]
                              and e["kind"] == "command_timeout" and int(e["step"]) >= step - 1),
                             None)
                if first is not None:
                    first["scripted"] = True

    def tick(self, supervisor: Supervisor, graph: Graph, config: RunConfig,
             args: argparse.Namespace) -> None:
        while self.pending and supervisor.sim_time >= self.pending[0][0]:
            t, action, name = self.pending.pop(0)
            sim = supervisor.sim_time
            if action == "kill":
                process = graph.find(controller_node_name(name))
                self.killed.add(process.popen.pid)
                with contextlib.suppress(ProcessLookupError):
                    os.killpg(process.popen.pid, signal.SIGKILL)
            else:
                graph.start(controller_spec(name, config, args, common_params(config, args),
                                            "active", join=True))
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
        ("controller", summary["controller"]),
        ("front steer peak", f"{summary['front_steer_peak_deg']:.4f} deg"),
        ("yaw-rate peak", f"{summary['yaw_rate_peak_deg_s']:.4f} deg/s"),
        ("RMS yaw-rate error", f"{summary['yaw_rate_error_rms_deg_s']:.4f} deg/s"),
        ("rear steer peak", f"{summary['rear_steer_peak_deg']:.4f} deg"),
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
    fallbacks = summary["wall_clock_fallbacks"]
    listed = "; ".join(f"step {e['step']} {e['node']} {e['kind']}"
                       f"{' (scripted)' if e.get('scripted') else ''}"
                       for e in fallbacks["first"])
    rtf = summary["sim_time_s"] / summary["wall_time_s"] if summary["wall_time_s"] else math.nan
    rows += [
        ("wall-clock fallbacks", f"{fallbacks['count']}" + (f": {listed}" if listed else "")),
        ("steps / sim time", f"{summary['steps']} / {summary['sim_time_s']:.3f} s"),
        ("wall time", f"{summary['wall_time_s']:.3f} s (real-time factor {rtf:.1f}x)"),
        ("digest", summary["digest"]),
    ]
    width = max(len(k) for k, _ in rows)
    for key, value in rows:
        print(f"{key:<{width}}  {value}")


def degraded_message(result: RunResult) -> str | None:
    """Why the run is not reproducible (unscripted wall-clock fallbacks), or None."""
    unscripted = [e for e in result.fallbacks if not e.get("scripted")]
    if not unscripted:
        return None
    first = unscripted[0]
    return (f"degraded: {len(unscripted)} wall-clock fallback(s) that no --kill-at scripted "
            f"(first: step {first['step']}, {first['node']}, {first['kind']}: "
            f"{first.get('detail', '')}); the run finished but its result is not "
            f"reproducible")


def _terminate(signum: int, _frame: object) -> None:
    raise KeyboardInterrupt  # SIGTERM stops the graph the way Ctrl-C does (finally: stop all)


def writable_dir(path: Path, flag: str = "--out") -> Path:
    """``path`` created if needed and checked writable before any work (LaunchError)."""
    try:
        path.mkdir(parents=True, exist_ok=True)
        probe = path / f".acm-sim-probe-{os.getpid()}"
        probe.write_bytes(b"")
        probe.unlink()
    except OSError as exc:
        raise LaunchError(f"{flag} {path}: cannot write there: {exc.strerror}") from None
    return path


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    signal.signal(signal.SIGTERM, _terminate)
    try:
        if args.command == "calibrate":
            return calibrate()
        if args.command == "swap-controller":
            return swap_controller(args)
        if args.command in ("demo", "evaluate", "soak", "bench", "design"):
            writable_dir(args.out)
        if args.command == "demo":
            return demo(args)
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
        message = degraded_message(result)
        if message is not None:
            print(f"acm-sim: {message}", file=sys.stderr)
            return contract.EXIT_DEGRADED
        return 0
    except LaunchError as exc:
        print(f"acm-sim: error: {exc}", file=sys.stderr)
        return exc.exit_code
    except (ParameterError, ValueError) as exc:
        print(f"acm-sim: error: {exc}", file=sys.stderr)
        return contract.EXIT_BAD_INPUT
    except OSError as exc:  # e.g. a disk that fills while results are written
        where = f"{exc.filename}: " if exc.filename else ""
        print(f"acm-sim: error: {where}{exc.strerror or exc}", file=sys.stderr)
        return contract.EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print("acm-sim: interrupted; all nodes stopped", file=sys.stderr)
        return contract.EXIT_INTERRUPTED


def swap_controller(args: argparse.Namespace) -> int:
    """Hot swap in a running graph (`acm-sim run` prints its domain id at start): activate
    the standby NAME (a controller node of the run, inactive). Without one it fails at once:
    a new process would start cold, which is what `--start-at` does."""
    from .supervisor import Supervisor

    os.environ.update({k: v for k, v in ros_environment(args.domain_id).items()
                       if k in (*SAFE_DDS_ENV, "ROS_DOMAIN_ID")})
    with shm_cleaned():  # its own participant's files, like a run's
        return _swap(args, Supervisor(load().simulation.dt_ns))


def _swap(args: argparse.Namespace, supervisor: Supervisor) -> int:
    try:
        new = controller_node_name(args.name)
        nodes = supervisor.wait_for_nodes({"chassis"}, timeout=5.0)
        if "chassis" not in nodes:
            raise LaunchError(f"no acm-sim run on ROS_DOMAIN_ID {args.domain_id} (no chassis "
                              f"node found)")
        # Each controller of the run, asked through its lifecycle service: services are
        # discovered with their endpoints, node names may come later.
        states = {}
        for name in sorted(controller_node_name(c) for c in CONTROLLERS):
            with contextlib.suppress(LaunchError):
                states[name] = supervisor.state(name, timeout=3.0 if name not in nodes else 10.0)
        if new not in states:
            controllers = sorted(states) or ["none"]
            raise LaunchError(
                f"no standby {new} in the run on ROS_DOMAIN_ID {args.domain_id} (controllers: "
                f"{', '.join(controllers)}); a hot swap needs one started with the run: "
                f"`acm-sim run ... --standby {args.name}` (then swap-controller) or "
                f"`--swap-at T:{args.name}` (scheduled)")
        current = next((n for n, state in states.items() if state == "active"), "none")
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
