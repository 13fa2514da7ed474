"""The C++ TOPP-RA timing against the toppra package on the same spline and constraints.

toppra (and scipy, which it uses) is a test dependency only: dualasm's motion path never
imports either.
"""

from __future__ import annotations

import logging
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from dualasm import _core

N_WAYPOINTS = 20


def random_path(seed: int, n_waypoints: int = N_WAYPOINTS) -> np.ndarray:
    """A random-walk 12-D path (rad), about what the planner's shortcut paths look like."""
    rng = np.random.default_rng(seed)
    return np.cumsum(rng.uniform(-0.3, 0.3, (n_waypoints, 12)), axis=0)


def limits(seed: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(100 + seed)
    return rng.uniform(0.5, 3.0, 12), rng.uniform(0.5, 3.0, 12)


def chord_parameters(path: np.ndarray) -> np.ndarray:
    s = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(path, axis=0), axis=1))]
    return s / s[-1]


def toppra_reference(path, vmax, amax):
    """What dualasm.motion did before the C++ port: toppra on the clamped spline, the same
    margins, interpolation discretisation, grid and constant-acceleration parametrisation."""
    ta = pytest.importorskip("toppra")
    import toppra.algorithm as algo
    import toppra.constraint as constraint

    logging.getLogger("toppra").setLevel(logging.WARNING)
    spline = ta.SplineInterpolator(chord_parameters(path), path, bc_type="clamped")
    vel = constraint.JointVelocityConstraint(np.c_[-0.98 * vmax, 0.98 * vmax])
    acc = constraint.JointAccelerationConstraint(
        np.c_[-0.95 * amax, 0.95 * amax],
        discretization_scheme=constraint.DiscretizationType.Interpolation,
    )
    n_grid = int(min(2000, max(100, 20 * len(path))))
    inst = algo.TOPPRA(
        [vel, acc],
        spline,
        parametrizer="ParametrizeConstAccel",
        gridpoints=np.linspace(0.0, 1.0, n_grid),
    )
    return inst.compute_trajectory(0.0, 0.0)


@pytest.mark.parametrize("seed", range(4))
def test_matches_toppra(seed):
    path = random_path(seed)
    vmax, amax = limits(seed)
    ref = toppra_reference(path, vmax, amax)
    assert ref is not None
    r = _core.time_optimal_trajectory(path, vmax, amax, dt=0.01)
    assert r.solved, r.message
    assert r.grid_points == 400
    assert r.slowdown < 1.02
    # The same time-optimal timing: the durations agree (to ~1e-6 in practice; toppra shrinks
    # each next state by 1e-4 for its LP solver), and so do the motions.
    assert r.duration / r.slowdown == pytest.approx(ref.duration, rel=5e-3)
    if r.slowdown == 1.0:
        t = np.clip(r.t, 0.0, ref.duration)
        np.testing.assert_allclose(r.q, ref(t), atol=1e-3)
        np.testing.assert_allclose(r.qd[1:-1], ref(t, 1)[1:-1], atol=5e-3)


@pytest.mark.parametrize("seed", range(4))
def test_samples_within_the_limits_and_on_the_spline(seed):
    CubicSpline = pytest.importorskip("scipy.interpolate").CubicSpline
    path = random_path(seed)
    vmax, amax = limits(seed)
    r = _core.time_optimal_trajectory(path, vmax, amax, dt=0.01)
    assert r.solved, r.message
    assert np.all(np.abs(r.qd) <= vmax * (1 + 1e-9))
    assert np.all(np.abs(r.qdd) <= amax * (1 + 1e-9))
    # Time-optimal: some joint is at (the margin of) a limit at some sample.
    use = np.maximum(np.abs(r.qd) / vmax, np.abs(r.qdd) / amax).max(axis=1)
    assert use.max() > 0.94
    assert np.all(np.diff(r.t) > 0) and r.t[0] == 0.0
    np.testing.assert_allclose(np.diff(r.t), 0.01 * r.slowdown, rtol=0.02)
    np.testing.assert_array_equal(r.q[[0, -1]], path[[0, -1]])
    np.testing.assert_array_equal(r.qd[[0, -1]], 0.0)
    # q(t) is the clamped spline at the reported path parameter, s rising from 0 to 1.
    spline = CubicSpline(chord_parameters(path), path, bc_type="clamped")
    assert r.s[0] == 0.0 and r.s[-1] == pytest.approx(1.0)
    assert np.all(np.diff(r.s) >= 0)
    np.testing.assert_allclose(r.q, spline(r.s), atol=1e-9)
    # qd = q'(s) ṡ is tangent to the spline.
    tangent = spline(r.s, 1)
    cos = np.einsum("ij,ij->i", r.qd, tangent)[1:-1] / (
        np.linalg.norm(r.qd[1:-1], axis=1) * np.linalg.norm(tangent[1:-1], axis=1)
    )
    np.testing.assert_allclose(cos, 1.0, atol=1e-9)


