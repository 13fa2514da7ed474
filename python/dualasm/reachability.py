"""Dual-arm reachability around the assembly point, to choose (and justify) where parts meet.

Two kinds of measure on grids through the assembly point, both from the C++ code paths the
planner uses:

* :func:`dual_arm_reachability` (task-independent): at each point p the right TCP is placed at
  p - (0, gap/2, 0) and the left at p + (0, gap/2, 0), each with the same set of orientations
  sampled uniformly on SO(3) (the left one mirrored about the x-z plane, so a symmetric robot
  scores both arms alike). Its scores are the fraction of orientations that both arms reach
  (IK with the search's fixed attempt budget, one batch call per arm: deterministic) and the
  fraction for which the two IK answers also form a collision-free robot state.
* :func:`assembly_solutions` (one task): the assembly-pose search (Method 3, every feasible
  (orientation, right grasp, left grasp)) with the assembly point moved to each grid point;
  its score is the number of candidate orientations with at least one solution.

What the picture shows (Nextage + 2F-85, table top at z = -0.19 m, the peg-and-hole pair): the
task-independent maps peak closer to the chest (x = 0.20-0.35 m), but there the assembly
search finds few solutions: the hands meet a few cm apart, and with the point that close the
folded arms collide with themselves, the chest and each other at the assembly pose (at
(0.30, 0, 0.10) most pairs with IK fail the full-state check on RARM_JOINT2 vs RARM_JOINT5 /
the right hand / the chest). The search's plateau is x = 0.45-0.55 m, z = 0.00-0.40 m;
the default point (0.45, 0, 0.10) is on it (30 of the 336 orientations have a solution, 4th
of 90 grid points; the best, (0.50, 0, 0.30), has 33, 0.2 m further up from the table). Off
y = 0 the search finds nothing for this small pair: the side constraint wants each part's
centre on its arm's side of y = 0, and the two parts lie within a few cm of the point.
So the default stays where it is.

Write the picture (``docs/reachability.png`` in the repository, about 25 s) with::

    python -m dualasm.reachability docs/reachability.png [--sample peg_hole] [--workers 2]

It prints the best grid points of each measure and the default's rank.
"""

from __future__ import annotations

import argparse
import dataclasses

import numpy as np

from .assembly import DEFAULT_ASSEMBLY_POINT, AssemblyTask, search_assembly
from .robot import Robot

__all__ = [
    "assembly_solutions",
    "dual_arm_reachability",
    "plot_reachability",
    "uniform_rotations",
]

#: The grids of :func:`plot_reachability` (m): x forward, z up in the plane y = 0, and y in
#: the plane z = the default point's height.
GRID_X = np.round(np.arange(0.20, 0.60 + 1e-9, 0.05), 3)
GRID_Z = np.round(np.arange(-0.05, 0.40 + 1e-9, 0.05), 3)
GRID_Y = np.round(np.arange(-0.20, 0.20 + 1e-9, 0.05), 3)


def uniform_rotations(n: int = 64, seed: int = 0) -> np.ndarray:
    """(n, 3, 3) rotations uniform on SO(3) (Shoemake's method), deterministic for ``seed``."""
    rng = np.random.default_rng(seed)
    u1, u2, u3 = rng.random((3, n))
    a, b = np.sqrt(1 - u1), np.sqrt(u1)
    x, y = a * np.sin(2 * np.pi * u2), a * np.cos(2 * np.pi * u2)
    z, w = b * np.sin(2 * np.pi * u3), b * np.cos(2 * np.pi * u3)
    return np.stack(
        [
            np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], -1),
            np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], -1),
            np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], -1),
        ],
        1,
    )


