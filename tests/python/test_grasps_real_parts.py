"""Grasps on parts a user brings (issue 13, item 1): fingertip pinches at several pad depths,
a penetration tolerance instead of "no touching", surface (antipodal) contacts for curved and
finely tessellated surfaces, and a funnel that names what the hand hit.

The parts are made here with trimesh. Every accepted grasp is re-checked independently of the
planner: python-fcl for the pieces that must not touch the part, trimesh queries for how deep
the fingers sink into it, the contacts on the surface and their normals in the friction cone.
"""

from __future__ import annotations

import fcl
import numpy as np
import pytest
import trimesh

from dualasm.grasps import GraspPlannerSettings, GraspStatus, Hand, load_part, plan_grasps
from dualasm.grasps import planner as planner_mod
from dualasm.pipeline import _grasp_reasons


@pytest.fixture(scope="module")
def hand():
    return Hand.robotiq_2f85()


# ------------------------------------------------------------------------ parts
def block_25mm():
    """40 x 30 x 25 mm, lying on the table: bottom at z = 0."""
    m = trimesh.creation.box((0.040, 0.030, 0.025))
    m.apply_translation((0, 0, 0.0125))
    return m


def key_plate():
    """60 mm long (x), 12 mm wide (y), 3 mm thick (z); its +x end goes into a lock."""
    return trimesh.creation.box((0.060, 0.012, 0.003))


def pin(sections: int):
    """Diameter 12 mm, 40 mm long along z."""
    return trimesh.creation.cylinder(radius=0.006, height=0.040, sections=sections)


def blob():
    """A smooth organic lump about 80 x 64 x 52 mm: an icosphere subdivided, perturbed by
    low-order waves, scaled."""
    m = trimesh.creation.icosphere(subdivisions=4, radius=1.0)
    v = m.vertices
    r = (
        1
        + 0.15 * np.sin(3 * v[:, 0] + 1.0) * np.cos(2 * v[:, 1] + 2.0)
        + 0.1 * np.sin(2 * v[:, 2] + 0.5)
    )
    return trimesh.Trimesh(v * r[:, None] * np.array([0.040, 0.032, 0.026]), m.faces)


def capsule():
    """Radius 15 mm, 70 mm long."""
    return trimesh.creation.capsule(height=0.040, radius=0.015, count=[32, 32])


PARTS = {
    "block_25mm": block_25mm,
    "key_plate": key_plate,
    "pin_96": lambda: pin(96),
    "pin_24": lambda: pin(24),
    "blob": blob,
    "capsule": capsule,
}


@pytest.fixture(scope="module")
def planned(hand):
    out = {}
    for name, make in PARTS.items():
        mesh = make()
        out[name] = (mesh, plan_grasps(mesh, hand=hand, name=name))
    return out


# ------------------------------------------------------------------------ helpers
def hand_vertices(hand, T, width) -> np.ndarray:
    """Every hand piece's vertices at jaw ``width`` in the part frame, (V, 3)."""
    v = np.vstack([p.vertices_at(width) for p in hand.pieces])
    return v @ T[:3, :3].T + T[:3, 3]


def fingertip_z(hand) -> float:
    return max(float(p.vertices[:, 2].max()) for p in hand.pieces if p.moves != 0)


def contact_depth_from_tip(hand, gs) -> np.ndarray:
    """(N,) m from each grasp's contacts to the fingertips, along the approach z."""
    mid = gs.contacts.mean(axis=1)
    z_c = np.einsum("ij,ij->i", mid - gs.poses[:, :3, 3], gs.poses[:, :3, 2])
    return fingertip_z(hand) - z_c


def around_axis(gs, axis=(0, 0, 1), tol=0.1) -> np.ndarray:
    """Grasps whose closing axis is perpendicular to ``axis`` (around it, not end to end)."""
    return np.abs(gs.poses[:, :3, 1] @ np.asarray(axis, float)) < tol


def fcl_bvh(vertices, faces) -> fcl.BVHModel:
    m = fcl.BVHModel()
    m.beginModel(len(vertices), len(faces))
    m.addSubModel(np.asarray(vertices, float), np.asarray(faces, np.int64))
    m.endModel()
    return m


