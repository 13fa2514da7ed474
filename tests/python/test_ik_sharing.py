"""The assembly search and the straight-line planner share the Robot's IK solvers: no seed
table is built again, and the answers are those of solvers with their own tables."""

from __future__ import annotations

import numpy as np
import pytest

import dualasm
from dualasm import _core
from dualasm.assembly import AssemblyTask, search_assembly
from dualasm.motion import _line_planner, _planner_cache, tcp_poses

ARMS = ("right", "left")


@pytest.fixture(scope="module")
def task() -> AssemblyTask:
    """The bundled peg-and-hole pair, all default rotations (it has solutions)."""
    return AssemblyTask.from_sample("peg_hole")


def own_solver(robot, arm):
    """What the search and the line planner used to build for themselves."""
    return _core.IkSolver(robot.model, arm, table_size=robot._ik_table_size)


def test_engine_and_line_planner_build_no_seed_table(task):
    robot = task.robot
    for arm in ARMS:
        robot.ik_solver(arm)
    built = _core.ik_seed_tables_built()
    task._engine = None
    task.engine()
    _planner_cache.pop(robot, None)
    _line_planner(robot)
    assert _core.ik_seed_tables_built() == built


def test_own_solvers_still_build_their_tables():
    model = dualasm.Robot.nextage().model
    built = _core.ik_seed_tables_built()
    _core.StraightLinePlanner(model, table_size=500)
    assert _core.ik_seed_tables_built() == built + 2


def test_search_with_shared_solvers_equals_search_with_own(task, monkeypatch):
    robot = task.robot
    task._engine = None
    shared = search_assembly(task, "exhaustive", workers=2, seed=3)
    with monkeypatch.context() as m:
        m.setattr(robot, "ik_solver", lambda arm: own_solver(robot, arm))
        task._engine = None
        own = search_assembly(task, "exhaustive", workers=2, seed=3)
    task._engine = None
    assert shared.solutions and len(shared.solutions) == len(own.solutions)
    for a, b in zip(shared.solutions, own.solutions):
        for k in a.q:
            np.testing.assert_array_equal(a.q[k], b.q[k])
        assert a.score == b.score
    assert shared.funnel == own.funnel


def test_straight_line_with_shared_solvers_equals_own(task):
    robot = task.robot
    q0 = robot.initial_pose
    goal = tcp_poses(robot, q0)
    goal[:, :3, 3] += [[0.02, 0.0, 0.06], [0.0, 0.03, 0.05]]
    free = _core.CallbackValidator(lambda q: True)
    own = _core.StraightLinePlanner(robot.model, table_size=robot._ik_table_size)
    shared = _core.StraightLinePlanner(
        robot.model, ik_right=robot.ik_solver("right"), ik_left=robot.ik_solver("left")
    )
    a, b = own.plan(free, q0, goal), shared.plan(free, q0, goal)
    assert a.solved and b.solved
    np.testing.assert_array_equal(a.path, b.path)


def test_solvers_of_another_arm_or_model_are_rejected(task):
    robot = task.robot
    right, left = robot.ik_solver("right"), robot.ik_solver("left")
    with pytest.raises(dualasm.InputError, match="right arm IK solver"):
        _core.StraightLinePlanner(robot.model, ik_right=left, ik_left=left)
    other = dualasm.Robot.nextage()
    with pytest.raises(dualasm.InputError, match="another RobotModel"):
        _core.StraightLinePlanner(other.model, ik_right=right, ik_left=left)
    with pytest.raises(dualasm.InputError, match="IkSolver or None"):
        _core.StraightLinePlanner(robot.model, ik_right=3)
