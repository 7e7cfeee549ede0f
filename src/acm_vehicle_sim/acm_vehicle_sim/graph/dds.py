"""What the nodes of a run share through DDS on this machine, held apart from every other run:
their environment (the safe DDS defaults, the throughput defaults, the run id), their
ROS_DOMAIN_ID (an advisory file lock per domain id, so no other run on this machine holds it)
and the Fast DDS shared-memory files they leave behind (removed once nothing uses them).

Used by the launcher for its node processes, and on their own by whatever runs rclpy in its
own process (``hot_swap``, the tests).

Why SUBNET and not LOCALHOST, and why shared memory only: docs/graph.md#why-not-localhost.
"""

from __future__ import annotations

import contextlib
import fcntl
import os
import random
import secrets
import time
from collections.abc import Iterable, Iterator
from pathlib import Path

from acm_vehicle_model.protocol import contract
from acm_vehicle_model.protocol.contract import FASTDDS_PROFILE

from .errors import LaunchError

SAFE_DDS_ENV = {
    "FASTDDS_BUILTIN_TRANSPORTS": "SHM",
    "ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET",  # see the module docstring
}
# Throughput defaults, each kept if the caller sets it (an empty value unsets it): the Fast
# DDS writer profile (contract.FASTDDS_PROFILE) and SCHED_BATCH for every node
# (shell.runtime.apply_scheduling). Together about +25 % lockstep steps/s (acm-sim bench).
TUNING_ENV = {
    "FASTRTPS_DEFAULT_PROFILES_FILE": str(FASTDDS_PROFILE),
    "ACM_SIM_SCHED": "batch",
}
DOMAIN_LOCK_DIR = Path(os.environ.get("ACM_SIM_LOCK_DIR", "/tmp/acm-sim-domains"))
DOMAIN_IDS = range(1, 101)  # valid for Fast DDS with the default port mapping
DOMAIN_ID_RANGE = range(0, 102)  # what --domain-id admits (ROS 2: 0-101 on Linux)


def new_run_id() -> str:
    """A run id (contract.RUN_ENV): the run's enclave tells its nodes from any other's."""
    return secrets.token_hex(4)


def _lock(candidate: int) -> int | None:
    """The held lock file of domain ``candidate`` (an fd), or None if another run holds it."""
    try:
        DOMAIN_LOCK_DIR.mkdir(parents=True, exist_ok=True)
        fd = os.open(DOMAIN_LOCK_DIR / f"{candidate}.lock", os.O_CREAT | os.O_RDWR, 0o666)
    except OSError as exc:
        raise LaunchError(f"cannot lock a ROS domain id in {DOMAIN_LOCK_DIR}: {exc}") from None
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        os.close(fd)
        return None
    return fd


@contextlib.contextmanager
def domain_id(explicit: int | None = None) -> Iterator[int]:
    """Hold a ROS domain id for the run (an advisory lock per id): the explicit one — refused
    (exit 6) if another run holds it — or a free one."""
    if explicit is not None:
        if explicit not in DOMAIN_ID_RANGE:
            raise LaunchError(f"--domain-id: must be in {DOMAIN_ID_RANGE.start}.."
                              f"{DOMAIN_ID_RANGE.stop - 1}, got {explicit}")
        candidates = [explicit]
    else:
        candidates = list(DOMAIN_IDS)
        random.shuffle(candidates)
    for candidate in candidates:
        fd = _lock(candidate)
        if fd is None:
            continue
        try:
            yield candidate
        finally:
            fcntl.flock(fd, fcntl.LOCK_UN)
            os.close(fd)
        return
    if explicit is not None:
        raise LaunchError(f"ROS_DOMAIN_ID {explicit} is held by another acm-sim run (lock "
                          f"{DOMAIN_LOCK_DIR / f'{explicit}.lock'}); a run never shares its "
                          f"domain: pick another id or leave --domain-id out",
                          contract.EXIT_ISOLATION)
    raise LaunchError(f"no free ROS domain id in {DOMAIN_IDS} (all locked in {DOMAIN_LOCK_DIR})")


def ros_environment(domain: int, base: dict[str, str] | None = None, *,
                    run_id: str | None = None, events_dir: Path | None = None
                    ) -> dict[str, str]:
    """The environment of every node: the caller's, with the safe DDS settings unless the
    caller set them explicitly (ACM_SIM_DDS_OVERRIDE=1 keeps the caller's values), the
    throughput defaults (TUNING_ENV) where the caller has not chosen, the run id (a new one
    unless given: the nodes' enclave) and where the nodes record their fallbacks."""
    env = dict(os.environ if base is None else base)
    env[contract.RUN_ENV] = run_id or new_run_id()
    if events_dir is not None:
        env[contract.EVENTS_ENV] = str(events_dir.absolute())
    else:
        env.pop(contract.EVENTS_ENV, None)
    keep = env.get("ACM_SIM_DDS_OVERRIDE") == "1"
    for key, value in SAFE_DDS_ENV.items():
        if not keep or key not in env:
            env[key] = value
    for key, value in TUNING_ENV.items():
        if env.setdefault(key, value) == "":
            del env[key]
    env["ROS_DOMAIN_ID"] = str(domain)
    env.setdefault("PYTHONUNBUFFERED", "1")
    return env


SHM_DIR = Path("/dev/shm")