def fcl_hits(piece_model, part_obj, T_part_piece) -> bool:
    obj = fcl.CollisionObject(piece_model, fcl.Transform(T_part_piece[:3, :3], T_part_piece[:3, 3]))
    return fcl.collide(obj, part_obj, fcl.CollisionRequest(), fcl.CollisionResult()) > 0


def normal_cone_angles(mesh, points, directions, tol=1e-7) -> np.ndarray:
    """Per point (M, 3) on ``mesh``: the angle (rad) from the unit direction (M, 3) to the
    convex cone spanned by the outward normals of the faces within ``tol`` m of the
    point's nearest distance to the mesh (scipy nnls: the cone's point closest to the
    direction is cos(angle) long, its distance sin(angle))."""
    from scipy.optimize import nnls

    tris = mesh.triangles
    out = np.empty(len(points))
    # trimesh's candidates (an r-tree box query) hold every face as near as the nearest.
    candidates = trimesh.proximity.nearby_faces(mesh, points)
    for k, (p, d, cand) in enumerate(zip(points, directions, candidates)):
        cand = np.asarray(cand, dtype=np.int64)
        near = trimesh.triangles.closest_point(tris[cand], np.broadcast_to(p, (len(cand), 3)))
        dist = np.linalg.norm(near - p, axis=1)
        N = mesh.face_normals[cand[dist <= dist.min() + tol]]
        lam, r = nnls(N.T, d)
        length = np.linalg.norm(N.T @ lam)
        out[k] = np.arctan2(r, length) if length > 0 else np.pi / 2
    return out


def check_grasps_independently(mesh, gs, hand):
    """The checks of issue 13 on every grasp of ``gs``, none through the planner's code."""
    s = gs.settings
    tol = s.penetration_tol
    n = len(gs)
    assert n > 0
    # Jaw width within the stroke (and room to open past the part).
    assert (gs.widths >= hand.min_width).all()
    assert (gs.widths <= hand.max_width - s.min_open_slack + 1e-12).all()

    # Contacts on the surface (0.5 mm), the closing line inside the friction-widened normal
    # cone at both: the cone spanned by the normals of the mesh faces nearest the contact
    # (one face inside a face; both faces on an edge, all on a vertex), 2 deg of slack.
    pts = gs.contacts.reshape(-1, 3)
    _, dist, _ = trimesh.proximity.closest_point(mesh, pts)
    assert dist.max() <= 5e-4, dist.max()
    y = gs.poses[:, :3, 1]
    limit = np.arctan(s.friction) + np.radians(2.0)
    angles = normal_cone_angles(mesh, pts, np.stack([y, -y], axis=1).reshape(-1, 3))
    assert angles.max() <= limit, np.degrees(angles.max())
    np.testing.assert_allclose(
        gs.contacts[:, 0] - gs.contacts[:, 1], gs.widths[:, None] * y, atol=1e-9
    )

    # The pieces that do not move (palm, coupling) never touch the part; the fingers backed
    # off by the tolerance do not either (python-fcl).
    part_obj = fcl.CollisionObject(fcl_bvh(mesh.vertices, mesh.faces), fcl.Transform())
    models = {p.name: fcl_bvh(p.vertices, p.faces) for p in hand.pieces}
    for T, w in zip(gs.poses, gs.widths):
        for p in hand.pieces:
            width = w if p.moves == 0 else min(w + 2 * tol, hand.max_width)
            assert not fcl_hits(models[p.name], part_obj, T @ p.transform(width)), p.name

    # How deep the fingers sink at the grasp width, measured both ways with trimesh: part
    # surface samples inside a finger (convex: depth = distance to its nearest face plane),
    # finger vertices inside the part (signed distance).
    samples = np.vstack(
        [mesh.vertices, trimesh.sample.sample_surface(mesh, 4000, seed=0)[0]]
    )  # fmt: skip
    finger_vertices = []
    for T, w in zip(gs.poses, gs.widths):
        local = (samples - T[:3, 3]) @ T[:3, :3]  # TCP frame
        for p in (p for p in hand.pieces if p.moves != 0):
            fm = trimesh.Trimesh(p.vertices_at(w), p.faces, process=False)
            assert fm.is_convex
            depth = np.einsum("ij,ij->i", fm.face_normals, fm.vertices[fm.faces[:, 0]])
            d = (depth[None, :] - local @ fm.face_normals.T).min(axis=1)
            assert d.max() <= tol + 1e-6, (p.name, d.max())
            finger_vertices.append(fm.vertices @ T[:3, :3].T + T[:3, 3])
    inside = trimesh.proximity.signed_distance(mesh, np.vstack(finger_vertices))
    assert inside.max() <= tol + 1e-6, inside.max()


