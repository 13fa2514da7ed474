"""Batch throughput (issue 17): a sweep over the bundled tasks planned on 1 and 2 local
worker processes and, when Ray is installed, as Ray tasks on a local head with 2 CPUs, all
in one run from a warm grasp DB. Prints tasks/s per engine, 2 workers / 1 worker (this VM's
two cores scale about 1.4x for work that shares nothing; target >= 1.3x) and Ray's overhead
per task against the pool with the same number of CPUs (target <= 5 % of the median task).

The grasp DB figures (``--db``, on by default where Debian's PostgreSQL server is installed):
a real server started in a temporary folder (tests/python/pg_server.py); the median time to
load a planned set of the bundled peg's grasps from it and from SQLite, and the wall time for
8 processes to ``get_or_plan`` the same new part at once (how many planned it, how many sets
are stored) next to one process planning it alone.

Usage: python bench/batch.py [--tasks 24] [--loads 20] [--no-db] [--quick]
(``--quick``: 2 tasks, no warm-up, pool engines only, 3 loads, 2 processes on PostgreSQL only:
a smoke test.)
"""

from __future__ import annotations

import argparse
import os
import secrets
import shutil
import socket
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from dualasm.batch import ResultsTable
from dualasm.task import bundled_tasks


def sweep(folder: Path, n: int) -> list[Path]:
    """Sweep files giving ``n`` tasks: seeds over the bundled tasks, round robin."""
    tasks = sorted(bundled_tasks().items())
    files = []
    for k, (name, path) in enumerate(tasks):
        seeds = list(range(k, n, len(tasks)))
        if not seeds:
            continue
        f = folder / f"{name}.sweep.toml"
        f.write_text(f'task = "{path}"\n[sweep]\nseed = {seeds}\n')
        files.append(f)
    return files


def timed(label: str, inputs, out: Path, db: Path, *engine: str, env=None) -> tuple[float, list]:
    """Run ``dualasm batch`` as a user does (its own process); (wall s, result rows)."""
    shutil.rmtree(out, ignore_errors=True)
    env = {**(env or os.environ), "DUALASM_GRASP_DB": str(db)}
    cmd = [sys.executable, "-m", "dualasm", "batch", *map(str, inputs), "-o", str(out), *engine]
    t0 = time.perf_counter()
    r = subprocess.run(cmd, env=env, capture_output=True, text=True)
    dt = time.perf_counter() - t0
    if r.returncode not in (0, 4):  # 4: some task infeasible, still a finished batch
        raise SystemExit(f"{label}: dualasm batch exited {r.returncode}: {r.stderr[-3000:]}")
    table = ResultsTable(out / "results.sqlite")
    try:
        rows = table.rows()
    finally:
        table.close()
    bad = [r for r in rows if r["status"] != "success"]
    print(f"{label:<22} {len(rows):>3} tasks {dt:7.2f} s  {len(rows) / dt:6.3f} tasks/s"
          + (f"  ({len(bad)} not success)" if bad else ""), flush=True)  # fmt: skip
    return dt, rows


def ray_head(tmp: Path):
    """A Ray head on 127.0.0.1 with 2 CPUs: (address, env for its clients, stop command)."""
    ray = Path(sys.executable).with_name("ray")
    if not ray.exists():
        return None, None, None
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    env = {**os.environ, "RAY_AUTH_TOKEN": secrets.token_hex(16), "RAY_USAGE_STATS_ENABLED": "0"}
    cmd = [str(ray), "start", "--head", "--node-ip-address=127.0.0.1", f"--port={port}",
           "--num-cpus=2", "--include-dashboard=false", "--disable-usage-stats",
           f"--temp-dir={tmp / 'ray-head'}"]  # fmt: skip
    r = subprocess.run(cmd, env=env, capture_output=True, text=True)
    if r.returncode != 0:
        print(f"ray head did not start: {r.stderr[-500:]}")
        return None, None, None
    return f"127.0.0.1:{port}", env, [str(ray), "stop", "--force"]


PLAN_ONE = """
import sys, time
from pathlib import Path
from dualasm.grasps import GraspDB
go = Path(sys.argv[2])
with GraspDB(sys.argv[1]) as db:
    while not go.exists():
        time.sleep(0.001)
    gs = db.get_or_plan(sys.argv[3], name="fresh")
    print("planned" if not gs.cached else "cached", flush=True)
"""


