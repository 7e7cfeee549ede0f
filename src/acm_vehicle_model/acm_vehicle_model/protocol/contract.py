"""The graph's interface, defined once: topic names, message types, frames and QoS.

Plain values only (no rclpy import); ``acm_ros.runtime`` turns them into
rclpy objects.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

# Frames (REP 103 / REP 105).
ODOM_FRAME = "odom"  # earth-fixed, z up, origin at the start position
BASE_FRAME = "base_link"  # body frame at the centre of gravity


def wheel_frame(corner: str) -> str:
    """Wheel frame: origin at the contact point, x along the wheel heading in the road plane,
    z vertical; it is rotated by the steering angle δ about z relative to base_link."""
    return f"{corner}_wheel"


def steer_joint(corner: str) -> str:
    return f"{corner}_steer_joint"


def spin_joint(corner: str) -> str:
    """The full corner's wheel spin joint (its second entry in the corner state)."""
    return f"{corner}_spin_joint"


def health_entry(corner: str) -> str:
    """The full corner's health entry (its third in the corner state; not a joint: its
    transform's translation.x carries the health bits, .y the friction estimate μ̂)."""
    return f"{corner}_health"


def wheel_joint(corner: str) -> str:
    """The wheel's entry in WHEELS (multibody plant): its hub frame, before steering."""
    return f"{corner}_wheel"


FRONT_STEER_JOINT = "front_steer"
REAR_STEER_JOINT = "rear_steer"
FRONT_CORRECTION_JOINT = "front_correction"


@dataclass(frozen=True)
class Topic:
    name: str
    type: str  # ROS interface name
    unit: str
    frame: str
    publisher: str


CLOCK = Topic("/clock", "rosgraph_msgs/msg/Clock", "s", "-", "chassis")
ODOM = Topic("/vehicle/odom", "nav_msgs/msg/Odometry", "m, rad, m/s, rad/s",
             f"{ODOM_FRAME} -> {BASE_FRAME} (twist in {BASE_FRAME})", "chassis")
IMU = Topic("/vehicle/imu", "sensor_msgs/msg/Imu", "rad/s, m/s^2", BASE_FRAME, "chassis")
FRONT_STEER_CMD = Topic("/driver/front_steer_cmd", "sensor_msgs/msg/JointState",
                        "rad, N*m (position[0] = δf; with the full corner also each front "
                        "wheel's angle (fl_steer_joint, fr_steer_joint) and each wheel's "
                        "signed torque request, effort of <c>_spin_joint: > 0 drives, < 0 "
                        "brakes)", "-", "driver")
# The multibody plant's per-wheel contact state, one entry per corner in corner order (FL, FR,
# RL, RR): published only on that plant, where it is the corners' input instead of ODOM.
# Every value a float64 copied as it is (no quaternion round trip), so the graph computes the
# in-process run's bits; γ is therefore a plain number in twist[i].angular.x, not a rotation.
WHEELS = Topic("/vehicle/wheels", "sensor_msgs/msg/MultiDOFJointState",
               "m, m/s, rad, N (joint_names[i] = <c>_wheel; transforms[i].translation = "
               "contact point in odom, rotation identity; twist[i].linear.x, .y = contact-point "
               "velocity in the hub frame; twist[i].angular.x = inclination γ [rad], an angle "
               "about the hub x axis, > 0: top leans right; wrench[i].force.z = vertical load "
               "F_z, > 0 up)",
               f"{ODOM_FRAME} (translation); hub frame of <c> (twist, wrench): contact point, "
               "x along the body's heading in the road plane, z up", "chassis")
REAR_STEER_CMD = Topic("/yaw_controller/rear_steer_cmd", "sensor_msgs/msg/JointState",
                       "rad (position[0] = δr)", "-", "yaw controller")
# Only in a graph with a four-wheel-steering controller (active or standby): the active
# controller's Δδf of each step, which the front corners add to the driver's δf; without
# it the front corners steer the driver's command alone, exactly as before.
FRONT_CORRECTION = Topic("/yaw_controller/front_correction", "sensor_msgs/msg/JointState",
                         "rad (position[0] = Δδf, added to the driver's δf)", "-",
                         "yaw controller")

