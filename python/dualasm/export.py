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
"""

from __future__ import annotations

import math
import os
import shutil
import tempfile
from os import PathLike
from pathlib import Path

import numpy as np

from ._core import InputError

ARMS = ("right", "left")
FORMATS = ("ros",)
#: N: the effort a gripper command asks for (the 2F-85's rated grip force is 20..235 N).
GRIPPER_EFFORT = 100.0


def ros_messages(plan) -> dict[str, dict]:
    """file name → message (plain dicts, as ROS 2 YAML): see the module doc."""
    traj = plan.trajectory
    if traj is None:
        raise InputError(f"the plan has no trajectory to export (status {plan.status.label})")
    velocities = _velocities(traj)
    out = {}
    for name, columns in (("right_arm", range(0, 6)), ("left_arm", range(6, 12)),
                          ("both_arms", range(12))):  # fmt: skip
        cols = list(columns)
        out[f"{name}.yaml"] = {
            "header": {"stamp": {"sec": 0, "nanosec": 0}, "frame_id": ""},
            "joint_names": [plan.joint_names[c] for c in cols],
            "points": [
                {
                    "positions": traj.q[i, cols].tolist(),
                    "velocities": velocities[i, cols].tolist(),
                    "accelerations": [],
                    "effort": [],
                    "time_from_start": _duration(traj.times[i] - traj.times[0]),
                }
                for i in range(len(traj.times))
            ],
        }
    out["grippers.yaml"] = {"events": _gripper_events(traj)}
    return out


def export_plan(plan, out_dir: str | PathLike, fmt: str = "ros") -> dict[str, Path]:
    """Write the plan's controller files into ``out_dir`` (created; the files are written
    into a temporary folder beside it and moved in, so a crash leaves none half written).
    Returns file name → path."""
    if fmt not in FORMATS:
        raise InputError(f"export format {fmt!r}: expected one of {', '.join(FORMATS)}")
    messages = ros_messages(plan)
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise InputError(f"export folder {out} exists and is not a folder")
    out.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=".export-", dir=out))
    try:
        for name, message in messages.items():
            (tmp / name).write_text(to_yaml(message), encoding="utf-8")
        for name in messages:
            os.replace(tmp / name, out / name)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return {name: out / name for name in messages}


def _velocities(traj) -> np.ndarray:
    """(T, 12) rad/s: central differences within each segment, 0 at its ends."""
    q, t = traj.q, traj.times
    v = np.zeros_like(q)
    spans = [(s.start, s.end) for s in traj.segments] or [(0, len(t) - 1)]
    for a, b in spans:
        if b - a >= 2:
            v[a + 1 : b] = (q[a + 2 : b + 1] - q[a : b - 1]) / (t[a + 2 : b + 1] - t[a : b - 1])[
                :, None
            ]
    for a, b in spans:
        v[a] = v[b] = 0.0
    return v


def _gripper_events(traj) -> dict[str, list[dict]]:
    """Per arm: a command whenever its jaw width starts changing, to the width it reaches."""
    events: dict[str, list[dict]] = {}
    w, t = traj.gripper_widths, traj.times
    for k, arm in enumerate(ARMS):
        out = [{"time_from_start": _duration(0.0), "command": _grip(w[0, k])}]
        i = 0
        while i < len(t) - 1:
            if abs(w[i + 1, k] - w[i, k]) > 1e-9:
                j = i + 1
                while j < len(t) - 1 and abs(w[j + 1, k] - w[j, k]) > 1e-9:
                    j += 1
                out.append({"time_from_start": _duration(t[i] - t[0]), "command": _grip(w[j, k])})
                i = j
            else:
                i += 1
        events[f"{arm}_gripper"] = out
    return events


def _grip(width: float) -> dict:
    return {"position": float(width), "max_effort": GRIPPER_EFFORT}


def _duration(seconds: float) -> dict:
    ns = int(round(float(seconds) * 1e9))
    return {"sec": ns // 1_000_000_000, "nanosec": ns % 1_000_000_000}


def to_yaml(value, indent: int = 0) -> str:
    """Block-style YAML of plain dicts / lists / numbers / strings (lists of numbers in flow
    style, one point per line); floats with 17 significant digits, exact to the bit."""
    return "".join(_yaml_lines(value, indent)) or "{}\n"


def _yaml_lines(value, indent: int):
    pad = " " * indent
    if isinstance(value, dict):
        for k, v in value.items():
            if isinstance(v, (dict, list)) and v and not _flat(v):
                yield f"{pad}{k}:\n"
                yield from _yaml_lines(v, indent + 2)
            else:
                yield f"{pad}{k}: {_scalar(v)}\n"
    elif isinstance(value, list):
        for v in value:
            lines = list(_yaml_lines(v, indent + 2)) if isinstance(v, dict) else None
            if lines:
                yield f"{pad}- {lines[0].lstrip()}"
                yield from lines[1:]
            else:
                yield f"{pad}- {_scalar(v)}\n"


def _flat(v) -> bool:
    return isinstance(v, list) and all(not isinstance(x, (dict, list)) for x in v)


def _scalar(v) -> str:
    if isinstance(v, list):
        return "[" + ", ".join(_scalar(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{}"
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, (float, np.floating)):
        x = float(v)
        if not math.isfinite(x):
            raise InputError(f"cannot export a non-finite number ({x})")
        return repr(x)
    return '"' + str(v).replace("\\", "\\\\").replace('"', '\\"') + '"'
