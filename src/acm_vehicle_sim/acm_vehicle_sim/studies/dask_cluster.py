"""A Dask cluster on this machine for the benchmark and the tests: a scheduler and
one-thread workers, all bound to 127.0.0.1 (nothing listens beyond the machine)."""

from __future__ import annotations

import contextlib
import os
import signal
import socket
import subprocess
import sys
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path


@dataclass
class LocalCluster:
    address: str  # tcp://127.0.0.1:PORT
    scheduler: subprocess.Popen[bytes]
    workers: list[subprocess.Popen[bytes]]


def free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return int(sock.getsockname()[1])


@contextlib.contextmanager
def local_cluster(workers: int = 2, logs: Path | None = None) -> Iterator[LocalCluster]:
    """A scheduler and ``workers`` one-thread workers (one core each: numba's threads too),
    connected before the block runs, stopped after it; their output in ``logs`` (a
    directory) or discarded. The workers run without a nanny, so one killed stays dead."""
    from distributed import Client

    port = free_port()
    address = f"tcp://127.0.0.1:{port}"
    env = {**os.environ, "NUMBA_NUM_THREADS": "1"}
    # The scheduler without the project on its path: it needs nothing of it (execute._Task).
    bare = {k: v for k, v in env.items() if k not in ("PYTHONPATH", "AMENT_PREFIX_PATH")}
    dask = str(Path(sys.executable).with_name("dask"))  # this environment's, whatever PATH says

    def start(argv: list[str], name: str, env: dict[str, str] = env) -> subprocess.Popen[bytes]:
        out = subprocess.DEVNULL if logs is None else (logs / f"{name}.log").open("wb")
        return subprocess.Popen([dask, *argv], stdout=out, stderr=subprocess.STDOUT, env=env)

    scheduler = start(["scheduler", "--host", "127.0.0.1", "--port", str(port),
                       "--no-dashboard"], "scheduler", bare)
    cluster = LocalCluster(address, scheduler, [
        start(["worker", address, "--host", "127.0.0.1", "--nthreads", "1", "--no-nanny",
               "--no-dashboard", "--death-timeout", "60"], f"worker{i}")
        for i in range(workers)])
    try:
        with Client(address, timeout=30) as client:  # type: ignore[no-untyped-call]
            client.wait_for_workers(workers, timeout=60)
        yield cluster
    finally:
        procs = [*cluster.workers, scheduler]
        for p in procs:
            if p.poll() is None:
                p.send_signal(signal.SIGTERM)
        for p in procs:
            try:
                p.wait(timeout=10)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()