def remove_orphan_shm(since: float, shm_dir: Path = SHM_DIR) -> list[str]:
    """Delete the Fast DDS shared-memory files created since ``since`` that no live process
    maps or holds open: a SIGKILLed participant cannot remove its own segments and ports."""
    return _remove_orphans(since, shm_dir)[0]


def remove_orphan_shm_settled(since: float, timeout: float = 2.0,
                              shm_dir: Path = SHM_DIR) -> list[str]:
    """``remove_orphan_shm``, again every 0.1 s while files of the run (created since
    ``since``) are still in use, up to ``timeout``: a process that has exited can hold its
    segments a moment longer on a loaded machine (or another run at once holds its own)."""
    removed, held = _remove_orphans(since, shm_dir)
    deadline = time.monotonic() + timeout
    while held and time.monotonic() < deadline:
        time.sleep(0.1)
        more, held = _remove_orphans(since, shm_dir)
        removed += more
    return removed


def _remove_orphans(since: float, shm_dir: Path) -> tuple[list[str], int]:
    """(the files removed, how many of the candidates a process still holds)."""
    candidates = []
    try:
        entries = list(shm_dir.iterdir())
    except OSError:
        return [], 0
    for path in entries:
        name = path.name
        if not (name.startswith("fastrtps_") or name.startswith("sem.fastrtps_")):
            continue
        try:
            if path.stat().st_mtime >= since - 1.0:
                candidates.append(path)
        except OSError:
            continue
    if not candidates:
        return [], 0
    in_use = _shm_in_use(shm_dir)
    removed = []
    for path in candidates:
        if str(path) not in in_use:
            with contextlib.suppress(OSError):
                path.unlink()
                removed.append(path.name)
    return removed, len(candidates) - len(removed)


@contextlib.contextmanager
def shm_cleaned() -> Iterator[None]:
    """For rclpy used in this process (a test, a tool): on exit, delete the Fast DDS files
    created meanwhile that nothing uses any more (Fast DDS leaves its port files and their
    mutexes behind even after a clean shutdown)."""
    since = time.time()
    try:
        yield
    finally:
        remove_orphan_shm(since)


def _shm_in_use(shm_dir: Path) -> set[str]:
    prefix = str(shm_dir) + "/"
    used: set[str] = set()
    for pid in os.listdir("/proc"):
        if not pid.isdigit():
            continue
        with contextlib.suppress(OSError):
            with open(f"/proc/{pid}/maps") as maps:
                for line in maps:
                    at = line.find(prefix)
                    if at >= 0:
                        used.add(line[at:].strip().removesuffix(" (deleted)"))
        used.update(t for t in _open_files(int(pid)) if t.startswith(prefix))
    return used


def _open_files(pid: int) -> list[str]:
    """What process ``pid``'s file descriptors point at (nothing if it is gone)."""
    out = []
    with contextlib.suppress(OSError):
        for fd in os.listdir(f"/proc/{pid}/fd"):
            with contextlib.suppress(OSError):
                out.append(os.readlink(f"/proc/{pid}/fd/{fd}"))
    return out


def port_locks(pid: int, shm_dir: Path = SHM_DIR) -> list[str]:
    """The Fast DDS shared-memory port locks (``fastrtps_port<N>_el``) process ``pid`` holds:
    the ports its participant listens on."""
    prefix = f"{shm_dir}/fastrtps_port"
    return sorted(t for t in _open_files(pid) if t.startswith(prefix) and t.endswith("_el"))


class RetiredPorts:
    """Holds the port locks of participants that died during a run while a node starts into
    it, until it has settled on ports of its own (``launcher.Graph.watch``), so that the new
    participant does not listen on a dead one's ports (held longer, the live participants'
    own clean-up of the dead ports fails: docs/graph.md).

    Why: Fast DDS gives a new participant the first participant id whose port lock is free,
    and a SIGKILLed participant's lock is free at once. The run's other participants still
    know the dead one (until its lease ends) and keep writing to its ports; a controller
    started into the run on those ports then missed what they sent it, and the nodes
    there never learnt its node name (their guards refused its publishers, 2 of 3 runs of
    ``--kill-at 2.5:p --start-at 3:lqg``). A held lock makes Fast DDS take the next free id.
    """

    def __init__(self) -> None:
        self.fds: dict[str, int] = {}

    def retire(self, locks: Iterable[str], timeout: float = 1.0) -> list[str]:
        """Take each lock (the dead process's own is released as its last fd closes: wait up
        to ``timeout``); the ones not taken (held by a process that took them). A lock file
        that is gone already — a live participant's clean-up of a dead port removes it — is
        made again and taken: Fast DDS then still finds that participant id in use."""
        missed = []
        for path in locks:
            if path in self.fds:
                continue
            try:
                fd = os.open(path, os.O_RDONLY | os.O_CREAT, 0o666)
            except OSError:
                missed.append(path)
                continue
            deadline = time.monotonic() + timeout
            while True:
                try:
                    fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                except OSError:
                    if time.monotonic() < deadline:
                        time.sleep(0.005)
                        continue
                    os.close(fd)
                    missed.append(path)
                else:
                    self.fds[path] = fd
                break
        return missed

    def close(self) -> None:
        for fd in self.fds.values():
            os.close(fd)
        self.fds.clear()
