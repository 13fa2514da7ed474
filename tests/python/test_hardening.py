"""Bad input found by the sweep of issue 14: typed errors naming the file, field and value,
at once, instead of a hang, a raw ValueError, a misleading message or a half-written folder.

Items: 9 (non-regular grasp DB files), 14 (corrupt grasp DB rows), 17 (``grasps show -o DIR``,
read-only grasp DBs), 10 (``view --port/--host``), 12 + 13 (output folders), 16 (seeds, NUL
bytes, folders and FIFOs given as files).
"""

from __future__ import annotations

import contextlib
import importlib
import json
import os
import signal
import sqlite3
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pytest
import trimesh

import dualasm
from dualasm.cli import EXIT_BAD_INPUT, main
from dualasm.grasps import GraspDB, GraspDBError, GraspPlannerSettings, GraspSet, GraspStatus
from dualasm.grasps.part import load_part
from dualasm.plan import Plan
from dualasm.task import TaskError, bundled_tasks, task_from_dict, tomllib

PEG_HOLE = bundled_tasks()["peg_hole"]
PEG = PEG_HOLE.parent / "peg.stl"
ROOT = os.geteuid() == 0


@contextlib.contextmanager
def deadline(seconds: float):
    """Fail (instead of hanging the suite) when the block takes longer than ``seconds``:
    SIGALRM interrupts a blocking open() of a FIFO, and the core's long calls."""

    def expired(signum, frame):
        raise TimeoutError(f"took longer than {seconds} s (blocked?)")

    old = signal.signal(signal.SIGALRM, expired)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)


def run_main(argv, capsys, seconds: float = 30.0):
    """``dualasm.cli.main(argv)`` under a deadline: (exit code, stdout, stderr, seconds)."""
    t0 = time.monotonic()
    with deadline(seconds):
        rc = main([str(a) for a in argv])
    out = capsys.readouterr()
    return rc, out.out, out.err, time.monotonic() - t0


def run_cli(*args, timeout: float = 60.0, env=None):
    """``python -m dualasm ARGS`` in a subprocess (killed after ``timeout`` s)."""
    env = {**os.environ, **(env or {})}
    return subprocess.run(
        [sys.executable, "-m", "dualasm", *map(str, args)], capture_output=True, text=True,
        timeout=timeout, env=env,
    )  # fmt: skip


@pytest.fixture(scope="module")
def hand():
    return dualasm.Hand.robotiq_2f85()


@pytest.fixture()
def box_stl(tmp_path) -> Path:
    path = tmp_path / "box.stl"
    trimesh.creation.box((0.04, 0.03, 0.02)).export(path)
    return path


def synthetic_set(part, hand, n: int = 3, settings=None) -> GraspSet:
    """A GraspSet of ``n`` seeded grasps for ``part`` / ``hand`` (storage only, no planning)."""
    rng = np.random.default_rng(7)
    T = np.tile(np.eye(4), (n, 1, 1))
    T[:, :3, 3] = rng.normal(scale=0.01, size=(n, 3))
    return GraspSet(
        part_name=part.name, mesh_sha256=part.mesh_sha256, unit=part.unit,
        hand_name=hand.name, hand_sha256=hand.params_sha256,
        settings=settings or GraspPlannerSettings(), status=GraspStatus.FOUND,
        message=f"{n} test grasps", poses=T, widths=rng.random(n) * 0.03,
        contacts=rng.normal(size=(n, 2, 3)), normals=rng.normal(size=(n, 2, 3)),
        scores=np.sort(rng.random(n))[::-1], score_terms=rng.random((n, 3)),
        facets=rng.integers(0, 12, (n, 2)), part_bounds=part.bounds,
        center_mass=part.center_mass, volume=part.volume, stats={"poses": n},
        timings={"total": 0.01}, created_at=1.7e9,
    )  # fmt: skip


@pytest.fixture()
def stored(tmp_path, box_stl, hand):
    """A grasp DB holding one good set for box.stl: (db path, set id, part)."""
    part = load_part(box_stl)
    path = tmp_path / "grasps.sqlite"
    with GraspDB(path) as db:
        set_id = db.put(synthetic_set(part, hand), part=part, hand=hand)
    return path, set_id, part


