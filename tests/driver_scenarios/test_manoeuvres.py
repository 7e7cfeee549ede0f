"""Manoeuvre specs (``NAME:KEY=VALUE,...``): what the CLI, the driver node and bags carry."""

from __future__ import annotations

import math

import pytest

from driver_scenarios import manoeuvres


def test_a_spec_rebuilds_the_same_manoeuvre() -> None:
    step = manoeuvres.get("step_steer:amplitude=0.01,start=2")
    assert step.front_steer(5.0) == 0.01 and step.front_steer(1.9) == 0.0
    assert manoeuvres.spec(step) == "step_steer:amplitude=0.01,start=2.0"
    assert manoeuvres.get(manoeuvres.spec(step)) == step
    assert manoeuvres.spec(manoeuvres.get("lane_change")) == "lane_change"
    odd = manoeuvres.get(f"lane_change:amplitude={math.radians(0.3)!r}")
    assert manoeuvres.get(manoeuvres.spec(odd)) == odd  # repr: the same bits


@pytest.mark.parametrize(("text", "message"), [
    ("slalom", "scenario: unknown 'slalom'"),
    ("step_steer:gain=2", "scenario step_steer: 'gain=2' is not KEY=VALUE with KEY one of "
                          "amplitude, start, ramp, duration"),
    ("step_steer:amplitude", "scenario step_steer: 'amplitude' is not KEY=VALUE"),
    ("step_steer:amplitude=big", "scenario step_steer: amplitude='big' is not a number"),
    ("step_steer:amplitude=nan", "scenario step_steer: amplitude must be finite"),
])
def test_a_bad_spec_is_refused_naming_it(text: str, message: str) -> None:
    with pytest.raises(ValueError, match=f"^{message}"):
        manoeuvres.get(text)
