"""Start the node graph as one OS process per node, resolved like ``ros2 run`` does (forked
by the ``forkserver`` from one warm process, or exec'd), with the environment
``dds.ros_environment`` gives (its domain held by ``dds.domain_id``); stop
them all, the recorder last, and remove the shared-memory files they leave; watch the run
(a node that dies, the chassis' progress) and read the fallbacks the nodes recorded. Logs of
every node go to the run directory.
"""

from __future__ import annotations

import contextlib
import functools
import importlib.metadata
import json
import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable, Collection, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO

from acm_vehicle_model.protocol import contract

from .dds import RetiredPorts, port_locks, remove_orphan_shm_settled
from .errors import LaunchError
from .forkserver import Child, ForkServer, ForkServerError, enabled

# A node started into a run holds the dead nodes' port locks until its own have stayed the
# same for this long (checked every 0.2 s while the run goes), or at most the deadline.
JOIN_PORTS_SETTLE_S = 1.0
JOIN_PORTS_DEADLINE_S = 10.0


def resolve_executable(package: str, executable: str) -> Path:
    """``<prefix>/lib/<package>/<executable>`` from the ament index, as ``ros2 run`` does."""
    from ament_index_python.packages import PackageNotFoundError, get_package_prefix

    try:
        prefix = get_package_prefix(package)
    except PackageNotFoundError:
        raise LaunchError(f"package {package!r} not found in the ament index "
                          f"(AMENT_PREFIX_PATH); did you source env.sh?") from None
    path = Path(prefix) / "lib" / package / executable
    if not (path.is_file() and os.access(path, os.X_OK)):
        raise LaunchError(f"executable {executable!r} not found in {path.parent}")
    return path


@functools.cache
def entry_point(package: str, executable: str) -> str | None:
    """The console-script entry point ("module:function") of ``executable``, as the package's
    setup.py declares it; None if it has none (then it can only be exec'd)."""
    try:
        points = importlib.metadata.distribution(package).entry_points
    except importlib.metadata.PackageNotFoundError:
        return None
    return next((p.value for p in points
                 if p.group == "console_scripts" and p.name == executable), None)


@dataclass
class NodeSpec:
    name: str
    package: str
    executable: str
    parameters: dict[str, object] = field(default_factory=dict)

    def argv(self) -> list[str]:
        args = [str(resolve_executable(self.package, self.executable)),
                "--ros-args", "-r", f"__node:={self.name}"]
        for key, value in self.parameters.items():
            args += ["-p", f"{key}:={_param_literal(value)}"]
        return args


def _param_literal(value: object) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, list | tuple):
        return "[" + ",".join(_param_literal(v) for v in value) + "]"
    if isinstance(value, str):  # YAML single-quoted: never read as a number, list or map
        return "'" + value.replace("'", "''") + "'"
    return repr(value)


@dataclass
class Process:
    spec: NodeSpec
    popen: subprocess.Popen[bytes] | Child  # a forked node: the same pid, poll, wait
    log_path: Path
    log: IO[bytes]
    ports: list[str] = field(default_factory=list)  # its participant's port locks, last seen
    exited: bool = False  # seen dead by Graph.watch (its ports are then final)

    def tail(self, lines: int = 30) -> str:
        self.log.flush()
        text = self.log_path.read_text(encoding="utf-8", errors="replace").splitlines()
        return "\n".join(text[-lines:])


