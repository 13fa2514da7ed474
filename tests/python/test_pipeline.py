"""End to end: dualasm demo / plan, re-verification, determinism, infeasible and bad input."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from _cli import run_cli

import dualasm
from dualasm.cli import EXIT_BAD_INPUT, EXIT_INFEASIBLE
from dualasm.pipeline import make_robot, part_poses_at, verify
from dualasm.task import bundled_tasks, load_task

REPO = Path(__file__).resolve().parents[2]
PEG_HOLE = bundled_tasks()["peg_hole"]


@pytest.fixture(scope="module")
def demo(tmp_path_factory):
    work = tmp_path_factory.mktemp("demo")
    r = run_cli("demo", cwd=work, db=work / "grasps.sqlite")
    return work, r


def test_demo_writes_every_output(demo):
    work, r = demo
    assert r.returncode == 0, r.stderr + r.stdout
    out = work / "dualasm-demo"
    for name in ("plan.json", "trajectory.csv", "assembly.png", "keyframes.png", "joints.png",
                 "funnel.png"):  # fmt: skip
        assert (out / name).is_file() and (out / name).stat().st_size > 0, name
        assert name in r.stdout
    assert "[4/5] motion" in r.stderr  # progress per stage


def test_demo_plan_reverifies(demo):
    work, _ = demo
    plan = dualasm.Plan.load(work / "dualasm-demo" / "plan.json")
    assert plan.status == dualasm.Status.success
    robot = dualasm.Robot.nextage()
    assert verify(plan, robot) == []
    # Independently: FK of the final configuration puts B at T_A_B relative to A.
    task = load_task(PEG_HOLE)
    final = part_poses_at(plan, robot, len(plan.trajectory.times) - 1)
    T_A_B = np.linalg.inv(final["block"]) @ final["peg"]
    np.testing.assert_allclose(T_A_B[:3, 3], task.assembly.T_base_other[:3, 3], atol=1e-3)
    R = task.assembly.T_base_other[:3, :3].T @ T_A_B[:3, :3]
    assert np.arccos(np.clip((np.trace(R) - 1) / 2, -1, 1)) < 1e-3
    # Both parts are held at the end of the insertion, each by the arm its grasp names; the
    # full cycle (the default) then lets go of both.
    insert = next(s for s in plan.trajectory.segments if s.name == "insert")
    assert plan.trajectory.attached[insert.end].all()
    assert not plan.trajectory.attached[-1].any()
    assert {g.part for g in plan.grasps.values()} == {"block", "peg"}


def test_verify_catches_an_insertion_that_turns(demo):
    work, _ = demo
    plan = dualasm.Plan.load(work / "dualasm-demo" / "plan.json")
    robot = dualasm.Robot.nextage()
    insert = next(s for s in plan.trajectory.segments if s.name == "insert")
    mid = (insert.start + insert.end) // 2
    plan.trajectory.q[mid, 11] += 0.02  # the left wrist turns the peg by 20 mrad mid-insertion
    problems = verify(plan, robot)
    assert any("insertion is not straight" in m and "turns by 20.00 mrad" in m for m in problems)


def test_csv_matches_plan(demo):
    work, _ = demo
    plan = dualasm.Plan.load(work / "dualasm-demo" / "plan.json")
    rows = (work / "dualasm-demo" / "trajectory.csv").read_text().splitlines()
    header = rows[0].split(",")
    assert header[:2] == ["time", "RARM_JOINT0"] and header[-1] == "left_gripper_width"
    assert len(rows) - 1 == len(plan.trajectory.times)


def test_same_task_and_seed_give_identical_plans(tmp_path):
    a = dualasm.plan(PEG_HOLE, grasp_db=tmp_path / "g.sqlite")
    b = dualasm.plan(PEG_HOLE, grasp_db=tmp_path / "g.sqlite")  # warm database this time
    assert a.status == dualasm.Status.success
    assert a.to_json(include_timings=False) == b.to_json(include_timings=False)


def test_infeasible_task_exits_with_its_code_and_funnel(tmp_path):
    text = PEG_HOLE.read_text().replace(
        "[search]\n", "[search]\nposition = [1.5, 0.0, 0.5]  # far out of reach\n"
    )
    task = tmp_path / "task.toml"
    task.write_text(text)
    for stl in ("block.stl", "peg.stl"):
        (tmp_path / stl).write_bytes((PEG_HOLE.parent / stl).read_bytes())
    r = run_cli("plan", str(task), "-o", "out", "--no-pictures", cwd=tmp_path,
                db=tmp_path / "g.sqlite")  # fmt: skip
    assert r.returncode == EXIT_INFEASIBLE, r.stderr + r.stdout
    assert "infeasible" in r.stdout and "funnel" in r.stdout
    assert "assembly_reach" in r.stdout or "assembly_ik" in r.stdout
    plan = json.loads((tmp_path / "out" / "plan.json").read_text())
    assert plan["status"] == "infeasible" and plan["funnel"]


def test_bad_task_exits_with_input_code(tmp_path):
    task = tmp_path / "task.toml"
    task.write_text(PEG_HOLE.read_text().replace("[planner]", "[planer]"))
    r = run_cli("plan", str(task), cwd=tmp_path, db=tmp_path / "g.sqlite")
    assert r.returncode == EXIT_BAD_INPUT
    assert "did you mean 'planner'" in r.stderr


def test_json_progress_lines(tmp_path):
    r = run_cli("plan", str(PEG_HOLE), "-o", "out", "--json", "--no-pictures", cwd=tmp_path,
                db=tmp_path / "g.sqlite")  # fmt: skip
    assert r.returncode == 0, r.stderr
    events = [json.loads(line) for line in r.stderr.splitlines() if line.startswith("{")]
    assert [e["stage"] for e in events if e["event"] == "done"] == [
        "robot", "grasps", "search", "motion", "verify"
    ]  # fmt: skip
    assert events[-1]["event"] == "result" and events[-1]["status"] == "success"


def test_make_robot_for_a_urdf_task(tmp_path):
    task = load_task(PEG_HOLE)
    task.robot.name, task.robot.urdf = "urdf", REPO / "urdf" / "nextage_open_2f85.urdf"
    robot = make_robot(task)
    assert robot.tip_link("left") == "LARM_TCP"


def test_a_part_in_millimetres_plans_like_the_same_part_in_metres(tmp_path):
    import trimesh

    peg = trimesh.load(PEG_HOLE.parent / "peg.stl")
    peg.apply_scale(1000.0)
    peg.export(tmp_path / "peg_mm.stl")
    (tmp_path / "block.stl").write_bytes((PEG_HOLE.parent / "block.stl").read_bytes())
    text = PEG_HOLE.read_text().replace(
        'mesh = "peg.stl"\nunit = "m"', 'mesh = "peg_mm.stl"\nunit = "mm"'
    )
    assert 'unit = "mm"' in text
    task = tmp_path / "task.toml"
    task.write_text(text)
    plan = dualasm.plan(task, grasp_db=tmp_path / "g.sqlite")
    assert plan.status == dualasm.Status.success, plan.message
    assert plan.parts["peg"].scale == pytest.approx(0.001)


def test_a_start_in_collision_names_the_bodies_in_the_plan_message():
    """Issue 15: an invalid start said only 'invalid_start'; the message names what touches."""
    import numpy as np

    from dualasm import Status
    from dualasm.assembly_motion import MotionPlan, MotionSegment, SegmentName
    from dualasm.pipeline import motion_failure_message

    def seg(name, status, pairs):
        return MotionSegment(name, "plan", status, "", np.zeros((0, 12)), None, np.zeros(2),
                             ("", ""), 0.0, 0.0, 0.0, pairs)  # fmt: skip

    pairs = [("RARM_JOINT5_Link", "table"), ("right_hand", "block")]
    motion = MotionPlan(Status.invalid_start,
                        [seg(SegmentName.TO_PREGRASP, Status.success, []),
                         seg(SegmentName.APPROACH, Status.invalid_start, pairs)],
                        None, np.zeros((0, 2)), 0.1, SegmentName.APPROACH)  # fmt: skip
    text = motion_failure_message(motion, 3)
    assert "best 3 assembly poses" in text and "invalid_start" in text
    assert "its start collides: RARM_JOINT5_Link with table, right_hand with block" in text
    nine = [("a", str(k)) for k in range(9)]
    many = MotionPlan(Status.invalid_goal, [seg(SegmentName.INSERT, Status.invalid_goal, nine)],
                      None, np.zeros((0, 2)), 0.1, SegmentName.INSERT)  # fmt: skip
    assert "its goal collides: a with 0" in motion_failure_message(many, 1)
    assert "and 3 more pairs" in motion_failure_message(many, 1)
    other = MotionPlan(Status.infeasible, [seg(SegmentName.INSERT, Status.infeasible, [])], None,
                       np.zeros((0, 2)), 0.1, SegmentName.INSERT)  # fmt: skip
    assert "collides" not in motion_failure_message(other, 1)
