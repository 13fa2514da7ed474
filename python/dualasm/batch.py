"""Batch planning: many tasks on a pool of worker processes, resumable, nothing lost.

``dualasm batch INPUT... -o OUT`` plans every task it is given: task files, folders of them
(every ``*.toml`` below, sorted), and sweep files. A **sweep file** is a TOML file with a base
``task`` (path, relative to the sweep file) and a ``[sweep]`` table of dotted task fields, each
with a list of values; the grid of all combinations is planned, each as its own task::

    task = "../meshes/parts/peg_hole/task.toml"
    [sweep]
    seed = [0, 1, 2]
    "search.level" = [1, 2]
    "parts.block.pose.xyz" = [[0.40, -0.18, -0.19], [0.42, -0.20, -0.19]]

Every task is validated before any work starts (a bad one is a :class:`dualasm.TaskError`
naming it). ``OUT`` gets one folder per task (``plan.json``, with ``pictures`` the PNGs),
``results.sqlite`` (one row per finished task, written in one transaction as it finishes),
``results.csv`` and ``summary.png``. Running the same batch again skips the tasks already
recorded; a task whose worker process dies is retried once, then recorded as failed with the
reason. Each task is planned with its own seed, so the results do not depend on the number of
workers.
"""

from __future__ import annotations

import concurrent.futures as cf
import copy
import csv
import hashlib
import itertools
import json
import os
import sqlite3
import statistics
import sys
import time
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from .task import TaskError, load_task, task_from_dict, tomllib

RESULTS = "results.sqlite"
#: How often a task whose worker process died is run again before it is recorded as failed.
RETRIES = 1
#: Waits (s) before planning a task again when a PostgreSQL grasp DB does not connect.
DB_RETRY_WAITS = (1.0, 3.0, 10.0, 20.0)


@dataclass(frozen=True)
class BatchTask:
    """One task of a batch: ``id`` (its output folder's name, unique in the batch), where it
    came from, and the task as a dict (``data``, validated) with the folder its relative
    paths are resolved against (``path``: the task file it stands for)."""

    id: str
    source: str
    variant: dict
    data: dict
    path: str


@dataclass(frozen=True)
class TaskResult:
    id: str
    status: str  # success | infeasible | timeout | cancelled | failed
    message: str
    seconds: float
    attempts: int = 1


# ---------------------------------------------------------------------------- inputs
def collect_tasks(inputs: list[str | os.PathLike]) -> list[BatchTask]:
    """The tasks of ``inputs`` (files, folders, sweep files), validated, ids unique. Raises
    :class:`dualasm.TaskError` for an input that is none of them or a task that is bad."""
    if not inputs:
        raise TaskError("batch: no input: give task files, folders of them or sweep files")
    tasks: list[BatchTask] = []
    for item in inputs:
        p = Path(item)
        if p.is_dir():
            files = sorted(f for f in p.rglob("*.toml") if f.is_file())
            if not files:
                raise TaskError(f"{p}: a folder with no task files (*.toml) in it")
            for f in files:
                tasks += _from_file(f, root=p)
        elif p.is_file():
            tasks += _from_file(p, root=p.parent)
        else:
            raise TaskError(f"{p}: no such task file or folder")
    seen: dict[str, str] = {}
    for t in tasks:
        if t.id in seen:
            raise TaskError(f"batch: {t.source} and {seen[t.id]} both make task {t.id!r}")
        seen[t.id] = t.source
    return tasks


def _from_file(path: Path, root: Path) -> list[BatchTask]:
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError, OSError) as e:
        raise TaskError(f"{path}: not a readable TOML file ({e})") from None
    rel = path.relative_to(root) if path.is_relative_to(root) else Path(path.name)
    name = rel.with_suffix("").as_posix()
    if rel.name == "task.toml":  # a task's folder names it
        name = rel.parent.as_posix() if rel.parent.parts else path.parent.name
    name = _slug(name)
    if "sweep" in data:
        return _sweep(path, data, name)
    load_task(path)  # validated now: a bad task stops the batch before any work
    return [BatchTask(name, str(path), {}, data, str(path))]


