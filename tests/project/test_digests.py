"""Every digest the README and docs/ quote, recomputed: each is the digest of an in-process run
(the graph gives the in-process bits: the graph tests), named here with the command that gives
it. A digest quoted in the docs and not listed here fails the test, so a figure cannot enter
the docs without the run that proves it."""

from __future__ import annotations

import json
import re
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
DIGEST = re.compile(r"`?\b([0-9a-f]{8,64})(?:…|\.\.\.)")
ICE = ["lane_change", "--mu", "0.07"]
PI = "examples.pi_yaw:PiYawRate"
# digest prefix -> the `acm-sim simulate` arguments that give it
RUNS = {
    "0d114f9e": ["lane_change", "--mu", "0.7"],  # `acm-sim demo`, dry (results.md)
    "7203b788": ICE,  # `acm-sim demo`, ice (results.md)
    # graph.md, the scripted swap (test_trust.py runs 5 s; the page quoted a digest no run
    # gave, ea734e34, until this test recomputed it: the same at a413c84, before issue 22)
    "15f4c761": [*ICE, "--controller", "p", "--swap-at", "4:lqg", "--duration", "5"],
    "42ab98ee": [*ICE, "--controller", "p"],  # user_controllers.md: the external P
    "f43132c5": [*ICE, "--controller", "p", "--swap-at", f"3:{PI}", "--swap-at", "6:p"],
    "02dba929": [*ICE, "--plant", "multibody", "--controller", "p", "--swap-at", f"3:{PI}",
                 "--swap-at", "6:p"],
}


def quoted() -> dict[str, list[str]]:
    """Digest prefix -> the pages that quote it."""
    out: dict[str, list[str]] = {}
    for page in PAGES:
        for match in DIGEST.finditer(page.read_text(encoding="utf-8")):
            out.setdefault(match.group(1), []).append(page.name)
    return out


def test_every_quoted_digest_has_its_run() -> None:
    found = quoted()
    assert found, "no digest found: the pattern no longer matches the docs"
    assert sorted(set(found) - set(RUNS)) == [], "a digest in the docs without its run here"
    assert sorted(set(RUNS) - set(found)) == [], "a run here whose digest left the docs"


@pytest.mark.parametrize("prefix", [pytest.param(p, marks=pytest.mark.slow)
                                    if "multibody" in RUNS[p] else p for p in RUNS])
def test_a_quoted_digest_is_what_its_run_gives(prefix: str) -> None:
    proc = subprocess.run(["acm-sim", "simulate", *RUNS[prefix], "--json"], cwd=ROOT,
                          capture_output=True, text=True, timeout=300, check=True)
    assert json.loads(proc.stdout)["digest"].startswith(prefix)
