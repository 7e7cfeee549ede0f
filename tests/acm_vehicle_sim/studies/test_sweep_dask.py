"""`acm-sim sweep --scheduler`: a real `dask scheduler` and two `dask worker` processes on
127.0.0.1 give the embedded sweep's files bit for bit, also when a worker is killed
mid-sweep (its task reruns on the other); a scheduler that does not answer is one line,
exit 2, within 10 s."""

from __future__ import annotations

import signal
import subprocess
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

from acm_vehicle_sim.cli.main import main
from acm_vehicle_sim.studies.dask_cluster import LocalCluster, free_port, local_cluster

# Multibody rows (~0.15 s each, through the nodes' cores) make tasks long enough to kill a
# worker while others are still queued; simple rows and a standard test ride along.
GRID = ["--mu", "0.07,0.7", "--controller", "none,lqg", "--speed-kmh", "60,90",
        "--plant", "simple,multibody", "--test", "iso7401_step", "--chunk", "2"]


@pytest.fixture
def cluster(tmp_path: Path) -> Iterator[LocalCluster]:
    with local_cluster(2, logs=tmp_path) as c:
        yield c


def _same(a: Path, b: Path, name: str) -> bool:
    return ((a / name).read_text().replace(str(a.resolve()), "DIR")
            == (b / name).read_text().replace(str(b.resolve()), "DIR"))


@pytest.mark.slow
def test_dask_sweep_equals_embedded_and_survives_a_killed_worker(
        cluster: LocalCluster, tmp_path: Path) -> None:
    embedded, distributed = tmp_path / "embedded", tmp_path / "dask"
    assert main(["sweep", *GRID, "--out", str(embedded)]) == 0
    sweep = subprocess.Popen(["acm-sim", "sweep", *GRID, "--out", str(distributed),
                              "--scheduler", cluster.address],
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    chunks, tasks = distributed / "chunks", len(list((embedded / "chunks").iterdir()))
    deadline = time.monotonic() + 60
    while not (chunks.is_dir() and any(p.name.startswith("rows-") for p in chunks.iterdir())):
        assert sweep.poll() is None and time.monotonic() < deadline
        time.sleep(0.01)
    done_at_kill = len([p for p in chunks.iterdir() if not p.name.endswith(".part")])
    cluster.workers[0].kill()
    _, err = sweep.communicate(timeout=120)
    assert sweep.returncode == 0, err
    assert cluster.workers[0].wait(timeout=5) == -signal.SIGKILL
    assert done_at_kill < tasks  # killed mid-sweep
    for name in ("sweep.csv", "standard_tests.csv", "standard_test_runs.csv"):
        assert _same(embedded, distributed, name), name
    assert len((distributed / "sweep.csv").read_text().splitlines()) == 1 + 16  # no row lost


@pytest.mark.slow
def test_a_scheduler_that_does_not_answer_is_refused_within_10_s(tmp_path: Path) -> None:
    start = time.monotonic()
    proc = subprocess.run(["acm-sim", "sweep", "--scheduler", f"tcp://127.0.0.1:{free_port()}",
                           "--out", str(tmp_path / "o")], capture_output=True, text=True,
                          timeout=30)
    assert time.monotonic() - start < 10.0
    assert proc.returncode == 2
    assert len(proc.stderr.splitlines()) == 1 and "--scheduler" in proc.stderr
    assert not (tmp_path / "o").exists()
