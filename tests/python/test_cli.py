"""What a new user trips on at the command line (issue 11): unit names, exit codes, JSON lines,
package folders for URDF meshes, a readable picture title."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest
import trimesh
from _cli import run_cli

from dualasm.cli import EXIT_BAD_INPUT, EXIT_INFEASIBLE, EXIT_OK, main
from dualasm.grasps import GraspDB
from dualasm.task import bundled_tasks

REPO = Path(__file__).resolve().parents[2]
PEG_HOLE = bundled_tasks()["peg_hole"]
PEG = PEG_HOLE.parent / "peg.stl"


@pytest.fixture(scope="module")
def peg_mm(tmp_path_factory) -> Path:
    """The bundled peg written in millimetres."""
    path = tmp_path_factory.mktemp("mm") / "peg_mm.stl"
    mesh = trimesh.load(PEG)
    mesh.apply_scale(1000.0)
    mesh.export(path)
    return path


# ------------------------------------------------------------------------------ --unit
@pytest.mark.parametrize("where", ["after", "before"])
def test_grasps_build_accepts_a_unit_name_before_or_after_the_files(tmp_path, peg_mm, where):
    db = tmp_path / "g.sqlite"
    unit = ["--unit", "mm"]
    args = [str(peg_mm), *unit] if where == "after" else [*unit, str(peg_mm)]
    assert main(["grasps", "build", *args, "--db", str(db), "-q"]) == EXIT_OK
    with GraspDB(db) as g:
        (row,) = g.list()
        gs = g.load(row.set_id)
    assert len(gs) > 0
    # Scaled to metres: the peg is 12 mm across, so no grasp is wider than a few cm.
    assert 0.005 < float(np.median(gs.widths)) < 0.085


def test_unit_names_and_numbers_give_the_same_grasp_set(tmp_path, peg_mm, capsys):
    db = str(tmp_path / "g.sqlite")
    assert main(["grasps", "build", str(peg_mm), "--unit", "mm", "--db", db, "-q"]) == 0
    assert main(["grasps", "build", str(peg_mm), "--unit", "0.001", "--db", db, "-q"]) == 0
    assert "from the DB" in capsys.readouterr().out  # same scale, same key


@pytest.mark.parametrize("bad", ["furlong", "-1", "0", "nan", "inf"])
def test_a_bad_unit_is_a_command_line_error_naming_the_choices(bad, capsys):
    with pytest.raises(SystemExit) as e:
        main(["grasps", "build", str(PEG), "--unit", bad])
    assert e.value.code == 2  # argparse: malformed command line
    err = capsys.readouterr().err
    assert "--unit" in err and "mm" in err and "inch" in err


def test_task_files_accept_inch(tmp_path):
    from dualasm.task import load_task

    old, new = 'mesh = "peg.stl"\nunit = "m"', 'mesh = "peg.stl"\nunit = "inch"'
    text = PEG_HOLE.read_text().replace(old, new)
    assert 'unit = "inch"' in text
    for name in ("block.stl", "peg.stl"):
        shutil.copy(PEG_HOLE.parent / name, tmp_path / name)
    (tmp_path / "task.toml").write_text(text)
    task = load_task(tmp_path / "task.toml")
    assert task.parts["peg"].unit == pytest.approx(0.0254)


# ------------------------------------------------------------------------------ exit codes
def test_grasps_build_and_show_exit_4_when_a_part_gets_no_grasps(tmp_path, capsys):
    db = str(tmp_path / "g.sqlite")
    wide = tmp_path / "cube.stl"
    trimesh.creation.box((0.1, 0.1, 0.1)).export(wide)  # wider than the 85 mm stroke
    assert main(["grasps", "build", str(wide), "--db", db, "-q"]) == EXIT_INFEASIBLE
    png = tmp_path / "cube.png"
    assert main(["grasps", "show", str(wide), "--db", db, "-o", str(png)]) == EXIT_INFEASIBLE
    assert png.is_file()
    missing = str(tmp_path / "nope.stl")
    assert main(["grasps", "build", missing, "--db", db, "-q"]) == EXIT_BAD_INPUT
    assert EXIT_INFEASIBLE == 4 and EXIT_BAD_INPUT == 3


# ------------------------------------------------------------------------------ warnings
@pytest.fixture(scope="module")
def open_mesh_task(tmp_path_factory) -> Path:
    """The peg-and-hole with a peg that has one triangle missing (not watertight)."""
    d = tmp_path_factory.mktemp("open")
    shutil.copy(PEG_HOLE.parent / "block.stl", d / "block.stl")
    peg = trimesh.load(PEG)
    trimesh.Trimesh(peg.vertices, peg.faces[1:], process=False).export(d / "peg.stl")
    shutil.copy(PEG_HOLE, d / "task.toml")
    return d / "task.toml"


def test_json_output_is_json_lines_with_warnings_as_records(tmp_path, open_mesh_task):
    r = run_cli("plan", str(open_mesh_task), "-o", "out", "--json", "--no-pictures",
                cwd=tmp_path, db=tmp_path / "g.sqlite")  # fmt: skip
    assert r.returncode in (EXIT_OK, EXIT_INFEASIBLE), r.stderr
    lines = [line for line in r.stderr.splitlines() if line.strip()]
    records = [json.loads(line) for line in lines]  # every line parses
    warnings = [x for x in records if x["event"] == "warning"]
    assert warnings and all(w["category"] == "MeshWarning" for w in warnings)
    assert any("peg.stl" in w["message"] for w in warnings)
    assert records[-1]["event"] == "result"
    assert r.stdout == ""


def test_human_output_prints_one_line_per_warning(tmp_path, open_mesh_task):
    r = run_cli("plan", str(open_mesh_task), "-o", "out", "--no-pictures",
                cwd=tmp_path, db=tmp_path / "g.sqlite")  # fmt: skip
    assert r.returncode in (EXIT_OK, EXIT_INFEASIBLE), r.stderr
    lines = r.stderr.splitlines()
    warned = [line for line in lines if "MeshWarning" in line or "warning" in line.lower()]
    assert warned and all(line.startswith("dualasm: warning: ") for line in warned), warned
    assert not any("warnings.warn" in line for line in lines)  # Python's source-line echo


def test_json_errors_are_records_too(tmp_path):
    r = run_cli("plan", str(tmp_path / "missing.toml"), "--json", cwd=tmp_path,
                db=tmp_path / "g.sqlite")  # fmt: skip
    assert r.returncode == EXIT_BAD_INPUT
    (record,) = [json.loads(line) for line in r.stderr.splitlines()]
    assert record["event"] == "error" and "missing.toml" in record["message"]


# ------------------------------------------------------------------------------ --package-dir
@pytest.fixture(scope="module")
def package_urdf(tmp_path_factory) -> tuple[Path, Path]:
    """The bundled URDF with its hand meshes moved into a ROS-style package folder and named by
    package:// URIs; returns (urdf, folder holding the package)."""
    d = tmp_path_factory.mktemp("pkg")
    pkg = d / "share" / "my_hand_description"
    shutil.copytree(REPO / "meshes" / "robotiq_2f85", pkg / "meshes")
    text = (REPO / "urdf" / "nextage_open_2f85.urdf").read_text()
    assert "../meshes/robotiq_2f85/" in text
    text = text.replace("../meshes/robotiq_2f85/", "package://my_hand_description/meshes/")
    # The hand meshes are visual only; give one link a collision mesh that must be resolved.
    palm = "package://my_hand_description/meshes/palm.stl"
    collision = f'<collision name="palm"><geometry><mesh filename="{palm}"/></geometry></collision>'
    text = text.replace('<visual name="palm">', collision + '<visual name="palm">', 1)
    urdf = d / "robot" / "robot.urdf"
    urdf.parent.mkdir()
    urdf.write_text(text)
    return urdf, d / "share"


