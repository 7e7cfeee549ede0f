"""Hypothesis strategies of the fuzz tests (tests/*/test_fuzz_*.py), and their settings."""

from __future__ import annotations

import copy
import dataclasses
import math
from collections.abc import Callable
from typing import Any

import yaml
from hypothesis import HealthCheck, settings
from hypothesis import strategies as st

from acm_vehicle_model import params as vp
from acm_vehicle_model.corners import CORNERS, Corner
from acm_vehicle_model.rigid_body import State, WheelLoad, initial_state
from yaw_controller.controllers import ControllerInput

Draw = Callable[[st.SearchStrategy[Any]], Any]


def fuzz(n: int) -> settings:
    """``n`` examples, the same in every run (derandomized, no example database)."""
    return settings(max_examples=n, deadline=None, derandomize=True, database=None,
                    suppress_health_check=[HealthCheck.too_slow])


# The packaged vehicle: its document and its parameters.
DOC: dict[str, Any] = yaml.safe_load(vp.DEFAULT_VEHICLE_FILE.read_text())
PARAMS = vp.parse(DOC)
FIELDS = [f"{s}.{k}" for s, keys in vp.SCHEMA.items() for k in keys]
ORIGIN = "<vehicle parameters>"
RATES = [2, 4, 5, 8, 10, 20, 25, 40, 50, 100, 125, 200, 250, 400, 500, 625, 1000, 1250, 2000,
         2500, 4000, 5000, 8000, 10000]  # Hz that divide 1e9 ns


# --- numbers and text ------------------------------------------------------------------------

finite = st.floats(allow_nan=False, allow_infinity=False)
non_finite = st.sampled_from([math.nan, math.inf, -math.inf])
CHARS = "az09 _.:-/*^µ°é\n"


def strings(alphabet: str = CHARS, min_size: int = 0, max_size: int = 6
            ) -> st.SearchStrategy[str]:
    """Text from an explicit alphabet (st.text would cache a unicode table in .hypothesis/)."""
    return st.lists(st.sampled_from(alphabet), min_size=min_size, max_size=max_size).map(
        "".join)


JUNK: st.SearchStrategy[Any] = st.one_of(
    st.floats(), st.integers(-(2**64), 2**64), strings(), st.none(), st.booleans(),
    st.lists(st.floats(), max_size=2),
    st.dictionaries(strings(max_size=3), st.integers(), max_size=2),
)


NAMES = strings("abcxyz_.:- 0", min_size=1)


# --- vehicle parameter file ------------------------------------------------------------------

def spec_of(path: str) -> vp.Spec:
    section, key = path.split(".")
    return vp.SCHEMA[section][key]


def in_range(spec: vp.Spec) -> st.SearchStrategy[float]:
    if spec.integer:
        return st.integers(int(spec.lo), int(spec.hi)).map(float)
    return st.floats(spec.lo, spec.hi, exclude_min=not spec.lo_inclusive)


@st.composite
def principal_moments(draw: Draw) -> list[float]:
    """(Jx, Jy, Jz) as a real body has them: each at most the sum of the other two."""
    moment = st.floats(10.0, 1e5, exclude_min=True)
    a, b = draw(moment), draw(moment)
    c = draw(st.floats(max(abs(a - b), math.nextafter(10.0, 11.0)), min(a + b, 1e5)))
    result: list[float] = draw(st.permutations([a, b, c]))
    return result


@st.composite
def valid_params(draw: Draw, min_mu: float = 0.0) -> vp.VehicleParams:
    """A vehicle whose every field is in its documented range, of a realisable body."""
    doc = copy.deepcopy(DOC)
    for path in FIELDS:
        section, key = path.split(".")
        if path == "simulation.exchange_rate":
            value: float = draw(st.sampled_from(RATES))
        elif path == "environment.friction_coefficient":
            value = draw(st.floats(max(min_mu, 1e-300), 2.0))
        else:
            value = draw(st.just(doc[section][key]["value"]) | in_range(spec_of(path)))
        doc[section][key]["value"] = value
    for key, value in zip(("inertia_xx", "inertia_yy", "inertia_zz"),
                          draw(principal_moments()), strict=True):
        doc["body"][key]["value"] = value
    return vp.parse(doc)


def field_values(path: str) -> st.SearchStrategy[object]:
    spec = spec_of(path)
    edges = [spec.lo, spec.hi, -spec.hi, math.nextafter(spec.lo, -math.inf),
             math.nextafter(spec.hi, math.inf), spec.hi * 1e300, 0.0, -0.0, 1e-320]
    return st.one_of(JUNK, in_range(spec), st.floats(spec.lo - 1.0, spec.hi + 1.0),
                     st.sampled_from(edges), st.integers(int(spec.lo) - 2, int(spec.hi) + 2),
                     st.sampled_from([*RATES, 3, 300, 7e3, 1e4 + 1]))


