"""A finished sweep's figures: the heat maps of sweep.csv, the standard tests' pass maps and
summary.md.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np


def read_table(path: Path, keys: Sequence[str]) -> dict[str, list[str]]:
    """The named columns of a CSV (streamed: only these columns are held)."""
    out: dict[str, list[str]] = {k: [] for k in keys}
    with path.open(newline="") as fh:
        for row in csv.DictReader(fh):
            for k in keys:
                out[k].append(row.get(k, ""))
    return out


HEATMAP_METRICS = (("yaw_rate_error_rms_deg_s", "RMS ΔΨ̇ (°/s)"),
                   ("beta_peak_deg", "peak |β| (°)"))


MAX_LEVELS = 12  # more distinct values than this (a random sample): binned


def _levels(values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(cell index per value, cell centres): the distinct values, or 10 even bins."""
    distinct = np.unique(values)
    if len(distinct) <= MAX_LEVELS:
        return np.searchsorted(distinct, values), distinct
    edges = np.linspace(distinct[0], distinct[-1], 11)
    index = np.clip(np.searchsorted(edges, values, side="right") - 1, 0, 9)
    return index, 0.5 * (edges[:-1] + edges[1:])


def heatmaps(out: Path, table: Path) -> list[Path]:
    """Per manoeuvre and metric: the metric's mean over μ × speed, one panel per controller
    (mean over whatever else varies: perturbations, plants)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import LogNorm, Normalize

    keys = ["manoeuvre", "controller", "mu", "speed_kmh", *(k for k, _ in HEATMAP_METRICS)]
    data = read_table(table, keys)
    if not data["mu"]:
        return []
    man, ctrl = np.array(data["manoeuvre"]), np.array(data["controller"])
    mu, kmh = np.array(data["mu"], dtype=float), np.array(data["speed_kmh"], dtype=float)
    files = []
    for m in dict.fromkeys(man):
        sel = man == m
        mi, mc = _levels(mu[sel])
        si, sc = _levels(kmh[sel])
        controllers = list(dict.fromkeys(ctrl[sel]))
        for key, label in HEATMAP_METRICS:
            value = np.array(data[key], dtype=float)[sel]
            grids = []
            for c in controllers:
                total = np.zeros((len(sc), len(mc)))
                count = np.zeros((len(sc), len(mc)))
                pick = ctrl[sel] == c
                np.add.at(total, (si[pick], mi[pick]), value[pick])
                np.add.at(count, (si[pick], mi[pick]), 1.0)
                with np.errstate(invalid="ignore"):
                    grids.append(total / count)
            finite = np.concatenate([g[np.isfinite(g)] for g in grids])
            top = float(finite.max()) if finite.size else 1.0
            low = float(finite[finite > 0].min()) if (finite > 0).any() else top
            # A spin (ice, high speed) is ~100× a tracked lane change: log colours show both.
            norm: Any = (LogNorm(vmin=max(low, top * 1e-4), vmax=top) if top > 50.0 * low
                         else Normalize(vmin=0.0, vmax=top))
            fig, axes = plt.subplots(1, len(controllers),
                                     figsize=(3.4 * len(controllers) + 1.0, 3.4),
                                     squeeze=False, sharey=True, layout="constrained")
            for ax, c, g in zip(axes[0], controllers, grids, strict=True):
                image = ax.imshow(g, origin="lower", aspect="auto", norm=norm, cmap="viridis")
                ax.set_xticks(range(len(mc)), [f"{v:.2g}" for v in mc], fontsize=7,
                              rotation=45)
                ax.set_yticks(range(len(sc)), [f"{v:.0f}" for v in sc], fontsize=7)
                ax.set(title=f"controller {c}", xlabel="μ")
                for (y, x), v in np.ndenumerate(g):
                    if math.isfinite(v) and len(mc) * len(sc) <= 64:
                        ax.text(x, y, f"{v:.2g}", ha="center", va="center", fontsize=6,
                                color="w" if norm(v) < 0.6 else "k")
            axes[0][0].set_ylabel("speed (km/h)")
            fig.colorbar(image, ax=axes[0].tolist(), label=label)
            fig.suptitle(f"{label}, {m}", fontsize=9)
            path = out / f"heatmap_{key}_{_slug(m)}.png"
            fig.savefig(path, dpi=100)
            plt.close(fig)
            files.append(path)
    return files


def pass_maps(out: Path, tests: Sequence[Mapping[str, Any]]) -> list[Path]:
    """Per test with verdicts: the share of its cases that pass over μ × controller (over
    the perturbations and plants); the speed is the standard's own."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    files = []
    for name in dict.fromkeys(t["case"]["test"] for t in tests):
        judged = [t for t in tests if t["case"]["test"] == name and t["passed"] is not None]
        if not judged:
            continue
        mus = sorted({t["case"]["mu"] for t in judged})
        ctrls = list(dict.fromkeys(t["case"]["controller"] or "none" for t in judged))
        share = np.full((len(ctrls), len(mus)), np.nan)
        for i, c in enumerate(ctrls):
            for j, mu in enumerate(mus):
                cell = [bool(t["passed"]) for t in judged
                        if (t["case"]["controller"] or "none") == c and t["case"]["mu"] == mu]
                if cell:
                    share[i, j] = sum(cell) / len(cell)
        fig, ax = plt.subplots(figsize=(max(4.0, 1.6 + 0.7 * len(mus)), 1.4 + 0.5 * len(ctrls)),
                               layout="constrained")
        image = ax.imshow(share, origin="lower", aspect="auto", vmin=0.0, vmax=1.0,
                          cmap="RdYlGn")
        ax.set_xticks(range(len(mus)), [f"{m:g}" for m in mus], fontsize=7)
        ax.set_yticks(range(len(ctrls)), ctrls, fontsize=7)
        for (y, x), v in np.ndenumerate(share):
            if math.isfinite(v):
                ax.text(x, y, f"{100 * v:.0f} %", ha="center", va="center", fontsize=7)
        ax.set(xlabel="μ", ylabel="controller", title=f"{name}: cases passed")
        fig.colorbar(image, ax=ax, label="share passed")
        path = out / f"heatmap_pass_{_slug(name)}.png"
        fig.savefig(path, dpi=100)
        plt.close(fig)
        files.append(path)
    return files


