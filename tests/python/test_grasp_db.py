"""The grasp database: schema, bit-exact round trips, durability, concurrency, bad files.

These tests store synthetic grasp arrays (random but seeded) for real parts and a small
box-shaped hand, so they exercise storage only; planning is tested in test_grasps.py.
"""

from __future__ import annotations

import json
import os
import signal
import sqlite3
import subprocess
import sys
import textwrap
import time

import numpy as np
import pytest

import dualasm
from dualasm.grasps import GraspDB, GraspDBError, GraspPlannerSettings, GraspSet, GraspStatus
from dualasm.grasps import db as dbmod

# Shared by the tests and by the writer subprocesses (exec'd there).
MAKE = textwrap.dedent(
    '''
    import numpy as np, trimesh
    from pathlib import Path
    from dualasm.grasps import GraspPlannerSettings, GraspSet, GraspStatus, Hand, load_part

    def make_hand(folder):
        """A box palm and two box fingers, 85 mm jaw, in a hand.json under `folder`."""
        folder = Path(folder)
        folder.mkdir(parents=True, exist_ok=True)
        palm = trimesh.creation.box((0.06, 0.085, 0.07))
        palm.apply_translation((0, 0, -0.095))
        finger = trimesh.creation.box((0.027, 0.02, 0.08))
        finger.apply_translation((0, 0.01, -0.02))
        palm.export(folder / "palm.stl")
        finger.export(folder / "finger.stl")
        pieces = [
            {"name": "palm", "mesh": "palm.stl", "moves": 0},
            {"name": "finger_pos", "mesh": "finger.stl", "moves": 1},
            {"name": "finger_neg", "mesh": "finger.stl", "moves": -1, "rotate_z_180": True},
        ]
        desc = {"name": "test_box_hand", "unit": "m", "max_width": 0.085, "min_width": 0.0,
                "pieces": pieces, "pad": {"length": 0.0375, "width": 0.022}}
        (folder / "hand.json").write_text(__import__("json").dumps(desc))
        return Hand.from_json(folder / "hand.json")

    def make_set(part, hand, n, seed, settings=None):
        """A GraspSet for `part`/`hand` holding `n` seeded random grasps."""
        rng = np.random.default_rng(seed)
        settings = settings or GraspPlannerSettings(seed=seed)
        q = rng.normal(size=(n, 4))
        q /= np.linalg.norm(q, axis=1, keepdims=True)
        w, x, y, z = q.T
        R = np.stack([
            np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], -1),
            np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], -1),
            np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], -1),
        ], 1)
        T = np.tile(np.eye(4), (n, 1, 1))
        T[:, :3, :3] = R
        T[:, :3, 3] = rng.normal(scale=0.02, size=(n, 3))
        scores = np.sort(rng.random(n))[::-1]
        return GraspSet(
            part_name=part.name, mesh_sha256=part.mesh_sha256, unit=part.unit,
            hand_name=hand.name, hand_sha256=hand.params_sha256, settings=settings,
            status=GraspStatus.FOUND if n else GraspStatus.TOO_WIDE, message=f"{n} test grasps",
            poses=T, widths=rng.random(n) * 0.08, contacts=rng.normal(size=(n, 2, 3)),
            normals=rng.normal(size=(n, 2, 3)), scores=scores,
            score_terms=rng.random((n, 3)), facets=rng.integers(0, 50, (n, 2)),
            part_bounds=part.bounds, center_mass=part.center_mass, volume=part.volume,
            stats={"poses": n}, timings={"total": 0.01}, created_at=1.7e9 + seed,
        )

    def make_part(size, name):
        return load_part(trimesh.creation.box(size), name=name)
    '''
)
_ns: dict = {}
exec(MAKE, _ns)
make_hand, make_set, make_part = _ns["make_hand"], _ns["make_set"], _ns["make_part"]