class Graph:
    """A set of running node processes with one shared log directory. Nodes are forked by a
    fork server, started at once (its preload runs while the caller prepares the run) and
    warmed for ``plant``; where it fails, they are exec'd (one line in forkserver.log)."""

    def __init__(self, run_dir: Path, env: dict[str, str], plant: str = "simple") -> None:
        self.run_dir = run_dir
        self.env = env
        self.processes: list[Process] = []
        self.started_at = time.time()
        self.server: ForkServer | None = None
        self.server_log: IO[bytes] | None = None
        self.retired_ports = RetiredPorts()
        # A node started after others died: (it, the dead ports' count, its start) until
        # ``watch`` releases the dead ports' locks.
        self.joining: tuple[Process, int, float] | None = None
        self._joiner_ports: list[str] = []
        self._settled_at = 0.0
        if enabled(env):
            self.server_log = open(run_dir / "forkserver.log", "wb")  # closed in stop()
            try:
                self.server = ForkServer(env, plant, self.server_log)
            except ForkServerError as exc:
                self._no_server(exc)

    def _no_server(self, exc: ForkServerError) -> None:
        if self.server_log is not None:
            self.server_log.write(f"{exc}; nodes are exec'd\n".encode())
            self.server_log.flush()
        if self.server is not None:
            self.server.close()
            self.server = None

    def _spawn(self, spec: NodeSpec, log: IO[bytes]) -> subprocess.Popen[bytes] | Child:
        argv = spec.argv()
        entry = entry_point(spec.package, spec.executable)
        if self.server is not None and entry is not None:
            try:
                return self.server.spawn(argv, entry, self.env, log.fileno())
            except ForkServerError as exc:
                self._no_server(exc)
        return subprocess.Popen(argv, stdout=log, stderr=subprocess.STDOUT,
                                stdin=subprocess.DEVNULL, env=self.env, start_new_session=True)

    def watch(self) -> None:
        """Note each running node's port locks, and which nodes have died; release the dead
        nodes' locks once the node started after them has settled on ports of its own."""
        for p in self.processes:
            if p.exited:
                continue
            if p.popen.poll() is None:
                p.ports = port_locks(p.popen.pid) or p.ports
            else:
                p.exited = True
        joining = self.joining
        if joining is not None:
            process, needed, since = joining
            now = time.monotonic()
            if process.exited or now > since + JOIN_PORTS_DEADLINE_S:
                self._release()
            elif len(process.ports) < needed or process.ports != self._joiner_ports:
                self._joiner_ports = process.ports  # not yet all of them, or still changing
                self._settled_at = now
            elif now - self._settled_at >= JOIN_PORTS_SETTLE_S:
                self._release()

    def _release(self) -> None:
        self.retired_ports.close()
        self.joining = None

    def kill(self, process: Process) -> None:
        """SIGKILL a node's process group, as anyone could."""
        self.watch()
        with contextlib.suppress(ProcessLookupError):
            os.killpg(process.popen.pid, signal.SIGKILL)
        with contextlib.suppress(subprocess.TimeoutExpired):
            process.popen.wait(5.0)
        self.watch()

    def start(self, spec: NodeSpec) -> Process:
        """Start a node; one started into the run never takes a dead node's ports: their locks
        are held (``dds.RetiredPorts``) until it has as many of its own and has kept the same
        ones for JOIN_PORTS_SETTLE_S (``watch``: a participant opens its ports one by one,
        under load seconds apart)."""
        self.watch()
        dead = [p.ports for p in self.processes if p.exited]
        self.retired_ports.retire(port for ports in dead for port in ports)
        process = self._start(spec)
        if dead:
            self.joining = (process, max(map(len, dead)), time.monotonic())
            self._joiner_ports = []
            self._settled_at = time.monotonic()
        else:
            self._release()
        return process

    def _start(self, spec: NodeSpec) -> Process:
        log_path = self.run_dir / f"{spec.name}.log"
        restart = 1
        while log_path.exists():  # a node started again (--start-at) keeps the old log
            restart += 1
            log_path = self.run_dir / f"{spec.name}.{restart}.log"
        log = open(log_path, "wb")  # closed in stop()
        try:
            popen = self._spawn(spec, log)
        except OSError as exc:
            log.close()
            raise LaunchError(f"cannot start node {spec.name!r}: {exc}") from None
        process = Process(spec, popen, log_path, log)
        self.processes.append(process)
        return process

    def find(self, name: str) -> Process:
        """The newest process of node ``name`` (a node may be started again)."""
        for process in reversed(self.processes):
            if process.spec.name == name:
                return process
        raise KeyError(name)

    def dead(self) -> list[Process]:
        return [p for p in self.processes if p.popen.poll() is not None]

    def stop(self, timeout: float = 5.0, last: Collection[str] = ("recorder",)) -> None:
        """SIGINT every node, then SIGTERM, then SIGKILL: nothing is left running. The nodes
        named in ``last`` (the recorder) are stopped after all others, so they get every
        message the others sent."""
        first = [p for p in self.processes if p.spec.name not in last]
        for group in (first, [p for p in self.processes if p.spec.name in last]):
            _stop(group, timeout)
        for p in self.processes:
            p.log.close()
        self._release()
        if self.server is not None:
            self.server.close()
            self.server = None
        if self.server_log is not None:
            self.server_log.close()
        remove_orphan_shm_settled(self.started_at)


def _stop(processes: Sequence[Process], timeout: float) -> None:
    for sig, wait in ((signal.SIGINT, timeout), (signal.SIGTERM, 2.0), (signal.SIGKILL, 2.0)):
        alive = [p for p in processes if p.popen.poll() is None]
        if not alive:
            break
        for p in alive:
            with contextlib.suppress(ProcessLookupError):
                os.killpg(p.popen.pid, sig)
        deadline = time.monotonic() + wait
        for p in alive:
            with contextlib.suppress(subprocess.TimeoutExpired):
                p.popen.wait(max(0.0, deadline - time.monotonic()))
    _reap_groups(processes)


def _reap_groups(processes: Sequence[Process], timeout: float = 3.0) -> None:
    """Wait until every process of each node's group is gone (the executable's own
    children may outlive it by a moment), SIGKILLing what remains after ``timeout``: only
    then are its shared-memory files unused, and removable."""
    deadline = time.monotonic() + timeout
    for p in processes:
        while True:
            try:
                os.killpg(p.popen.pid, 0)
            except (ProcessLookupError, PermissionError):
                break
            if time.monotonic() > deadline:
                with contextlib.suppress(ProcessLookupError):
                    os.killpg(p.popen.pid, signal.SIGKILL)
                deadline = time.monotonic() + 1.0
            time.sleep(0.01)


