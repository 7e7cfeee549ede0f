"""`acm-sim run` and `simulate`: the options turned into one checked configuration
(``configure``, ``run_options``), the run through the graph or in-process, its summary."""

from __future__ import annotations

import argparse
import dataclasses
import json
import re
import sys
from pathlib import Path
from typing import Any

from acm_corner_modules.corner_module import CornerModule
from acm_vehicle_model.params import ParameterError, VehicleParams, load
from acm_vehicle_model.protocol import contract
from acm_vehicle_sim.engine.inprocess import RunConfig, Swap, acts_on_torques, simulate
from acm_vehicle_sim.graph.options import RunOptions, check_run_length
from acm_vehicle_sim.graph.run import run_graph
from acm_vehicle_sim.studies.output import (
    degraded_message,
    fallback_counts,
    print_noop,
    print_summary,
)
from driver_scenarios import manoeuvres
from driver_scenarios.closed_loop import ClosedLoop
from yaw_controller import user
from yaw_controller.gains import Design


def user_controller_path() -> tuple[str, ...]:
    """Where a user controller's module is looked up first: the current directory (as
    `python -m` would), in-process and in the controller node alike."""
    return (str(Path.cwd()),)


def check_user_controllers(config: RunConfig) -> RunConfig:
    """Each user controller of ``config`` imported and constructed once, here, so that one
    that cannot be is refused before anything starts (UserControllerError: one line, exit
    2); the design they are given is then the run's (computed once)."""
    if not any(user.is_user_spec(n) for n in config.controllers):
        return config
    from yaw_controller.design_cache import stored_run_design

    gains = config.design or stored_run_design(config.params, config.controllers,
                                               free_speed=config.full_corner)
    for name in config.controllers:
        if user.is_user_spec(name):
            user.host(name, gains, config.params,
                      max_angle=config.params.actuator_rear.max_angle,
                      budget=config.step_budget, path=config.controller_path)
    return dataclasses.replace(config, design=gains)


def configure(args: argparse.Namespace) -> RunConfig:
    """The simulation `run` or `simulate` asks for, every value checked (ParameterError
    naming the option)."""
    manoeuvre = manoeuvres.get(args.scenario)
    if args.course is not None:
        if not isinstance(manoeuvre, ClosedLoop):
            raise ParameterError(f"--course: scenario {args.scenario!r} is not closed-loop; "
                                 "use iso3888_1 or iso3888_2")
        manoeuvre = dataclasses.replace(manoeuvre, course_file=str(args.course))
    nominal: VehicleParams = load(args.vehicle).with_overrides(
        mu=args.mu,
        speed=None if args.speed_kmh is None else args.speed_kmh / 3.6,
        exchange_rate=args.rate,
    )
    params = nominal.with_values(dict(args.set)) if args.set else nominal
    if isinstance(manoeuvre, ClosedLoop):  # the course and the driver file, checked now
        manoeuvre.driver(params)
    duration = args.duration or manoeuvre.duration
    check_run_length("--duration", duration, params)
    check_plant(args.plant, params)
    full = args.longitudinal or bool(getattr(manoeuvre, "longitudinal", False))
    if full:
        check_full_corner(args.plant, params)
    elif args.no_abs or args.no_traction_control:
        raise ParameterError("--no-abs, --no-traction-control: only with the full corner "
                             "(--longitudinal, or a scenario that brakes)")
    gains = Design.load(args.design) if args.design is not None else None
    if gains is None and args.set and (args.controller != "none" or args.swap_at
                                       or args.standby):
        # Robustness: the controllers know the vehicle file, not the perturbation.
        from yaw_controller.design_cache import stored_run_design
        gains = stored_run_design(nominal, [args.controller, *(n for _, n in args.swap_at),
                                            *args.standby], free_speed=full)
    faults = tuple(args.fault)
    for corner, fault in faults:  # the corner module's own check (offset within range)
        try:
            CornerModule(params, corner, longitudinal=full).set_fault(fault)
        except ValueError as exc:
            raise ParameterError(f"--fault {corner.label}: {exc}") from None
    _check_within_run(duration, ("--swap-at", [t for t, _ in args.swap_at]),
                      ("--fault", [f.start for _, f in faults]))
    check_wheel_torques(full, [args.controller, *(n for _, n in args.swap_at), *args.standby,
                               *(n for _, n in getattr(args, "start_at", ()))])
    if args.bounded_reference and not full:
        raise ParameterError("--bounded-reference: the bound comes from the corners' friction "
                             "estimate, which the full corner makes (--longitudinal, or a "
                             "scenario that drives or brakes)")
    return check_user_controllers(RunConfig(
        params, manoeuvre, duration, gyro_noise_std=args.gyro_noise, noise_seed=args.seed,
        controller=None if args.controller == "none" else args.controller,
        swaps=tuple(Swap(t, name) for t, name in args.swap_at), design=gains,
        faults=faults, standby=tuple(args.standby), plant=args.plant,
        step_budget=args.step_budget, controller_path=user_controller_path(),
        longitudinal=args.longitudinal, abs_on=not args.no_abs,
        tcs_on=not args.no_traction_control, bounded_reference=args.bounded_reference))