# ------------------------------------------------------------------------ today's failures
def test_block_25mm_on_the_table_gets_grasps_clear_of_the_table(planned, hand):
    mesh, gs = planned["block_25mm"]
    assert gs.status is GraspStatus.FOUND
    lowest = np.array([hand_vertices(hand, T, w)[:, 2].min() for T, w in zip(gs.poses, gs.widths)])
    clear = lowest >= 0.0 - 1e-3
    assert clear.sum() >= 10, clear.sum()
    # Among them fingertip pinches straight from above: contacts within 5 mm of the tips.
    tip = contact_depth_from_tip(hand, gs)
    from_above = clear & (tip <= 0.005 + 1e-9) & (gs.poses[:, 2, 2] < -0.99)
    assert from_above.sum() >= 4, (from_above.sum(), clear.sum())
    # The paper's grasp (contacts at the pad centre) cannot clear the table here: a contact
    # 2 mm (border_margin) below the top is 23 mm up, the fingertips 23.75 mm beyond it.
    centre = plan_grasps(mesh, hand=hand, settings=GraspPlannerSettings(depth_steps=1))
    low = [hand_vertices(hand, T, w)[:, 2].min() for T, w in zip(centre.poses, centre.widths)]
    assert min(low) < -1e-3 and max(low) < -0.5e-3
    check_grasps_independently(mesh, gs.subset(np.flatnonzero(clear)), hand)


def test_contacts_sit_at_three_or_more_pad_depths_one_at_the_fingertip(planned, hand):
    _, gs = planned["block_25mm"]
    tip = np.round(contact_depth_from_tip(hand, gs), 6)
    depths = np.unique(tip)
    assert len(depths) >= 3, depths
    assert depths.min() <= 0.005 + 1e-9
    # ... all of them on the fingers' flat inner faces (for the 2F-85 they run from the pad
    # to the fingertip), the deepest tip_margin (1.5 mm) short of the tip.
    assert tip.min() >= gs.settings.tip_margin - 1e-9
    deepest = fingertip_z(hand) - gs.settings.tip_margin
    np.testing.assert_allclose(planner_mod.pad_depths(gs.settings, hand), [0, deepest / 2, deepest])
    for p in (p for p in hand.pieces if p.moves != 0):
        v = p.vertices_at(0.0)
        face = v[np.abs(v[:, 1]) < 1e-9]  # the inner face, on the closing plane at width 0
        assert face[:, 2].max() >= deepest and face[:, 2].min() <= 0.0


def test_key_plate_is_pinched_by_the_fingertips_at_its_end(planned, hand):
    mesh, gs = planned["key_plate"]
    assert gs.status is GraspStatus.FOUND
    tip = contact_depth_from_tip(hand, gs)
    pinch = (tip <= 0.005 + 1e-9) & (np.abs(gs.widths - 0.003) < 1e-6)
    assert pinch.sum() >= 8
    # The hand stays within 15 mm of the plate's -x end: 45 mm of the key are free for the lock.
    reach = np.array([hand_vertices(hand, T, w)[:, 0].max() for T, w in zip(gs.poses, gs.widths)])
    end_grip = pinch & (reach <= -0.030 + 0.015)
    assert end_grip.any()
    check_grasps_independently(mesh, gs, hand)


def test_finely_tessellated_pin_gets_grasps_around_its_axis(planned, hand):
    _, fine = planned["pin_96"]
    _, coarse = planned["pin_24"]
    n_fine, n_coarse = int(around_axis(fine).sum()), int(around_axis(coarse).sum())
    assert n_fine >= 20, fine.message
    assert 0.5 <= n_fine / n_coarse <= 2.0, (n_fine, n_coarse)
    assert fine.stats["contacts_antipodal"] > 0
    # Without the surface source only the end faces are paired (what the planner did before).
    no_surface = GraspPlannerSettings(antipodal_samples=0)
    facets_only = plan_grasps(pin(96), hand=hand, settings=no_surface)
    assert around_axis(facets_only).sum() < n_fine / 4


