"""One run through the node graph: its directory, its processes started and watched to the
end, and its result with every wall-clock fallback (node deaths and bag losses included)."""

from __future__ import annotations

import dataclasses
import json
import math
import os
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from acm_vehicle_model.plant import DIVERGED
from acm_vehicle_model.protocol import contract
from acm_vehicle_model.results import RunResult
from acm_vehicle_model.series import STATES
from acm_vehicle_sim.engine.inprocess import RunConfig
from driver_scenarios.closed_loop import closed_loop_driver, front_from_states
from driver_scenarios.manoeuvres import spec

from .dds import SAFE_DDS_ENV, domain_id, new_run_id, remove_orphan_shm, ros_environment
from .errors import LaunchError
from .launcher import (
    Graph,
    Process,
    last_error,
    parse_progress,
    progress_line,
    read_fallbacks,
    wait_for,
)
from .node_specs import node_specs, recorder_spec
from .options import RunOptions
from .script import Script


def writable_dir(path: Path, flag: str = "--out") -> Path:
    """``path`` created if needed and checked writable before any work (LaunchError)."""
    try:
        path.mkdir(parents=True, exist_ok=True)
        probe = path / f".acm-sim-probe-{os.getpid()}"
        probe.write_bytes(b"")
        probe.unlink()
    except OSError as exc:
        raise LaunchError(f"{flag} {path}: cannot write there: {exc.strerror}") from None
    return path


def _run_dir(out: Path, config: RunConfig) -> Path:
    """A new directory for the run's logs, result and bag (checked writable up front)."""
    stamp = time.strftime("%Y%m%d-%H%M%S")
    mu = config.params.environment.friction_coefficient
    unique = time.monotonic_ns() % 1_000_000
    run_dir = out / "runs" / f"{stamp}-{config.manoeuvre.name}-mu{mu:g}-{unique:06d}"
    return writable_dir(run_dir)


