"""Place-and-regrasp (issue 16): the ``[regrasp]`` task section, the bundled task that plans
only with one place-and-regrasp, the part's poses over the transfer prefix (checked with FK
and trimesh, not with the plan's own pose code), direct tasks unchanged with regrasp allowed,
and an infeasible task whose funnel covers the regrasp options."""

from __future__ import annotations

import json

import numpy as np
import pytest

from dualasm.pipeline import plan, verify
from dualasm.plan import Plan, SegmentName, Status
from dualasm.regrasp import PREFIX
from dualasm.task import RegraspSpec, TaskError, bundled_tasks, load_task, task_from_dict
from dualasm.world import World

trimesh = pytest.importorskip("trimesh")

TASKS = bundled_tasks()
#: The bundled regrasp tasks: the peg moved within the left arm's reach, the block turned.
REGRASP_TASKS = ("peg_hole_regrasp", "bracket_block_regrasp")


def raw_of(path) -> dict:
    task = load_task(path)
    raw = json.loads(json.dumps(task.raw))  # a deep copy
    return raw


def plan_raw(raw, path, robot, db):
    task = task_from_dict(raw, path)
    return plan(task, grasp_db=db, world=World.from_task(task, robot=robot))


@pytest.fixture(scope="module", params=REGRASP_TASKS)
def regrasped(request, robot, db):
    """(task path, its plan), each planned once for the module."""
    path = TASKS[request.param]
    task = load_task(path)
    return path, plan(task, grasp_db=db, world=World.from_task(task, robot=robot))


# ----------------------------------------------------------------------------- the task file
def with_regrasp(section) -> dict:
    raw = raw_of(TASKS["peg_hole"])
    raw["regrasp"] = section
    return raw


@pytest.mark.parametrize(
    ("section", "field", "text"),
    [
        ({"allow": ["place", "handoff"]}, "regrasp.allow[1]", "did you mean 'handover'"),
        ({"allow": "place"}, "regrasp.allow", "expected a list"),
        ({"allow": [1]}, "regrasp.allow", "expected a list"),
        ({"allow": ["place", "place"]}, "regrasp.allow[1]", "twice"),
        ({"max_regrasps": -1}, "regrasp.max_regrasps", "0..4"),
        ({"max_regrasps": 5}, "regrasp.max_regrasps", "0..4"),
        ({"max_regrasps": 2**62}, "regrasp.max_regrasps", "0..4"),
        ({"max_regrasps": 1.5}, "regrasp.max_regrasps", "an integer"),
        ({"max_regrasps": True}, "regrasp.max_regrasps", "an integer"),
        ({"max_regrasp": 1}, "regrasp.max_regrasp", "did you mean 'max_regrasps'"),
    ],
)
def test_bad_regrasp_sections_name_the_field(section, field, text):
    path = TASKS["peg_hole"]
    with pytest.raises(TaskError) as info:
        task_from_dict(with_regrasp(section), path)
    message = str(info.value)
    assert message.startswith(f"{path}: {field}: "), message
    assert text in message, message


def test_regrasp_section_defaults_and_none():
    path = TASKS["peg_hole"]
    assert task_from_dict(raw_of(path), path).regrasp == RegraspSpec((), 1)
    assert not RegraspSpec().enabled
    for allow in ("none", []):
        spec = task_from_dict(with_regrasp({"allow": allow}), path).regrasp
        assert spec.allow == () and not spec.enabled
    spec = task_from_dict(
        with_regrasp({"allow": ["handover", "place"], "max_regrasps": 4}), path
    ).regrasp
    assert spec == RegraspSpec(("handover", "place"), 4) and spec.enabled
    assert not task_from_dict(
        with_regrasp({"allow": ["place"], "max_regrasps": 0}), path
    ).regrasp.enabled


# ----------------------------------------------------------------------------- the bundled task
@pytest.mark.parametrize("name", REGRASP_TASKS)
def test_regrasp_task_is_infeasible_without_regrasp(name, robot, db):
    raw = raw_of(TASKS[name])
    del raw["regrasp"]
    direct = plan_raw(raw, TASKS[name], robot, db)
    assert direct.status is Status.infeasible, direct.message
    assert direct.regrasps == []
    assert not any(s.stage.startswith("regrasp") for s in direct.funnel)