def test_a_coarse_16_sided_pin_is_grasped_around_its_axis_like_a_round_one(hand):
    """Its 22.5 deg edges are tessellation, not edges to keep off (sharp_cos): before, every
    surface point lay within the margin of one and only the end faces were pinched."""
    counts = {n: int(around_axis(plan_grasps(pin(n), hand=hand)).sum()) for n in (16, 256)}
    assert counts[16] >= 20, counts
    assert 0.75 <= counts[16] / counts[256] <= 1.33, counts
    # Every 18 deg edge counted as sharp: the surface source keeps off all of them, and the
    # pin is grasped as a prism, on its edges (the edge source).
    strict = plan_grasps(pin(16), hand=hand, settings=GraspPlannerSettings(sharp_cos=0.95))
    assert strict.stats["contacts_antipodal"] < strict.stats["contacts_edge"] / 4, strict.message


@pytest.mark.parametrize("name", ["blob", "capsule"])
def test_curved_parts_get_many_grasps(planned, name):
    _, gs = planned[name]
    assert gs.status is GraspStatus.FOUND and len(gs) >= 20, gs.message
    assert gs.stats["contacts_antipodal"] > 0


@pytest.mark.parametrize("name", ["pin_96", "pin_24", "blob", "capsule"])
def test_every_grasp_passes_the_independent_checks(planned, hand, name):
    mesh, gs = planned[name]
    check_grasps_independently(mesh, gs, hand)


# ------------------------------------------------------------------------ tolerance, funnel
def test_penetration_tolerance_is_a_setting(hand):
    mesh = blob()
    counts = {}
    for tol in (0.0, 0.001, 0.003):
        gs = plan_grasps(mesh, hand=hand, settings=GraspPlannerSettings(penetration_tol=tol))
        counts[tol] = len(gs)
        if len(gs):
            fingers = gs.poses  # the planner's own check, at its definition: w + 2 tol free
            assert not planner_mod.hand_collides(
                mesh, hand, np.minimum(gs.widths + 2 * tol + 2e-4, hand.max_width), fingers
            ).any()
    assert counts[0.0] <= counts[0.001] <= counts[0.003] and counts[0.003] > counts[0.0]


def test_funnel_says_which_piece_hit_and_why_pairs_died(planned, hand):
    _, gs = planned["blob"]
    st = gs.stats
    names = [p.name for p in hand.pieces]
    for p in names:
        assert f"hit_open_{p}" in st
    fingers = [p.name for p in hand.pieces if p.moves != 0]
    for p in fingers:
        assert f"hit_grasp_{p}" in st
    rejected = st["collide_open"] + st["collide_grasp"]
    assert rejected + len(gs) == st["poses"]
    # every rejected pose is blamed on at least one piece
    assert sum(st[f"hit_open_{p}"] for p in names) >= st["collide_open"]
    assert sum(st[f"hit_grasp_{p}"] for p in fingers) >= st["collide_grasp"]
    reasons = _grasp_reasons(gs)
    assert any(k.startswith("finger_") and "sinks > 1 mm" in k for k in reasons), reasons
    assert reasons.get("contact pairs outside the friction cone (mu 0.5)", 0) > 0, reasons
    assert reasons.get("contact pairs wider than the stroke", 0) > 0, reasons  # 100 mm long
    assert "hits the part" in gs.message or gs.status is GraspStatus.FOUND

    # A part whose walls stop the palm: a 60 mm cube with a 30 mm wide, 50 mm deep slot;
    # the fingers reach into the slot to pinch a wall, the palm lands on the rim.
    slotted = trimesh.boolean.difference(
        [trimesh.creation.box((0.06, 0.06, 0.06)), _slot()], engine="manifold"
    )
    gs = plan_grasps(slotted, hand=hand, name="slotted")
    assert gs.stats["hit_open_palm"] > 0
    assert any(k.startswith("palm hits the part") for k in _grasp_reasons(gs))


def _slot():
    s = trimesh.creation.box((0.03, 0.08, 0.05))
    s.apply_translation((0, 0, 0.03))
    return s