def run_graph(options: RunOptions,
              monitor: Callable[[Graph], None] | None = None) -> RunResult:
    """Run ``options`` through the node graph (``monitor`` is called with the graph while it
    runs). Everything that can be checked is checked before a node starts; the result reports
    every wall-clock fallback (those no --kill-at scripted make the numbers not
    reproducible)."""
    config = options.config
    script = Script.plan(options)
    bag = None
    if options.record and options.bag is not None:
        bag = options.bag.resolve()
        if bag.exists():
            raise LaunchError(f"--bag {options.bag}: exists already (a bag is never "
                              f"overwritten)")
    run_id = new_run_id()
    deaths: list[dict[str, Any]] = []
    with domain_id(options.domain_id) as domain:  # first: a held domain is refused (exit 6)
        run_dir = _run_dir(options.out, config)
        if options.record and bag is None:
            bag = (run_dir / "bag").resolve()
        result_file = run_dir / "result.npz"
        env = ros_environment(domain, run_id=run_id, events_dir=run_dir)
        graph = Graph(run_dir, env, plant=config.plant)  # its fork server warms up meanwhile
        print(f"acm-sim: graph on ROS_DOMAIN_ID={domain} (enclave {contract.run_enclave(run_id)}"
              f"), logs in {run_dir}", file=sys.stderr, flush=True)
        supervisor = None
        try:
            design_file = options.design_file
            if design_file is None and (config.controllers or options.start_at):
                # Designed once here, so every controller process starts without
                # python-control (imported here only: a run without a controller does not
                # load it either).
                from yaw_controller.design_cache import stored_run_design
                design_file = run_dir / "design.json"
                names = [*config.controllers, *(n for _, n in options.start_at)]
                (config.design or stored_run_design(config.params, names,
                                                    free_speed=config.full_corner)
                 ).save(design_file)
            options = dataclasses.replace(options, design_file=design_file)
            specs = node_specs(options, result_file.resolve())
            if bag is not None:
                specs.insert(0, recorder_spec(options, bag))
                specs[-1].parameters["expected_nodes"].append(  # type: ignore[attr-defined]
                    "recorder_ready")
            if script.events:
                # rclpy, imported only by a run that has a script to supervise
                from .supervisor import NODE_NAME, Supervisor
                os.environ.update({k: env[k] for k in (*SAFE_DDS_ENV, "ROS_DOMAIN_ID")})
                supervisor = Supervisor(config.params.simulation.dt_ns, run_id,
                                        controllers=len(config.controllers))
                for key in ("expected_nodes", "ready_nodes"):  # step 0 waits for it too
                    specs[-1].parameters[key].append(NODE_NAME)  # type: ignore[attr-defined]
            processes = [graph.start(s) for s in specs]
            chassis = processes[-1]
            if bag is not None:
                print(f"acm-sim: recording to {bag}", file=sys.stderr, flush=True)

            def tick() -> None:
                if supervisor is not None:
                    script.tick(supervisor, graph, options)
                if monitor is not None:
                    monitor(graph)

            def pause(seconds: float) -> None:
                if supervisor is None or not script.pending:
                    time.sleep(seconds)
                else:  # wake at the next event's sim time, not up to 10 ms (many steps) late
                    supervisor.wait_until(script.pending[0][0], seconds)

            def on_death(process: Process) -> None:
                code = process.popen.returncode
                if not _started(chassis):
                    raise LaunchError(f"node {process.spec.name!r} exited with code {code} "
                                      f"before the run started; its log:\n{process.tail()}",
                                      contract.EXIT_STOPPED)
                if process.spec.name == "recorder" and code == contract.EXIT_BAD_INPUT:
                    raise LaunchError(_unwritable_bag(process, bag))
                step = _sim_step(chassis, config)
                deaths.append({"step": step, "node": process.spec.name, "kind": "node_died",
                               "detail": f"exited with code {code}"})
                print(f"acm-sim: {process.spec.name} died (code {code}) at about step {step}; "
                      "the car drives on", file=sys.stderr, flush=True)

            try:
                wait_for(graph, chassis, timeout=options.timeout, tick=tick,
                         expendable=script.killed, survivable=_survivable, on_death=on_death,
                         pause=pause)
            except LaunchError as exc:
                diverged = _divergence(chassis)
                if diverged is not None:  # one line: the step and the quantity
                    raise LaunchError(diverged, contract.EXIT_STOPPED) from None
                if deaths and exc.exit_code > contract.EXIT_DEGRADED:
                    exc.exit_code = contract.EXIT_DEGRADED  # the lowest code wins
                raise
        finally:
            graph.stop()
            if supervisor is not None:
                supervisor.close()
            remove_orphan_shm(graph.started_at)  # the supervisor's too, now it is closed
    data = np.load(result_file)
    rear = np.zeros((0, 2))
    if supervisor is not None and supervisor.rear_commands:
        rear = np.asarray(supervisor.rear_commands, dtype=np.float64)
    missed = script.missed(config)
    for event in missed:
        print(f"acm-sim: {event['detail']}", file=sys.stderr, flush=True)
    fallbacks = [*read_fallbacks(run_dir), *deaths, *_bag_fallbacks(graph, bag), *missed]
    fallbacks.sort(key=lambda e: (int(e["step"]), str(e["node"])))
    script.mark_scripted(fallbacks, config)
    return RunResult(series=data["series"], digest=str(data["digest"]),
                     wall_time_s=_wall_time(chassis.log_path), scenario=spec(config.manoeuvre),
                     mode="graph", params=config.params,
                     mu=config.params.environment.friction_coefficient,
                     speed=config.params.simulation.speed,
                     rate_hz=config.params.simulation.exchange_rate,
                     controller=config.controller, plant=config.plant,
                     front=_front_commands(config, data["series"], bag), events=script.log,
                     rear_commands=rear, bag=bag, fallbacks=fallbacks)


