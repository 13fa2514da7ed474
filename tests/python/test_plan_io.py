"""Plan: plan.json / trajectory.csv round trip, determinism, the schema, and bad input."""

from __future__ import annotations

import json

import numpy as np
import pytest
from _sample_plan import sample_plan

import dualasm
from dualasm.plan import (
    GRIPPER_COLUMNS,
    SCHEMA,
    SCHEMA_VERSION,
    FunnelStage,
    Plan,
    Status,
    Trajectory,
    read_trajectory_csv,
)


def test_round_trip_is_exact_to_the_file_resolution(plan, tmp_path):
    written = plan.save(tmp_path, pictures=False)
    assert set(written) == {"plan", "trajectory"}
    back = Plan.load(tmp_path / "plan.json")
    assert back.to_json() == plan.to_json()
    assert Plan.load(tmp_path).to_json() == plan.to_json()  # the folder works too
    t0, t1 = plan.trajectory, back.trajectory
    np.testing.assert_allclose(t1.q, t0.q, atol=1e-9, rtol=0)
    np.testing.assert_allclose(t1.times, t0.times, atol=1e-9, rtol=0)
    np.testing.assert_array_equal(t1.attached, t0.attached)
    assert [(s.name, s.start, s.end) for s in t1.segments] == [
        (s.name, s.start, s.end) for s in t0.segments
    ]
    for arm in ("right", "left"):
        np.testing.assert_allclose(
            back.grasps[arm].T_part_tcp, plan.grasps[arm].T_part_tcp, atol=1e-9
        )
    assert list(back.key_configurations) == list(plan.key_configurations)
    assert back.status is Status.success and back.ok
    assert back.timings == plan.timings


def test_same_inputs_same_json_apart_from_timings(robot):
    a, b = sample_plan(robot), sample_plan(robot)
    b.timings = {k: v * 3.7 + 0.01 for k, v in b.timings.items()}
    assert a.to_json(include_timings=False) == b.to_json(include_timings=False)
    assert a.to_json() != b.to_json()
    assert "timings" not in json.loads(a.to_json(include_timings=False))


def test_schema_fields_and_sorted_keys(plan):
    text = plan.to_json()
    d = json.loads(text)
    assert d["schema"] == SCHEMA and d["schema_version"] == SCHEMA_VERSION
    for key in (
        "status", "seed", "task", "versions", "robot", "joint_names", "parts", "table",
        "assembly", "grasps", "key_configurations", "trajectory", "funnel", "timings",
    ):  # fmt: skip
        assert key in d, key
    assert list(d) == sorted(d)
    assert list(d["trajectory"]) == sorted(d["trajectory"])
    assert d["versions"]["dualasm"] == dualasm.__version__
    assert d["grasps"]["right"]["part"] == "block" and d["grasps"]["left"]["part"] == "peg"
    assert d["key_configurations"]["order"][0] == "start"
    assert [s["stage"] for s in d["funnel"]] == [s.stage for s in plan.funnel]
    assert np.array(d["trajectory"]["q"]).shape == (len(plan.trajectory.times), 12)
    assert "-0.0," not in text and "NaN" not in text
    # one matrix row / trajectory sample per line keeps diffs readable
    assert "   [1.0, 0.0, 0.0, 0.4],\n" in text


def test_csv_has_named_columns_and_the_trajectory(plan, tmp_path):
    plan.save(tmp_path, pictures=False)
    cols, data = read_trajectory_csv(tmp_path / "trajectory.csv")
    assert cols == [
        "time",
        *[f"RARM_JOINT{i}" for i in range(6)],
        *[f"LARM_JOINT{i}" for i in range(6)],
        *GRIPPER_COLUMNS,
    ]
    t = plan.trajectory
    np.testing.assert_allclose(data[:, 0], t.times, atol=1e-9)
    np.testing.assert_allclose(data[:, 1:13], t.q, atol=1e-9)
    np.testing.assert_allclose(data[:, 13:], t.gripper_widths, atol=1e-9)


