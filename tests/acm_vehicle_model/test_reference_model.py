"""Kr(v): the reference yaw-rate gain at each test's speed (standard-tests issue)."""

from __future__ import annotations

import dataclasses

import pytest

from acm_vehicle_model import params as vp
from acm_vehicle_model.reference_model import (
    THESIS_KR,
    reference_for,
    single_track_yaw_gain,
)
from yaw_controller.design import design
from yaw_controller.linearize import linearize

PARAMS = vp.load()


def test_at_90_kmh_the_reference_is_the_thesis_kr_exactly() -> None:
    assert reference_for(PARAMS).kr == THESIS_KR
    assert design(PARAMS).reference.kr == THESIS_KR


@pytest.mark.parametrize("kmh", [60.0, 130.0])
def test_kr_scales_with_the_linear_steady_state_gain(kmh: float) -> None:
    at = PARAMS.with_overrides(speed=kmh / 3.6)
    ratio = linearize(at).dc_gain_yaw / linearize(PARAMS).dc_gain_yaw
    assert reference_for(at).kr == pytest.approx(THESIS_KR * ratio, rel=1e-6)
    assert design(at).reference.kr == reference_for(at).kr


def test_the_single_track_gain_of_a_neutral_steer_car_is_v_over_l() -> None:
    # b/C_f = a/C_r: with the same tire on every corner, equal axle loads (a = b) and equal
    # tracks make the car neutral: r/δf = v / L.
    body = dataclasses.replace(PARAMS.body, cg_to_front_axle=1.4, cg_to_rear_axle=1.4)
    neutral = dataclasses.replace(PARAMS, body=body)
    assert single_track_yaw_gain(neutral, 20.0) == pytest.approx(20.0 / 2.8, rel=1e-12)
