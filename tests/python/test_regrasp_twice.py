"""Two place-and-regrasps in a row (issue 16, ``max_regrasps = 2``): the bundled task that
plans only so (wide_cap: the cap lying upside down on the right arm's side is turned onto its
side where it lies, then moved, lying, to the table's middle, where the left arm takes it),
checked downstream — the part's poses over both prefixes with FK and trimesh (not with the
plan's own pose code), verify, plan.json round trip, determinism, verify refusing a tampered
intermediate put-down pose —, infeasible with one regrasp (a result with its funnel, not an
exception), breadth-first (a task with a one-regrasp plan keeps it), a layout infeasible with
two (its funnel lists the sequences tried, each final pose planned once) and the tipped-over
put-downs."""

from __future__ import annotations

import copy
import json

import numpy as np
import pytest

from dualasm import regrasp
from dualasm.pipeline import plan, verify
from dualasm.placement import stable_placements
from dualasm.plan import Plan, Status
from dualasm.task import bundled_tasks, load_task, task_from_dict
from dualasm.world import World

trimesh = pytest.importorskip("trimesh")

TASKS = bundled_tasks()
PATH = TASKS["wide_cap"]
#: A task with a one-regrasp plan (the block turned onto a side face).
BRACKET = TASKS["bracket_block_regrasp"]


def plan_raw(raw, path, robot, db) -> Plan:
    task = task_from_dict(raw, path)
    return plan(task, grasp_db=db, world=World.from_task(task, robot=robot))


def two_allowed(path=BRACKET) -> dict:
    raw = json.loads(json.dumps(load_task(path).raw))  # a deep copy
    raw["regrasp"] = {"allow": ["place"], "max_regrasps": 2}
    return raw


def plan_bundled(robot, db, **regrasp) -> Plan:
    raw = json.loads(json.dumps(load_task(PATH).raw))
    raw["regrasp"].update(regrasp)
    return plan_raw(raw, PATH, robot, db)


@pytest.fixture(scope="module")
def flipped(robot, db) -> Plan:
    return plan_bundled(robot, db)


def test_plans_with_exactly_two_place_regrasps_and_verifies(flipped, robot):
    p = flipped
    assert p.ok, p.message
    assert [r["kind"] for r in p.regrasps] == ["place", "place"]
    assert {r["part"] for r in p.regrasps} == {"cap"}
    assert verify(p, robot, world=p.world) == []
    # The second prefix starts where the first ends (they share the boundary sample).
    (s0, e0), (s1, e1) = (r["samples"] for r in p.regrasps)
    assert s0 == 0 and s1 == e0 < e1
    # Turned onto a side face, then moved in that placement (the table's middle).
    first, second = p.regrasps
    assert first["turned"] and not second["turned"]
    assert first["placement"] == second["placement"]
    T0 = load_task(PATH).parts["cap"].T_world_part
    assert abs(np.asarray(first["T_world_part"])[:3, 2] @ T0[:3, 2]) < 1e-6  # onto its side
    # Moved to the table's middle, within the left arm's reach (it lay at y = -0.24 m).
    assert abs(np.asarray(second["T_world_part"])[1, 3]) < 0.07 < abs(T0[1, 3])
    assert np.allclose(second["T_world_part_from"], first["T_world_part"])
    stages = [s.stage for s in p.funnel]
    assert "direct assembly" in stages
    assert any(s.startswith("regrasp place, place (") for s in stages)
    choice = next(s for s in p.funnel if s.stage.startswith("regrasp choice"))
    assert any(k.startswith("place, place: 2 regrasp(s)") for k in choice.reasons)


