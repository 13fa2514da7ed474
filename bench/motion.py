"""Benchmark of the 12-D dual-arm motion planner (issue 6).

The reference problem: start = Nextage's initial pose; goal = both TCPs close together in
front of the chest, hands facing each other; a plate (a box, 25 × 24 × 4 cm) placed so that the
straight joint-space line collides. Validity: ``dualasm.Scene`` (C++ FCL: the URDF link
primitives, the 2F-85 hand pieces, the plate). 20 seeds per planner: success within the time
limit, median / p95 time to the first solution, simplification time, path length raw →
simplified; RRT with the paper's goal bias 0.3 and 500 shortcuts at the issue's range 0.2 rad
and at the default range (OMPL's choice, 20 % of the space's extent = 2.77 rad), and
RRTConnect.

Baseline, in the same run: OMPL's own Python bindings (PyPI ``ompl``), same planner settings,
with a validity callback written in Python: :class:`FclCheck`, python-fcl solids (the same
boxes, cylinders and convex hand pieces, posed by dualasm's FK) behind a numpy AABB prefilter
over the same checked pairs. Its agreement with the scene is measured first. A second, labelled
baseline row calls dualasm's C++ scene from the Python callback (OMPL-Python's own overhead).

Then the whole assembly motion of the bundled peg-and-hole task from the assembly search's
solution (as ``dualasm demo`` plans it: ``dualasm.pipeline``, resolution 0.005 rad).

    python bench/motion.py [--seeds 20] [--time-limit 5] [--states 2000] [--probes 3]
                           [--no-baseline] [--no-assembly] [--quick]

``--quick``: every table on tiny sizes (1 seed, a 0.5 s limit, 200 states per agreement set,
1 probe path), a smoke test of the script: its figures mean little.
"""

from __future__ import annotations

import argparse
import importlib
import re
import sys
import time

import numpy as np

import dualasm
from dualasm.motion import tcp_poses

SIDE_R = np.array([[0, 0, 1], [1, 0, 0], [0, 1, 0]], float).T  # z_tcp = +y, x_tcp = +z
MIRROR = np.diag([1.0, -1.0, 1.0])
SIDE_L = MIRROR @ SIDE_R @ MIRROR
PLATE = (np.array([0.25, -0.12, -0.04]), np.array([0.5, 0.12, 0.0]))
OMPL_RANGE = 0.0  # dualasm's default: OMPL's choice (20 % of the extent)