def test_regrasp_task_plans_with_one_place_and_verifies(regrasped, robot):
    path, p = regrasped
    assert p.status is Status.success, p.message
    assert len(p.regrasps) == 1
    r = p.regrasps[0]
    assert r["kind"] == "place"
    names = [s.name for s in p.trajectory.segments]
    assert names[: len(PREFIX)] == list(PREFIX)
    assert names[len(PREFIX)] == SegmentName.TO_PREGRASP  # then the direct motion
    assert p.trajectory.segments[len(PREFIX) - 1].end == r["samples"][1]
    assert verify(p, robot, world=p.world) == []
    assert verify(p, robot) == []  # with the plan's own mesh files
    stages = [s.stage for s in p.funnel]
    assert "direct assembly" in stages
    # No option ended in an error (bracket_block_regrasp's first option once did: the
    # motion's TOPP-RA timing of one of its paths came out at 5e6 s and raised).
    assert not any("error" in why for s in p.funnel for why in s.reasons), p.funnel
    assert any(s.startswith("regrasp place (") for s in stages)
    T0 = load_task(path).parts[r["part"]].T_world_part
    assert np.allclose(p.parts[r["part"]].T_world_part, T0)  # the plan starts where it lay
    if path == TASKS["peg_hole_regrasp"]:
        # The peg lies beyond the left arm's reach: the right arm puts it down nearer the
        # middle, standing as before; the left hand then picks it from there.
        assert r["part"] == "peg" and not r["turned"]
        assert r["T_world_part"][1, 3] - T0[1, 3] > 0.1
        assert np.allclose(r["T_world_part"][:3, :3], T0[:3, :3], atol=1e-9)
        assert p.grasps["left"].part == "peg" and r["arm"] == "right"
    else:
        # The block is put down on another face where it lay.
        assert r["part"] == "block" and r["turned"]
        down0 = T0[:3, :3].T @ [0, 0, -1]
        down1 = r["T_world_part"][:3, :3].T @ [0, 0, -1]
        assert down0 @ down1 < 0.5


def test_regrasp_plan_round_trips_plan_json(regrasped, tmp_path):
    _, regrasped = regrasped
    files = regrasped.save(tmp_path / "out", pictures=False)
    back = Plan.load(files["plan"])
    assert back.to_json(include_timings=False) == regrasped.to_json(include_timings=False)
    assert len(back.regrasps) == 1
    assert np.allclose(back.regrasps[0]["T_world_part"], regrasped.regrasps[0]["T_world_part"])
    poses, again = regrasped.part_poses(), back.part_poses()
    for name in poses:
        assert np.allclose(poses[name], again[name], atol=1e-8)


def test_part_follows_the_regrasping_hand_and_ends_at_rest(regrasped, robot):
    """Independent of Plan.part_poses: FK of the trajectory times the recorded grasp, and
    trimesh for the block's lowest point."""
    path, p = regrasped
    r = p.regrasps[0]
    traj = p.trajectory
    arm, k = r["arm"], ("right", "left").index(r["arm"])
    s, e = r["samples"]
    T_tcp_part = np.linalg.inv(r["grasp"]["T_part_tcp"])
    name = r["part"]
    P = p.part_poses(robot)[name]
    T0 = load_task(path).parts[name].T_world_part
    held = np.flatnonzero(traj.attached[s : e + 1, k]) + s
    assert len(held) > 10
    first = held[0]
    assert np.allclose(P[:first], T0, atol=1e-9)  # lying where it was until the hand closes
    for i in held:
        T = robot.fk(arm, traj.q[i, 6 * k : 6 * k + 6]) @ T_tcp_part
        assert np.allclose(P[i], T, atol=1e-9), i
    # At the close the hand is where the grasp says: the part is taken where it lay.
    assert np.linalg.norm(P[first][:3, 3] - T0[:3, 3]) < 1e-3
    # The part moved and rests at its planned pose with its lowest point on the table top.
    assert np.linalg.norm(P[e][:3, 3] - T0[:3, 3]) > 1e-3 or not np.allclose(
        P[e][:3, :3], T0[:3, :3]
    )
    assert np.allclose(P[e], r["T_world_part"], atol=1e-3)
    mesh = trimesh.load(load_task(path).parts[name].mesh, force="mesh")
    low = float(trimesh.transform_points(mesh.vertices, P[e])[:, 2].min())
    assert low == pytest.approx(p.table.height, abs=1e-3)
    assert not traj.attached[e].any()
    # It stays there until the direct motion's hand closes on it, then follows that hand.
    g = next(g for g in p.grasps.values() if g.part == name)
    kd = ("right", "left").index(g.arm)
    later = np.flatnonzero(traj.attached[e + 1 :, kd]) + e + 1
    assert np.allclose(P[e : later[0]], P[e], atol=1e-12)
    i = later[0]
    T = robot.fk(g.arm, traj.q[i, 6 * kd : 6 * kd + 6]) @ np.linalg.inv(g.T_part_tcp)
    assert np.linalg.norm(T[:3, 3] - P[e][:3, 3]) < 1e-3


