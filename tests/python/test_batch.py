"""dualasm batch (issue 17): inputs and sweeps validated up front, a process pool whose
results equal single plans, resumable, loss-free when a worker is killed or Ctrl-C comes."""

from __future__ import annotations

import json
import os
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import pytest

import dualasm
from dualasm.batch import collect_tasks, run_batch
from dualasm.task import TaskError, bundled_tasks, task_from_dict, tomllib

PEG_HOLE = bundled_tasks()["peg_hole"]


def sweep_file(tmp_path, body: str, name: str = "sweep.toml") -> Path:
    p = tmp_path / name
    p.write_text(f'task = "{PEG_HOLE}"\n{body}\n')
    return p


def test_a_folder_gives_its_tasks_and_a_sweep_its_grid(tmp_path):
    tasks = collect_tasks([PEG_HOLE.parent.parent])
    assert [t.id for t in tasks] == sorted(bundled_tasks())
    sweep = sweep_file(tmp_path, '[sweep]\nseed = [0, 1]\n"search.level" = [0, 1]')
    grid = collect_tasks([sweep])
    assert len(grid) == 4 and len({t.id for t in grid}) == 4
    assert sorted((t.variant["seed"], t.variant["search.level"]) for t in grid) == [
        (0, 0), (0, 1), (1, 0), (1, 1)
    ]  # fmt: skip
    assert [t.id for t in collect_tasks([sweep])] == [t.id for t in grid]  # stable ids


@pytest.mark.parametrize(
    ("body", "message"),
    [
        ('[sweep]\n"search.levle" = [1]', r"search\.levle: unknown key \(did you mean 'level'"),
        ('[sweep]\n"nope.level" = [1]', r"sweep\.nope\.level: the task has no 'nope'"),
        ("[sweep]\nseed = []", r"sweep\.seed: expected a non-empty list"),
        ('[sweep]\n"search.level" = [1, 7]', r"search\.level"),
        ("extra = 1\n[sweep]\nseed = [0]", r"extra: unknown key"),
    ],
)
def test_a_bad_sweep_is_refused_before_any_work(tmp_path, body, message):
    with pytest.raises(TaskError, match=message):
        collect_tasks([sweep_file(tmp_path, body)])


def test_missing_inputs_are_refused(tmp_path):
    with pytest.raises(TaskError, match="no such task file or folder"):
        collect_tasks([tmp_path / "nope.toml"])
    (tmp_path / "empty").mkdir()
    with pytest.raises(TaskError, match="no task files"):
        collect_tasks([tmp_path / "empty"])


def test_the_pool_gives_the_plans_of_single_runs_and_resumes(tmp_path):
    sweep = sweep_file(tmp_path, "[sweep]\nseed = [0, 1]")
    db = tmp_path / "g.sqlite"
    rows = run_batch([sweep], tmp_path / "out", workers=2, grasp_db=str(db))
    assert [r["status"] for r in rows] == ["success", "success"], rows
    for r in rows:
        data = tomllib.loads(PEG_HOLE.read_text())
        data["seed"] = json.loads(r["variant"])["seed"]
        task = task_from_dict(data, PEG_HOLE)
        single = dualasm.plan(task, grasp_db=db).to_json(include_timings=False)
        batch = dualasm.Plan.load(tmp_path / "out" / r["id"]).to_json(include_timings=False)
        assert batch == single
    assert (tmp_path / "out" / "summary.png").stat().st_size > 1000
    assert (tmp_path / "out" / "results.csv").read_text().count("\n") == 3
    t0 = time.perf_counter()
    again = run_batch([sweep], tmp_path / "out", workers=2, grasp_db=str(db))
    assert again == rows and time.perf_counter() - t0 < 10  # nothing replanned


def _children(pid: int) -> list[int]:
    out = []
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                fields = (d / "stat").read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[1]) == pid:
                out.append(int(d.name))
    return out