class FclCheck:
    """Full-state validity in Python, independent of dualasm's collision code: python-fcl
    solids (URDF boxes and cylinders, the hand's convex pieces at the open width) posed by
    dualasm's FK (``robot.model.link_poses``), against axis-aligned boxes (``{name: (lo,
    hi)}``). Pairs, chosen here by rule: arm links vs the other arm, the body (except JOINT0 on
    the chest and the SRDF's disabled pairs) and their own arm two or more joints away; hands vs
    everything but their own JOINT5 link; everything that moves vs the boxes. A numpy AABB
    test picks the pairs handed to ``fcl.collide``."""

    def __init__(self, robot, hand, boxes: dict, disabled=()):
        import fcl

        self.fcl = fcl
        self.robot = robot
        names = robot.link_names()
        geoms, link, T_local, half, body, joint, arm_of = [], [], [], [], [], [], []

        def joint_index(n):  # the arm joint that moves link n (RHAND_Link, *_TCP: 5)
            while n is not None:
                m = re.match(r"[LR]ARM_JOINT(\d)_Link$", n)
                if m:
                    return int(m.group(1))
                n = robot.model.link_parent(n)
            return -1

        def add(g, li, T, h, b, j, a):
            geoms.append(g), link.append(li), T_local.append(T), half.append(h)
            body.append(b), joint.append(j), arm_of.append(a)

        for li, n in enumerate(names):
            a = robot.model.link_arm(n)
            for c in robot.model.link_collision(n):
                if c["kind"] == "box":
                    size = np.array(c["box_size"])
                    g, h = fcl.Box(*size), size / 2
                elif c["kind"] == "cylinder":
                    r, length = c["radius"], c["length"]
                    g, h = fcl.Cylinder(r, length), np.array([r, r, length / 2])
                else:
                    raise ValueError(f"{n}: {c['kind']} geometry is not handled here")
                add(g, li, np.asarray(c["T_link_geom"]), h, n, joint_index(n) if a else -1, a)
        T_tcp_piece = hand.piece_poses(hand.model.max_width)
        for a in ("right", "left"):
            tcp = names.index(robot.tip_link(a))
            for k in range(len(hand.model.piece_names)):
                mesh = hand.model.piece_mesh(k)
                V, F = np.asarray(mesh.vertices, float), np.asarray(mesh.faces, np.int64)
                c = (V.min(0) + V.max(0)) / 2  # centred, so the AABB below is tight
                T = T_tcp_piece[k].copy()
                T[:3, 3] += T[:3, :3] @ c
                g = fcl.Convex(V - c, len(F), np.c_[np.full(len(F), 3), F].ravel())
                add(g, tcp, T, (V.max(0) - V.min(0)) / 2, f"{a}_hand", 6, a)
        for name, (lo, hi) in boxes.items():
            lo, hi = np.asarray(lo, float), np.asarray(hi, float)
            T = np.eye(4)
            T[:3, 3] = (lo + hi) / 2
            add(fcl.Box(*(hi - lo)), -1, T, (hi - lo) / 2, name, -1, None)
        off = {frozenset(p) for p in disabled}
        pairs = []
        for i in range(len(geoms)):
            for j in range(i + 1, len(geoms)):
                ai, aj = arm_of[i], arm_of[j]
                if body[i] == body[j] or frozenset((body[i], body[j])) in off:
                    continue
                if ai is None and aj is None:
                    continue  # body and boxes never move
                if ai == aj and abs(joint[i] - joint[j]) <= 1:
                    continue  # adjacent links of one arm (the hand counts as joint 6)
                if (ai is None and link[i] >= 0 and joint[j] == 0) or (
                    aj is None and link[j] >= 0 and joint[i] == 0
                ):
                    continue  # JOINT0 sits on the chest
                pairs.append((i, j))
        self.I, self.J = np.array(pairs).T
        self.objs = [fcl.CollisionObject(g, fcl.Transform()) for g in geoms]
        self.link = np.array(link)
        self.moving = self.link >= 0
        self.T_local = np.array(T_local)
        self.half = np.array(half)
        for k in np.flatnonzero(~self.moving):
            self.objs[k].setTransform(fcl.Transform(self.T_local[k][:3, 3]))
        self.request = fcl.CollisionRequest()
        self.calls = 0

    def __call__(self, q) -> bool:
        self.calls += 1
        fcl = self.fcl
        P = self.robot.model.link_poses(q)
        T = self.T_local.copy()
        T[self.moving] = P[self.link[self.moving]] @ self.T_local[self.moving]
        R, t = T[:, :3, :3], T[:, :3, 3]
        ext = np.einsum("nij,nj->ni", np.abs(R), self.half)
        lo, hi = t - ext, t + ext
        a, b = self.I, self.J
        near = np.all((lo[a] <= hi[b]) & (lo[b] <= hi[a]), axis=1)
        posed = set()
        for i, j in zip(a[near], b[near]):
            for k in (i, j):
                if k not in posed and self.moving[k]:
                    self.objs[k].setTransform(fcl.Transform(R[k], t[k]))
                    posed.add(k)
            if fcl.collide(self.objs[i], self.objs[j], self.request, fcl.CollisionResult()):
                return False
        return True


def make_scene(robot, *, plate: bool = True):
    """dualasm.Scene of the reference problem: the robot (with the SRDF's disabled pairs),
    optionally the plate; no table (the plate is the obstacle)."""
    import trimesh

    scene = dualasm.Scene(robot)
    if plate:
        box = trimesh.creation.box(extents=PLATE[1] - PLATE[0])
        T = np.eye(4)
        T[:3, 3] = (PLATE[0] + PLATE[1]) / 2
        scene.add_object("plate", box, T)
    return scene


def reference_goal(robot):
    Tr, Tl = np.eye(4), np.eye(4)
    Tr[:3, :3], Tr[:3, 3] = SIDE_R, [0.38, -0.06, 0.05]
    Tl[:3, :3], Tl[:3, 3] = SIDE_L, [0.38, 0.06, 0.05]
    return np.r_[robot.ik("right", Tr), robot.ik("left", Tl)]


