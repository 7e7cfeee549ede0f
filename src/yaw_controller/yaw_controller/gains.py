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

    def save(self, path: Path) -> None:
        path.write_text(self.dumps())

    def dumps(self) -> str:
        """The design file's text (floats as repr: ``load`` gives the same bits)."""
        return json.dumps({"format": DESIGN_FORMAT, **asdict(self)}, indent=1)

    @classmethod
    def load(cls, path: Path) -> Design:
        try:
            doc: dict[str, Any] = json.loads(path.read_text())
        except (OSError, ValueError) as exc:
            raise ValueError(f"design file {path}: cannot read ({exc})") from None
        if doc.pop("format", None) != DESIGN_FORMAT:
            raise ValueError(f"design file {path}: not an {DESIGN_FORMAT} file")
        doc["reference"] = ReferenceParams(**doc["reference"])
        doc["weights"] = LqgWeights(**doc["weights"])
        return cls(**doc)
