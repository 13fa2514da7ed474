"""A task's `[hand] file = ...`: one hand.json of the user's own used by every stage."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

import dualasm
from dualasm import render
from dualasm._paths import data_dir
from dualasm.pipeline import verify
from dualasm.task import TaskError, bundled_tasks, load_task

PEG_HOLE = bundled_tasks()["peg_hole"]
BUNDLED_HAND_DIR = data_dir() / "meshes" / "robotiq_2f85"


def copy_hand(folder: Path, name: str = "my_gripper") -> Path:
    """The bundled hand.json and its STL pieces under another name in ``folder``: the same
    geometry, but another grasp-database key (the name is part of the hand's parameters)."""
    folder.mkdir(parents=True, exist_ok=True)
    for stl in BUNDLED_HAND_DIR.glob("*.stl"):
        shutil.copy(stl, folder / stl.name)
    desc = json.loads((BUNDLED_HAND_DIR / "hand.json").read_text())
    desc["name"] = name
    (folder / "hand.json").write_text(json.dumps(desc))
    return folder / "hand.json"


def task_with_hand(folder: Path, hand_section: str) -> Path:
    """The peg-and-hole task in ``folder`` (meshes copied) with ``hand_section`` appended."""
    for stl in ("block.stl", "peg.stl"):
        shutil.copy(PEG_HOLE.parent / stl, folder / stl)
    path = folder / "task.toml"
    path.write_text(PEG_HOLE.read_text() + "\n[hand]\n" + hand_section + "\n")
    return path


@pytest.fixture(scope="module")
def planned(tmp_path_factory):
    """One plan of the peg-and-hole task with a copied hand (planning is the slow part)."""
    work = tmp_path_factory.mktemp("own_hand")
    hand_json = copy_hand(work / "grippers")
    task = load_task(task_with_hand(work, 'file = "grippers/hand.json"'))
    db = work / "grasps.sqlite"
    return task, hand_json, db, dualasm.plan(task, grasp_db=db)


def test_hand_file_resolves_against_the_task_file(planned):
    task, hand_json, _, _ = planned
    assert task.hand.file == hand_json.resolve() and task.hand.name is None
    assert task.make_hand().name == "my_gripper"


def test_a_task_with_a_hand_file_plans_and_verifies(planned):
    task, hand_json, _, plan = planned
    assert plan.status == dualasm.Status.success, plan.message
    assert plan.hand == {"name": "my_gripper", "file": str(hand_json.resolve())}
    robot = dualasm.Robot.nextage()
    assert verify(plan, robot) == []
    assert plan.make_hand() == task.make_hand()


def test_plan_json_round_trips_the_hand(planned, tmp_path):
    _, hand_json, _, plan = planned
    plan.save(tmp_path, pictures=False)
    assert json.loads((tmp_path / "plan.json").read_text())["hand"]["name"] == "my_gripper"
    loaded = dualasm.Plan.load(tmp_path)
    assert loaded.hand == plan.hand and loaded.hand_file == hand_json.resolve()
    assert loaded.to_json(include_timings=False) == plan.to_json(include_timings=False)


def test_the_grasp_db_holds_sets_for_the_new_hand(planned):
    task, _, db, _ = planned
    with dualasm.GraspDB(db) as grasp_db:
        sets = grasp_db.list()
    own = task.make_hand().params_sha256
    assert own != dualasm.Hand.robotiq_2f85().params_sha256
    assert {s.part_name for s in sets if s.hand_sha256 == own} == {"block", "peg"}
    assert {s.hand_name for s in sets} == {"my_gripper"}


def test_the_pictures_draw_the_plans_hand(planned):
    _, hand_json, _, plan = planned
    renderer = render.PlanRenderer(plan, dualasm.Robot.nextage())
    assert renderer.model.hand_file == str(hand_json.resolve())
    poses = render.hand_piece_poses(np.eye(4), 0.02, renderer.model.hand_file)
    assert len(poses) == len(plan.make_hand().pieces)


def test_a_plan_without_a_hand_field_uses_the_bundled_hand(planned):
    _, _, _, plan = planned
    d = plan.to_dict()
    del d["hand"]  # as written before plans recorded their hand
    old = dualasm.Plan.from_dict(d)
    assert old.hand is None and old.hand_file is None
    assert old.make_hand() == dualasm.Hand.robotiq_2f85()
    assert "hand" not in old.to_dict()


BAD_HAND = [
    (
        'name = "robotiq_2f85"\nfile = "grippers/hand.json"',
        r"hand: give either name \(the bundled hand\) or file \(a hand.json\), not both",
    ),
    ('file = "grippers/nope.json"', r"hand\.file: file 'grippers/nope.json' does not exist"),
    ('fil = "grippers/hand.json"', r"hand\.fil: unknown key \(did you mean 'file'\?\)"),
    ("file = 3", r"hand\.file: expected a file path, got int 3"),
    ('name = "robotiq_2f140"', r"hand\.name: 'robotiq_2f140' is not one of 'robotiq_2f85'"),
]


@pytest.mark.parametrize(("section", "message"), BAD_HAND)
def test_malformed_hand_section_is_rejected(tmp_path, section, message):
    copy_hand(tmp_path / "grippers")
    path = task_with_hand(tmp_path, section)
    with pytest.raises(TaskError, match=message) as info:
        load_task(path)
    assert str(path) in str(info.value)


def test_an_unusable_hand_json_names_the_task_and_the_hand_file(tmp_path):
    hand_json = copy_hand(tmp_path / "grippers")
    desc = json.loads(hand_json.read_text())
    del desc["pad"]
    hand_json.write_text(json.dumps(desc))
    task = load_task(task_with_hand(tmp_path, 'file = "grippers/hand.json"'))
    with pytest.raises(TaskError, match=r"task\.toml: hand\.file: hand file .*hand\.json.* has no"):
        task.make_hand()
