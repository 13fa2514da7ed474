"""Benchmark of pictures drawn with a URDF's visual meshes against today's primitives.

The bundled peg-and-hole plan (planned first, as ``dualasm demo`` does) is drawn with three
robots of the same kinematics: the bundled Nextage (its visuals are the collision boxes and
cylinders: today's pictures), and the public Nextage description at
``../shared/reference/nextage`` (16 COLLADA visual meshes, 17.5k triangles, read through
assimp with ``package_dirs``; flange tips with the bundled TCP offset as ``tcp``, as
``tests/python/test_robot_published.py`` loads it) drawn with ``geometry="collision"`` and
with its visuals. Per robot: the median 800×600 frame over ``--frames`` trajectory samples,
``save_plan_pictures`` (the four PNGs, matplotlib warm, one process) once with the mesh cache
empty (a fresh process reads every visual mesh once) and its median over ``--repeats``; the
robots take turns in every repeat, so a changing load weighs on all alike. The picture-set
ratio to the bundled robot is the figure of issue 15 (≤ 2×). The published rows are skipped,
saying so, where the reference is absent.

    python bench/visuals.py [--repeats 5] [--frames 20] [--quick]

``--quick``: 1 repeat and 2 frames, a smoke test of the script whose figures mean little.
"""

from __future__ import annotations

import argparse
import os
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np

import dualasm
from dualasm import render
from dualasm import robot as robot_module
from dualasm.task import bundled_tasks

QUICK = {"frames": 2, "repeats": 1}
REFERENCE = Path(__file__).resolve().parents[2] / "shared" / "reference" / "nextage"
FLANGES = ("RARM_JOINT5_Link", "LARM_JOINT5_Link")


def published_robot(bundled: dualasm.Robot) -> dualasm.Robot | None:
    """The public Nextage description with the bundled TCP below its flanges, or None."""
    urdf = REFERENCE / "urdf" / "NextageOpen.urdf"
    if not urdf.is_file():
        return None
    bare = dualasm.Robot.from_urdf(urdf, package_dirs=[REFERENCE], tip_links=FLANGES)
    q = bundled.initial_pose
    tcp = {
        arm: np.linalg.inv(bare.link_pose(FLANGES[k], q))
        @ bundled.link_pose(bundled.tcp_link(arm), q)
        for k, arm in enumerate(("right", "left"))
    }
    return dualasm.Robot.from_urdf(
        urdf, package_dirs=[REFERENCE], tip_links=FLANGES, tcp=tcp, initial_pose=q
    )


def cold_picture_time(plan, robot, geometry: str, out: Path) -> float:
    """One picture set with the visual-mesh cache empty (as in a fresh process), s."""
    robot_module._visual_file_mesh.cache_clear()
    t0 = time.perf_counter()
    render.save_plan_pictures(plan, out, robot=robot, parallel=False, geometry=geometry)
    return time.perf_counter() - t0


def warm_picture_times(plan, rows, out: Path, repeats: int) -> list[float]:
    """Median picture-set time (s) per row; the rows take turns in every repeat, so a load
    that changes over the run weighs on all of them alike."""
    times = [[] for _ in rows]
    for k in range(repeats):
        for i, (_, robot, geometry) in enumerate(rows):
            t0 = time.perf_counter()
            render.save_plan_pictures(
                plan, out / f"{i}-{k}", robot=robot, parallel=False, geometry=geometry
            )
            times[i].append(time.perf_counter() - t0)
    return [statistics.median(t) for t in times]


def frame_times(plan, rows, frames: int) -> list[tuple[int, float]]:
    """(triangles drawn, median 800×600 frame in s) per row over ``frames`` trajectory
    samples, the rows taking turns on each sample."""
    renderers = [render.PlanRenderer(plan, robot, geometry=g) for _, robot, g in rows]
    for r in renderers:
        r.image(0, size=(800, 600))
    times = [[] for _ in rows]
    for i in np.linspace(0, len(plan.trajectory.times) - 1, frames).astype(int):
        for k, r in enumerate(renderers):
            t0 = time.perf_counter()
            r.image(int(i), size=(800, 600))
            times[k].append(time.perf_counter() - t0)
    return [
        (sum(len(it.mesh.faces) for it in r.model.items), statistics.median(t))
        for r, t in zip(renderers, times)
    ]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--frames", type=int, default=20)
    ap.add_argument("--quick", action="store_true", help=f"smoke test: {QUICK}")
    if ap.parse_known_args()[0].quick:
        ap.set_defaults(**QUICK)
    args = ap.parse_args()
    os.environ["DUALASM_RENDER_BACKEND"] = "raster"
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        plan = dualasm.plan(bundled_tasks()["peg_hole"], grasp_db=tmp / "grasps.sqlite")
        bundled = plan.make_robot()
        published = published_robot(bundled)
        rows = [("bundled (primitives, today)", bundled, "visual")]
        if published is None:
            print(f"published Nextage skipped: {REFERENCE}/urdf/NextageOpen.urdf is absent")
        else:
            rows += [
                ("published, collision meshes", published, "collision"),
                ("published, visual meshes", published, "visual"),
            ]
        render.save_plan_pictures(plan, tmp / "warm-up", robot=bundled, parallel=False)
        cold = [
            cold_picture_time(plan, r, g, tmp / f"cold-{k}") for k, (_, r, g) in enumerate(rows)
        ]
        warm = warm_picture_times(plan, rows, tmp, args.repeats)
        frames = frame_times(plan, rows, args.frames)
        print(
            f"{'robot':<30} {'triangles':>9} {'frame':>9} {'/ bundled':>9} "
            f"{'pictures, cold':>15} {'pictures, median':>17} {'/ bundled':>9}"
        )
        for k, (label, _, _) in enumerate(rows):
            triangles, frame = frames[k]
            print(
                f"{label:<30} {triangles:>9} {frame * 1e3:6.1f} ms {frame / frames[0][1]:8.2f}x "
                f"{cold[k]:13.3f} s {warm[k]:15.3f} s {warm[k] / warm[0]:8.2f}x"
            )


if __name__ == "__main__":
    main()