# ----------------------------------------------------------- item 9: non-regular DB files
@pytest.fixture()
def fifo(tmp_path) -> Path:
    path = tmp_path / "grasps.fifo"
    os.mkfifo(path)
    return path


@pytest.mark.parametrize(
    "kind, expected",
    [
        ("fifo", "is a FIFO, not a file"),
        ("dir", "is a directory, not a file"),
        ("/dev/zero", "is a character device, not a file"),
        ("/dev/null", "is a character device, not a file"),
        ("under_file", "a parent of it is not a directory"),
    ],
)
def test_grasp_db_rejects_a_non_regular_file_at_once(kind, expected, fifo, tmp_path):
    path = {
        "fifo": fifo,
        "dir": tmp_path,
        "under_file": fifo.with_name("a_file") / "grasps.sqlite",
    }.get(kind, Path(kind))
    (tmp_path / "a_file").write_text("x")
    with deadline(10), pytest.raises(GraspDBError, match=expected) as e:
        GraspDB(path)
    assert str(path) in str(e.value)


def test_grasps_list_with_a_fifo_db_exits_3_naming_it(fifo, capsys):
    rc, _, err, dt = run_main(["grasps", "list", "--db", fifo], capsys, seconds=10)
    assert rc == EXIT_BAD_INPUT and dt < 10
    assert f"{fifo} is a FIFO, not a file" in err


def test_plan_with_a_fifo_grasp_db_exits_3_before_planning(fifo, tmp_path, capsys):
    out = tmp_path / "out"
    argv = ["plan", PEG_HOLE, "-o", out, "--grasp-db", fifo, "--quiet", "--no-pictures"]
    rc, _, err, dt = run_main(argv, capsys, seconds=20)
    assert rc == EXIT_BAD_INPUT and dt < 20
    assert "--grasp-db" in err and "is a FIFO, not a file" in err
    assert not out.exists()


# ----------------------------------------------------------- item 14: corrupt DB rows
CORRUPTIONS = {
    "short pose BLOB": (
        "UPDATE grasps SET pose = X'0000803F' WHERE set_id = :id AND rank = 1",
        r"field grasps\.pose \(grasp rank 1\) is a 4-byte BLOB, expected a 128-byte BLOB",
    ),
    "text where a BLOB belongs": (
        "UPDATE grasps SET contacts = 'not bytes' WHERE set_id = :id AND rank = 0",
        r"field grasps\.contacts \(grasp rank 0\) is text 'not bytes', expected a 48-byte",
    ),
    "text in a REAL column": (
        "UPDATE grasps SET width = 'wide' WHERE set_id = :id AND rank = 2",
        r"field grasps\.width \(grasp rank 2\) is text 'wide', expected a number",
    ),
    "unknown status": (
        "UPDATE grasp_sets SET status = 'bogus' WHERE id = :id",
        r"field grasp_sets\.status is 'bogus', expected one of 'found'",
    ),
    "settings not JSON": (
        "UPDATE grasp_sets SET settings_json = '{not json' WHERE id = :id",
        r"field grasp_sets\.settings_json is not valid JSON",
    ),
    "settings with an unknown key": (
        "UPDATE grasp_sets SET settings_json = '{\"bogus\": 1}' WHERE id = :id",
        r"field grasp_sets\.settings_json holds unusable settings .*bogus",
    ),
    "stats not an object": (
        "UPDATE grasp_sets SET stats_json = '[1, 2]' WHERE id = :id",
        r"field grasp_sets\.stats_json is JSON list, expected a JSON object",
    ),
    "short bbox": (
        "UPDATE parts SET bbox = X'00000000' WHERE id = "
        "(SELECT part_id FROM grasp_sets WHERE id = :id)",
        r"field parts\.bbox is a 4-byte BLOB, expected a 48-byte BLOB \(6 float64\)",
    ),
    "short centre of mass": (
        "UPDATE parts SET center_mass = X'00' WHERE id = "
        "(SELECT part_id FROM grasp_sets WHERE id = :id)",
        r"field parts\.center_mass is a 1-byte BLOB, expected a 24-byte BLOB",
    ),
}


