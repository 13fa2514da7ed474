"""Handover-pose search time (issue 16, item 1), next to the assembly-pose search of a bundled
task measured in the same run.

    python bench/handover.py [--runs 7] [--parts flat_block/block,peg_hole/block,hex_nut/nut]
                             [--full] [--quick]

First the issue's case: flat_block lying bore up (its first stable placement) has no direct
solution, and none of the grasps that pick it from the table (from above) is one the assembly
uses; the handover search from those to the block's grasps in the direct solutions of its
flipped placement, each arm giving, next to the direct search's time on the bore-up block.

Then per part (its planned grasps, all of them on each side; the search on one thread):

  first 10   search_handover(max_solutions=10), both sides all grasps, right arm giving: the
             default use (stop at the first 10 solutions in search order);
  from top   the giving grasps restricted to those that pick the part lying flat on the table
             from above (TCP approach within 45 degrees of straight down), receiving: all;
  exhaustive (--full only) max_solutions=0 on icosphere level 0 x 4 spins (48 candidates):
             every feasible pair.

Each row is the median wall time of --runs warm runs (the engine and IK tables built, one
run discarded), with the run's status, solutions, candidates examined and IK calls. The
baseline is the assembly-pose search of the bundled peg_hole task as the pipeline runs it
(exhaustive, level 1 x 8 spins, lines checked), warm, median of the same number of runs;
"x assembly" is handover / assembly. The issue's target: a regrasp search <= 5 s warm on one
core. --quick: 2 runs, one part, a smoke test of the script.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np
import trimesh

import dualasm
from dualasm._paths import data_dir
from dualasm.handover import HandoverSearch, search_handover

PARTS = data_dir() / "meshes" / "parts"
TARGET = 5.0  # s, the issue's regrasp search target (warm, one core)


def median_time(fn, runs: int):
    fn()  # warm-up (discarded)
    times, last = [], None
    for _ in range(runs):
        t0 = time.perf_counter()
        last = fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), last


def direct_search(task, world):
    """A function running the task's assembly-pose search on ``world`` as pipeline._search
    does (the engine built on the first call)."""
    from dualasm.assembly import AssemblyTask, CandidateSettings, search_assembly
    from dualasm.assembly_motion import AssemblyMotionTask

    a = task.assembly
    grasps = {n: dualasm.plan_grasps(world.parts[n].mesh) for n in (a.base, a.other)}
    search_task = AssemblyTask(
        world.mesh_arrays(a.base),
        world.mesh_arrays(a.other),
        grasps[a.base],
        grasps[a.other],
        a.T_base_other,
        direction=a.direction,
        retreat=a.retreat,
        T_world_A_table=world.T_world_part[a.base],
        T_world_B_table=world.T_world_part[a.other],
        table=world.table,
        arms={"right": "right", "left": "left", "auto": "both"}[task.arm_for_base],
        candidates=CandidateSettings(level=task.search.level, spins=task.search.spins),
        robot=world.robot,
        hand=world.hand,
    )

    def run():
        return search_assembly(
            search_task,
            task.search.method,
            seed=task.seed,
            max_solutions=task.search.max_solutions,
            lift_height=AssemblyMotionTask.lift_height,
        )

    return run


def assembly_baseline(robot, runs: int):
    """The bundled peg_hole task's assembly search, as pipeline._search runs it."""
    task = dualasm.load_task(PARTS / "peg_hole" / "task.toml")
    return median_time(direct_search(task, dualasm.World.from_task(task, robot=robot)), runs)