# Only in a graph with a controller that acts on the wheel torques (ESC, torque vectoring,
# ICC; active or standby): the active controller's torque change ΔT of each corner and step,
# which each corner adds to the driver's request from step k+1; without it the corners take
# the driver's requests alone, exactly as before.
WHEEL_TORQUES = Topic("/yaw_controller/wheel_torques", "sensor_msgs/msg/JointState",
                      "N*m (name[i] = <c>_spin_joint in corner order, effort[i] = ΔT_i: > 0 "
                      "drives more or brakes less, < 0 brakes more)", "-", "yaw controller")


DIAGNOSTICS = Topic("/diagnostics", "diagnostic_msgs/msg/DiagnosticArray",
                    "status of each corner module: fallback, fault, rejected/saturated/missed "
                    "commands", "-", "corner modules")
ACTIVE_CONTROLLER = Topic("/yaw_controller/active", "std_msgs/msg/String",
                          "node name of the active controller, or 'none'", "-",
                          "yaw controllers")


def controller_signals(node: str) -> Topic:
    return Topic(f"/yaw_controller/{node}/signals", "geometry_msgs/msg/Vector3Stamped",
                 "rad/s, rad (vector.x = Ψ̇des, vector.y = ΔΨ̇ = Ψ̇ − Ψ̇des, vector.z = Kalman "
                 "estimate β̂; 0 for P, which has no estimate)", BASE_FRAME, node)


def corner_state(corner: str) -> Topic:
    """One message per corner and step: the wheel's steering joint with its tire wrench
    (and, with the full corner, its spin joint and F_x)."""
    return Topic(f"/corner/{corner}/state", "sensor_msgs/msg/MultiDOFJointState",
                 "m, rad, rad/s, N (joint_names[0] = <c>_steer_joint; transforms[0]: "
                 "translation = contact point, rotation = δ about z, δ = 2·atan2(q_z, q_w); "
                 "twist[0].angular.z = δ̇; wrench[0].force.y = F_y, .z = F_N in <c>_wheel; "
                 "the full corner adds wrench[0].force.x = F_x and joint_names[1] = "
                 "<c>_spin_joint: transforms[1].rotation = the wheel's angle θ about y, "
                 "θ = 2·atan2(q_y, q_w), twist[1].angular.y = its spin Ω; and joint_names[2] "
                 "= <c>_health, not a joint: transforms[2].translation.x = the health bits, "
                 "0 healthy, 1 steering lost, 2 steering slow, 4 drive lost, 8 brake lost, "
                 "16 brake stuck; translation.y = the corner's friction estimate μ̂)",
                 f"{BASE_FRAME} -> {wheel_frame(corner)}", f"corner_{corner}")


@dataclass(frozen=True)
class QosSpec:
    reliable: bool
    transient_local: bool
    depth: int


# Lockstep traffic must not be lost: reliable; transient-local so that a subscriber that
# matches late (discovery race at start-up) still receives what was sent before it matched;
# 1000 samples (5 s at 200 Hz) of history, so that a reader outside the lockstep (the bag
# recorder) may fall that far behind without losing a message.
LOCKSTEP_QOS = QosSpec(reliable=True, transient_local=True, depth=1000)
# Last value for late joiners (which controller is active).
LATCHED_QOS = QosSpec(reliable=True, transient_local=True, depth=1)
# /clock as rclpy's time source expects it (best-effort subscribers are compatible).
# Transient-local: a node that subscribes late (the driver at start-up) still gets the
# step it must answer; the lockstep cannot move on without that answer.
CLOCK_QOS = QosSpec(reliable=True, transient_local=True, depth=1000)
# A reader that needs only the current sim time (the launcher's supervisor, which kills and
# starts controllers as sim time passes): a 1000-deep queue let its view of the clock fall
# a second behind the graph on a loaded machine.
SIM_TIME_QOS = QosSpec(reliable=True, transient_local=True, depth=1)
# Writer timing of those QoS in Fast DDS (heartbeat period, NACK suppression): an XML
# profile, because rmw_fastrtps takes these from the default profile only (why: in the file).
FASTDDS_PROFILE = Path(__file__).parent.parent / "data" / "fastdds_profile.xml"


