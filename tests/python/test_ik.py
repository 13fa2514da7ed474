"""IK: FK∘IK round trips, limits, budgets, determinism, batch and bad input."""

from __future__ import annotations

import time

import numpy as np
import pytest

import dualasm


def reachable_targets(robot, arm, n, seed):
    lo, hi = robot.joint_limits(arm)
    Q = np.random.default_rng(seed).uniform(lo, hi, size=(n, 6))
    return np.array([robot.fk(arm, q) for q in Q])


def angle_between(Ra, Rb):
    return np.arccos(np.clip((np.trace(Ra.T @ Rb) - 1) / 2, -1, 1))


@pytest.mark.parametrize("arm", ["right", "left"])
def test_round_trip_within_tolerance_and_limits(robot, arm):
    T = reachable_targets(robot, arm, 300, seed=10)
    Q, ok = robot.ik_batch(arm, T)
    assert ok.mean() >= 0.99
    lo, hi = robot.joint_limits(arm)
    for q, target in zip(Q[ok], T[ok]):
        assert np.all(q >= lo) and np.all(q <= hi)
        F = robot.fk(arm, q)
        assert np.linalg.norm(F[:3, 3] - target[:3, 3]) < 1e-5
        assert angle_between(F[:3, :3], target[:3, :3]) < 1e-4
    assert np.all(np.isnan(Q[~ok]))


def test_single_solve_prefers_the_seed(robot):
    q = robot.arm_q("right", robot.initial_pose) + 0.05
    sol = robot.ik("right", robot.fk("right", q), q_seed=q + 0.01)
    np.testing.assert_allclose(sol, q, atol=1e-4)


def test_unreachable_returns_none_within_budget(robot):
    far = np.eye(4)
    far[:3, 3] = [2.0, 0.0, 0.0]
    assert robot.ik("right", far) is None
    inside_body = np.eye(4)
    inside_body[:3, 3] = [-0.4, 0.0, -0.25]
    t0 = time.perf_counter()
    assert robot.ik("left", inside_body, timeout=0.01) is None
    assert time.perf_counter() - t0 < 0.01 + 0.5  # budget plus slack for a loaded machine


def test_same_seed_same_answer_and_workers_do_not_matter(robot):
    T = reachable_targets(robot, "left", 50, seed=11)
    # A generous budget: answers depend on the seed alone unless the budget runs out.
    a, ok_a = robot.ik_batch("left", T, seed=7, workers=1, timeout=1.0)
    b, ok_b = robot.ik_batch("left", T, seed=7, workers=2, timeout=1.0)
    np.testing.assert_array_equal(ok_a, ok_b)
    np.testing.assert_array_equal(a, b)
    c = robot.ik("left", T[3], seed=7)
    d = robot.ik("left", T[3], seed=7)
    np.testing.assert_array_equal(c, d)


def test_bad_targets(robot):
    with pytest.raises(dualasm.InputError, match=r"expected a \(4, 4\)"):
        robot.ik("right", np.eye(3))
    skew = np.eye(4)
    skew[0, 1] = 0.3
    with pytest.raises(dualasm.InputError, match="not a rigid transform"):
        robot.ik("right", skew)
    with pytest.raises(dualasm.InputError, match="non-finite"):
        robot.ik("right", np.full((4, 4), np.nan))
    with pytest.raises(dualasm.InputError, match=r"expected \(N, 4, 4\)"):
        robot.ik_batch("right", np.zeros((3, 4, 3)))
    with pytest.raises(dualasm.InputError, match="q_seed"):
        robot.ik("right", np.eye(4), q_seed=np.zeros(7))
    with pytest.raises(dualasm.InputError, match="timeout"):
        robot.ik("right", np.eye(4), timeout=0)
    with pytest.raises(dualasm.InputError, match='"right" or "left"'):
        robot.ik("up", np.eye(4))