@pytest.fixture(scope="module")
def hand(tmp_path_factory):
    return make_hand(tmp_path_factory.mktemp("hand"))


@pytest.fixture
def db(tmp_path):
    with GraspDB(tmp_path / "grasps.sqlite") as d:
        yield d


def assert_same(a: GraspSet, b: GraspSet) -> None:
    for k in GraspSet.ARRAYS:
        x, y = getattr(a, k), getattr(b, k)
        assert x.shape == y.shape, k
        assert x.dtype.kind == y.dtype.kind, k
        assert np.ascontiguousarray(x).tobytes() == np.ascontiguousarray(y).tobytes(), k
    assert a.settings == b.settings
    assert (a.status, a.message, a.mesh_sha256, a.hand_sha256) == (
        b.status,
        b.message,
        b.mesh_sha256,
        b.hand_sha256,
    )


def test_schema_has_real_types_version_and_wal(db):
    c = sqlite3.connect(db.path)
    assert c.execute("PRAGMA user_version").fetchone()[0] == dbmod.SCHEMA_VERSION
    assert c.execute("PRAGMA application_id").fetchone()[0] == dbmod.APPLICATION_ID
    assert c.execute("PRAGMA journal_mode").fetchone()[0] == "wal"
    assert c.execute("SELECT version FROM schema_migrations").fetchall() == [(1,)]
    cols = {r[1]: r[2] for r in c.execute("PRAGMA table_info(grasps)")}
    assert cols["pose"] == "BLOB" and cols["width"] == "REAL" and cols["rank"] == "INTEGER"
    assert {r[1]: r[2] for r in c.execute("PRAGMA table_info(parts)")}["bbox"] == "BLOB"
    c.close()


def test_round_trip_is_bit_exact_and_fast(db, hand):
    part = make_part((0.05, 0.03, 0.02), "box")
    gs = make_set(part, hand, 2000, seed=1)
    set_id = db.put(gs, part=part, hand=hand)
    back = db.load(set_id)
    assert back.cached and back.set_id == set_id and len(back) == 2000
    assert_same(gs, back)
    # Stored as 16 float64 per pose, not text.
    blob, kind = db._conn.execute(
        "SELECT pose, typeof(width) FROM grasps WHERE set_id = ? AND rank = 7", (set_id,)
    ).fetchone()
    assert len(blob) == 128 and kind == "real"
    assert np.frombuffer(blob, "<f8").reshape(4, 4).tobytes() == gs.poses[7].tobytes()
    # Loading is two queries whatever the set's size (the 10 ms target itself is measured
    # by bench/grasps.py, not asserted here: a shared CI machine makes timings noisy).
    statements = []
    db._conn.set_trace_callback(statements.append)
    try:
        db.load(set_id)
    finally:
        db._conn.set_trace_callback(None)
    assert len([q for q in statements if q.lstrip().upper().startswith("SELECT")]) == 2


def test_lookup_key_is_mesh_hand_and_settings(db, hand):
    part = make_part((0.05, 0.03, 0.02), "box")
    gs = make_set(part, hand, 10, seed=0, settings=GraspPlannerSettings())
    db.put(gs, part=part, hand=hand)
    assert db.get(part, hand=hand, settings=GraspPlannerSettings()) is not None
    assert db.get(part, hand=hand, settings=GraspPlannerSettings(seed=1)) is None
    assert db.get(part, hand=hand, settings=GraspPlannerSettings(spacing=0.011)) is None
    other = make_part((0.05, 0.03, 0.021), "box")  # a changed mesh
    assert db.get(other, hand=hand) is None
    # Writing the same key again replaces the set.
    db.put(make_set(part, hand, 5, seed=0, settings=GraspPlannerSettings()), part=part, hand=hand)
    assert [r.n_grasps for r in db.list()] == [5]


