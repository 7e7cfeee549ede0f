"""`acm-sim sweep --scheduler`: a real `dask scheduler` and two `dask worker` processes on
127.0.0.1 give the embedded sweep's files bit for bit, also when a worker is killed
mid-sweep (its task reruns on the other); a scheduler that does not answer is one line,
exit 2, within 10 s."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

from acm_vehicle_sim import cli

# Multibody rows (~0.15 s each, through the nodes' cores) make tasks long enough to kill a
# worker while others are still queued; simple rows and a standard test ride along.
GRID = ["--mu", "0.07,0.7", "--controller", "none,lqg", "--speed-kmh", "60,90",
        "--plant", "simple,multibody", "--test", "iso7401_step", "--chunk", "2"]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


class Cluster:
    def __init__(self, logs: Path) -> None:
        self.port = _free_port()
        self.address = f"tcp://127.0.0.1:{self.port}"
        env = {**os.environ, "NUMBA_NUM_THREADS": "1"}  # one core per worker
        dask = str(Path(sys.executable).with_name("dask"))  # this environment's, not PATH's
        self.scheduler = subprocess.Popen(
            [dask, "scheduler", "--host", "127.0.0.1", "--port", str(self.port),
             "--no-dashboard"], stdout=(logs / "scheduler.log").open("w"),
            stderr=subprocess.STDOUT, env=env)
        # --no-nanny: a killed worker stays dead (a nanny would restart it)
        self.workers = [subprocess.Popen(
            [dask, "worker", self.address, "--host", "127.0.0.1", "--nthreads", "1",
             "--no-nanny", "--no-dashboard", "--death-timeout", "60"],
            stdout=(logs / f"worker{i}.log").open("w"), stderr=subprocess.STDOUT, env=env)
            for i in range(2)]
        from distributed import Client

        with Client(self.address, timeout=30) as client:
            client.wait_for_workers(2, timeout=60)

    def stop(self) -> None:
        for p in [*self.workers, self.scheduler]:
            if p.poll() is None:
                p.send_signal(signal.SIGTERM)
        for p in [*self.workers, self.scheduler]:
            try:
                p.wait(timeout=10)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()


@pytest.fixture
def cluster(tmp_path: Path) -> Iterator[Cluster]:
    c = Cluster(tmp_path)
    try:
        yield c
    finally:
        c.stop()


def _same(a: Path, b: Path, name: str) -> bool:
    return ((a / name).read_text().replace(str(a.resolve()), "DIR")
            == (b / name).read_text().replace(str(b.resolve()), "DIR"))


def test_dask_sweep_equals_embedded_and_survives_a_killed_worker(
        cluster: Cluster, tmp_path: Path) -> None:
    embedded, distributed = tmp_path / "embedded", tmp_path / "dask"
    assert cli.main(["sweep", *GRID, "--out", str(embedded)]) == 0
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


def test_a_scheduler_that_does_not_answer_is_refused_within_10_s(tmp_path: Path) -> None:
    start = time.monotonic()
    proc = subprocess.run(["acm-sim", "sweep", "--scheduler", f"tcp://127.0.0.1:{_free_port()}",
                           "--out", str(tmp_path / "o")], capture_output=True, text=True,
                          timeout=30)
    assert time.monotonic() - start < 10.0
    assert proc.returncode == 2
    assert len(proc.stderr.splitlines()) == 1 and "--scheduler" in proc.stderr
    assert not (tmp_path / "o").exists()
