"""Place-and-regrasp and handover (issue 16), warm (world and grasp sets loaded once, the
grasp DB filled by a first run): median of --repeats runs of

- the regrasp tasks (peg_hole_regrasp: the peg moved within the other arm's reach;
  bracket_block_regrasp: the block turned onto a side face; flat_block_handover: the block
  handed from the right arm to the left): the whole ``dualasm.plan``,
  and of it the regrasp stage (options, their searches and motions, the transfer prefix),
  the options' searches, and the direct search that failed before them;
- flat_block_handover with ``allow = ["handover", "place"]``: both kinds planned, the shorter
  trajectory taken (the options' durations and planning times printed);
- every bundled task that plans directly, with ``[regrasp] allow = ["handover", "place"]``
  and without:
  ``dualasm.plan`` time of each and their ratio (target: within 10 %), the runs alternating.

- two place-and-regrasps in a row (``max_regrasps = 2``): wide_cap (the cap turned onto its
  side where it lies, then moved to the table's middle) with the regrasp tasks above;
  bracket_block_regrasp with ``max_regrasps`` 2 against 1 (a one-regrasp plan exists: the
  two-regrasp search is never reached), and the flat_block layout that stays infeasible with
  two (the time to try every sequence);

Targets (issue 16): regrasp search <= 5 s warm on one core; direct tasks no slower (<= 1.10x).
Usage: python bench/regrasp.py [--repeats 3] [--quick] (--quick: 1 cold run of
peg_hole_regrasp and flat_block_handover, the direct peg_hole)
"""

from __future__ import annotations

import argparse
import json
import statistics
import tempfile
import time
from pathlib import Path


def run(task, world, db):
    from dualasm.pipeline import Progress, plan

    lines: list[str] = []

    class Sink:
        def write(self, s):
            lines.append(s)

        def flush(self):
            pass

    progress = Progress("json", Sink())
    t0 = time.perf_counter()
    p = plan(task, grasp_db=db, world=world, progress=progress)
    wall = time.perf_counter() - t0
    events = [json.loads(x) for x in "".join(lines).splitlines() if x.strip()]
    searches = [e["seconds"] for e in events if e.get("event") == "done" and e["stage"] == "search"]
    return p, wall, searches


#: The bundled tasks that plan only with a regrasp (place-and-regrasp, handover; wide_cap:
#: two place-and-regrasps).
REGRASP_TASKS = ("peg_hole_regrasp", "bracket_block_regrasp", "flat_block_handover", "wide_cap")


def regrasp_runs(name, path, robot, db, repeats: int, warm: bool, allow=None) -> None:
    """Print the median times of ``repeats`` runs of a regrasp task (``allow``: its
    ``[regrasp] allow`` replaced)."""
    from dualasm.task import load_task, task_from_dict
    from dualasm.world import World

    task = load_task(path)
    if allow is not None:
        raw = json.loads(json.dumps(task.raw))
        raw["regrasp"] = {"allow": list(allow)}
        task = task_from_dict(raw, path)
        name = f"{name} allow={list(allow)}"
    world = World.from_task(task, robot=robot)
    if warm:
        run(task, world, db)  # fills the grasp DB
    walls, regrasp, direct_search, option_search, p = [], [], [], [], None
    for _ in range(repeats):
        p, wall, searches = run(task, world, db)
        walls.append(wall)
        regrasp.append(p.timings.get("regrasp", float("nan")))
        direct_search.append(searches[0] if searches else float("nan"))
        option_search.append(sum(searches[1:]))
    hows = []
    for r in p.regrasps:
        if r["kind"] == "handover":
            hows.append(f"handover, {r['part']} {r['arm']} -> {r['receiving_arm']}")
        else:
            hows.append(f"{r['kind']}, {'turned' if r['turned'] else 'moved'} {r['part']}")
    how = "; ".join(hows) or "-"
    print(
        f"{name}: {p.status.label}, {len(p.regrasps)} regrasp(s) ({how}), trajectory "
        f"{p.trajectory.duration if p.trajectory else 0:.2f} s; {repeats} "
        f"{'warm' if warm else 'cold'} runs"
    )
    med = statistics.median
    print(f"  direct search (failed)   {med(direct_search):7.2f} s median")
    print(f"  regrasp searches         {med(option_search):7.2f} s median (the options' searches)")
    print(
        f"  regrasp stage            {med(regrasp):7.2f} s median "
        "(options, their searches and motions, the transfer)"
    )
    print(
        f"  whole plan               {med(walls):7.2f} s median "
        f"({min(walls):.2f}..{max(walls):.2f})"
    )
    if "regrasp place, place" in p.timings:  # two regrasps: of the stage, the second level
        one = p.timings.get("regrasp place", float("nan"))
        print(f"  of it two-regrasp level  {p.timings['regrasp place, place']:7.2f} s (last run; "
              f"{one:.2f} s one-regrasp options before)")  # fmt: skip
    if len(p.regrasp_options) > 1:  # the choice among the kinds that planned
        shown = ", ".join(
            f"{o['kind']} {o['status']}"
            + (f" {o['duration']:.2f} s" if o["duration"] is not None else "")
            + (" (chosen)" if o["chosen"] else "")
            for o in p.regrasp_options
        )
        kinds = ", ".join(f"{k[len('regrasp ') :]} {v:.2f} s" for k, v in p.timings.items()
                          if k.startswith("regrasp "))  # fmt: skip
        print(f"  options (trajectory)     {shown}; planning (last run) {kinds}")


