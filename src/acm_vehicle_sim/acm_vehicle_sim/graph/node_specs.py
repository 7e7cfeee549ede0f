"""The processes of a graph run and their parameters: four corners, the driver, the
controllers, the chassis and the bag recorder."""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

from acm_corner_modules.faults import Fault
from acm_vehicle_model.corners import CORNERS, Corner
from acm_vehicle_model.protocol import contract
from acm_vehicle_sim.engine.inprocess import RunConfig, activations, acts_on_torques, schedules
from driver_scenarios.closed_loop import ClosedLoop
from driver_scenarios.longitudinal import friction
from driver_scenarios.manoeuvres import spec
from yaw_controller import user
from yaw_controller.controllers import CONTROLLERS

from .launcher import NodeSpec
from .options import RunOptions


def controller_node_name(name: str) -> str:
    """``yaw_p``, ``yaw_lqg``; a user controller's ``yaw_<module>_<Class>``."""
    return user.node_name(name)


def common_params(options: RunOptions) -> dict[str, object]:
    """The parameters every node of the run gets."""
    p = options.config.params
    # No use_sim_time: every node stamps from the exchange step, none reads its ROS clock, so
    # none needs a /clock subscription (one delivery per node and step saved).
    common: dict[str, object] = {
        "noop": options.noop,
        "mu": p.environment.friction_coefficient,
        "speed": p.simulation.speed,
        "exchange_rate": p.simulation.exchange_rate,
    }
    if options.vehicle_file is not None:
        common["vehicle_file"] = str(options.vehicle_file.resolve())
    if options.overrides:  # repr: every node parses the very floats the CLI did
        common["overrides"] = ",".join(f"{k}={v!r}" for k, v in options.overrides)
    return common


def node_specs(options: RunOptions, result_file: Path) -> list[NodeSpec]:
    """Every node of the run but the recorder, the chassis last."""
    config = options.config
    common = common_params(options)
    external = options.external_controller
    with_controller = bool(config.controllers) or bool(options.start_at) or external is not None
    faults = {corner: fault for corner, fault in config.faults}
    rear: dict[str, object] = {"wait_for_rear_command": with_controller,
                               "rear_command_from_step": 1 if external is not None
                               else rear_command_from_step(config)}
    corrected = steers_front(options)
    front: dict[str, object] = {"wait_for_front_correction": corrected,
                                "front_correction_from_step": rear_command_from_step(config)}
    full = config.full_corner
    torques: dict[str, object] = ({"wait_for_torque_change": True,
                                   "torque_change_from_step": rear_command_from_step(config)}
                                  if wheel_torques(options) else {})
    corners = [NodeSpec(f"corner_{c.label}", "acm_corner_modules", "corner_module",
                        {**common, "corner": c.label, "plant": config.plant,
                         **(front if c.is_front else rear),
                         "fault": _fault_param(faults.get(c)),
                         **(full_corner_params(config, c) if full else {}), **torques})
               for c in CORNERS]
    schedule = schedules(config)
    controllers = [controller_spec(name, options,
                                   "active" if name == config.controller else "inactive",
                                   schedule=schedule[name])
                   for name in config.controllers]
    longitudinal: dict[str, object] = {"longitudinal": True} if full else {}
    driver = NodeSpec("driver", "driver_scenarios", "driver",
                      {**common, "scenario": spec(config.manoeuvre), **driver_params(config),
                       **longitudinal})
    answering = [s.name for s in (*corners, driver, *controllers)] + (
        [] if external is None else [external])
    chassis = NodeSpec("chassis", "acm_vehicle_sim", "chassis", {
        **common,
        "scenario": spec(config.manoeuvre),
        "plant": config.plant,
        "duration": config.duration,
        "result_file": str(result_file),
        "gyro_noise_std": config.gyro_noise_std,
        "noise_seed": config.noise_seed,
        "real_time_factor": options.rtf or 0.0,
        "expected_nodes": list(answering),
        "ready_nodes": answering,
        **longitudinal,
    })
    return [*corners, driver, *controllers, chassis]


def full_corner_params(config: RunConfig, corner: Corner) -> dict[str, object]:
    """A full corner's parameters: its ABS and traction control, the road's μ under it (0:
    the vehicle's)."""
    mu = friction(config.manoeuvre, corner)
    return {"longitudinal": True, "abs": config.abs_on, "traction_control": config.tcs_on,
            "friction": 0.0 if mu is None else mu}


