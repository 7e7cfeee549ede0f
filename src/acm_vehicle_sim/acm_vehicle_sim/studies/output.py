"""What `acm-sim` shows of a run: its summary (a table, or one JSON object), the noop figure,
the notice of a degraded run; and the figures-and-metrics report of several runs' bags."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

from acm_vehicle_model.results import RunResult


def print_summary(summary: dict[str, Any], as_json: bool) -> None:
    if as_json:
        print(json.dumps(summary))
        return
    rows = [
        ("scenario", f"{summary['scenario']} ({summary['mode']}, {summary['plant']} plant)"),
        ("mu / speed", f"{summary['mu']:g} / {summary['speed_kmh']:.1f} km/h"),
        ("controller", summary["controller"]),
        ("front steer peak", f"{summary['front_steer_peak_deg']:.4f} deg"),
        ("yaw-rate peak", f"{summary['yaw_rate_peak_deg_s']:.4f} deg/s"),
        ("RMS yaw-rate error", f"{summary['yaw_rate_error_rms_deg_s']:.4f} deg/s"),
        ("rear steer peak", f"{summary['rear_steer_peak_deg']:.4f} deg"),
        ("body slip peak", f"{summary['beta_peak_deg']:.4f} deg"),
        ("lateral offset (final Y)", f"{summary['lateral_offset_m']:.4f} m"),
        ("friction use peak F/R",
         "{front:.3f} / {rear:.3f}".format(**summary["friction_use_peak"])),
        ("linear demand peak F/R",
         "{front:.3f} / {rear:.3f}".format(**summary["linear_demand_peak"])),
        ("axles at friction limit", ", ".join(summary["axles_at_friction_limit"]) or "none"),
    ]
    if summary["steady_state_yaw_gain"] is not None:
        rows.append(("steady-state yaw gain", f"{summary['steady_state_yaw_gain']:.4f} 1/s"))
    fallbacks = summary["wall_clock_fallbacks"]
    listed = "; ".join(f"step {e['step']} {e['node']} {e['kind']}"
                       f"{' (scripted)' if e.get('scripted') else ''}"
                       for e in fallbacks["first"])
    rtf = summary["sim_time_s"] / summary["wall_time_s"] if summary["wall_time_s"] else math.nan
    rows += [
        ("wall-clock fallbacks", f"{fallbacks['count']}" + (f": {listed}" if listed else "")),
        ("steps / sim time", f"{summary['steps']} / {summary['sim_time_s']:.3f} s"),
        ("wall time", f"{summary['wall_time_s']:.3f} s (real-time factor {rtf:.1f}x)"),
        ("digest", summary["digest"]),
    ]
    width = max(len(k) for k, _ in rows)
    for key, value in rows:
        print(f"{key:<{width}}  {value}")


def print_noop(steps: int, wall_time_s: float, as_json: bool) -> None:
    """A noop run simulated nothing: only its exchange rate means something."""
    rate = steps / wall_time_s
    print(json.dumps({"mode": "graph-noop", "steps": steps, "wall_time_s": wall_time_s,
                      "steps_per_s": rate})
          if as_json else f"noop graph: {steps} steps in {wall_time_s:.3f} s, {rate:.0f} steps/s")


def fallback_counts(result: RunResult) -> list[str]:
    """One line per node and kind of fallback that happened more than once (a user
    controller failing step after step): its count and its first occurrence."""
    groups: dict[tuple[str, str], list[dict[str, Any]]] = {}
    for e in result.fallbacks:
        groups.setdefault((str(e["node"]), str(e["kind"])), []).append(e)
    return [f"{node}: {len(events)} x {kind} (first at step {events[0]['step']}: "
            f"{events[0].get('detail', '')})"
            for (node, kind), events in groups.items() if len(events) > 1]


def degraded_message(result: RunResult) -> str | None:
    """Why the run is not reproducible (unscripted wall-clock fallbacks), or None."""
    unscripted = [e for e in result.fallbacks if not e.get("scripted")]
    if not unscripted:
        return None
    first = unscripted[0]
    return (f"degraded: {len(unscripted)} wall-clock fallback(s) that no --kill-at scripted "
            f"(first: step {first['step']}, {first['node']}, {first['kind']}: "
            f"{first.get('detail', '')}); the run finished but its result is not "
            f"reproducible")


def write_bag_report(bags: list[Path], out: Path) -> Path:
    """The thesis's figures and the metrics table from the runs' bags (bag_tools)."""
    from bag_tools.report import write_report  # matplotlib: loaded only to write a report

    out.mkdir(parents=True, exist_ok=True)
    markdown, _ = write_report(bags, out)
    return markdown
