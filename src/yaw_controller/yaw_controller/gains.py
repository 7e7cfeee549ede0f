"""The controller gains as data: what a controller node needs, with no control-design import.

Written by ``acm-sim design`` (``design.json``) or computed at configure time by ``design.py``.
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from acm_vehicle_model.reference_model import ReferenceParams

DESIGN_FORMAT = "acm-yaw-design-1"


@dataclass(frozen=True)
class LqgWeights:
    """LQG design parameters (thesis 7.3.2). Outputs in rad and rad/s, input in rad.

    Tuned on the in-process lane change (dry and ice) to act like P = 1.3 without exciting
    the actuator lag and exchange delays that the design model leaves out (q_yaw = 10 does).
    """

    q_beta: float = 2.0  # Q1 weight on Δβ [1/rad²]
    q_yaw: float = 5.0  # Q1 weight on ΔΨ̇ [s²/rad²]
    r_input: float = 1.0  # Q2 weight on δr [1/rad²]; Q1 > Q2 (thesis)
    r1: float = 1.0  # process-noise intensity of N·w
    r2: float = 1e-4  # measurement-noise intensity of n; R1 > R2 (thesis)

    def __post_init__(self) -> None:
        for name, value in asdict(self).items():
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"lqg.{name}: must be > 0, got {value!r}")


# LQG re-tuned for the multibody plant (docs/frequency.md): the tires' relaxation lag
# (σ/v ≈ 18 ms at 90 km/h), which the design model leaves out, destabilises the thesis-tuned
# LQG there (q_yaw = 5: gain margin 0.80 at 7.7 Hz, growing into a rate-limited 1.4° limit
# cycle); q_yaw = 2 gives a gain margin of 1.30 and keeps > 70 % of the RMS ΔΨ̇ cut on ice on
# both plants.
RETUNED_LQG_WEIGHTS = LqgWeights(q_yaw=2.0)


# Feedforward coefficients as the kernel takes them (``Feedforward.vector``).
FF_REAR_R, FF_REAR_RDOT, FF_FRONT_R, FF_FRONT_RDOT, FB_FRONT, FF_RATIO, FF_INV_TAU = range(7)
N_FEEDFORWARD = 7


@dataclass(frozen=True)
class Feedforward:
    """The four-wheel-steering and zero-sideslip laws' gains (``design.feedforward``).

    The single-track model's inverse for β ≡ 0 and Ψ̇ = Ψ̇des: road-wheel angles
    δr = rear_r·Ψ̇des + rear_rdot·dΨ̇des/dt and δf + Δδf = front_r·Ψ̇des + front_rdot·dΨ̇des/dt;
    the front also feeds the yaw-rate error back (Δδf −= front_feedback·ΔΨ̇). The ``ff`` law
    is the steady-state part on the rear alone: δr = ratio·δf.
    """

    rear_r: float  # [rad·s/rad]
    rear_rdot: float  # [rad·s²/rad]
    front_r: float
    front_rdot: float
    front_feedback: float  # [s]
    ratio: float  # δr/δf for β = 0 at steady state [-]
    tau_r: float  # the reference's time constant [s]
    max_correction: float  # |Δδf| bound [rad]
    stiffness_factor: float  # the axles' cornering stiffnesses as used, × nominal [-]

    def vector(self) -> list[float]:
        return [self.rear_r, self.rear_rdot, self.front_r, self.front_rdot,
                self.front_feedback, self.ratio, 1.0 / self.tau_r]


@dataclass(frozen=True)
class HinfWeights:
    """Mixed-sensitivity weights (``design.hinf``): W1(s) = (s/M + ωb)/(s + ωb·A) on the
    sensitivity S, a constant W2 on the rear command. ωb sets the bandwidth (the crossover
    ≈ ωb/2π); 20 rad/s keeps the loop stable on the multibody plant, where the tires'
    relaxation lag, left out of the design model, costs phase above ≈ 7 Hz (40 rad/s
    limit-cycles there, measured)."""

    bandwidth: float = 20.0  # ωb [rad/s]
    peak: float = 2.0  # M: the |S| allowed at high frequency
    low_frequency_error: float = 1e-3  # A: |S| at DC
    effort: float = 0.05  # W2 on δr [1/rad]

    def __post_init__(self) -> None:
        for name, value in asdict(self).items():
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"hinf.{name}: must be > 0, got {value!r}")


@dataclass(frozen=True)
class HinfGains:
    """The H∞ controller, discretised (Tustin) at dt: x[k+1] = a x[k] + b ΔΨ̇[k],
    δr[k] = −(c x[k] + d ΔΨ̇[k])."""

    a: list[list[float]]
    b: list[float]
    c: list[float]
    d: float
    gamma: float  # the achieved ‖[W1·S; W2·K·S]‖∞
    weights: HinfWeights


@dataclass(frozen=True)
class GainSchedule:
    """The gain table a run with free speed schedules from at every step (``schedule.py``):
    the designs at the grid speeds and the reference's Kr(v) (``reference_model.kr_model``;
    None: the design's Kr at every speed, as a Kr given by hand)."""

    speeds_kmh: list[float]
    designs: list[Design]
    kr_model: list[float] | None = None

    def __post_init__(self) -> None:
        if len(self.speeds_kmh) != len(self.designs) or not self.designs:
            raise ValueError("schedule: one design per grid speed, at least one")
        if any(b <= a for a, b in zip(self.speeds_kmh, self.speeds_kmh[1:], strict=False)):
            raise ValueError(f"schedule: grid speeds must rise, got {self.speeds_kmh!r}")


