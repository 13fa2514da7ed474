"""Benchmark of the plan pictures: the C++ rasterizer against pyrender, and the picture set.

The scene is the bundled peg-and-hole plan (planned first, as ``dualasm demo`` does): robot
primitives, both hands, both parts, table and floor. Per backend: set-up plus first frame,
then the median 800×600 frame over ``--frames`` trajectory samples (pyrender over EGL is the
baseline, in the same run; skipped where EGL does not start). Then ``save_plan_pictures``
(all four PNGs) with a new plot worker (which imports matplotlib itself: the CLI starts it
before planning so that this is hidden) and all in one process with matplotlib already
imported, medians of ``--repeats``. The whole warm ``dualasm demo`` is in ``bench/e2e.py``.

    python bench/pictures.py [--frames 20] [--repeats 3] [--quick]

``--quick``: 2 frames per backend and 1 run of the picture set, a smoke test of the script
whose figures mean little.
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
from dualasm.task import bundled_tasks

QUICK = {"frames": 2, "repeats": 1}


def frame_times(plan, robot, backend: str, frames: int) -> tuple[float, float]:
    """(set-up + first frame, median frame) seconds."""
    t0 = time.perf_counter()
    r = render.PlanRenderer(plan, robot, backend=backend)
    r.image(0, size=(800, 600))
    first = time.perf_counter() - t0
    samples = np.linspace(0, len(plan.trajectory.times) - 1, frames).astype(int)
    times = []
    for i in samples:
        t0 = time.perf_counter()
        r.image(int(i), size=(800, 600))
        times.append(time.perf_counter() - t0)
    return first, statistics.median(times)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=20)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--quick", action="store_true", help=f"smoke test: {QUICK}")
    if ap.parse_known_args()[0].quick:
        ap.set_defaults(**QUICK)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        plan = dualasm.plan(bundled_tasks()["peg_hole"], grasp_db=Path(tmp) / "grasps.sqlite")
        robot = plan.make_robot()
        print(f"{'backend':<10} {'set-up + first frame':>22} {'median 800x600 frame':>22}")
        rows = {}
        for backend in ("raster", "pyrender"):
            try:
                rows[backend] = frame_times(plan, robot, backend, args.frames)
            except RuntimeError as e:
                print(f"{backend:<10} unavailable: {e}")
                continue
            first, frame = rows[backend]
            print(f"{backend:<10} {first * 1e3:19.1f} ms {frame * 1e3:19.1f} ms")
        if len(rows) == 2:
            ratio = rows["pyrender"][1] / rows["raster"][1]
            print(f"raster frames are {ratio:.1f}x faster than pyrender's")
        os.environ["DUALASM_RENDER_BACKEND"] = "raster"
        # The forked worker first, while this process has not imported matplotlib (as in a
        # fresh script calling plan.save); then all in one process with matplotlib warm.
        for parallel in (True, False):
            if not parallel:
                render.save_plan_pictures(plan, Path(tmp) / "warm-up", robot=robot, parallel=False)
            times = []
            for k in range(args.repeats):
                out = Path(tmp) / f"pictures-{parallel}-{k}"
                t0 = time.perf_counter()
                render.save_plan_pictures(plan, out, robot=robot, parallel=parallel)
                times.append(time.perf_counter() - t0)
            how = "joints.png in a new worker" if parallel else "one process, matplotlib warm"
            print(f"four pictures, {how:<30} median {statistics.median(times):.3f} s")


if __name__ == "__main__":
    main()
