"""What the funnel's reasons and the straight-lines stage cost the assembly search: Method 3
(exhaustive) over all 336 rotations of the bundled peg-and-hole on one worker, the
configurations alternating run by run in this one process (after one warm-up run each), the
median and the minimum of each one's CPU time (one worker: the process's CPU time is the
search's work, and stays meaningful when other processes load the machine, which the wall time
does not) and the ratios of the medians:

    python bench/funnel_overhead.py [--runs 9] [--method exhaustive] [--quick]

  reasons off / on      (straight lines off): the bookkeeping of FunnelStage.reasons
  straight lines off / on (reasons on): the last stage, "straight_lines"

With a dualasm built before either existed, it times the one search that build has (compare
its median with this build's "reasons off, lines off" run in alternation). --quick: 48
rotations, 2 runs.
"""

from __future__ import annotations

import argparse
import inspect
import statistics
import time

from dualasm.assembly import AssemblyTask, search_assembly


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=9)
    ap.add_argument("--method", default="exhaustive")
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args()
    runs = 2 if args.quick else args.runs
    task = AssemblyTask.from_sample("peg_hole")
    order = list(range(48)) if args.quick else None
    params = inspect.signature(search_assembly).parameters
    configs = {"this build": {}}
    if "reasons" in params:
        configs = {
            "reasons off, lines off": {"reasons": False, "straight_lines": False},
            "reasons on,  lines off": {"reasons": True, "straight_lines": False},
            "reasons on,  lines on": {"reasons": True, "straight_lines": True},
        }
    walls = {name: [] for name in configs}
    for kw in configs.values():  # warm-up: caches, page faults
        search_assembly(task, args.method, candidates=order, **kw)
    for _ in range(runs):
        for name, kw in configs.items():
            t0 = time.process_time()
            r = search_assembly(task, args.method, candidates=order, **kw)
            walls[name].append(time.process_time() - t0)
    med = {name: statistics.median(w) for name, w in walls.items()}
    for name, w in walls.items():
        print(f"{name:<24} CPU median {med[name]:.4f} s over {runs} runs "
              f"(min {min(w):.4f}, max {max(w):.4f}), {len(r.solutions)} solutions")  # fmt: skip
    if "reasons" in params:
        a, b, c = med.values()
        print(f"reasons on / off: {b / a:.3f}x")
        print(f"straight lines on / off: {c / b:.3f}x")


if __name__ == "__main__":
    main()
