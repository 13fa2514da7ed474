"""Regression tests for what the bad-input sweep (tests/python/_sweep.py) found: each failed
on the main of 2026-12-21 (a hang, an abort, a silently wrong result or an untyped error)."""

from __future__ import annotations

import sqlite3
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
import trimesh

import dualasm
from dualasm.grasps import GraspDB, GraspDBError

REPO = Path(__file__).resolve().parents[2]
PEG = REPO / "meshes" / "parts" / "peg_hole" / "peg.stl"


def ascii_ply() -> bytes:
    return trimesh.exchange.ply.export_ply(trimesh.creation.box((0.03, 0.03, 0.03)), "ascii")


def load_in_child(path: Path) -> subprocess.CompletedProcess:
    """load_mesh in a fresh interpreter: an abort or a hang fails the test, not the run."""
    code = textwrap.dedent(
        """
        import sys, dualasm
        try:
            m = dualasm.load_mesh(sys.argv[1])
        except dualasm.MeshError as e:
            print("MeshError:", e)
        else:
            print("mesh", len(m.vertices), len(m.faces))
        """
    )
    return subprocess.run([sys.executable, "-c", code, str(path)], capture_output=True,
                          text=True, timeout=60)  # fmt: skip


@pytest.mark.parametrize("fraction", [0.06, 0.19, 0.56, 0.81])
def test_a_truncated_ascii_ply_is_a_mesh_error(tmp_path, fraction):
    """assimp hung (cut in the header's vertex lines) or aborted in its triangulation
    (an ai_assert, SIGABRT) on these; the ASCII PLY reader is dualasm's own now."""
    data = ascii_ply()
    path = tmp_path / "cut.ply"
    path.write_bytes(data[: int(len(data) * fraction)])
    r = load_in_child(path)
    assert r.returncode == 0, (r.returncode, r.stderr[-800:])
    assert r.stdout.startswith("MeshError:") and str(path) in r.stdout, r.stdout


def test_an_ascii_ply_loads_as_trimesh_reads_it(tmp_path):
    path = tmp_path / "box.ply"
    path.write_bytes(ascii_ply())
    m, ref = dualasm.load_mesh(path), trimesh.load(path, process=False)
    assert len(m.faces) == len(ref.faces)
    assert np.allclose(
        np.sort(m.vertices, axis=0), np.sort(np.unique(ref.vertices, axis=0), axis=0)
    )


def test_an_ascii_ply_token_that_is_not_a_number_is_quoted_escaped(tmp_path):
    text = ascii_ply()
    head, body = text.split(b"end_header\n", 1)
    path = tmp_path / "bytes.ply"
    path.write_bytes(head + b"end_header\n" + b"\xff\xfe" + body[2:])
    with pytest.raises(dualasm.MeshError, match=r'holds "\\xff\\xfe.*" where a number belongs'):
        dualasm.load_mesh(path)


@pytest.mark.parametrize(
    "text, message",
    [
        (
            "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 7\n",
            "face index 7 is not a whole number below 3",
        ),
        ("OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 -2\n", "face index -2"),
        ("OFF\n3 1 0\n0 0 0\n1 0 0\n#" + "." * 40 + "\n", "the file ends before its vertices end"),
        ("OFF\n3 1 0\n0 0 x\n1 0 0\n0 1 0\n3 0 1 2\n", '"x" is not a number'),
        ("4OFF\n3 1 0\n0 0 0 0\n1 0 0 0\n0 1 0 0\n3 0 1 2\n", "not a 3-D ASCII OFF header"),
    ],
)
def test_off_files_assimp_clamped_or_misread_are_mesh_errors(tmp_path, text, message):
    """assimp clamped the out-of-range index: a wrong triangle, silently."""
    path = tmp_path / "bad.off"
    path.write_text(text)
    with pytest.raises(dualasm.MeshError, match=message):
        dualasm.load_mesh(path)


def test_a_coff_with_colours_and_a_quad_loads_fanned(tmp_path):
    path = tmp_path / "quad.off"
    path.write_text("COFF\n# a comment\n4 1 0\n0 0 0 1 0 0 1\n1 0 0 1 0 0 1\n1 1 0 1 0 0 1\n"
                    "0 1 0 1 0 0 1\n4 0 1 2 3 255 0 0\n")  # fmt: skip
    with pytest.warns(dualasm.MeshWarning, match="open"):  # one quad: no inside
        m = dualasm.load_mesh(path)
    assert m.faces.shape == (2, 3) and len(m.vertices) == 4