def _batch_cli(tmp_path, *args):
    env = {**os.environ, "DUALASM_GRASP_DB": str(tmp_path / "g.sqlite")}
    return subprocess.Popen([sys.executable, "-m", "dualasm", "batch", *args, "--json"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env=env)  # fmt: skip


def _rows(out: Path) -> list[tuple]:
    with sqlite3.connect(out / "results.sqlite") as c:
        assert c.execute("PRAGMA integrity_check").fetchone()[0] == "ok"
        return c.execute("SELECT id, status, attempts FROM results ORDER BY id").fetchall()


def test_a_killed_worker_is_retried_and_nothing_is_lost(tmp_path):
    sweep = sweep_file(tmp_path, "[sweep]\nseed = [0, 1, 2]")
    out = tmp_path / "out"
    proc = _batch_cli(tmp_path, str(sweep), "-o", str(out), "--workers", "2")
    try:
        deadline = time.monotonic() + 120
        while not (workers := _children(proc.pid)) and time.monotonic() < deadline:
            time.sleep(0.05)
        time.sleep(1.0)  # inside a plan
        os.kill(max(workers), signal.SIGKILL)
        _, err = proc.communicate(timeout=600)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, err[-2000:]
    rows = _rows(out)
    assert len(rows) == 3 and {r[1] for r in rows} == {"success"}
    assert max(r[2] for r in rows) == 2  # the killed task's second attempt


def test_ctrl_c_keeps_what_finished_and_a_rerun_completes(tmp_path):
    sweep = sweep_file(tmp_path, "[sweep]\nseed = [0, 1, 2, 3]")
    out = tmp_path / "out"
    proc = _batch_cli(tmp_path, str(sweep), "-o", str(out), "--workers", "1")
    try:
        for line in proc.stderr:
            if line.startswith("{") and json.loads(line).get("event") == "task":
                proc.send_signal(signal.SIGINT)
                break
        proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130
    first = _rows(out)
    assert 1 <= len(first) < 4
    again = _batch_cli(tmp_path, str(sweep), "-o", str(out), "--workers", "2")
    _, err = again.communicate(timeout=600)
    assert again.returncode == 0, err[-2000:]
    rows = _rows(out)
    assert len(rows) == 4 and set(first) <= set(rows)  # no row lost, none twice


# ------------------------------------------------------------------------ Ray
@pytest.fixture(scope="module")
def ray_head(tmp_path_factory):
    """A real Ray head on 127.0.0.1 with 2 CPUs and its own token, stopped afterwards."""
    import secrets
    import socket

    ray_bin = Path(sys.executable).with_name("ray")
    if not ray_bin.exists():
        pytest.skip("ray is not installed")
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    env = {**os.environ, "RAY_AUTH_TOKEN": secrets.token_hex(16), "RAY_USAGE_STATS_ENABLED": "0"}
    tmp = tmp_path_factory.mktemp("ray")
    start = [str(ray_bin), "start", "--head", "--node-ip-address=127.0.0.1", f"--port={port}",
             "--num-cpus=2", "--include-dashboard=false", "--disable-usage-stats",
             f"--temp-dir={tmp}"]  # fmt: skip
    r = subprocess.run(start, env=env, capture_output=True, text=True, timeout=180)
    assert r.returncode == 0, r.stderr[-2000:]
    try:
        yield f"127.0.0.1:{port}", env
    finally:
        subprocess.run([str(ray_bin), "stop", "--force"], env=env, capture_output=True,
                       timeout=120)  # fmt: skip


def test_ray_tasks_give_the_results_of_the_pool(tmp_path, ray_head):
    address, env = ray_head
    # Seeded plans are equal whenever the work fits its budget: a wall-clock budget that binds
    # on a loaded machine (two tasks at once under Ray, one in the pool) cut the search's
    # candidates from 336 to 151 once. The budget is made roomy so it only caps.
    sweep = sweep_file(tmp_path, '[sweep]\nseed = [0, 1]\n"search.time_budget" = [300.0]')
    env = {**env, "DUALASM_GRASP_DB": str(tmp_path / "g.sqlite")}
    cmd = [sys.executable, "-m", "dualasm", "batch", str(sweep), "--json"]
    r = subprocess.run([*cmd, "-o", str(tmp_path / "ray"), "--ray", address], env=env,
                       capture_output=True, text=True, timeout=600)  # fmt: skip
    assert r.returncode == 0, r.stderr[-3000:]
    # The Ray workers (started with the head's environment) used the driver's grasp DB.
    from dualasm.grasps import GraspDB

    with GraspDB(tmp_path / "g.sqlite") as db:
        assert sorted({i.part_name for i in db.list()}) == ["block", "peg"]
    r = subprocess.run([*cmd, "-o", str(tmp_path / "pool"), "--workers", "1"], env=env,
                       capture_output=True, text=True, timeout=600)  # fmt: skip
    assert r.returncode == 0, r.stderr[-3000:]
    ray_rows, pool_rows = _rows(tmp_path / "ray"), _rows(tmp_path / "pool")
    assert [x[:2] for x in ray_rows] == [x[:2] for x in pool_rows]
    for task_id, _, _ in ray_rows:
        a = dualasm.Plan.load(tmp_path / "ray" / task_id).to_json(include_timings=False)
        b = dualasm.Plan.load(tmp_path / "pool" / task_id).to_json(include_timings=False)
        if a != b:  # name the first differing line, not two truncated blobs
            import difflib

            diff = list(difflib.unified_diff(a.splitlines(), b.splitlines(), lineterm="", n=2))
            raise AssertionError(f"{task_id}: ray and pool plans differ:\n" + "\n".join(diff[:40]))


def test_an_unreachable_ray_address_is_bad_input_before_any_work(tmp_path):
    sweep = sweep_file(tmp_path, "[sweep]\nseed = [0]")
    r = subprocess.run(
        [sys.executable, "-m", "dualasm", "batch", str(sweep), "-o", str(tmp_path / "o"),
         "--ray", "127.0.0.1:9"],
        capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert r.returncode == 3, r.stderr[-2000:]
    assert "--ray 127.0.0.1:9: cannot connect" in r.stderr
    assert not (tmp_path / "o" / "results.sqlite").exists()
