"""Property-based fuzzing of the yaw controllers and the reference model (hypothesis): any
input gives a bounded command, a non-finite one is skipped and recovered from, and bad
settings are refused with the documented errors. Each defect fuzzing once found is pinned by
an ``@example``."""

from __future__ import annotations

import math

import pytest
from hypothesis import example, given
from hypothesis import strategies as st

from acm_vehicle_model.reference_model import ReferenceParams
from tests.strategies import (
    BAD_INPUTS,
    MAX_ANGLES,
    PARAMS,
    bad_number,
    finite,
    fuzz,
    inputs_of,
    non_finite,
    positive,
    strings,
)
from yaw_controller import controllers, design
from yaw_controller.controllers import ControllerInput, ControllerOutput
from yaw_controller.gains import Design

# --- yaw controllers -------------------------------------------------------------------------

@pytest.fixture(scope="module")
def gains() -> Design:
    return design.design(PARAMS)


def run_controller(c: controllers.YawController, inputs: list[ControllerInput]
                   ) -> list[ControllerOutput]:
    return [c.step(inp) for inp in inputs]


@pytest.mark.filterwarnings("ignore::RuntimeWarning")  # numpy overflow / NaN
@fuzz(150)
@given(st.sampled_from(["p", "lqg"]), MAX_ANGLES, inputs_of(finite),
       st.none() | st.tuples(st.integers(0, 40), st.floats(-1.2, 1.2)))
def test_controller_any_finite_input_bounded_command(gains: Design, name: str, max_angle: float,
                                                     inputs: list[ControllerInput],
                                                     handover: tuple[int, float] | None) -> None:
    c = controllers.create(name, gains, max_angle=max_angle)
    for inp in inputs:
        if handover is not None and inp.step == handover[0]:
            c.handover(handover[1])
        out = c.step(inp)
        assert out.step == inp.step
        assert abs(out.rear_command) <= max_angle


@fuzz(150)
@given(st.sampled_from(["p", "lqg"]), MAX_ANGLES,
       st.lists(st.tuples(st.floats(-3.0, 3.0), st.floats(-0.7, 0.7), st.floats(-0.1, 0.1)),
                min_size=1, max_size=200))
def test_controller_physical_inputs_all_outputs_finite(gains: Design, name: str,
                                                       max_angle: float,
                                                       rows: list[tuple[float, float, float]]
                                                       ) -> None:
    c = controllers.create(name, gains, max_angle=max_angle)
    for k, (r, front, rear) in enumerate(rows):
        out = c.step(ControllerInput(k, r, front, rear))
        assert math.isfinite(out.yaw_rate_desired)
        assert out.yaw_rate_error == r - out.yaw_rate_desired
        assert abs(out.rear_command) <= max_angle
        if name == "p":
            law = gains.p_gain * out.yaw_rate_error
            assert out.rear_command == max(-max_angle, min(max_angle, law))
            assert out.beta_estimate is None
        else:
            assert out.beta_estimate is not None and math.isfinite(out.beta_estimate)


def one_bad_input(field: int, bad: float, n: int = 6) -> list[ControllerInput]:
    values = [0.0, 0.0, 0.0]
    values[field] = bad
    return [ControllerInput(0, *values)] + [ControllerInput(k, 0.0, 0.0, 0.0)
                                            for k in range(1, n)]


@pytest.mark.filterwarnings("ignore::RuntimeWarning")  # numpy overflow / NaN
@fuzz(30)
@given(BAD_INPUTS)
def test_controller_non_finite_input_keeps_the_command_bounded(gains: Design,
                                                               case: tuple[str, int, float]
                                                               ) -> None:
    """The node drops non-finite inputs before the core; the core's clamp still bounds the
    command: the core skips a non-finite input and repeats its last command."""
    name, field, bad = case
    m = PARAMS.actuator_rear.max_angle
    for out in run_controller(controllers.create(name, gains, max_angle=m),
                              one_bad_input(field, bad)):
        assert abs(out.rear_command) <= m


@pytest.mark.filterwarnings("ignore::RuntimeWarning")  # numpy overflow / NaN
@fuzz(30)
@given(BAD_INPUTS)
@example(("lqg", 0, math.nan))
def test_controller_recovers_after_one_non_finite_input(gains: Design,
                                                        case: tuple[str, int, float]) -> None:
    name, field, bad = case
    outs = run_controller(controllers.create(name, gains, max_angle=0.0873),
                          one_bad_input(field, bad))
    for out in outs[2:]:
        assert math.isfinite(out.yaw_rate_desired) and math.isfinite(out.yaw_rate_error)
        assert out.beta_estimate is None or math.isfinite(out.beta_estimate)
        assert abs(out.rear_command) < 0.0873


@fuzz(20)
@given(st.sampled_from(["p", "lqg"]), st.floats(max_value=0.0) | non_finite)
@example("p", math.nan)
def test_controller_rejects_bad_max_angle(gains: Design, name: str, max_angle: float) -> None:
    with pytest.raises(ValueError, match="max_angle"):
        controllers.create(name, gains, max_angle=max_angle)


# --- reference model -------------------------------------------------------------------------

@fuzz(300)
@given(positive | bad_number, positive | bad_number)
def test_reference_params_validation(kr: float, tau_r: float) -> None:
    kr_ok, tau_ok = (math.isfinite(v) and v > 0.0 for v in (kr, tau_r))
    if kr_ok and tau_ok:
        assert ReferenceParams(kr, tau_r) == ReferenceParams(kr=kr, tau_r=tau_r)
        return
    with pytest.raises(ValueError, match="^kr:" if not kr_ok else "^tau_r:"):
        ReferenceParams(kr, tau_r)


@fuzz(20)
@given(strings(max_size=3) | st.none() | st.lists(st.integers(), max_size=1))
@example("8")
def test_reference_params_non_numbers_are_value_errors(value: object) -> None:
    with pytest.raises(ValueError, match=r"^kr:"):
        ReferenceParams(kr=value)  # type: ignore[arg-type]