def straight_line_collides(check, a, b, resolution=0.02) -> bool:
    n = int(np.ceil(np.max(np.abs(b - a)) / resolution))
    return not all(check(a + s * (b - a)) for s in np.linspace(0, 1, n + 1))


def stats(xs):
    xs = np.asarray(xs, float)
    if len(xs) == 0:
        return float("nan"), float("nan")
    return float(np.median(xs)), float(np.percentile(xs, 95))


def run_dualasm(robot, scene, q0, qg, planner, rng, seeds, time_limit):
    return [
        dualasm.plan_motion(
            robot,
            scene,
            q0,
            qg,
            planner=planner,
            seed=seed,
            termination=dualasm.motion.Termination(time_limit),
            range=rng,
        )
        for seed in range(seeds)
    ]


def run_ompl_python(robot, check, q0, qg, planner, rng, seeds, time_limit, resolution):
    """OMPL's Python bindings with ``check(q) -> bool`` as the validity callback; OMPL's
    discrete motion validator at the same step; 500 partial-shortcut attempts (OMPL's random
    shortcutting)."""
    from ompl import base as ob
    from ompl import geometric as og
    from ompl import util as ou

    ou.setLogLevel(ou.LOG_WARN)
    lo = np.r_[robot.joint_limits("right")[0], robot.joint_limits("left")[0]]
    hi = np.r_[robot.joint_limits("right")[1], robot.joint_limits("left")[1]]
    out = []
    for _seed in range(seeds):  # OMPL-Python's RNG is seeded once per process
        space = ob.RealVectorStateSpace(12)
        bounds = ob.RealVectorBounds(12)
        for i in range(12):
            bounds.setLow(i, float(lo[i]))
            bounds.setHigh(i, float(hi[i]))
        space.setBounds(bounds)
        si = ob.SpaceInformation(space)
        buf = np.empty(12)
        calls = [0]

        def valid(state, buf=buf, calls=calls):
            calls[0] += 1
            for i in range(12):
                buf[i] = state[i]
            return check(buf)

        si.setStateValidityChecker(valid)
        # Our resolution bounds each joint's step; OMPL's is a fraction of the 12-D extent.
        si.setStateValidityCheckingResolution(resolution * 2.0 / space.getMaximumExtent())
        si.setup()
        start, goal = space.allocState(), space.allocState()
        for i in range(12):
            start[i], goal[i] = float(q0[i]), float(qg[i])
        pdef = ob.ProblemDefinition(si)
        pdef.setStartAndGoalStates(start, goal, 1e-9)
        if planner == "rrt":
            p = og.RRT(si)
            p.setGoalBias(0.3)
        else:
            p = og.RRTConnect(si)
        if rng > 0:
            p.setRange(rng)
        p.setProblemDefinition(pdef)
        p.setup()
        t0 = time.perf_counter()
        p.solve(float(time_limit))
        t_plan = time.perf_counter() - t0
        ok = pdef.hasExactSolution()
        row = {"ok": ok, "t_plan": t_plan, "t_simplify": np.nan}
        row.update(raw=np.nan, simplified=np.nan)
        if ok:
            path = pdef.getSolutionPath()
            row["raw"] = path.length()
            t1 = time.perf_counter()
            og.PathSimplifier(si).partialShortcutPath(path, 500, 500, 0.33, 0.005)
            row["t_simplify"] = time.perf_counter() - t1
            row["simplified"] = path.length()
        row["checks"] = calls[0]
        out.append(row)
    return out


