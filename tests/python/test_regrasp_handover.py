"""Handover as a regrasp kind (issue 16): the bundled task flat_block_handover (flat_block
lying bore up, no direct plan) plans with one handover and verifies; both hands hold the
part at the handover where their grasps say (FK, not the plan's pose code); the part follows
the giving hand, then the receiving one; plan.json round trip; determinism; direct tasks
unchanged with handover allowed; an infeasible handover is a result with its funnel."""

from __future__ import annotations

import copy
import json

import numpy as np
import pytest

from dualasm.pipeline import plan, verify
from dualasm.plan import Plan, SegmentName, Status
from dualasm.task import bundled_tasks, load_task, task_from_dict
from dualasm.world import World

TASKS = bundled_tasks()
ARMS = ("right", "left")
S = SegmentName
#: The handover plan's segments, in order: the giving arm's pick, the handover, the rest.
SEGMENTS = [
    S.REGRASP_TO_PREGRASP, S.REGRASP_APPROACH, S.REGRASP_CLOSE, S.REGRASP_LIFT,
    S.HANDOVER_CARRY, S.HANDOVER_APPROACH, S.HANDOVER_CLOSE, S.HANDOVER_RELEASE,
    S.HANDOVER_RETREAT, S.RELEASE, S.TO_PREGRASP, S.APPROACH, S.CLOSE, S.LIFT, S.TRANSFER,
    S.INSERT, S.RELEASE_INSERT, S.RETREAT_INSERT, S.TO_PREPLACE, S.PLACE_DOWN, S.PLACE_RELEASE,
    S.PLACE_RETREAT, S.TO_HOME,
]  # fmt: skip


def raw_of(path) -> dict:
    return json.loads(json.dumps(load_task(path).raw))  # a deep copy


def plan_raw(raw, path, robot, db):
    task = task_from_dict(raw, path)
    return plan(task, grasp_db=db, world=World.from_task(task, robot=robot))


@pytest.fixture(scope="module")
def handed(robot, db):
    task = load_task(TASKS["flat_block_handover"])
    return plan(task, grasp_db=db, world=World.from_task(task, robot=robot))


def _pose_error(A, B) -> tuple[float, float]:
    R = A[:3, :3].T @ B[:3, :3]
    return float(np.linalg.norm(A[:3, 3] - B[:3, 3])), float(
        np.arccos(np.clip((np.trace(R) - 1) / 2, -1, 1))
    )


def test_without_regrasp_there_is_no_direct_plan(robot, db):
    raw = raw_of(TASKS["flat_block_handover"])
    del raw["regrasp"]
    direct = plan_raw(raw, TASKS["flat_block_handover"], robot, db)
    assert direct.status is Status.infeasible, direct.message
    assert direct.message.startswith("no assembly pose"), direct.message  # the search fails
    # Turned bore down (the same positions), its assembly plans directly: the bore up is the
    # obstacle (the cycle's place is left out: there the left arm, holding the block from
    # above, reaches no resting pose of the product).
    raw["parts"]["block"]["pose"] = {"xyz": [0.40, -0.18, -0.176], "quat_xyzw": [1, 0, 0, 0]}
    raw["cycle"] = {"release": False}
    assert plan_raw(raw, TASKS["flat_block_handover"], robot, db).ok


def test_plans_with_one_handover_and_verifies(handed, robot):
    p = handed
    assert p.status is Status.success, p.message
    assert [s.name for s in p.trajectory.segments] == SEGMENTS
    assert len(p.regrasps) == 1
    r = p.regrasps[0]
    assert r["kind"] == "handover" and r["part"] == "block"
    assert (r["arm"], r["receiving_arm"]) == ("right", "left")
    retreat = next(s for s in p.trajectory.segments if s.name == S.HANDOVER_RETREAT)
    assert r["samples"] == [0, retreat.end]
    # The assembly uses the receiving grasp; the giving arm then holds the peg.
    assert p.grasps["left"].part == "block" and p.grasps["right"].part == "peg"
    assert np.allclose(p.grasps["left"].T_part_tcp, r["receiving_grasp"]["T_part_tcp"])
    # The giving grasp comes from above where the block lies; the receiving one does not.
    T0 = load_task(TASKS["flat_block_handover"]).parts["block"].T_world_part
    assert (T0 @ r["grasp"]["T_part_tcp"])[2, 2] < -0.7  # TCP +z (approach) points down
    assert verify(p, robot, world=p.world) == []
    assert verify(p, robot) == []  # with the plan's own mesh files
    stages = [s.stage for s in p.funnel]
    assert "direct assembly" in stages and any(s.startswith("regrasp handover (") for s in stages)