def _slug(text: str) -> str:
    return "".join(ch if ch.isalnum() else "_" for ch in text)[:60]


def write_summary(out: Path, table: Path, tests: Sequence[Mapping[str, Any]]) -> Path:
    """summary.md: per manoeuvre and controller the spread of the main figures, the worst
    rows with the command that replays them, the standard tests' pass counts."""
    keys = ["manoeuvre", "controller", "yaw_rate_error_rms_deg_s", "beta_peak_deg",
            "rear_steer_peak_deg", "replay"]
    data = read_table(table, keys)
    lines = ["# Sweep summary", "", f"{len(data['replay'])} runs; every row of sweep.csv "
             "replays with its `replay` command (same digest). Figures: docs/usage.md#json-output.",
             "", "| manoeuvre | controller | runs | RMS ΔΨ̇ median / p95 / max (°/s) | "
             "peak β p95 / max (°) | peak δr max (°) |", "|---|---|---|---|---|---|"]
    man, ctrl = np.array(data["manoeuvre"]), np.array(data["controller"])
    num = {k: np.array(data[k], dtype=float) for k in keys[2:5]}
    for m in dict.fromkeys(man):
        for c in dict.fromkeys(ctrl[man == m]):
            sel = (man == m) & (ctrl == c)
            e, b, r = (num[k][sel] for k in keys[2:5])
            lines.append(f"| {m} | {c} | {int(sel.sum())} | {np.median(e):.4g} / "
                         f"{np.percentile(e, 95):.4g} / {e.max():.4g} | "
                         f"{np.percentile(b, 95):.4g} / {b.max():.4g} | {r.max():.4g} |")
    if len(man):
        worst = np.argsort(-num["yaw_rate_error_rms_deg_s"], kind="stable")[:5]
        lines += ["", "Largest RMS ΔΨ̇:", ""]
        lines += [f"- {num['yaw_rate_error_rms_deg_s'][i]:.4g} °/s: `{data['replay'][i]}`"
                  for i in worst]
    if tests:
        lines += ["", "## Standard tests", "", "| test | controller | cases | pass | fail |",
                  "|---|---|---|---|---|"]
        groups: dict[tuple[str, str], list[bool | None]] = {}
        for t in tests:
            c = t["case"]
            groups.setdefault((c["test"], c["controller"] or "none"), []).append(t["passed"])
        for (name, c), verdicts in groups.items():
            lines.append(f"| {name} | {c} | {len(verdicts)} | "
                         f"{sum(v is True for v in verdicts)} | "
                         f"{sum(v is False for v in verdicts)} |")
        lines += ["", "Per case: standard_tests.csv; every run: standard_test_runs.csv."]
    figures = sorted(out.glob("heatmap_*.png"))
    lines += ["", *(f"![{f.stem}]({f.name})" for f in figures), ""]
    path = out / "summary.md"
    path.write_text("\n".join(lines))
    return path