def dual_arm_reachability(
    robot: Robot,
    points,
    *,
    gap: float = 0.10,
    n_orientations: int = 64,
    seed: int = 0,
    max_attempts: int = 7,
    scene=None,
    workers: int = 1,
) -> dict[str, np.ndarray]:
    """Reachability at ``points`` (P, 3) m, world.

    Returns {"right": (P,), "left": (P,), "both": (P,)} and, with a ``scene``
    (:class:`dualasm.Scene` with the robot, e.g. with a table), "both_free" (P,): fractions in
    [0, 1] of :func:`uniform_rotations` (``n_orientations``, ``seed``) that the arm reaches
    with its TCP ``gap``/2 m to its own side of the point (left: the rotation mirrored about
    the x-z plane); "both": the two arms at the same orientation index; "both_free": and the
    12-D state of the two IK answers is collision-free in ``scene`` (arms, hands open, body,
    table). IK: ``max_attempts`` starts per target from the home pose and the seed table
    (the assembly search's budget), no time limit, so the answer is deterministic.
    """
    pts = np.asarray(points, dtype=float).reshape(-1, 3)
    R = uniform_rotations(n_orientations, seed)
    M = np.diag([1.0, -1.0, 1.0])
    rots = {"right": R, "left": M @ R @ M}
    ok, Q = {}, {}
    for arm, sign in (("right", -1.0), ("left", 1.0)):
        T = np.tile(np.eye(4), (len(pts), len(R), 1, 1))
        T[:, :, :3, :3] = rots[arm][None]
        T[:, :, :3, 3] = (pts + np.array([0.0, sign * gap / 2, 0.0]))[:, None, :]
        q, good, _, _ = robot.ik_solver(arm).solve_batch(
            T.reshape(-1, 4, 4),
            q_seed=robot.arm_q(arm, robot.initial_pose),
            max_attempts=max_attempts,
            seed=seed,
            workers=workers,
        )
        ok[arm] = np.asarray(good, dtype=bool).reshape(len(pts), len(R))
        Q[arm] = np.asarray(q).reshape(len(pts), len(R), 6)
    both = ok["right"] & ok["left"]
    out = {
        "right": ok["right"].mean(axis=1),
        "left": ok["left"].mean(axis=1),
        "both": both.mean(axis=1),
    }
    if scene is not None:
        free = np.zeros_like(both)
        idx = np.nonzero(both)
        if len(idx[0]):
            Q12 = np.concatenate([Q["right"][idx], Q["left"][idx]], axis=1)
            free[idx] = scene.is_valid_batch(Q12, {}, workers=workers)
        out["both_free"] = free.mean(axis=1)
    return out


def assembly_solutions(task: AssemblyTask, points, *, workers: int = 1) -> dict[str, np.ndarray]:
    """Method 3 with the assembly point moved to each of ``points`` (P, 3) m.

    Returns {"orientations": (P,) candidate orientations with at least one solution,
    "solutions": (P,) feasible (orientation, right grasp, left grasp) triples}. ``task`` is
    left as it was.
    """
    pts = np.asarray(points, dtype=float).reshape(-1, 3)
    saved = task.candidates
    n_or, n_sol = np.zeros(len(pts), int), np.zeros(len(pts), int)
    try:
        for i, p in enumerate(pts):
            task.candidates = dataclasses.replace(saved, point=tuple(float(v) for v in p))
            r = search_assembly(task, "exhaustive", workers=workers)
            n_or[i] = sum(1 for _, _, n in r.pairs_per_candidate if n > 0)
            n_sol[i] = len(r.solutions)
    finally:
        task.candidates = saved
    return {"orientations": n_or, "solutions": n_sol}


def _planes(p0):
    XZ = np.array([(x, p0[1], z) for z in GRID_Z for x in GRID_X])
    XY = np.array([(x, y, p0[2]) for y in GRID_Y for x in GRID_X])
    return XZ, XY