def test_verify_catches_a_wrong_put_down_pose(regrasped, robot):
    import copy

    _, regrasped = regrasped
    p = copy.copy(regrasped)
    p.regrasps = [dict(regrasped.regrasps[0])]
    T = np.array(p.regrasps[0]["T_world_part"])
    T[2, 3] += 0.01
    p.regrasps[0]["T_world_part"] = T
    problems = verify(p, robot, world=regrasped.world)
    assert any("put down off its planned pose" in m for m in problems), problems


# ----------------------------------------------------------------------------- direct tasks
def test_direct_task_unchanged_with_regrasp_allowed(robot, db):
    path = TASKS["peg_hole"]
    raw = raw_of(path)
    before = plan_raw(raw, path, robot, db)
    raw["regrasp"] = {"allow": ["place"], "max_regrasps": 2}
    after = plan_raw(raw, path, robot, db)
    assert before.status is after.status is Status.success
    assert after.regrasps == []
    assert np.array_equal(before.trajectory.q, after.trajectory.q)
    assert np.array_equal(before.trajectory.times, after.trajectory.times)
    a, b = (
        json.loads(before.to_json(include_timings=False)),
        json.loads(after.to_json(include_timings=False)),
    )
    del a["task"], b["task"]
    assert a == b
    assert "regrasp" not in after.timings


def flat_block_bore_up(regrasp: dict) -> dict:
    """flat_block's block lying +z up at (0.40, -0.18) (placement given): only grasps from
    straight above clear the table there, and they cover the bore's mouth."""
    raw = raw_of(TASKS["flat_block"])
    del raw["parts"]["block"]["placement"]
    raw["parts"]["block"]["pose"] = {"xyz": [0.40, -0.18, -0.19], "quat_xyzw": [0, 0, 0, 1]}
    raw["regrasp"] = regrasp
    return raw


def test_flat_block_bore_up_plans_by_moving_it(robot, db):
    """The block bore up has no direct solution where it lies; moved to the middle of the
    table (same placement) it is picked with a grasp the assembly can use."""
    path = TASKS["flat_block"]
    direct = plan_raw(flat_block_bore_up({"allow": "none"}), path, robot, db)
    assert direct.status is Status.infeasible, direct.message
    p = plan_raw(flat_block_bore_up({"allow": ["place"]}), path, robot, db)
    assert p.ok, p.message
    (r,) = p.regrasps
    assert r["kind"] == "place" and r["part"] == "block"
    assert verify(p, robot, world=p.world) == []


def test_infeasible_with_regrasp_allowed_has_regrasp_funnel(robot, db):
    """The assembly point out of both arms' reach: no option plans either. Infeasible, with
    the options tried and their reasons in the funnel, no regrasp recorded."""
    path = TASKS["flat_block"]
    raw = flat_block_bore_up({"allow": ["place"]})
    raw.setdefault("search", {})["position"] = [1.2, 0.0, 0.3]
    p = plan_raw(raw, path, robot, db)
    assert p.status is Status.infeasible, p.message
    stage = next(s for s in p.funnel if s.stage.startswith("regrasp place ("))
    assert stage.count == 0 and sum(stage.reasons.values()) >= 1, stage
    assert "place-and-regrasp" in p.message
    assert p.regrasps == []


