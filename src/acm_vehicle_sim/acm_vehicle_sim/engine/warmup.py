"""Compile every model kernel once, for the argument types the nodes and the engine use, so
that numba's cache (next to the installed sources) is warm before a graph starts: a node
that compiled at its first step would stall the lockstep for seconds.

``make build`` runs this; the nodes also step a throwaway copy of their core at start-up
(``warm_up`` in each core module), which only loads the cache.
"""

from __future__ import annotations

import time

from acm_corner_modules.corner_module import warm_up as warm_corner
from acm_corner_modules.faults import Fault
from acm_vehicle_model.corners import Corner
from acm_vehicle_model.params import load
from acm_vehicle_model.plant import PLANTS
from acm_vehicle_sim.chassis.core import warm_up as warm_chassis
from driver_scenarios.manoeuvres import get
from yaw_controller.controllers import CONTROLLERS
from yaw_controller.controllers import warm_up as warm_controller
from yaw_controller.design import design

from .inprocess import RunConfig, Swap, simulate


def main() -> None:
    start = time.perf_counter()
    params = load(None)
    gains = design(params, with_hinf=True)
    for plant in PLANTS:
        warm_corner(params, plant)
        warm_chassis(params, plant)
    for kind in CONTROLLERS:
        warm_controller(kind, gains, params)
    simulate(RunConfig(params, get("lane_change"), 0.05, controller="p", design=gains,
                       swaps=(Swap(0.02, "lqg"), Swap(0.03, "4ws")),
                       faults=((Corner.RL, Fault.parse("stuck")),)))
    simulate(RunConfig(params, get("lane_change"), 0.05, controller="p", design=gains,
                       plant="multibody", swaps=(Swap(0.02, "lqg"),),
                       faults=((Corner.RL, Fault.parse("stuck")),)))
    print(f"model kernels compiled or loaded in {time.perf_counter() - start:.1f} s")


if __name__ == "__main__":
    main()
