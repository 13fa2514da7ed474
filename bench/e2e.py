"""End-to-end timings: `dualasm demo` cold (empty grasp DB) and warm, `import dualasm`,
`dualasm --help`. Each is a fresh process; medians of --repeats runs. Targets (issue 7):
demo cold <= 15 s, warm <= 3 s; import <= 0.3 s; --help <= 0.5 s.
Baseline in the same run: `python -c pass` (interpreter start-up), subtracted nowhere.
Usage: python bench/e2e.py [--repeats 3]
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


def timed(cmd, env=None, cwd=None) -> float:
    t0 = time.perf_counter()
    r = subprocess.run(cmd, env=env, cwd=cwd, capture_output=True, text=True)
    dt = time.perf_counter() - t0
    if r.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)} failed ({r.returncode}):\n{r.stderr[-2000:]}")
    return dt


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    py = sys.executable
    rows = {}
    rows["python -c pass (baseline)"] = [timed([py, "-c", "pass"]) for _ in range(args.repeats)]
    rows["import dualasm"] = [timed([py, "-c", "import dualasm"]) for _ in range(args.repeats)]
    rows["dualasm --help"] = [timed([py, "-m", "dualasm", "--help"]) for _ in range(args.repeats)]
    cold, warm, bare = [], [], []
    demo = [py, "-m", "dualasm", "demo", "--quiet"]
    for _ in range(args.repeats):
        with tempfile.TemporaryDirectory() as tmp:
            env = {**os.environ, "DUALASM_GRASP_DB": str(Path(tmp) / "grasps.sqlite")}
            cold.append(timed(demo, env=env, cwd=tmp))
            warm.append(timed(demo, env=env, cwd=tmp))
            bare.append(timed([*demo, "--no-pictures"], env=env, cwd=tmp))
    rows["dualasm demo, cold (empty grasp DB)"] = cold
    rows["dualasm demo, warm"] = warm
    rows["dualasm demo, warm, --no-pictures"] = bare
    print(f"{'what':<38} {'median':>8} {'min':>8} {'max':>8}   (s, {args.repeats} runs)")
    for name, t in rows.items():
        print(f"{name:<38} {statistics.median(t):8.3f} {min(t):8.3f} {max(t):8.3f}")
    print("one warm demo, stage by stage (--json; the rest is start-up and writing files):")
    print("  " + stage_seconds([py, "-m", "dualasm", "demo", "--json"]))


def stage_seconds(cmd) -> str:
    with tempfile.TemporaryDirectory() as tmp:
        env = {**os.environ, "DUALASM_GRASP_DB": str(Path(tmp) / "grasps.sqlite")}
        subprocess.run(cmd, env=env, cwd=tmp, capture_output=True, check=True)  # fill the DB
        t0 = time.perf_counter()
        r = subprocess.run(cmd, env=env, cwd=tmp, capture_output=True, text=True, check=True)
        wall = time.perf_counter() - t0
    done = [json.loads(line) for line in r.stderr.splitlines() if line.startswith("{")]
    parts = [f"{d['stage']} {d['seconds']:.3f}" for d in done if d.get("event") == "done"]
    return ", ".join(parts) + f"; wall {wall:.3f} s"


if __name__ == "__main__":
    main()