def _front_commands(config: RunConfig, series: np.ndarray, bag: Path | None) -> np.ndarray:
    """The driver's δf per step: precomputed for an open-loop manoeuvre; a closed-loop one's
    (steered from the state) as recorded on /driver/front_steer_cmd, or without a bag as its
    driver answers the recorded states (the same bits: a test)."""
    front = config.front_commands()
    driver = closed_loop_driver(config.manoeuvre, config.params)
    if driver is None:
        return front
    if bag is None:
        return front_from_states(driver, series[:, STATES])
    from bag_tools.bag_reader import read_messages, stamp_ns  # rosbags, only when recorded

    dt_ns = config.params.simulation.dt_ns
    for _, _, msg in read_messages(bag, [contract.FRONT_STEER_CMD.name]):
        ns = stamp_ns(msg)
        if ns is not None and 0 <= round(ns / dt_ns) < len(front):
            front[round(ns / dt_ns)] = msg.position[0]
    return front


def _divergence(chassis: Process) -> str | None:
    """The chassis' error line if it stopped because its plant diverged (exit 3), else None."""
    if chassis.popen.returncode != contract.EXIT_STOPPED:
        return None
    line = last_error(chassis)
    return f"chassis stopped the run: {line}" if line.startswith(DIVERGED) else None


def _survivable(process: Process) -> bool:
    """A controller or the recorder: the car drives on without them."""
    return process.spec.package in ("yaw_controller", "bag_tools")


def _unwritable_bag(recorder: Process, bag: Path | None) -> str:
    return (f"the recorder stopped (its bag cannot be written): {last_error(recorder)}; "
            f"what it flushed is kept: `bag-tools salvage {bag} --out DIR`")


def _started(chassis: Process) -> bool:
    """Whether the chassis has published step 0 (its log says so)."""
    chassis.log.flush()
    text = chassis.log_path.read_text(encoding="utf-8", errors="replace")
    return any(line.startswith("started:") for line in text.splitlines())


def _sim_step(chassis: Process, config: RunConfig) -> int:
    """The step the chassis reported last (its progress line, about once a second)."""
    line = progress_line(chassis.log_path)
    if line is None:
        return 0
    return round(parse_progress(line)["sim_t"] / config.params.simulation.dt)


def _wall_time(log_path: Path) -> float:
    for line in log_path.read_text(errors="replace").splitlines():
        if line.startswith("done "):
            return float(line.split("wall_t=")[1].split()[0])
    return math.nan


def _bag_fallbacks(graph: Graph, bag: Path | None) -> list[dict[str, Any]]:
    """The recorder's losses: a killed recorder's bag is salvaged in place; a bag that
    misses messages (its metadata says so) is an event too."""
    if bag is None:
        return []
    try:
        recorder = graph.find("recorder")
    except KeyError:
        return []
    if recorder.popen.returncode == contract.EXIT_BAD_INPUT:  # e.g. the disk filled at close
        raise LaunchError(_unwritable_bag(recorder, bag))
    events: list[dict[str, Any]] = []
    # bag_tools (rosbags), imported only by a run that recorded
    from bag_tools.bag_reader import BagError, custom_data

    if not (bag / "metadata.yaml").is_file():
        from bag_tools.salvage import salvage

        try:
            report = salvage(bag, in_place=True)
            detail = (f"recorder exited with code {recorder.popen.returncode}; bag salvaged: "
                      f"{sum(report.counts.values())} messages kept")
        except BagError as exc:
            detail = f"recorder exited with code {recorder.popen.returncode}; salvage: {exc}"
        print(f"acm-sim: {detail}", file=sys.stderr, flush=True)
        events.append({"step": 0, "node": "recorder", "kind": "bag_salvaged", "detail": detail})
    try:
        data = custom_data(bag)
    except BagError:
        return events
    if data.get("acm.complete") == "false":
        missing = json.loads(data.get("acm.missing", "{}") or "{}")
        expected = int(data.get("acm.expected_steps", "0") or 0)
        first = min((expected - n for n in missing.values()), default=0)
        detail = "bag incomplete: " + ", ".join(f"{t} misses {n}" for t, n in missing.items())
        print(f"acm-sim: {detail}", file=sys.stderr, flush=True)
        events.append({"step": max(0, first), "node": "recorder", "kind": "bag_incomplete",
                       "detail": detail})
    return events
