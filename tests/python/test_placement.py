"""Stable placements (issue 13): placement = "auto" in a task file, the parts' resting poses
most probable first, tried until one plans; poses that would tip over are refused."""

from __future__ import annotations

import json
import shutil

import numpy as np
import pytest
import trimesh

import dualasm
from dualasm.placement import stable_placements
from dualasm.task import TaskError, bundled_tasks, load_task
from dualasm.world import World

PEG_HOLE = bundled_tasks()["peg_hole"]
BRACKET = bundled_tasks()["bracket_block"]


def copy_task(tmp_path, source, replace: dict[str, str]):
    for f in source.parent.iterdir():
        if f.suffix in (".stl", ".obj", ".ply"):
            shutil.copy(f, tmp_path / f.name)
    text = source.read_text()
    for old, new in replace.items():
        assert old in text, old
        text = text.replace(old, new, 1)
    path = tmp_path / "task.toml"
    path.write_text(text)
    return load_task(path)


def test_a_boxs_placements_rest_on_a_face_most_probable_first():
    box = trimesh.creation.box((0.05, 0.03, 0.02))
    places = stable_placements(box, limit=6)
    assert len(places) == 6
    p = [x.probability for x in places]
    assert p == sorted(p, reverse=True) and sum(p) == pytest.approx(1.0, abs=1e-6)
    # Most probable: on a 50 x 30 face (lowest centre of mass), then 50 x 20, then 30 x 20.
    heights = [
        round(float(np.ptp((np.asarray(box.vertices) @ x.T_table_part[:3, :3].T)[:, 2])), 4)
        for x in places
    ]
    assert heights == [0.02, 0.02, 0.03, 0.03, 0.05, 0.05]
    for x in places:
        V = box.vertices @ x.T_table_part[:3, :3].T + x.T_table_part[:3, 3]
        assert V[:, 2].min() == pytest.approx(0.0, abs=1e-9)
        com = x.T_table_part[:3, :3] @ box.center_mass + x.T_table_part[:3, 3]
        np.testing.assert_allclose(com[:2], 0.0, atol=1e-9)  # above the origin
        T = x.at(0.4, -0.1, -0.19)
        np.testing.assert_allclose((T[:3, :3] @ box.center_mass + T[:3, 3])[:2], [0.4, -0.1])


def test_a_flat_mesh_has_no_placement():
    flat = (np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0.0]]) * 0.05, np.array([[0, 1, 2]]))
    with pytest.raises(dualasm.InputError, match="no stable placement"):
        stable_placements(flat)


def test_auto_needs_a_spot_and_no_rotation(tmp_path):
    block = (
        '[parts.block]\nmesh = "block.stl"\nunit = "m"\n'
        "pose = { xyz = [0.40, -0.18, -0.19], quat_xyzw = [0.0, 0.0, 0.0, 1.0] }"
    )
    rotated = block.replace("[0.0, 0.0, 0.0, 1.0]", "[0.0, 0.0, 0.3826834, 0.9238795]")
    with pytest.raises(TaskError, match=r"parts\.block\.pose: with placement = 'auto'"):
        copy_task(tmp_path, PEG_HOLE, {block: rotated + '\nplacement = "auto"'})
    with pytest.raises(TaskError, match=r"parts\.block\.placement: 'sideways' is not one of"):
        copy_task(tmp_path, PEG_HOLE, {block: block + '\nplacement = "sideways"'})


def test_a_part_that_would_tip_over_is_refused_with_the_fix(tmp_path):
    # The bundled bracket stands on its 11 mm rib: only a fixture keeps it upright.
    with pytest.raises(
        TaskError, match=r"parts\.bracket\.pose: .*would tip over.*placement = \"auto\""
    ):
        World.from_task(copy_task(tmp_path, BRACKET, {"resting = false\n": ""}))


def test_a_part_on_a_fixture_is_not_checked_against_the_table(tmp_path):
    floating = "pose = { xyz = [0.40, 0.18, -0.12]"
    with pytest.raises(TaskError, match="floats 70.0 mm above the table"):
        World.from_task(
            copy_task(tmp_path, PEG_HOLE, {"pose = { xyz = [0.40, 0.18, -0.19]": floating})
        )
    task = copy_task(
        tmp_path, PEG_HOLE,
        {"pose = { xyz = [0.40, 0.18, -0.19], quat_xyzw = [0.0, 0.0, 0.0, 1.0] }":
         floating + ", quat_xyzw = [0.0, 0.0, 0.0, 1.0] }\nresting = false"},
    )  # fmt: skip
    assert task.parts["peg"].resting is False
    World.from_task(task)  # no TaskError


def test_a_plan_with_automatic_placements_records_the_one_used(tmp_path):
    task = copy_task(
        tmp_path, PEG_HOLE,
        {"pose = { xyz = [0.40, -0.18, -0.19], quat_xyzw = [0.0, 0.0, 0.0, 1.0] }":
         'pose = { xyz = [0.40, -0.18, 0.0] }\nplacement = "auto"'},
    )  # fmt: skip
    world = World.from_task(task)
    assert len(world.placements["block"]) >= 2 and world.placement_index == {"block": 0}
    result = dualasm.plan(task, grasp_db=tmp_path / "g.sqlite")
    assert result.status is dualasm.Status.success, result.message
    record = result.parts["block"].placement
    assert record["of"] == len(world.placements["block"]) and 0 <= record["index"] < record["of"]
    T = result.parts["block"].T_world_part
    expected = world.placements["block"][record["index"]].at(0.40, -0.18, task.table.height)
    np.testing.assert_allclose(T, expected, atol=1e-9)
    stored = json.loads(result.to_json())["parts"]["block"]["placement"]
    assert stored == {**record, "probability": pytest.approx(record["probability"], abs=1e-9)}
    assert any(s.stage.startswith("placements") for s in result.funnel)
    assert result.funnel[2].count == 1
    # A task without automatic placements writes no placement record (plan.json as before).
    plain = dualasm.plan(load_task(PEG_HOLE), grasp_db=tmp_path / "g.sqlite")
    assert "placement" not in json.loads(plain.to_json())["parts"]["block"]


def test_the_support_hull_matches_scipys():
    from scipy.spatial import ConvexHull

    from dualasm.world import _centroid, _hull_2d, _outside_support

    rng = np.random.default_rng(3)
    for _ in range(20):
        pts = rng.normal(size=(int(rng.integers(3, 60)), 2))
        ours = _hull_2d(pts)
        ref = pts[ConvexHull(pts).vertices]
        assert sorted(map(tuple, np.round(ours, 9))) == sorted(map(tuple, np.round(ref, 9)))
        p = rng.normal(size=2) * 2
        eq = ConvexHull(pts).equations
        assert _outside_support(p, pts, 1e-9) == pytest.approx(
            max(0.0, (eq[:, :2] @ p + eq[:, 2]).max())
        )
    box = trimesh.creation.box((0.05, 0.03, 0.02))
    box.apply_translation((0.1, -0.2, 0.3))
    np.testing.assert_allclose(_centroid(box), box.center_mass, atol=1e-12)
