"""Calibration of the one free tire value against the thesis's reference yaw-rate gain.

The steady-state yaw-rate gain from front steer at 25 m/s is set by the understeer of the car,
which here comes only from the load-degressive cornering stiffness (same tire on all corners,
front axle more loaded): the load factor p_Ky2 is solved so that the step steer of the full
nonlinear model, run in-process, gives the thesis's Kr (``THESIS_KR``, eq. 7.2).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterator

from scipy.optimize import brentq

from acm_vehicle_model.params import VehicleParams
from acm_vehicle_model.reference_model import THESIS_KR
from acm_vehicle_sim.engine.inprocess import RunConfig, simulate
from driver_scenarios.manoeuvres import StepSteer


def steady_state_yaw_gain(params: VehicleParams) -> float:
    result = simulate(RunConfig(params, StepSteer(), StepSteer().duration))
    gain = result.summarize()["steady_state_yaw_gain"]
    assert isinstance(gain, float)
    return gain


def calibrate_load_factor(params: VehicleParams, target: float = THESIS_KR) -> float:
    """The cornering_stiffness_load_factor that gives ``target`` at the configured speed."""

    def error(load_factor: float) -> float:
        tire = dataclasses.replace(params.tire, cornering_stiffness_load_factor=load_factor)
        return steady_state_yaw_gain(dataclasses.replace(params, tire=tire)) - target

    return float(brentq(error, 0.8, 5.0, xtol=1e-6))


def report(params: VehicleParams) -> Iterator[str]:
    """`acm-sim calibrate`: the gain ``params`` give and the load factor for the thesis's Kr
    (one line each, the second after the solve)."""
    yield (f"steady-state yaw gain now: {steady_state_yaw_gain(params):.5f} 1/s "
           f"(target Kr = {THESIS_KR})")
    yield f"tire.cornering_stiffness_load_factor for Kr: {calibrate_load_factor(params):.4f}"