def test_both_hands_hold_the_part_at_the_handover_by_fk(handed, robot):
    """Independent of Plan.part_poses: at every sample both hands hold the block, FK of each
    arm equals T_world_part(handover) @ T_part_tcp of its grasp."""
    p = handed
    r = p.regrasps[0]
    traj = p.trajectory
    kg, kr = ARMS.index(r["arm"]), ARMS.index(r["receiving_arm"])
    e = r["samples"][1]
    both = np.flatnonzero(traj.attached[: e + 1, kg] & traj.attached[: e + 1, kr])
    close = next(s for s in traj.segments if s.name == S.HANDOVER_CLOSE)
    assert len(both) > 10 and both[0] == close.start + 1
    T = r["T_world_part"]
    for i in both:
        for arm, k, g in (
            (r["arm"], kg, r["grasp"]),
            (r["receiving_arm"], kr, r["receiving_grasp"]),
        ):
            dp, dr = _pose_error(robot.fk(arm, traj.q[i, 6 * k : 6 * k + 6]), T @ g["T_part_tcp"])
            assert dp < 1e-4 and dr < 1e-3, (i, arm, dp, dr)
    # The receiving hand holds it alone from the giving hand's release until it puts the
    # product down.
    release = next(s for s in traj.segments if s.name == S.HANDOVER_RELEASE)
    put = next(s for s in traj.segments if s.name == S.PLACE_RELEASE)
    assert traj.attached[release.start + 1 : put.start + 1, kr].all()
    assert not traj.attached[release.start + 1 : r["samples"][1] + 1, kg].any()


def test_part_follows_the_giving_then_the_receiving_hand(handed, robot):
    p = handed
    r = p.regrasps[0]
    traj = p.trajectory
    P = p.part_poses(robot)["block"]
    T0 = load_task(TASKS["flat_block_handover"]).parts["block"].T_world_part
    kg, kr = ARMS.index(r["arm"]), ARMS.index(r["receiving_arm"])
    picked = int(np.flatnonzero(traj.attached[:, kg])[0])
    assert np.allclose(P[:picked], T0, atol=1e-9)
    assert np.linalg.norm(P[picked][:3, 3] - T0[:3, 3]) < 1e-3  # taken where it lay
    grasps = ((kg, r["grasp"]), (kr, r["receiving_grasp"]))
    tcp_part = {k: np.linalg.inv(g["T_part_tcp"]) for k, g in grasps}
    released = next(s for s in traj.segments if s.name == S.PLACE_RELEASE).start
    for i in range(picked, released + 1, 7):
        k = kg if traj.attached[i, kg] and i <= r["samples"][1] else kr
        assert traj.attached[i, k]
        T = robot.fk(ARMS[k], traj.q[i, 6 * k : 6 * k + 6]) @ tcp_part[k]
        dp, dr = _pose_error(P[i], T)
        assert dp < 1e-6 and dr < 1e-6, i
    # At the end the peg sits in the block as assembled.
    Q = p.part_poses(robot)["peg"][-1]
    want = np.linalg.inv(p.assembly.T_world_A) @ p.assembly.T_world_B
    dp, dr = _pose_error(np.linalg.inv(P[-1]) @ Q, want)
    assert dp < 1e-3 and dr < 1e-3


def test_verify_catches_hands_that_disagree(handed, robot):
    p = copy.copy(handed)
    p.regrasps = [copy.deepcopy(handed.regrasps[0])]
    T = np.array(p.regrasps[0]["receiving_grasp"]["T_part_tcp"])
    T[:3, 3] += T[:3, 0] * 0.005  # 5 mm along the jaw
    p.regrasps[0]["receiving_grasp"]["T_part_tcp"] = T
    problems = verify(p, robot, world=handed.world)
    assert any("hands disagree" in m for m in problems), problems


def test_round_trips_plan_json(handed, tmp_path):
    files = handed.save(tmp_path / "out", pictures=False)
    back = Plan.load(files["plan"])
    assert back.to_json(include_timings=False) == handed.to_json(include_timings=False)
    r, r2 = handed.regrasps[0], back.regrasps[0]
    assert r2["kind"] == "handover" and r2["receiving_arm"] == r["receiving_arm"]
    assert np.allclose(r2["receiving_grasp"]["T_part_tcp"], r["receiving_grasp"]["T_part_tcp"])
    poses, again = handed.part_poses(), back.part_poses()
    for name in poses:
        assert np.allclose(poses[name], again[name], atol=1e-8)


def test_deterministic_by_seed(handed, robot, db):
    task = load_task(TASKS["flat_block_handover"])
    again = plan(task, grasp_db=db, world=World.from_task(task, robot=robot))
    assert again.to_json(include_timings=False) == handed.to_json(include_timings=False)


