"""Controller export: a plan as ROS ``trajectory_msgs/JointTrajectory`` messages in YAML.

``dualasm export plan.json --format ros -o DIR`` writes, into ``DIR``:

- ``right_arm.yaml``, ``left_arm.yaml``: one ``JointTrajectory`` per arm controller (its six
  joints, names from the plan / URDF), for a ``FollowJointTrajectory`` goal's
  ``trajectory`` or ``ros2 topic pub /<controller>/joint_trajectory
  trajectory_msgs/msg/JointTrajectory "$(cat right_arm.yaml)"``;
- ``both_arms.yaml``: the same for a controller driving all twelve joints;
- ``grippers.yaml``: the gripper commands as timed events, per arm: ``time_from_start`` and
  a ``control_msgs/GripperCommand`` (``position`` = jaw width in m, ``max_effort``).

Each point has ``positions`` (rad), ``velocities`` (rad/s: the trajectory's slopes, 0 where
a segment starts or ends, since every segment starts and stops at rest) and
``time_from_start`` ({sec, nanosec}). ``header.stamp`` is zero: "start now" for a
controller. Times are the plan's, from 0 s.

The C++ library builds and writes all of it (``dualasm/io/controller_export.h``:
``build_controller_export``, ``write_ros_export``), so a C++ cell controller gets the same
structure; this module turns a :class:`~dualasm.plan.Plan` into its arguments.
"""

from __future__ import annotations

from os import PathLike
from pathlib import Path

from ._core import (
    ControllerExport,
    GripperEvent,
    InputError,
    build_controller_export,
    ros_duration,
    write_ros_export,
)

ARMS = ("right", "left")
FORMATS = ("ros",)
#: N: the effort a gripper command asks for (the 2F-85's rated grip force is 20..235 N).
GRIPPER_EFFORT = GripperEvent.DEFAULT_MAX_EFFORT
__all__ = ["ARMS", "FORMATS", "GRIPPER_EFFORT", "controller_export", "export_plan", "ros_messages"]


def controller_export(plan) -> ControllerExport:
    """The plan's :class:`~dualasm._core.ControllerExport` (C++): JointTrajectory per arm and
    both (positions rad, velocities rad/s, time_from_start s), gripper events (s, m, N)."""
    traj = plan.trajectory
    if traj is None:
        raise InputError(f"the plan has no trajectory to export (status {plan.status.label})")
    return build_controller_export(
        traj.times,
        traj.q,
        [(s.start, s.end) for s in traj.segments],
        traj.gripper_widths,
        list(plan.joint_names),
    )


def ros_messages(plan) -> dict[str, dict]:
    """file name → message (plain dicts, as ROS 2 YAML): see the module doc."""
    e = controller_export(plan)
    out = {
        f"{name}.yaml": _trajectory_message(getattr(e, name))
        for name in ("right_arm", "left_arm", "both_arms")
    }
    out["grippers.yaml"] = {
        "events": {
            f"{arm}_gripper": [
                {
                    "time_from_start": _duration(ev.time_from_start),
                    "command": {"position": ev.position, "max_effort": ev.max_effort},
                }
                for ev in events
            ]
            for arm, events in zip(ARMS, e.grippers)
        }
    }
    return out


def export_plan(plan, out_dir: str | PathLike, fmt: str = "ros") -> dict[str, Path]:
    """Write the plan's controller files into ``out_dir`` (created; the files are written
    into a temporary folder inside it and moved in, so a crash leaves none half written).
    Returns file name → path."""
    if fmt not in FORMATS:
        raise InputError(f"export format {fmt!r}: expected one of {', '.join(FORMATS)}")
    written = write_ros_export(controller_export(plan), str(Path(out_dir)))
    return {name: Path(path) for name, path in written.items()}


def _trajectory_message(traj) -> dict:
    return {
        "header": {"stamp": {"sec": 0, "nanosec": 0}, "frame_id": ""},
        "joint_names": list(traj.joint_names),
        "points": [
            {
                "positions": p.positions,
                "velocities": p.velocities,
                "accelerations": [],
                "effort": [],
                "time_from_start": _duration(p.time_from_start),
            }
            for p in traj.points
        ],
    }


def _duration(seconds: float) -> dict:
    sec, nanosec = ros_duration(seconds)
    return {"sec": sec, "nanosec": nanosec}
