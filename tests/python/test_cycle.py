"""The whole cycle after the insertion (issue 15 item 1): the inserting hand lets go and backs
off, the other hand puts the assembled product down on the table at a stable resting pose and
backs off, both arms go home; ``[cycle]`` turns parts of it off. Checked against independent
geometry: FK of the joint values and the part meshes read again with trimesh."""

from __future__ import annotations

import copy
import json

import numpy as np
import pytest
import tomllib
import trimesh

import dualasm
from dualasm import pipeline
from dualasm.plan import Plan, SegmentName
from dualasm.task import TaskError, bundled_tasks, load_task, task_from_dict

CYCLE = [
    SegmentName.TO_PREGRASP,
    SegmentName.APPROACH,
    SegmentName.CLOSE,
    SegmentName.LIFT,
    SegmentName.TRANSFER,
    SegmentName.INSERT,
    SegmentName.RELEASE_INSERT,
    SegmentName.RETREAT_INSERT,
    SegmentName.TO_PREPLACE,
    SegmentName.PLACE_DOWN,
    SegmentName.PLACE_RELEASE,
    SegmentName.PLACE_RETREAT,
    SegmentName.TO_HOME,
]


def peg_hole(**cycle) -> dualasm.Task:
    path = bundled_tasks()["peg_hole"]
    data = tomllib.loads(path.read_text())
    if cycle:
        data["cycle"] = cycle
    return task_from_dict(data, path)


@pytest.fixture(scope="module")
def full(tmp_path_factory):
    db = tmp_path_factory.mktemp("cycle") / "grasps.sqlite"
    task = load_task(bundled_tasks()["peg_hole"])
    return task, pipeline.plan(task, grasp_db=db), db


def mesh_at(plan: Plan, name: str, T: np.ndarray) -> trimesh.Trimesh:
    part = plan.parts[name]
    m = trimesh.load(part.mesh, force="mesh")
    m.apply_scale(part.scale)
    return m.apply_transform(T)


def test_bundled_peg_hole_plans_and_verifies_the_full_cycle(full):
    task, plan, _ = full
    assert plan.ok, plan.message
    assert [s.name for s in plan.trajectory.segments] == CYCLE
    again = Plan.from_dict(json.loads(plan.to_json()))  # plan.json alone: meshes from files
    assert pipeline.verify(again, again.make_robot()) == []
    c = again.cycle
    assert (c["release"], c["place"], c["home"], c["insert_arm"]) == (True, True, True, "left")
    assert c["placed"]["part"] == "block" and 0 <= c["placed"]["candidate"] < c["placed"]["of"]
    assert c["placed"]["xy"] == pytest.approx([0.40, -0.18])  # where the block started
    # Home at both ends, both hands open and holding nothing at the end.
    robot = plan.make_robot()
    traj = plan.trajectory
    np.testing.assert_allclose(traj.q[-1], robot.initial_pose, atol=1e-9)
    np.testing.assert_allclose(traj.gripper_widths[-1], traj.gripper_widths[0])
    assert not traj.attached[-1].any()


def test_the_product_ends_resting_on_the_table_at_its_planned_pose(full):
    _, plan, _ = full
    robot = plan.make_robot()
    traj = plan.trajectory
    down = next(s for s in traj.segments if s.name == SegmentName.PLACE_DOWN)
    g = plan.grasps["right"]  # the block's hand places
    assert g.part == "block"
    # Independent of Plan.part_poses: FK of the right TCP where place_down ends.
    T_block = robot.link_pose(robot.tcp_link("right"), traj.q[down.end]) @ np.linalg.inv(
        g.T_part_tcp
    )
    T_plan = plan.cycle["placed"]["T_world_product"]
    assert np.linalg.norm(T_block[:3, 3] - T_plan[:3, 3]) < 1e-3
    R = T_plan[:3, :3].T @ T_block[:3, :3]
    assert np.arccos(np.clip((np.trace(R) - 1) / 2, -1, 1)) < 1e-3
    T_A_B = np.linalg.inv(plan.assembly.T_world_A) @ plan.assembly.T_world_B
    product = trimesh.util.concatenate(
        [mesh_at(plan, "block", T_block), mesh_at(plan, "peg", T_block @ T_A_B)]
    )
    h = plan.table.height
    assert product.vertices[:, 2].min() == pytest.approx(h, abs=1e-3)
    # It rests: its centre of mass above the hull of what touches the table.
    from scipy.spatial import Delaunay

    touching = product.vertices[product.vertices[:, 2] < h + 1e-3, :2]
    assert Delaunay(touching).find_simplex(product.center_mass[:2]) >= 0
    # Nothing moves after it is let go: the parts stay where they were put down.
    poses = plan.part_poses(robot)
    release = next(s for s in traj.segments if s.name == SegmentName.PLACE_RELEASE)
    for name in ("block", "peg"):
        P = poses[name][release.start :]
        np.testing.assert_allclose(P, np.broadcast_to(P[-1], P.shape), atol=1e-12)
    np.testing.assert_allclose(poses["block"][-1], T_block, atol=1e-9)


def test_verify_refuses_a_product_not_where_it_was_planned(full):
    _, plan, _ = full
    bad = copy.deepcopy(plan)
    bad.world = plan.world
    bad.cycle["placed"]["T_world_product"][0, 3] += 0.002
    problems = pipeline.verify(bad, plan.world.robot, world=plan.world)
    assert any("off its planned place pose" in p for p in problems), problems