def issue_case(robot, runs: int, t_asm: float) -> float:
    """flat_block lying bore up (its first stable placement): no direct solution, the grasps
    that pick it (from above) are none of those the assembly uses. Receiving grasps: the
    block's grasps in the direct solutions of the placement that plans (flipped)."""
    task = dualasm.load_task(PARTS / "flat_block" / "task.toml")
    world = dualasm.World.from_task(task, robot=robot)
    base = task.assembly.base
    t_direct, direct = median_time(direct_search(task, world.placed({base: 0})), runs)
    usable: list[int] = []
    for k in range(1, len(world.placements[base])):
        res = direct_search(task, world.placed({base: k}))()
        usable = sorted({s.grasp_id[a] for s in res.solutions for a in s.part if s.part[a] == "A"})
        if usable:
            break
    grasps = dualasm.plan_grasps(world.parts[base].mesh)
    top = from_above(grasps, world.placed({base: 0}).T_world_part[base])
    print(
        f"flat_block bore up: direct search {1e3 * t_direct:.1f} ms median, "
        f"{direct.status.name}; {len(top)} grasps pick it from above, {len(usable)} serve the "
        f"assembly, {len(set(top) & set(usable))} both"
    )
    worst = 0.0
    for giving in ("right", "left"):
        t, r = median_time(
            lambda g=giving: search_handover(
                world, base, grasps, grasps, g, giving_indices=top, receiving_indices=usable
            ),
            runs,
        )
        print(row(f"flat_block {giving} gives", "issue case", t, r, t_asm))
        worst = max(worst, t)
    return worst


def from_above(grasps, T_world_part: np.ndarray, cos_max: float = -np.cos(np.pi / 4)):
    """Indices of the grasps whose approach (TCP +z) points within 45 degrees of down."""
    z = np.einsum("ij,njk->nik", T_world_part[:3, :3], grasps.poses[:, :3, :3])[:, 2, 2]
    return [int(i) for i in np.flatnonzero(z <= cos_max)]


def row(name: str, label: str, t: float, r, base: float) -> str:
    return (
        f"{name:<26} {label:<11} {1e3 * t:9.1f} ms  {r.status.name:<10} "
        f"{len(r.solutions):>5} sol  {r.candidates_examined:>4}/{r.num_candidates:<4} cand  "
        f"{r.ik_calls:>6} IK  {t / base:7.3f}x assembly"
    )


def bench_part(robot, table, spec: str, runs: int, t_asm: float, full: bool) -> float:
    """Prints the rows of one part; returns its slowest row's median (s)."""
    folder, stem = spec.split("/")
    mesh = trimesh.load(str(PARTS / folder / f"{stem}.stl"), force="mesh")
    grasps = dualasm.plan_grasps(mesh)
    engine = HandoverSearch(robot, mesh, table=table)
    name = f"{spec} ({len(grasps.poses)}g)"
    t1, r = median_time(lambda: engine.search(grasps, grasps, "right", max_solutions=10), runs)
    print(row(name, "first 10", t1, r, t_asm))
    top = from_above(grasps, np.eye(4))
    t2, r = median_time(
        lambda: engine.search(grasps, grasps, "right", giving_indices=top, max_solutions=10),
        runs,
    )
    print(row(f"{spec} ({len(top)}g top)", "from top", t2, r, t_asm))
    if full:
        t, r = median_time(
            lambda: engine.search(grasps, grasps, "right", level=0, spins=4, max_solutions=0),
            max(1, runs // 3),
        )
        print(row(name, "exhaustive", t, r, t_asm))
    return max(t1, t2)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--runs", type=int, default=7)
    ap.add_argument("--parts", default="flat_block/block,peg_hole/block,hex_nut/nut")
    ap.add_argument("--full", action="store_true", help="also the exhaustive level-0 search")
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args()
    runs = 2 if args.quick else args.runs
    parts = ["flat_block/block"] if args.quick else args.parts.split(",")
    robot = dualasm.Robot.nextage()
    table = dualasm.Table()

    t_asm, asm = assembly_baseline(robot, runs)
    print(f"machine-dependent figures; median of {runs} warm runs, one thread")
    print(
        f"assembly baseline (peg_hole task, {asm.method}, {asm.num_candidates} candidates): "
        f"{1e3 * t_asm:.1f} ms median, {asm.status.name}, {len(asm.solutions)} solutions"
    )
    print(f"{'part':<26} {'scenario':<11} {'median':>12}  {'status':<10}")
    worst = issue_case(robot, runs, t_asm)
    for spec in parts:
        worst = max(worst, bench_part(robot, table, spec, runs, t_asm, args.full))
    verdict = "meets" if worst <= TARGET else "misses"
    print(f"slowest handover row {1e3 * worst:.1f} ms: {verdict} the {TARGET:.0f} s target")


if __name__ == "__main__":
    main()