def _sweep(path: Path, data: dict, name: str) -> list[BatchTask]:
    def fail(field: str, why: str):
        raise TaskError(f"{path}: {field}: {why}")

    extra = sorted(set(data) - {"task", "sweep"})
    if extra:
        fail(extra[0], "unknown key in a sweep file (it holds `task` and `[sweep]`)")
    if not isinstance(data.get("task"), str):
        fail("task", "missing: the path of the task file the sweep varies")
    base_path = (path.parent / data["task"]).resolve()
    if not base_path.is_file():
        fail("task", f"{base_path} is not a file")
    base = tomllib.loads(base_path.read_text(encoding="utf-8"))
    sweep = data["sweep"]
    if not isinstance(sweep, dict) or not sweep:
        fail("sweep", "expected a table of task fields, each with a list of values")
    for key, values in sweep.items():
        if not isinstance(values, list) or not values:
            fail(f"sweep.{key}", "expected a non-empty list of values")
        _set(copy.deepcopy(base), key, values[0], lambda why, k=key: fail(f"sweep.{k}", why))
    keys = list(sweep)
    out = []
    for combo in itertools.product(*(sweep[k] for k in keys)):
        variant = dict(zip(keys, combo))
        task = copy.deepcopy(base)
        for k, v in variant.items():
            _set(task, k, v, lambda why, k=k: fail(f"sweep.{k}", why))
        digest = hashlib.sha256(json.dumps(variant, sort_keys=True).encode()).hexdigest()[:8]
        tid = f"{name}-{digest}"
        try:
            task_from_dict(copy.deepcopy(task), base_path)
        except TaskError as e:
            raise TaskError(f"{path}: variant {variant}: {e}") from None
        out.append(BatchTask(tid, str(path), variant, task, str(base_path)))
    return out


def _set(data: dict, dotted: str, value, fail: Callable[[str], None]) -> None:
    """Set ``data[a][b][c] = value`` for ``dotted`` = "a.b.c"; the parents must exist
    (a sweep varies fields of the task, it does not invent sections)."""
    *parents, last = dotted.split(".")
    node = data
    for i, key in enumerate(parents):
        if not isinstance(node, dict) or key not in node:
            fail(f"the task has no {'.'.join(parents[: i + 1])!r} to vary")
        node = node[key]
    if not isinstance(node, dict):
        fail(f"{'.'.join(parents)!r} is not a table")
    node[last] = value


def _slug(text: str) -> str:
    return "".join(c if c.isalnum() or c in "-_" else "_" for c in text.strip("/"))


# ---------------------------------------------------------------------------- results
class ResultsTable:
    """The batch's results: one row per finished task (its id the key, so never twice),
    each written in its own transaction. ``location`` is the SQLite file
    (``OUT/results.sqlite``) or a PostgreSQL URL, where the table ``dualasm_batch_results``
    holds the rows of every batch keyed by (``batch``, id); ``batch`` is the output folder's
    absolute path. On PostgreSQL a server restart costs a reconnect, not a row."""

    _COLUMNS = ("id TEXT NOT NULL, source TEXT NOT NULL, variant TEXT NOT NULL, "
                "status TEXT NOT NULL, message TEXT NOT NULL, seconds {real} NOT NULL, "
                "attempts {int} NOT NULL, finished_at {real} NOT NULL")  # fmt: skip

    def __init__(self, location, batch: str = ""):
        from .grasps.db import is_url

        self.location, self.batch = location, batch
        self.pg = is_url(location)
        if self.pg:
            self._open_postgres(location)
        else:
            self._conn = sqlite3.connect(location, isolation_level=None, timeout=30)
            self._conn.execute("PRAGMA journal_mode = WAL")
            cols = self._COLUMNS.format(real="REAL", int="INTEGER")
            self._conn.execute(f"CREATE TABLE IF NOT EXISTS results ({cols}, PRIMARY KEY (id))")
        self._table = "dualasm_batch_results" if self.pg else "results"
        self._where = " WHERE batch = ?" if self.pg else ""
        self._key = (batch,) if self.pg else ()

    def _open_postgres(self, url: str) -> None:
        from .grasps.db import GraspDBError
        from .grasps.db_postgres import _Connection, redact

        self._conn = _Connection(url, 30.0, what="the results table")
        tables = [r[0] for r in self._conn.execute(
            "SELECT table_name FROM information_schema.tables WHERE table_schema = "
            "current_schema()")]  # fmt: skip
        if tables and not any(t.startswith("dualasm_") for t in tables):
            raise GraspDBError(
                f"--results {redact(url)}: a database of another application (tables "
                f"{sorted(tables)[:6]}); left untouched: pass another database"
            )
        cols = self._COLUMNS.format(real="DOUBLE PRECISION", int="BIGINT")
        with self._conn.conn.transaction():
            self._conn.execute("SELECT pg_advisory_xact_lock(?)", (0x44414252,))  # "DABR"
            self._conn.execute("CREATE TABLE IF NOT EXISTS dualasm_batch_results (batch TEXT "
                               f"NOT NULL, {cols}, PRIMARY KEY (batch, id))")  # fmt: skip

    def done(self) -> set[str]:
        q = f"SELECT id FROM {self._table}{self._where}"
        return {r[0] for r in self._conn.execute(q, self._key)}

    def record(self, task: BatchTask, result: TaskResult) -> None:
        values = (
            *self._key,
            task.id,
            task.source,
            json.dumps(task.variant, sort_keys=True),
            result.status,
            result.message,
            result.seconds,
            result.attempts,
            time.time(),
        )
        marks = ", ".join("?" * len(values))
        conflict = "(batch, id)" if self.pg else "(id)"
        sql = f"INSERT INTO {self._table} VALUES ({marks}) ON CONFLICT{conflict} DO NOTHING"
        if self.pg:  # one statement is one transaction; a lost connection is retried
            self._conn.execute(sql, values)
            return
        with self._conn:
            self._conn.execute("BEGIN IMMEDIATE")
            self._conn.execute(sql, values)

    def rows(self) -> list[dict]:
        names = ["id", "source", "variant", "status", "message", "seconds", "attempts",
                 "finished_at"]  # fmt: skip
        cur = self._conn.execute(
            f"SELECT {', '.join(names)} FROM {self._table}{self._where} ORDER BY id", self._key
        )
        return [dict(zip(names, r)) for r in cur.fetchall()]

    def check(self) -> None:
        """SQLite's integrity check; on PostgreSQL (which keeps the keys itself) that every
        row has a known status and a non-negative time."""
        if not self.pg:
            ok = self._conn.execute("PRAGMA integrity_check").fetchone()[0]
            if ok != "ok":
                raise RuntimeError(f"{self.location}: integrity check failed: {ok}")
            return
        bad = self._conn.execute(
            "SELECT count(*) FROM dualasm_batch_results WHERE batch = ? AND (seconds < 0 OR "
            "attempts < 1 OR status NOT IN ('success', 'infeasible', 'timeout', 'cancelled', "
            "'invalid_start', 'invalid_goal', 'failed'))", self._key).fetchone()[0]  # fmt: skip
        if bad:
            raise RuntimeError(f"results table: {bad} rows of batch {self.batch} are invalid")

    def close(self) -> None:
        self._conn.close()