def test_deterministic():
    path = random_path(9)
    vmax, amax = limits(9)
    a = _core.time_optimal_trajectory(path, vmax, amax)
    b = _core.time_optimal_trajectory(path, vmax, amax)
    for name in ("t", "s", "q", "qd", "qdd"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))


def test_spline_and_parameters_match_scipy():
    CubicSpline = pytest.importorskip("scipy.interpolate").CubicSpline
    path = random_path(3, 7)
    s = chord_parameters(path)
    np.testing.assert_allclose(_core.chord_length_parameters(path), s, rtol=1e-14)
    ours = _core.ClampedCubicSpline(s, path)
    ref = CubicSpline(s, path, bc_type="clamped")
    x = np.linspace(0.0, 1.0, 301)
    for order in range(3):
        np.testing.assert_allclose(ours(x, order), ref(x, order), atol=1e-9)
    np.testing.assert_allclose(ours(0.37), ref(0.37), atol=1e-12)


def test_bad_input_names_the_argument():
    path = random_path(0)
    vmax, amax = limits(0)
    with pytest.raises(_core.InputError, match=r"velocity_limits has shape \(11,\).*per joint"):
        _core.time_optimal_trajectory(path, vmax[:11], amax)
    with pytest.raises(_core.InputError, match=r"acceleration_limits\[2\]"):
        _core.time_optimal_trajectory(path, vmax, amax * np.r_[1, 1, -1, np.ones(9)])
    with pytest.raises(_core.InputError, match="waypoints has shape"):
        _core.time_optimal_trajectory(path[0], vmax, amax)
    with pytest.raises(_core.InputError, match="coincide"):
        _core.time_optimal_trajectory(np.r_[path[:3], path[2:3]], vmax, amax)
    with pytest.raises(_core.InputError, match="dt"):
        _core.time_optimal_trajectory(path, vmax, amax, dt=0.0)


def test_motion_imports_neither_toppra_nor_scipy():
    """Timing a planned 12-D motion loads no toppra or scipy (they cost ~0.5 s to import)."""
    code = textwrap.dedent(
        """
        import sys
        import numpy as np
        import dualasm
        from dualasm import motion

        robot = dualasm.Robot.nextage()
        q0 = robot.initial_pose
        r = dualasm.plan_motion(robot, lambda q: True, q0, q0 + 0.2, planner="rrtconnect")
        path = np.r_[r.path, [q0 + 0.3]]
        traj = dualasm.time_parameterize(robot, path, validator=lambda q: True)
        assert traj.duration > 0
        print("toppra" in sys.modules, "scipy" in sys.modules)
        """
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["False", "False"], out.stdout + out.stderr


def rest_to_rest_seconds(a, b, vmax, amax) -> float:
    """The analytic duration (s) of a → b from rest to rest on the straight line: a trapezoid
    (or triangle) profile of the path parameter, limited by the slowest joint."""
    d = np.abs(np.asarray(b) - np.asarray(a))
    moving = d > 0
    if not moving.any():
        return 0.0
    sv, sa = np.min(vmax[moving] / d[moving]), np.min(amax[moving] / d[moving])
    if sv * sv / sa >= 1.0:  # never at full speed
        return 2.0 * np.sqrt(1.0 / sa)
    return sv / sa + 1.0 / sv


@pytest.mark.parametrize("seed", range(6))
def test_spline_timing_never_stalls(seed):
    """A spline timing over twice as slow as stopping at every waypoint is a numerical
    failure, not a motion (a gear-onto-shaft motion once came out at 1.85e6 s), and the
    motion's timing is never slower than stopping at every waypoint: random paths with
    near-cusps (a waypoint nudged towards its neighbour, as the shortcutter leaves them)."""
    rng = np.random.default_rng(seed)
    path = random_path(seed, 12)
    for k in rng.choice(np.arange(2, 11), 3, replace=False):  # near-cusps
        path[k] = path[k - 1] + rng.uniform(1e-7, 1e-4) * (path[k + 1] - path[k - 1])
    vmax, amax = limits(seed)
    at_rest = sum(rest_to_rest_seconds(a, b, vmax, amax) for a, b in zip(path, path[1:]))
    spline = _core.time_optimal_trajectory(path, vmax, amax)
    assert spline.status != _core.Status.success or spline.duration <= 2 * at_rest + 1.0
    # The motion's timing takes the faster of the spline and the waypoints timed at rest.
    r = _core.time_parameterize(path, vmax, amax)
    assert r.status == _core.Status.success
    assert r.duration <= at_rest + 1e-9
