"""Grasp planning: facets, antipodal pairs, contacts, hand poses, collision filter, scores,
seeds, the grasps CLI and its picture, and bad input."""

from __future__ import annotations

import io
import json

import numpy as np
import pytest
import trimesh

import dualasm
from dualasm.grasps import GraspDB, GraspPlannerSettings, GraspStatus, Hand, load_part, plan_grasps
from dualasm.grasps import planner as planner_mod
from dualasm.grasps.facets import cast_along, segment_distance, segment_facets

BOX = (0.06, 0.04, 0.03)  # m


@pytest.fixture(scope="module")
def hand():
    return Hand.robotiq_2f85()


@pytest.fixture(scope="module")
def box_part():
    return load_part(trimesh.creation.box(BOX), name="box")


@pytest.fixture(scope="module")
def box_grasps(box_part, hand):
    return plan_grasps(box_part, hand=hand)


def parts_dir():
    from dualasm._paths import data_dir

    return data_dir() / "meshes" / "parts"


# ------------------------------------------------------------------------ facets and pairs
def test_box_facets_are_its_six_faces(box_part):
    f = segment_facets(box_part.mesh, 0.95, np.random.default_rng(0))
    assert len(f) == 6
    normals = np.round(f.normals).astype(int)
    assert sorted(map(tuple, normals)) == sorted(map(tuple, np.vstack([np.eye(3), -np.eye(3)])))
    for k in range(6):
        assert len(f.faces_of(k)) == 2
        assert len(f.border_of(k)) == 4  # the shared diagonal is not a border
    sx, sy, sz = BOX
    expect = {0: sy * sz, 1: sx * sz, 2: sx * sy}
    for n, a in zip(normals, f.areas):
        assert a == pytest.approx(expect[int(np.flatnonzero(n)[0])])


def test_box_antipodal_pairs_are_its_three_face_pairs(box_part):
    f = segment_facets(box_part.mesh, 0.95, np.random.default_rng(0))
    pairs = planner_mod.find_facet_pairs(box_part, f, 0.95)
    assert len(pairs["a"]) == 3
    axes = np.abs(np.round(pairs["axis"])).astype(int)
    assert sorted(map(tuple, axes)) == [(0, 0, 1), (0, 1, 0), (1, 0, 0)]
    dims = np.array(BOX)[np.argmax(axes, axis=1)]
    np.testing.assert_allclose(pairs["dist"], dims, atol=1e-12)


def test_box_contacts_span_the_box_and_keep_off_the_borders(box_part, hand):
    s = GraspPlannerSettings()
    rng = np.random.default_rng(s.seed)
    f = segment_facets(box_part.mesh, s.facet_cos, rng)
    p = planner_mod.find_facet_pairs(box_part, f, s.pair_cos)
    stats: dict = {}
    c = planner_mod.find_contacts(
        box_part, f, p["a"], p["b"], p["axis"], s, hand, hand.max_width - s.min_open_slack, rng,
        stats,
    )  # fmt: skip
    assert len(c["p"]) > 10
    widths = np.unique(np.round(c["width"], 9))
    np.testing.assert_allclose(widths, sorted(BOX), atol=1e-9)
    np.testing.assert_allclose(c["p"] - c["q"], c["width"][:, None] * c["y"], atol=1e-12)
    for pts, fk in ((c["p"], c["fa"]), (c["q"], c["fb"])):
        for k in np.unique(fk):
            d = segment_distance(pts[fk == k], f.border_of(int(k)))
            assert d.min() >= s.border_margin
    # Thinned: no two contacts on one facet closer than the spacing.
    for k in np.unique(c["fa"]):
        q = c["p"][c["fa"] == k]
        d = np.linalg.norm(q[:, None] - q[None], axis=-1) + np.eye(len(q))
        assert d.min() >= s.spacing


def test_curved_surface_becomes_several_facets():
    cyl = load_part(trimesh.creation.cylinder(radius=0.01, height=0.05, sections=48))
    f = segment_facets(cyl.mesh, 0.95, np.random.default_rng(0))
    side = np.abs(f.normals[:, 2]) < 0.5
    assert 8 <= side.sum() <= 24  # 360 deg of side in facets of at most 2 x 18 deg
    fn = np.asarray(cyl.mesh.face_normals)
    for k in range(len(f)):  # every face within the threshold of its facet's seed
        assert (fn[f.faces_of(k)] @ fn[f.seed_faces[k]]).min() >= 0.95
    again = segment_facets(cyl.mesh, 0.95, np.random.default_rng(0))
    np.testing.assert_array_equal(f.labels, again.labels)


