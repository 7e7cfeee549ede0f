"""Property-based fuzzing of the vehicle parameter file (hypothesis): random documents,
edits and overrides within and outside the documented ranges give only named parameter
errors, never a non-finite parameter. Each defect fuzzing once found is pinned by an
``@example``."""

from __future__ import annotations

import copy
import math
import re
from typing import Any

import pytest
from hypothesis import example, given
from hypothesis import strategies as st

from acm_vehicle_model import params as vp
from tests.strategies import (
    DOC,
    FIELDS,
    JUNK,
    NAMES,
    PARAMS,
    edited_documents,
    field_values,
    fuzz,
    spec_of,
    valid_params,
)


def valid_per_schema(path: str, value: object) -> bool:
    """The documented rule: a real number (not bool), finite, integer if so declared, in
    range; the exchange rate must give a whole number of nanoseconds."""
    spec = spec_of(path)
    if isinstance(value, bool) or not isinstance(value, int | float):
        return False
    x = float(value)
    if not math.isfinite(x) or (spec.integer and x != int(x)) or x > spec.hi:
        return False
    if x < spec.lo or (x == spec.lo and not spec.lo_inclusive):
        return False
    return path != "simulation.exchange_rate" or abs(1e9 / x - round(1e9 / x)) <= 1e-3


def inertia_ok(doc: dict[str, Any]) -> bool:
    """The cross-field rule: each principal moment at most the sum of the other two."""
    try:
        j = [float(doc["body"][k]["value"]) for k in ("inertia_xx", "inertia_yy", "inertia_zz")]
    except (TypeError, ValueError, OverflowError, KeyError):
        return True  # a bad value is reported by its field rule first
    return all(j[i] <= sum(j) - j[i] for i in range(3))


def with_value(path: str, value: object, doc: dict[str, Any] = DOC) -> dict[str, Any]:
    out = copy.deepcopy(doc)
    section, key = path.split(".")
    out[section][key]["value"] = value
    return out


def assert_finite_and_in_range(p: vp.VehicleParams) -> None:
    for path in FIELDS:
        section, key = path.split(".")
        if getattr(p, section) is None:  # an optional section the document left out
            assert section in vp.OPTIONAL_SECTIONS, section
            continue
        value = getattr(getattr(p, section), key)
        assert valid_per_schema(path, value), (path, value)
    assert math.isfinite(p.body.wheelbase) and p.simulation.dt > 0.0


@fuzz(400)
@given(st.sampled_from(FIELDS).flatmap(lambda f: st.tuples(st.just(f), field_values(f))))
def test_parse_one_field_accepts_exactly_the_documented_range(case: tuple[str, object]) -> None:
    path, value = case
    doc = with_value(path, value)
    if valid_per_schema(path, value) and not inertia_ok(doc):
        with pytest.raises(vp.ParameterError, match=r"^body\.inertia_.*: .* exceeds the sum"):
            vp.parse(doc)
    elif valid_per_schema(path, value):
        p = vp.parse(doc)
        section, key = path.split(".")
        got = getattr(getattr(p, section), key)
        assert got == value and type(got) is (int if spec_of(path).integer else float)
        assert_finite_and_in_range(p)
    else:
        with pytest.raises(vp.ParameterError) as info:
            vp.parse(doc)
        assert str(info.value).startswith(f"{path}:"), str(info.value)


@fuzz(400)
@given(edited_documents())
def test_parse_random_edits_only_named_parameter_errors(case: tuple[dict[str, Any], set[str]]
                                                        ) -> None:
    doc, allowed = case
    try:
        p = vp.parse(doc)
    except vp.ParameterError as exc:
        message = str(exc)
        assert any(message.startswith(f"{prefix}:") for prefix in allowed), message
    else:
        assert_finite_and_in_range(p)


@fuzz(30)
@given(valid_params())
def test_random_valid_documents_give_finite_parameters(p: vp.VehicleParams) -> None:
    assert_finite_and_in_range(p)


@fuzz(50)
@given(JUNK)
def test_parse_non_mapping_document_names_the_origin(document: object) -> None:
    if isinstance(document, dict):
        document = [document]
    with pytest.raises(vp.ParameterError, match=r"^<vehicle parameters>: expected a mapping"):
        vp.parse(document)


@fuzz(400)
@given(st.sampled_from(["mu", "speed"]), field_values("environment.friction_coefficient")
       | field_values("simulation.speed") | st.none())
def test_with_overrides_validates_like_the_file(name: str, value: object) -> None:
    path = {"mu": "environment.friction_coefficient", "speed": "simulation.speed"}[name]
    if value is None or valid_per_schema(path, value):
        p = PARAMS.with_overrides(**{name: value})  # type: ignore[arg-type]
        assert_finite_and_in_range(p)
    else:
        with pytest.raises(vp.ParameterError) as info:
            PARAMS.with_overrides(**{name: value})  # type: ignore[arg-type]
        assert str(info.value).startswith(f"{path}:")


@fuzz(100)
@given(field_values("simulation.exchange_rate"))
@example(300.0)
def test_with_overrides_exchange_rate_same_rule_as_parse(value: object) -> None:
    path = "simulation.exchange_rate"
    if value is None:  # None means "no override"
        assert PARAMS.with_overrides(exchange_rate=None) == PARAMS
    elif valid_per_schema(path, value):
        p = PARAMS.with_overrides(exchange_rate=value)  # type: ignore[arg-type]
        assert p.simulation.exchange_rate == value
    else:
        with pytest.raises(vp.ParameterError, match=f"^{re.escape(path)}:"):
            PARAMS.with_overrides(exchange_rate=value)  # type: ignore[arg-type]


@fuzz(20)
@given(st.sampled_from(FIELDS), st.integers(2**1024, 2**1100) | st.integers(-(2**1100),
                                                                           -(2**1024)))
@example("body.mass", 10**400)
def test_huge_integers_are_parameter_errors(path: str, value: int) -> None:
    with pytest.raises(vp.ParameterError, match=f"^{re.escape(path)}:"):
        vp.parse(with_value(path, value))
    with pytest.raises(vp.ParameterError, match=r"^environment\.friction_coefficient:"):
        PARAMS.with_overrides(mu=value)


@fuzz(20)
@given(st.sampled_from([None, *vp.SCHEMA]), st.integers(-5, 5), NAMES)
@example(None, 1, "foo")
def test_unknown_keys_of_mixed_types_are_parameter_errors(section: str | None, a: int, b: str
                                                          ) -> None:
    doc: dict[Any, Any] = copy.deepcopy(DOC)
    target: dict[Any, Any] = doc if section is None else doc[section]
    target[a] = "x"
    target[f"unknown {b}"] = "y"
    with pytest.raises(vp.ParameterError):
        vp.parse(doc)


@fuzz(30)
@given(st.floats(2e4, 1e5), st.sampled_from([2, 4, 5]))
@example(40213.0, 2)
def test_unrealisable_inertia_is_refused(jz: float, rate: int) -> None:
    """Once found by fuzzing: Jz > Jx + Jy was accepted and the chassis step then blew up."""
    with pytest.raises(vp.ParameterError, match=r"^body\.inertia_zz: .* exceeds the sum"):
        vp.parse(with_value("simulation.exchange_rate", rate,
                            with_value("body.inertia_zz", jz)))