def test_list_delete_export(db, hand, tmp_path):
    a, b = make_part((0.05, 0.03, 0.02), "a"), make_part((0.04, 0.03, 0.02), "b")
    ia = db.put(make_set(a, hand, 30, seed=1), part=a, hand=hand)
    ib = db.put(make_set(b, hand, 0, seed=2), part=b, hand=hand)
    rows = db.list()
    assert [(r.set_id, r.part_name, r.n_grasps) for r in rows] == [(ia, "a", 30), (ib, "b", 0)]
    assert db.load(ib).status == GraspStatus.TOO_WIDE and len(db.load(ib)) == 0

    js = json.loads(db.export(tmp_path / "out.json").read_text())
    assert [s["set_id"] for s in js["sets"]] == [ia, ib]
    assert np.array(js["sets"][0]["poses"]).tobytes() == db.load(ia).poses.tobytes()
    npz = np.load(db.export(tmp_path / "out.npz", set_ids=[ia]))
    assert npz[f"set{ia}/poses"].tobytes() == db.load(ia).poses.tobytes()
    assert json.loads(str(npz[f"set{ia}/meta"]))["part_name"] == "a"
    with pytest.raises(dualasm.InputError, match=r"\.json or \.npz"):
        db.export(tmp_path / "out.csv")

    assert db.delete(part="a") == 1
    assert [r.set_id for r in db.list()] == [ib]
    assert (
        db._conn.execute("SELECT count(*) FROM grasps WHERE set_id = ?", (ia,)).fetchone()[0] == 0
    )
    assert db.delete(mesh_sha256=b.mesh_sha256[:12]) == 1
    assert db.list() == []
    assert db._conn.execute("SELECT count(*) FROM parts").fetchone()[0] == 0
    with pytest.raises(dualasm.InputError, match="needs set_id"):
        db.delete()
    with pytest.raises(dualasm.InputError, match="no grasp set with id 99"):
        db.load(99)


