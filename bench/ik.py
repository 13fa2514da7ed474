"""IK benchmark: dualasm's IkSolver vs KDL's NR_JL and LMA (single attempt), same C++ model.

1,000 random reachable targets per arm: joint vectors drawn uniformly inside the limits,
target = their FK, seeds from the Nextage initial pose. Success = FK of the answer within
1e-5 m / 1e-4 rad of the target and inside the limits (checked here, independently of the
solver's own verdict). Prints median of `--repeats` runs; ratios are against KDL LMA in the
same run. Then unreachable targets (beyond the reach, inside the body): time to give up.

Usage: python bench/ik.py [--targets 1000] [--repeats 3] [--unreachable 200] [--max-attempts 64]
                          [--quick]
(``--quick``: 100 targets, 2 runs, 20 unreachable targets: a smoke test of the script.)
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import dualasm
from dualasm import _core

POS_TOL, ROT_TOL = 1e-5, 1e-4
QUICK = {"targets": 100, "repeats": 2, "unreachable": 20}


def rotation_angle(R: np.ndarray) -> float:
    return float(np.arccos(np.clip((np.trace(R) - 1.0) / 2.0, -1.0, 1.0)))


def verified(robot, arm, Q, ok, T) -> np.ndarray:
    lo, hi = robot.joint_limits(arm)
    good = np.zeros(len(T), dtype=bool)
    for i in np.flatnonzero(ok):
        F = robot.fk(arm, Q[i])
        inside = np.all(Q[i] >= lo - 1e-12) and np.all(Q[i] <= hi + 1e-12)
        good[i] = (
            inside
            and np.linalg.norm(F[:3, 3] - T[i][:3, 3]) <= POS_TOL
            and rotation_angle(F[:3, :3].T @ T[i][:3, :3]) <= ROT_TOL
        )
    return good


def targets(robot, arm, n, seed):
    lo, hi = robot.joint_limits(arm)
    Q = np.random.default_rng(seed).uniform(lo, hi, size=(n, 6))
    return np.array([robot.fk(arm, q) for q in Q])


def unreachable_targets(robot, arm, n, seed):
    """Poses beyond the arm's reach (1.0-1.5 m from the shoulder) with random orientation."""
    rng = np.random.default_rng(seed)
    shoulder = robot.ik_solver(arm).shoulder
    T = np.tile(np.eye(4), (n, 1, 1))
    d = rng.normal(size=(n, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    T[:, :3, 3] = shoulder + d * rng.uniform(1.0, 1.5, size=(n, 1))
    return T


def hard_unreachable(robot, arm, n, seed):
    """Positions inside the reach sphere but in the body/behind the back: IK must time out."""
    rng = np.random.default_rng(seed)
    T = np.tile(np.eye(4), (n, 1, 1))
    T[:, :3, 3] = np.column_stack(
        [rng.uniform(-0.45, -0.35, n), rng.uniform(-0.1, 0.1, n), rng.uniform(-0.3, -0.2, n)]
    )
    return T


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--targets", type=int, default=1000)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument(
        "--max-attempts", type=int, default=64, help="IK budget per target: starts tried"
    )
    ap.add_argument("--unreachable", type=int, default=200, help="unreachable targets per kind")
    ap.add_argument("--quick", action="store_true", help=f"smoke test: {QUICK}")
    if ap.parse_known_args()[0].quick:
        ap.set_defaults(**QUICK)
    args = ap.parse_args()
    robot = dualasm.Robot.nextage()
    print(f"IK benchmark: {args.targets} targets per arm, median of {args.repeats} runs")
    print(f"{'arm':6s} {'solver':22s} {'success':>9s} {'median':>10s} {'p95':>10s} {'vs LMA':>8s}")
    for arm in ("right", "left"):
        T = targets(robot, arm, args.targets, seed=1 if arm == "right" else 2)
        q0 = robot.arm_q(arm, robot.initial_pose)
        solver = robot.ik_solver(arm)
        rows = {}
        for _ in range(args.repeats):
            Q, ok, t, _ = solver.solve_batch(T, q_seed=q0, max_attempts=args.max_attempts, seed=0)
            rows.setdefault("dualasm IkSolver", []).append((verified(robot, arm, Q, ok, T), t))
            for method in ("nr_jl", "lma"):
                Q, ok, t = _core.kdl_ik_batch(robot.model, arm, T, q0, method=method)
                name = f"KDL {method.upper()} x1"
                rows.setdefault(name, []).append((verified(robot, arm, Q, ok, T), t))
        lma_median = np.median([np.median(t) for _, t in rows["KDL LMA x1"]])
        for name, runs in rows.items():
            success = np.median([g.mean() for g, _ in runs])
            med = np.median([np.median(t) for _, t in runs])
            p95 = np.median([np.percentile(t, 95) for _, t in runs])
            print(
                f"{arm:6s} {name:22s} {100 * success:8.2f}% {med * 1e3:8.4f}ms "
                f"{p95 * 1e3:8.4f}ms {lma_median / med:7.2f}x"
            )
        for label, U in (
            ("beyond reach", unreachable_targets(robot, arm, args.unreachable, 3)),
            ("inside the body", hard_unreachable(robot, arm, args.unreachable, 4)),
        ):
            t0 = time.perf_counter()
            _, ok, t, _ = solver.solve_batch(U, q_seed=q0, max_attempts=args.max_attempts, seed=0)
            wall = time.perf_counter() - t0
            print(
                f"{arm:6s} unreachable ({label}): {ok.sum()} of {len(U)} 'solved', "
                f"max {t.max() * 1e3:.2f} ms, median {np.median(t) * 1e3:.3f} ms per target "
                f"(budget {args.max_attempts} attempts; {wall:.2f} s wall)"
            )


if __name__ == "__main__":
    main()