def test_part_poses_follow_the_hands_and_end_assembled(plan, robot):
    poses = plan.part_poses(robot)
    t = plan.trajectory
    T_A, T_B = poses["block"][-1], poses["peg"][-1]
    T_A_B = np.linalg.inv(T_A) @ T_B
    np.testing.assert_allclose(T_A_B, plan.assembly.T_A_B, atol=1e-6)
    np.testing.assert_allclose(T_A, plan.assembly.T_world_A, atol=1e-6)
    for k, arm in enumerate(("right", "left")):
        g = plan.grasps[arm]
        first_held = int(np.argmax(t.attached[:, k]))
        np.testing.assert_allclose(poses[g.part][0], plan.parts[g.part].T_world_part)
        for i in (first_held, len(t.times) - 1):
            tcp = robot.link_pose(robot.tip_link(arm), t.q[i])
            np.testing.assert_allclose(poses[g.part][i] @ g.T_part_tcp, tcp, atol=1e-9)
        # the hand closes on the part where it lies: no jump when it is picked up (up to the
        # IK tolerance of the sample's key configurations)
        np.testing.assert_allclose(poses[g.part][first_held], poses[g.part][0], atol=5e-3)


def test_trajectory_sampling_interpolates(plan):
    t = plan.trajectory
    i = 5
    mid = 0.5 * (t.times[i] + t.times[i + 1])
    q, w, held = t.sample(mid)
    np.testing.assert_allclose(q, 0.5 * (t.q[i] + t.q[i + 1]))
    np.testing.assert_allclose(w, 0.5 * (t.gripper_widths[i] + t.gripper_widths[i + 1]))
    assert held.shape == (2,)
    q_end, _, _ = t.sample(1e9)
    np.testing.assert_allclose(q_end, t.q[-1])
    assert t.segment_at(0).name == "approach"
    assert t.segment_at(len(t.times) - 1).name == "insert"


def test_infeasible_plan_without_trajectory_round_trips(tmp_path):
    p = Plan(
        Status.infeasible,
        seed=3,
        funnel=[
            FunnelStage("assembly orientations", 10),
            FunnelStage("IK", 0, {"unreachable": 10}),
        ],
        message="no assembly orientation reachable by both arms",
    )
    written = p.save(tmp_path, pictures=False)
    assert "trajectory" not in written
    back = Plan.load(tmp_path)
    assert back.status is Status.infeasible and not back.ok
    assert back.trajectory is None and back.funnel[1].reasons == {"unreachable": 10}
    assert back.to_json() == p.to_json()


# ------------------------------------------------------------------------ bad input
def _edit(plan, tmp_path, fn):
    d = json.loads(plan.to_json())
    fn(d)
    path = tmp_path / "plan.json"
    path.write_text(json.dumps(d))
    return path


@pytest.mark.parametrize(
    "edit, message",
    [
        (lambda d: d.update(schema_version=99), "schema_version"),
        (lambda d: d.update(schema="something.else"), "field 'schema'"),
        (lambda d: d.update(status="great"), "status 'great' is not one of"),
        (lambda d: d["trajectory"]["q"].pop(), "trajectory q has shape"),
        (lambda d: d["trajectory"]["times"].__setitem__(3, 0.0), "times must increase"),
        (lambda d: d["grasps"]["right"].pop("T_part_tcp"), "field 'grasps' is malformed"),
        (lambda d: d["grasps"]["left"].update(width=-1), "left grasp width must be >= 0"),
        (lambda d: d["assembly"]["T_world_A"][0].__setitem__(0, 2.0), "not a rigid transform"),
        (lambda d: d["trajectory"]["segments"][0].update(end=10**6), "segment 'approach'"),
        (lambda d: d["key_configurations"]["q"]["start"].pop(), "key configuration 'start'"),
    ],
)
def test_malformed_plan_files_are_rejected(plan, tmp_path, edit, message):
    path = _edit(plan, tmp_path, edit)
    with pytest.raises(dualasm.InputError, match=message) as e:
        Plan.load(path)
    assert str(path) in str(e.value)


def test_missing_and_broken_files(tmp_path):
    with pytest.raises(dualasm.InputError, match="plan file not found"):
        Plan.load(tmp_path / "nope.json")
    (tmp_path / "plan.json").write_text("{not json")
    with pytest.raises(dualasm.InputError, match="not valid JSON"):
        Plan.load(tmp_path)


def test_constructor_checks(plan):
    t = plan.trajectory
    with pytest.raises(dualasm.InputError, match="non-finite"):
        Trajectory(t.times, np.full_like(t.q, np.nan), t.gripper_widths)
    with pytest.raises(dualasm.InputError, match=r"gripper_widths has shape \(\d+, 3\)"):
        Trajectory(t.times, t.q, np.zeros((len(t.times), 3)))
    with pytest.raises(dualasm.InputError, match='must be "right" or "left"'):
        Plan(Status.success, grasps={"middle": plan.grasps["right"]})
    bad = Plan(Status.success, task={"x": np.inf})
    with pytest.raises(dualasm.InputError, match=r"plan.task.x is inf"):
        bad.to_json()