def test_direct_task_unchanged_with_handover_allowed(robot, db):
    path = TASKS["peg_hole"]
    raw = raw_of(path)
    before = plan_raw(raw, path, robot, db)
    raw["regrasp"] = {"allow": ["handover", "place"]}
    after = plan_raw(raw, path, robot, db)
    assert before.status is after.status is Status.success
    assert after.regrasps == [] and "regrasp" not in after.timings
    assert np.array_equal(before.trajectory.q, after.trajectory.q)


def test_infeasible_handover_is_a_result_with_its_funnel(robot, db):
    """flat_block bore up with the right arm holding the block in the assembly: the left arm
    would have to give it, and no pick of it from above with the left arm is free of the
    right arm at home. Infeasible, the funnel says which handover was tried and why."""
    path = TASKS["flat_block_handover"]
    raw = raw_of(path)
    raw["assembly"]["arm_for_base"] = "right"
    raw["parts"]["peg"]["pose"]["xyz"] = [0.40, 0.18, -0.19]
    p = plan_raw(raw, path, robot, db)
    assert p.status is Status.infeasible, p.message
    stage = next(s for s in p.funnel if s.stage.startswith("regrasp handover ("))
    assert stage.count == 0
    assert any(k.startswith("handover block from the left arm: ") for k in stage.reasons)
    assert "handover: " in p.message and p.regrasps == []


def test_the_cycle_after_the_handover_puts_the_product_down(handed, robot):
    """After the insertion the giving (inserting) hand lets go and backs off, the receiving
    hand puts the product down at its planned place pose and lets go, both arms go home:
    checked by FK and the meshes (trimesh), not by the plan's pose code."""
    import trimesh

    p = handed
    r = p.regrasps[0]
    traj = p.trajectory
    seg = {s.name: s for s in traj.segments}
    kg, kr = ARMS.index(r["arm"]), ARMS.index(r["receiving_arm"])
    assert p.cycle["release"] and p.cycle["place"] and p.cycle["home"]
    assert p.cycle["insert_arm"] == r["arm"]  # the giving arm inserted the peg
    # The giving hand holds nothing from release_insert on; the receiving one until it lets go.
    assert not traj.attached[seg[S.RELEASE_INSERT].start + 1 :, kg].any()
    assert traj.attached[seg[S.RELEASE_INSERT].start + 1 : seg[S.PLACE_RELEASE].start + 1, kr].all()
    assert not traj.attached[seg[S.PLACE_RELEASE].start + 1 :].any()
    # The block where the receiving hand let go of it (FK), at the planned resting pose.
    i = seg[S.PLACE_RELEASE].start
    T_block = robot.fk(ARMS[kr], traj.q[i, 6 * kr : 6 * kr + 6]) @ np.linalg.inv(
        r["receiving_grasp"]["T_part_tcp"])  # fmt: skip
    placed = np.asarray(p.cycle["placed"]["T_world_product"])
    dp, dr = _pose_error(T_block, placed)
    assert dp < 1e-3 and dr < 1e-3, (dp, dr)
    # The product (block and the peg in it as assembled) rests on the table top.
    task = load_task(TASKS["flat_block_handover"])
    T_block_peg = task.assembly.T_base_other
    low = np.inf
    for name, T in (("block", T_block), ("peg", T_block @ T_block_peg)):
        V = np.asarray(trimesh.load(task.parts[name].mesh, force="mesh").vertices)
        low = min(low, float((V @ T[:3, :3].T + T[:3, 3])[:, 2].min()))
    assert abs(low - p.table.height) < 1e-3, low - p.table.height
    # Both arms end at home, at rest.
    assert np.allclose(traj.q[-1], robot.initial_pose, atol=1e-6)
    assert np.allclose(traj.qd[-1], 0.0, atol=1e-6)


def test_verify_catches_a_product_off_its_place_pose(handed, robot):
    p = copy.copy(handed)
    p.cycle = copy.deepcopy(handed.cycle)
    T = np.array(p.cycle["placed"]["T_world_product"])
    T[0, 3] += 0.005
    p.cycle["placed"]["T_world_product"] = T
    problems = verify(p, robot, world=handed.world)
    assert any("off its planned place pose" in m for m in problems), problems


def test_ends_at_insert_when_the_task_says_so(robot, db):
    """`[cycle] release = false`: the handover plan ends at insert, both hands holding."""
    raw = raw_of(TASKS["flat_block_handover"])
    raw["cycle"] = {"release": False}
    p = plan_raw(raw, TASKS["flat_block_handover"], robot, db)
    assert p.ok, p.message
    assert p.trajectory.segments[-1].name == S.INSERT and p.cycle is None
    assert p.trajectory.attached[-1].all()
    assert verify(p, robot, world=p.world) == []