@pytest.mark.parametrize("home", [False, True])
def test_place_false_ends_holding_the_product(full, home):
    _, _, db = full
    plan = pipeline.plan(peg_hole(place=False, home=home), grasp_db=db)
    assert plan.ok, plan.message
    assert [s.name for s in plan.trajectory.segments] == CYCLE[:8] + CYCLE[-1:] * home
    traj = plan.trajectory
    if home:
        np.testing.assert_allclose(traj.q[-1], plan.make_robot().initial_pose, atol=1e-9)
    assert traj.attached[-1].tolist() == [True, False]  # the block's hand holds the product
    robot = plan.make_robot()
    poses = plan.part_poses(robot)
    T_A_B = np.linalg.inv(plan.assembly.T_world_A) @ plan.assembly.T_world_B
    np.testing.assert_allclose(np.linalg.inv(poses["block"][-1]) @ poses["peg"][-1], T_A_B,
                               atol=1e-3)  # fmt: skip
    low = mesh_at(plan, "block", poses["block"][-1]).vertices[:, 2].min()
    assert low > plan.table.height  # held, not put down (at home it hangs 1.6 mm above it)
    assert plan.cycle["placed"] is None
    assert pipeline.verify(plan, robot, world=plan.world) == []


def test_release_false_ends_at_insert_as_before(full):
    _, _, db = full
    plan = pipeline.plan(peg_hole(release=False), grasp_db=db)
    assert plan.ok, plan.message
    assert [s.name for s in plan.trajectory.segments] == CYCLE[:6]
    assert plan.cycle is None and "cycle" not in plan.to_dict()


@pytest.mark.parametrize(
    "cycle, field, message",
    [
        ({"palce": True}, "cycle.palce", "did you mean 'place'"),
        ({"place": "yes"}, "cycle.place", "true or false"),
        ({"home": 1}, "cycle.home", "true or false"),
        ({"place_xy": [0.4]}, "cycle.place_xy", ""),
        ({"place_xy": "here"}, "cycle.place_xy", ""),
        ({"place_xy": [2.0, 0.0]}, "cycle.place_xy", "off the table top"),
        ({"place_xy": [0.4, -0.9]}, "cycle.place_xy", "off the table top"),
        ({"release": False, "place": True}, "cycle.place", "needs cycle.release"),
        ({"place": False, "place_xy": [0.4, 0.0]}, "cycle.place_xy", "needs cycle.place"),
    ],
)
def test_bad_cycle_values_name_the_field(cycle, field, message):
    with pytest.raises(TaskError, match=rf"{field}: .*{message}"):
        peg_hole(**cycle)


def test_a_place_position_beyond_the_placing_arms_reach_is_a_task_error(full):
    _, _, db = full
    with pytest.raises(TaskError, match=r"cycle.place_xy: .*out of reach of the placing arm"):
        pipeline.plan(peg_hole(place_xy=[0.9, -0.65]), grasp_db=db)


def test_a_place_position_no_pose_reaches_is_an_infeasible_result_with_the_reason(full):
    _, _, db = full
    # The best assembly pose (the one the default task places with): nothing else changes.
    plan = pipeline.plan(peg_hole(place_xy=[0.17, -0.55]), grasp_db=db, max_motion_attempts=1)
    assert plan.status == dualasm.Status.infeasible
    assert "to_preplace" in plan.message and "place candidates" in plan.message, plan.message
    assert not plan.ok


def test_solutions_whose_placing_hand_reaches_a_place_pose_are_planned_first():
    """_placeable_first: placeable solutions first in search order; none placeable: only
    the first is planned (the motion then says why), not every one of them."""
    from types import SimpleNamespace

    from dualasm import pipeline

    task = SimpleNamespace(
        assembly=SimpleNamespace(base="block", other="peg"),
        cycle=SimpleNamespace(release=True),
    )

    def sol(k: int, reach: bool):
        T = np.eye(4)
        T[0, 3] = 0.0 if reach else 1.0  # the placing (right) hand's grasp of the product
        return SimpleNamespace(
            k=k,
            part={"right": "A", "left": "B"},
            T_tcp_part={"right": T},
            jaw_width={"right": 0.02},
        )

    robot = SimpleNamespace(ik=lambda arm, T, q_seed=None: np.zeros(6) if T[0, 3] > -0.5 else None)
    world = SimpleNamespace(robot=robot)
    product = SimpleNamespace(candidates=[np.eye(4)])
    free = lambda arm, T, s, q: True  # noqa: E731 (the place pose's collision check)
    sols = [sol(0, False), sol(1, True), sol(2, False), sol(3, True), sol(4, True)]
    got = pipeline._placeable_first(task, world, sols, product, 4, free)
    assert [s.k for s in got] == [1, 3, 4, 0]
    none = [sol(k, False) for k in range(6)]
    assert [s.k for s in pipeline._placeable_first(task, world, none, product, 4, free)] == [0]
    assert [s.k for s in pipeline._placeable_first(task, world, sols, None, 2, free)] == [0, 1]
    # Reachable but colliding there (solution 3's grasp): not placeable either.
    sols[3].T_tcp_part["right"][1, 3] = 0.5
    blocked = lambda arm, T, s, q: T[1, 3] == 0.0  # noqa: E731
    got = pipeline._placeable_first(task, world, sols, product, 4, blocked)
    assert [s.k for s in got] == [1, 4, 0, 2]
