"""The scenarios of a sweep (pure core): a ``Scenario`` is one run — μ, speed, controller,
manoeuvre spec, plant and vehicle-file perturbations (``SECTION.FIELD`` values, as
``acm-sim simulate --set``). ``expand`` makes a grid of them, ``sample`` a seeded random sample
(one generator per scenario index, so row i is the same whatever N and however the rows are
chunked); ``config_of`` is the run of one.

Robustness: every controller is designed on the nominal vehicle (the file, at the scenario's
speed) and runs on the perturbed one.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
import zlib
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from acm_vehicle_model.params import ParameterError, VehicleParams, parse_override
from acm_vehicle_model.plant import PLANTS
from acm_vehicle_sim.engine.inprocess import RunConfig
from driver_scenarios import manoeuvres
from yaw_controller.controllers import CONTROLLERS as CONTROLLER_LAWS
from yaw_controller.gains import Design
from yaw_controller.schedule import cached_run_design

CONTROLLERS: tuple[str | None, ...] = (None, "p", "lqg")


SPEEDS_KMH: tuple[float, ...] = (60.0, 75.0, 90.0, 105.0, 120.0)


MU_RANGE = (0.0, 2.0)  # (lo, hi]: the schema's environment.friction_coefficient


SPEED_KMH_RANGE = (1.8, 360.0)  # (lo, hi]: the schema's simulation.speed in km/h


# The perturbation that is not one field: the CG moved forward by d [m], the wheelbase kept
# (cg_to_front_axle - d, cg_to_rear_axle + d).
CG_SHIFT = "cg_shift"


MAX_SCENARIOS = 10**6


@dataclass(frozen=True)
class Scenario:
    mu: float
    speed: float  # [m/s]
    controller: str | None
    manoeuvre: str = "lane_change"  # a spec, ``manoeuvres.get`` / ``manoeuvres.spec``
    plant: str = "simple"
    overrides: tuple[tuple[str, float], ...] = ()  # (SECTION.FIELD, value), as --set


def grid(n: int, *, mu_range: tuple[float, float] = (0.07, 1.0)) -> list[Scenario]:
    """``n`` scenarios over controller × speed × μ: every controller at every speed, then μ
    stepped evenly over ``mu_range`` until there are ``n``."""
    if n < 1:
        raise ValueError(f"n: need at least one scenario, got {n}")
    cells = len(CONTROLLERS) * len(SPEEDS_KMH)
    mus = np.linspace(*mu_range, max(1, math.ceil(n / cells)))
    combos = itertools.product(mus, SPEEDS_KMH, CONTROLLERS)
    return [Scenario(float(mu), kmh / 3.6, ctrl) for mu, kmh, ctrl in itertools.islice(combos, n)]


def check_mu(value: float) -> float:
    if not (math.isfinite(value) and MU_RANGE[0] < value <= MU_RANGE[1]):
        raise ParameterError(f"mu: {value!r} is outside ({MU_RANGE[0]:g}, {MU_RANGE[1]:g}]")
    return float(value)


def check_speed_kmh(value: float) -> float:
    lo, hi = SPEED_KMH_RANGE
    if not (math.isfinite(value) and lo < value <= hi):
        raise ParameterError(f"speed_kmh: {value!r} is outside ({lo:g}, {hi:g}] km/h")
    return float(value)


def check_controller(name: str | None) -> str | None:
    if name is None or name == "none":
        return None
    if name not in CONTROLLER_LAWS:
        raise ParameterError(f"controller: unknown {name!r}; choose one of none, "
                             f"{', '.join(CONTROLLER_LAWS)}")
    return name


def check_manoeuvre(text: str) -> str:
    """The canonical spec of ``text`` (ParameterError naming the scenario or key)."""
    try:
        return manoeuvres.spec(manoeuvres.get(text.strip()))
    except ValueError as exc:
        raise ParameterError(f"manoeuvre: {exc}") from None


def check_plant(name: str) -> str:
    if name not in PLANTS:
        raise ParameterError(f"plant: unknown {name!r}; choose one of {', '.join(PLANTS)}")
    return name


def check_perturbation(key: str, value: float) -> tuple[str, float]:
    """A perturbation value: a settable vehicle-file field in its schema range, or the CG
    shift (checked when applied: the two axle distances must stay in range)."""
    if key == CG_SHIFT:
        if not math.isfinite(value):
            raise ParameterError(f"{CG_SHIFT}: must be finite, got {value!r}")
        return key, float(value)
    section = key.partition(".")[0]
    if section == "simulation" or key == "environment.friction_coefficient":
        raise ParameterError(f"{key}: not a perturbation (sweep speed_kmh / mu instead)")
    return parse_override(f"{key}={value!r}")


def with_manoeuvre_amplitude(spec: str, amplitude: float | None) -> str:
    """``spec`` with its ``amplitude`` field set (the manoeuvre must have one)."""
    if amplitude is None:
        return spec
    name, _, args = spec.partition(":")
    kept = [a for a in args.split(",") if a and not a.startswith("amplitude=")]
    return check_manoeuvre(f"{name}:" + ",".join([*kept, f"amplitude={amplitude!r}"]))


@dataclass(frozen=True)
class Axes:
    """The values of each swept input (a grid is their product, in this order)."""

    mu: Sequence[float] = (0.7,)
    speed_kmh: Sequence[float] = (90.0,)
    controller: Sequence[str | None] = (None,)
    manoeuvre: Sequence[str] = ("lane_change",)
    amplitude: Sequence[float | None] = (None,)
    plant: Sequence[str] = ("simple",)
    perturbations: Mapping[str, Sequence[float]] = field(default_factory=dict)

    def size(self) -> int:
        n = (len(self.mu) * len(self.speed_kmh) * len(self.controller) * len(self.manoeuvre)
             * len(self.amplitude) * len(self.plant))
        for values in self.perturbations.values():
            n *= len(values)
        return n


def expand(axes: Axes) -> list[Scenario]:
    """Every combination of ``axes`` (each value checked; an empty axis is refused)."""
    named = {"mu": axes.mu, "speed_kmh": axes.speed_kmh, "controller": axes.controller,
             "manoeuvre": axes.manoeuvre, "amplitude": axes.amplitude, "plant": axes.plant,
             **axes.perturbations}
    for name, values in named.items():
        if len(values) == 0:
            raise ParameterError(f"{name}: empty list of values")
    if axes.size() > MAX_SCENARIOS:
        raise ParameterError(f"grid: {axes.size()} scenarios; at most {MAX_SCENARIOS}")
    mus = [check_mu(m) for m in axes.mu]
    speeds = [check_speed_kmh(v) / 3.6 for v in axes.speed_kmh]
    ctrls = [check_controller(c) for c in axes.controller]
    specs = [with_manoeuvre_amplitude(check_manoeuvre(m), a)
             for m in axes.manoeuvre for a in axes.amplitude]
    plants = [check_plant(p) for p in axes.plant]
    perturbs = [[check_perturbation(k, v) for v in values]
                for k, values in axes.perturbations.items()]
    return [Scenario(mu, speed, ctrl, spec, plant, tuple(over))
            for spec, plant, speed, mu, ctrl in itertools.product(
                specs, plants, speeds, mus, ctrls)
            for over in itertools.product(*perturbs)]


# A distribution in a spec file: a constant, a list (a uniform choice), or one of these.
DISTRIBUTIONS = ("uniform", "loguniform", "normal", "choice")


SPEC_KEYS = ("n", "seed", "mu", "speed_kmh", "controller", "manoeuvre", "amplitude", "plant",
             "set")


def _draw(name: str, rule: Any, rng: np.random.Generator) -> Any:
    if isinstance(rule, list | tuple):
        if not rule:
            raise ParameterError(f"{name}: empty list of values")
        return rule[int(rng.integers(len(rule)))]
    if not isinstance(rule, Mapping):
        return rule
    if len(rule) != 1 or next(iter(rule)) not in DISTRIBUTIONS:
        raise ParameterError(f"{name}: expected a value, a list or one of "
                             f"{{{', '.join(f'{d}: ...' for d in DISTRIBUTIONS)}}}, got {rule!r}")
    kind, args = next(iter(rule.items()))
    if kind == "choice":
        return _draw(name, list(args), rng)
    if (not isinstance(args, list | tuple) or len(args) != 2
            or not all(isinstance(a, int | float) and not isinstance(a, bool) for a in args)):
        raise ParameterError(f"{name}: {kind} takes [two numbers], got {args!r}")
    a, b = float(args[0]), float(args[1])
    if kind == "normal":
        if not b >= 0.0:
            raise ParameterError(f"{name}: normal [mean, std] needs std >= 0, got {b!r}")
        return float(rng.normal(a, b))
    if not a <= b:
        raise ParameterError(f"{name}: {kind} range [{a:g}, {b:g}] is empty")
    if kind == "loguniform":
        if a <= 0.0:
            raise ParameterError(f"{name}: loguniform needs a range > 0, got [{a:g}, {b:g}]")
        return float(math.exp(rng.uniform(math.log(a), math.log(b))))
    return float(rng.uniform(a, b))


def _bounds(name: str, rule: Any) -> list[Any]:
    """The extreme values a rule can give (its range ends, or every listed value): checked
    before anything runs, so a bad range is refused up front."""
    if isinstance(rule, list | tuple):
        return list(rule)
    if isinstance(rule, Mapping) and len(rule) == 1:
        kind, args = next(iter(rule.items()))
        if kind == "choice":
            return list(args)
        if kind in ("uniform", "loguniform") and isinstance(args, list | tuple):
            return list(args)
        return []
    return [rule]


def sample(spec: Mapping[str, Any]) -> list[Scenario]:
    """``spec['n']`` scenarios drawn from the spec's distributions (docs/sweeps.md), each input
    of scenario i from its own generator seeded (seed, i, crc32 of the input's name)."""
    unknown = sorted(set(map(str, spec)) - set(SPEC_KEYS))
    if unknown:
        raise ParameterError(f"spec: unknown key {unknown[0]!r}; allowed: {', '.join(SPEC_KEYS)}")
    n, seed = spec.get("n"), spec.get("seed", 0)
    if isinstance(n, bool) or not isinstance(n, int) or not 1 <= n <= MAX_SCENARIOS:
        raise ParameterError(f"spec n: need a whole number of scenarios in 1..{MAX_SCENARIOS}, "
                             f"got {n!r}")
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed < 2**63:
        raise ParameterError(f"spec seed: need an integer in 0..2^63-1, got {seed!r}")
    rules: dict[str, Any] = {"mu": spec.get("mu", 0.7), "speed_kmh": spec.get("speed_kmh", 90.0),
                             "controller": spec.get("controller", "none"),
                             "manoeuvre": spec.get("manoeuvre", "lane_change"),
                             "amplitude": spec.get("amplitude"),
                             "plant": spec.get("plant", "simple")}
    sets = spec.get("set") or {}
    if not isinstance(sets, Mapping):
        raise ParameterError(f"spec set: expected a mapping SECTION.FIELD: rule, got {sets!r}")
    rules.update({f"set {k}": v for k, v in sets.items()})
    checks = {"mu": check_mu, "speed_kmh": check_speed_kmh}
    for name, rule in rules.items():  # range ends and listed values, before any draw
        for value in _bounds(name, rule):
            _check_drawn(name, value, checks)
    # One generator per (seed, scenario, input): a row does not depend on N, on chunking,
    # nor on the order of the keys in the file.
    streams = {name: zlib.crc32(name.encode()) for name in rules}
    out = []
    for i in range(n):
        drawn = {name: _draw(name, rule, np.random.default_rng([seed, i, streams[name]]))
                 if isinstance(rule, list | tuple | Mapping) else rule  # (a constant)
                 for name, rule in rules.items()}
        values: dict[str, Any] = {name: _check_drawn(name, v, checks)
                                  for name, v in drawn.items()}
        out.append(Scenario(
            values["mu"], values["speed_kmh"] / 3.6, values["controller"],
            with_manoeuvre_amplitude(values["manoeuvre"], values["amplitude"]),
            values["plant"],
            tuple(values[k] for k in rules if k.startswith("set "))))
    return out


def _check_drawn(name: str, value: Any, checks: Mapping[str, Any]) -> Any:
    try:
        if name in checks:
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise ParameterError(f"{name}: expected a number, got {value!r}")
            return checks[name](float(value))
        if name == "controller":
            return check_controller(str(value))
        if name == "manoeuvre":
            return check_manoeuvre(str(value))
        if name == "plant":
            return check_plant(str(value))
        if name == "amplitude":
            return None if value is None else float(value)
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ParameterError(f"{name[4:]}: expected a number, got {value!r}")
        return check_perturbation(name[4:], float(value))
    except ParameterError as exc:
        raise ParameterError(f"spec {exc}") from None


def perturbed(nominal: VehicleParams, overrides: Iterable[tuple[str, float]]
              ) -> tuple[tuple[str, float], ...]:
    """The ``--set`` values of ``overrides`` (the CG shift as its two axle distances)."""
    out: list[tuple[str, float]] = []
    for key, value in overrides:
        if key == CG_SHIFT:
            b = nominal.body
            out += [parse_override(f"body.cg_to_front_axle={b.cg_to_front_axle - value!r}"),
                    parse_override(f"body.cg_to_rear_axle={b.cg_to_rear_axle + value!r}")]
        else:
            out.append((key, value))
    return tuple(out)


def config_of(nominal: VehicleParams, s: Scenario, designs: dict[float, Design]) -> RunConfig:
    """The run of ``s``: the perturbed vehicle at its μ and speed, the controller designed on
    the nominal vehicle (the file's μ) at that speed (cached in ``designs`` by speed: a
    design takes ~4 ms, ~1 s with the H∞ synthesis)."""
    at_speed = nominal.with_overrides(speed=s.speed)
    params = at_speed.with_overrides(mu=s.mu)
    sets = perturbed(nominal, s.overrides)
    if sets:
        params = params.with_values(dict(sets))
    m = manoeuvres.get(s.manoeuvre)
    config = RunConfig(params, m, m.duration, controller=s.controller, plant=s.plant)
    if s.controller is None:
        return config
    return dataclasses.replace(config, design=cached_run_design(
        designs, s.speed, at_speed, [s.controller], free_speed=config.full_corner))


def speed_kmh_text(speed: float) -> str:
    """A km/h figure that ``--speed-kmh X`` turns back into exactly ``speed`` m/s (X / 3.6)."""
    kmh = speed * 3.6
    short = float(f"{kmh:.12g}")  # the figure a user typed, where it gives the same speed
    for candidate in (short, kmh, *np.nextafter(kmh, [math.inf, -math.inf])):
        if float(candidate) / 3.6 == speed:
            return repr(float(candidate))
    return repr(kmh)  # not reached for speeds built as kmh / 3.6


def design_file(design_dir: Path, speed: float) -> Path:
    """Where a sweep keeps the design it ran at ``speed`` (``Design.save``)."""
    return design_dir / f"v{speed_kmh_text(speed)}.json"