def test_a_mesh_of_only_zero_area_triangles_is_a_mesh_error(tmp_path):
    path = tmp_path / "flat.obj"
    path.write_text("v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\nf 1 1 2\n")
    with pytest.raises(dualasm.MeshError, match="all 2 triangles have zero area"):
        dualasm.load_mesh(path)


@pytest.fixture()
def planned_db(tmp_path):
    path = tmp_path / "grasps.sqlite"
    with GraspDB(path) as db:
        gs = db.get_or_plan(PEG)
    return path, gs


def test_a_damaged_grasp_row_fails_its_checksum(planned_db):
    """SQLite has no checksums: a changed byte in a pose BLOB loaded as another grasp."""
    path, gs = planned_db
    c = sqlite3.connect(path)
    with c:
        pose = bytearray(c.execute("SELECT pose FROM grasps WHERE rank = 3").fetchone()[0])
        pose[20] ^= 0x40
        c.execute("UPDATE grasps SET pose = ? WHERE rank = 3", (bytes(pose),))
    c.close()
    with GraspDB(path) as db, pytest.raises(GraspDBError, match="do not match the set's checksum"):
        db.load(gs.set_id)


def test_an_intact_set_passes_its_checksum_and_a_set_without_one_still_loads(planned_db):
    path, gs = planned_db
    with GraspDB(path) as db:
        assert np.array_equal(db.load(gs.set_id).poses, gs.poses)
    c = sqlite3.connect(path)  # a set stored before the checksum was
    with c:
        c.execute("UPDATE grasp_sets SET stats_json = json_remove(stats_json, '$.grasps_sha256')")
    c.close()
    with GraspDB(path) as db:
        assert np.array_equal(db.load(gs.set_id).poses, gs.poses)


def test_a_nan_pose_in_the_db_is_a_grasp_db_error(planned_db):
    path, gs = planned_db
    c = sqlite3.connect(path)
    with c:
        c.execute("UPDATE grasps SET pose = ? WHERE rank = 0", (np.full(16, np.nan).tobytes(),))
    c.close()
    with GraspDB(path) as db, pytest.raises(GraspDBError, match=r"grasps\.pose \(grasp rank 0\)"):
        db.load(gs.set_id)


@pytest.mark.parametrize("seed", [-1, 2**70, 1.5, "3"])
def test_bad_seeds_are_input_errors_naming_the_seed(seed):
    robot = dualasm.Robot.nextage()
    T = robot.fk("right", robot.initial_pose[:6])
    with pytest.raises(dualasm.InputError, match="seed"):
        robot.ik("right", T, seed=seed)
    q = robot.initial_pose
    with pytest.raises(dualasm.InputError, match="seed"):
        dualasm.plan_motion(robot, dualasm.Scene(robot), q, q, seed=seed)


@pytest.mark.parametrize(
    "call",
    [
        lambda: dualasm.search_assembly(None),
        lambda: dualasm.load_mesh(None),
        lambda: dualasm.Robot.from_urdf(42),
        lambda: dualasm.Plan.load(None),
        lambda: GraspDB(42),
        lambda: dualasm.Plan.load("/tmp/" + "n" * 300),
    ],
)
def test_arguments_that_are_not_paths_or_tasks_are_input_errors(call):
    with pytest.raises(dualasm.InputError):
        call()


@pytest.mark.parametrize("field, value", [("max_width", 1e300), ("max_width", 85.0)])
def test_a_hand_sized_in_mm_or_absurdly_is_a_hand_error(tmp_path, field, value):
    """A jaw of 1e300 m loaded as a hand (and 85 "m" is a 2F-85 written in mm)."""
    import json

    src = REPO / "meshes" / "robotiq_2f85"
    for mesh in src.glob("*.stl"):
        (tmp_path / mesh.name).symlink_to(mesh)
    d = json.loads((src / "hand.json").read_text())
    d[field] = value
    (tmp_path / "hand.json").write_text(json.dumps(d))
    with pytest.raises(dualasm.HandError, match=f"{field} is .* more than 2 m"):
        dualasm.Hand.from_json(tmp_path / "hand.json")
