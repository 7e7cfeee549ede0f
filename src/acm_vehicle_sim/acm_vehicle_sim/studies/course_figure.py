"""The ISO 3888 layouts drawn with their dimensions (docs/courses.md):
``python -m acm_vehicle_sim.studies.course_figure [OUT.png]`` (default docs/courses_iso3888.png)."""

from __future__ import annotations

import sys
from pathlib import Path

from acm_vehicle_model.params import check_dimensions, load
from driver_scenarios.courses import iso3888_1, iso3888_2


def draw(out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    width = check_dimensions(load()).width
    fig, axes = plt.subplots(2, 1, figsize=(12, 7))
    for ax, course in zip(axes, (iso3888_1(width, start=0.0), iso3888_2(width, start=0.0)),
                          strict=True):
        ax.plot(*course.centre_line[course.centre_line[:, 0] <= course.length + 5].T,
                "--", color="0.5", lw=1, label="driver's centre line")
        ax.plot(*course.cones.T, "o", color="tab:orange", ms=5, label="cones")
        for g in course.gates:
            lo, hi = g.y - g.width / 2, g.y + g.width / 2
            ax.plot([g.x, g.x + g.length], [lo, lo], color="tab:orange", lw=0.8)
            ax.plot([g.x, g.x + g.length], [hi, hi], color="tab:orange", lw=0.8)
            ax.annotate(f"{g.length:g} m\nw = {g.width:.4g} m", (g.x + g.length / 2, hi + 0.3),
                        ha="center", va="bottom", fontsize=8)
        edges = [g.x for g in course.gates] + [g.x + g.length for g in course.gates]
        ax.set_xticks(sorted({*edges, course.length}))
        ax.set_ylim(-2.5, 9.0)
        ax.set_title(f"{course.name}: b = {width:g} m, {course.length:g} m, cone radius "
                     f"{course.cone_radius:g} m (centres one radius outside the lane edge)")
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        ax.grid(alpha=0.3)
        ax.legend(loc="upper right", fontsize=8)
    g1 = iso3888_1(width, start=0.0).gates
    axes[0].annotate("3.5 m", (57.5, 1.75), ha="center", fontsize=8)
    axes[0].plot([57.5, 57.5], [0.0, g1[1].y - g1[1].width / 2], color="k", lw=0.6)
    g2 = iso3888_2(width, start=0.0).gates
    axes[1].annotate("1 m gap", (31.0, 1.6), ha="center", fontsize=8)
    axes[1].plot([31.0, 31.0], [g2[0].width / 2, g2[1].y - g2[1].width / 2], color="k", lw=0.6)
    fig.tight_layout()
    fig.savefig(out, dpi=110)


if __name__ == "__main__":
    draw(Path(sys.argv[1]) if len(sys.argv) > 1 else Path("docs/courses_iso3888.png"))
