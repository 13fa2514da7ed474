"""End-to-end timings: `dualasm demo` cold (empty grasp DB) and warm, `import dualasm`,
`dualasm --help`. Each is a fresh process; medians of --repeats runs. Targets (issue 7):
demo cold <= 15 s, warm <= 3 s; import <= 0.3 s; --help <= 0.5 s.
Baseline in the same run: `python -c pass` (interpreter start-up), subtracted nowhere.
Usage: python bench/e2e.py [--repeats 3] [--quick]
(``--quick``: 1 run of each, the stage-by-stage line read from the warm demo run instead of two
more demos: a smoke test of the script whose figures mean little.)
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

QUICK = {"repeats": 1}


def run(cmd, env=None, cwd=None) -> tuple[float, subprocess.CompletedProcess]:
    t0 = time.perf_counter()
    r = subprocess.run(cmd, env=env, cwd=cwd, capture_output=True, text=True)
    dt = time.perf_counter() - t0
    if r.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)} failed ({r.returncode}):\n{r.stderr[-2000:]}")
    return dt, r


def timed(cmd, env=None, cwd=None) -> float:
    return run(cmd, env=env, cwd=cwd)[0]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--quick", action="store_true", help=f"smoke test: {QUICK}")
    if ap.parse_known_args()[0].quick:
        ap.set_defaults(**QUICK)
    args = ap.parse_args()
    py = sys.executable
    rows = {}
    rows["python -c pass (baseline)"] = [timed([py, "-c", "pass"]) for _ in range(args.repeats)]
    rows["import dualasm"] = [timed([py, "-c", "import dualasm"]) for _ in range(args.repeats)]
    rows["dualasm --help"] = [timed([py, "-m", "dualasm", "--help"]) for _ in range(args.repeats)]
    cold, warm, bare = [], [], []
    demo = [py, "-m", "dualasm", "demo", "--quiet"]
    json_demo = [py, "-m", "dualasm", "demo", "--json"]
    stages = None
    for k in range(args.repeats):
        with tempfile.TemporaryDirectory() as tmp:
            env = {**os.environ, "DUALASM_GRASP_DB": str(Path(tmp) / "grasps.sqlite")}
            cold.append(timed(demo, env=env, cwd=tmp))
            if args.quick and k == 0:  # the stage-by-stage line from this warm run
                wall, r = run(json_demo, env=env, cwd=tmp)
                warm.append(wall)
                stages = stage_line(r, wall)
            else:
                warm.append(timed(demo, env=env, cwd=tmp))
            bare.append(timed([*demo, "--no-pictures"], env=env, cwd=tmp))
    rows["dualasm demo, cold (empty grasp DB)"] = cold
    rows["dualasm demo, warm"] = warm
    rows["dualasm demo, warm, --no-pictures"] = bare
    print(f"{'what':<38} {'median':>8} {'min':>8} {'max':>8}   (s, {args.repeats} runs)")
    for name, t in rows.items():
        print(f"{name:<38} {statistics.median(t):8.3f} {min(t):8.3f} {max(t):8.3f}")
    print("one warm demo, stage by stage (--json; the rest is start-up and writing files):")
    print("  " + (stages or stage_seconds(json_demo)))


def stage_seconds(cmd) -> str:
    with tempfile.TemporaryDirectory() as tmp:
        env = {**os.environ, "DUALASM_GRASP_DB": str(Path(tmp) / "grasps.sqlite")}
        run(cmd, env=env, cwd=tmp)  # fill the DB
        wall, r = run(cmd, env=env, cwd=tmp)
    return stage_line(r, wall)


def stage_line(r: subprocess.CompletedProcess, wall: float) -> str:
    """The ``done`` records of a ``dualasm demo --json`` run, one figure per stage."""
    done = [json.loads(line) for line in r.stderr.splitlines() if line.startswith("{")]
    parts = [f"{d['stage']} {d['seconds']:.3f}" for d in done if d.get("event") == "done"]
    return ", ".join(parts) + f"; wall {wall:.3f} s"


if __name__ == "__main__":
    main()