def test_cast_along_grid_matches_brute_force():
    rng = np.random.default_rng(3)
    plane = trimesh.creation.box((0.1, 0.1, 0.001)).subdivide().subdivide().subdivide()
    tris = plane.triangles[plane.face_normals[:, 2] > 0.5]  # many triangles: grid path
    origins = np.column_stack([rng.uniform(-0.06, 0.06, (400, 2)), np.full(400, 0.02)])
    tri, t = cast_along(origins, np.array([0, 0, -1.0]), tris)
    inside = (np.abs(origins[:, :2]) <= 0.05).all(axis=1)
    np.testing.assert_array_equal(tri >= 0, inside)
    np.testing.assert_allclose(t[inside], 0.02 - 0.0005, atol=1e-12)
    hit, tb = cast_along(origins[:5], np.array([0, 0, -1.0]), tris[:10])  # brute-force path
    assert hit.shape == (5,)


def test_hand_is_symmetric_and_asymmetric_hands_get_both_finger_orders(hand, tmp_path):
    assert hand.is_symmetric_z180()
    from pathlib import Path

    src = Path(hand.source)
    desc = json.loads(src.read_text())  # the 2F-85 with one finger only: not symmetric
    desc["pieces"] = [
        {**p, "mesh": str(src.parent / p["mesh"])}
        for p in desc["pieces"]
        if p["name"] != "finger_neg"
    ]
    (tmp_path / "hand.json").write_text(json.dumps(desc))
    lopsided = Hand.from_json(tmp_path / "hand.json")
    assert not lopsided.is_symmetric_z180()
    c = {
        "p": np.array([[0.0, 0.01, 0]]),
        "q": np.array([[0.0, -0.01, 0]]),
        "y": np.array([[0.0, 1, 0]]),
        "width": np.array([0.02]),
        "n_p": np.array([[0.0, 1, 0]]),
        "n_q": np.array([[0.0, -1, 0]]),
        "fa": np.array([1]),
        "fb": np.array([2]),
    }
    s = GraspPlannerSettings(rotation_steps=4)
    one = planner_mod._poses(c, s, hand)
    two = planner_mod._poses(c, s, lopsided)
    assert len(one["poses"]) == 4 and len(two["poses"]) == 8
    flip = np.diag([-1.0, -1, 1, 1])
    np.testing.assert_allclose(two["poses"][4:], one["poses"] @ flip)
    np.testing.assert_array_equal(two["facets"][4:], one["facets"][:, ::-1])
    R = one["poses"][:, :3, :3]
    np.testing.assert_allclose(np.cross(R[:, :, 1], R[:, :, 2]), R[:, :, 0], atol=1e-15)
    z = R[:, :, 2]
    np.testing.assert_allclose(np.abs(z @ z.T)[0], [1, 0, 1, 0], atol=1e-12)  # 90 deg steps


# ------------------------------------------------------------------------ planning
def test_box_grasps(box_grasps, box_part, hand):
    gs = box_grasps
    assert gs.status is GraspStatus.FOUND and len(gs) > 50
    np.testing.assert_allclose(np.unique(np.round(gs.widths, 9)), sorted(BOX), atol=1e-9)
    R = gs.poses[:, :3, :3]
    np.testing.assert_allclose(
        np.einsum("nji,njk->nik", R, R), np.broadcast_to(np.eye(3), R.shape), atol=1e-12
    )
    np.testing.assert_allclose(np.linalg.det(R), 1.0, atol=1e-12)
    o, y, z = gs.poses[:, :3, 3], gs.poses[:, :3, 1], gs.poses[:, :3, 2]
    # The contacts sit on the pads at one of the pad depths (z in the TCP frame).
    dz = np.einsum("ij,ij->i", gs.contacts.mean(axis=1) - o, z)
    assert np.isin(np.round(dz, 9), np.round(planner_mod.pad_depths(gs.settings, hand), 9)).all()
    c = o + dz[:, None] * z
    np.testing.assert_allclose(c + gs.widths[:, None] / 2 * y, gs.contacts[:, 0], atol=1e-12)
    np.testing.assert_allclose(c - gs.widths[:, None] / 2 * y, gs.contacts[:, 1], atol=1e-12)
    assert (np.einsum("ij,ij->i", gs.normals[:, 0], y) > 0.95).all()
    assert (np.diff(gs.scores) <= 0).all() and gs.scores.max() <= 1 and gs.scores.min() >= 0
    # No grasp's fingers penetrate the box: the hand clears it at the grasp width + gap...
    s = gs.settings
    free = planner_mod.hand_collides(box_part, hand, gs.widths + s.grasp_gap, gs.poses)
    assert not free.any()
    # ... and the same hands closed 2 mm further do penetrate it (the check is real).
    assert planner_mod.hand_collides(box_part, hand, gs.widths - 0.002, gs.poses).all()
    assert gs.stats["collide_open"] + gs.stats["collide_grasp"] + len(gs) == gs.stats["poses"]