def test_nothing_to_pinch_still_says_why(hand):
    cube = trimesh.creation.box((0.1, 0.1, 0.1))
    gs = plan_grasps(cube, hand=hand, name="cube")
    assert gs.status is GraspStatus.TOO_WIDE and len(gs) == 0
    ball = trimesh.creation.icosphere(subdivisions=3, radius=0.06)  # 120 mm: too wide
    gs = plan_grasps(ball, hand=hand, name="ball")
    assert gs.status is GraspStatus.TOO_WIDE and "wider than the jaw" in gs.message, gs.message


def test_new_settings_are_checked_and_change_the_db_key():
    import dualasm

    s = GraspPlannerSettings()
    assert (s.penetration_tol, s.depth_steps, s.friction) == (0.001, 3, 0.5)
    assert s.antipodal_samples > 0
    for bad in ({"penetration_tol": -1e-3}, {"depth_steps": 0}, {"friction": 0.0}):
        with pytest.raises(dualasm.InputError, match=f"GraspPlannerSettings.{next(iter(bad))}"):
            GraspPlannerSettings(**bad)
    assert GraspPlannerSettings(depth_steps=1).sha256 != s.sha256
    assert planner_mod.PLANNER_VERSION >= 2  # sets planned before depths/antipodal: replanned


def test_one_depth_is_the_papers_grasp(hand):
    gs = plan_grasps(
        block_25mm(), hand=hand, settings=GraspPlannerSettings(depth_steps=1, antipodal_samples=0)
    )
    o, y = gs.poses[:, :3, 3], gs.poses[:, :3, 1]
    np.testing.assert_allclose(o + gs.widths[:, None] / 2 * y, gs.contacts[:, 0], atol=1e-12)


def test_same_seed_same_grasps(hand):
    a = plan_grasps(blob(), hand=hand, settings=GraspPlannerSettings(seed=3))
    b = plan_grasps(blob(), hand=hand, settings=GraspPlannerSettings(seed=3))
    for k in a.ARRAYS:
        assert getattr(a, k).tobytes() == getattr(b, k).tobytes(), k


def test_part_loads_once(hand):
    part = load_part(pin(96), name="pin")
    assert plan_grasps(part, hand=hand).part_name == "pin"


# ------------------------------------------------------------------------ grasp-suite targets
def test_grasp_count_does_not_depend_on_the_tessellation(hand):
    """A 16-sided and a 256-sided Ø12 pin: the same number of grasps within 10 % (mean of
    three seeds: one seed's count varies by about 5 %), and every grasp of the coarse one
    passes the independent checks."""
    counts = {}
    for n in (16, 256):
        sets = [
            plan_grasps(pin(n), hand=hand, settings=GraspPlannerSettings(seed=k))
            for k in range(3)
        ]  # fmt: skip
        counts[n] = float(np.mean([len(gs) for gs in sets]))
        # Both sources' grasps are thinned in pose space: no two kept grasps are near.
        T = sets[0].poses
        assert len(planner_mod.thin_poses(T, 0.010, sets[0].settings.pose_angle, hand)) == len(T)
    assert abs(counts[16] - counts[256]) <= 0.10 * max(counts.values()), counts
    assert min(counts.values()) >= 20, counts
    coarse = plan_grasps(pin(16), hand=hand)
    check_grasps_independently(pin(16), coarse, hand)
    # Without thinning the count follows the sampling, not the part.
    loose = GraspPlannerSettings(spacing=0.005, pose_angle=0.2)
    assert len(plan_grasps(pin(16), hand=hand, settings=loose)) > 1.5 * len(coarse)


