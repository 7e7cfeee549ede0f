"""The README's figure: the thesis's lane change on ice (μ 0.07, 90 km/h) without control and
with the LQG, in-process (the runs of ``acm-sim simulate lane_change --mu 0.07 --controller
none`` and ``--controller lqg``, the digests of the graph's):
``python -m acm_vehicle_sim.studies.readme_figure [OUT.png]`` (default docs/lane_change_ice.png).
"""

from __future__ import annotations

import sys
from pathlib import Path

from acm_vehicle_model.corners import axle_angle
from acm_vehicle_model.params import load
from acm_vehicle_model.results import RunResult
from acm_vehicle_sim.engine.inprocess import RunConfig, simulate
from driver_scenarios import manoeuvres

MU = 0.07
CONTROLLERS: tuple[str | None, ...] = (None, "lqg")


def runs(mu: float = MU) -> list[RunResult]:
    """The lane change at ``mu`` for each of ``CONTROLLERS`` (as `acm-sim simulate` builds it)."""
    lc = manoeuvres.get("lane_change")
    params = load().with_overrides(mu=mu)
    return [simulate(RunConfig(params, lc, lc.duration, controller=c)) for c in CONTROLLERS]


def draw(out: Path, results: list[RunResult] | None = None) -> None:
    """Yaw rate Ψ̇ against Ψ̇des, the error ΔΨ̇ and the rear steer δr of each run."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    results = results if results is not None else runs()
    fig, (a1, a2, a3) = plt.subplots(1, 3, figsize=(11, 3.6), sharex=True)
    for i, result in enumerate(results):
        t, r = result.column("t"), result.column("r")
        r_des = result.yaw_rate_desired()
        rms = result.summarize()["yaw_rate_error_rms_deg_s"]
        name = result.controller.upper() if result.controller else "no control"
        style = {"color": f"C{i}", "linestyle": ("-", "--")[i % 2], "linewidth": 2.0 - 0.6 * i}
        a1.plot(t, np.degrees(r), label=rf"{name} (RMS $\Delta\dot\Psi$ {rms:.4f} °/s)", **style)
        a2.plot(t, np.degrees(r - r_des), **style)
        rear = axle_angle(result.column("rl_steer_angle"), result.column("rr_steer_angle"))
        a3.plot(t, np.degrees(rear), **style)
    a1.plot(t, np.degrees(r_des), ":", color="k", linewidth=1,
            label=r"$\dot\Psi_{des}$ (reference)")
    a1.set(ylabel="deg/s", title=r"Yaw rate $\dot\Psi$")
    a2.set(ylabel="deg/s", title=r"Yaw-rate error $\Delta\dot\Psi = \dot\Psi - \dot\Psi_{des}$")
    a3.set(ylabel="deg", title=r"Rear steer $\delta_r$ (mean of RL, RR)")
    for ax in (a1, a2, a3):
        ax.set_xlabel("Time (s)")
        ax.grid(True, alpha=0.3)
    fig.legend(*a1.get_legend_handles_labels(), loc="lower center", ncol=3, fontsize=8,
               frameon=False)
    mu = results[0].mu
    speed = results[0].speed * 3.6
    fig.suptitle(f"Lane change on ice (μ {mu:g}, {speed:g} km/h), without and with "
                 "rear-wheel steering", fontsize=10)
    fig.tight_layout(rect=(0.0, 0.07, 1.0, 1.0))
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=100)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    out = Path(args[0]) if args else Path("docs/lane_change_ice.png")
    draw(out)
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
