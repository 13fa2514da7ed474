"""The mesh-facts cache: stable placements and mass properties computed once per mesh, equal
bit for bit to a fresh computation, never trusted when damaged, harmless when unwritable."""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest
import trimesh

from dualasm import mesh_cache
from dualasm.grasps.part import load_part
from dualasm.placement import stable_placements


@pytest.fixture
def cache(tmp_path, monkeypatch):
    folder = tmp_path / "facts"
    monkeypatch.setenv(mesh_cache.ENV_VAR, str(folder))
    return folder


def _bracket():
    a = trimesh.creation.box((0.06, 0.02, 0.01))
    b = trimesh.creation.box((0.01, 0.02, 0.04))
    b.apply_translation((0.025, 0.0, 0.025))
    return trimesh.util.concatenate([a, b])


def _same(p, q) -> bool:
    return len(p) == len(q) and all(
        a.index == b.index
        and a.probability == b.probability
        and np.array_equal(a.T_table_part, b.T_table_part)
        for a, b in zip(p, q)
    )


def test_cached_placements_equal_a_fresh_computation(cache, monkeypatch):
    mesh = _bracket()
    first = stable_placements(mesh, limit=3)
    assert len(list(cache.glob("stable-placements-*.json"))) == 1
    again = stable_placements(mesh, limit=3)
    monkeypatch.setenv(mesh_cache.ENV_VAR, "off")
    fresh = stable_placements(mesh, limit=3)
    assert _same(first, again) and _same(first, fresh)


def test_the_key_covers_the_arrays_and_the_parameters(cache):
    mesh = _bracket()
    stable_placements(mesh, limit=3)
    stable_placements(mesh, limit=2)  # another limit: another entry
    stable_placements(mesh, limit=3, center_mass=(0.0, 0.0, 0.001))
    moved = mesh.copy()
    moved.vertices[0, 0] += 1e-9  # one vertex a nanometre off: another mesh
    stable_placements(moved, limit=3)
    assert len(list(cache.glob("stable-placements-*.json"))) == 4


@pytest.mark.parametrize("damage", ["truncated", "foreign", "not json"])
def test_a_damaged_entry_is_recomputed_and_rewritten(cache, damage, monkeypatch):
    mesh = _bracket()
    good = stable_placements(mesh, limit=3)
    (entry,) = cache.glob("stable-placements-*.json")
    text = entry.read_text()
    entry.write_text(
        {
            "truncated": text[: len(text) // 2],
            "foreign": '{"key": "x", "value": 1}',
            "not json": "\x00\x01",
        }[damage]  # fmt: skip
    )
    assert _same(stable_placements(mesh, limit=3), good)
    assert entry.read_text() == text


def test_a_cache_path_that_is_a_file_still_answers(tmp_path, monkeypatch):
    blocker = tmp_path / "file"
    blocker.write_text("")
    monkeypatch.setenv(mesh_cache.ENV_VAR, str(blocker / "facts"))
    assert len(stable_placements(_bracket(), limit=2)) == 2


def test_part_mass_is_cached_and_equal_to_trimesh(cache):
    mesh = trimesh.creation.cylinder(radius=0.01, height=0.03, sections=24)
    mesh.apply_translation((0.002, -0.001, 0.01))
    part = load_part(mesh)
    com, volume = part.center_mass, part.volume
    welded = part.mesh
    assert part.center_mass_source == "solid"
    assert volume == pytest.approx(welded.volume, rel=1e-12)
    np.testing.assert_allclose(com, welded.center_mass, atol=1e-12)
    again = load_part(mesh)  # a new Part: from the cache, without building the trimesh
    assert np.array_equal(again.center_mass, com) and again.volume == volume
    assert "mesh" not in again.__dict__


def test_an_open_mesh_gets_its_surface_centroid(cache):
    box = trimesh.creation.box((0.04, 0.02, 0.01))
    box.update_faces(np.arange(len(box.faces)) != 0)  # one triangle missing
    part = load_part(box)
    assert part.center_mass_source == "surface" and part.volume == 0.0
    again = load_part(box)
    assert again.center_mass_source == "surface" and np.array_equal(
        again.center_mass, part.center_mass
    )


def test_a_warm_plan_does_not_import_trimesh(cache, tmp_path):
    """What the cache is for: the second run of a task with automatic placement and a
    product put down (flat_block) never imports trimesh (nor scipy)."""
    code = (
        "import sys, dualasm\n"
        "from dualasm.task import bundled_tasks, load_task\n"
        "from dualasm.world import World\n"
        "from dualasm.pipeline import Product\n"
        "t = load_task(bundled_tasks()['flat_block'])\n"
        "w = World.from_task(t)\n"
        "Product.of(t, w)\n"
        "print('trimesh' in sys.modules)\n"
    )
    env = dict(os.environ, **{mesh_cache.ENV_VAR: str(cache)})
    run = [subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                          text=True, check=True).stdout.strip() for _ in range(2)]  # fmt: skip
    assert run == ["True", "False"]
