"""dualasm batch with its grasp DB and results table on a real PostgreSQL server (issue 17
item 4): the same results as the SQLite default, a server restart mid-batch survived, and a
URL that does not connect refused before any work."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest
from test_batch import sweep_file

from dualasm.batch import ResultsTable, run_batch
from dualasm.grasps import GraspDB

pytest.importorskip("psycopg")


def test_a_batch_on_postgres_survives_a_restart_and_matches_sqlite(tmp_path, postgres, pg_url):
    sweep = sweep_file(tmp_path, "[sweep]\nseed = [0, 1, 2]")
    restarted = []

    def progress(record):
        if record.get("event") == "task" and not restarted:
            postgres.restart(down_seconds=2.0)  # while the other worker plans
            restarted.append(record["id"])

    rows = run_batch([sweep], tmp_path / "pg", workers=2, grasp_db=pg_url, results=pg_url,
                     progress=progress)  # fmt: skip
    assert restarted and [r["status"] for r in rows] == ["success"] * 3, rows
    lite = run_batch([sweep], tmp_path / "lite", workers=2, grasp_db=str(tmp_path / "g.sqlite"))
    strip = lambda rs: [(r["id"], r["status"], r["message"], r["variant"]) for r in rs]  # noqa: E731
    assert strip(rows) == strip(lite)
    for r in rows:  # task by task, the same plans
        a = json.loads((tmp_path / "pg" / r["id"] / "plan.json").read_text())
        b = json.loads((tmp_path / "lite" / r["id"] / "plan.json").read_text())
        assert a["trajectory"] == b["trajectory"]
    table = ResultsTable(pg_url, batch=str((tmp_path / "pg").absolute()))
    try:
        table.check()
        assert sorted(table.done()) == [r["id"] for r in rows]
    finally:
        table.close()
    assert not (tmp_path / "pg" / "results.sqlite").exists()
    key = lambda i: (i.part_name, i.mesh_sha256, i.settings_sha256, i.n_grasps)  # noqa: E731
    with GraspDB(pg_url) as db, GraspDB(tmp_path / "g.sqlite") as lite_db:
        assert sorted(map(key, db.list())) == sorted(map(key, lite_db.list()))  # once each
        db.check()
    again = run_batch([sweep], tmp_path / "pg", workers=2, grasp_db=pg_url, results=pg_url)
    assert again == rows  # resumed: nothing replanned, nothing duplicated


@pytest.mark.parametrize("flag", ["--grasp-db", "--results"])
def test_a_url_that_does_not_connect_is_bad_input_before_any_work(tmp_path, flag):
    sweep = sweep_file(tmp_path, "[sweep]\nseed = [0]")
    r = subprocess.run(
        [sys.executable, "-m", "dualasm", "batch", str(sweep), "-o", str(tmp_path / "o"),
         flag, "postgresql://u:pw@127.0.0.1:9/x"],
        capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert r.returncode == 3, r.stderr[-2000:]
    assert "127.0.0.1:9/x: cannot connect" in r.stderr and "pw" not in r.stderr
    assert not any((tmp_path / "o").glob("*/plan.json"))


@pytest.mark.parametrize("flag", ["--grasp-db", "--results"])
def test_another_applications_database_is_bad_input_before_any_work(tmp_path, postgres, pg_url,
                                                                     flag):  # fmt: skip
    postgres.psql("CREATE TABLE orders (id int)", db=pg_url.rsplit("/", 1)[1])
    sweep = sweep_file(tmp_path, "[sweep]\nseed = [0]")
    r = subprocess.run(
        [sys.executable, "-m", "dualasm", "batch", str(sweep), "-o", str(tmp_path / "o"),
         flag, pg_url],
        capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert r.returncode == 3, r.stderr[-2000:]
    assert "another application" in r.stderr and "orders" in r.stderr
    assert not any((tmp_path / "o").glob("*/plan.json"))
    db = pg_url.rsplit("/", 1)[1]
    q = "SELECT string_agg(tablename, ',') FROM pg_tables WHERE schemaname = 'public'"
    assert postgres.psql(q, db=db).strip() == "orders"  # nothing created beside it