@dataclass
class Design:
    """What a controller node needs, computed from the vehicle file (or loaded from JSON)."""

    dt: float
    reference: ReferenceParams
    p_gain: float
    weights: LqgWeights
    kalman_gain: list[float]  # K (continuous), for the record
    lq_gain: list[float]  # L
    estimator_a: list[list[float]]  # discrete: ẑ[k+1] = Ad ẑ[k] + Bd (δr[k], ΔΨ̇[k])
    estimator_b: list[list[float]]
    beta_row: list[float]  # β̂ = beta_row · ẑ
    poles: list[list[float]] = field(default_factory=list)  # minimal model poles (re, im)
    dc_gain_yaw: float = math.nan
    feedforward: Feedforward | None = None  # the ff and 4ws laws' (None in older files)
    hinf: HinfGains | None = None  # the hinf law's (None in older files)
    # The gains at every speed, for runs whose speed is free (None: these gains throughout).
    schedule: GainSchedule | None = None

    def save(self, path: Path) -> None:
        path.write_text(self.dumps())

    def dumps(self) -> str:
        """The design file's text (floats as repr: ``load`` gives the same bits)."""
        return json.dumps({"format": DESIGN_FORMAT, **asdict(self)}, indent=1)

    @classmethod
    def load(cls, path: Path) -> Design:
        try:
            text = path.read_text()
        except OSError as exc:
            raise ValueError(f"design file {path}: cannot read ({exc})") from None
        return cls.loads(text, f"design file {path}")

    @classmethod
    def loads(cls, text: str, name: str = "design") -> Design:
        """The design of ``dumps``'s text (the same bits)."""
        try:
            doc: dict[str, Any] = json.loads(text)
        except ValueError as exc:
            raise ValueError(f"{name}: cannot read ({exc})") from None
        if not isinstance(doc, dict) or doc.pop("format", None) != DESIGN_FORMAT:
            raise ValueError(f"{name}: not an {DESIGN_FORMAT} file")
        try:
            return cls._from_dict(doc)
        except (KeyError, TypeError, ValueError) as exc:
            raise ValueError(f"{name}: not a valid design ({exc})") from None

    @classmethod
    def _from_dict(cls, doc: dict[str, Any]) -> Design:
        doc["reference"] = ReferenceParams(**doc["reference"])
        doc["weights"] = LqgWeights(**doc["weights"])
        if doc.get("feedforward") is not None:
            doc["feedforward"] = Feedforward(**doc["feedforward"])
        if doc.get("hinf") is not None:
            hinf = doc["hinf"]
            doc["hinf"] = HinfGains(**{**hinf, "weights": HinfWeights(**hinf["weights"])})
        if doc.get("schedule") is not None:
            table = doc["schedule"]
            doc["schedule"] = GainSchedule(
                table["speeds_kmh"], [cls._from_dict(d) for d in table["designs"]],
                table.get("kr_model"))
        return cls(**doc)
