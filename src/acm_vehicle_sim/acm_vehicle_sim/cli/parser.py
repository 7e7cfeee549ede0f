"""``acm-sim``: run the ACM vehicle through the node graph or in-process.

    acm-sim run SCENARIO [--mu MU] [--speed-kmh V] [--rate HZ] [--duration S] [--json]
                         [--plant simple|multibody] [--controller none|p|lqg|MODULE:CLASS]
                         [--swap-at T:NAME ...] [--kill-at T[:NAME]] [--start-at T:NAME]
                         [--step-budget S] [--external-controller NODE]
    acm-sim simulate SCENARIO [same options; --swap-at only]
    acm-sim swap-controller NAME --domain-id N
    acm-sim evaluate [--plant simple|multibody] [--json] [--out DIR]
    acm-sim design [--plant simple|multibody] [--out DIR]
    acm-sim bench [--plant simple|multibody] [--smoke] [--json]
    acm-sim report-card [--plant P,...] [--controller C,...] [--mu MU,...] [--test T,...]
                        [--graph] [--quick] [--json] [--out DIR]
    acm-sim sweep [--mu L] [--speed-kmh L] [--controller L] [--manoeuvre L] [--plant L]
                  [--vary KEY=V1,V2 ...] [--spec FILE] [--test T,...] [--out DIR]
                  [--resume DIR] [--scheduler tcp://HOST:PORT] [--json]
    acm-sim demo
    acm-sim calibrate
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from acm_corner_modules.faults import Fault
from acm_vehicle_model.corners import Corner
from acm_vehicle_model.params import ParameterError, parse_override
from acm_vehicle_model.plant import PLANTS
from acm_vehicle_sim.graph.dds import DOMAIN_ID_RANGE
from acm_vehicle_sim.graph.options import DEFAULT_OUT
from driver_scenarios import manoeuvres
from yaw_controller import step_watchdog, user
from yaw_controller.controllers import CONTROLLERS

# Ranges of the options the vehicle schema does not check (it checks --mu, --speed-kmh,
# --rate). Documented in docs/usage.md#options-and-their-ranges.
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


def _add_plant_option(p: argparse.ArgumentParser) -> None:
    p.add_argument("--plant", choices=PLANTS, default="simple",
                   help="simple: the thesis's rigid body (ch. 5); multibody: the car in MuJoCo "
                        "(docs/multibody.md)")


def _add_run_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("scenario", help=f"one of: {', '.join(manoeuvres.SCENARIOS)}")
    _add_plant_option(p)
    p.add_argument("--mu", type=_positive("--mu"), help="friction coefficient (dry 0.7, ice 0.07)")
    p.add_argument("--speed-kmh", type=_positive("--speed-kmh"), help="forward speed [km/h]")
    p.add_argument("--rate", type=_positive("--rate"), help="exchange rate [Hz] (default 200)")
    p.add_argument("--duration", type=_positive("--duration"), help="sim time [s]")
    p.add_argument("--vehicle", type=Path, help="vehicle parameter file (default: packaged V70)")
    p.add_argument("--set", type=_override, action="append", default=[],
                   metavar="SECTION.FIELD=VALUE",
                   help="perturb one vehicle-file value (e.g. body.mass=1650; repeatable); "
                        "the controllers are designed on the unperturbed vehicle")
    p.add_argument("--gyro-noise", type=_number("--gyro-noise", 0.0, GYRO_NOISE_MAX,
                                                lo_open=False),
                   default=0.0, help="gyro noise std [rad/s]")
    p.add_argument("--seed", type=_integer("--seed", 0, 2**63 - 1), default=0,
                   help="seed of the gyro noise")
    p.add_argument("--controller", type=_controller("--controller", none=True), default="none",
                   metavar="none|" + "|".join(CONTROLLERS) + "|MODULE:CLASS",
                   help="yaw controller active from the start; MODULE:CLASS: your own "
                        "(docs/user_controllers.md)")
    p.add_argument("--bounded-reference", action="store_true",
                   help="every built-in controller tracks the friction-bounded yaw-rate reference "
                        "(|Ψ̇des| ≤ 0.85·μ̂·g/vx, docs/control.md#stability-control) instead of "
                        "the thesis's linear one; esc, tv and icc always do")
    p.add_argument("--swap-at", type=_event("--swap-at", need_name=True), action="append",
                   default=[], metavar="T:NAME",
                   help="hot-standby swap to controller NAME at sim time T (repeatable)")
    p.add_argument("--standby", type=_controller("--standby"), action="append", default=[],
                   metavar="NAME",
                   help="run controller NAME as a hot standby (inactive; `acm-sim "
                        "swap-controller NAME` activates it) (repeatable)")
    p.add_argument("--step-budget",
                   type=_number("--step-budget", 0.0, step_watchdog.MAX_BUDGET),
                   default=step_watchdog.DEFAULT_BUDGET, metavar="S",
                   help="user controllers: CPU time a step may take [s] (default "
                        f"{step_watchdog.DEFAULT_BUDGET:g}); a step over it, or waiting 50 ms, "
                        "is cut off and its command held")
    p.add_argument("--design", type=Path, help="design file from `acm-sim design`")
    p.add_argument("--fault", type=_fault, action="append", default=[],
                   metavar="T:CORNER:KIND[:VALUE]",
                   help="corner fault from sim time T: stuck, free, offset:RAD, "
                        "reduced_rate:FACTOR; with the full corner also dead, motor_failed, "
                        "brake_failed, brake_stuck (repeatable; docs/faults.md)")
    p.add_argument("--longitudinal", action="store_true",
                   help="the full corner: every wheel spins, drives and brakes, the speed is "
                        "free (held by the driver where the scenario has no pedals); on for "
                        "straight_braking and mu_split_braking (docs/corner.md)")
    p.add_argument("--no-abs", action="store_true",
                   help="the full corner without ABS (the wheels may lock)")
    p.add_argument("--no-traction-control", action="store_true",
                   help="the full corner without traction control (the wheels may spin)")
    p.add_argument("--course", type=Path, metavar="FILE",
                   help="closed-loop scenarios (iso3888_1, iso3888_2): drive this course file "
                        "instead of the built-in (docs/courses.md)")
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
    run.add_argument("--external-controller", metavar="NODE",
                     help="a controller process of your own (any language) joins the run as "
                          "node NODE: step 0 waits for it (docs/user_controllers.md)")
    sim = sub.add_parser("simulate", help="run the same configuration in-process")
    _add_run_options(sim)
    sim.add_argument("--find-max-speed", nargs="?", const="30:150", metavar="LO:HI",
                     help="closed-loop scenarios: bisect the entry speed over LO..HI km/h "
                          "(default 30:150) to 0.5 km/h for no cone hit (docs/courses.md)")
    demo = sub.add_parser("demo", help="lane change on dry and ice through the graph")
    demo.add_argument("--out", type=Path, default=DEFAULT_OUT)
    demo.add_argument("--json", action="store_true")
    sub.add_parser("calibrate", help="solve the tire load factor for the thesis's Kr")
    swap = sub.add_parser("swap-controller", help="activate controller NAME in a running graph")
    swap.add_argument("name", type=_controller("swap-controller"),
                      help="|".join(CONTROLLERS) + "|MODULE:CLASS")
    swap.add_argument("--domain-id", type=_integer("--domain-id", DOMAIN_ID_RANGE.start,
                                                   DOMAIN_ID_RANGE.stop - 1),
                      required=True, help="the run's ROS_DOMAIN_ID")
    ev = sub.add_parser("evaluate", help="the thesis's four-run evaluation (section 7.4)")
    ev.add_argument("--out", type=Path, default=DEFAULT_OUT)
    ev.add_argument("--json", action="store_true")
    ev.add_argument("--inprocess", action="store_true",
                    help="nonlinear runs in-process instead of through the graph")
    _add_plant_option(ev)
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
    bench.add_argument("--sweeps", action="store_true",
                       help="only the sweep figures (embedded and a local Dask cluster)")
    _add_plant_option(bench)
    card = sub.add_parser("report-card", help="every standard test for every controller: "
                                              "verdicts, values, figures, report.md")
    card.add_argument("--plant", type=_choices("--plant", PLANTS), default=["simple"])
    card.add_argument("--controller", type=_controllers("--controller"),
                      default=["none", *CONTROLLERS],
                      help="built-in names or a user class MODULE:CLASS (default: every "
                           "built-in)")
    card.add_argument("--mu", type=_numbers("--mu", 0.0, 2.0), default=[0.7, 0.07])
    card.add_argument("--test", type=_choices("--test", None), default=None,
                      help="tests to run (default: all; names in docs/standard_tests.md)")
    card.add_argument("--graph", action="store_true",
                      help="every run through the node graph, recorded (default: in-process)")
    card.add_argument("--quick", action="store_true", help="a reduced amplitude set (tests)")
    card.add_argument("--json", action="store_true")
    card.add_argument("--out", type=Path, default=DEFAULT_OUT / "report_card")
    sw = sub.add_parser("sweep", help="many in-process runs: a grid or a seeded sample over "
                                      "μ, speed, controller, manoeuvre, plant, perturbations "
                                      "(docs/sweeps.md)")
    sw.add_argument("--mu", type=_text_list, help="comma list (default 0.7)")
    sw.add_argument("--speed-kmh", type=_text_list, help="comma list [km/h] (default 90)")
    sw.add_argument("--controller", type=_text_list,
                    help=f"comma list of none, {', '.join(CONTROLLERS)} (default none)")
    sw.add_argument("--manoeuvre", type=_spec_list,
                    help="comma list of scenario specs, e.g. lane_change,step_steer:"
                         "amplitude=0.01,start=2 (default lane_change)")
    sw.add_argument("--amplitude", type=_text_list,
                    help="comma list [rad]: each manoeuvre's amplitude field set to each")
    sw.add_argument("--plant", type=_text_list, help="comma list of simple, multibody")
    sw.add_argument("--vary", action="append", default=[], metavar="KEY=V1,V2,...",
                    help="a perturbation list: KEY a vehicle-file field (body.mass, "
                         "body.inertia_zz, tire.cornering_stiffness_factor, "
                         "actuator_rear.time_constant, ...) or cg_shift [m forward] "
                         "(repeatable)")
    sw.add_argument("--spec", type=Path, metavar="FILE",
                    help="a seeded random sample instead of the grid (YAML: docs/sweeps.md)")
    sw.add_argument("--test", type=_choices("--test", None), default=[],
                    help="standard tests (report-card names) per μ × controller × plant × "
                         "perturbation, at their own speed")
    sw.add_argument("--quick", action="store_true", help="standard tests: reduced amplitudes")
    sw.add_argument("--vehicle", type=Path, help="nominal vehicle file (default: packaged)")
    sw.add_argument("--chunk", type=_integer("--chunk", 1, 100_000),
                    help=f"scenarios per task (default {256})")
    sw.add_argument("--out", type=Path, help="output directory (default out/sweep)")
    sw.add_argument("--resume", type=Path, metavar="DIR",
                    help="continue the interrupted sweep in DIR (no other sweep options)")
    sw.add_argument("--workers", type=_integer("--workers", 0, 1024),
                    help="local worker processes of one core each (0: this process alone; "
                         "default: one per core for 8+ chunks on 2 cores)")
    sw.add_argument("--scheduler", metavar="tcp://HOST:PORT",
                    help="run the tasks on this Dask scheduler's workers")
    sw.add_argument("--json", action="store_true")
    des = sub.add_parser("design", help="write the design figures and the design file")
    des.add_argument("--out", type=Path, default=DEFAULT_OUT / "design")
    _add_plant_option(des)
    return parser


def _comma_list(flag: str, one: Callable[[str], Any]) -> Any:
    """A comma list, each item parsed by ``one``, repeats dropped (in order); empty refused."""
    def parse(text: str) -> list[Any]:
        values = [one(v.strip()) for v in text.split(",") if v.strip()]
        if not values:
            raise argparse.ArgumentTypeError(f"{flag}: no value in {text!r}")
        return list(dict.fromkeys(values))
    return parse


def _choices(flag: str, allowed: Sequence[str] | None) -> Any:
    """A comma list of names from ``allowed`` (None: checked by the command)."""
    def one(name: str) -> str:
        if allowed is not None and name not in allowed:
            raise argparse.ArgumentTypeError(f"{flag}: {name} is not one of "
                                             f"{', '.join(allowed)}")
        return name
    return _comma_list(flag, one)


def _numbers(flag: str, lo: float, hi: float) -> Any:
    """A comma list of finite numbers in (lo, hi]."""
    return _comma_list(flag, _number(flag, lo, hi))


# Set by their own options (the design's dt and the reference follow them).
_NOT_SETTABLE = {"simulation": "--speed-kmh or --rate",
                 "environment.friction_coefficient": "--mu"}


def _override(text: str) -> tuple[str, float]:
    """``--set SECTION.FIELD=VALUE``: a field of the vehicle schema, its value in range."""
    try:
        path, value = parse_override(text)
    except ParameterError as exc:
        raise argparse.ArgumentTypeError(f"--set {exc}") from None
    for prefix, option in _NOT_SETTABLE.items():
        if path == prefix or path.startswith(prefix + "."):
            raise argparse.ArgumentTypeError(f"--set {path}: use {option}")
    return path, value


def _text_list(text: str) -> list[str]:
    """A comma list, each item checked by the command (so the message names the axis)."""
    items = [t.strip() for t in text.split(",") if t.strip()]
    if not items:
        raise argparse.ArgumentTypeError(f"empty list {text!r}")
    return items


def _spec_list(text: str) -> list[str]:
    """Comma-separated scenario specs, a spec's own KEY=VALUE items kept with it
    ("lane_change,step_steer:amplitude=0.01,start=2" is two specs)."""
    out: list[str] = []
    for item in _text_list(text):
        if "=" in item and ":" not in item and out and ":" in out[-1]:
            out[-1] += "," + item
        else:
            out.append(item)
    return out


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
        if name:
            _controller(flag)(name)
        if need_name and not name:
            raise argparse.ArgumentTypeError(f"{flag}: expected T:NAME, got {text!r}")
        return t, name or None
    return parse


def _controller(flag: str, *, none: bool = False) -> Any:
    """A controller name: a built-in one, or a user controller's ``package.module:Class``
    (its syntax checked here; importing it is ``check_user_controllers``'s)."""
    def parse(text: str) -> str:
        if text in CONTROLLERS or (none and text == "none"):
            return text
        if user.is_user_spec(text):
            try:
                return user.check_spec(text)
            except ValueError as exc:
                raise argparse.ArgumentTypeError(f"{flag}: {exc}") from None
        raise argparse.ArgumentTypeError(
            f"{flag}: unknown controller {text!r}; choose one of "
            f"{', '.join((*(['none'] if none else []), *CONTROLLERS))} or MODULE:CLASS")
    return parse


def _controllers(flag: str) -> Any:
    """A comma list of controllers (``_controller``'s names, ``none`` included)."""
    return _comma_list(flag, _controller(flag, none=True))
