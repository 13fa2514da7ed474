"""The C++ controller export (dualasm/io/controller_export.h) against a numpy reference of the
rules (the Python implementation it replaced) on the bundled sample plan, and its files read
back by PyYAML."""

from __future__ import annotations

import copy
from pathlib import Path

import numpy as np
import pytest
import yaml

from dualasm import _core
from dualasm.export import controller_export, export_plan, ros_messages


def reference_velocities(traj) -> np.ndarray:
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


def reference_events(traj, k) -> list[tuple[float, float]]:
    """(time from start s, width m): t = 0, then where each run of jaw motion starts."""
    w, t = traj.gripper_widths[:, k], traj.times
    moving = np.abs(np.diff(w)) > 1e-9
    out = [(0.0, w[0])]
    for i in np.flatnonzero(moving):
        if i == 0 or not moving[i - 1]:
            j = i + 1
            while j < len(w) - 1 and moving[j]:
                j += 1
            out.append((t[i] - t[0], w[j]))
    return out


def test_cpp_export_equals_the_reference_on_the_sample_plan(plan):
    traj = plan.trajectory
    assert len(traj.segments) > 1 and np.ptp(traj.gripper_widths) > 0  # the case is not trivial
    e = controller_export(plan)
    V = reference_velocities(traj)
    for name, cols in (("right_arm", slice(0, 6)), ("left_arm", slice(6, 12)),
                       ("both_arms", slice(0, 12))):  # fmt: skip
        jt = getattr(e, name)
        assert jt.joint_names == plan.joint_names[cols]
        np.testing.assert_array_equal([p.positions for p in jt.points], traj.q[:, cols])
        np.testing.assert_array_equal([p.velocities for p in jt.points], V[:, cols])  # bitwise
        np.testing.assert_array_equal(
            [p.time_from_start for p in jt.points], traj.times - traj.times[0]
        )
    for k in range(2):
        got = [(ev.time_from_start, ev.position) for ev in e.grippers[k]]
        assert got == reference_events(traj, k)
        assert all(
            ev.max_effort == _core.GripperEvent.DEFAULT_MAX_EFFORT == 100.0 for ev in e.grippers[k]
        )


def test_cpp_files_parse_to_the_reference(plan, tmp_path):
    traj = plan.trajectory
    written = _core.write_ros_export(controller_export(plan), str(tmp_path))
    assert list(written) == ["right_arm.yaml", "left_arm.yaml", "both_arms.yaml", "grippers.yaml"]
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(written)  # no temporary left
    msg = yaml.safe_load(Path(written["both_arms.yaml"]).read_text())
    V = np.array([p["velocities"] for p in msg["points"]])
    assert all(type(x) is float for p in msg["points"] for x in p["velocities"])
    np.testing.assert_array_equal(V, reference_velocities(traj))
    ev = yaml.safe_load(Path(written["grippers.yaml"]).read_text())["events"]["left_gripper"]
    ns = [e["time_from_start"]["sec"] * 10**9 + e["time_from_start"]["nanosec"] for e in ev]
    ref = reference_events(traj, 1)
    assert ns == [round(t * 1e9) for t, _ in ref]
    assert [e["command"]["position"] for e in ev] == [w for _, w in ref]


@pytest.mark.parametrize("x", [1e-05, -3e-12, 1e16, 2.5e300, 0.1, 1.0, -0.0, 5e-324, 1 / 3])
def test_yaml_doubles_read_back_as_the_same_float(x):
    back = yaml.safe_load(_core.yaml_double(x))
    assert type(back) is float and np.float64(back).tobytes() == np.float64(x).tobytes()


def test_bad_sizes_name_the_argument(plan):
    traj = plan.trajectory
    args = dict(times=traj.times, q=traj.q, segments=[], gripper_widths=traj.gripper_widths,
                joint_names=list(plan.joint_names))  # fmt: skip
    for key, bad, needle in (
        ("q", traj.q[:, :11], "q has shape"),
        ("times", traj.times[:-1], "times has shape"),
        ("gripper_widths", traj.gripper_widths[:-1], "gripper_widths has shape"),
        ("joint_names", plan.joint_names[:6], "joint_names has 6 names"),
        ("segments", [(0, len(traj.times))], "segments has span"),
        ("q", np.where(traj.q == traj.q[0, 0], np.nan, traj.q), "q has non-finite"),
    ):
        with pytest.raises(_core.InputError, match=needle):
            _core.build_controller_export(**{**args, key: bad})


def test_tiny_and_huge_values_survive_the_files(plan, tmp_path):
    """YAML 1.1 reads "1e-05" as a string: the files must still hold floats equal to the plan."""
    p = copy.deepcopy(plan)
    p.trajectory.q[3, 0] = 1e-05
    p.trajectory.q[4, 7] = -2e-07
    messages = ros_messages(p)
    written = export_plan(p, tmp_path)
    for name, message in messages.items():
        assert yaml.safe_load(written[name].read_text()) == message
    pos = messages["both_arms.yaml"]["points"][3]["positions"]
    assert pos[0] == 1e-05 and "1.0e-05" in written["both_arms.yaml"].read_text()