def flat_block_two_infeasible(path) -> dict:
    """flat_block bore up at (0.40, -0.18), the peg standing at (0.40, 0.0): infeasible with
    one and with two place-and-regrasps (tests/python/test_regrasp_twice.py)."""
    from dualasm.task import load_task

    raw = json.loads(json.dumps(load_task(path).raw))
    del raw["parts"]["block"]["placement"]
    raw["parts"]["block"]["pose"] = {"xyz": [0.40, -0.18, -0.19], "quat_xyzw": [0, 0, 0, 1]}
    raw["parts"]["peg"]["pose"]["xyz"] = [0.40, 0.0, -0.19]
    raw["cycle"] = {"place_xy": [0.30, -0.20]}
    raw["regrasp"] = {"allow": ["place"], "max_regrasps": 2}
    return raw


def two_regrasp_runs(tasks, robot, db, repeats: int, warm: bool) -> None:
    """Print the median times of the two-regrasp cases (see the module doc)."""
    from dualasm.task import load_task, task_from_dict
    from dualasm.world import World

    med = statistics.median
    path = tasks["bracket_block_regrasp"]
    raw = json.loads(json.dumps(load_task(path).raw))
    cases = {}
    for mr in (1, 2):
        raw["regrasp"] = {"allow": ["place"], "max_regrasps": mr}
        cases[f"bracket_block_regrasp max_regrasps={mr}"] = task_from_dict(raw, path)
    flat = tasks["flat_block"]
    cases["flat_block bore up, peg at y = 0"] = task_from_dict(flat_block_two_infeasible(flat),
                                                               flat)  # fmt: skip
    for name, task in cases.items():
        world = World.from_task(task, robot=robot)
        if warm:
            run(task, world, db)
        walls, stage, p = [], [], None
        for _ in range(repeats):
            p, wall, _ = run(task, world, db)
            walls.append(wall)
            stage.append(p.timings.get("regrasp place, place", float("nan")))
        seq = next((s.stage for s in p.funnel if s.stage.startswith("regrasp place, place")), "-")
        print(f"{name}: {p.status.label}, {len(p.regrasps)} regrasp(s), trajectory "
              f"{p.trajectory.duration if p.trajectory else 0:.2f} s; whole plan "
              f"{med(walls):.2f} s median ({min(walls):.2f}..{max(walls):.2f}), two-regrasp "
              f"search {med(stage):.2f} s; {seq}")  # fmt: skip


def main(argv=None) -> int:
    from dualasm import Robot
    from dualasm.grasps import GraspDB
    from dualasm.task import bundled_tasks, load_task, task_from_dict
    from dualasm.world import World

    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--quick", action="store_true", help="1 cold run, peg_hole only")
    ap.add_argument("--two", action="store_true",
                    help="only the regrasp tasks and the two-regrasp cases")  # fmt: skip
    args = ap.parse_args(argv)
    repeats = 1 if args.quick else max(1, args.repeats)
    tasks = bundled_tasks()
    robot = Robot.nextage()
    with tempfile.TemporaryDirectory() as tmp, GraspDB(Path(tmp) / "grasps.sqlite") as db:
        names = ["peg_hole_regrasp", "flat_block_handover"] if args.quick else list(REGRASP_TASKS)
        for name in names:
            regrasp_runs(name, tasks[name], robot, db, repeats, warm=not args.quick)
        if not args.quick:
            print("two place-and-regrasps (max_regrasps = 2):")
            two_regrasp_runs(tasks, robot, db, repeats, warm=True)
        if args.two:
            return 0
        # The choice among kinds (issue 16 item 3): both plan, the shorter is taken.
        regrasp_runs("flat_block_handover", tasks["flat_block_handover"], robot, db, repeats,
                     warm=not args.quick, allow=("handover", "place"))  # fmt: skip
        print("direct tasks, dualasm.plan warm, with [regrasp] allow = ['handover', 'place'] vs "
              "without:")  # fmt: skip
        names = [n for n in sorted(tasks) if n not in REGRASP_TASKS]
        if args.quick:  # the same meshes as the regrasp task's: their grasps are in the DB
            names = ["peg_hole"]
        ratios = []
        for name in names:
            base = load_task(tasks[name])
            raw = json.loads(json.dumps(base.raw))
            raw["regrasp"] = {"allow": ["handover", "place"]}
            with_r = task_from_dict(raw, tasks[name])
            w = World.from_task(base, robot=robot)
            p0 = run(base, w, db)[0] if not args.quick else None  # warm-up (grasp sets)
            if p0 is not None and not p0.ok:
                print(f"  {name:<14} skipped: {p0.status.label} without regrasp")
                continue
            t_off, t_on = [], []
            for _ in range(repeats):
                t_off.append(run(base, w, db)[1])
                p1, t, _ = run(with_r, w, db)
                t_on.append(t)
            ratio = statistics.median(t_on) / statistics.median(t_off)
            ratios.append(ratio)
            same = p1.regrasps == [] and p1.ok
            print(
                f"  {name:<14} off {statistics.median(t_off):6.2f} s  on "
                f"{statistics.median(t_on):6.2f} s  ratio {ratio:5.2f}x  "
                f"{'direct, no regrasp' if same else 'CHANGED'}"
            )
        if ratios:
            print(
                f"direct tasks with / without regrasp: median ratio "
                f"{statistics.median(ratios):.2f}x, worst {max(ratios):.2f}x (target <= 1.10x)"
            )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