@pytest.mark.parametrize("what", list(CORRUPTIONS))
def test_a_corrupt_row_is_a_grasp_db_error_naming_file_set_and_field(what, stored, hand):
    path, set_id, part = stored
    sql, expected = CORRUPTIONS[what]
    c = sqlite3.connect(path)
    with c:
        assert c.execute(sql, {"id": set_id}).rowcount == 1
    c.close()
    with GraspDB(path) as db:
        for load in (lambda: db.load(set_id), lambda: db.get(part, hand=hand)):
            with pytest.raises(GraspDBError, match=expected) as e:
                load()
            assert str(path) in str(e.value) and f"grasp set {set_id}" in str(e.value)


def test_an_intact_set_still_loads_bit_exactly(stored, hand):
    path, set_id, part = stored
    with GraspDB(path) as db:
        back = db.load(set_id)
    gs = synthetic_set(part, hand)
    for k in GraspSet.ARRAYS:
        assert np.asarray(getattr(back, k)).tobytes() == np.asarray(getattr(gs, k)).tobytes(), k


# ----------------------------------------------------------- item 17: grasps show -o DIR
def test_grasps_show_into_an_existing_folder_writes_part_png_there(stored, box_stl, capsys):
    db, _, _ = stored
    folder = box_stl.parent / "pictures"
    folder.mkdir()
    rc, out, _, _ = run_main(["grasps", "show", box_stl, "-o", folder, "--db", db], capsys)
    assert rc == 0
    png = folder / "box.png"
    assert png.is_file() and png.read_bytes()[:4] == b"\x89PNG"
    assert not folder.with_name("pictures.png").exists()
    assert f"drawn in {png}" in out


def test_grasps_show_prints_the_path_it_really_wrote(stored, box_stl, capsys):
    db, _, _ = stored
    stem = box_stl.parent / "picture"
    rc, out, _, _ = run_main(["grasps", "show", box_stl, "-o", stem, "--db", db], capsys)
    assert rc == 0 and f"drawn in {stem}.png" in out and stem.with_suffix(".png").is_file()
    rc, _, err, _ = run_main(
        ["grasps", "show", box_stl, "-o", stem.with_suffix(".txt"), "--db", db], capsys
    )
    assert rc == EXIT_BAD_INPUT and "expected a .png file or an existing folder" in err


# ----------------------------------------------------------- item 17: read-only grasp DB
def _deny_writes(monkeypatch, *paths: Path) -> None:
    """os.access says "not writable" for ``paths`` (as it would for a non-root user on a
    file of mode 0444 in a folder of mode 0555)."""
    real = os.access
    denied = {str(p) for p in paths}

    def access(path, mode, *a, **kw):
        if mode & os.W_OK and str(path) in denied:
            return False
        return real(path, mode, *a, **kw)

    monkeypatch.setattr(os, "access", access)


def _readonly_checks(path: Path, part, hand) -> dict:
    """What a process that cannot write ``path`` sees: list/load/get work, writes fail."""
    found = {}
    with GraspDB(path) as db:
        found["readonly"] = db.readonly
        found["list"] = [r.set_id for r in db.list()]
        found["load"] = len(db.load(found["list"][0]))
        gs = db.get(part, hand=hand)
        found["get"] = None if gs is None else len(gs)
        for name, write in [
            ("put", lambda: db.put(synthetic_set(part, hand), part=part, hand=hand)),
            ("delete", lambda: db.delete(set_id=found["list"][0])),
        ]:
            try:
                write()
                found[name] = "written"
            except GraspDBError as e:
                found[name] = str(e)
    return found


def _assert_readonly(found: dict, path: Path) -> None:
    assert found["readonly"] is True
    assert len(found["list"]) == 1 and found["load"] == 3 and found["get"] == 3
    for name in ("put", "delete"):
        assert f"{path} is read-only" in found[name], found[name]


