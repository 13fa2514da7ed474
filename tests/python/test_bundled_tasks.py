"""The bundled tasks (issue 13, item 6): every one plans and verifies, and each has the
property its class is named for, measured on its meshes (not taken from make_parts.py)."""

from __future__ import annotations

import json

import numpy as np
import pytest

trimesh = pytest.importorskip("trimesh")
manifold3d = pytest.importorskip("manifold3d")

from dualasm.pipeline import plan  # noqa: E402
from dualasm.plan import Status  # noqa: E402
from dualasm.task import TaskError, bundled_tasks, load_task, task_from_dict  # noqa: E402
from dualasm.world import World  # noqa: E402

TASKS = bundled_tasks()
NEW = ["hex_nut", "key_slot", "fine_pin", "cap_post", "gear_shaft", "flat_block"]


def plan_task(task, robot, db):
    return plan(task, grasp_db=db, world=World.from_task(task, robot=robot))


@pytest.fixture(scope="module")
def planned(robot, db):
    """name -> the bundled task's plan, each planned once for the module."""
    plans: dict = {}

    def get(name: str):
        if name not in plans:
            plans[name] = plan_task(load_task(TASKS[name]), robot, db)
        return plans[name]

    return get


def mesh(name: str, part: str) -> trimesh.Trimesh:
    task = load_task(TASKS[name])
    return trimesh.load(task.parts[part].mesh, force="mesh")


def test_the_new_tasks_are_bundled():
    assert set(NEW) <= set(TASKS), sorted(TASKS)


@pytest.mark.parametrize("name", sorted(TASKS))
def test_every_bundled_task_plans_and_verifies(name, planned):
    result = planned(name)
    assert result.status is Status.success, result.message
    assert result.trajectory is not None and result.trajectory.duration > 0


@pytest.mark.parametrize("name", [*NEW, "wide_cap"])
def test_assembled_parts_do_not_interpenetrate(name):
    task = load_task(TASKS[name])

    def solid(part, T=None):
        m = mesh(name, part)
        T = np.eye(4) if T is None else T
        v = np.asarray(trimesh.transform_points(m.vertices, T), dtype=np.float32)
        return manifold3d.Manifold(
            manifold3d.Mesh(vert_properties=v, tri_verts=np.asarray(m.faces, dtype=np.uint32))
        )

    a = solid(task.assembly.base)
    b = solid(task.assembly.other, task.assembly.T_base_other)
    assert (a ^ b).volume() <= 1e-9  # m^3: 1 mm^3


def world_extent_z(name: str, part: str) -> float:
    task = load_task(TASKS[name])
    T = task.parts[part].T_world_part
    return float(np.ptp(trimesh.transform_points(mesh(name, part).vertices, T)[:, 2]))


def test_hex_nut_is_under_20_mm_tall_on_the_table():
    assert world_extent_z("hex_nut", "nut") < 0.020


def test_key_is_a_thin_plate():
    key = mesh("key_slot", "key")
    thickness = float(np.sort(key.bounding_box_oriented.primitive.extents)[0])
    assert 0.002 <= thickness <= 0.004
    assert min(key.extents[1:]) > 8 * thickness  # a plate, not a bar


def radii(m: trimesh.Trimesh, z0: float, z1: float) -> tuple[np.ndarray, np.ndarray]:
    """Radii (m) and angles (rad) about the z axis of the vertices with z0 < z < z1."""
    v = np.asarray(m.vertices)
    v = v[(v[:, 2] > z0) & (v[:, 2] < z1)]
    return np.hypot(v[:, 0], v[:, 1]), np.arctan2(v[:, 1], v[:, 0])


