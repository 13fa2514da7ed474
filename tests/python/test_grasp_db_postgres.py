"""The grasp DB on a real PostgreSQL server (Debian's package, started by the `postgres`
fixture): the same sets, keys and checks as the SQLite file, planning a key once across
processes, refusal of another application's database, and a server restart survived."""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

import pytest
from test_grasp_db import MAKE, assert_same, make_part, make_set

from dualasm.grasps import GraspDB, GraspDBError, GraspPlannerSettings
from dualasm.grasps import db as dbmod
from dualasm.grasps.db_postgres import PostgresGraspDB, postgres_schema, redact

psycopg = pytest.importorskip("psycopg")


@pytest.fixture(scope="module")
def hand(tmp_path_factory):
    from test_grasp_db import make_hand

    return make_hand(tmp_path_factory.mktemp("hand"))


def test_same_sets_as_sqlite_bit_exact(pg_url, tmp_path, hand):
    part = make_part((0.05, 0.03, 0.02), "box")
    gs = make_set(part, hand, 500, seed=3)
    with GraspDB(pg_url) as pg, GraspDB(tmp_path / "g.sqlite") as lite:
        assert isinstance(pg, PostgresGraspDB)
        a, b = pg.put(gs, part=part, hand=hand), lite.put(gs, part=part, hand=hand)
        assert_same(pg.load(a), lite.load(b))
        assert_same(pg.load(a), gs)
        got = pg.get(part, hand=hand, settings=gs.settings)
        assert got.cached and got.set_id == a
        assert pg.get(part, hand=hand, settings=GraspPlannerSettings(seed=99)) is None
        assert [(r.part_name, r.n_grasps) for r in pg.list()] == [("box", 500)]
        pg.put(gs, part=part, hand=hand)  # the same key again replaces, never duplicates
        assert len(pg.list()) == 1
        assert pg.delete(part="box") == 1 and pg.list() == []
        pg.check()


def test_schema_is_sqlites_in_postgres_types(pg_url, hand):
    with GraspDB(pg_url) as pg:
        types = dict(pg._conn.execute(
            "SELECT table_name || '.' || column_name, data_type FROM information_schema.columns "
            "WHERE table_schema = current_schema()").fetchall())  # fmt: skip
        meta = dict(pg._conn.execute("SELECT key, value FROM dualasm_meta").fetchall())
        versions = pg._conn.execute("SELECT version FROM schema_migrations").fetchall()
    assert types["grasps.pose"] == "bytea" and types["grasps.width"] == "double precision"
    assert types["grasp_sets.n_grasps"] == "bigint"
    assert meta == {"application_id": str(dbmod.APPLICATION_ID),
                    "schema_version": str(dbmod.SCHEMA_VERSION)}  # fmt: skip
    assert versions == [(1,)]
    # Every SQLite column is there, and only those.
    import sqlite3

    lite = sqlite3.connect(":memory:")
    for stmt in dbmod.MIGRATIONS[0][2].split(";"):
        if stmt.strip():
            lite.execute(stmt)
    cols = {f"{t}.{c[1]}" for (t,) in lite.execute("SELECT name FROM sqlite_master WHERE "
            "type = 'table'") for c in lite.execute(f"PRAGMA table_info({t})")}  # fmt: skip
    assert cols == {k for k in types if not k.startswith(("dualasm_meta.", "schema_migrations."))}
    assert "REAL" not in postgres_schema(dbmod.MIGRATIONS[0][2])


def test_another_applications_database_is_refused_untouched(pg_url, postgres):
    db = pg_url.rsplit("/", 1)[1]
    postgres.psql("CREATE TABLE invoices (id int); INSERT INTO invoices VALUES (7)", db=db)
    with pytest.raises(GraspDBError, match="another application.*invoices"):
        GraspDB(pg_url)
    tables = postgres.psql("SELECT string_agg(tablename, ',') FROM pg_tables WHERE "
                           "schemaname = 'public'", db=db).strip()  # fmt: skip
    assert tables == "invoices"


def test_newer_schema_is_refused(pg_url):
    GraspDB(pg_url).close()
    with psycopg.connect(pg_url, autocommit=True) as c:
        c.execute("UPDATE dualasm_meta SET value = '99' WHERE key = 'schema_version'")
    with pytest.raises(GraspDBError, match="schema version 99 is newer"):
        GraspDB(pg_url)


def test_unreachable_server_is_a_clear_error_at_once(postgres):
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]  # nothing listens there once closed
    t0 = time.monotonic()
    with pytest.raises(GraspDBError, match=rf"127.0.0.1:{port}.*cannot connect"):
        GraspDB(f"postgresql://nobody:secret@127.0.0.1:{port}/x")
    assert time.monotonic() - t0 < 15
    with pytest.raises(GraspDBError) as e:
        GraspDB(f"postgresql://nobody:secret@127.0.0.1:{port}/x")
    assert "secret" not in str(e.value)  # the password is never printed
    assert redact("postgresql://u:pw@h:1/d") == "postgresql://u:***@h:1/d"