def descendants(pid: int) -> list[int]:
    """``pid`` and all its descendants (the ROS wheels re-launch Python once per process)."""
    children: dict[int, list[int]] = {}
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                stat = Path(f"/proc/{entry}/stat").read_text()
            except OSError:
                continue
            children.setdefault(int(stat.rsplit(")", 1)[1].split()[1]), []).append(int(entry))
    out, todo = [], [pid]
    while todo:
        p = todo.pop()
        out.append(p)
        todo += children.get(p, [])
    return out


def progress_line(log_path: Path) -> str | None:
    """The last ``progress`` line the chassis printed, if any."""
    try:
        with open(log_path, "rb") as f:
            f.seek(0, os.SEEK_END)
            f.seek(max(0, f.tell() - 4096))
            lines = f.read().decode(errors="replace").splitlines()
    except OSError:
        return None
    for line in reversed(lines):
        if line.startswith("progress "):
            return line
    return None


def parse_progress(line: str) -> dict[str, float]:
    return {k: float(v) for k, v in (item.split("=") for item in line.split()[1:])}


def report_progress(line: str | None, stream: IO[str] = sys.stderr) -> None:
    if line is None or not stream.isatty():
        return
    p = parse_progress(line)
    rtf = p["sim_t"] / p["wall_t"] if p["wall_t"] > 0 else 0.0
    stream.write(f"\r  sim t = {p['sim_t']:6.2f} / {p['end_t']:.2f} s   real-time factor "
                 f"{rtf:5.2f}x ")
    stream.flush()


def wait_for(graph: Graph, main: Process, others: Sequence[Process] | None = None,
             timeout: float = 600.0, tick: Callable[[], None] | None = None,
             expendable: Collection[int] = (),
             survivable: Callable[[Process], bool] | None = None,
             on_death: Callable[[Process], None] | None = None,
             pause: Callable[[float], object] = time.sleep) -> None:
    """Wait until ``main`` exits; fail (exit 3) with the dead node's log if any other node
    dies before it (``others``: default every other process of the graph, less the
    ``expendable`` ones by pid, e.g. a controller the script killed). A node that is
    ``survivable`` (a controller, the recorder: the car drives on without them) and dies is
    passed to ``on_death`` once instead. ``tick`` runs after each ``pause(0.01)``, which may
    return early (a scripted event that is due)."""
    deadline = time.monotonic() + timeout
    chassis_log = main.log_path
    last_progress = 0.0
    gone: set[int] = set()
    while main.popen.poll() is None:
        watched = others if others is not None else [
            p for p in graph.processes if p is not main and p.popen.pid not in expendable]
        for p in watched:
            if p.popen.poll() is None or id(p) in gone:
                continue
            if p.popen.returncode == contract.EXIT_ISOLATION:
                raise LaunchError(f"node {p.spec.name!r} refused to go on: {last_error(p)}",
                                  contract.EXIT_ISOLATION)
            if survivable is not None and survivable(p):
                gone.add(id(p))
                if on_death is not None:
                    on_death(p)
                continue
            raise LaunchError(f"node {p.spec.name!r} exited with code {p.popen.returncode} "
                              f"before the run ended; its log:\n{p.tail()}",
                              contract.EXIT_STOPPED)
        if time.monotonic() > deadline:
            raise LaunchError(f"run did not finish within {timeout:g} s wall time; "
                              f"{main.spec.name} log:\n{main.tail()}", contract.EXIT_STOPPED)
        if tick is not None:
            tick()
        now = time.monotonic()
        if now - last_progress > 0.2:
            last_progress = now
            report_progress(progress_line(chassis_log))
            graph.watch()
        pause(0.01)
    if sys.stderr.isatty():
        sys.stderr.write("\n")
    code = main.popen.poll()
    if code is not None and code != 0:
        known = code in (contract.EXIT_BAD_INPUT, contract.EXIT_STOPPED, contract.EXIT_IDLE,
                         contract.EXIT_ISOLATION)
        raise LaunchError(f"node {main.spec.name!r} failed with code {code}; "
                          f"its log:\n{main.tail()}", code if known else contract.EXIT_STOPPED)


def last_error(process: Process) -> str:
    """The last error a node printed: a line ``[who: ]error: ...`` or a logged ERROR."""
    for line in reversed(process.tail(200).splitlines()):
        if "[ERROR]" in line:
            return line.split("]: ", 1)[-1].strip()
        if "error: " in line:
            return line.split("error: ", 1)[1].strip()
    return f"exit code {process.popen.returncode}"


def read_fallbacks(directory: Path) -> list[dict[str, object]]:
    """Every wall-clock fallback the nodes recorded under ``directory`` (the run dir, see
    ``shell.guard.FallbackLog``), node by node (the caller orders them with its others)."""
    events: list[dict[str, object]] = []
    for path in sorted(directory.glob("*.events.jsonl")):
        for line in path.read_text(encoding="utf-8", errors="replace").splitlines():
            try:
                event = json.loads(line)
            except ValueError:
                continue  # a line cut short by a kill
            if isinstance(event, dict) and isinstance(event.get("step"), int):
                events.append(event)
    return events