def test_fine_pin_has_at_least_96_sides_and_a_0_2_mm_clearance():
    pin, block = mesh("fine_pin", "pin"), mesh("fine_pin", "block")
    r, a = radii(pin, 0.0004, 0.0596)  # the shank's rings, not the chamfers' ends
    assert len(np.unique(np.round(a, 6))) >= 96
    # The hole's narrowest radius: the block's surface nearest to the axis, along the
    # inserted length (facet middles, not just vertices).
    axis = np.column_stack([np.zeros(20), np.zeros(20), np.linspace(0.016, 0.036, 20)])
    hole = float(trimesh.proximity.closest_point(block, axis)[1].min())
    clearance = 2 * (hole - r.max())  # diametral
    assert clearance == pytest.approx(0.0002, abs=1e-5)


def test_cap_fits_over_its_post():
    cap, block = mesh("cap_post", "cap"), mesh("cap_post", "block")
    post, _ = radii(block, 0.0385, 0.0597)
    post = post[post < 0.015]  # the post's rings, not the block's corners
    axis = np.column_stack([np.zeros(5), np.zeros(5), np.linspace(0.001, 0.006, 5)])
    cavity = float(trimesh.proximity.closest_point(cap, axis)[1].min())
    assert 0 < cavity - post.max() < 0.0005  # a close sliding fit
    assert not cap.contains([[0, 0, 0.01]])[0]  # hollow: open towards its rim


def test_wide_cap_is_wider_than_its_block_and_lies_upside_down():
    """wide_cap (two place-and-regrasps, tests/python/test_regrasp_twice.py): the cap is wider
    than the block (60 against 50 mm), hollow towards its rim, and lies with its rim up."""
    cap, block = mesh("wide_cap", "cap"), mesh("wide_cap", "block")
    assert np.ptp(cap.vertices[:, 0]) == pytest.approx(0.060, abs=1e-4)
    assert np.ptp(block.vertices[:, 0]) == pytest.approx(0.050, abs=1e-4)
    assert not cap.contains([[0, 0, 0.01]])[0]
    T = load_task(TASKS["wide_cap"]).parts["cap"].T_world_part
    assert (T[:3, :3] @ [0, 0, 1])[2] == pytest.approx(-1.0)  # its +z (to the closed end) down
    rim = trimesh.transform_points([[0, 0, 0]], T)[0]
    assert rim[2] == pytest.approx(-0.19 + 0.045, abs=1e-6)  # the rim 45 mm up: open side up


def test_gear_has_12_teeth_around_a_bore_on_the_shaft():
    gear, block = mesh("gear_shaft", "gear"), mesh("gear_shaft", "block")
    r, a = radii(gear, -1.0, 1.0)
    tips = np.sort(a[r > r.max() - 1e-6])
    gaps = np.diff(np.r_[tips, tips[0] + 2 * np.pi])
    assert np.count_nonzero(gaps > np.pi / 24) == 12  # 12 groups of tip vertices
    shaft, _ = radii(block, 0.047, 0.0676)
    shaft = shaft[shaft < 0.006]  # the shaft above its collar
    bore = float(trimesh.proximity.closest_point(gear, [[0, 0, 0.006]])[1][0])
    assert 0 < bore - shaft.max() < 0.0005


def test_flat_block_plans_only_with_auto_placement(planned, robot, db):
    path = TASKS["flat_block"]
    task = load_task(path)
    assert task.parts["block"].placement == "auto"
    auto = planned("flat_block")
    assert auto.status is Status.success, auto.message
    used = json.loads(auto.to_json())["parts"]["block"]["placement"]
    assert used["index"] >= 1  # not the most probable placement
    # The same task with the block lying as a user would put it (+z up, the pose of the
    # most probable placement): infeasible, or refused by the placement checks.
    raw = {k: (dict(v) if isinstance(v, dict) else v) for k, v in task.raw.items()}
    raw["parts"] = {k: dict(v) for k, v in raw["parts"].items()}
    del raw["parts"]["block"]["placement"]
    raw["parts"]["block"]["pose"] = {"xyz": [0.40, -0.18, -0.19], "quat_xyzw": [0, 0, 0, 1]}
    try:
        given = plan_task(task_from_dict(raw, path), robot, db)
    except TaskError:
        return
    assert given.status is Status.infeasible, given.status
