"""Warm `dualasm demo --task NAME` for every bundled task (issue 13: median <= 3 s). Each run
is a fresh process (`--no-pictures --quiet`), after one run that fills the grasp database
and the mesh-facts cache; medians of --repeats runs. Baseline in the same run: a fresh
process that only imports dualasm (the part of every demo no planning can save).
Usage: python bench/demos.py [--repeats 3] [--tasks a,b] [--quick]
(``--quick``: one warm run of one task, a smoke test of the script.)
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time

from dualasm.task import bundled_tasks

TARGET = 3.0  # s


def timed(cmd: list[str], env: dict) -> float:
    t0 = time.perf_counter()
    r = subprocess.run(cmd, env=env, capture_output=True, text=True)
    dt = time.perf_counter() - t0
    if r.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)} failed ({r.returncode}):\n{r.stderr[-2000:]}")
    return dt


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--tasks", default="", help="comma-separated names (default: all)")
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args()
    names = [t for t in args.tasks.split(",") if t] or sorted(bundled_tasks())
    repeats = args.repeats
    if args.quick:
        names, repeats = names[:1], 1
    env = dict(os.environ)
    env.pop("PYTHONDONTWRITEBYTECODE", None)  # a user's install keeps its compiled modules
    with tempfile.TemporaryDirectory() as out:
        base = [sys.executable, "-m", "dualasm", "demo", "--no-pictures", "--quiet", "--output"]
        imp = statistics.median(
            timed([sys.executable, "-c", "import dualasm"], env) for _ in range(repeats)
        )
        print(f"baseline: import dualasm in a fresh process {imp:.2f} s")
        print(f"{'task':<24} {'median s':>9} {'runs':>24}  <= {TARGET:g} s   x baseline")
        misses = 0
        for name in names:
            timed(base + [out, "--task", name], env)  # fills the caches
            runs = [timed(base + [out, "--task", name], env) for _ in range(repeats)]
            med = statistics.median(runs)
            ok = med <= TARGET
            misses += not ok
            shown = " ".join(f"{r:.2f}" for r in runs)
            print(
                f"{name:<24} {med:>9.2f} {shown:>24}  {'yes' if ok else 'NO':<8} {med / imp:6.1f}"
            )
        print(f"{len(names) - misses} of {len(names)} tasks within {TARGET:g} s")


if __name__ == "__main__":
    main()
