"""Grasp planner CPU time against a baseline revision, in one run (issue 13, speed).

    python bench/grasps_speed.py [--quick] [--ref main] [--repeats 3] [--objects mug,...]

The baseline is ``python/dualasm/grasps`` at git revision ``--ref``, extracted to a temporary
directory and imported as the package ``dualasm.grasps_ref`` (the rest of dualasm, the C++
core included, is shared: the comparison is of the grasp planner's Python alone). Per
object the two planners run alternately ``--repeats`` times on one core; the script prints
the median CPU time of each, their ratio, and whether the two grasp sets are equal (poses
and widths to 1e-9). Objects: the slowest ones of ``bench/grasps_suite.py`` (its
pybullet_data meshes need the ``pybullet`` package). ``--quick``: two small generated
objects, one repeat, against ``HEAD`` (a smoke test whose figures mean little).
"""

from __future__ import annotations

import os

for _v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_v, "1")

import argparse  # noqa: E402
import importlib.util  # noqa: E402
import io  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import tarfile  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
DEFAULT = "mug,soccerball,lego,teddy2_VHACD_CHs,duck,cyl d40 h40 n256,capsule d30 h40"


def load_ref(rev: str, tmp: str):
    """The grasps package at ``rev`` as module ``dualasm.grasps_ref``."""
    tar = subprocess.run(
        ["git", "-C", ROOT, "archive", rev, "python/dualasm/grasps"],
        check=True, capture_output=True,
    ).stdout  # fmt: skip
    tarfile.open(fileobj=io.BytesIO(tar)).extractall(tmp)
    pkg = os.path.join(tmp, "python", "dualasm", "grasps")
    spec = importlib.util.spec_from_file_location(
        "dualasm.grasps_ref", os.path.join(pkg, "__init__.py"), submodule_search_locations=[pkg]
    )
    mod = importlib.util.module_from_spec(spec)
    sys.modules["dualasm.grasps_ref"] = mod
    spec.loader.exec_module(mod)
    return mod


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="two small objects, one repeat")
    ap.add_argument("--ref", default="main", help="baseline git revision (default main)")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--objects", default=DEFAULT, help="comma-separated grasps_suite names")
    args = ap.parse_args(argv)
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {sorted(os.sched_getaffinity(0))[0]})
    sys.path.insert(0, HERE)
    import grasps_suite as S

    import dualasm.grasps as cur

    if args.quick:
        args.ref, args.repeats, names = "HEAD", 1, ["box 20", "cyl d20 h40 n64"]
        objs = [o for o in S.generated(True) if o.name in names]
    else:
        names = args.objects.split(",")
        objs = [o for o in S.generated(False) + S.pybullet_objects()[0] if o.name in names]
    print(f"{len(objs)} objects; baseline: python/dualasm/grasps at {args.ref}")
    with tempfile.TemporaryDirectory() as tmp:
        ref = load_ref(args.ref, tmp)
        hand = cur.Hand.robotiq_2f85()
        for mod in (cur, ref):
            mod.plan_grasps(objs[0].mesh, hand=hand)  # warm-up
        print(f"{'object':<24} {'tri':>6} {'grasps':>6} {args.ref + ' ms':>9} {'now ms':>7} "
              f"{'ratio':>6}  same")  # fmt: skip
        tot = {"ref": 0.0, "cur": 0.0}
        for o in objs:
            raw = (np.asarray(o.mesh.vertices), np.asarray(o.mesh.faces))
            t = {"ref": [], "cur": []}
            out = {}
            for _ in range(args.repeats):
                for key, mod in (("ref", ref), ("cur", cur)):
                    c0 = time.process_time()
                    out[key] = mod.plan_grasps(raw, hand=hand, workers=1, name=o.name)
                    t[key].append(time.process_time() - c0)
            a, b = out["ref"], out["cur"]
            same = len(a.widths) == len(b.widths) and (
                len(a.widths) == 0
                or (np.abs(np.asarray(a.poses) - np.asarray(b.poses)).max() <= 1e-9
                    and np.abs(np.asarray(a.widths) - np.asarray(b.widths)).max() <= 1e-9)
            )  # fmt: skip
            mr, mc = float(np.median(t["ref"])), float(np.median(t["cur"]))
            tot["ref"] += mr
            tot["cur"] += mc
            print(f"{o.name:<24} {len(raw[1]):>6} {len(b.widths):>6} {mr * 1e3:>9.0f} "
                  f"{mc * 1e3:>7.0f} {mc / mr:>6.2f}  {'yes' if same else 'NO'}")  # fmt: skip
        print(f"{'total':<38} {tot['ref'] * 1e3:>9.0f} {tot['cur'] * 1e3:>7.0f} "
              f"{tot['cur'] / max(tot['ref'], 1e-12):>6.2f}")  # fmt: skip
        print(f"(CPU seconds, median of {args.repeats}, one core, default settings, 2F-85)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
