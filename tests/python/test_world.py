"""One world per plan (issue 12): every part file read once, one table type from the task file
to plan.json and verify."""

from __future__ import annotations

import json
from collections import Counter
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

import dualasm
from dualasm import _core
from dualasm.pipeline import verify
from dualasm.task import bundled_tasks, load_task
from dualasm.world import Table, World

PEG_HOLE = bundled_tasks()["peg_hole"]


@pytest.fixture
def mesh_loads(monkeypatch):
    """Counts, per resolved file, every mesh read through the core loader or trimesh."""
    import trimesh

    counts: Counter = Counter()
    core_load, trimesh_load = _core.load_mesh, trimesh.load

    def counting_core(path, *args, **kwargs):
        counts[Path(path).resolve()] += 1
        return core_load(path, *args, **kwargs)

    def counting_trimesh(path, *args, **kwargs):
        counts[Path(path).resolve()] += 1
        return trimesh_load(path, *args, **kwargs)

    monkeypatch.setattr(_core, "load_mesh", counting_core)
    monkeypatch.setattr(trimesh, "load", counting_trimesh)
    return counts


@pytest.mark.parametrize("db_state", ["cold", "warm"])
def test_a_plan_reads_each_part_mesh_once(tmp_path, mesh_loads, db_state):
    task = load_task(PEG_HOLE)
    db = tmp_path / "g.sqlite"
    if db_state == "warm":
        assert dualasm.plan(task, grasp_db=db).status.value == "success"
        mesh_loads.clear()
    result = dualasm.plan(task, grasp_db=db)
    assert result.status.value == "success", result.message
    for spec in task.parts.values():
        assert mesh_loads[spec.mesh.resolve()] == 1, dict(mesh_loads)


def test_pictures_are_drawn_from_the_world_not_the_files(tmp_path, mesh_loads):
    task = load_task(PEG_HOLE)
    result = dualasm.plan(task, grasp_db=tmp_path / "g.sqlite")
    assert result.world is not None and set(result.world.meshes) == set(task.parts)
    mesh_loads.clear()
    written = result.save(tmp_path / "out", pictures=True)
    assert {"assembly.png", "keyframes.png", "funnel.png", "joints.png"} <= set(written)
    assert not any(p in mesh_loads for p in (s.mesh.resolve() for s in task.parts.values()))
    # A plan read back from its file has no world: the pictures read the recorded paths.
    back = dualasm.Plan.load(tmp_path / "out")
    assert back.world is None
    back.save(tmp_path / "again", pictures=True)
    for spec in task.parts.values():
        assert mesh_loads[spec.mesh.resolve()] == 1


def test_world_parts_hash_like_a_part_loaded_from_its_file():
    from dualasm.grasps.part import load_part

    task = load_task(PEG_HOLE)
    world = World.from_task(task)
    for name, spec in task.parts.items():
        direct = load_part(spec.mesh, unit=spec.unit)
        assert world.parts[name].mesh_sha256 == direct.mesh_sha256
        np.testing.assert_array_equal(world.mesh_arrays(name)[0], direct.vertices)


def test_plan_json_records_the_table_the_checks_used(tmp_path):
    task = load_task(PEG_HOLE)
    result = dualasm.plan(task, grasp_db=tmp_path / "g.sqlite")
    assert result.table == task.table and result.table.thickness == pytest.approx(0.05)
    recorded = json.loads(result.to_json())["table"]
    assert recorded["thickness"] == pytest.approx(task.table.thickness)
    back = dualasm.Plan.from_dict(json.loads(result.to_json())).table
    assert back.thickness == pytest.approx(result.table.thickness)
    assert back.center == pytest.approx(result.table.center)


def test_task_file_thickness_reaches_the_plan(tmp_path):
    text = PEG_HOLE.read_text().replace(
        "center = [0.55, 0.0]", "center = [0.55, 0.0]\nthickness = 0.12"
    )
    for name in ("block.stl", "peg.stl"):
        (tmp_path / name).write_bytes((PEG_HOLE.parent / name).read_bytes())
    (tmp_path / "task.toml").write_text(text)
    task = load_task(tmp_path / "task.toml")
    assert task.table.thickness == pytest.approx(0.12)
    world = World.from_task(task)
    T, extents = world.table.box()
    assert extents[2] == pytest.approx(0.12) and T[2, 3] == pytest.approx(-0.19 - 0.06)


def test_verify_uses_the_thickness_stored_in_the_plan(plan, robot):
    """A slab above the workspace: thin, it misses the trajectory; 1 m deep, it reaches down
    through the hands. verify must check the table the plan records, not a default."""
    thin = replace(plan.table, height=0.6, thickness=0.05)
    thick = replace(plan.table, height=0.6, thickness=1.0)
    plan.table = thin
    assert not [p for p in verify(plan, robot) if "table" in p]
    plan.table = thick
    assert any("table" in p for p in verify(plan, robot))


@pytest.mark.parametrize(
    ("fields", "message"),
    [
        ({"thickness": 0.0}, "thickness"),
        ({"size": (0.0, 1.0)}, "size"),
        ({"height": np.nan}, "finite"),
    ],
)
def test_a_bad_table_is_rejected(fields, message):
    with pytest.raises(dualasm.InputError, match=message):
        Table(**fields)
