"""Collision scene: hand-only prefilter vs python-fcl, properties, containment, full states."""

from __future__ import annotations

from collections import Counter
from pathlib import Path

import fcl
import numpy as np
import pytest
import trimesh
from scipy.spatial.transform import Rotation

import dualasm
from dualasm import InputError, MeshWarning, Scene

ROOT = Path(__file__).resolve().parents[2]
REFERENCE = ROOT.parent / "shared" / "reference" / "nextage"
TABLE_Z = -0.15
PART_AT = np.array([0.40, -0.18, TABLE_Z])
JAW = 0.06


def pose(xyz=(0, 0, 0), R=None) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = xyz
    if R is not None:
        T[:3, :3] = R
    return T


def part_mesh() -> trimesh.Trimesh:
    """A ~1.3k-triangle part: a box with a rounded top (icosphere union-free: a capsule)."""
    m = trimesh.creation.capsule(height=0.04, radius=0.025, count=[24, 24])
    m.apply_translation([0, 0, 0.045])
    return m


def random_hand_poses(n: int, seed: int, centre=PART_AT, spread=0.12) -> np.ndarray:
    rng = np.random.default_rng(seed)
    T = np.tile(np.eye(4), (n, 1, 1))
    T[:, :3, :3] = Rotation.random(n, random_state=seed).as_matrix()
    T[:, :3, 3] = centre + rng.uniform([-spread, -spread, -0.03], [spread, spread, 0.16], (n, 3))
    return T


@pytest.fixture(scope="module")
def hand() -> dualasm.Hand:
    return dualasm.Hand.robotiq_2f85()


@pytest.fixture(scope="module")
def scene(hand) -> Scene:
    s = Scene(hand=hand)
    s.set_table(TABLE_Z, size=(0.8, 1.4), center=(0.55, 0.0))
    s.add_object("part", part_mesh(), pose(PART_AT))
    return s


# ------------------------------------------------------------------ python-fcl reference
def fcl_bvh(vertices, faces) -> fcl.BVHModel:
    m = fcl.BVHModel()
    m.beginModel(len(vertices), len(faces))
    m.addSubModel(np.asarray(vertices, float), np.asarray(faces, np.int64))
    m.endModel()
    return m


def fcl_tf(T) -> fcl.Transform:
    return fcl.Transform(T[:3, :3], T[:3, 3])


def fcl_hand_answers(hand, width, T_world_tcp, targets) -> np.ndarray:
    """Surface answers of python-fcl: any piece vs any (geometry, T_world) target."""
    pieces = [hand.model.piece_mesh(i) for i in range(len(hand.model.piece_names))]
    geoms = [fcl_bvh(p.vertices, p.faces) for p in pieces]
    T_tcp_piece = hand.piece_poses(width)
    objs = [fcl.CollisionObject(g, fcl_tf(T)) for g, T in targets]
    out = np.zeros(len(T_world_tcp), bool)
    req = fcl.CollisionRequest()
    for i, T in enumerate(T_world_tcp):
        for g, Tp in zip(geoms, T_tcp_piece):
            piece = fcl.CollisionObject(g, fcl_tf(T @ Tp))
            if any(fcl.collide(piece, o, req, fcl.CollisionResult()) for o in objs):
                out[i] = True
                break
    return out


def winding_inside(points, vertices, faces) -> np.ndarray:
    """Generalised winding number (an independent inside test): > 0.5 inside."""
    tri = vertices[faces]  # (F, 3, 3)
    a = tri[None, :, 0, :] - points[:, None, :]
    b = tri[None, :, 1, :] - points[:, None, :]
    c = tri[None, :, 2, :] - points[:, None, :]
    la, lb, lc = (np.linalg.norm(x, axis=2) for x in (a, b, c))
    det = np.einsum("pfi,pfi->pf", a, np.cross(b, c))
    den = (
        la * lb * lc
        + lc * np.einsum("pfi,pfi->pf", a, b)
        + la * np.einsum("pfi,pfi->pf", b, c)
        + lb * np.einsum("pfi,pfi->pf", c, a)
    )
    return np.abs(np.arctan2(det, den).sum(axis=1) / (2 * np.pi)) > 0.5


