"""The whole cycle of the bundled peg-and-hole task: the motion after the search, planned warm
(world, grasp sets and search solutions made once), insert-only vs the full cycle (release,
retreat, place the product, home), each run --repeats times with seeds 0.. (median and range
of the motion's planning time, s), its trajectory duration, and the segments of one run.
Also the whole ``dualasm.plan`` (search + motion + verify) warm with the full cycle.
Target (issue 15): the full cycle planned warm in <= 2 s.
Usage: python bench/cycle.py [--repeats 5] [--quick]
"""

from __future__ import annotations

import argparse
import dataclasses
import statistics
import sys
import time


def motion_runs(task, world, search, repeats: int):
    """(planning times s, durations s, the last motion) of the pipeline's motion stage."""
    from dualasm import pipeline

    product = pipeline.Product.of(task, world) if task.cycle.place else None
    times, durations, motion = [], [], None
    for seed in range(repeats):
        t = dataclasses.replace(task, seed=seed)
        t0 = time.perf_counter()
        for solution in search.solutions[:5]:  # as the pipeline does: the best 5 in turn
            motion = pipeline._motion(t, world, solution, None, product)
            if motion.solved:
                break
        times.append(time.perf_counter() - t0)
        durations.append(motion.duration if motion.solved else float("nan"))
    return times, durations, motion


def show(label: str, times, durations, motion) -> None:
    print(
        f"{label:<12} planned in {statistics.median(times):.2f} s median "
        f"({min(times):.2f}..{max(times):.2f}), trajectory {statistics.median(durations):.2f} s "
        f"median, {len(motion.segments)} segments, last run {motion.status}"
    )
    for s in motion.segments:
        d = 0.0 if s.trajectory is None else s.trajectory.duration
        print(f"  {s.name:<15} {s.kind:<8} {str(s.status):<8} {1e3 * s.planning_time:7.1f} ms "
              f"{d:6.2f} s  {s.message}")  # fmt: skip


def main(argv=None) -> int:
    from dualasm import pipeline
    from dualasm.task import CycleSpec, bundled_tasks, load_task
    from dualasm.world import World

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--quick", action="store_true", help="1 run of each")
    args = ap.parse_args(argv)
    repeats = 1 if args.quick else args.repeats
    task = load_task(bundled_tasks()["peg_hole"])
    world = World.from_task(task)
    _, search = pipeline._search(task, world, pipeline._grasp_sets(world, None, task))
    insert_only = dataclasses.replace(task, cycle=CycleSpec(release=False, place=False, home=False))
    show("insert only", *motion_runs(insert_only, world, search, repeats))
    show("full cycle", *motion_runs(task, world, search, repeats))
    walls = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        p = pipeline.plan(task, world=world)
        walls.append(time.perf_counter() - t0)
    stages = ", ".join(f"{k} {v:.2f} s" for k, v in p.timings.items())
    print(f"dualasm.plan, full cycle, warm: {statistics.median(walls):.2f} s median "
          f"({min(walls):.2f}..{max(walls):.2f}), {p.status}, trajectory "
          f"{p.trajectory.duration:.2f} s; stages {stages}")  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main())