def test_integrity_check_finds_a_missing_row(pg_url, postgres, hand):
    part = make_part((0.05, 0.03, 0.02), "box")
    with GraspDB(pg_url) as pg:
        set_id = pg.put(make_set(part, hand, 20, seed=0), part=part, hand=hand)
        pg.check()
        postgres.psql(f"DELETE FROM grasps WHERE set_id = {set_id} AND rank = 4",
                      db=pg_url.rsplit("/", 1)[1])  # fmt: skip
        with pytest.raises(GraspDBError, match=f"grasp set {set_id} has 19 grasp rows"):
            pg.check()
        with pytest.raises(GraspDBError, match="19 grasp rows, expected 20"):
            pg.load(set_id)


def test_survives_a_server_restart(pg_url, postgres, hand):
    part = make_part((0.05, 0.03, 0.02), "box")
    with GraspDB(pg_url) as pg:
        a = pg.put(make_set(part, hand, 50, seed=0), part=part, hand=hand)
        postgres.restart(down_seconds=1.0)
        assert_same(pg.load(a), make_set(part, hand, 50, seed=0))  # reconnects
        postgres.restart()
        b = pg.put(make_set(part, hand, 60, seed=1), part=part, hand=hand)
        assert sorted(r.set_id for r in pg.list()) == sorted({a, b})
        pg.check()


PLAN_AT_ONCE = (
    MAKE
    + """
import sys, time
from pathlib import Path
from dualasm.grasps import GraspDB, GraspPlannerSettings
import dualasm.grasps.db as dbmod
go, give_up = Path(sys.argv[2]), time.monotonic() + 60
hand = Hand.from_json(sys.argv[3])
part = make_part((0.05, 0.03, 0.02), "shared")
import dualasm.grasps.planner as planner
real = planner.plan_grasps
def slow_plan(*a, **kw):  # long enough that every worker arrives while one plans
    time.sleep(1.0)
    return real(*a, **kw)
planner.plan_grasps = slow_plan
with GraspDB(sys.argv[1]) as db:
    while not go.exists():
        if time.monotonic() > give_up:
            sys.exit("no go file")
    gs = db.get_or_plan(part, hand=hand, settings=GraspPlannerSettings(seed=0))
    print("cached" if gs.cached else "planned", gs.set_id, len(gs))
"""
)


@pytest.mark.parametrize("backend", ["postgres", "sqlite"])
def test_eight_workers_plan_a_new_part_once(backend, request, tmp_path, hand):
    """Item 4 of issue 17: workers planning the same new part at once store one set; here
    one plans it and the seven others wait and load that set."""
    where = (
        request.getfixturevalue("pg_url") if backend == "postgres" else str(tmp_path / "g.sqlite")
    )
    GraspDB(where).close()  # the schema exists; what is raced for is the part
    go = tmp_path / "go"
    procs = [subprocess.Popen([sys.executable, "-c", PLAN_AT_ONCE, where, str(go),
                               str(hand.source)], stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True) for _ in range(8)]  # fmt: skip
    try:
        time.sleep(3.0)
        go.touch()
        outs = [p.communicate(timeout=180) for p in procs]
    finally:
        for p in procs:
            if p.poll() is None:
                p.kill()
                p.communicate()
    for p, (_, err) in zip(procs, outs):
        assert p.returncode == 0, err[-1500:]
    words = [out.split() for out, _ in outs]
    assert sorted(w[0] for w in words) == ["cached"] * 7 + ["planned"]
    assert len({w[1] for w in words}) == 1  # all got the one stored set
    with GraspDB(where) as db:
        assert len(db.list()) == 1
        db.check()


def test_env_var_selects_the_server(pg_url, monkeypatch, hand):
    monkeypatch.setenv(dbmod.ENV_VAR, pg_url)
    assert dbmod.default_location() == pg_url
    with GraspDB() as db:
        assert isinstance(db, PostgresGraspDB)
    dbmod.check_location(None)  # connects and checks: no error
    monkeypatch.setenv(dbmod.ENV_VAR, str(Path("/nonexistent-dir/g.sqlite")))
    assert dbmod.default_location() == Path("/nonexistent-dir/g.sqlite")


def test_an_opener_that_lists_tables_as_another_commits_the_schema_opens_it(postgres):
    """Openers of a new database race for its schema: one creates it in one transaction,
    the others see all of it or none. An opener whose first table listing came just before
    that commit, and a second listing just after, saw the schema's tables without its meta
    table and refused the database as another application's (bench/batch.py, 8 processes
    on a fresh database). Here the first listing is made to come before the commit."""
    url = postgres.create_database("race")
    PostgresGraspDB(url).close()  # the other opener, committed

    class ListedTooEarly(PostgresGraspDB):
        listings = 0

        def _tables(self):
            type(self).listings += 1
            return [] if type(self).listings == 1 else super()._tables()

    with ListedTooEarly(url) as db:
        assert db.list() == []
    assert ListedTooEarly.listings >= 2
