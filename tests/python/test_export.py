"""Controller export (issue 15 item 5): ROS JointTrajectory YAML, read back by PyYAML (an
independent reader) and checked against the message definitions and the plan."""

from __future__ import annotations

import numpy as np
import pytest
import yaml
from _cli import run_cli

import dualasm
from dualasm.export import export_plan, ros_messages

#: Fields of trajectory_msgs/JointTrajectory and JointTrajectoryPoint (ROS 2), and of a
#: builtin_interfaces/Duration: what `ros2 topic pub` and a FollowJointTrajectory goal take.
TRAJECTORY = {"header", "joint_names", "points"}
POINT = {"positions", "velocities", "accelerations", "effort", "time_from_start"}
DURATION = {"sec", "nanosec"}


def seconds(d) -> float:
    assert set(d) == DURATION and 0 <= d["nanosec"] < 10**9
    return d["sec"] + d["nanosec"] * 1e-9


def test_files_parse_as_joint_trajectories_matching_the_plan(plan, tmp_path):
    written = export_plan(plan, tmp_path / "ros")
    assert set(written) == {"right_arm.yaml", "left_arm.yaml", "both_arms.yaml", "grippers.yaml"}
    traj = plan.trajectory
    for name, cols in (("right_arm", slice(0, 6)), ("left_arm", slice(6, 12)),
                       ("both_arms", slice(0, 12))):  # fmt: skip
        msg = yaml.safe_load(written[f"{name}.yaml"].read_text())
        assert set(msg) == TRAJECTORY
        assert msg["joint_names"] == plan.joint_names[cols]
        assert len(msg["points"]) == len(traj.times)
        Q = np.array([p["positions"] for p in msg["points"]])
        np.testing.assert_array_equal(Q, traj.q[:, cols])  # exact: floats written round-trip
        t = np.array([seconds(p["time_from_start"]) for p in msg["points"]])
        np.testing.assert_allclose(t, traj.times - traj.times[0], atol=1e-9)
        assert np.all(np.diff(t) > 0)
        for p in msg["points"]:
            assert set(p) == POINT and len(p["velocities"]) == Q.shape[1]
        V = np.array([p["velocities"] for p in msg["points"]])
        for s in traj.segments:  # every segment starts and stops at rest
            assert not V[s.start].any() and not V[s.end].any()
        # The velocities integrate back to the positions (trapezoid rule, within a segment).
        s = max(traj.segments, key=lambda s: s.end - s.start)
        a, b = s.start, s.end
        moved = np.trapezoid(V[a : b + 1], t[a : b + 1], axis=0)
        np.testing.assert_allclose(moved, Q[b] - Q[a], atol=0.05 * np.abs(Q[b] - Q[a]).max() + 1e-6)


def test_gripper_events_follow_the_jaw_widths(plan, tmp_path):
    events = yaml.safe_load(export_plan(plan, tmp_path)["grippers.yaml"].read_text())["events"]
    w, t = plan.trajectory.gripper_widths, plan.trajectory.times
    for k, arm in enumerate(("right", "left")):
        ev = events[f"{arm}_gripper"]
        assert ev[0]["command"]["position"] == pytest.approx(w[0, k])
        changes = np.flatnonzero(np.abs(np.diff(w[:, k])) > 1e-9)
        starts = [i for i in changes if i == 0 or i - 1 not in set(changes)]
        assert len(ev) == 1 + len(starts)
        for e, i in zip(ev[1:], starts):
            assert seconds(e["time_from_start"]) == pytest.approx(t[i] - t[0], abs=1e-9)
            assert e["command"]["max_effort"] > 0
        assert ev[-1]["command"]["position"] == pytest.approx(w[-1, k])


def test_the_messages_are_what_the_files_hold(plan, tmp_path):
    written = export_plan(plan, tmp_path)
    for name, message in ros_messages(plan).items():
        assert yaml.safe_load(written[name].read_text()) == message


def test_cli_exports_beside_the_plan_and_refuses_a_plan_without_trajectory(plan, tmp_path):
    plan.save(tmp_path / "out", pictures=False)
    r = run_cli("export", str(tmp_path / "out"), cwd=tmp_path, db=tmp_path / "g.sqlite")
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "out" / "ros" / "both_arms.yaml").is_file()
    empty = dualasm.Plan(dualasm.Status.infeasible, joint_names=plan.joint_names)
    empty.save(tmp_path / "none", pictures=False)
    r = run_cli("export", str(tmp_path / "none"), cwd=tmp_path, db=tmp_path / "g.sqlite")
    assert r.returncode == 3 and "no trajectory to export" in r.stderr
    (tmp_path / "file").write_text("x")
    r = run_cli("export", str(tmp_path / "out"), "-o", str(tmp_path / "file"), cwd=tmp_path,
                db=tmp_path / "g.sqlite")  # fmt: skip
    assert r.returncode == 3 and "is not a folder" in r.stderr