def check_wheel_torques(full: bool, names: list[str]) -> None:
    """A controller that acts on the wheel torques runs with the full corner only."""
    for name in names:
        if name != "none" and acts_on_torques(name, user_controller_path()) and not full:
            raise ParameterError(f"controller {name}: acts on the wheel torques, so it needs "
                                 "the full corner (--longitudinal, or a scenario that drives "
                                 "or brakes)")


def check_full_corner(plant: str, params: VehicleParams) -> None:
    """The full corner can run: from a vehicle file with its sections (ParameterError
    naming what is missing; every plant has it)."""
    from acm_vehicle_model.params import check_full_corner as check_sections

    check_sections(params)


def check_plant(plant: str, params: VehicleParams) -> None:
    """The plant can be built from ``params`` (ParameterError naming the field)."""
    if plant == "multibody":
        from acm_vehicle_model.multibody import layout

        layout(params)


def run_options(args: argparse.Namespace) -> RunOptions:
    """Everything `run` asks for, every value checked (ParameterError naming the option)."""
    config = configure(args)
    _check_within_run(config.duration, ("--kill-at", [t for t, _ in args.kill_at]),
                      ("--start-at", [t for t, _ in args.start_at]))
    external = args.external_controller
    if external is not None:
        if not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", external):
            raise ParameterError(f"--external-controller: {external!r} is not a ROS node name "
                                 "(letters, digits, _)")
        clash = [flag for flag, used in (
            ("--controller", config.controller is not None), ("--swap-at", bool(config.swaps)),
            ("--standby", bool(config.standby)), ("--kill-at", bool(args.kill_at)),
            ("--start-at", bool(args.start_at))) if used]
        if clash:
            raise ParameterError(f"--external-controller: not with {clash[0]} (two controllers "
                                 "would command the rear)")
    return RunOptions(config, out=args.out, vehicle_file=args.vehicle, design_file=args.design,
                      kill_at=tuple(args.kill_at), start_at=tuple(args.start_at),
                      overrides=tuple(args.set),
                      domain_id=args.domain_id, timeout=args.timeout, record=not args.no_bag,
                      bag=args.bag, bag_storage=args.bag_storage, noop=args.noop, rtf=args.rtf,
                      external_controller=external)


def _check_within_run(duration: float, *events: tuple[str, list[float]]) -> None:
    for flag, times in events:
        late = [t for t in times if t > duration]
        if late:
            raise ParameterError(f"{flag}: time {late[0]:g} s is after the end of the run "
                                 f"({duration:g} s)")


def run_command(args: argparse.Namespace) -> int:
    """`run` (or `simulate`): the summary, the fallbacks on stderr, exit 5 if degraded."""
    if args.command == "run":
        options = run_options(args)
        config = options.config
        result = run_graph(options)
        if options.noop:  # nothing was simulated: only the exchange rate
            print_noop(options.config.steps, result.wall_time_s, args.json)
            return 0
    elif getattr(args, "find_max_speed", None) is not None:
        return _find_max_speed(args)
    else:
        config = configure(args)
        if config.controllers and config.design is None:
            from yaw_controller.design_cache import stored_run_design
            config = dataclasses.replace(
                config, design=stored_run_design(config.params, config.controllers,
                                                 free_speed=config.full_corner))
        result = simulate(config)
    summary = result.summarize()
    if isinstance(config.manoeuvre, ClosedLoop):
        summary["course"] = course_summary(config, result, as_json=args.json)
    print_summary(summary, args.json)
    for line in fallback_counts(result):
        print(f"acm-sim: {line}", file=sys.stderr)
    message = degraded_message(result)
    if message is not None:
        print(f"acm-sim: {message}", file=sys.stderr)
        return contract.EXIT_DEGRADED
    return 0


def _find_max_speed(args: argparse.Namespace) -> int:
    from acm_vehicle_sim.studies.course_runs import find_max_speed

    config = configure(args)
    if not isinstance(config.manoeuvre, ClosedLoop):
        raise ParameterError(f"--find-max-speed: scenario {args.scenario!r} is not closed-loop")
    lo, _sep, hi = str(args.find_max_speed).partition(":")
    try:
        bounds = float(lo), float(hi)
    except ValueError:
        raise ParameterError(f"--find-max-speed: {args.find_max_speed!r} is not LO:HI "
                             "[km/h]") from None
    found = find_max_speed(config, *bounds)
    if args.json:
        print(json.dumps(found.summary()))
    else:
        for r in found.runs:
            print(f"  {r.speed_kmh:7.2f} km/h: {r.cones_hit} cones hit, {r.gates_missed} gates "
                  f"missed, peak |a_y| {r.peak_lateral_acceleration:.2f} m/s^2")
        print("max speed without a cone hit: " + (
            "none in the range" if found.speed_kmh is None else f"{found.speed_kmh:.2f} km/h"))
    return 0


def course_summary(config: RunConfig, result: Any, *, as_json: bool) -> dict[str, Any]:
    """A closed-loop run's cones hit, gates missed and peak |a_y| (``course_runs.metrics``)."""
    from acm_vehicle_sim.studies.course_runs import metrics

    m = metrics(config, result).summary()
    if not as_json:
        print(f"course: {m['cones_hit']} cones hit, {m['gates_missed']} gates missed, "
              f"peak |a_y| {m['peak_lateral_acceleration']:.2f} m/s^2")
    return m
