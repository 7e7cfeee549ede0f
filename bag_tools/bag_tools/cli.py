"""``bag-tools``: inspect, repair, export and analyse bags of the ACM graph.

    bag-tools info BAG [--json]
    bag-tools salvage BAG [--in-place | --out DIR] [--json]
    bag-tools export BAG --topics T [T ...] [--format csv|npz] [--out FILE]
    bag-tools metrics BAG [--reference BAG] [--set KEY=VALUE ...] [--json]
    bag-tools report BAG [BAG ...] --out DIR [--reference BAG]

BAG is a rosbag2 directory (metadata.yaml + .mcap or .db3). Times in the analysis are the
messages' header stamps (sim time); the bag's own timestamps are the receive (wall) times.
``salvage`` writes the repaired bag next to the input as ``BAG.salvaged`` (the input is not
touched) or to ``--out``; ``--in-place`` moves the input to ``BAG.broken`` and puts the
repaired bag at BAG. A bag whose storage file is damaged is refused by every other command
(it points to salvage), so nothing is computed from part of a bag without saying so.
A run's bag that lacks steps (``acm.complete`` false) is read, with one warning line on
stderr: ``bag-tools: warning: BAG is incomplete: /clock 1910 of 2001, ...``.
Errors are one line, ``bag-tools: error: ...``, exit code 2.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import os
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .bag_reader import BagError, bag_completeness, summarize_bag
from .completeness import Completeness


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> Any:  # one line, exit 2 (argparse prints usage first)
        print(f"bag-tools: error: {message}", file=sys.stderr)
        raise SystemExit(2)


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="bag-tools", description=__doc__,
                     formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    p = sub.add_parser("info", help="topics, types, counts, duration, rates")
    p.add_argument("bag", type=Path)
    p.add_argument("--json", action="store_true")
    p = sub.add_parser("salvage", help="repair a bag whose writer died")
    p.add_argument("bag", type=Path)
    p.add_argument("--in-place", action="store_true",
                   help="replace BAG (the input is kept as BAG.broken)")
    p.add_argument("--out", type=Path,
                   help="where the repaired bag goes (default BAG.salvaged; e.g. another "
                        "disk when BAG's is full)")
    p.add_argument("--json", action="store_true")
    p = sub.add_parser("export", help="numeric fields per message, header stamp as time")
    p.add_argument("bag", type=Path)
    p.add_argument("--topics", nargs="+", required=True, metavar="T")
    p.add_argument("--format", choices=("csv", "npz"), default="csv")
    p.add_argument("--out", type=Path,
                   help="output file (default BAGNAME.csv / .npz here; '-' = stdout for csv)")
    p = sub.add_parser("metrics", help="the run's summary (as acm-sim run --json) and the "
                                       "evaluation metrics")
    p.add_argument("bag", type=Path)
    p.add_argument("--reference", type=Path, help="bag of the reference path (deviation)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override a custom-data entry (scenario, mu, speed, ...)")
    p.add_argument("--json", action="store_true")
    p = sub.add_parser("report", help="the thesis's figures + report.md from bags")
    p.add_argument("bags", type=Path, nargs="+")
    p.add_argument("--out", type=Path, required=True)
    p.add_argument("--reference", type=Path,
                   help="reference bag of the path deviation (default: the first)")
    return parser


def warn_incomplete(bag: Path, verdict: Completeness) -> None:
    """One line on stderr for a run's bag that lacks steps (nothing for complete/unknown)."""
    if verdict.complete is False:
        print(f"bag-tools: warning: {bag} is incomplete: {verdict.describe()}",
              file=sys.stderr, flush=True)


def _info(args: argparse.Namespace) -> int:
    s = summarize_bag(args.bag)
    warn_incomplete(args.bag, s.completeness)
    if args.json:
        print(json.dumps(s.as_dict()))
        return 0
    print(f"bag        {s.path} ({s.storage}, rosbag2 v{s.version})")
    print(f"messages   {s.message_count} on {len(s.topics)} topics")
    print(f"duration   {s.duration_s:.3f} s receive time")
    if s.custom_data:
        print("custom     " + ", ".join(f"{k}={v}" for k, v in sorted(s.custom_data.items())))
    verdict = s.completeness
    if verdict.complete is not None:
        print("complete   " + ("yes" if verdict.complete else f"no: {verdict.describe()}"))
    width = max((len(t.name) for t in s.topics), default=5)
    tw = max((len(t.msgtype) for t in s.topics), default=4)
    print(f"{'topic':<{width}}  {'type':<{tw}}  {'count':>6}  {'rate Hz':>8}  "
          f"{'sim rate Hz':>11}  sim time span s")
    for t in s.topics:
        sim = f"{t.sim_rate_hz:11.1f}" if t.sim_rate_hz is not None else f"{'-':>11}"
        span = ("-" if t.first_stamp_ns is None or t.last_stamp_ns is None
                else f"{t.first_stamp_ns * 1e-9:.3f} .. {t.last_stamp_ns * 1e-9:.3f}")
        print(f"{t.name:<{width}}  {t.msgtype:<{tw}}  {t.count:>6}  {t.rate_hz:>8.1f}  "
              f"{sim}  {span}")
    return 0


