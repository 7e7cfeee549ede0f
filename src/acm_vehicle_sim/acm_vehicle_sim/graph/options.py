"""The typed options of one graph run: the simulation (a ``RunConfig``, which an in-process
run takes as it is) and how the node graph runs it (output, recording, scripted events)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from acm_vehicle_model.params import ParameterError, VehicleParams
from acm_vehicle_model.series import N_COLUMNS
from acm_vehicle_sim.engine.inprocess import RunConfig

DEFAULT_OUT = Path("out")
# Largest run: its recorded series (N_COLUMNS float64 per step, held by the chassis and the
# in-process engine) stays within this; longer runs are refused before anything starts.
MAX_SERIES_BYTES = 2 * 2**30
MAX_STEPS = MAX_SERIES_BYTES // (8 * N_COLUMNS)


@dataclass(frozen=True)
class RunOptions:
    config: RunConfig
    out: Path = DEFAULT_OUT  # root of the run's own directory (logs, result, bag)
    vehicle_file: Path | None = None  # the file config.params came from, for every node
    # ``--set`` values applied over the file (config.params has them), for every node.
    overrides: tuple[tuple[str, float], ...] = ()
    # The controllers' design file; None: config.design (or one designed for config.params)
    # is saved in the run's directory.
    design_file: Path | None = None
    kill_at: tuple[tuple[float, str | None], ...] = ()  # (sim time, controller or the active)
    start_at: tuple[tuple[float, str], ...] = ()  # (sim time, controller started then)
    domain_id: int | None = None  # ROS_DOMAIN_ID; None: a free one
    timeout: float = 600.0  # wall-time limit [s]
    record: bool = True  # record every topic to a bag
    bag: Path | None = None  # where; None: the run's directory/bag
    bag_storage: str = "mcap"
    noop: bool = False  # model and control law replaced by constants (the middleware ceiling)
    rtf: float | None = None  # at most this many times real time; None: flat out
    # A controller process of the user's own (any language, docs/user_controllers.md) that
    # joins the run as this node: step 0 waits for it, the rear corners for its commands.
    external_controller: str | None = None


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