def test_differential_vs_python_fcl(scene, hand):
    """10,000 random hand poses around a part on the table: zero disagreements."""
    T = random_hand_poses(10_000, seed=3)
    part = part_mesh()
    table = fcl.Box(0.8, 1.4, 0.05)
    T_table = pose((0.55, 0.0, TABLE_Z - 0.025))
    targets = [(table, T_table), (fcl_bvh(part.vertices, part.faces), pose(PART_AT))]
    expected = fcl_hand_answers(hand, JAW, T, targets)
    assert 0.2 < expected.mean() < 0.8, "poses should both hit and miss"

    scene.containment = False
    try:
        surface = scene.check_hand(JAW, T, against=("table", "part"))
    finally:
        scene.containment = True
    assert np.flatnonzero(surface != expected).tolist() == []

    # With containment: additionally a piece inside the part, or the part inside a piece.
    ours = scene.check_hand(JAW, T, against=("table", "part"))
    assert np.all(ours >= expected)
    extra = np.flatnonzero(ours & ~expected)
    T_tcp_piece = hand.piece_poses(JAW)
    for i in extra:
        inside = False
        for k, Tp in enumerate(T_tcp_piece):
            piece = hand.model.piece_mesh(k)
            Tw = T[i] @ Tp
            v0 = Tw[:3, :3] @ piece.vertices[piece.faces[0, 0]] + Tw[:3, 3] - PART_AT
            p0 = np.linalg.solve(Tw[:3, :3], part.vertices[part.faces[0, 0]] + PART_AT - Tw[:3, 3])
            inside |= bool(winding_inside(v0[None], part.vertices, part.faces)[0])
            inside |= bool(winding_inside(p0[None], piece.vertices, piece.faces)[0])
        assert inside, f"pose {i} reported without surface contact or containment"


def test_primitive_and_tessellated_table_agree(hand):
    box = trimesh.creation.box(extents=(0.8, 1.4, 0.05))
    a, b = Scene(hand=hand), Scene(hand=hand)
    a.set_table(TABLE_Z, size=(0.8, 1.4), center=(0.55, 0.0))
    b.add_object("slab", box, pose((0.55, 0.0, TABLE_Z - 0.025)))
    T = random_hand_poses(5000, seed=4, centre=np.array([0.5, 0.3, TABLE_Z]), spread=0.5)
    T[:500, :3, 3] = [0.55, 0.0, TABLE_Z - 0.02]  # some hands sunk into the slab
    ra, rb = a.check_hand(JAW, T, ["table"]), b.check_hand(JAW, T, ["slab"])
    assert 0.2 < ra.mean() < 0.9
    assert np.array_equal(ra, rb)


def test_invariant_under_a_rigid_motion_of_the_scene(hand):
    G = pose((0.3, -0.2, 0.5), Rotation.from_rotvec([0.3, -0.5, 0.9]).as_matrix())
    slab = trimesh.creation.box(extents=(0.8, 1.4, 0.05))
    T_slab, T_part = pose((0.55, 0.0, TABLE_Z - 0.025)), pose(PART_AT)
    a, b = Scene(hand=hand), Scene(hand=hand)
    a.add_object("slab", slab, T_slab)
    a.add_object("part", part_mesh(), T_part)
    b.add_object("slab", slab, G @ T_slab)
    b.add_object("part", part_mesh(), G @ T_part)
    T = random_hand_poses(4000, seed=5)
    ra = a.check_hand(JAW, T, ["slab", "part"])
    rb = b.check_hand(JAW, G @ T, ["slab", "part"])
    assert 0.1 < ra.mean() < 0.9
    assert np.array_equal(ra, rb)


def test_hand_pairs_symmetric(scene):
    rng = np.random.default_rng(6)
    Tr = random_hand_poses(4000, seed=7, centre=np.array([0.4, 0.0, 0.1]), spread=0.1)
    Tl = random_hand_poses(4000, seed=8, centre=np.array([0.4, 0.0, 0.1]), spread=0.1)
    wr, wl = rng.uniform(0, 0.085, 2)
    ab = scene.check_hand_pairs(wr, Tr, wl, Tl)
    ba = scene.check_hand_pairs(wl, Tl, wr, Tr)
    assert 0.05 < ab.mean() < 0.95
    assert np.array_equal(ab, ba)