def test_too_wide_part_has_no_grasps_and_says_so(hand):
    cube = trimesh.creation.box((0.1, 0.1, 0.1))
    gs = plan_grasps(cube, hand=hand, name="cube")
    assert len(gs) == 0 and gs.status is GraspStatus.TOO_WIDE
    assert "100.0 mm apart" in gs.message and "wider than the robotiq_2f85 jaw" in gs.message
    assert gs.poses.shape == (0, 4, 4)


def test_same_seed_same_set_other_seeds_similar_counts(box_part, hand):
    peg = parts_dir() / "peg_hole" / "block.stl"
    a = plan_grasps(peg, hand=hand, settings=GraspPlannerSettings(seed=4))
    b = plan_grasps(peg, hand=hand, settings=GraspPlannerSettings(seed=4))
    for k in a.ARRAYS:
        assert getattr(a, k).tobytes() == getattr(b, k).tobytes(), k
    counts = [len(a)] + [
        len(plan_grasps(peg, hand=hand, settings=GraspPlannerSettings(seed=s))) for s in (1, 2, 3)
    ]
    assert min(counts) > 0
    assert (max(counts) - min(counts)) / np.mean(counts) < 0.25, counts


@pytest.mark.parametrize(
    "name", ["peg_hole/block", "peg_hole/peg", "bracket_block/block", "bracket_block/bracket"]
)
def test_sample_parts_have_grasps(name, hand):
    gs = plan_grasps(parts_dir() / f"{name}.stl", hand=hand)
    assert gs.status is GraspStatus.FOUND and len(gs) >= 20, gs.message
    assert (gs.widths <= hand.max_width - gs.settings.min_open_slack).all()


def test_reloaded_grasps_pass_the_hand_check_and_round_trip(tmp_path, hand):
    block = load_part(parts_dir() / "bracket_block" / "bracket.stl")
    with GraspDB(tmp_path / "g.sqlite") as db:
        planned = db.get_or_plan(block, hand=hand)
        assert not planned.cached
        again = db.get_or_plan(block, hand=hand)
        assert again.cached and again.set_id == planned.set_id
        forced = db.get_or_plan(block, hand=hand, force=True)
        assert not forced.cached
    with GraspDB(tmp_path / "g.sqlite") as db:
        back = db.load(forced.set_id)
    for k in planned.ARRAYS:
        assert getattr(back, k).tobytes() == getattr(planned, k).tobytes(), k
    s = back.settings
    open_w = np.minimum(back.widths + s.open_clearance, hand.max_width)
    assert not planner_mod.hand_collides(block, hand, open_w, back.poses).any()
    assert not planner_mod.hand_collides(block, hand, back.widths + s.grasp_gap, back.poses).any()


# ------------------------------------------------------------------------ CLI and picture
def test_cli_build_list_show(tmp_path, capsys):
    from dualasm.cli import main

    db = str(tmp_path / "g.sqlite")
    peg = str(parts_dir() / "peg_hole" / "peg.stl")
    assert main(["grasps", "build", peg, "--db", db, "--quiet"]) == 0
    out = capsys.readouterr()
    assert "peg:" in out.out and "planned" in out.out and out.err == ""
    assert main(["grasps", "build", peg, "--db", db]) == 0
    assert "from the DB" in capsys.readouterr().out
    assert main(["grasps", "list", "--db", db]) == 0
    assert "peg" in capsys.readouterr().out
    png = tmp_path / "peg.png"
    assert main(["grasps", "show", "peg", "--db", db, "-o", str(png), "-n", "4"]) == 0
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    wide = tmp_path / "cube.stl"
    trimesh.creation.box((0.1, 0.1, 0.1)).export(wide)
    assert main(["grasps", "build", str(wide), "--db", db, "-q"]) == 4
    assert "wider than" in capsys.readouterr().out
    assert main(["grasps", "build", str(tmp_path / "nope.stl"), "--db", db, "-q"]) == 3
    assert "mesh file not found" in capsys.readouterr().err


