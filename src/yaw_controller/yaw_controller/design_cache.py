"""The run's design kept on disk, so that a run designing what an earlier one designed loads
it instead: python-control's import (≈1.3 s) and the design (≈0.2 s) were most of a warm
graph run's way to step 0 (docs/performance.md#time-to-first-step).

The key is everything the design depends on: the vehicle the controllers know (every
parameter, ``repr`` — floats exactly), whether it holds the H∞ synthesis, the source of the
packages that compute it (yaw_controller, acm_vehicle_model) and the versions of the
libraries they call. An edited file, another vehicle or another library gives another key; a
cached design is the bits ``run_design`` gives (``Design.dumps`` round-trips exactly).
"""

from __future__ import annotations

import functools
import hashlib
import os
from collections.abc import Iterable
from importlib import metadata
from pathlib import Path

import acm_vehicle_model
from acm_vehicle_model.params import VehicleParams

from .gains import Design
from .schedule import run_design

CACHE_ENV = "ACM_SIM_CACHE"  # the cache directory; "off": none
LIBRARIES = ("control", "numpy", "scipy", "slycot")


def cache_dir() -> Path | None:
    value = os.environ.get(CACHE_ENV)
    if value == "off":
        return None
    if value:
        return Path(value)
    home = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(home) / "acm-sim" / "designs"


@functools.cache
def code_version() -> str:
    """A digest of the source files that compute a design and of the libraries' versions
    (once per process)."""
    h = hashlib.sha256()
    for package in (Path(__file__).parent, Path(acm_vehicle_model.__file__).parent):
        for path in sorted(package.rglob("*.py")):
            h.update(path.relative_to(package.parent).as_posix().encode())
            h.update(path.read_bytes())
    for name in LIBRARIES:
        try:
            h.update(f"{name}=={metadata.version(name)}".encode())
        except metadata.PackageNotFoundError:
            h.update(f"{name} absent".encode())
    return h.hexdigest()


def key(params: VehicleParams, with_hinf: bool, free_speed: bool = False) -> str:
    text = f"{code_version()}\n{with_hinf}\n{params!r}" + ("\nfree speed" if free_speed else "")
    return hashlib.sha256(text.encode()).hexdigest()[:32]


def stored_run_design(params: VehicleParams, controllers: Iterable[str | None], *,
                      free_speed: bool = False) -> Design:
    """``run_design(params, controllers, free_speed=...)``, from the cache when an earlier
    run made it (a damaged entry is designed again and replaced)."""
    names = set(controllers)
    folder = cache_dir()
    if folder is None:
        return run_design(params, names, free_speed=free_speed)
    path = folder / f"{key(params, 'hinf' in names, free_speed)}.json"
    try:
        return Design.loads(path.read_text(), str(path))
    except (OSError, ValueError):
        pass
    design = run_design(params, names, free_speed=free_speed)
    try:
        folder.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(f"{path.name}.{os.getpid()}.part")
        tmp.write_text(design.dumps())
        tmp.replace(path)  # atomic: two runs at once write the same text
    except OSError:
        pass  # an unwritable cache only costs the next run the design
    return design