def test_workers_give_the_same_answer(scene):
    T = random_hand_poses(3000, seed=9)
    assert np.array_equal(
        scene.check_hand(JAW, T, ["table", "part"], workers=1),
        scene.check_hand(JAW, T, ["table", "part"], workers=2),
    )


def test_held_part_moves_with_the_hand(hand):
    s = Scene(hand=hand)
    s.add_object("block", trimesh.creation.box(extents=(0.06, 0.06, 0.04)), pose((0.4, 0, 0.02)))
    s.add_object("peg", trimesh.creation.cylinder(radius=0.01, height=0.06), pose((0, 0.5, 0)))
    T_tcp_peg = pose((0, 0, 0.08))  # the peg sticks out 8 cm ahead of the fingers
    above = pose((0.4, 0, 0.04 + 0.05), np.diag([1.0, -1.0, -1.0]))  # fingers down, 5 cm up
    assert not s.check_hand(JAW, above, ["block"])[0]
    assert s.check_hand(JAW, above, ["block"], held=("peg", T_tcp_peg))[0]
    moved = pose((0.3, 0, 0)) @ above
    assert not s.check_hand(JAW, moved, ["block"], held=("peg", T_tcp_peg))[0]


def test_hand_inside_a_part_is_reported(hand):
    s = Scene(hand=hand, containment=True)
    s.add_object("crate", trimesh.creation.box(extents=(0.4, 0.4, 0.4)), pose((1, 0, 0)))
    s.add_object("grain", trimesh.creation.box(extents=(0.004, 0.004, 0.004)), pose((0, 0, -0.1)))
    inside = pose((1, 0, 0))
    assert s.check_hand(JAW, inside, ["crate"])[0]
    assert s.check_hand(0.0, pose(), ["grain"])[0]  # a tiny part inside the palm
    s.containment = False  # FCL alone: surfaces do not meet
    assert not s.check_hand(JAW, inside, ["crate"])[0]
    assert not s.check_hand(0.0, pose(), ["grain"])[0]


def test_check_hand_errors(scene):
    with pytest.raises(InputError, match='unknown scene body "nothing"'):
        scene.check_hand(JAW, pose(), ["nothing"])
    with pytest.raises(InputError, match=r"jaw_width = 0.2 m is outside \[0, 0.085\] m"):
        scene.check_hand(0.2, pose(), ["table"])
    with pytest.raises(InputError, match=r"T_world_tcp has shape \(3, 3\)"):
        scene.check_hand(JAW, np.eye(3), ["table"])
    with pytest.raises(InputError, match="not a rigid transform"):
        scene.check_hand(JAW, 2 * np.eye(4), ["table"])
    with pytest.raises(InputError, match='held part "ghost" is not a scene object'):
        scene.check_hand(JAW, pose(), ["table"], held=("ghost", pose()))
    with pytest.raises(InputError, match="no robot"):
        scene.is_valid(np.zeros(12))


# ------------------------------------------------------------------ the robot
@pytest.fixture(scope="module")
def robot() -> dualasm.Robot:
    return dualasm.Robot.nextage()


@pytest.fixture(scope="module")
def robot_scene(robot, hand) -> Scene:
    return Scene(robot, hand)


def random_q(robot, n, seed):
    rng = np.random.default_rng(seed)
    lo = np.concatenate([robot.joint_limits(a)[0] for a in ("right", "left")])
    hi = np.concatenate([robot.joint_limits(a)[1] for a in ("right", "left")])
    return rng.uniform(lo, hi, (n, 12))


def test_initial_pose_valid(robot_scene, robot):
    # The URDF's primitives are tight (2 mm margin) and the SRDF disables the two
    # chest-shoulder pairs whose primitives overlap in every configuration.
    assert robot_scene.colliding_pairs(robot.initial_pose) == []