# ---------------------------------------------------------------------------- running
def run_batch(
    inputs: list,
    out_dir: str | os.PathLike,
    *,
    workers: int | None = None,
    pictures: bool = False,
    grasp_db: str | None = None,
    progress: Callable[[dict], None] | None = None,
    ray: str | None = None,
    results: str | None = None,
) -> list[dict]:
    """Plan every task of ``inputs`` into ``out_dir`` on ``workers`` processes (default: the
    core count), or, with ``ray`` (a Ray address ``host:port``, or ``"auto"`` for a local Ray
    with ``workers`` CPUs), as Ray tasks on that cluster (``out_dir`` and the grasp DB must be
    reachable by its nodes at the same paths). Returns the results table's rows. Tasks
    recorded before are skipped. ``results``: where the results table lives (default
    ``out_dir/results.sqlite``; a PostgreSQL URL puts it on that server)."""
    from .grasps.db import check_location, default_location

    tasks = collect_tasks(inputs)
    # Resolved here: a Ray worker has its node's environment, not this process's.
    grasp_db = str(default_location() if grasp_db is None else grasp_db)
    check_location(grasp_db)  # a server that does not connect fails here, not per task
    out = Path(out_dir).absolute()
    out.mkdir(parents=True, exist_ok=True)
    engine = _RayEngine(ray, workers) if ray else None  # connects first: no work on a bad one
    table = ResultsTable(results or out / RESULTS, batch=str(out))
    try:
        todo = [t for t in tasks if t.id not in table.done()]
        run = engine.run if engine else _run
        run(todo, out, table, workers or os.cpu_count() or 1, pictures, grasp_db,
            progress or (lambda _: None), skipped=len(tasks) - len(todo))  # fmt: skip
        rows = [r for r in table.rows() if r["id"] in {t.id for t in tasks}]
        _write_csv(out / "results.csv", rows)
        write_summary_png(out / "summary.png", rows)
        return rows
    finally:
        table.close()