@st.composite
def edited_documents(draw: Draw) -> tuple[dict[str, Any], set[str]]:
    """Random edits of the packaged document; also the prefixes an error may start with."""
    doc = copy.deepcopy(DOC)
    allowed = {*FIELDS, *vp.SCHEMA, "schema_version", ORIGIN}
    for _ in range(draw(st.integers(1, 4))):
        section = draw(st.sampled_from(list(vp.SCHEMA)))
        key = draw(st.sampled_from(list(vp.SCHEMA[section])))
        name = draw(NAMES)
        kind = draw(st.sampled_from(["value", "value", "unit", "drop_key", "drop_value",
                                     "drop_section", "extra_top", "extra_key", "extra_field",
                                     "junk_entry", "junk_section", "schema_version"]))
        sec = doc.get(section)
        entry = sec.get(key) if isinstance(sec, dict) else None
        if kind == "value" and isinstance(entry, dict):
            entry["value"] = draw(field_values(f"{section}.{key}"))
        elif kind == "unit" and isinstance(entry, dict):
            entry["unit"] = draw(JUNK | st.sampled_from(["m", "kg", "rad", "1", "N", "Hz", 1]))
        elif kind == "drop_key" and isinstance(sec, dict):
            sec.pop(key, None)
        elif kind == "drop_value" and isinstance(entry, dict):
            entry.pop("value", None)
        elif kind == "drop_section":
            doc.pop(section, None)
        elif kind == "extra_top":
            doc[name] = draw(JUNK)
            allowed.add(name)
        elif kind == "extra_key" and isinstance(sec, dict):
            sec[name] = draw(JUNK)
            allowed.add(f"{section}.{name}")
        elif kind == "extra_field" and isinstance(entry, dict):
            entry[name] = draw(JUNK)
            allowed.add(f"{section}.{key}.{name}")
        elif kind == "junk_entry" and isinstance(sec, dict):
            sec[key] = draw(JUNK)
        elif kind == "junk_section":
            doc[section] = draw(JUNK)
            if isinstance(doc[section], dict):
                allowed.update(f"{section}.{k}" for k in doc[section])
        elif kind == "schema_version":
            doc["schema_version"] = draw(JUNK | st.just(1))
    return doc, allowed


# --- tire and steering actuator --------------------------------------------------------------

TIRES = st.just(PARAMS.tire) | st.builds(
    vp.Tire, *(in_range(vp.SCHEMA["tire"][f.name]) for f in dataclasses.fields(vp.Tire)))
loads = st.floats(-1e7, 0.0) | st.floats(1e-3, 1e7)  # lifted wheel, or a load of 1 mN..10 MN
mus = st.floats(1e-3, 2.0)


ACTUATORS = st.builds(
    vp.Actuator, *(in_range(vp.SCHEMA["actuator_rear"][f.name])
                   for f in dataclasses.fields(vp.Actuator)))


# --- corner module and chassis ---------------------------------------------------------------

def draw_state(draw: Draw, params: vp.VehicleParams) -> State:
    x0 = initial_state(params)

    def near(v: float, bound: float) -> float:
        offset: float = draw(st.floats(-bound, bound))
        return v + offset

    return (near(x0[0], 1e4), near(x0[1], 1e3), near(x0[2], 0.3),
            near(0.0, 0.5), near(0.0, 0.5), near(0.0, 0.5),
            draw(st.floats(1.0, 60.0)), near(0.0, 3.0), near(0.0, 3.0),
            near(0.0, 3.0), near(0.0, 3.0), near(0.0, 3.0))


COMMANDS = st.none() | finite | non_finite | st.floats(-2.0, 2.0) | st.sampled_from(
    [1e308, -1e308, 0.0873, -0.0873, 0.6109, -0.6109, math.nextafter(0.0873, 1.0), 5e-324])


@st.composite
def corner_runs(draw: Draw) -> tuple[vp.VehicleParams, Corner, list[tuple[float | None, State]]]:
    params = draw(st.just(PARAMS) | valid_params(min_mu=1e-3))
    corner = draw(st.sampled_from(CORNERS))
    n = draw(st.integers(1, 25))
    return params, corner, [(draw(COMMANDS), draw_state(draw, params)) for _ in range(n)]


WHEEL_LOADS = st.builds(WheelLoad, st.floats(-0.6, 0.6), st.floats(0.0, 2e4),
                        st.floats(-1e4, 1e4))


@st.composite
def chassis_cases(draw: Draw) -> tuple[vp.VehicleParams, State, list[WheelLoad], int]:
    params = draw(st.just(PARAMS) | valid_params())
    loads_ = draw(st.lists(WHEEL_LOADS, min_size=4, max_size=4))
    return params, draw_state(draw, params), loads_, draw(st.integers(1, 4))


# --- yaw controllers and reference model -----------------------------------------------------

def inputs_of(values: st.SearchStrategy[float], n: int = 40
              ) -> st.SearchStrategy[list[ControllerInput]]:
    row = st.tuples(values, values, values)
    return st.lists(row, min_size=1, max_size=n).map(
        lambda rows: [ControllerInput(k, *r) for k, r in enumerate(rows)])


MAX_ANGLES = st.just(PARAMS.actuator_rear.max_angle) | st.floats(1e-6, 1.2)
BAD_INPUTS = st.tuples(st.sampled_from(["p", "lqg"]), st.integers(0, 2), non_finite)


positive = st.floats(min_value=0.0, exclude_min=True, allow_infinity=False)
bad_number = st.floats(max_value=0.0) | non_finite
