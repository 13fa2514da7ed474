"""The one hand class: the same object in every API, its grasp-DB key, and hand.json errors."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import dualasm
from dualasm import Hand
from dualasm.grasps import GraspDB, plan_grasps
from dualasm.mesh import to_trimesh

# params_sha256 of the bundled Robotiq 2F-85, recorded on main before the two hand classes
# were merged (grasps.Hand.robotiq_2f85().params_sha256). It keys the grasp sets stored in
# every user's grasp database: if it changes, stored sets silently stop being found and are
# replanned. Change it only together with the hand's geometry, on purpose.
ROBOTIQ_2F85_PARAMS_SHA256 = "810a3c714507199ffcc90ee39f1fa72fd5ece08bfcd22157daaa3048d9604459"

PEG = Path(__file__).resolve().parents[2] / "meshes" / "parts" / "peg_hole" / "peg.stl"


@pytest.fixture(scope="module")
def hand() -> Hand:
    return Hand.robotiq_2f85()


@pytest.fixture()
def hand_json(hand, tmp_path):
    """write(**changes) -> a copy of the bundled hand.json with top-level fields changed
    (None deletes one); meshes referenced by absolute path."""
    src = Path(hand.source)
    desc = json.loads(src.read_text())
    for p in desc["pieces"]:
        p["mesh"] = str(src.parent / p["mesh"])

    def write(**changes):
        out = {k: v for k, v in {**desc, **changes}.items() if v is not None}
        path = tmp_path / "hand.json"
        path.write_text(json.dumps(out))
        return path

    return write


def test_one_hand_class_under_every_name():
    import dualasm.grasps
    import dualasm.scene

    assert dualasm.grasps.Hand is dualasm.Hand
    assert dualasm.scene.Hand is dualasm.Hand


def test_bundled_hand_keeps_its_grasp_db_key(hand):
    assert hand.params_sha256 == ROBOTIQ_2F85_PARAMS_SHA256


def test_one_hand_object_in_plan_grasps_grasp_db_and_scene(hand, tmp_path):
    planned = plan_grasps(PEG, hand=hand)
    assert len(planned) > 0 and planned.hand_sha256 == hand.params_sha256
    with GraspDB(tmp_path / "g.sqlite") as db:
        first = db.get_or_plan(PEG, hand=hand)
        again = db.get_or_plan(PEG, hand=hand)
    assert not first.cached and again.cached
    np.testing.assert_array_equal(again.poses, planned.poses)
    scene = dualasm.Scene(hand=hand)
    assert scene.hand is hand
    scene.add_object("peg", PEG)
    for T_peg_tcp, width in zip(planned.poses[:5], planned.widths):  # the peg is at the origin
        w = width + planned.settings.grasp_gap
        assert not scene.check_hand(w, T_peg_tcp[None], ["peg"])[0]


def test_every_api_rejects_what_is_not_a_hand(tmp_path):
    for call in (
        lambda: plan_grasps(PEG, hand="robotiq_2f85"),
        lambda: dualasm.Scene(hand="robotiq_2f85"),
        lambda: GraspDB(tmp_path / "g.sqlite").get(PEG, hand="robotiq_2f85"),
    ):
        with pytest.raises(dualasm.InputError, match="hand must be a dualasm.Hand"):
            call()


def test_model_and_poses_agree(hand):
    assert hand.model.max_width == hand.max_width
    assert list(hand.model.piece_names) == [p.name for p in hand.pieces]
    for w in (0.0, 0.03, hand.max_width):
        np.testing.assert_array_equal(hand.piece_poses(w), hand.model.piece_poses(w))
    with pytest.raises(dualasm.InputError, match="outside"):
        hand.piece_poses(0.2)


def test_from_pieces_is_the_same_hand(hand):
    pieces = [(p.name, (p.vertices, p.faces), p.moves, p.rotate_z_180) for p in hand.pieces]
    size = {"pad_length": hand.pad_length, "pad_width": hand.pad_width}
    built = Hand.from_pieces(hand.name, pieces, hand.max_width, **size)
    assert built == hand and built.params_sha256 == ROBOTIQ_2F85_PARAMS_SHA256
    trimeshes = [(n, to_trimesh(dualasm.TriangleMesh(*m)), mv, r) for n, m, mv, r in pieces]
    assert Hand.from_pieces(hand.name, trimeshes, hand.max_width, **size) == hand
    with pytest.raises(TypeError):  # no pad size: the grasp planner would be guessing
        Hand.from_pieces(hand.name, pieces, hand.max_width)
    with pytest.raises(dualasm.InputError, match="pad length and width must be positive"):
        Hand.from_pieces(hand.name, pieces, hand.max_width, pad_length=0.0, pad_width=0.02)


def test_hand_arrays_are_read_only(hand):
    with pytest.raises(ValueError):
        hand.pieces[0].vertices[0, 0] = 1.0


def test_reading_a_hand_needs_no_trimesh_and_builds_no_model():
    code = (
        "import sys\n"
        "from dualasm.grasps import Hand\n"
        "h = Hand.robotiq_2f85()\n"
        "h.params_sha256\n"
        "print('trimesh' in sys.modules, 'model' in vars(h))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["False", "False"]


@pytest.mark.parametrize(
    "changes, message",
    [
        ({"name": None}, 'has no "name"'),
        ({"max_width": None}, 'has no "max_width"'),
        ({"pad": None}, 'has no "pad"'),
        ({"pieces": None}, 'has no "pieces"'),
        ({"unit": "mm"}, '"unit" must be "m"'),
        ({"pad": {"length": 0.03}}, '"pad" must be'),
        ({"max_width": "wide"}, '"max_width" must be a number'),
        ({"min_width": 0.09}, "need 0 <= min_width < max_width"),
        ({"max_width": -0.01}, "need 0 <= min_width < max_width"),
        ({"pieces": []}, '"pieces" must be a non-empty list'),
        ({"pieces": [{"name": "palm", "mesh": "palm.stl"}]}, 'pieces\\[0\\] has no "moves"'),
        ({"pieces": [{"name": "a", "mesh": "nothing.stl", "moves": 0}]}, "mesh not found"),
    ],
)
def test_bad_hand_json_names_the_file_and_field(hand_json, changes, message):
    path = hand_json(**changes)
    with pytest.raises(dualasm.InputError, match=message) as err:
        Hand.from_json(path)
    assert str(path) in str(err.value)


def test_bad_piece_fields(hand, hand_json):
    good = json.loads(Path(hand_json()).read_text())["pieces"]
    cases = [
        ({**good[0], "moves": 2}, "pieces\\[0\\]: moves must be -1, 0 or 1"),
        ({**good[0], "rotate_z_180": "yes"}, "rotate_z_180 must be true or false"),
        ({**good[0], "name": ""}, "pieces\\[0\\].name must be a non-empty string"),
    ]
    for piece, message in cases:
        with pytest.raises(dualasm.InputError, match=message):
            Hand.from_json(hand_json(pieces=[piece, *good[1:]]))
    with pytest.raises(dualasm.InputError, match="piece names must be distinct"):
        Hand.from_json(hand_json(pieces=[good[0], good[0]]))


def test_missing_and_broken_files(tmp_path):
    with pytest.raises(dualasm.InputError, match="does not exist"):
        Hand.from_json(tmp_path / "none.json")
    (tmp_path / "bad.json").write_text("{not json")
    with pytest.raises(dualasm.InputError, match="not readable JSON"):
        Hand.from_json(tmp_path / "bad.json")
    (tmp_path / "list.json").write_text("[]")
    with pytest.raises(dualasm.InputError, match="must hold a JSON object"):
        Hand.from_json(tmp_path / "list.json")


def test_cpp_reader_matches_an_independent_parse(hand):
    """The C++ hand.json reader (the one reader) against json.load of the same file."""
    src = Path(hand.source)
    desc = json.loads(src.read_text())
    read = dualasm._core.read_hand_json(str(src))
    assert (read.name, read.max_width, read.min_width) == (
        desc["name"],
        desc["max_width"],
        desc.get("min_width", 0.0),
    )
    assert (read.pad_length, read.pad_width) == (desc["pad"]["length"], desc["pad"]["width"])
    assert read.info == desc and hand.info == desc
    expected = [
        (p["name"], str(src.parent / p["mesh"]), p["moves"], p.get("rotate_z_180", False))
        for p in desc["pieces"]
    ]
    got = [(p.name, p.mesh_path, p.moves, p.rotate_z_180) for p in read.pieces]
    assert got == expected
    for piece, entry in zip(read.pieces, desc["pieces"]):
        mesh = dualasm.load_mesh(src.parent / entry["mesh"])
        np.testing.assert_array_equal(piece.mesh.vertices, mesh.vertices)
        np.testing.assert_array_equal(piece.mesh.faces, mesh.faces)
    model = dualasm._core.HandModel(read)
    for w in (0.0, 0.05):
        np.testing.assert_array_equal(model.piece_poses(w), hand.piece_poses(w))


def test_hand_json_errors_are_hand_errors(hand_json):
    with pytest.raises(dualasm.HandError, match='"unit" must be "m"'):
        Hand.from_json(hand_json(unit="mm"))
    assert issubclass(dualasm.HandError, dualasm.InputError)


def test_hand_json_that_is_not_utf8(tmp_path):
    path = tmp_path / "hand.json"
    path.write_bytes(b'{"name": "h\xff"}')
    with pytest.raises(dualasm.HandError, match="not readable JSON") as err:
        Hand.from_json(path)
    assert str(path) in str(err.value)
