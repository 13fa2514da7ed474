"""Grasp planning benchmark: grasps found, planning time and DB load time per part.

    python bench/grasps.py [--repeats 5] [--loads 20] [--json out.json] [--quick]

Parts: the bundled sample parts, the peg-hole block subdivided to ~5k and ~20k triangles
(flat faces of many triangles) and a ~20k-triangle capsule (curved: many small facets).
Planning runs with the default GraspPlannerSettings, collision filtering included, pinned
to one CPU core (workers=1, single-threaded BLAS), from the mesh arrays (vertices, faces):
the time (median of --repeats) includes mesh checks, hashing and welding, not STL parsing.
Load time is the median of --loads reads of the stored set from an SQLite DB in a
temporary folder (GraspDB.load); "cached" is the median of get_or_plan on a stored set,
from the mesh arrays. Targets (issue 4): <= 1 s for parts of <= 5k triangles, <= 10 ms
to load a stored set. ``--quick``: 1 planning run and 2 loads per part, a smoke test of the
script whose figures mean little.
"""

from __future__ import annotations

import os

for _v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_v, "1")

import argparse  # noqa: E402
import json  # noqa: E402
import statistics  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

QUICK = {"repeats": 1, "loads": 2}


def _parts():
    import trimesh

    from dualasm._paths import data_dir
    from dualasm.grasps import load_part

    root = data_dir() / "meshes" / "parts"
    out = []
    for sub in ("peg_hole/block", "peg_hole/peg", "bracket_block/block", "bracket_block/bracket"):
        out.append(load_part(root / f"{sub}.stl", name=sub))
    block = trimesh.load(root / "peg_hole" / "block.stl")
    fine = block.subdivide().subdivide()
    out.append(load_part(fine, name=f"peg_hole/block x16 ({len(fine.faces)} tri)"))
    finer = fine.subdivide()
    out.append(load_part(finer, name=f"peg_hole/block x64 ({len(finer.faces)} tri)"))
    caps = trimesh.creation.capsule(height=0.04, radius=0.02, count=[100, 100])
    out.append(load_part(caps, name=f"capsule r20 h40 ({len(caps.faces)} tri)"))
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5, help="planning runs per part (median)")
    ap.add_argument("--loads", type=int, default=20, help="DB loads per part (median)")
    ap.add_argument("--json", help="also write the figures to this JSON file")
    ap.add_argument("--quick", action="store_true", help=f"smoke test: {QUICK}")
    if ap.parse_known_args(argv)[0].quick:
        ap.set_defaults(**QUICK)
    args = ap.parse_args(argv)

    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {sorted(os.sched_getaffinity(0))[0]})
    from dualasm.grasps import GraspDB, Hand, plan_grasps

    hand = Hand.robotiq_2f85()
    rows = []
    with tempfile.TemporaryDirectory() as tmp, GraspDB(Path(tmp) / "bench.sqlite") as db:
        for part in _parts():
            raw = (part.vertices, part.faces)  # so checks, hashing and welding are timed too
            plan_grasps(raw, hand=hand)  # warm-up (imports, caches)
            times, stage = [], {}
            for _ in range(args.repeats):
                t0 = time.perf_counter()
                gs = plan_grasps(raw, hand=hand, workers=1, name=part.name)
                times.append(time.perf_counter() - t0)
                for k, v in gs.timings.items():
                    stage.setdefault(k, []).append(v)
            set_id = db.put(gs, part=part, hand=hand)
            loads = []
            for _ in range(args.loads):
                t0 = time.perf_counter()
                db.load(set_id)
                loads.append(time.perf_counter() - t0)
            cached = []
            for _ in range(min(5, args.loads)):
                t0 = time.perf_counter()
                hit = db.get_or_plan(raw, hand=hand)
                cached.append(time.perf_counter() - t0)
            assert hit.cached
            row = {
                "part": part.name,
                "triangles": int(len(part.faces)),
                "grasps": len(gs),
                "status": gs.status.value,
                "plan_s": statistics.median(times),
                "stages_ms": {k: 1000 * statistics.median(v) for k, v in stage.items()},
                "load_ms": 1000 * statistics.median(loads),
                "cached_ms": 1000 * statistics.median(cached),
                "funnel": gs.stats,
            }
            rows.append(row)
            target = ""
            if row["triangles"] <= 5000:
                target = "ok" if row["plan_s"] <= 1.0 else "OVER 1 s"
            print(
                f"{row['part']:34s} {row['triangles']:>6} tri {row['grasps']:>5} grasps  "
                f"plan {row['plan_s'] * 1000:7.1f} ms {target:8s} load {row['load_ms']:5.2f} ms"
                f"  cached {row['cached_ms']:6.2f} ms",
                flush=True,
            )
            print(
                "    stages ms: " + ", ".join(f"{k} {v:.1f}" for k, v in row["stages_ms"].items()),
                flush=True,
            )
    print(f"(python {sys.version.split()[0]}, {args.repeats} repeats, one core)")
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
