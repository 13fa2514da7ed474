"""Task files: the bundled tasks load; malformed files fail with a message naming the field."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import dualasm
from dualasm.task import TaskError, bundled_tasks, load_task, quat_xyzw_to_matrix, rpy_to_matrix

REPO = Path(__file__).resolve().parents[2]
PEG_HOLE = REPO / "meshes" / "parts" / "peg_hole" / "task.toml"


def test_bundled_tasks_load():
    tasks = bundled_tasks()
    assert {"peg_hole", "bracket_block"} <= set(tasks)
    for path in tasks.values():
        task = load_task(path)
        assert len(task.parts) == 2
        assert task.assembly.base in task.parts and task.assembly.other in task.parts
        np.testing.assert_allclose(np.linalg.norm(task.assembly.direction), 1.0)


def test_peg_hole_values():
    task = load_task(PEG_HOLE)
    np.testing.assert_allclose(task.parts["block"].T_world_part[:3, 3], [0.40, -0.18, -0.19])
    np.testing.assert_allclose(task.assembly.T_base_other[:3, 3], [0, 0, 0.015])
    assert task.parts["peg"].unit == 1.0 and task.search.level == 1 and task.seed == 0
    assert task.arm_for_base == "right"


def test_quaternion_and_rpy_agree():
    # 90 degrees about z both ways.
    np.testing.assert_allclose(
        quat_xyzw_to_matrix([0, 0, np.sin(np.pi / 4), np.cos(np.pi / 4)]),
        rpy_to_matrix([0, 0, np.pi / 2]),
        atol=1e-12,
    )


def malformed(tmp_path, old, new, count=1):
    text = PEG_HOLE.read_text()
    assert old in text, old
    path = tmp_path / "task.toml"
    path.write_text(text.replace(old, new, count))
    for stl in ("block.stl", "peg.stl"):
        (tmp_path / stl).write_bytes((PEG_HOLE.parent / stl).read_bytes())
    return path


BAD = [
    (
        "[search]\nmethod",
        "[search]\nmethd",
        r"search\.methd: unknown key \(did you mean 'method'\?\)",
    ),
    ("[planner]", "[planer]", r"planer: unknown key \(did you mean 'planner'\?\)"),
    ('mesh = "peg.stl"', 'mesh = "pegg.stl"', r"parts\.peg\.mesh: file 'pegg.stl' does not exist"),
    (
        "quat_xyzw = [0.0, 0.0, 0.0, 1.0] }\n\n[parts.peg]",
        "quat_xyzw = [0.0, 0.0, 0.0, 0.0] }\n\n[parts.peg]",
        r"parts\.block\.pose\.quat_xyzw: zero quaternion",
    ),
    ("retreat = 0.07", "retreat = nan", r"assembly\.retreat: nan is not a finite number"),
    ("retreat = 0.07", 'retreat = "far"', r"assembly\.retreat: expected a number, got str"),
    ("level = 1", "level = 1.5", r"search\.level: expected an integer"),
    ("level = 1", "level = 7", r"search\.level: icosphere level must be 0\.\.3"),
    (
        'other = "peg"',
        'other = "pig"',
        r"assembly\.other: 'pig' is not a part \(did you mean 'peg'\?\)",
    ),
    ('unit = "m"', 'unit = "furlong"', r"parts\.block\.unit: unknown unit 'furlong'"),
    (
        "direction = [0.0, 0.0, 1.0]",
        "direction = [0.0, 0.0]",
        r"assembly\.direction: expected a list of 3 numbers",
    ),
    (
        "direction = [0.0, 0.0, 1.0]",
        "direction = [0.0, 0.0, 0.0]",
        r"assembly\.direction: must be a non-zero vector",
    ),
    ('name = "rrtconnect"', 'name = "astar"', r"planner\.name: 'astar' is not one of"),
    ("size = [0.8, 1.4]", "size = [0.8, -1.4]", r"table\.size: extent must be > 0"),
    ("[parts.block]", "[parts.block]\ncolour = 'red'", r"parts\.block\.colour: unknown key"),
    ("seed = 0", "seed = true", r"seed: expected an integer, got bool"),
]


@pytest.mark.parametrize(("old", "new", "message"), BAD)
def test_malformed_task_is_rejected(tmp_path, old, new, message):
    path = malformed(tmp_path, old, new)
    with pytest.raises(TaskError, match=message) as info:
        load_task(path)
    assert str(path) in str(info.value)
    assert isinstance(info.value, dualasm.InputError) and isinstance(info.value, ValueError)


def test_not_toml_and_missing(tmp_path):
    bad = tmp_path / "x.toml"
    bad.write_text("[parts\nmesh=")
    with pytest.raises(TaskError, match="not valid TOML"):
        load_task(bad)
    with pytest.raises(TaskError, match="does not exist"):
        load_task(tmp_path / "missing.toml")
