"""Regression tests for what the fuzz harnesses (tests/fuzz) found in the Python loaders:
bytes that are not UTF-8, or JSON nested too deeply, gave a raw UnicodeDecodeError or
RecursionError where the promise is a typed dualasm.InputError."""

from __future__ import annotations

import sqlite3
from pathlib import Path

import numpy as np
import pytest

import dualasm
from dualasm.grasps import GraspDB, GraspDBError
from dualasm.plan import Plan

REPO = Path(__file__).resolve().parents[2]


@pytest.mark.parametrize("data", [b"\xb7", b'{"schema": "\xff"}', b"[" * 100_000])
def test_plan_load_of_non_utf8_or_deeply_nested_bytes_is_an_input_error(data, tmp_path):
    p = tmp_path / "plan.json"
    p.write_bytes(data)
    with pytest.raises(dualasm.InputError, match="not valid JSON"):
        Plan.load(p)


def test_a_urdf_error_quoting_non_utf8_bytes_is_a_urdf_error(tmp_path):
    text = (REPO / "urdf" / "nextage_open_2f85.urdf").read_bytes()
    bad = text.replace(b'xyz="0 0 0"', b'xyz="\xca\xd1 0 0"', 1)
    assert bad != text
    (tmp_path / "urdf").mkdir()
    (tmp_path / "meshes").symlink_to(REPO / "meshes")
    p = tmp_path / "urdf" / "robot.urdf"
    p.write_bytes(bad)
    with pytest.raises(dualasm.UrdfError, match=r"\\xca\\xd1"):
        dualasm.Robot.from_urdf(p)


def test_a_grasp_db_with_non_utf8_text_is_a_grasp_db_error(tmp_path):
    p = tmp_path / "grasps.sqlite"
    conn = sqlite3.connect(p)
    conn.execute("CREATE TABLE t (x)")
    conn.execute("PRAGMA writable_schema = ON")  # the table's name: one byte, not UTF-8
    conn.execute("UPDATE sqlite_master SET name = CAST(X'A1' AS TEXT) WHERE name = 't'")
    conn.commit()
    conn.close()
    with pytest.raises(GraspDBError, match="not UTF-8"):
        GraspDB(p, timeout=1.0)


def test_a_grasp_db_whose_set_ids_are_null_is_a_grasp_db_error(tmp_path):
    # The fuzzer's mutation of the schema: grasp_sets.id no longer INTEGER PRIMARY KEY, so
    # list() gave set_id None and load(None) a TypeError.
    data = (REPO / "tests" / "fuzz" / "corpus" / "grasp_db" / "one_set.sqlite").read_bytes()
    i = data.index(b"CREATE TABLE grasp_sets")
    j = data.index(b"id INTEGER PRIMARY KEY", i)
    data = data[:j] + b"id INTEGEARPM IRRY KEY" + data[j + len(b"id INTEGER PRIMARY KEY") :]
    p = tmp_path / "grasps.sqlite"
    p.write_bytes(data)
    with GraspDB(p, timeout=1.0) as db, pytest.raises(GraspDBError, match="not an integer"):
        db.list()


def test_the_binary_ply_that_aborted_assimp_loads_as_trimesh_reads_it():
    """A valid binary PLY (trimesh's export of a 40 mm cube) aborted the process in assimp,
    then was refused; the loader reads binary PLY itself now."""
    import trimesh

    path = (
        Path(__file__).resolve().parents[1] / "fuzz" / "findings" / "mesh-abort-binary-ply-cube.ply"
    )
    mine, ref = dualasm.load_mesh(path), trimesh.load(path, process=False)
    assert len(mine.faces) == len(ref.faces) == 12
    np.testing.assert_allclose(np.sort(np.asarray(mine.vertices), 0), np.sort(ref.vertices, 0))


@pytest.mark.parametrize("name", ["mesh-abort-off-short-vertex-list"])
def test_meshes_that_aborted_assimp_are_mesh_errors(name):
    """They aborted the process (SIGABRT in assimp's triangulation): run in a child so that an
    abort fails the test instead of ending the run."""
    import subprocess
    import sys

    path = Path(__file__).resolve().parents[1] / "fuzz" / "findings" / name
    code = (
        "import sys, dualasm\n"
        "try:\n    dualasm.load_mesh(sys.argv[1])\n"
        "except dualasm.MeshError as e:\n    print('MeshError:', e); sys.exit(0)\n"
        "sys.exit(1)\n"
    )
    r = subprocess.run([sys.executable, "-c", code, str(path)], capture_output=True, text=True,
                       timeout=60)  # fmt: skip
    assert r.returncode == 0, (r.returncode, r.stderr[-500:])
    assert name in r.stdout


