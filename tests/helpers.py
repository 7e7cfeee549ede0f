"""Helpers shared by the test folders (fixtures live in conftest.py)."""

from __future__ import annotations

import argparse
import math
from collections.abc import Iterator
from pathlib import Path

from acm_vehicle_sim import cli


def run_args(*argv: str, out: Path) -> argparse.Namespace:
    """The parsed arguments of `acm-sim run ARGV --out OUT`."""
    return cli.build_parser().parse_args(["run", *argv, "--out", str(out)])


def _floats(value: object) -> Iterator[float]:
    if isinstance(value, float):
        yield value
    elif isinstance(value, list | tuple):
        for v in value:
            yield from _floats(v)
    elif hasattr(value, "__dataclass_fields__"):
        for name in value.__dataclass_fields__:
            yield from _floats(getattr(value, name))
    elif hasattr(value, "dtype") and value.dtype.kind == "f":
        yield from (float(v) for v in value.ravel())  # type: ignore[attr-defined]


def assert_bag_sane(bag: Path) -> int:
    """The run's bag opens, every message decodes and no published number is non-finite."""
    from bag_tools.bag_reader import read_messages

    count = 0
    for topic, _, msg in read_messages(bag):
        bad = [v for v in _floats(msg) if not math.isfinite(v)]
        # Imu.orientation_covariance[0] = -1 is finite; only NaN/inf are faults.
        assert not bad, f"{topic}: non-finite value in {msg}"
        count += 1
    assert count > 0
    return count