def test_info_loads_a_urdf_with_package_meshes_given_package_dirs(package_urdf, capsys):
    urdf, share = package_urdf
    assert main(["info", "--urdf", str(urdf), "--samples", "20"]) == EXIT_BAD_INPUT
    assert "package_dirs" in capsys.readouterr().err
    argv = ["info", "--urdf", str(urdf), "--package-dir", str(share), "--samples", "20"]
    assert main(argv) == EXIT_OK
    out = capsys.readouterr().out
    assert "right arm -> RARM_TCP" in out and "reachability" in out
    # the package folder itself works too, and the flag repeats
    pkg = share / "my_hand_description"
    argv = ["info", "--urdf", str(urdf), "--package-dir", "/nonexistent", "--package-dir", str(pkg)]
    assert main([*argv, "--samples", "20"]) == EXIT_OK


@pytest.mark.parametrize("bad", ["-5", "0", "x"])
def test_info_rejects_a_non_positive_sample_count(bad, capsys):
    with pytest.raises(SystemExit) as e:
        main(["info", "--samples", bad])
    assert e.value.code == 2 and "--samples" in capsys.readouterr().err


# ------------------------------------------------------------------------------ picture
def test_grasps_show_title_fits_when_a_part_has_no_grasps(tmp_path):
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    from dualasm import Hand
    from dualasm.grasps import plan_grasps
    from dualasm.grasps.part import load_part
    from dualasm.grasps.render import grasp_figure

    wide = tmp_path / "a_part_with_a_long_descriptive_name.stl"
    trimesh.creation.box((0.1, 0.1, 0.1)).export(wide)
    hand = Hand.robotiq_2f85()
    part = load_part(wide)
    gs = plan_grasps(part, hand=hand)
    assert len(gs) == 0
    fig = grasp_figure(part, gs, hand=hand)
    fig.canvas.draw()
    box = fig._suptitle.get_window_extent(fig.canvas.get_renderer())
    fig_box = fig.bbox
    plt.close(fig)
    assert box.x0 >= fig_box.x0 and box.x1 <= fig_box.x1, (box, fig_box)
    assert box.y0 >= fig_box.y0 and box.y1 <= fig_box.y1, (box, fig_box)