def test_a_ply_header_counting_beyond_its_file_is_a_mesh_error(tmp_path):
    """`element vertex 99999999999` in a 200-byte file made assimp reserve gigabytes (out of
    memory): run in a child capped at 1 GiB of address space, so a regression fails here."""
    import resource
    import subprocess
    import sys

    data = (
        Path(__file__).resolve().parents[1] / "fuzz" / "findings" / "mesh-oom-ply-vertex-count"
    ).read_bytes()
    path = tmp_path / "count.ply"
    path.write_bytes(data[1:])  # the harness's first byte picks the format ("p": PLY)
    code = (
        "import sys, dualasm\n"
        "try:\n    dualasm.load_mesh(sys.argv[1])\n"
        "except dualasm.MeshError as e:\n    print('MeshError:', e); sys.exit(0)\n"
        "sys.exit(1)\n"
    )

    def cap():
        resource.setrlimit(resource.RLIMIT_AS, (1 << 30, 1 << 30))

    r = subprocess.run([sys.executable, "-c", code, str(path)], capture_output=True, text=True,
                       timeout=60, preexec_fn=cap)  # fmt: skip
    assert r.returncode == 0, (r.returncode, r.stderr[-500:])
    assert "PLY header declares elements needing" in r.stdout


def _in_child(code: str, path: Path, cap_bytes: int | None = None):
    """Run ``code`` on ``path`` in a child (a crash or abort fails the test, not the run),
    optionally capped in address space."""
    import resource
    import subprocess
    import sys

    def cap():
        if cap_bytes:
            resource.setrlimit(resource.RLIMIT_AS, (cap_bytes, cap_bytes))

    return subprocess.run([sys.executable, "-c", code, str(path)], capture_output=True,
                          text=True, timeout=60, preexec_fn=cap)  # fmt: skip


def test_an_off_header_counting_beyond_its_file_is_a_mesh_error(tmp_path):
    """A 90-byte OFF file whose vertex count has 66 digits made assimp take 2.6 GB (the 30-min
    fuzz run of issue 14): capped at 1 GiB here, so a regression fails."""
    data = (REPO / "tests" / "fuzz" / "findings" / "mesh-oom-off-vertex-count").read_bytes()
    path = tmp_path / "count.off"
    path.write_bytes(data[1:])  # the harness's first byte picks the format ("f": OFF)
    code = (
        "import sys, dualasm\n"
        "try:\n    dualasm.load_mesh(sys.argv[1])\n"
        "except dualasm.MeshError as e:\n    print('MeshError:', e); sys.exit(0)\n"
        "sys.exit(1)\n"
    )
    r = _in_child(code, path, cap_bytes=1 << 30)
    assert r.returncode == 0, (r.returncode, r.stderr[-500:])
    assert "OFF header" in r.stdout and "cannot fit in the file's" in r.stdout


def test_a_percent_in_a_urdf_value_is_a_urdf_error_not_a_crash(tmp_path):
    """urdfdom put a box size holding '%' conversions into a printf format string: SIGSEGV
    (the 30-min fuzz run of issue 14)."""
    (tmp_path / "urdf").mkdir()
    (tmp_path / "meshes").symlink_to(REPO / "meshes")
    path = tmp_path / "urdf" / "robot.urdf"
    path.write_bytes((REPO / "tests" / "fuzz" / "findings" / "urdf-crash-percent-in-a-value")
                     .read_bytes())  # fmt: skip
    code = (
        "import sys, dualasm\n"
        "try:\n    dualasm.Robot.from_urdf(sys.argv[1])\n"
        "except dualasm.UrdfError as e:\n    print('UrdfError:', e); sys.exit(0)\n"
        "sys.exit(1)\n"
    )
    r = _in_child(code, path)
    assert r.returncode == 0, (r.returncode, r.stderr[-500:])
    assert "robot.urdf" in r.stdout