def test_reference_meshes_initial_pose_valid(robot, hand):
    if not REFERENCE.is_dir():
        pytest.skip("../shared/reference is absent")
    ref = dualasm.Robot.from_urdf(
        REFERENCE / "urdf" / "NextageOpen.urdf",
        package_dirs=[REFERENCE],
        tip_links=("RARM_JOINT5_Link", "LARM_JOINT5_Link"),
    )
    with pytest.warns(MeshWarning):  # the .dae meshes are open (boundary edges)
        Scene(ref, hand)
    bare = dualasm._core.CollisionScene(ref.model, None)  # no TCP link here: no hands
    assert bare.colliding_pairs(robot.initial_pose) == []
    assert bare.is_valid(robot.initial_pose)


KNOWN_BOX_OVERLAPS = [
    (body, f"{side}ARM_JOINT{j}_Link")
    for side in "RL"
    for body in ("WAIST", "CHEST_JOINT0_Link")
    for j in (1, 2)
]


@pytest.fixture(scope="module")
def planner_scene(robot, hand) -> Scene:
    """The robot with KNOWN_BOX_OVERLAPS allowed as well (harmless now that the model is
    clean at the initial pose; kept so these tests do not depend on the SRDF)."""
    s = Scene(robot, hand)
    for a, b in KNOWN_BOX_OVERLAPS:
        s.allow(a, b)
    s.set_table(TABLE_Z - 0.05, size=(0.8, 1.4), center=(0.55, 0.0))
    s.add_object("part", part_mesh(), pose(PART_AT + [0, 0, -0.05]))
    return s


def test_initial_pose_valid_with_overlaps_allowed(planner_scene, robot):
    assert planner_scene.colliding_pairs(robot.initial_pose) == []
    assert planner_scene.is_valid(robot.initial_pose)
    dist, pair = planner_scene.min_distance(robot.initial_pose)
    assert 0 < dist < 0.1, pair


def test_right_hand_into_the_chest(planner_scene, robot):
    R = np.column_stack([[0, 0, 1], [0, 1, 0], [-1, 0, 0]])  # approach -x: towards the robot
    q = robot.ik("right", pose((0.08, -0.05, 0.30), R))
    assert q is not None
    q12 = robot.initial_pose.copy()
    q12[:6] = q
    assert not planner_scene.is_valid(q12)
    pairs = planner_scene.colliding_pairs(q12)
    assert frozenset(("CHEST_JOINT0_Link", "right_hand")) in {frozenset(p) for p in pairs}
    assert planner_scene.min_distance(q12)[0] == 0.0


def test_adjacent_links_never_reported(planner_scene, robot):
    seen = Counter()
    for q in random_q(robot, 1500, seed=11):
        for a, b in planner_scene.colliding_pairs(q):
            seen[(a, b)] += 1
            assert not planner_scene.allowed(a, b)
            if a in robot.link_names() and b in robot.link_names():
                assert robot.model.link_parent(a) != b and robot.model.link_parent(b) != a
    assert seen, "random states should collide somewhere"
    assert planner_scene.allowed("RARM_JOINT0_Link", "CHEST_JOINT0_Link")
    assert planner_scene.allowed("right_hand", "RARM_JOINT5_Link")
    assert planner_scene.allowed("WAIST", "CHEST_JOINT0_Link")  # rigid while the chest is held


def test_batch_matches_single_and_workers(planner_scene, robot):
    Q = np.vstack([random_q(robot, 400, seed=12), robot.initial_pose + 0.05 * np.ones((100, 12))])
    single = np.array([planner_scene.is_valid(q) for q in Q])
    assert 0.05 < single.mean() < 0.95
    assert np.array_equal(planner_scene.is_valid_batch(Q), single)
    assert np.array_equal(planner_scene.is_valid_batch(Q, workers=2), single)
    for q, ok in zip(Q[:100], single[:100]):
        assert ok == (planner_scene.colliding_pairs(q) == [])


def test_held_part_in_full_state(planner_scene, robot):
    q = robot.initial_pose
    T_tcp_part = pose((0, 0, 0.03))  # hangs below the right fingers, into the table
    assert planner_scene.is_valid(q, held={})
    held = {"right": ("part", T_tcp_part)}
    assert not planner_scene.is_valid(q, held=held)
    pairs = planner_scene.colliding_pairs(q, held=held)
    assert {frozenset(p) for p in pairs} == {frozenset(("part", "table"))}
    # A part held snugly between the fingers collides with nothing, not even its own hand.
    assert planner_scene.is_valid(q, held={"right": ("part", pose((0, 0, -0.045)))}, jaw_width=0.05)


