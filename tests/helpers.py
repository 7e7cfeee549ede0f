"""Helpers shared by the test folders (fixtures live in conftest.py)."""

from __future__ import annotations

import contextlib
import math
import subprocess
from collections.abc import Iterator
from pathlib import Path

from rosbags.rosbag2 import Reader

from acm_vehicle_sim.cli.parser import build_parser
from acm_vehicle_sim.cli.run import run_options as cli_run_options
from acm_vehicle_sim.graph.options import RunOptions


def run_options(*argv: str, out: Path) -> RunOptions:
    """The options of `acm-sim run ARGV --out OUT`."""
    return cli_run_options(build_parser().parse_args(["run", *argv, "--out", str(out)]))


def acm_sim(*argv: str, timeout: float = 300) -> subprocess.CompletedProcess[str]:
    return subprocess.run(["acm-sim", *argv], capture_output=True, text=True, timeout=timeout)


def bag_tools(*argv: str, timeout: float = 120) -> subprocess.CompletedProcess[str]:
    return subprocess.run(["bag-tools", *argv], capture_output=True, text=True,
                          timeout=timeout)


def one_error_line(proc: subprocess.CompletedProcess[str]) -> str:
    """The one line a refusing `bag-tools` printed (exit 2, no traceback)."""
    assert proc.returncode == 2, (proc.returncode, proc.stdout, proc.stderr)
    lines = proc.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("bag-tools: error: "), proc.stderr
    assert "Traceback" not in proc.stderr
    return lines[0]


def bag_custom(bag: Path) -> dict[str, str]:
    with Reader(bag) as reader:
        return dict(reader.storage.metadata.custom or {})  # type: ignore[attr-defined]


@contextlib.contextmanager
def small_fs(mount: Path, size: str, read_only: bool = False) -> Iterator[bool]:
    """A tmpfs of ``size`` at ``mount`` (False if this process may not mount one)."""
    mount.mkdir()
    opts = f"size={size}" + (",ro" if read_only else "")
    proc = subprocess.run(["mount", "-t", "tmpfs", "-o", opts, "tmpfs", str(mount)],
                          capture_output=True, check=False)
    if proc.returncode != 0:
        yield False
        return
    try:
        yield True
    finally:
        subprocess.run(["umount", "-l", str(mount)], check=False)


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