def test_turned_transfer_puts_the_part_down_in_another_placement(robot, db):
    """The transfer prefix alone for a turned option: peg_hole's 40 mm tall block, bore up,
    picked with a grasp tilted 45° and put down on its side (a grasp clear of the table in
    both placements exists for a part this tall). The block ends resting on the table top
    (trimesh) in the other placement, having followed the hand (FK)."""
    import dataclasses

    from dualasm import regrasp
    from dualasm.pipeline import _grasp_sets

    task = load_task(TASKS["peg_hole"])
    world = World.from_task(task, robot=robot)
    gs = _grasp_sets(world, db, task)["block"]
    options = [o for o in regrasp.place_options(world, "block", "peg") if o.turned]
    assert options
    T0 = world.T_world_part["block"]
    for option in options:
        grasps, _ = regrasp.transfer_grasps(world, gs, option, "peg")
        if grasps:
            break
    assert grasps, "no transfer grasp for any turned placement of the block"
    down0, down1 = T0[:3, :3].T @ [0, 0, -1], option.T_world_part[:3, :3].T @ [0, 0, -1]
    assert down0 @ down1 < 0.5  # another face on the table
    moved = dataclasses.replace(
        world, T_world_part={**world.T_world_part, "block": option.T_world_part}
    )
    for g in grasps:
        tr = regrasp.plan_transfer(world, moved, option, g, regrasp.TransferSettings())
        if tr.status is Status.success:
            break
    assert tr.status is Status.success, (tr.failed_segment, tr.message)
    traj = tr.trajectory
    assert [s.name for s in traj.segments] == list(regrasp.PREFIX)
    k = ("right", "left").index(g.arm)
    held = np.flatnonzero(traj.attached[:, k])
    T_tcp_part = np.linalg.inv(g.T_part_tcp)
    at_close = robot.fk(g.arm, traj.q[held[0], 6 * k : 6 * k + 6]) @ T_tcp_part
    assert np.linalg.norm(at_close[:3, 3] - T0[:3, 3]) < 1e-3  # taken where it lay
    at_release = robot.fk(g.arm, traj.q[held[-1], 6 * k : 6 * k + 6]) @ T_tcp_part
    assert np.allclose(at_release, option.T_world_part, atol=1e-3)
    mesh = trimesh.load(task.parts["block"].mesh, force="mesh")
    low = float(trimesh.transform_points(mesh.vertices, at_release)[:, 2].min())
    assert low == pytest.approx(world.table.height, abs=1e-3)
    assert np.allclose(traj.q[0], robot.initial_pose) and np.allclose(
        traj.q[-1], robot.initial_pose
    )
    assert not traj.attached[-1].any()


def test_regrasp_plan_is_deterministic_by_seed(regrasped, robot, db):
    path, p = regrasped
    if path != TASKS["peg_hole_regrasp"]:
        pytest.skip("one task is enough")
    task = load_task(path)
    again = plan(task, grasp_db=db, world=World.from_task(task, robot=robot))
    assert again.to_json(include_timings=False) == p.to_json(include_timings=False)


def test_cancel_during_the_regrasp_is_a_result(robot, db):
    """The plan's termination cancelled once the first regrasp option starts: status
    cancelled with the regrasp stage in the funnel, not an exception or a partial plan."""
    from dualasm import Termination
    from dualasm.pipeline import Progress

    stop = Termination()

    class CancelAtOption(Progress):
        def start(self, stage, detail=""):
            super().start(stage, detail)
            if stage == "option":
                stop.cancel()

    task = load_task(TASKS["peg_hole_regrasp"])
    p = plan(task, grasp_db=db, world=World.from_task(task, robot=robot),
             progress=CancelAtOption("quiet"), termination=stop)  # fmt: skip
    assert p.status is Status.cancelled, (p.status, p.message)
    assert p.regrasps == []
    assert any(s.stage.startswith("regrasp place (") for s in p.funnel)