def test_part_follows_each_hand_and_rests_after_each_put_down(flipped, robot):
    """Independent of Plan.part_poses for the held samples: FK times each regrasp's grasp;
    trimesh for the lowest point after each put-down; each pick where the last put-down
    left it."""
    p, traj = flipped, flipped.trajectory
    P = p.part_poses(robot)["cap"]
    mesh = trimesh.load(load_task(PATH).parts["cap"].mesh, force="mesh")
    where = load_task(PATH).parts["cap"].T_world_part
    for r in p.regrasps:
        s, e = r["samples"]
        k = ("right", "left").index(r["arm"])
        T_tcp_part = np.linalg.inv(r["grasp"]["T_part_tcp"])
        held = np.flatnonzero(traj.attached[s : e + 1, k]) + s
        assert len(held) > 10
        T_pick = robot.fk(r["arm"], traj.q[held[0], 6 * k : 6 * k + 6]) @ T_tcp_part
        assert np.linalg.norm(T_pick[:3, 3] - where[:3, 3]) < 1e-3  # taken where it lay
        assert np.allclose(T_pick[:3, :3], where[:3, :3], atol=1e-3)
        for i in held[:: max(1, len(held) // 20)]:
            T = robot.fk(r["arm"], traj.q[i, 6 * k : 6 * k + 6]) @ T_tcp_part
            assert np.allclose(P[i], T, atol=1e-9), i
        assert not traj.attached[e].any()
        assert np.allclose(P[e], r["T_world_part"], atol=1e-3)
        low = float(trimesh.transform_points(mesh.vertices, P[e])[:, 2].min())
        assert low == pytest.approx(p.table.height, abs=1e-3)
        where = np.asarray(r["T_world_part"])
    # The direct motion picks it up where the second put-down left it.
    g = next(g for g in p.grasps.values() if g.part == "cap")
    kd = ("right", "left").index(g.arm)
    e = p.regrasps[1]["samples"][1]
    i = (np.flatnonzero(traj.attached[e + 1 :, kd]) + e + 1)[0]
    T = robot.fk(g.arm, traj.q[i, 6 * kd : 6 * kd + 6]) @ np.linalg.inv(g.T_part_tcp)
    assert np.linalg.norm(T[:3, 3] - where[:3, 3]) < 1e-3


def test_round_trips_plan_json(flipped, robot, tmp_path):
    f = tmp_path / "plan.json"
    flipped.save(f)
    back = Plan.load(f)
    assert back.to_json(include_timings=False) == flipped.to_json(include_timings=False)
    assert len(back.regrasps) == 2
    for a, b in zip(back.regrasps, flipped.regrasps):
        assert np.allclose(a["T_world_part"], b["T_world_part"])
        assert a["samples"] == b["samples"]
    assert verify(back, robot) == []


def test_verify_refuses_a_tampered_intermediate_put_down(flipped, robot):
    p = copy.copy(flipped)
    p.regrasps = [dict(r) for r in flipped.regrasps]
    T = np.array(p.regrasps[0]["T_world_part"])
    T[0, 3] += 0.005  # the first put-down recorded 5 mm off where the hand left it
    p.regrasps[0]["T_world_part"] = T
    problems = verify(p, robot, world=flipped.world)
    assert any(m.startswith("regrasp 0:") and "put down off its planned pose" in m
               for m in problems), problems  # fmt: skip
    assert verify(flipped, robot, world=flipped.world) == []


def test_deterministic_by_seed(flipped, robot, db):
    again = plan_bundled(robot, db)
    assert again.to_json(include_timings=False) == flipped.to_json(include_timings=False)


def test_infeasible_with_one_regrasp_is_a_result_with_a_funnel(robot, db):
    p = plan_bundled(robot, db, max_regrasps=1)
    assert p.status is Status.infeasible and p.regrasps == []
    stages = [s.stage for s in p.funnel]
    one = next(s for s in p.funnel if s.stage.startswith("regrasp place ("))
    assert one.count == 0
    assert any(k.startswith("place cap ") for k in one.reasons)  # the cap's options tried
    assert not any(s.startswith("regrasp place, place") for s in stages)
    assert "place-and-regrasp:" in p.message


def test_one_regrasp_is_taken_before_two(robot, db):
    """Breadth-first: with max_regrasps = 2 the bundled one-regrasp task plans with one, and
    the two-regrasp search is never reached (no funnel stage of it)."""
    p = plan_raw(two_allowed(), BRACKET, robot, db)
    assert p.ok, p.message
    assert len(p.regrasps) == 1
    assert not any(s.stage.startswith("regrasp place, place") for s in p.funnel)
    assert "regrasp place, place" not in p.timings


def flat_block_bore_up(regrasp: dict) -> dict:
    """flat_block lying bore up at (0.40, -0.18), the peg standing at (0.40, 0.0): no direct
    plan, none with one put-down (the middle is taken by the peg; turned onto its +x side
    the product's place fails), none with two (the only turn onto a side with a grasp clear
    of the table at both ends is the left arm's, whose pre-grasp collides)."""
    raw = json.loads(json.dumps(load_task(TASKS["flat_block"]).raw))
    del raw["parts"]["block"]["placement"]
    raw["parts"]["block"]["pose"] = {"xyz": [0.40, -0.18, -0.19], "quat_xyzw": [0, 0, 0, 1]}
    raw["parts"]["peg"]["pose"]["xyz"] = [0.40, 0.0, -0.19]
    raw["cycle"] = {"place_xy": [0.30, -0.20]}
    raw["regrasp"] = regrasp
    return raw


def test_infeasible_with_two_regrasps_is_a_result_with_the_sequences_funnel(robot, db):
    path = TASKS["flat_block"]
    one = plan_raw(flat_block_bore_up({"allow": ["place"]}), path, robot, db)
    assert one.status is Status.infeasible
    assert not any(s.stage.startswith("regrasp place, place") for s in one.funnel)
    planned = []  # the final poses the direct pipeline ran at, both levels
    real = regrasp._plan_direct_at

    def recording(task, world, gs, direct, part, T, *a):
        planned.append((part, tuple(np.round(T, 6).ravel())))
        return real(task, world, gs, direct, part, T, *a)

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(regrasp, "_plan_direct_at", recording)
        p = plan_raw(flat_block_bore_up({"allow": ["place"], "max_regrasps": 2}), path, robot, db)
    # Each final pose planned once, though sequences share them with each other and with the
    # one-regrasp options (e.g. moved to the middle, then turned where it lay).
    assert len(planned) >= 3 and len(planned) == len(set(planned))
    assert p.status is Status.infeasible and p.regrasps == []
    stages = [s.stage for s in p.funnel]
    i = next(k for k, s in enumerate(stages) if s.startswith("regrasp place ("))
    j = next(k for k, s in enumerate(stages) if s.startswith("regrasp place, place ("))
    assert i < j  # one regrasp tried first
    two = p.funnel[j]
    assert two.count == 0 and two.reasons
    assert all(", then " in k for k in two.reasons)  # each names both put-downs
    assert "two place-and-regrasps:" in p.message


def test_tipped_over_options_rest_in_their_placement_by_the_least_rotation(robot):
    """The "tipped over" put-downs (regrasp.place_options): the placement's resting face
    down, lowest point (trimesh) on the table top, centre of mass above the option's spot,
    and the turn from where the part lies a rotation about a horizontal axis by the angle
    between the old and the new bottom (the least rotation that puts that face down)."""
    task = load_task(BRACKET)
    world = World.from_task(task, robot=robot)
    T_from = world.T_world_part["block"]
    options = regrasp.place_options(world, "block", "bracket")
    tipped = [o for o in options if o.tipped]
    assert tipped and options[-len(tipped) :] == tipped  # last, after the others
    mesh = trimesh.load(task.parts["block"].mesh, force="mesh")
    cm = mesh.center_mass
    places = {p.index: p for p in stable_placements(world.meshes["block"], center_mass=cm,
                                                    limit=regrasp.PLACEMENT_LIMIT)}  # fmt: skip
    by_index = {o.placement: o for o in options if o.turned and not o.tipped}
    for o in tipped:
        T = o.T_world_part
        low = float(trimesh.transform_points(mesh.vertices, T)[:, 2].min())
        assert low == pytest.approx(world.table.height, abs=1e-6)
        # The centre of mass where the placement's own heading at the spot has it (the tip
        # turns about the vertical through it).
        Tp = places[o.placement].at(o.xy[0], o.xy[1], world.table.height)
        assert np.allclose(T[:3, :3] @ cm + T[:3, 3], Tp[:3, :3] @ cm + Tp[:3, 3], atol=1e-9)
        if o.placement in by_index:  # the same face down as the placement's own heading
            Tp = by_index[o.placement].T_world_part
            assert np.allclose(T[:3, :3].T @ [0, 0, -1], Tp[:3, :3].T @ [0, 0, -1], atol=1e-9)
        R = T[:3, :3] @ T_from[:3, :3].T
        angle = np.arccos(np.clip((np.trace(R) - 1) / 2, -1, 1))
        axis = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
        assert abs(axis[2]) < 1e-9 * max(1.0, np.linalg.norm(axis))  # about a horizontal axis
        d_from = T_from[:3, :3].T @ [0, 0, -1]
        d_new = T[:3, :3].T @ [0, 0, -1]
        assert angle == pytest.approx(np.arccos(np.clip(d_from @ d_new, -1, 1)), abs=1e-9)
