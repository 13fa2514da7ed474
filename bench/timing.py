"""Benchmark of the C++ TOPP-RA time parameterization against the toppra package.

Paths: 12-D random walks of 20 waypoints (about what the planner's shortcut paths look like),
the Nextage's velocity limits and 2 rad/s² per joint, sampled every 10 ms. Per path, the C++
call (``dualasm._core.time_optimal_trajectory``) and, in the same run, toppra with the same
spline (scipy's clamped CubicSpline on the chord-length parameter), the same margins (0.98 v,
0.95 a), interpolation discretisation, grid and constant-acceleration parametrisation: median
time per call (imports excluded), and the ratio of the durations found. The import cost that
the port removes from ``dualasm demo`` is measured in fresh processes.

    python bench/timing.py [--paths 20] [--repeats 5] [--imports 3] [--quick]

Without the toppra package the baseline rows are skipped (saying so). ``--quick``: 2 paths,
best of 2, 1 import run: a smoke test of the script whose figures mean little.
"""

from __future__ import annotations

import argparse
import logging
import statistics
import subprocess
import sys
import time

import numpy as np

import dualasm
from dualasm import _core

QUICK = {"paths": 2, "repeats": 2, "imports": 1}


def random_path(rng: np.random.Generator, n: int = 20) -> np.ndarray:
    return np.cumsum(rng.uniform(-0.3, 0.3, (n, 12)), axis=0)


def toppra_duration(path: np.ndarray, vmax: np.ndarray, amax: np.ndarray, dt: float) -> float:
    import toppra as ta
    import toppra.algorithm as algo
    import toppra.constraint as constraint

    s = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(path, axis=0), axis=1))]
    spline = ta.SplineInterpolator(s / s[-1], path, bc_type="clamped")
    vel = constraint.JointVelocityConstraint(np.c_[-0.98 * vmax, 0.98 * vmax])
    acc = constraint.JointAccelerationConstraint(
        np.c_[-0.95 * amax, 0.95 * amax],
        discretization_scheme=constraint.DiscretizationType.Interpolation,
    )
    grid = np.linspace(0.0, 1.0, int(min(2000, max(100, 20 * len(path)))))
    inst = algo.TOPPRA([vel, acc], spline, parametrizer="ParametrizeConstAccel", gridpoints=grid)
    traj = inst.compute_trajectory(0.0, 0.0)
    t = np.linspace(0.0, traj.duration, max(2, int(np.ceil(traj.duration / dt)) + 1))
    traj(t), traj(t, 1), traj(t, 2)  # sampled like the C++ result
    return float(traj.duration)


def best_of(fn, repeats: int) -> tuple[float, object]:
    times, value = [], None
    for _ in range(repeats):
        t0 = time.perf_counter()
        value = fn()
        times.append(time.perf_counter() - t0)
    return min(times), value


def import_seconds(module: str, runs: int = 3) -> float:
    code = f"import time; t = time.perf_counter(); import {module}; print(time.perf_counter() - t)"
    out = [float(subprocess.check_output([sys.executable, "-c", code])) for _ in range(runs)]
    return statistics.median(out)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--paths", type=int, default=20)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--imports", type=int, default=3, help="fresh processes per import time")
    ap.add_argument("--quick", action="store_true", help=f"smoke test: {QUICK}")
    if ap.parse_known_args()[0].quick:
        ap.set_defaults(**QUICK)
    args = ap.parse_args()
    try:
        import toppra  # noqa: F401  (imported here, so that no timed call includes it)
    except ImportError as e:
        has_toppra, why = False, e
    else:
        has_toppra, why = True, None
    logging.getLogger("toppra").setLevel(logging.WARNING)
    robot = dualasm.Robot.nextage()
    vmax = np.r_[robot.velocity_limits("right"), robot.velocity_limits("left")]
    amax = np.full(12, 2.0)
    rng = np.random.default_rng(7)
    ours, theirs, ratio = [], [], []
    for _ in range(args.paths):
        path = random_path(rng)
        t_ours, r = best_of(
            lambda p=path: _core.time_optimal_trajectory(p, vmax, amax, dt=0.01), args.repeats
        )
        ours.append(t_ours)
        if has_toppra:
            t_theirs, d = best_of(lambda p=path: toppra_duration(p, vmax, amax, 0.01), args.repeats)
            theirs.append(t_theirs)
            ratio.append(r.duration / d)
    med_ours = statistics.median(ours)
    print(f"{args.paths} paths, 12-D, 20 waypoints; best of {args.repeats} per path, medians")
    print(f"  dualasm C++ TOPP-RA   {1e3 * med_ours:8.2f} ms per call")
    if has_toppra:
        med_theirs = statistics.median(theirs)
        print(f"  toppra (same setup)   {1e3 * med_theirs:8.2f} ms per call")
        print(f"  speed-up              {med_theirs / med_ours:8.1f}x")
        print(f"  duration ours/toppra  {min(ratio):.6f} .. {max(ratio):.6f}")
    else:
        print(f"  toppra unavailable ({why}): baseline rows skipped")
    base = import_seconds("dualasm.motion", args.imports)
    line = f"  import dualasm.motion {base:.3f} s"
    if has_toppra:
        line += f"; with toppra {import_seconds('dualasm.motion, toppra', args.imports):.3f} s"
    print(line + " (fresh processes)")


if __name__ == "__main__":
    main()