def driver_params(config: RunConfig) -> dict[str, object]:
    """A closed-loop manoeuvre's course and driver files for the driver node ("" = built-in
    course / packaged driver.yaml)."""
    m = config.manoeuvre
    if not isinstance(m, ClosedLoop):
        return {}
    return {"course": str(Path(m.course_file).resolve()) if m.course_file else "",
            "driver_file": str(Path(m.driver_file).resolve()) if m.driver_file else ""}


def rear_command_from_step(config: RunConfig) -> int:
    """The first step whose rear-corner answer waits for a rear command (the corner node's
    ``rear_command_from_step``): 1 with a controller active from step 0, k + 1 for the first
    one scheduled at step k, -1 (from the first command) for one a shell or --start-at
    brings."""
    first = activations(config)
    return first[0][0] + 1 if first else -1


def _fault_param(fault: Fault | None) -> str:
    if fault is None:
        return "none"
    value = f":{fault.value!r}" if fault.kind.value in ("offset", "reduced_rate") else ""
    return f"{fault.kind.value}{value}@{fault.start!r}"


def steers_front(options: RunOptions) -> bool:
    """Whether a controller of the run (active, standby or started later) corrects the
    front: then every controller node publishes the correction when active, and the front
    corners wait for it (``contract.FRONT_CORRECTION``)."""
    names = [*options.config.controllers, *(name for _, name in options.start_at)]
    return any(user.steers_front(name, options.config.controller_path) if user.is_user_spec(name)
               else CONTROLLERS[name].steers_front for name in names if name)


def wheel_torques(options: RunOptions) -> bool:
    """Whether a controller of the run (active, standby or started later) acts on the wheel
    torques: then every controller node publishes its changes when active, reads every
    corner's state and the driver's requests, and the corners wait for the changes
    (``contract.WHEEL_TORQUES``)."""
    names = [*options.config.controllers, *(name for _, name in options.start_at)]
    return any(acts_on_torques(name, options.config.controller_path) for name in names if name)


def controller_spec(name: str, options: RunOptions, initial_state: str, *,
                    schedule: Sequence[str] = (), join: bool = False) -> NodeSpec:
    parameters: dict[str, object] = {**common_params(options), "controller": name,
                                     "initial_state": initial_state, "join": join,
                                     "front_correction": steers_front(options),
                                     "wheel_torques": wheel_torques(options),
                                     "bounded_reference": options.config.bounded_reference}
    if options.config.full_corner:
        parameters["longitudinal"] = True
    if schedule:
        parameters["schedule"] = list(schedule)
    if user.is_user_spec(name):
        config = options.config
        parameters["step_budget"] = config.step_budget
        parameters["controller_path"] = os.pathsep.join(config.controller_path)
    if options.design_file is not None:
        parameters["design_file"] = str(options.design_file.resolve())
    return NodeSpec(controller_node_name(name), "yaw_controller", "yaw_controller", parameters)


def step_topics(options: RunOptions) -> list[str]:
    """The topics that carry exactly one message per exchange step in this run (a killed or
    a started controller's do not)."""
    config = options.config
    names = contract.per_step_topics(config.plant)
    if not options.kill_at and not options.start_at:
        names += [contract.controller_signals(controller_node_name(n)).name
                  for n in config.controllers]
        if config.controller is not None or options.external_controller is not None:
            names.append(contract.REAR_STEER_CMD.name)
            if steers_front(options):
                names.append(contract.FRONT_CORRECTION.name)
            if wheel_torques(options):
                names.append(contract.WHEEL_TORQUES.name)
    return names


def recorder_spec(options: RunOptions, bag: Path) -> NodeSpec:
    """The bag recorder; it creates the node ``recorder_ready`` once it has matched every
    publisher of step 0, and the chassis waits for that before it starts. It knows how
    many messages each per-step topic must end with (``expected_steps``)."""
    config = options.config
    p = config.params
    parameters: dict[str, object] = {
        "bag_path": str(bag), "storage": options.bag_storage,
        "ready_node": "recorder_ready", "scenario": spec(config.manoeuvre),
        "mu": p.environment.friction_coefficient, "speed": p.simulation.speed,
        "exchange_rate": p.simulation.exchange_rate,
        "controller": config.controller or "none", "duration": config.duration,
        "expected_steps": config.steps + 1, "expected_topics": step_topics(options),
        # Step 0 waits until the recorder has matched what is published from it on.
        "ready_topics": contract.per_step_topics(config.plant),
        "custom_data": [f"plant={config.plant}"],
    }
    if options.vehicle_file is not None:
        parameters["vehicle_file"] = str(options.vehicle_file.resolve())
    return NodeSpec("recorder", "bag_tools", "recorder", parameters)
