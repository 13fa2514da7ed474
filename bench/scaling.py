"""What a task costs as it grows (issue 17, docs/scaling.md): CPU time per planned task of the
bundled peg-and-hole as the search level, the spins and the grasps kept per part grow, from a
warm grasp DB; and how many grasp-set loads per second one DB serves to 1, 2 and 4 reader
processes (SQLite file and, where Debian's server is installed, PostgreSQL).

CPU time is this process's user + system time over the plan (the search's threads included),
the median of --repeats runs after one warm-up run (which plans the grasp set a new
``max_grasps`` needs). The first row is the default task, the baseline of the ratios.

Usage: python bench/scaling.py [--repeats 3] [--seconds 3] [--quick]
(``--quick``: the default task and level 0 once, 1 reader for 0.5 s: a smoke test.)
"""

from __future__ import annotations

import argparse
import copy
import multiprocessing as mp
import resource
import shutil
import statistics
import sys
import tempfile
import time
from pathlib import Path

from dualasm.grasps import GraspDB
from dualasm.pipeline import plan
from dualasm.task import bundled_tasks, task_from_dict, tomllib

TASK = bundled_tasks()["peg_hole"]
DEFAULT = {"search.level": 1, "search.spins": 8, "grasps.max_grasps": 0}
GRID = [
    {},
    {"search.level": 0},
    {"search.level": 2},
    {"search.spins": 4},
    {"search.spins": 16},
    {"grasps.max_grasps": 150},
    {"grasps.max_grasps": 300},
]


def cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_SELF)
    return r.ru_utime + r.ru_stime


def task_with(change: dict):
    data = tomllib.loads(TASK.read_text())
    for dotted, value in change.items():
        section, key = dotted.split(".")
        data.setdefault(section, {})[key] = value
    return task_from_dict(copy.deepcopy(data), TASK)


def measure(change: dict, db: Path, repeats: int) -> dict:
    task = task_with(change)
    plan(task, grasp_db=db)  # warm: grasps planned and stored, caches filled
    cpus, walls, result = [], [], None
    for _ in range(repeats):
        c0, t0 = cpu(), time.perf_counter()
        result = plan(task, grasp_db=db)
        cpus.append(cpu() - c0)
        walls.append(time.perf_counter() - t0)
    return {"cpu": statistics.median(cpus), "wall": statistics.median(walls),
            "status": result.status.label}  # fmt: skip


def _reader(where: str, set_id: int, seconds: float, start, out) -> None:
    with GraspDB(where) as db:
        db.load(set_id)
        start.wait()
        n, end = 0, time.perf_counter() + seconds
        while time.perf_counter() < end:
            db.load(set_id)
            n += 1
    out.put(n)


def loads_per_second(where: str, set_id: int, readers: int, seconds: float) -> float:
    ctx = mp.get_context("spawn")
    start, out = ctx.Event(), ctx.Queue()
    ps = [ctx.Process(target=_reader, args=(where, set_id, seconds, start, out))
          for _ in range(readers)]  # fmt: skip
    for p in ps:
        p.start()
    time.sleep(1.5 + 0.3 * readers)  # all connected and waiting
    start.set()
    total = sum(out.get(timeout=120 + seconds) for _ in ps)
    for p in ps:
        p.join()
    return total / seconds


def db_rows(tmp: Path, db: Path, readers_list, seconds: float) -> None:
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "python"))
    from pg_server import LocalPostgres, server_bin

    peg = task_with({}).parts["peg"]
    with GraspDB(db) as lite:
        set_id = lite.get_or_plan(peg.mesh, unit=peg.unit, name="peg").set_id
        n = len(lite.load(set_id))
    places = [("sqlite", str(db), set_id)]
    pg = None
    if server_bin() is not None:
        pg = LocalPostgres().start()
        url = pg.create_database("scaling")
        with GraspDB(url) as remote:
            places.append(("postgres", url, remote.get_or_plan(peg.mesh, unit=peg.unit).set_id))
    try:
        for label, where, sid in places:
            rates = [loads_per_second(where, sid, k, seconds) for k in readers_list]
            text = ", ".join(f"{k} readers {r:7.0f}/s" for k, r in zip(readers_list, rates))
            print(f"grasp-set loads ({n} grasps) {label:<8}: {text}", flush=True)
    finally:
        if pg is not None:
            pg.close()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--seconds", type=float, default=3.0, help="per DB throughput figure")
    ap.add_argument("--quick", action="store_true")
    a = ap.parse_args()
    grid = GRID[:2] if a.quick else GRID
    repeats = 1 if a.quick else a.repeats
    tmp = Path(tempfile.mkdtemp(prefix="dualasm-bench-scaling-"))
    db = tmp / "g.sqlite"
    try:
        base = None
        print(f"{'task (peg_hole, from a warm grasp DB)':<44} {'cpu s':>7} {'wall s':>7} "
              f"{'x base':>7}  status")  # fmt: skip
        for change in grid:
            row = measure(change, db, repeats)
            base = base or row["cpu"]
            label = ", ".join(f"{k}={v}" for k, v in {**DEFAULT, **change}.items())
            print(f"{label:<44} {row['cpu']:7.2f} {row['wall']:7.2f} {row['cpu'] / base:7.2f}  "
                  f"{row['status']}", flush=True)  # fmt: skip
        db_rows(tmp, db, [1] if a.quick else [1, 2, 4], 0.5 if a.quick else a.seconds)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