def test_attach_is_used_by_default(robot, hand):
    s = Scene(robot, hand)
    for a, b in KNOWN_BOX_OVERLAPS:
        s.allow(a, b)
    s.add_object("part", part_mesh(), pose((2, 2, 2)))
    q = robot.initial_pose
    assert s.is_valid(q)
    s.attach("right", "part", pose((0.0, 0.0, -0.3)))  # through the forearm
    assert not s.is_valid(q)
    assert s.is_valid(q, held={})
    s.detach("right")
    assert s.is_valid(q)


def test_state_errors(planner_scene):
    with pytest.raises(InputError, match=r"q12 has shape \(11,\), expected \(12,\)"):
        planner_scene.is_valid(np.zeros(11))
    with pytest.raises(InputError, match=r"Q has shape \(3, 6\), expected \(N, 12\)"):
        planner_scene.is_valid_batch(np.zeros((3, 6)))
    with pytest.raises(InputError, match='held part "nope" is not a scene object'):
        planner_scene.is_valid(np.zeros(12), held={"right": ("nope", np.eye(4))})
    with pytest.raises(InputError, match="right jaw_width = 0.1 m is outside"):
        planner_scene.is_valid(np.zeros(12), jaw_width=0.1)
    with pytest.raises(InputError, match='arm must be "right" or "left"'):
        planner_scene.is_valid(np.zeros(12), held={"middle": ("part", np.eye(4))})
    with pytest.raises(InputError, match='unknown scene body "RARM_JOINT9_Link"'):
        planner_scene.allow("RARM_JOINT9_Link", "WAIST")
    with pytest.raises(InputError, match='"part" is already used'):
        planner_scene.add_object("part", part_mesh(), np.eye(4))


# ------------------------------------------------------------------ hands_clear
def fcl_hand_distance(hand, width, T_world_tcp, target, T_world_target) -> float:
    """python-fcl's distance (m) from any piece of the hand to the target mesh."""
    geoms = [fcl_bvh(p.vertices, p.faces) for p in hand.pieces]
    obj = fcl.CollisionObject(fcl_bvh(target.vertices, target.faces), fcl_tf(T_world_target))
    best = np.inf
    for g, Tp in zip(geoms, hand.piece_poses(width)):
        piece = fcl.CollisionObject(g, fcl_tf(T_world_tcp @ Tp))
        r = fcl.DistanceResult()
        best = min(best, fcl.distance(piece, obj, fcl.DistanceRequest(), r))
    return best


def test_hands_clear_agrees_with_python_fcl_distances(robot, hand):
    """The clearance the motion planner keeps (Scene.hands_clear) against python-fcl's
    hand-to-part distance: a part placed at known gaps from the right hand's fingers."""
    q12 = robot.initial_pose.copy()
    T_tcp = robot.fk("right", q12[:6])
    box = trimesh.creation.box((0.02, 0.02, 0.02))
    checked = 0
    for gap in (0.0005, 0.001, 0.002, 0.004, 0.008):
        s = Scene(robot, hand)
        # The box ahead of the fingertips along the approach axis, its near face `gap` past
        # the fingers' farthest point.
        tips = max(float((hand.piece_poses(0.085)[i][:3, :3] @ p.vertices.T
                          + hand.piece_poses(0.085)[i][:3, 3:4])[2].max())
                   for i, p in enumerate(hand.pieces))  # fmt: skip
        T_box = T_tcp @ pose((0, 0, tips + gap + 0.01))
        s.add_object("box", box, T_box)
        d = fcl_hand_distance(hand, 0.085, T_tcp, box, T_box)
        if not s.is_valid(q12, jaw_width=0.085) or d < 1e-4:
            continue
        checked += 1
        assert s.hands_clear(q12, clearance=0.8 * d, jaw_width=0.085), (gap, d)
        assert not s.hands_clear(q12, clearance=1.25 * d, jaw_width=0.085), (gap, d)
    assert checked >= 3
    with pytest.raises(InputError, match="clearance"):
        Scene(robot, hand).hands_clear(q12, clearance=-1.0)