def agreement(robot, scene, check, q0, qg, paths, n=2000, seed=1):
    """(name, states, valid fraction, disagreements, µs/check scene, µs/check Python)."""
    lo = np.r_[robot.joint_limits("right")[0], robot.joint_limits("left")[0]]
    hi = np.r_[robot.joint_limits("right")[1], robot.joint_limits("left")[1]]
    rng = np.random.default_rng(seed)
    near = q0 + (qg - q0) * rng.uniform(0, 1, (n, 1)) + rng.normal(0, 0.15, (n, 12))
    dense = np.vstack([dualasm._core.densify_path(p, 0.02) for p in paths])
    sets = {
        "uniform in the joint limits": rng.uniform(lo, hi, (n, 12)),
        "near the start-goal line (σ 0.15 rad)": np.clip(near, lo, hi),
        "planned paths, densely": dense,
    }
    rows = []
    for name, Q in sets.items():
        t0 = time.perf_counter()
        a = np.array([scene.is_valid(q, {}) for q in Q])
        ta = (time.perf_counter() - t0) / len(Q)
        t0 = time.perf_counter()
        b = np.array([check(q) for q in Q])
        tb = (time.perf_counter() - t0) / len(Q)
        rows.append((name, len(Q), float(a.mean()), int(np.sum(a != b)), 1e6 * ta, 1e6 * tb))
    return rows


def assembly_motion(planner: str | None = None):
    """The bundled peg-and-hole task as ``dualasm demo`` plans it: its world (robot, hand,
    meshes, table), grasp sets (the user's grasp DB, ``$DUALASM_GRASP_DB``), the assembly
    search, then the motion for the best solutions in turn."""
    from dualasm import pipeline
    from dualasm.task import bundled_tasks, load_task
    from dualasm.world import World

    task = load_task(bundled_tasks()["peg_hole"])
    if planner:
        task.planner.name = planner
    world = World.from_task(task)
    _, search = pipeline._search(task, world, pipeline._grasp_sets(world, None, task))
    t0 = time.perf_counter()
    tried = 0
    for solution in search.solutions[:5]:  # as the pipeline does: the best 5 in turn
        tried += 1
        motion = pipeline._motion(task, world, solution)
        if motion.solved:
            break
    return task, motion, time.perf_counter() - t0, tried


def row(label, n_ok, n, med, p95, simp, raw, sim, ratio, checks):
    return (
        f"{label:<34} {n_ok:>3}/{n:<3} {1e3 * med:>8.1f}ms {1e3 * p95:>8.1f}ms "
        f"{1e3 * simp:>7.1f}ms {raw:>8.2f} → {sim:<6.2f} {ratio:>5.2f} {checks:>8.0f}"
    )


def available(module: str, what: str) -> bool:
    """Whether ``module`` imports; if not, say which rows are skipped."""
    try:
        importlib.import_module(module)
    except ImportError as e:
        print(f"{module} unavailable ({e}): skipping {what}")
        return False
    return True