def _run(todo, out, table, workers, pictures, grasp_db, progress, skipped: int) -> None:
    attempts: Counter = Counter()
    pending = list(todo)
    tally = _Tally(len(todo), skipped)
    while pending:
        with cf.ProcessPoolExecutor(max_workers=min(workers, len(pending))) as pool:
            futures = {pool.submit(plan_one, t, str(out), pictures, grasp_db): t for t in pending}
            pending = []
            try:
                for fut in cf.as_completed(futures):
                    task = futures[fut]
                    attempts[task.id] += 1
                    try:
                        result = fut.result()
                    except cf.process.BrokenProcessPool:
                        if attempts[task.id] <= RETRIES:
                            pending.append(task)  # the pool is gone: rerun in a new one
                            continue
                        result = TaskResult(task.id, "failed", "its worker process died "
                                            f"({attempts[task.id]} attempts)", 0.0)  # fmt: skip
                    except Exception as e:  # a bug in one task must not end the batch
                        result = TaskResult(task.id, "failed", f"{type(e).__name__}: {e}", 0.0)
                    result = TaskResult(result.id, result.status, result.message,
                                        result.seconds, attempts[task.id])  # fmt: skip
                    tally.finish(task, result, table, progress)
            except KeyboardInterrupt:
                pool.shutdown(wait=False, cancel_futures=True)
                raise


class _RayEngine:
    """Each task a Ray task (retried once by Ray when its worker dies)."""

    def __init__(self, address: str, workers: int | None):
        try:
            import ray
        except ImportError:
            raise TaskError("--ray: Ray is not installed (pip install ray)") from None
        self.ray = ray
        try:
            if address == "auto":
                ray.init(num_cpus=workers or os.cpu_count(), include_dashboard=False,
                         log_to_driver=False)  # fmt: skip
            else:
                ray.init(address=address, log_to_driver=False)
        except Exception as e:  # ConnectionError, ValueError, RuntimeError from ray.init
            raise TaskError(f"--ray {address}: cannot connect to a Ray cluster ({e})") from None

    def run(self, todo, out, table, workers, pictures, grasp_db, progress, skipped: int):
        ray = self.ray
        remote = ray.remote(max_retries=RETRIES, num_cpus=1)(plan_one)
        # A window of tasks in flight, not the whole batch: each wait scans the refs it is
        # given, so 100,000 at once would make the driver quadratic (and hold them all).
        window = max(16, 4 * int(ray.cluster_resources().get("CPU", workers or 1)))
        queue = iter(todo)
        refs: dict = {}
        tally = _Tally(len(todo), skipped)
        try:
            for t in itertools.islice(queue, window):
                refs[remote.remote(t, str(out), pictures, grasp_db)] = t
            while refs:
                ready, _ = ray.wait(list(refs), num_returns=1)
                task = refs.pop(ready[0])
                for t in itertools.islice(queue, 1):
                    refs[remote.remote(t, str(out), pictures, grasp_db)] = t
                try:
                    result = ray.get(ready[0])
                except ray.exceptions.RayError as e:
                    result = TaskResult(task.id, "failed", _ray_reason(e), 0.0, 1 + RETRIES)
                tally.finish(task, result, table, progress)
        except KeyboardInterrupt:
            for ref in refs:
                ray.cancel(ref, force=True)
            raise
        finally:
            ray.shutdown()


def _ray_reason(e: Exception) -> str:
    """What failed in a Ray task: the task's own exception where Ray carries one (its
    RayTaskError's first line is only Ray's header), else Ray's error (a dead worker)."""
    cause = getattr(e, "cause", None)
    if isinstance(cause, Exception):
        return f"{type(cause).__name__}: {str(cause).strip()[:300]}"
    lines = [ln for ln in str(e).strip().splitlines() if ln.strip()]
    return f"{type(e).__name__}: {(lines[-1] if lines else '')[:300]}"


class _Tally:
    """Tasks done / failed / skipped of one run, for the progress records (both engines)."""

    def __init__(self, todo: int, skipped: int):
        self.counts = {"done": 0, "failed": 0, "skipped": skipped, "total": todo + skipped}
        self.t0 = time.monotonic()

    def finish(self, task: BatchTask, result: TaskResult, table, progress) -> None:
        """Record ``result`` (one transaction) and report it."""
        table.record(task, result)
        c = self.counts
        c["done" if result.status != "failed" else "failed"] += 1
        left = c["total"] - c["done"] - c["failed"] - c["skipped"]
        per_task = (time.monotonic() - self.t0) / max(c["done"] + c["failed"], 1)
        progress({"event": "task", "id": result.id, "status": result.status,
                  "seconds": result.seconds, **c, "remaining": left,
                  "eta_s": round(left * per_task, 1)})  # fmt: skip


