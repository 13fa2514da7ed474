"""IK: FK∘IK round trips, limits, budgets, determinism, batch and bad input."""

from __future__ import annotations

import signal
import threading

import numpy as np
import pytest

import dualasm
from dualasm import _core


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
    assert robot.ik("left", inside_body, max_attempts=30) is None
    q0 = robot.arm_q("left", robot.initial_pose)
    solver = robot.ik_solver("left")
    # Behind the body the wrist would lie beyond its reach: answered without a search.
    _, ok, _, attempts = solver.solve_batch(inside_body[None], q_seed=q0, max_attempts=30)
    assert not ok[0] and attempts[0] <= 1
    # A pose the solver searches for and fails: the budget is a count of starts, not seconds.
    for T in _turned_poses(y=0.3):
        _, ok, _, attempts = solver.solve_batch(T[None], q_seed=q0, max_attempts=30)
        if not ok[0] and attempts[0] > 1:
            break
    else:
        pytest.fail("no searched, unreachable pose in the list")
    assert attempts[0] == 30
    _, ok, _, attempts = solver.solve_batch(T[None], q_seed=q0, max_attempts=12)
    assert not ok[0] and attempts[0] == 12


def _turned_poses(y: float):
    """Poses beside the robot (x -0.2..0.4 m, z -0.25..0.25 m) turned a quarter to a full turn
    about y or x: some are within the arm's wrist bound but have no IK."""
    for x in (-0.2, 0.0, 0.2, 0.4):
        for z in (-0.25, 0.0, 0.25):
            for turn in range(4):
                a = np.pi / 2 * (turn + 1)
                c, s = np.cos(a), np.sin(a)
                T = np.eye(4)
                if turn % 2:
                    T[1:3, 1:3] = [[c, -s], [s, c]]
                else:
                    T[0, 0], T[0, 2], T[2, 0], T[2, 2] = c, s, -s, c
                T[:3, 3] = [x, y, z]
                yield T


def test_same_seed_same_answer_and_workers_do_not_matter(robot):
    T = reachable_targets(robot, "left", 50, seed=11)
    a, ok_a = robot.ik_batch("left", T, seed=7, workers=1)
    b, ok_b = robot.ik_batch("left", T, seed=7, workers=2)
    np.testing.assert_array_equal(ok_a, ok_b)
    np.testing.assert_array_equal(a, b)
    c = robot.ik("left", T[3], seed=7)
    d = robot.ik("left", T[3], seed=7)
    np.testing.assert_array_equal(c, d)


def test_same_answer_beside_a_cpu_hog(robot):
    """Issue 14: the answer depends on the seed, not on how busy the machine is."""
    T = reachable_targets(robot, "right", 40, seed=12)
    solver = robot.ik_solver("right")
    q0 = robot.arm_q("right", robot.initial_pose)
    odd = _searched_unreachable(robot, "right")  # spends the whole attempt budget
    T = np.concatenate([odd[None], T])
    idle = solver.solve_batch(T, q_seed=q0, seed=3)
    stop = threading.Event()

    def hog():
        x = 0
        while not stop.is_set():
            x += 1

    threads = [threading.Thread(target=hog) for _ in range(2)]
    for t in threads:
        t.start()
    try:
        busy = solver.solve_batch(T, q_seed=q0, seed=3, workers=2)
    finally:
        stop.set()
        for t in threads:
            t.join()
    np.testing.assert_array_equal(idle[0], busy[0])  # Q
    np.testing.assert_array_equal(idle[1], busy[1])  # ok
    np.testing.assert_array_equal(idle[3], busy[3])  # attempts: the same work
    assert not idle[1][0] and idle[3][0] == 64


def _searched_unreachable(robot, arm: str) -> np.ndarray:
    """A pose the solver searches for (inside the wrist bound) and does not find."""
    solver = robot.ik_solver(arm)
    q0 = robot.arm_q(arm, robot.initial_pose)
    y = 0.3 if arm == "left" else -0.3
    return next(
        P for P in _turned_poses(y=y)
        if solver.solve_batch(P[None], q_seed=q0, max_attempts=8)[3][0] == 8
    )  # fmt: skip


def test_termination_cancels_without_an_exception(robot):
    odd = _searched_unreachable(robot, "left")
    cancelled = _core.Termination()
    cancelled.cancel()
    assert robot.ik("left", odd, termination=cancelled, max_attempts=10**9) is None
    # Cancelled from another thread while a batch of hours of work runs.
    t = _core.Termination()
    timer = threading.Timer(0.05, t.cancel)
    timer.start()
    _, ok, _, attempts = robot.ik_solver("left").solve_batch(
        np.stack([odd] * 4),
        q_seed=robot.arm_q("left", robot.initial_pose),
        termination=t,
        max_attempts=10**9,
    )
    timer.join()
    assert not ok.any()
    assert 1 <= attempts[0] < 10**9 and (attempts[1:] == 0).all()
    # A time cap is a termination too.
    assert robot.ik("left", odd, termination=_core.Termination(0.01), max_attempts=10**9) is None


def test_ctrl_c_stops_a_long_solve(robot):
    """A signal handler's KeyboardInterrupt (as Ctrl-C's) ends hours of IK work promptly, for a
    single solve (GIL held) and a batch (GIL released). SIGALRM from an interval timer: no
    other thread needs the GIL to send it."""
    odd = _searched_unreachable(robot, "left")

    def alarm(*_):
        raise KeyboardInterrupt

    previous = signal.signal(signal.SIGALRM, alarm)
    try:
        for call in (
            lambda: robot.ik("left", odd, max_attempts=10**9),
            lambda: robot.ik_batch("left", odd[None], max_attempts=10**9),
        ):
            signal.setitimer(signal.ITIMER_REAL, 0.05)
            with pytest.raises(KeyboardInterrupt):
                call()
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)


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
    with pytest.raises(dualasm.InputError, match="max_attempts"):
        robot.ik("right", np.eye(4), max_attempts=0)
    with pytest.raises(dualasm.InputError, match='"right" or "left"'):
        robot.ik("up", np.eye(4))