def test_a_read_only_grasp_db_is_read_and_refuses_writes(stored, hand, monkeypatch, capsys):
    path, set_id, part = stored
    _deny_writes(monkeypatch, path, path.parent)
    found = _readonly_checks(path, part, hand)
    _assert_readonly(found, path)
    rc, out, _, _ = run_main(["grasps", "list", "--db", path], capsys)
    assert rc == 0 and f"{path}: 1 grasp sets" in out
    rc, _, err, _ = run_main(["grasps", "delete", "--id", set_id, "--db", path], capsys)
    assert rc == EXIT_BAD_INPUT and "is read-only" in err
    monkeypatch.undo()
    with GraspDB(path) as db:  # nothing was deleted
        assert [r.set_id for r in db.list()] == [set_id]


def test_readonly_true_opens_a_writable_file_read_only(stored, hand):
    path, set_id, part = stored
    with GraspDB(path, readonly=True) as db:
        assert db.readonly and len(db.load(set_id)) == 3
        with pytest.raises(GraspDBError, match="read-only .*opened with readonly=True"):
            db.put(synthetic_set(part, hand), part=part, hand=hand)


def test_a_db_in_a_read_only_folder_really_opens(hand, box_stl):
    """Mode 0444 in a folder of mode 0555: SQLite cannot create the -shm file there, so a
    plain read-only open fails; dualasm must still read it. Root ignores permissions, so
    there the checks run in a forked child that drops to the user nobody."""
    base = Path(tempfile.mkdtemp(prefix="dualasm-ro-", dir="/tmp"))
    try:
        os.chmod(base, 0o755)
        folder = base / "ro"
        folder.mkdir()
        mesh = folder / "box.stl"
        mesh.write_bytes(box_stl.read_bytes())
        part = load_part(mesh)
        path = folder / "grasps.sqlite"
        with GraspDB(path) as db:
            db.put(synthetic_set(part, hand), part=part, hand=hand)
        assert not Path(f"{path}-wal").exists()  # closed cleanly: checkpointed
        os.chmod(mesh, 0o444)
        os.chmod(path, 0o444)
        os.chmod(folder, 0o555)
        if not ROOT:
            _assert_readonly(_readonly_checks(path, part, hand), path)
            return
        r, w = os.pipe()
        pid = os.fork()
        if pid == 0:  # the child: never returns into pytest
            code = 0
            try:
                os.close(r)
                os.setgid(65534)
                os.setuid(65534)
                result = _readonly_checks(path, part, hand)
            except BaseException as e:
                result, code = {"error": f"{type(e).__name__}: {e}"}, 1
            with os.fdopen(w, "w") as f:
                f.write(json.dumps(result))
            os._exit(code)
        os.close(w)
        with os.fdopen(r) as f:
            text = f.read()
        os.waitpid(pid, 0)
        found = json.loads(text)
        assert "error" not in found, found["error"]
        _assert_readonly(found, path)
    finally:
        for p in (base / "ro", base / "ro" / "grasps.sqlite", base / "ro" / "box.stl"):
            with contextlib.suppress(OSError):
                os.chmod(p, 0o755)
        import shutil

        shutil.rmtree(base, ignore_errors=True)


# ----------------------------------------------------------- item 10: view --port / --host
@pytest.fixture()
def plan_file(plan, tmp_path) -> Path:
    plan.save(tmp_path / "saved", pictures=False)
    return tmp_path / "saved" / "plan.json"


@pytest.mark.parametrize(
    "args, expected",
    [
        (["--port", "70000"], "--port 70000: expected a port number in 1..65535"),
        (["--port", "-1"], "--port -1: expected a port number in 1..65535"),
        (["--port", "0"], "--port 0: expected a port number in 1..65535"),
        (["--host", "no-such-host.invalid"], "--host 'no-such-host.invalid': cannot resolve"),
        (["--host", "192.0.2.1"], "--host '192.0.2.1': cannot listen there"),
    ],
)
def test_view_with_a_bad_port_or_host_exits_3_at_once(args, expected, plan_file):
    t0 = time.monotonic()
    r = run_cli("view", plan_file, *args, timeout=60)
    assert r.returncode == EXIT_BAD_INPUT, (r.returncode, r.stdout, r.stderr)
    assert expected in r.stderr
    assert "Traceback" not in r.stderr and time.monotonic() - t0 < 60


