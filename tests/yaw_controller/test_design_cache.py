"""The design cache (yaw_controller/design_cache.py): a cached design is the bits of a fresh
one, and any input of the design gives another key."""

from __future__ import annotations

from pathlib import Path

import pytest

from acm_vehicle_model.params import load
from yaw_controller import design_cache
from yaw_controller.schedule import run_design


@pytest.fixture
def cache(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    monkeypatch.setenv(design_cache.CACHE_ENV, str(tmp_path))
    return tmp_path


def test_a_cached_design_is_the_design(cache: Path) -> None:
    params = load().with_overrides(mu=0.07, speed=75 / 3.6)
    fresh = run_design(params, ["lqg"])
    first = design_cache.stored_run_design(params, ["lqg"])  # a miss: designed, stored
    assert len(list(cache.glob("*.json"))) == 1
    second = design_cache.stored_run_design(params, ["lqg"])  # a hit: loaded
    assert first.dumps() == second.dumps() == fresh.dumps()


def test_every_input_of_the_design_is_in_the_key(monkeypatch: pytest.MonkeyPatch) -> None:
    params = load()
    base = design_cache.key(params, False)
    assert design_cache.key(params, True) != base  # with the H∞ synthesis
    assert design_cache.key(params.with_overrides(mu=0.7000000000000001), False) != base
    assert design_cache.key(params.with_values({"body.mass": 1701.0}), False) != base
    monkeypatch.setattr(design_cache, "code_version", lambda: "another version of the code")
    assert design_cache.key(params, False) != base


def test_a_damaged_entry_is_designed_again(cache: Path) -> None:
    params = load()
    path = cache / f"{design_cache.key(params, False)}.json"
    path.write_text("{not json")
    design = design_cache.stored_run_design(params, ["p"])
    assert design.dumps() == run_design(params, ["p"]).dumps() == path.read_text()


def test_off_keeps_nothing(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv(design_cache.CACHE_ENV, "off")
    monkeypatch.chdir(tmp_path)
    design_cache.stored_run_design(load(), ["p"])
    assert design_cache.cache_dir() is None and list(tmp_path.iterdir()) == []