# --- runs: membership, readiness, fallback events ------------------------------------------
# A run is the set of nodes one launcher started. Each node's DDS participant carries the
# run's ROS enclave (rmw puts it in the participant's user data; the graph API reports it per
# node), so a node tells a publisher of its run from any other on the same domain. The
# launcher exports the run id in RUN_ENV; ``enclave_args`` turns it into ``--enclave`` (in
# ``shell.runtime.run_node``).
# A process written in another language joins a run with ``--ros-args --enclave
# /acm_sim/run_<id>`` (the id is printed by ``acm-sim run``); a publisher without it on a
# lockstep topic is foreign and stops the run (exit code EXIT_ISOLATION).
RUN_ENV = "ACM_SIM_RUN"
ENCLAVE_ROOT = "/acm_sim"
DEFAULT_ENCLAVE = "/"  # rcl's enclave of a process started without one


def run_enclave(run_id: str) -> str:
    """The ROS enclave of run ``run_id`` (a token of letters, digits and underscores)."""
    if not run_id or not all(ch.isalnum() or ch == "_" for ch in run_id):
        raise ValueError(f"{RUN_ENV}: {run_id!r} is not a run id (letters, digits, _)")
    return f"{ENCLAVE_ROOT}/run_{run_id}"


def own_enclave() -> str:
    """The enclave this process runs in: its run's (RUN_ENV), else rcl's default."""
    run_id = os.environ.get(RUN_ENV, "")
    return run_enclave(run_id) if run_id else DEFAULT_ENCLAVE


def enclave_args() -> list[str]:
    """ROS arguments that put this process's participant in its run's enclave."""
    enclave = own_enclave()
    return [] if enclave == DEFAULT_ENCLAVE else ["--ros-args", "--enclave", enclave]


# Each node that answers a lockstep step announces on READY (its node name, once) when it
# can answer: built, warm, every lockstep subscription matched. The chassis publishes step 0
# only when every expected node has announced, so no wall-clock wait starts before then.
READY = Topic("/acm_sim/ready", "std_msgs/msg/String",
              "node name of a node ready to answer step 0", "-", "every lockstep node")
# Each node sends once (transient-local for the chassis, which may subscribe later); the
# reader's depth holds every node's announcement (with depth 1 they overwrite each other).
READY_QOS = QosSpec(reliable=True, transient_local=True, depth=100)
# Where a node appends its wall-clock fallbacks (one JSON object per line, see
# ``shell.guard.FallbackLog``): the launcher exports the run directory in EVENTS_ENV.
EVENTS_ENV = "ACM_SIM_EVENTS"

# Exit codes of every node and of `acm-sim` (docs/graph.md#exit-codes; lowest non-zero wins).
EXIT_OK = 0
EXIT_BAD_INPUT = 2
EXIT_STOPPED = 3  # a silent or dead node stopped the run, or the plant diverged
EXIT_IDLE = 4  # a node heard nothing from the graph for idle_timeout
EXIT_DEGRADED = 5  # finished, but a wall-clock fallback or a lost node: not reproducible
EXIT_ISOLATION = 6  # domain held by another run, or a foreign publisher on a lockstep topic
EXIT_INTERRUPTED = 130


def per_step_topics(plant: str = "simple") -> list[str]:
    """What chassis, corners and driver publish once per exchange step, from step 0 on,
    whatever the controllers do, on ``plant`` (``plant.PLANTS``: WHEELS on the multibody
    plant only); the full corner adds none (its torque requests ride in FRONT_STEER_CMD)."""
    from ..corners import CORNERS  # corners -> numba: only when asked

    names = [CLOCK.name, ODOM.name, IMU.name, FRONT_STEER_CMD.name]
    if plant == "multibody":
        names.append(WHEELS.name)
    return names + [corner_state(c.label).name for c in CORNERS]


def lockstep_topics() -> list[str]:
    """Every topic a lockstep node publishes or reads, on either plant: the run-membership
    checks watch them."""
    return [*per_step_topics("multibody"), REAR_STEER_CMD.name,
            FRONT_CORRECTION.name, WHEEL_TORQUES.name, READY.name]