def _salvage(args: argparse.Namespace) -> int:
    from .salvage import salvage

    t0 = time.monotonic()
    report = salvage(args.bag, in_place=args.in_place, out=args.out)
    if args.json:
        print(json.dumps({**report.as_dict(), "seconds": time.monotonic() - t0}))
        return 0
    state = "complete" if report.storage_complete else "not closed by its writer"
    print(f"salvaged {report.source} -> {report.output}")
    print(f"storage  {report.storage}, {state}"
          + (f", {report.dropped_bytes} trailing bytes dropped" if report.dropped_bytes else "")
          + ("" if report.had_metadata else ", metadata.yaml was missing")
          + (f" ({report.note})" if report.note else ""))
    total = sum(report.counts.values())
    span = (report.last_ns - report.first_ns) * 1e-9 if total else 0.0
    print(f"recovered {total} messages on {len(report.counts)} topics, {span:.3f} s "
          f"receive time")
    for topic, count in report.counts.items():
        print(f"  {topic}: {count}")
    if report.damaged:
        chunks = "?" if report.lost_chunks is None else str(report.lost_chunks)
        lost = "an unknown number of" if report.lost_messages is None else report.lost_messages
        print(f"lost     {chunks} damaged chunk(s), {lost} messages in "
              f"{len(report.damaged)} damaged region(s): "
              + ", ".join(f"bytes {d['start']}..{d['end']}" for d in report.damaged))
    verdict = report.run
    if verdict.complete is not None:
        print("run      " + ("complete" if verdict.complete
                             else f"incomplete: {verdict.describe()}"))
    return 0


def _export(args: argparse.Namespace) -> int:
    from .analysis import Table, joined_table, topic_table

    topics = list(dict.fromkeys(args.topics))
    warn_incomplete(args.bag, bag_completeness(args.bag))
    table: Table = (topic_table(args.bag, topics[0]) if len(topics) == 1
                    else joined_table(args.bag, topics))
    out = args.out or Path(f"{args.bag.absolute().name}.{args.format}")
    if args.format == "npz":
        if str(out) == "-":
            raise BagError("--out -: npz cannot go to stdout")
        arrays: dict[str, Any] = {name: table.rows[:, i]
                                  for i, name in enumerate(table.columns)}
        with open(out, "wb") as fb:
            np.savez(fb, **arrays)
    else:
        def write(stream: Any) -> None:
            w = csv.writer(stream)
            w.writerow(table.columns)
            for row in table.rows.tolist():
                w.writerow(["" if math.isnan(x) else repr(x) for x in row])
        if str(out) == "-":
            write(sys.stdout)
            return 0
        with open(out, "w", newline="") as f:
            write(f)
    print(f"wrote {out}: {len(table.rows)} rows x {len(table.columns)} columns",
          file=sys.stderr)
    return 0


def _metrics(args: argparse.Namespace) -> int:
    from .analysis import bag_metrics

    overrides = {}
    for item in args.set:
        key, sep, value = item.partition("=")
        if not sep or not key:
            raise BagError(f"--set: expected KEY=VALUE, got {item!r}")
        overrides[key] = value
    verdict = bag_completeness(args.bag)
    warn_incomplete(args.bag, verdict)
    m = bag_metrics(args.bag, args.reference, overrides)
    m.update(verdict.as_dict())
    if args.json:
        print(json.dumps(m))
        return 0
    ev = m.pop("evaluation")
    for key, value in m.items():
        print(f"{key:<36} {value}")
    for key, value in ev.items():
        print(f"{'evaluation.' + key:<36} {value}")
    return 0


def _report(args: argparse.Namespace) -> int:
    from .report import write_report

    t0 = time.monotonic()
    md, figs = write_report(args.bags, args.out, args.reference)
    for path in figs:
        print(f"wrote {path}")
    print(f"wrote {md} ({len(args.bags)} bags, {time.monotonic() - t0:.1f} s)")
    return 0


COMMANDS = {"info": _info, "salvage": _salvage, "export": _export, "metrics": _metrics,
            "report": _report}


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return COMMANDS[args.command](args)
    except BagError as exc:
        message = str(exc)
    except KeyboardInterrupt:
        print("bag-tools: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # output piped into e.g. `head`: not an error of the tool
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 1
    except Exception as exc:  # never a traceback (BAG_TOOLS_DEBUG=1 shows it)
        if os.environ.get("BAG_TOOLS_DEBUG") == "1":
            raise
        message = f"{type(exc).__name__}: {exc}"
    print(f"bag-tools: error: {message.splitlines()[0] if message else 'failed'}",
          file=sys.stderr)
    return 2


if __name__ == "__main__":
    raise SystemExit(main())