def concurrent_plan(where: str, mesh: Path, procs: int, tmp: Path) -> tuple[float, int, int]:
    """(wall s from the go signal until all are done, processes that planned, sets stored)."""
    go = tmp / f"go-{secrets.token_hex(4)}"
    ps = [subprocess.Popen([sys.executable, "-c", PLAN_ONE, where, str(go), str(mesh)],
                           stdout=subprocess.PIPE, text=True) for _ in range(procs)]  # fmt: skip
    time.sleep(2.0 + 0.3 * procs)  # every process is connected and waiting
    t0 = time.perf_counter()
    go.touch()
    outs = [p.communicate(timeout=600)[0] for p in ps]
    wall = time.perf_counter() - t0
    from dualasm.grasps import GraspDB

    with GraspDB(where) as db:
        stored = len(db.list())
    return wall, sum(o.split()[0] == "planned" for o in outs), stored


def db_figures(tmp: Path, loads: int, procs: int) -> None:
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "python"))
    from pg_server import LocalPostgres, server_bin

    from dualasm.grasps import GraspDB
    from dualasm.task import load_task

    if server_bin() is None:
        print("postgres: no server installed (apt-get install postgresql): DB figures skipped")
        return
    peg = load_task(bundled_tasks()["peg_hole"]).parts["peg"]
    fresh = bundled_tasks()["cap_post"].parent / "cap.stl"
    with LocalPostgres() as pg:
        url = pg.create_database("bench")
        lite = tmp / "db.sqlite"
        times = {}
        for label, where in (("sqlite", str(lite)), ("postgres", url)):
            with GraspDB(where) as db:
                gs = db.get_or_plan(peg.mesh, unit=peg.unit, name="peg")
                for _ in range(2):
                    db.load(gs.set_id)  # warm caches and connections
                ts = []
                for _ in range(loads):
                    t0 = time.perf_counter()
                    db.load(gs.set_id)
                    ts.append(time.perf_counter() - t0)
                times[label] = statistics.median(ts)
        n = len(gs)
        print(f"grasp-set load ({n} grasps), median of {loads}: sqlite "
              f"{1000 * times['sqlite']:.2f} ms, postgres {1000 * times['postgres']:.2f} ms "
              f"({times['postgres'] / times['sqlite']:.2f}x)")  # fmt: skip
        alone, _, _ = concurrent_plan(pg.create_database("alone"), fresh, 1, tmp)
        crowds = [("postgres", pg.create_database("crowd")), ("sqlite", str(tmp / "crowd.sqlite"))]
        for label, where in crowds[: 1 if procs < 8 else 2]:
            wall, planned, stored = concurrent_plan(where, fresh, procs, tmp)
            print(f"{procs} processes plan one new part at once ({label}): {wall:.2f} s "
                  f"(one alone {alone:.2f} s, {wall / alone:.2f}x); {planned} planned it, "
                  f"{stored} set stored")  # fmt: skip


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tasks", type=int, default=24)
    ap.add_argument("--loads", type=int, default=20, help="grasp-set loads per DB (median)")
    ap.add_argument("--no-db", action="store_true", help="skip the grasp DB figures")
    ap.add_argument("--quick", action="store_true")
    a = ap.parse_args()
    n = 2 if a.quick else a.tasks
    tmp = Path(tempfile.mkdtemp(prefix="dualasm-bench-batch-"))
    db = tmp / "g.sqlite"
    try:
        inputs = sweep(tmp, n)
        if not a.quick:
            timed("warm-up (grasp DB)", [bundled_tasks()[k] for k in sorted(bundled_tasks())],
                  tmp / "warm", db, "--workers", "2")  # fmt: skip
        t1, rows = timed("pool, 1 worker", inputs, tmp / "p1", db, "--workers", "1")
        t2, _ = timed("pool, 2 workers", inputs, tmp / "p2", db, "--workers", "2")
        median = statistics.median(r["seconds"] for r in rows)
        print(f"2 workers / 1 worker: {t1 / t2:.2f}x (target >= 1.3x); median task {median:.2f} s")
        if not a.no_db:
            db_figures(tmp, 3 if a.quick else a.loads, 2 if a.quick else 8)
        if a.quick:
            return
        address, env, stop = ray_head(tmp)
        if address is None:
            print("ray: not installed or no head: Ray figures skipped")
            return
        try:
            tr, _ = timed("ray, 2 CPUs", inputs, tmp / "ray-batch", db, "--ray", address, env=env)
        finally:
            subprocess.run(stop, env=env, capture_output=True)
        overhead = (tr - t2) / n * 2  # s per task beyond the 2-worker pool, per CPU
        print(f"ray overhead per task: {overhead:+.3f} s = {100 * overhead / median:+.1f} % of "
              f"the median task (target <= 5 %)")  # fmt: skip
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