def test_plan_viewer_checks_its_address_too(plan, robot):
    from dualasm import viewer

    with pytest.raises(dualasm.InputError, match="port 70000: expected a port number"):
        viewer.PlanViewer(plan, robot, port=70000)


# ----------------------------------------------------------- items 12, 13: output folders
def _plan_files(folder: Path) -> set[str]:
    return {p.name for p in folder.iterdir()}


def test_save_replaces_a_folder_of_an_earlier_plan_whole(plan, tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    for name in ("plan.json", "trajectory.csv", "joints.png", "keyframes.png"):
        (out / name).write_text("from an earlier plan")
    written = plan.save(out, pictures=False)
    assert _plan_files(out) == {"plan.json", "trajectory.csv"}  # no stale pictures
    assert written == {"plan": out / "plan.json", "trajectory": out / "trajectory.csv"}
    assert Plan.load(out).to_json() == plan.to_json()
    assert _plan_files(tmp_path) == {"out"}  # no temporary folders left beside it


def test_save_keeps_other_files_and_deletes_stale_outputs(plan, tmp_path):
    out = tmp_path / "out"
    (out / "sub").mkdir(parents=True)
    (out / "notes.txt").write_text("mine")
    for name in ("plan.json", "funnel.png", "joints.png"):
        (out / name).write_text("from an earlier plan")
    plan.save(out, pictures=False)
    assert _plan_files(out) == {"plan.json", "trajectory.csv", "notes.txt", "sub"}
    assert (out / "notes.txt").read_text() == "mine"
    assert Plan.load(out).to_json() == plan.to_json()
    assert _plan_files(tmp_path) == {"out"}


def test_a_failed_save_leaves_the_earlier_plan_and_no_temporary_folder(plan, tmp_path, monkeypatch):
    out = tmp_path / "out"
    plan.save(out, pictures=False)
    for name in ("plan.json", "trajectory.csv"):  # an earlier, different plan
        (out / name).write_text(f"the earlier {name}")
    before = {n: (out / n).read_bytes() for n in _plan_files(out)}

    def broken(*a, **kw):
        raise KeyboardInterrupt

    plan_module = importlib.import_module("dualasm.plan")  # dualasm.plan is the function
    monkeypatch.setattr(plan_module, "write_trajectory_csv", broken)
    with pytest.raises(KeyboardInterrupt):
        plan.save(out, pictures=False)
    assert {n: (out / n).read_bytes() for n in _plan_files(out)} == before
    assert _plan_files(tmp_path) == {"out"}
    with pytest.raises(KeyboardInterrupt):
        plan.save(tmp_path / "new", pictures=False)
    assert _plan_files(tmp_path) == {"out"}  # no half-written folder


def test_save_keeps_the_folder_mode_of_the_umask(plan, tmp_path):
    plan.save(tmp_path / "out", pictures=False)
    umask = os.umask(0)
    os.umask(umask)
    assert (tmp_path / "out").stat().st_mode & 0o777 == 0o777 & ~umask


def test_save_into_a_file_is_an_input_error(plan, tmp_path):
    (tmp_path / "f").write_text("x")
    with pytest.raises(dualasm.InputError, match="exists and is not a folder"):
        plan.save(tmp_path / "f", pictures=False)


@pytest.mark.parametrize(
    "case, expected",
    [
        ("file", "it is a file, not a folder"),
        ("/dev/null", "it is a character device, not a folder"),
        ("under_file", "is a file, not a folder, so nothing can be created under it"),
        ("long_name", "is 300 bytes long; names on this file system have at most"),
        ("read_only", "the folder is not writable"),
        ("under_read_only", "it cannot be created: the folder"),
    ],
)
def test_plan_checks_the_output_folder_before_planning(case, expected, tmp_path, capsys,
                                                       monkeypatch):  # fmt: skip
    (tmp_path / "a_file").write_text("x")
    ro = tmp_path / "ro"
    ro.mkdir()
    out = {
        "file": tmp_path / "a_file",
        "/dev/null": Path("/dev/null"),
        "under_file": tmp_path / "a_file" / "out",
        "long_name": tmp_path / ("x" * 300),
        "read_only": ro,
        "under_read_only": ro / "out",
    }[case]
    os.chmod(ro, 0o555)
    if ROOT:  # root writes anywhere: make os.access answer as for a normal user
        _deny_writes(monkeypatch, ro)
    db = tmp_path / "grasps.sqlite"
    argv = ["plan", PEG_HOLE, "-o", out, "--grasp-db", db, "--quiet", "--no-pictures"]
    try:
        rc, _, err, dt = run_main(argv, capsys, seconds=20)
    finally:
        os.chmod(ro, 0o755)
    assert rc == EXIT_BAD_INPUT, err
    assert "-o/--output" in err and expected in err
    assert dt < 10 and not db.exists()  # no planning happened: the grasp DB is untouched


# ----------------------------------------------------------- item 16: seeds, NUL, folders
@pytest.mark.parametrize("flag", [["--seed", "-1"], ["--set", "seed=-1"]])
def test_grasps_build_with_a_negative_seed_names_the_option(flag, box_stl, tmp_path, capsys):
    db = tmp_path / "g.sqlite"
    rc, _, err, _ = run_main(["grasps", "build", box_stl, "--db", db, "-q", *flag], capsys)
    assert rc == EXIT_BAD_INPUT
    assert f"{flag[0]}" in err and "-1: expected a whole number in 0.." in err


@pytest.mark.parametrize("seed", [-1, 2**63])
def test_a_task_seed_out_of_range_is_a_task_error(seed):
    data = tomllib.loads(PEG_HOLE.read_text())
    with pytest.raises(TaskError, match=rf"seed: must be a whole number in 0\.\..*got {seed}"):
        task_from_dict({**data, "seed": seed}, PEG_HOLE)


def test_a_nul_byte_in_a_mesh_path_is_an_input_error():
    with pytest.raises(dualasm.InputError, match="NUL byte"):
        dualasm.load_mesh(str(PEG) + "\x00.junk")
    with pytest.raises(dualasm.InputError, match="NUL byte"):
        dualasm.mesh.as_mesh(str(PEG) + "\x00.junk")


def test_a_nul_byte_in_a_urdf_path_is_an_input_error():
    from dualasm._paths import data_dir

    urdf = data_dir() / "urdf" / "nextage_open_2f85.urdf"
    with pytest.raises(dualasm.InputError, match="URDF file .*NUL byte"):
        dualasm.Robot.from_urdf(str(urdf) + "\x00.junk")
    with pytest.raises(dualasm.InputError, match=r"package_dirs\[0\] .*NUL byte"):
        dualasm.Robot.from_urdf(urdf, package_dirs=[str(urdf.parent) + "\x00x"])


def test_a_folder_or_fifo_as_a_mesh_says_what_it_is(tmp_path, fifo):
    with pytest.raises(dualasm.MeshError, match="is a directory, not a file"):
        dualasm.load_mesh(tmp_path)
    with deadline(10), pytest.raises(dualasm.MeshError, match="is a FIFO, not a regular file"):
        dualasm.load_mesh(fifo)
    with pytest.raises(dualasm.UrdfError, match="is a directory, not a file"):
        dualasm.Robot.from_urdf(tmp_path)


def test_grasps_build_with_a_folder_as_part_says_it_is_a_folder(tmp_path, capsys):
    rc, _, err, _ = run_main(["grasps", "build", tmp_path, "--db", tmp_path / "g.sqlite"], capsys)
    assert rc == EXIT_BAD_INPUT and "is a directory, not a file" in err


def test_grasp_planner_settings_reject_a_negative_seed():
    from dualasm.grasps import GraspPlannerSettings

    with pytest.raises(dualasm.InputError, match="seed"):
        GraspPlannerSettings(seed=-1)


def test_load_part_says_a_folder_is_a_folder(tmp_path):
    from dualasm.grasps import load_part

    with pytest.raises(dualasm.MeshError, match="is a directory"):
        load_part(tmp_path)