QUICK = {"seeds": 1, "time_limit": 0.5, "states": 200, "probes": 1}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=20)
    ap.add_argument("--time-limit", type=float, default=5.0)
    ap.add_argument("--states", type=int, default=2000, help="states per agreement set")
    ap.add_argument("--probes", type=int, default=3, help="planned paths in the agreement")
    ap.add_argument("--no-baseline", action="store_true")
    ap.add_argument("--no-assembly", action="store_true")
    ap.add_argument("--quick", action="store_true", help=f"smoke test: {QUICK}")
    if ap.parse_known_args(argv)[0].quick:
        ap.set_defaults(**QUICK)
    args = ap.parse_args(argv)

    robot = dualasm.Robot.nextage()
    q0, qg = robot.initial_pose, reference_goal(robot)
    scene_obj = make_scene(robot)
    scene = dualasm.motion.as_validator(scene_obj, {})
    check = None
    if available("fcl", "FclCheck (the agreement table and the python-fcl baseline rows)"):
        check = FclCheck(
            robot, dualasm.Hand.robotiq_2f85(), {"plate": PLATE}, robot.disabled_collisions
        )
    has_ompl = not args.no_baseline and available("ompl", "the OMPL-Python baseline rows")
    assert scene.is_valid(q0) and scene.is_valid(qg), "start and goal must be valid"
    assert straight_line_collides(scene.is_valid, q0, qg), "the straight line must collide"
    if check is not None:
        assert straight_line_collides(check, q0, qg), "the straight line must collide (fcl)"
    Tg = tcp_poses(robot, qg)
    print(
        f"reference problem: TCPs {Tg[0, :3, 3].round(3)} / {Tg[1, :3, 3].round(3)} m, plate "
        f"{PLATE[0]}..{PLATE[1]} m; |q_goal - q_start| = {np.linalg.norm(qg - q0):.2f} rad; "
        "the straight joint-space line collides"
    )
    if check is not None:
        probe = [
            dualasm.plan_motion(robot, scene, q0, qg, planner="rrtconnect", seed=s).path
            for s in range(args.probes)
        ]
        print(
            f"\nvalidity: dualasm.Scene (C++) vs FclCheck ({len(check.I)} shape pairs, python-fcl)"
        )
        rows = agreement(robot, scene_obj, check, q0, qg, probe, n=args.states)
        for name, n, frac, bad, ta, tb in rows:
            print(
                f"  {name:<40} {n:>5} states, {100 * frac:5.1f}% valid, {n - bad}/{n} agree; "
                f"{ta:5.1f} µs/check scene, {tb:6.1f} µs/check FclCheck"
            )
    print(f"\n{args.seeds} seeds, time limit {args.time_limit} s")
    hdr = (
        f"{'planner':<34} {'solved':>7} {'median':>10} {'p95':>10} {'simplify':>9} "
        f"{'raw → simplified':>17} {'ratio':>5} {'checks':>8}"
    )
    print(hdr)
    print("-" * len(hdr))
    configs = [
        ("rrt", 0.2, "rrt, range 0.2 (issue)"),
        ("rrt", OMPL_RANGE, "rrt, default range 2.77"),
        ("rrtconnect", 0.0, "rrtconnect"),
    ]
    callbacks = [("OMPL-Py + C++ scene cb", scene.is_valid)]
    if check is not None:
        callbacks.insert(0, ("OMPL-Py + Python fcl", check))
    for planner, rng, label in configs:
        rows = run_dualasm(robot, scene, q0, qg, planner, rng, args.seeds, args.time_limit)
        ok = [r for r in rows if r.solved]
        med, p95 = stats([r.planning_time for r in ok])
        med_total, p95_total = stats([r.total_time for r in ok])
        print(
            row(
                "dualasm " + label,
                len(ok),
                len(rows),
                med,
                p95,
                stats([r.simplification_time for r in ok])[0],
                stats([r.raw_length for r in ok])[0],
                stats([r.length for r in ok])[0],
                stats([r.length / r.raw_length for r in ok])[0],
                stats([r.validity_checks for r in ok])[0],
            )
        )
        print(
            f"{'':<34} total incl. 500 shortcuts: median {1e3 * med_total:.1f} ms, "
            f"p95 {1e3 * p95_total:.1f} ms"
        )
        if not has_ompl:
            continue
        for name, cb in callbacks:
            base = run_ompl_python(
                robot, cb, q0, qg, planner, rng, args.seeds, args.time_limit, 0.02
            )
            bok = [b for b in base if b["ok"]]
            bmed, bp95 = stats([b["t_plan"] for b in bok])
            bsimp = stats([b["t_simplify"] for b in bok])[0]
            print(
                row(
                    f"  {name}",
                    len(bok),
                    len(base),
                    bmed,
                    bp95,
                    bsimp,
                    stats([b["raw"] for b in bok])[0],
                    stats([b["simplified"] for b in bok])[0],
                    stats([b["simplified"] / b["raw"] for b in bok])[0],
                    stats([b["checks"] for b in bok])[0],
                )
            )
            if ok and bok:
                print(
                    f"{'':<34} dualasm is {bmed / med:.1f}× faster to the first solution, "
                    f"{(bmed + bsimp) / med_total:.1f}× incl. shortcutting (medians)"
                )
    if args.no_assembly:
        return 0
    print()
    for planner in (None, "rrt"):
        task, plan, wall, tried = assembly_motion(planner)
        print(
            f"assembly motion (peg-hole task, search solution {tried}, {task.planner.name}, "
            f"resolution 0.005): {plan.status}, planning {1e3 * plan.planning_time:.0f} ms, "
            f"trajectory {plan.duration:.2f} s, {len(plan.segments)} segments"
        )
        for s in plan.segments:
            print(
                f"  {s.name:<12} {s.kind:<8} {str(s.status):<8} {1e3 * s.planning_time:7.1f} ms "
                f"{0.0 if s.trajectory is None else s.trajectory.duration:6.2f} s  {s.message}"
            )
    return 0


if __name__ == "__main__":
    sys.exit(main())
