"""Shared helpers for the graph tests: they start the real node processes over DDS."""

from __future__ import annotations

import argparse
from collections.abc import Iterator
from pathlib import Path

import pytest

from acm_vehicle_sim import cli
from acm_vehicle_sim.launcher import Graph, NodeSpec, domain_id, ros_environment


def run_args(*argv: str, out: Path) -> argparse.Namespace:
    return cli.build_parser().parse_args(["run", *argv, "--out", str(out)])


@pytest.fixture
def graph(tmp_path: Path) -> Iterator[Graph]:
    """An empty graph on a domain id of its own; every process is stopped afterwards."""
    with domain_id() as domain:
        g = Graph(tmp_path, ros_environment(domain))
        try:
            yield g
        finally:
            g.stop()


def specs_for(config: cli.RunConfig, args: argparse.Namespace, result: Path) -> list[NodeSpec]:
    return cli.node_specs(config, args, result)