def test_goes_home_holding_the_product_without_place(robot, db):
    """`[cycle] place = false`: the inserting hand lets go and backs off, both arms go home,
    the receiving hand holding the product."""
    raw = raw_of(TASKS["flat_block_handover"])
    raw["cycle"] = {"place": False}
    p = plan_raw(raw, TASKS["flat_block_handover"], robot, db)
    assert p.ok, p.message
    names = [s.name for s in p.trajectory.segments]
    assert names[-4:] == [S.INSERT, S.RELEASE_INSERT, S.RETREAT_INSERT, S.TO_HOME]
    kr = ARMS.index(p.regrasps[0]["receiving_arm"])
    assert p.trajectory.attached[-1, kr] and not p.trajectory.attached[-1, 1 - kr]
    assert np.allclose(p.trajectory.q[-1], robot.initial_pose, atol=1e-6)
    assert p.cycle["placed"] is None
    assert verify(p, robot, world=p.world) == []


def test_the_shorter_of_handover_and_place_is_taken(handed, robot, db):
    """allow = ["handover", "place"]: both kinds plan (each its first option that does), and
    the plan is the one with the shorter trajectory, the same as that kind planned alone;
    plan.json records both outcomes and their durations."""
    path = TASKS["flat_block_handover"]
    raw = raw_of(path)
    raw["regrasp"] = {"allow": ["place"]}
    placed = plan_raw(raw, path, robot, db)
    assert placed.ok and [r["kind"] for r in placed.regrasps] == ["place"], placed.message
    raw["regrasp"] = {"allow": ["handover", "place"]}
    p = plan_raw(raw, path, robot, db)
    assert p.ok, p.message
    alone = {"handover": handed, "place": placed}
    want = min(alone, key=lambda k: alone[k].trajectory.duration)
    assert [r["kind"] for r in p.regrasps] == [want]
    assert np.array_equal(p.trajectory.q, alone[want].trajectory.q)
    opts = {o["kind"]: o for o in p.regrasp_options}
    assert [o["kind"] for o in p.regrasp_options] == ["handover", "place"]
    for kind, q in alone.items():
        assert opts[kind]["status"] == "success" and opts[kind]["regrasps"] == 1
        assert opts[kind]["duration"] == pytest.approx(q.trajectory.duration, abs=1e-9)
        assert opts[kind]["chosen"] is (kind == want)
    stages = [s.stage for s in p.funnel]
    assert stages.index("direct assembly") < stages.index("regrasp choice (2 of 2 kinds planned)")
    assert any(s.startswith("regrasp handover (") for s in stages)
    assert any(s.startswith("regrasp place (") for s in stages)
    assert verify(p, robot, world=p.world) == []
    assert p.timings["regrasp"] >= p.timings["regrasp handover"] + p.timings["regrasp place"]
    back = Plan.from_dict(json.loads(p.to_json()))
    for a, b in zip(back.regrasp_options, p.regrasp_options, strict=True):
        assert {**a, "duration": 0} == {**b, "duration": 0}
        assert a["duration"] == pytest.approx(b["duration"], abs=1e-8)


def test_cancel_during_the_handover_is_a_result(robot, db):
    """The plan's termination cancelled once the handover option starts: status cancelled,
    the handover stage in the funnel, no regrasp recorded; not an exception."""
    from dualasm import Termination
    from dualasm.pipeline import Progress

    stop = Termination()

    class CancelAtOption(Progress):
        def start(self, stage, detail=""):
            super().start(stage, detail)
            if stage == "option":
                stop.cancel()

    task = load_task(TASKS["flat_block_handover"])
    p = plan(task, grasp_db=db, world=World.from_task(task, robot=robot),
             progress=CancelAtOption("quiet"), termination=stop)  # fmt: skip
    assert p.status is Status.cancelled, (p.status, p.message)
    assert p.regrasps == []
    assert any(s.stage.startswith("regrasp handover (") for s in p.funnel)


def test_bad_regrasp_options_in_plan_json_name_the_field(handed):
    from dualasm import InputError

    d = json.loads(handed.to_json())
    d["regrasp_options"] = [{"kind": "handover", "status": "success", "regrasps": 1,
                             "duration": -1.0, "chosen": True}]  # fmt: skip
    with pytest.raises(InputError, match=r"regrasp_options\[0\]\.duration"):
        Plan.from_dict(d)
    d["regrasp_options"] = [{"kind": "handover", "status": "success"}]
    with pytest.raises(InputError, match="regrasp_options"):
        Plan.from_dict(d)
