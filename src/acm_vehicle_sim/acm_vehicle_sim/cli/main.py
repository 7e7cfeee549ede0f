"""``acm-sim``: the entry point and the dispatch of its commands (``parser``: the options;
one module per command family beside it)."""

from __future__ import annotations

import argparse
import signal
import sys
from collections.abc import Sequence

from acm_vehicle_model.params import ParameterError, load
from acm_vehicle_model.plant import DivergenceError
from acm_vehicle_model.protocol import contract
from acm_vehicle_sim.engine.inprocess import RunConfig
from acm_vehicle_sim.graph.errors import LaunchError
from acm_vehicle_sim.graph.run import writable_dir
from acm_vehicle_sim.studies.soak import soak
from driver_scenarios import manoeuvres
from yaw_controller import user

from .demo import demo
from .parser import build_parser
from .run import check_user_controllers, run_command, user_controller_path


def _terminate(signum: int, _frame: object) -> None:
    raise KeyboardInterrupt  # SIGTERM stops the graph the way Ctrl-C does (finally: stop all)


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    signal.signal(signal.SIGTERM, _terminate)
    # Also when started with SIGINT ignored (a background job of a script inherits SIG_IGN,
    # and Python then keeps it): `kill -INT` stops the graph as Ctrl-C does.
    signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        return _command(args)
    except LaunchError as exc:
        print(f"acm-sim: error: {exc}", file=sys.stderr)
        return exc.exit_code
    except DivergenceError as exc:  # the multibody plant left its bounds: stopped
        print(f"acm-sim: error: {exc}", file=sys.stderr)
        return contract.EXIT_STOPPED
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


def _command(args: argparse.Namespace) -> int:
    """Run the subcommand. The modules of calibrate, swap-controller, evaluate, design and
    bench are imported by their command only: scipy, rclpy, python-control and matplotlib
    take seconds to load, which `acm-sim run` does not pay."""
    if args.command == "calibrate":
        from acm_vehicle_sim.studies.calibrate import report

        for line in report(load()):
            print(line)
        return 0
    if args.command == "swap-controller":
        from acm_vehicle_sim.graph.hot_swap import swap_controller

        return swap_controller(args.name, args.domain_id)
    if args.command == "sweep":
        from .sweep import sweep_command

        return sweep_command(args)
    if args.command in ("demo", "evaluate", "soak", "bench", "design", "report-card"):
        writable_dir(args.out)
    if args.command == "report-card":
        from acm_vehicle_sim.studies.report_card import report_card

        path = user_controller_path()
        for name in args.controller:
            if user.is_user_spec(name):
                check_user_controllers(RunConfig(load(), manoeuvres.get("lane_change"), 1.0,
                                                 controller=name, controller_path=path))
        return report_card(args.out, plants=args.plant, mus=args.mu, tests=args.test,
                           controllers=[None if c == "none" else c for c in args.controller],
                           graph=args.graph, quick=args.quick, as_json=args.json,
                           controller_path=path)
    if args.command == "demo":
        return demo(args.out, as_json=args.json)
    if args.command == "evaluate":
        from acm_vehicle_sim.studies.evaluation import evaluate

        return evaluate(args.out, as_json=args.json, inprocess=args.inprocess,
                        plant=args.plant)
    if args.command == "soak":
        return soak(args.sim_time, args.controller, args.out, as_json=args.json)
    if args.command == "bench":
        from acm_vehicle_sim.studies.bench import bench

        return bench(args.out, smoke=args.smoke, as_json=args.json, plant=args.plant,
                     sweeps_only=args.sweeps)
    if args.command == "design":
        from acm_vehicle_sim.studies.evaluation import write_design

        for line in write_design(load(), args.out, plant=args.plant):
            print(line)
        return 0
    return run_command(args)


if __name__ == "__main__":
    raise SystemExit(main())