def test_default_path_env_and_cache_dir(monkeypatch, tmp_path):
    monkeypatch.delenv(dbmod.ENV_VAR, raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    assert dbmod.default_path() == tmp_path / "cache" / "dualasm" / "grasps.sqlite"
    monkeypatch.delenv("XDG_CACHE_HOME")
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    assert dbmod.default_path() == tmp_path / "home" / ".cache" / "dualasm" / "grasps.sqlite"
    monkeypatch.setenv(dbmod.ENV_VAR, str(tmp_path / "env.sqlite"))
    with GraspDB() as d:
        assert d.path == tmp_path / "env.sqlite"
    assert (tmp_path / "env.sqlite").is_file()


# ------------------------------------------------------------------------ bad files
def test_non_sqlite_file_is_refused_and_left_alone(tmp_path):
    p = tmp_path / "notes.sqlite"
    p.write_bytes(b"these are my notes, not a database\n" * 10)
    before = p.read_bytes()
    with pytest.raises(GraspDBError, match="not an SQLite file") as e:
        GraspDB(p)
    assert isinstance(e.value, dualasm.InputError) and isinstance(e.value, ValueError)
    assert dualasm.GraspDBError is GraspDBError
    assert p.read_bytes() == before
    assert not (tmp_path / "notes.sqlite-wal").exists()


def test_foreign_sqlite_and_newer_schema_are_refused(tmp_path):
    p = tmp_path / "other.sqlite"
    c = sqlite3.connect(p)
    c.execute("CREATE TABLE customers (id INTEGER PRIMARY KEY, name TEXT)")
    c.commit()
    c.close()
    before = p.read_bytes()
    with pytest.raises(GraspDBError, match="another application.*customers"):
        GraspDB(p)
    assert p.read_bytes() == before

    q = tmp_path / "newer.sqlite"
    GraspDB(q).close()
    c = sqlite3.connect(q)
    c.execute(f"PRAGMA user_version = {dbmod.SCHEMA_VERSION + 1}")
    c.commit()
    c.close()
    with pytest.raises(GraspDBError, match="newer than this dualasm"):
        GraspDB(q)


def test_corrupt_database_gives_a_clear_error(tmp_path, hand):
    p = tmp_path / "g.sqlite"
    part = make_part((0.05, 0.03, 0.02), "box")
    with GraspDB(p) as d:
        d.put(make_set(part, hand, 500, seed=3), part=part, hand=hand)
        d._conn.execute("PRAGMA wal_checkpoint(TRUNCATE)")
    raw = bytearray(p.read_bytes())
    raw[100:] = b"\xa5" * (len(raw) - 100)  # keep the SQLite header, trash every page
    p.write_bytes(bytes(raw))
    with pytest.raises(GraspDBError, match="not a usable grasp database|malformed"):
        with GraspDB(p) as d:
            d.list()
            d.check()


def test_empty_file_becomes_a_database(tmp_path):
    p = tmp_path / "empty.sqlite"
    p.touch()
    with GraspDB(p) as d:
        assert d.list() == []


# ------------------------------------------------------------------------ processes
WRITER = """
import sys, time
exec(open(sys.argv[1]).read())
from dualasm.grasps import db as dbmod
path, hand_dir, mode = sys.argv[2], sys.argv[3], sys.argv[4]
hand = Hand.from_json(Path(hand_dir) / "hand.json")
if mode == "kill":
    part = make_part((0.05, 0.03, 0.02), "victim")
    gs = make_set(part, hand, 20000, seed=7)
    rows = dbmod._grasp_rows
    def slow(*a):
        for i, r in enumerate(rows(*a)):
            if i == 10000:
                print("MIDWAY", flush=True)
                time.sleep(120)
            yield r
    dbmod._grasp_rows = slow
    db = dbmod.GraspDB(path)
    db._conn.execute("PRAGMA cache_size = 8")  # spill pages into the WAL mid-transaction
    db.put(gs, part=part, hand=hand)
else:
    size = float(mode)
    part = make_part((size, 0.03, 0.02), f"part{mode}")
    go = Path(path + ".go")
    while not go.exists():
        time.sleep(0.01)
    db = dbmod.GraspDB(path, timeout=60)
    for seed in range(3):
        db.put(make_set(part, hand, 6000, seed=seed), part=part, hand=hand)
    print("DONE", flush=True)
"""


def _spawn(tmp_path, *args):
    (tmp_path / "make.py").write_text(MAKE)
    (tmp_path / "writer.py").write_text(WRITER)
    env = {**os.environ, "PYTHONWARNINGS": "error"}
    return subprocess.Popen(
        [sys.executable, str(tmp_path / "writer.py"), str(tmp_path / "make.py"), *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
    )


def test_sigkill_mid_write_leaves_a_valid_db_without_the_set(tmp_path, hand):
    p = tmp_path / "g.sqlite"
    keep = make_part((0.04, 0.03, 0.02), "keeper")
    with GraspDB(p) as d:
        kept_id = d.put(make_set(keep, hand, 100, seed=5), part=keep, hand=hand)
    hand_dir = os.path.dirname(hand.source)
    proc = _spawn(tmp_path, str(p), hand_dir, "kill")
    try:
        line = proc.stdout.readline()
        assert line.strip() == "MIDWAY", proc.stderr.read()
        wal = tmp_path / "g.sqlite-wal"
        assert wal.stat().st_size > 64 * 1024  # uncommitted pages really reached the disk
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=30)
        proc.stdout.close()
        proc.stderr.close()
    assert proc.returncode == -signal.SIGKILL
    with GraspDB(p) as d:
        d.check()
        assert [r.part_name for r in d.list()] == ["keeper"]
        assert_same(d.load(kept_id), make_set(keep, hand, 100, seed=5))
        assert d._conn.execute("SELECT count(*) FROM grasps").fetchone()[0] == 100


def test_two_concurrent_writers_both_land(tmp_path, hand):
    p = tmp_path / "g.sqlite"
    hand_dir = os.path.dirname(hand.source)
    procs = [_spawn(tmp_path, str(p), hand_dir, size) for size in ("0.05", "0.06")]
    time.sleep(0.5)
    (tmp_path / "g.sqlite.go").touch()
    try:
        results = [proc.communicate(timeout=120) for proc in procs]
    finally:
        for proc in procs:  # a failed assertion must not leave a writer running
            if proc.poll() is None:
                proc.kill()
                proc.communicate()
    for proc, (out, err) in zip(procs, results):
        assert proc.returncode == 0, err
        assert out.strip() == "DONE"
    with GraspDB(p) as d:
        d.check()
        rows = d.list()
        assert sorted((r.part_name, r.n_grasps) for r in rows) == sorted(
            [(f"part{s}", 6000) for s in ("0.05", "0.06") for _ in range(3)]
        )
        for s in ("0.05", "0.06"):
            part = make_part((float(s), 0.03, 0.02), f"part{s}")
            for seed in range(3):
                settings = GraspPlannerSettings(seed=seed)
                got = d.get(part, hand=hand, settings=settings)
                assert_same(got, make_set(part, hand, 6000, seed=seed))


OPEN_AT_ONCE = """
import sys, time
from pathlib import Path
from dualasm.grasps import GraspDB
go, give_up = Path(sys.argv[1] + ".go"), time.monotonic() + 60
while not go.exists():
    if time.monotonic() > give_up:
        sys.exit("no go file")
GraspDB(sys.argv[1]).close()
print("ok")
"""


def test_processes_opening_a_new_db_at_once_all_succeed(tmp_path):
    """Creating the file races for the switch to WAL and for the schema: each opener must
    wait for the others, not see a half-made DB as a foreign one or give up as locked."""
    for round_ in range(3):
        path = tmp_path / f"g{round_}.sqlite"
        procs = [
            subprocess.Popen([sys.executable, "-c", OPEN_AT_ONCE, str(path)],
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
            for _ in range(4)
        ]  # fmt: skip
        try:
            time.sleep(0.8)  # all four are spinning on the go file by now
            path.with_name(path.name + ".go").touch()
            results = [proc.communicate(timeout=60) for proc in procs]
        finally:
            for proc in procs:  # never leave one spinning
                if proc.poll() is None:
                    proc.kill()
                    proc.communicate()
        for proc, (out, err) in zip(procs, results):
            assert proc.returncode == 0 and out.strip() == "ok", err[-800:]
        with GraspDB(path) as d:
            d.check()


def test_opening_the_db_again_keeps_this_process_locks(tmp_path, hand):
    """SQLite's locks are POSIX locks, dropped when the process closes any descriptor of
    the file. A second GraspDB of a file this process holds open (a batch worker's next task)
    read its header with Python's open/close, so another process closing its connection
    believed it was the last one, checkpointed and deleted the write-ahead log under this
    one: a corrupt DB (seen under Ray). The -wal file must outlive that other process."""
    p = tmp_path / "g.sqlite"
    part = make_part((0.05, 0.03, 0.02), "box")
    a = GraspDB(p)
    try:
        a.put(make_set(part, hand, 10, seed=0), part=part, hand=hand)
        GraspDB(p).close()  # the same file again in this process
        other = subprocess.run(
            [sys.executable, "-c", "import sys; from dualasm.grasps import GraspDB\n"
             "db = GraspDB(sys.argv[1]); db.list(); db.close()", str(p)],
            capture_output=True, text=True, timeout=120,
        )  # fmt: skip
        assert other.returncode == 0, other.stderr[-1500:]
        assert (tmp_path / "g.sqlite-wal").exists(), "another process thought it was the last"
        assert len(a.list()) == 1
    finally:
        a.close()
    with GraspDB(p) as d:
        d.check()