def test_a_5mm_cube_on_the_table_is_pinched_by_the_fingertips_clear_of_it(hand):
    """A 5 mm cube lying on the table (z = 0 its bottom): some grasp keeps every vertex of
    every hand piece at or above the table top, checked with trimesh on the piece meshes,
    and those grasps pass the independent checks."""
    cube = trimesh.creation.box((0.005, 0.005, 0.005))
    cube.apply_translation((0, 0, 0.0025))
    gs = plan_grasps(cube, hand=hand, name="cube5")
    assert gs.status is GraspStatus.FOUND, gs.message
    clear = []
    for i, (T, w) in enumerate(zip(gs.poses, gs.widths)):
        lowest = min(
            trimesh.Trimesh(p.vertices_at(w), p.faces, process=False)
            .apply_transform(T)
            .vertices[:, 2]
            .min()
            for p in hand.pieces
        )
        if lowest >= 0.0:
            clear.append(i)
    assert len(clear) >= 1
    sub = gs.subset(np.array(clear))
    # Fingertip pinches from above: contacts tip_margin (1.5 mm) from the tips.
    np.testing.assert_allclose(contact_depth_from_tip(hand, sub), gs.settings.tip_margin, atol=1e-6)
    assert (sub.poses[:, 2, 2] < -0.99).all()
    check_grasps_independently(cube, sub, hand)
    # At the old deepest contact (the pad's tip end, 5 mm from the fingertips) none clears.
    old = plan_grasps(cube, hand=hand, settings=GraspPlannerSettings(tip_margin=0.005))
    assert all(hand_vertices(hand, T, w)[:, 2].min() < 0.0 for T, w in zip(old.poses, old.widths))


def test_cone_is_pinched_on_its_rim_and_apex_not_face_to_face(hand):
    """A cone Ø40 x 40 mm (64 sections): its side faces' normals are 26.54 deg off the
    horizontal, so a face pinch across its axis needs mu >= 0.4994, 0.03 deg inside the cone
    of mu 0.5 -- no margin; base against side needs more (116.6 deg apart). Its grasps come
    from its edges and vertices: across the base rim (the rim's normal cone spans from the
    base normal to the side normal, the horizontal chord inside it), from the rim to the
    opposite side, apex to base. Every grasp has a contact on the rim or the apex, and
    passes the independent checks (its closing line inside the widened normal cone there)."""
    cone = trimesh.creation.cone(0.02, 0.04, sections=64)
    side = cone.face_normals[cone.face_normals[:, 2] > -0.99]
    assert np.allclose(np.degrees(np.arcsin(side[:, 2])), 26.5374, atol=1e-3)
    gs = plan_grasps(cone, hand=hand, name="cone")
    assert gs.status is GraspStatus.FOUND and len(gs) >= 20, gs.message
    assert gs.stats["contacts_facet"] == gs.stats["contacts_antipodal"] == 0
    assert gs.stats["contacts_edge"] > 0 and "on edges" in gs.message
    c = gs.contacts  # (N, 2, 3); the rim is z = 0, radius 20 mm; the apex (0, 0, 40 mm)
    rim = (np.abs(c[..., 2]) < 1e-9) & (np.abs(np.linalg.norm(c[..., :2], axis=-1) - 0.02) < 2e-4)
    apex = np.linalg.norm(c - [0, 0, 0.04], axis=-1) < 1e-9
    assert (rim | apex).any(axis=1).all()
    across = rim.all(axis=1) & (np.abs(gs.poses[:, 2, 1]) < 1e-6)  # rim to rim, horizontal
    assert across.sum() >= 4, across.sum()
    check_grasps_independently(cone, gs, hand)
    # Without edge contacts the same cone gets none at mu 0.5; with a friction that leaves
    # margin the face pinches are found too.
    no_edges = GraspPlannerSettings(friction=1.5)
    grippy = plan_grasps(cone, hand=hand, settings=no_edges)
    assert grippy.stats["contacts_antipodal"] > 0
    check_grasps_independently(cone, grippy, hand)


def test_edge_contacts_keep_off_parts_whose_faces_are_pinched(hand):
    """Edge contacts are only sampled where the face sources found none (the edges of
    facets without a contact): a box and a hex prism keep the face grasps alone. The key
    plate's 3 mm faces are too narrow for a face contact 2 mm inside their border, so its
    edges between two of them are sampled, and only those."""
    for mesh in (trimesh.creation.box((0.04, 0.03, 0.02)), pin(6)):
        gs = plan_grasps(mesh, hand=hand)
        assert gs.stats["contacts_edge"] == 0 and gs.stats["edge_points"] == 0, gs.message
    gs = plan_grasps(key_plate(), hand=hand)
    assert gs.stats["contacts_edge"] > 0, gs.message
    c = np.abs(gs.contacts)
    side = np.isclose(c[..., 0], 0.030) | np.isclose(c[..., 1], 0.006)
    big_border = np.isclose(c[..., 2], 0.0015) & side  # the 60 x 12 mm faces' borders
    assert not big_border.any(), gs.contacts[big_border.any(axis=1)]
    assert (side & np.isclose(c[..., 0], 0.030) & np.isclose(c[..., 1], 0.006)).any()


