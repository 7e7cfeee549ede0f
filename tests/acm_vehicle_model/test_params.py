"""The vehicle parameter file: the packaged car is valid and every bad input names its field."""

from __future__ import annotations

import copy
from pathlib import Path

import pytest
import yaml

from acm_vehicle_model import params as vp


def document() -> dict:
    return yaml.safe_load(vp.DEFAULT_VEHICLE_FILE.read_text())


def test_packaged_vehicle_is_valid_and_in_the_thesis_load_band() -> None:
    p = vp.load()
    body = p.body
    weight = body.mass * p.environment.gravity
    front = 0.5 * weight * body.cg_to_rear_axle / body.wheelbase
    rear = 0.5 * weight * body.cg_to_front_axle / body.wheelbase
    # thesis Fig. 6.6: static normal forces between 2 and 4 kN
    assert 2000.0 < rear < front < 4000.0
    assert p.simulation.dt_ns == 5_000_000


def edit(path: str, value: object) -> dict:
    doc = copy.deepcopy(document())
    section, key = path.split(".")
    doc[section][key]["value"] = value
    return doc


@pytest.mark.parametrize(
    ("path", "value", "fragment"),
    [
        ("body.mass", -1450.0, "body.mass: -1450.0 is outside the allowed range (100, 20000] kg"),
        ("environment.friction_coefficient", 0.0,
         "environment.friction_coefficient: 0.0 is outside"),
        ("body.cg_height", "tall", "body.cg_height: expected a number"),
        ("simulation.physics_substeps", 1.5, "simulation.physics_substeps: must be an integer"),
        ("tire.shape_factor", float("nan"), "tire.shape_factor: must be finite"),
        ("simulation.exchange_rate", 300.0, "simulation.exchange_rate: 300 Hz does not give"),
    ],
)
def test_bad_values_name_the_field_and_range(path: str, value: object, fragment: str) -> None:
    with pytest.raises(vp.ParameterError) as info:
        vp.parse(edit(path, value))
    assert fragment in str(info.value)


def test_unknown_key_missing_key_and_wrong_unit_are_refused() -> None:
    doc = document()
    doc["body"]["wheel_count"] = {"value": 4, "unit": "1"}
    with pytest.raises(vp.ParameterError, match=r"body.wheel_count: unknown key"):
        vp.parse(doc)
    doc = document()
    del doc["tire"]["nominal_load"]
    with pytest.raises(vp.ParameterError, match=r"tire.nominal_load: missing"):
        vp.parse(doc)
    doc = document()
    doc["body"]["mass"]["unit"] = "lb"
    with pytest.raises(vp.ParameterError, match=r"body.mass: unit must be 'kg'"):
        vp.parse(doc)
    doc = document()
    doc["aero"] = {}
    with pytest.raises(vp.ParameterError, match=r"aero: unknown section"):
        vp.parse(doc)


def test_missing_file_and_bad_yaml(tmp_path: Path) -> None:
    with pytest.raises(vp.ParameterError, match="cannot read vehicle parameter file"):
        vp.load(tmp_path / "nope.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("body: [unclosed\n")
    with pytest.raises(vp.ParameterError, match="not valid YAML"):
        vp.load(bad)


def test_overrides_are_validated() -> None:
    p = vp.load()
    assert p.with_overrides(mu=0.07).environment.friction_coefficient == 0.07
    with pytest.raises(vp.ParameterError, match=r"environment\.friction_coefficient"):
        p.with_overrides(mu=-0.1)
    with pytest.raises(vp.ParameterError, match=r"simulation\.speed"):
        p.with_overrides(speed=0.0)


@pytest.mark.parametrize(
    ("path", "value", "fragment"),
    [
        ("dimensions.length", 4.8, "dimensions.length: 4.8 m is not the wheelbase (2.763 m) plus "
                                   "the overhangs (0.927 + 1.02 m) = 4.71 m"),
        ("dimensions.width", 1.5, "dimensions.width: 1.5 m is narrower than the front track"),
        ("dimensions.gross_vehicle_weight_rating", 1400.0,
         "dimensions.gross_vehicle_weight_rating: 1400 kg is below the body's mass (1450 kg)"),
    ],
)
def test_the_footprint_is_checked_against_the_body(path: str, value: float,
                                                   fragment: str) -> None:
    """Only what needs the footprint (courses, sine with dwell) checks it, naming the field."""
    p = vp.parse(edit(path, value))
    with pytest.raises(vp.ParameterError) as info:
        vp.check_dimensions(p)
    assert fragment in str(info.value)


def test_a_vehicle_without_dimensions_runs_but_has_no_footprint() -> None:
    doc = document()
    del doc["dimensions"]
    p = vp.parse(doc)
    assert p.dimensions is None
    with pytest.raises(vp.ParameterError, match=r"dimensions: missing section .*gross_vehicle"):
        vp.check_dimensions(p)
