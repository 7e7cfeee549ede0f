"""``acm-sim sweep``: the options turned into a plan (a grid, a spec file's sample, or the plan to
resume), its execution (``studies.execute``) and the outcome printed.
"""

from __future__ import annotations

import json
import math
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from acm_vehicle_model.params import ParameterError, load
from acm_vehicle_model.protocol import contract
from acm_vehicle_sim.studies.sweep.execute import (
    Outcome,
    connect,
    execute,
    interrupted_message,
    start,
)
from acm_vehicle_sim.studies.sweep.scenarios import Axes, expand, perturbed, sample
from acm_vehicle_sim.studies.sweep.tasks import DEFAULT_CHUNK, Plan, test_cases


def print_outcome(outcome: Outcome, as_json: bool, stream: Any = None) -> None:
    rtf = outcome.sim_time_s / outcome.wall_time_s if outcome.wall_time_s > 0 else math.inf
    doc = {"out": str(outcome.out), "rows": outcome.rows, "rows_run": outcome.ran,
           "wall_time_s": outcome.wall_time_s,
           "aggregate_real_time_factor": rtf, "files": [str(f) for f in outcome.files]}
    stream = stream or sys.stdout
    if as_json:
        print(json.dumps(doc), file=stream)
    else:
        done = "" if outcome.ran == outcome.rows else f" ({outcome.ran} run now)"
        print(f"sweep: {outcome.rows} rows{done} in {outcome.wall_time_s:.1f} s "
              f"({rtf:.0f}x real time aggregate); {outcome.out / 'summary.md'}", file=stream)


EXIT_INTERRUPTED = contract.EXIT_INTERRUPTED


GRID_OPTIONS = ("mu", "speed_kmh", "controller", "manoeuvre", "amplitude", "plant")


def _numbers(flag: str, items: Sequence[str]) -> list[float]:
    out = []
    for item in items:
        try:
            value = float(item)
        except ValueError:
            raise ParameterError(f"{flag}: {item!r} is not a number") from None
        out.append(value)
    return list(dict.fromkeys(out))


def _vary(text: str) -> tuple[str, list[float]]:
    key, eq, values = text.partition("=")
    if not eq:
        raise ParameterError(f"--vary {text}: expected KEY=V1,V2,...")
    items = [v.strip() for v in values.split(",") if v.strip()]
    if not items:
        raise ParameterError(f"--vary {key}: empty list of values")
    return key.strip(), _numbers(f"--vary {key}", items)


def plan_of(args: Any) -> Plan:
    """The sweep the options ask for, every value checked (ParameterError naming it)."""
    given = [k for k in GRID_OPTIONS if getattr(args, k) is not None] + (
        ["vary"] if args.vary else [])
    if args.spec is not None:
        if given:
            raise ParameterError(f"--spec: give --{given[0].replace('_', '-')} in the spec "
                                 "file, not on the command line")
        scenarios = sample(_spec_file(args.spec))
    else:
        perturbations = dict(_vary(v) for v in args.vary)
        axes = Axes(
            mu=_numbers("--mu", args.mu or ["0.7"]),
            speed_kmh=_numbers("--speed-kmh", args.speed_kmh or ["90"]),
            controller=list(dict.fromkeys(args.controller or ["none"])),
            manoeuvre=list(dict.fromkeys(args.manoeuvre or ["lane_change"])),
            amplitude=_numbers("--amplitude", args.amplitude) if args.amplitude else [None],
            plant=list(dict.fromkeys(args.plant or ["simple"])),
            perturbations=perturbations)
        scenarios = expand(axes)
    vehicle = None if args.vehicle is None else args.vehicle.resolve()
    params = load(vehicle)
    for s in dict.fromkeys((s.overrides, s.mu, s.speed) for s in scenarios):
        over, mu, speed = s  # the perturbed vehicle exists (cross-field checks)
        params.with_overrides(mu=mu, speed=speed).with_values(
            dict(perturbed(params, over)))
    if "multibody" in {s.plant for s in scenarios}:
        from acm_vehicle_model.multibody import layout

        layout(params)
    tests = test_cases(scenarios, args.test, quick=args.quick)
    return Plan(scenarios, tests, vehicle, args.chunk or DEFAULT_CHUNK)


def _spec_file(path: Path) -> Mapping[str, Any]:
    import yaml

    try:
        doc = yaml.safe_load(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise ParameterError(f"--spec {path}: cannot read ({exc.strerror})") from None
    except (yaml.YAMLError, UnicodeDecodeError) as exc:
        reason = " ".join(str(exc).split())
        raise ParameterError(f"--spec {path}: not a YAML file ({reason})") from None
    if not isinstance(doc, Mapping):
        raise ParameterError(f"--spec {path}: expected a mapping (n, seed, mu, ...)")
    return doc


def sweep_command(args: Any) -> int:
    """`acm-sim sweep`: plan (or the plan to resume), run, write; exit 2 on bad input."""
    if args.resume is not None:
        extra = [k for k in (*GRID_OPTIONS, "spec", "vehicle", "out", "chunk")
                 if getattr(args, k) is not None] + (["vary"] if args.vary else []) + (
            ["test"] if args.test else [])
        if extra:
            raise ParameterError(f"--resume: the sweep's plan is in {args.resume}; "
                                 f"--{extra[0].replace('_', '-')} cannot change it")
        out = args.resume
        plan = Plan.load(out / "plan.json")
    else:
        out = args.out or Path("out") / "sweep"
        plan = plan_of(args)
        if args.scheduler is not None:
            connect(args.scheduler).close()  # refused before anything is written
        start(out, plan)
    try:
        outcome = execute(out, plan, scheduler=args.scheduler, workers=args.workers)
    except KeyboardInterrupt:
        print(f"acm-sim sweep: {interrupted_message(out, plan)}", file=sys.stderr)
        return EXIT_INTERRUPTED
    print_outcome(outcome, args.json)
    return 0
