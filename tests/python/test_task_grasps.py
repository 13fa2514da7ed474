"""The task file's [grasps] section (issue 13): the grasp planner's settings and time budget,
validated like the other sections, part of the grasp-DB key, with the task's seed."""

from __future__ import annotations

import shutil

import numpy as np
import pytest

import dualasm
from dualasm import Termination
from dualasm.grasps import GraspDB, GraspPlannerSettings, GraspStatus, plan_grasps
from dualasm.task import TaskError, bundled_tasks, load_task

PEG_HOLE = bundled_tasks()["peg_hole"]


def task_with(tmp_path, grasps: str = "", seed: int | None = None):
    for stl in ("block.stl", "peg.stl"):
        shutil.copy(PEG_HOLE.parent / stl, tmp_path / stl)
    text = PEG_HOLE.read_text()
    if seed is not None:
        text = (
            text.replace("seed = 0", f"seed = {seed}")
            if "seed = 0" in text
            else (f"seed = {seed}\n" + text)
        )
    if grasps:
        text += f"\n[grasps]\n{grasps}\n"
    path = tmp_path / "task.toml"
    path.write_text(text)
    return load_task(path)


def test_defaults_are_the_grasp_planners_defaults(tmp_path):
    task = task_with(tmp_path)
    assert task.grasps.settings(0).sha256 == GraspPlannerSettings().sha256


def test_settings_and_seed_reach_the_grasp_planner(tmp_path):
    task = task_with(
        tmp_path,
        "friction = 0.3\ndepth_steps = 2\nspacing = 0.008\ntip_margin = 0.003\npose_angle = 0.2",
        seed=7,
    )
    s = task.grasps.settings(task.seed)
    assert (s.friction, s.depth_steps, s.spacing, s.seed) == (0.3, 2, 0.008, 7)
    assert (s.tip_margin, s.pose_angle) == (0.003, 0.2)
    assert s.sha256 != task_with(tmp_path).grasps.settings(7).sha256


@pytest.mark.parametrize(
    ("line", "field", "message"),
    [
        ("friction = -1", "grasps.friction", "> 0"),
        ("friction = nan", "grasps.friction", "finite"),
        ("spacing = -0.01", "grasps.spacing", ">= 0"),
        ("penetration_tol = -1e-3", "grasps.penetration_tol", ">= 0"),
        ("tip_margin = -1e-3", "grasps.tip_margin", ">= 0"),
        ("pose_angle = 4", "grasps.pose_angle", "in \\[0, pi\\] rad"),
        ("depth_steps = 0", "grasps.depth_steps", "1..100"),
        ("depth_steps = 2.5", "grasps.depth_steps", "integer"),
        ("max_grasps = -1", "grasps.max_grasps", "0.."),
        ("time_budget = 0", "grasps.time_budget", "> 0 s"),
        ("time_budget = 1e300", "grasps.time_budget", "at most 86400 s"),
        ("frictoin = 0.3", "grasps.frictoin", "did you mean 'friction'"),
    ],
)
def test_bad_values_are_task_errors_naming_the_field(tmp_path, line, field, message):
    with pytest.raises(TaskError, match=rf"task\.toml: {field}: .*{message}"):
        task_with(tmp_path, line)


def test_max_grasps_keeps_the_best(tmp_path):
    mesh = PEG_HOLE.parent / "peg.stl"
    every = plan_grasps(mesh, unit=1.0)
    best = plan_grasps(mesh, unit=1.0, settings=GraspPlannerSettings(max_grasps=10))
    assert len(every) > 10 and len(best) == 10
    np.testing.assert_array_equal(best.poses, every.poses[:10])
    assert best.stats["grasps_over_max"] == len(every) - 10


def test_a_settings_change_is_a_new_db_entry_and_loses_nothing(tmp_path):
    db = GraspDB(tmp_path / "g.sqlite")
    mesh = PEG_HOLE.parent / "peg.stl"
    a = db.get_or_plan(mesh, unit=1.0)
    b = db.get_or_plan(mesh, unit=1.0, settings=GraspPlannerSettings(friction=0.3))
    assert not a.cached and not b.cached and a.settings_sha256 != b.settings_sha256
    again = db.get_or_plan(mesh, unit=1.0)
    assert again.cached and len(again) == len(a)
    np.testing.assert_array_equal(again.poses, a.poses)


def test_grasp_planning_stops_on_its_termination_and_is_not_cached(tmp_path):
    mesh = PEG_HOLE.parent / "peg.stl"
    out = plan_grasps(mesh, unit=1.0, termination=Termination(0.0))
    assert out.status is GraspStatus.TIMEOUT and len(out) == 0
    assert "stopped after stage 'load'" in out.message
    cancelled = Termination()
    cancelled.cancel()
    assert plan_grasps(mesh, unit=1.0, termination=cancelled).status is GraspStatus.CANCELLED
    db = GraspDB(tmp_path / "g.sqlite")
    assert db.get_or_plan(mesh, unit=1.0, termination=Termination(0.0)).status.value == "timeout"
    assert db.get(mesh, unit=1.0) is None  # nothing stored: the next call plans for real
    assert db.get_or_plan(mesh, unit=1.0).status is GraspStatus.FOUND


def test_a_plan_whose_grasp_budget_runs_out_is_a_timeout(tmp_path):
    task = task_with(tmp_path, "time_budget = 1e-9")
    result = dualasm.plan(task, grasp_db=tmp_path / "g.sqlite")
    assert result.status is dualasm.Status.timeout
    assert "time budget" in result.message