def test_progress_bar_draws_on_a_tty_only():
    from dualasm.grasps.cli import ProgressBar

    class Tty(io.StringIO):
        def isatty(self):
            return True

    tty, pipe = Tty(), io.StringIO()
    for stream in (tty, pipe):
        bar = ProgressBar(stream=stream)
        bar.update(3, 8, "block: collision")
        bar.close()
    assert "[##########" in tty.getvalue() and "37.5%" in tty.getvalue()
    assert pipe.getvalue() == ""
    quiet = Tty()
    ProgressBar(stream=quiet, quiet=True).update(1, 2, "x")
    assert quiet.getvalue() == ""


def test_render_no_grasps_writes_a_png(tmp_path, hand):
    from dualasm.grasps.render import render_grasps

    cube = load_part(trimesh.creation.box((0.1, 0.1, 0.1)), name="cube")
    gs = plan_grasps(cube, hand=hand)
    out = render_grasps(cube, gs, tmp_path / "cube.png", hand=hand)
    assert out.read_bytes()[:4] == b"\x89PNG"


# ------------------------------------------------------------------------ bad input
def test_bad_meshes(tmp_path):
    V = np.array([[0, 0, 0], [0.01, 0, 0], [0, 0.01, 0.0]])
    with pytest.raises(dualasm.MeshError, match=r"no triangles \(0 faces, 3 vertices\)"):
        plan_grasps((V, np.zeros((0, 3), dtype=int)))
    bad = V.copy()
    bad[1, 2] = np.nan
    with pytest.raises(dualasm.MeshError, match=r"1 of 3 vertices are not finite.*vertex 1"):
        plan_grasps((bad, np.array([[0, 1, 2]])))
    with pytest.raises(dualasm.MeshError, match=r"face indices must be in \[0, 2\]"):
        plan_grasps((V, np.array([[0, 1, 3]])))
    line = np.array([[0, 0, 0], [0.01, 0, 0], [0.02, 0, 0.0]])  # collinear: zero area
    with pytest.raises(dualasm.MeshError, match="every triangle is degenerate"):
        plan_grasps((line, np.array([[0, 1, 2]])))
    mm = trimesh.creation.box((60.0, 40.0, 30.0))  # millimetres, read as metres
    with pytest.raises(dualasm.MeshError, match=r"60 x 40 x 30 m .*did you mean unit=0\.001\?"):
        plan_grasps(mm)
    with pytest.raises(dualasm.MeshError, match=r"did you mean unit=1\?"):
        plan_grasps(trimesh.creation.box(BOX), unit=0.001)
    with pytest.raises(dualasm.MeshError, match="mesh file not found: .*missing.stl"):
        plan_grasps(tmp_path / "missing.stl")
    junk = tmp_path / "junk.stl"
    junk.write_bytes(b"\x00\x01garbage")
    with pytest.raises(dualasm.MeshError, match="junk.stl"):
        plan_grasps(junk)
    with pytest.raises(dualasm.MeshError, match="unit must be a positive number"):
        plan_grasps(mm, unit=-1)
    with pytest.raises(dualasm.MeshError, match="mesh must be a file path"):
        plan_grasps(42)
    # A mesh in millimetres with the right unit plans like the metre mesh.
    assert load_part(mm, unit=0.001).bounds[1] == pytest.approx([0.03, 0.02, 0.015])


def test_settings_are_checked_and_hashed():
    with pytest.raises(dualasm.InputError, match=r"GraspPlannerSettings.facet_cos must be in"):
        GraspPlannerSettings(facet_cos=1.5)
    with pytest.raises(dualasm.InputError, match=r"rotation_steps must be an integer"):
        GraspPlannerSettings(rotation_steps=2.5)
    with pytest.raises(dualasm.InputError, match=r"spacing must be finite"):
        GraspPlannerSettings(spacing=float("nan"))
    with pytest.raises(dualasm.InputError, match=r"unknown grasp planner settings \['bogus'\]"):
        GraspPlannerSettings.from_dict({"bogus": 1})
    s = GraspPlannerSettings()
    assert GraspPlannerSettings.from_dict(s.to_dict()) == s
    hashes = {s.sha256}
    for name, value in s.to_dict().items():
        bumped = {**s.to_dict(), name: value + 1 if isinstance(value, int) else value * 0.9}
        hashes.add(GraspPlannerSettings.from_dict(bumped).sha256)
    assert len(hashes) == len(s.to_dict()) + 1
    with pytest.raises(dualasm.InputError, match="settings must be a GraspPlannerSettings"):
        plan_grasps(trimesh.creation.box(BOX), settings={"seed": 1})