def test_a_wrongly_oriented_closing_line_fails_the_edge_check():
    """The independent check can fail: on the cone's rim, a horizontal chord is inside the
    rim's widened normal cone (0 deg); tilted 30 deg up, past the side normal (26.5 deg), it
    is 3.5 deg outside the cone and within mu 0.5's 26.6 deg; tilted 60 deg, 33.5 deg out."""
    cone = trimesh.creation.cone(0.02, 0.04, sections=64)
    p = np.array([[0.02, 0.0, 0.0]] * 3)
    tilt = np.radians([0.0, 30.0, 60.0])
    d = np.column_stack([np.cos(tilt), np.zeros(3), np.sin(tilt)])
    a = np.degrees(normal_cone_angles(cone, p, d))
    np.testing.assert_allclose(a, [0.0, 30 - 26.5374, 60 - 26.5374], atol=0.05)


def test_overlapping_shells_are_grasped_like_their_union(hand):
    """A cross of two boxes exported as two overlapping closed shells (as convex
    decompositions like pybullet's VHACD meshes are): the faces inside the other box are
    inside the part, so no contact is sampled there and no ray exits there. Every contact
    lies on the outside (0.5 mm out along its face normal the point is inside neither box:
    an analytic test), and the shells get as many grasps as their boolean union, within 10 %."""
    a = trimesh.creation.box((0.060, 0.020, 0.020)).subdivide().subdivide()
    b = trimesh.creation.box((0.020, 0.060, 0.020)).subdivide().subdivide()
    cross = trimesh.util.concatenate([a, b])  # two shells, the centre cube in both
    assert len(cross.split(only_watertight=False)) == 2
    gs = plan_grasps(cross, hand=hand, name="cross")
    pts = gs.contacts.reshape(-1, 3)
    _, _, tri = trimesh.proximity.closest_point(cross, pts)
    probe = pts + 5e-4 * cross.face_normals[tri]

    def inside(half):
        return (np.abs(probe) < np.asarray(half) - 1e-9).all(axis=1)

    assert not (inside((0.030, 0.010, 0.010)) | inside((0.010, 0.030, 0.010))).any()
    assert gs.stats["faces_interior"] > 0
    check_grasps_independently(cross, gs, hand)
    union = trimesh.boolean.union([a, b], engine="manifold")
    assert len(union.split(only_watertight=False)) == 1
    one = plan_grasps(union, hand=hand, name="cross-union")
    assert len(gs) >= 0.9 * len(one) > 0, (len(gs), len(one))


def test_one_rotation_step_approaches_straight_down():
    """With the table's down direction, each contact pair's rotation steps hold the approach
    closest to straight down (down projected off the closing line), turned from the fixed
    steps by at most half a step; a closing line along the vertical keeps the fixed steps."""
    rng = np.random.default_rng(7)
    y = rng.normal(size=(200, 3))
    y /= np.linalg.norm(y, axis=1, keepdims=True)
    z0 = np.zeros((200, 3))
    c = {"p": z0, "q": z0, "y": y, "width": np.full(200, 0.02), "n_p": y, "n_q": -y,
         "fa": np.zeros(200, np.int64), "fb": np.zeros(200, np.int64)}  # fmt: skip
    s, hand = GraspPlannerSettings(), Hand.robotiq_2f85()
    down = np.array([0.3, -0.2, -0.93])
    down /= np.linalg.norm(down)
    y[0] = -down  # a vertical closing line: no approach is more downward than another
    fixed = planner_mod._poses(c, s, hand)["poses"].reshape(200, -1, 4, 4)
    turned = planner_mod._poses(c, s, hand, down=down)["poses"].reshape(200, -1, 4, 4)
    want = down - (y @ down)[:, None] * y
    want = want[1:] / np.linalg.norm(want[1:], axis=1, keepdims=True)
    best = np.einsum("nkj,nj->nk", turned[1:, :, :3, 2], want).max(axis=1)
    np.testing.assert_allclose(best, 1.0, atol=1e-12)
    assert (np.einsum("nkj,nj->nk", fixed[1:, :, :3, 2], want).max(axis=1) < 1 - 1e-6).mean() > 0.9
    np.testing.assert_allclose(turned[0], fixed[0], atol=0)
    # Turned by at most half a step (22.5 deg) about the same closing line.
    cos = np.einsum("nkj,nkj->nk", turned[:, :, :3, 2], fixed[:, :, :3, 2])
    assert cos.min() >= np.cos(np.pi / s.rotation_steps) - 1e-12
    np.testing.assert_allclose(turned[:, :, :3, 1], fixed[:, :, :3, 1], atol=0)