def plan_one(task: BatchTask, out_dir: str, pictures: bool, grasp_db) -> TaskResult:
    """Plan one task in this (worker) process and save it into ``out_dir/<id>/``."""
    from .grasps.db import GraspDBError, is_url
    from .pipeline import plan

    t0 = time.perf_counter()
    parsed = task_from_dict(copy.deepcopy(task.data), Path(task.path))
    for wait in (*DB_RETRY_WAITS, None):
        try:
            result = plan(parsed, grasp_db=grasp_db)
            result.save(Path(out_dir) / task.id, pictures=pictures)
            break
        except TaskError as e:  # e.g. a placement that only the plan's checks refuse
            return TaskResult(task.id, "failed", str(e), time.perf_counter() - t0)
        except GraspDBError as e:
            # A shared server restarting: plan the task again (it is seeded) once it is back.
            if wait is None or not is_url(grasp_db) or "cannot connect" not in str(e):
                raise
            time.sleep(wait)
    return TaskResult(task.id, result.status.label, result.message, time.perf_counter() - t0)


# ---------------------------------------------------------------------------- summary
def summary(rows: list[dict]) -> dict:
    """Success rate, median plan time (s, of the tasks that finished) and the most common
    reasons (the message up to its first ':' detail) of the others."""
    n = len(rows)
    ok = [r for r in rows if r["status"] == "success"]
    reasons = Counter(_reason(r) for r in rows if r["status"] != "success")
    times = [r["seconds"] for r in rows if r["status"] != "failed"]
    return {
        "tasks": n,
        "success": len(ok),
        "success_rate": len(ok) / n if n else 0.0,
        "median_seconds": statistics.median(times) if times else 0.0,
        "reasons": reasons.most_common(5),
    }


def _reason(row: dict) -> str:
    text = f"{row['status']}: {row['message']}"
    parts = text.split(": ")
    return ": ".join(parts[:2])[:90]


def summary_text(rows: list[dict]) -> str:
    s = summary(rows)
    lines = [f"{s['success']} of {s['tasks']} planned ({100 * s['success_rate']:.0f} %), "
             f"median {s['median_seconds']:.2f} s a task"]  # fmt: skip
    lines += [f"  {count:>4} x {why}" for why, count in s["reasons"]]
    return "\n".join(lines)


def write_summary_png(path: Path, rows: list[dict]) -> Path:
    """summary.png: tasks per outcome as bars, with the success rate and median time."""
    from ._canvas import Page

    s = summary(rows)
    by_status = Counter(r["status"] for r in rows)
    order = [k for k in ("success", "infeasible", "timeout", "cancelled", "failed") if by_status[k]]
    reasons = s["reasons"]
    row_h, top = 30, 70
    page = Page(900, top + row_h * (len(order) + len(reasons) + 1) + 40)
    page.text(450, 14, f"Batch: {s['success']} of {s['tasks']} planned, median "
              f"{s['median_seconds']:.2f} s a task", size=19)  # fmt: skip
    hi = max(by_status.values(), default=1)
    colors = {"success": (0.2, 0.6, 0.3), "failed": (0.5, 0.5, 0.5)}
    for i, k in enumerate(order):
        y = top + i * row_h
        page.text(150, y + 10, k, size=14, anchor="rm")
        w = max(3.0, 600 * by_status[k] / hi)
        page.rectangle((160, y, 160 + w, y + 20), colors.get(k, (0.84, 0.15, 0.16)))
        page.text(170 + w, y + 10, str(by_status[k]), size=13, anchor="lm")
    y = top + row_h * (len(order) + 1)
    for why, count in reasons:
        page.text(40, y, f"{count} x {why}", size=12, anchor="lm", color=(0.25, 0.25, 0.25))
        y += row_h
    return page.save(path)


def _write_csv(path: Path, rows: list[dict]) -> None:
    tmp = path.with_suffix(".csv.tmp")
    names = ["id", "status", "seconds", "attempts", "message", "source", "variant"]
    with tmp.open("w", newline="", encoding="utf-8") as f:
        w = csv.DictWriter(f, fieldnames=names, extrasaction="ignore")
        w.writeheader()
        w.writerows(rows)
    os.replace(tmp, path)


def print_progress(record: dict, stream=sys.stderr) -> None:
    """One progress line: tasks done / failed / remaining and the time left."""
    print(f"batch: {record['done']} done, {record['failed']} failed, {record['remaining']} "
          f"left (~{record['eta_s']:.0f} s)  {record['id']}: {record['status']}",
          file=stream, flush=True)  # fmt: skip
