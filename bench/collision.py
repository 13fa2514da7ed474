"""Collision benchmark (issue 3): hand-only batch checks vs python-fcl, 12-D states, BVH build.

Run: python bench/collision.py [--repeats 7] [--poses 20000] [--quick]

Every figure is the median over ``--repeats`` runs, measured in this process; the python-fcl
baseline answers the same question on the same meshes and poses in the same run (skipped,
saying so, when python-fcl is not installed). ``--quick``: 2 runs of 500 poses, a smoke test of
the script whose figures mean little.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np
import trimesh
from scipy.spatial.transform import Rotation

import dualasm
from dualasm._paths import data_dir

try:
    import fcl
except ImportError as _e:  # the baseline row is skipped
    fcl, FCL_ERROR = None, _e

QUICK = {"repeats": 2, "poses": 500}
TABLE_Z = -0.15
PART_AT = np.array([0.40, -0.18, TABLE_Z])
JAW = 0.06
# Boxes of the current URDF that overlap at the initial pose (see tests/python/test_scene.py).
BOX_OVERLAPS = [
    (body, f"{side}ARM_JOINT{j}_Link")
    for side in "RL"
    for body in ("WAIST", "CHEST_JOINT0_Link")
    for j in (1, 2)
]


def pose(xyz=(0, 0, 0)) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = xyz
    return T


def part_mesh() -> trimesh.Trimesh:
    m = trimesh.creation.capsule(height=0.04, radius=0.025, count=[32, 32])
    m.apply_translation([0, 0, 0.045])
    return m


def hand_poses(n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    T = np.tile(np.eye(4), (n, 1, 1))
    T[:, :3, :3] = Rotation.random(n, random_state=seed).as_matrix()
    T[:, :3, 3] = PART_AT + rng.uniform([-0.12, -0.12, -0.03], [0.12, 0.12, 0.16], (n, 3))
    return T


class Timing:
    """Median wall and process-CPU time of repeated runs, divided by a count. On a shared,
    loaded machine the CPU time is the closer estimate of the idle wall time."""

    def __init__(self, wall: float, cpu: float):
        self.wall, self.cpu = wall, cpu

    def __truediv__(self, n: float) -> Timing:
        return Timing(self.wall / n, self.cpu / n)

    def __str__(self) -> str:
        return f"{self.wall * 1e6:6.2f} us (CPU {self.cpu * 1e6:6.2f} us)"


def median_time(fn, repeats: int) -> Timing:
    times, cpu = [], []
    for _ in range(repeats):
        t0, c0 = time.perf_counter(), time.process_time()
        fn()
        times.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
    return Timing(statistics.median(times), statistics.median(cpu))


def fcl_bvh(vertices, faces):
    m = fcl.BVHModel()
    m.beginModel(len(vertices), len(faces))
    m.addSubModel(np.asarray(vertices, float), np.asarray(faces, np.int64))
    m.endModel()
    return m


def bench_hand(repeats: int, n: int) -> None:
    hand = dualasm.Hand.robotiq_2f85()
    part = part_mesh()
    scene = dualasm.Scene(hand=hand)
    scene.set_table(TABLE_Z, size=(0.8, 1.4), center=(0.55, 0.0))
    scene.add_object("part", part, pose(PART_AT))
    T = hand_poses(n, seed=1)
    hits = scene.check_hand(JAW, T, ["table", "part"])
    ours = median_time(lambda: scene.check_hand(JAW, T, ["table", "part"]), repeats) / n
    scene.containment = False
    surface = median_time(lambda: scene.check_hand(JAW, T, ["table", "part"]), repeats) / n
    scene.containment = True
    par = median_time(lambda: scene.check_hand(JAW, T, ["table", "part"], workers=2), repeats) / n
    n_tri = sum(len(hand.model.piece_mesh(k).faces) for k in range(len(hand.piece_poses(JAW))))
    print(
        f"hand: {n_tri} triangles in {len(hand.piece_poses(JAW))} pieces; part: "
        f"{len(part.faces)} triangles; {n} random poses around the part, {hits.mean():.0%} "
        "colliding"
    )
    print(f"  hand-only batch (table + part), dualasm     : {ours} per pose")
    print(f"  ... surface only (containment off)          : {surface} per pose")
    print(f"  ... workers=2                               : {par} per pose")
    if fcl is None:
        print(f"  python-fcl unavailable ({FCL_ERROR}): baseline row skipped")
        return

    # python-fcl: the whole hand at the same jaw width as ONE BVH (its most favourable set-up:
    # two calls per pose), the part as a BVH, the table as a box; early exit as ours.
    pieces = []
    for k, Tp in enumerate(hand.piece_poses(JAW)):
        m = hand.model.piece_mesh(k)
        pieces.append(trimesh.Trimesh(m.vertices @ Tp[:3, :3].T + Tp[:3, 3], m.faces))
    merged = trimesh.util.concatenate(pieces)
    hand_obj = fcl.CollisionObject(fcl_bvh(merged.vertices, merged.faces), fcl.Transform())
    table = fcl.CollisionObject(
        fcl.Box(0.8, 1.4, 0.05), fcl.Transform(pose((0.55, 0, -0.175))[:3, 3])
    )
    part_obj = fcl.CollisionObject(fcl_bvh(part.vertices, part.faces), fcl.Transform(PART_AT))
    req = fcl.CollisionRequest()
    m = min(n, 5000)
    Rs, ts = T[:m, :3, :3].copy(), T[:m, :3, 3].copy()

    def python_fcl():
        out = np.zeros(m, bool)
        for i in range(m):
            hand_obj.setTransform(fcl.Transform(Rs[i], ts[i]))
            out[i] = fcl.collide(hand_obj, table, req, fcl.CollisionResult()) > 0 or (
                fcl.collide(hand_obj, part_obj, req, fcl.CollisionResult()) > 0
            )
        return out

    agree = np.array_equal(python_fcl(), scene.check_hand(JAW, T[:m], ["table", "part"]))
    base = median_time(python_fcl, repeats) / m
    print(f"  python-fcl, one call per query (merged hand): {base} per pose")
    print(
        f"  ratio python-fcl / dualasm                  : {base.wall / ours.wall:6.1f} x wall,"
        f" {base.cpu / ours.cpu:.1f} x CPU"
        f"   (answers equal on {m} poses: {agree})"
    )


def bench_pairs(repeats: int, n: int) -> None:
    scene = dualasm.Scene()
    T = hand_poses(n, seed=2)
    T2 = hand_poses(n, seed=3)
    t = median_time(lambda: scene.check_hand_pairs(JAW, T, JAW, T2), repeats) / n
    hits = scene.check_hand_pairs(JAW, T, JAW, T2).mean()
    print(f"  hand-vs-hand pairs, dualasm                 : {t} per pair ({hits:.0%} colliding)")


def bench_state(repeats: int, n: int) -> None:
    robot = dualasm.Robot.nextage()
    scene = dualasm.Scene(robot)
    for a, b in BOX_OVERLAPS:
        scene.allow(a, b)
    scene.set_table(TABLE_Z - 0.05, size=(0.8, 1.4), center=(0.55, 0.0))
    root = data_dir() / "meshes" / "parts" / "peg_hole"
    scene.add_object("block", root / "block.stl", pose((0.4, -0.18, -0.2)))
    scene.add_object("peg", root / "peg.stl", pose((0.4, 0.18, -0.2)))
    held = {"right": ("block", pose((0, 0, -0.02))), "left": ("peg", pose((0, 0, -0.03)))}
    rng = np.random.default_rng(4)
    lo = np.concatenate([robot.joint_limits(a)[0] for a in ("right", "left")])
    hi = np.concatenate([robot.joint_limits(a)[1] for a in ("right", "left")])
    Q = np.clip(robot.initial_pose + rng.uniform(-0.4, 0.4, (n, 12)), lo, hi)
    valid = scene.is_valid_batch(Q, held, jaw_width=0.06)
    Qv = Q[valid]
    t_all = median_time(lambda: scene.is_valid_batch(Q, held, jaw_width=0.06), repeats) / n
    t_valid = median_time(lambda: scene.is_valid_batch(Qv, held, jaw_width=0.06), repeats) / len(Qv)
    q0 = robot.initial_pose

    n_single = min(2000, n)

    def singles():
        for _ in range(n_single):
            scene.is_valid(q0, held, jaw_width=0.06)

    t_single = median_time(singles, repeats) / n_single
    print(
        f"12-D state, both hands, one held part each (block 304, peg 380 triangles), {n} states"
        f" near the initial pose, {valid.mean():.0%} valid:"
    )
    print(f"  is_valid_batch, all states                  : {t_all} per state")
    print(f"  is_valid_batch, valid states only (no exit) : {t_valid} per state")
    print(f"  is_valid, one Python call per state         : {t_single} per state")


def bench_bvh(repeats: int) -> None:
    sphere = trimesh.creation.icosphere(subdivisions=5, radius=0.05)
    faces = sphere.faces[:10_000]
    rng = np.random.default_rng(5)
    times, cpu = [], []
    for _ in range(repeats):  # new content each time: no cache hit
        v = sphere.vertices + rng.normal(0, 1e-6, sphere.vertices.shape)
        c0 = time.process_time()
        times.append(dualasm._core.CollisionMesh((v, faces)).build_seconds)
        cpu.append(time.process_time() - c0)
    print(
        f"BVH (OBBRSS) + inside grid for 10,000 triangles: {statistics.median(times) * 1e3:.2f} ms"
        f" (CPU incl. conversion {statistics.median(cpu) * 1e3:.2f} ms), built once per content"
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--poses", type=int, default=20_000)
    ap.add_argument("--quick", action="store_true", help=f"smoke test: {QUICK}")
    if ap.parse_known_args()[0].quick:
        ap.set_defaults(**QUICK)
    args = ap.parse_args()
    bench_hand(args.repeats, args.poses)
    bench_pairs(args.repeats, args.poses)
    bench_state(args.repeats, args.poses)
    bench_bvh(args.repeats)


if __name__ == "__main__":
    main()