def test_bunny_is_picked_from_above_in_its_most_probable_placement(hand):
    """pybullet_data's bunny scaled to 70 mm (as in bench/grasps_suite.py): its table-clear
    grasps need the approach within a few degrees of straight down (its fingertips reach
    to 10 mm above the table); the fixed rotation steps missed them by luck of the
    sampling. The set now holds some, each passing the independent checks."""
    pybullet_data = pytest.importorskip("pybullet_data")
    import os

    from dualasm.placement import stable_placements

    mesh = trimesh.load(os.path.join(pybullet_data.getDataPath(), "bunny.obj"), force="mesh")
    mesh.apply_scale(0.070 / mesh.extents.max())
    mesh.apply_translation(-mesh.bounds.mean(axis=0))
    gs = plan_grasps(mesh, hand=hand, name="bunny")
    place = stable_placements(mesh)[0]
    T = place.T_table_part
    low = np.array([(hand_vertices(hand, T @ P, w) @ np.eye(3)[2]).min()
                    for P, w in zip(gs.poses, gs.widths)])  # fmt: skip
    clear = np.flatnonzero(low >= 0.0)
    assert len(clear) >= 1, len(gs)
    down = -T[2, :3]
    assert (gs.poses[clear, :3, 2] @ down).max() > 0.99
    check_grasps_independently(mesh, gs.subset(clear), hand)


@pytest.mark.parametrize(
    "rel", ["bunny.obj", "lego/lego.obj", "objects/mug.obj", "teddy2_VHACD_CHs.obj"]
)
def test_suite_meshes_with_edge_contacts_pass_the_independent_checks(hand, rel):
    """Coarse organic and rough meshes of the grasp suite (bench/grasps_suite.py) whose sharp
    creases get edge contacts: every grasp, of all three sources, passes the checks."""
    pybullet_data = pytest.importorskip("pybullet_data")
    import os

    mesh = trimesh.load(os.path.join(pybullet_data.getDataPath(), rel), force="mesh")
    mesh.apply_scale(0.070 / mesh.extents.max())
    mesh.apply_translation(-mesh.bounds.mean(axis=0))
    gs = plan_grasps(mesh, hand=hand, name=rel)
    assert gs.stats["contacts_edge"] > 0, gs.message
    check_grasps_independently(mesh, gs, hand)


def test_edge_cone_angle_matches_a_least_squares_cone():
    """The edge source's closed-form angle from a direction to an edge's normal arc equals
    the angle to the cone spanned by the two normals computed by non-negative least
    squares (the independent check's method), over random edges and directions."""
    from scipy.optimize import nnls

    from dualasm.grasps.edges import arc_angle

    rng = np.random.default_rng(3)
    n1, n2, y = (rng.normal(size=(500, 3)) for _ in range(3))
    n1, n2, y = (v / np.linalg.norm(v, axis=1, keepdims=True) for v in (n1, n2, y))
    got = arc_angle(y, n1, n2)
    want = []
    for a, b, d in zip(n1, n2, y):
        lam, r = nnls(np.column_stack([a, b]), d)
        length = np.linalg.norm(lam[0] * a + lam[1] * b)
        want.append(np.arctan2(r, length) if length > 0 else np.pi / 2)
    want = np.array(want)
    # Beyond 90 deg the cone's nearest point is its apex (nnls: pi / 2); the arc's nearest
    # direction is then farther still: compare where the arc is within 90 deg.
    near = got < np.pi / 2 - 1e-6
    assert near.sum() > 200
    np.testing.assert_allclose(got[near], want[near], atol=1e-9)
    assert (want[~near] >= np.pi / 2 - 1e-6).all()