def plot_reachability(
    path,
    task: AssemblyTask | None = None,
    *,
    point=DEFAULT_ASSEMBLY_POINT,
    workers: int = 2,
) -> dict:
    """Write a PNG of the measures around ``point`` (marked). Top, task-independent, in the
    x-z plane through ``point``: IK of both arms over uniform orientations, and the same with
    the robot collision-free (hands open, the task's table). Bottom, the assembly search for
    ``task`` (default the bundled peg-and-hole pair): orientations with a Method-3 solution in
    the x-z plane and in the x-y plane at ``point``'s height. Returns the grids: {"x", "z",
    "y", "ik_xz", "free_xz", "sol_xz", "sol_xy", "triples_xz", "triples_xy",
    "n_orientations"}."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from .scene import Scene

    task = task or AssemblyTask.from_sample("peg_hole")
    p0 = np.asarray(point, dtype=float)
    XZ, XY = _planes(p0)
    shape_xz, shape_xy = (len(GRID_Z), len(GRID_X)), (len(GRID_Y), len(GRID_X))
    scene = Scene(task.robot, task.hand)
    if task.table is not None:
        task.table.add_to(scene)
    reach = dual_arm_reachability(task.robot, XZ, scene=scene, workers=workers)
    sol = assembly_solutions(task, np.vstack([XZ, XY]), workers=workers)
    n = len(XZ)
    out = {
        "x": GRID_X,
        "z": GRID_Z,
        "y": GRID_Y,
        "ik_xz": reach["both"].reshape(shape_xz),
        "free_xz": reach["both_free"].reshape(shape_xz),
        "sol_xz": sol["orientations"][:n].reshape(shape_xz),
        "sol_xy": sol["orientations"][n:].reshape(shape_xy),
        "triples_xz": sol["solutions"][:n].reshape(shape_xz),
        "triples_xy": sol["solutions"][n:].reshape(shape_xy),
        "n_orientations": len(task.rotations()),
    }
    fig, ax = plt.subplots(2, 2, figsize=(12, 10), constrained_layout=True)
    h = 0.025
    vmax_sol = max(1, int(max(out["sol_xz"].max(), out["sol_xy"].max())))
    panels = (
        (ax[0, 0], out["ik_xz"], GRID_Z, "z", 1.0, "%.2f"),
        (ax[0, 1], out["free_xz"], GRID_Z, "z", 1.0, "%.2f"),
        (ax[1, 0], out["sol_xz"], GRID_Z, "z", vmax_sol, "%d"),
        (ax[1, 1], out["sol_xy"], GRID_Y, "y", vmax_sol, "%d"),
    )
    for k, (a, grid, v, name, vmax, fmt) in enumerate(panels):
        im = a.imshow(
            grid, origin="lower", vmin=0, vmax=vmax, cmap="viridis",
            extent=(GRID_X[0] - h, GRID_X[-1] + h, v[0] - h, v[-1] + h), aspect="equal",
        )  # fmt: skip
        for i, vv in enumerate(v):
            for j, x in enumerate(GRID_X):
                val = grid[i, j]
                a.text(x, vv, fmt % val, ha="center", va="center", fontsize=6.5,
                       color="black" if val > 0.6 * vmax else "white")  # fmt: skip
        a.plot(p0[0], p0[2] if name == "z" else p0[1], "r*", ms=16, mfc="none", mew=1.5)
        a.set_xlabel("x (m, forward)")
        a.set_ylabel(f"{name} (m, {'left' if name == 'y' else 'up'})")
        if k in (1, 3):
            label = (
                "fraction of 64 uniform TCP orientations"
                if k == 1
                else f"orientations (of {out['n_orientations']}) with a solution"
            )
            fig.colorbar(im, ax=ax[k // 2, :], shrink=0.9, label=label)
    plane_xz, plane_xy = f"y = {p0[1]:.2f} m", f"z = {p0[2]:.2f} m"
    ax[0, 0].set_title(f"IK, both arms, TCPs 5 cm either side ({plane_xz})", fontsize=10)
    ax[0, 1].set_title(f"... and the robot collision-free ({plane_xz})", fontsize=10)
    ax[1, 0].set_title(f"assembly search, Method 3, peg and hole ({plane_xz})", fontsize=10)
    ax[1, 1].set_title(f"assembly search, side constraint at y = 0 ({plane_xy})", fontsize=10)
    top = task.table.height if task.table is not None else float("nan")
    fig.suptitle(
        f"{task.robot.name}: dual-arm reachability around the assembly point "
        f"{tuple(round(float(c), 3) for c in p0)} (red star); table top z = {top:.2f} m"
    )
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return out


def _rank(grid: np.ndarray, i: int, j: int) -> int:
    """1 + how many cells of ``grid`` score strictly higher than cell (i, j)."""
    return 1 + int((grid > grid[i, j]).sum())


def main(argv=None) -> None:  # pragma: no cover - a command, exercised by hand
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("out", nargs="?", default="reachability.png")
    ap.add_argument("--sample", default="peg_hole")
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args(argv)
    task = AssemblyTask.from_sample(args.sample)
    p0 = np.asarray(task.candidates.point, dtype=float)
    g = plot_reachability(args.out, task, point=p0, workers=args.workers)
    print(f"wrote {args.out}")
    i0, j0 = int(np.argmin(abs(GRID_Z - p0[2]))), int(np.argmin(abs(GRID_X - p0[0])))
    for key, what in (
        ("ik_xz", "IK both arms"),
        ("free_xz", "IK both arms, collision-free"),
        ("sol_xz", "orientations with a solution"),
    ):
        grid = g[key]
        order = np.argsort(-grid, axis=None, kind="stable")[:5]
        best = ", ".join(
            f"({g['x'][j]:.2f}, {g['z'][i]:.2f}): {grid[i, j]:.3g}"
            for i, j in zip(*np.unravel_index(order, grid.shape))
        )
        print(
            f"{what} (plane y = {p0[1]:.2f}), best (x, z): {best}; the default point "
            f"({p0[0]:.2f}, {p0[2]:.2f}): {grid[i0, j0]:.3g}, rank {_rank(grid, i0, j0)} of "
            f"{grid.size}"
        )
    t = g["triples_xz"]
    print(f"triples at the default point: {t[i0, j0]} (grid max {t.max()})")


if __name__ == "__main__":  # pragma: no cover
    main()
