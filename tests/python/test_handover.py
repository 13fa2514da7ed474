"""The handover-pose search (dualasm.handover): every solution is checked again independently
of the planner — FK of both arms against T_world_part @ T_part_tcp, the two hands and the
receiving pre-grasp against each other and the part with python-fcl (surface tests, not the
planner's collision code), the whole robot at the pre-grasp in a scene built separately —
plus determinism by seed, the index filters, empty grasp lists (an infeasible result) and
bad arguments (InputError naming the argument)."""

from __future__ import annotations

import _thread
import signal
import threading
import time

import fcl
import numpy as np
import pytest
import trimesh

import dualasm
from dualasm import _core
from dualasm._paths import data_dir
from dualasm.assembly import AssemblyTask
from dualasm.handover import HandoverSearch, handover_candidates, search_handover

PARTS = data_dir() / "meshes" / "parts"
TABLE = dualasm.Table()


def _block(name: str) -> trimesh.Trimesh:
    return trimesh.load(str(PARTS / name / "block.stl"), force="mesh")


@pytest.fixture(scope="module")
def hand():
    return dualasm.Hand.robotiq_2f85()


@pytest.fixture(scope="module", params=[("peg_hole", "right"), ("flat_block", "left")])
def case(request, robot, hand):
    """(mesh, grasps, giving arm, engine, result): a search on a bundled part's block, the
    receiving grasps every 3rd grasp (a restricted list, as the assembly would pass)."""
    name, giving = request.param
    mesh = _block(name)
    grasps = dualasm.plan_grasps(mesh)
    engine = HandoverSearch(robot, mesh, hand=hand, table=TABLE)
    receiving = list(range(0, len(grasps.poses), 3))
    result = engine.search(
        grasps, grasps, giving, receiving_indices=receiving, seed=3, max_solutions=12
    )
    return mesh, grasps, giving, engine, result, receiving


# ---------------------------------------------------------------------- independent geometry
def _fcl_mesh(V: np.ndarray, F: np.ndarray) -> fcl.CollisionObject:
    m = fcl.BVHModel()
    m.beginModel(len(V), len(F))
    m.addSubModel(np.asarray(V, dtype=float), np.asarray(F, dtype=np.int32))
    m.endModel()
    return fcl.CollisionObject(m, fcl.Transform())


def _hand_objects(hand, T_world_tcp: np.ndarray, width: float) -> list[fcl.CollisionObject]:
    out = []
    for p in hand.pieces:
        V = p.vertices_at(width) @ T_world_tcp[:3, :3].T + T_world_tcp[:3, 3]
        out.append(_fcl_mesh(V, p.faces))
    return out


def _collide(a: list, b: list) -> bool:
    req = fcl.CollisionRequest()
    return any(fcl.collide(x, y, req, fcl.CollisionResult()) > 0 for x in a for y in b)


def _part_object(mesh, T_world_part: np.ndarray) -> list:
    V = mesh.vertices @ T_world_part[:3, :3].T + T_world_part[:3, 3]
    return [_fcl_mesh(V, mesh.faces)]


def _pose_error(A: np.ndarray, B: np.ndarray) -> tuple[float, float]:
    dp = float(np.linalg.norm(A[:3, 3] - B[:3, 3]))
    c = (np.trace(A[:3, :3].T @ B[:3, :3]) - 1.0) / 2.0
    return dp, float(np.arccos(np.clip(c, -1.0, 1.0)))


# ---------------------------------------------------------------------- solutions
def test_solutions_exist(case):
    *_, result, _ = case
    assert result.status == dualasm.Status.success
    assert 1 <= len(result.solutions) <= 12
    assert result.stage("solutions").passed == len(result.solutions)
    scores = [s.score for s in result.solutions]
    assert scores == sorted(scores, reverse=True)


def test_fk_of_both_arms_holds_the_part_by_its_grasps(case, robot):
    mesh, grasps, giving, _, result, _ = case
    for s in result.solutions:
        for arm, g in ((s.giving_arm, s.giving_grasp), (s.receiving_arm, s.receiving_grasp)):
            q = s.q["handover"][:6] if arm == "right" else s.q["handover"][6:]
            want = s.T_world_part @ grasps.poses[g]
            dp, dr = _pose_error(robot.fk(arm, q), want)
            assert dp < 1e-4 and dr < 1e-3, (arm, dp, dr)
            lo, hi = robot.joint_limits(arm)
            assert np.all(q >= lo - 1e-9) and np.all(q <= hi + 1e-9)
        # The receiving pre-grasp: backed off along its approach axis; the giving arm still.
        recv = s.receiving_arm
        q_pre = s.q["pregrasp"][:6] if recv == "right" else s.q["pregrasp"][6:]
        T_pre = s.T_world_part @ grasps.poses[s.receiving_grasp] @ _trans_z(-0.06)
        dp, dr = _pose_error(robot.fk(recv, q_pre), T_pre)
        assert dp < 1e-4 and dr < 1e-3
        np.testing.assert_allclose(s.T_world_pregrasp, T_pre, atol=1e-12)
        give = slice(0, 6) if s.giving_arm == "right" else slice(6, 12)
        np.testing.assert_array_equal(s.q["pregrasp"][give], s.q["handover"][give])


def _trans_z(d: float) -> np.ndarray:
    T = np.eye(4)
    T[2, 3] = d
    return T


def _walk(robot, arm: str, q0: np.ndarray, T0: np.ndarray, T1: np.ndarray, step=0.002):
    """Follow the straight TCP line T0 -> T1 (same orientation) by IK seeded with the last
    answer (one start: the local solution); the largest joint change between samples."""
    n = max(1, int(np.ceil(np.linalg.norm(T1[:3, 3] - T0[:3, 3]) / step)))
    q, worst = q0, 0.0
    for k in range(1, n + 1):
        T = T0.copy()
        T[:3, 3] = T0[:3, 3] + (T1[:3, 3] - T0[:3, 3]) * k / n
        q_next = robot.ik(arm, T, q, max_attempts=1)
        assert q_next is not None, f"{arm}: no IK {k}/{n} along the line"
        worst = max(worst, float(np.abs(q_next - q).max()))
        q = q_next
    return worst


def test_straight_lines_hold_in_one_branch(case, robot):
    """The receiving approach (pre-grasp -> grasp) and the giving retreat (5 cm back along
    its TCP -z) walked again by local IK: no sample without IK, no joint jump."""
    _, _, _, _, result, _ = case
    for s in result.solutions:
        recv, give = s.receiving_arm, s.giving_arm
        part = {"right": slice(0, 6), "left": slice(6, 12)}
        q_pre = s.q["pregrasp"][part[recv]]
        assert _walk(robot, recv, q_pre, s.T_world_pregrasp, s.T_world_tcp[recv]) < 0.2
        T = s.T_world_tcp[give]
        T_back = T.copy()
        T_back[:3, 3] -= 0.05 * T[:3, 2]
        assert _walk(robot, give, s.q["handover"][part[give]], T, T_back) < 0.2


def test_hands_do_not_collide_by_fcl(case, hand):
    mesh, grasps, _, _, result, _ = case
    for s in result.solutions:
        give = _hand_objects(hand, s.T_world_tcp[s.giving_arm], s.jaw_width[s.giving_arm])
        recv = _hand_objects(hand, s.T_world_tcp[s.receiving_arm], s.jaw_width[s.receiving_arm])
        assert not _collide(give, recv), "the two hands touch at the handover"
        pre = _hand_objects(hand, s.T_world_pregrasp, s.open_width)
        assert not _collide(pre, give), "the receiving pre-grasp touches the giving hand"
        assert not _collide(pre, _part_object(mesh, s.T_world_part)), (
            "the receiving pre-grasp touches the part"
        )


def test_receiving_pregrasp_state_is_collision_free(case, robot, hand):
    """The whole robot at the pre-grasp, in a scene set up here: the part held by the giving
    hand, the receiving hand open and empty, the table; only the robot's own allowed pairs."""
    mesh, grasps, _, _, result, _ = case
    allowed = {frozenset(p) for p in AssemblyTask.default_allowed(robot, hand)}
    scene = dualasm.Scene(robot, hand)
    TABLE.add_to(scene)
    scene.add_object("part", (mesh.vertices, mesh.faces), np.eye(4))
    for s in result.solutions:
        held = {s.giving_arm: ("part", np.linalg.inv(grasps.poses[s.giving_grasp]))}
        widths = {s.giving_arm: s.jaw_width[s.giving_arm], s.receiving_arm: s.open_width}
        widths = (widths["right"], widths["left"])
        pairs = scene.colliding_pairs(s.q["pregrasp"], held, jaw_width=widths)
        assert [p for p in pairs if frozenset(p) not in allowed] == []


def test_receiving_restriction_is_honoured(case):
    *_, result, receiving = case
    assert {s.receiving_grasp for s in result.solutions} <= set(receiving)


def test_hand_pair_query_agrees_with_fcl(case, hand):
    """The planner's hands-vs-hands query on random grasp pairs (in the part frame): whatever
    fcl finds touching, the planner does too (it adds containment, so it may find more), and
    both find hits and misses."""
    _, grasps, _, engine, _, _ = case
    rng = np.random.default_rng(0)
    n = len(grasps.poses)
    fcl_hits = planner_hits = 0
    for _ in range(150):
        g, r = rng.integers(n, size=2)
        Tg, Tr = grasps.poses[g], grasps.poses[r]
        wg, wr = float(grasps.widths[g]), float(grasps.widths[r])
        f = _collide(_hand_objects(hand, Tg, wg), _hand_objects(hand, Tr, wr))
        p = engine._engine.hands_collide(Tg, wg, Tr, wr)
        assert p or not f, (g, r)
        fcl_hits += f
        planner_hits += p
    assert 0 < fcl_hits < 150 and planner_hits < 150


def test_same_seed_same_result(robot, hand):
    mesh = _block("peg_hole")
    grasps = dualasm.plan_grasps(mesh)
    kw = dict(giving_indices=range(0, 200, 2), receiving_indices=range(1, 200, 2), level=0,
              spins=4, max_solutions=0, table=TABLE, hand=hand)  # fmt: skip
    a = search_handover(robot, mesh, grasps, grasps, "right", seed=5, **kw)
    b = search_handover(robot, mesh, grasps, grasps, "right", seed=5, **kw)
    assert a.status == dualasm.Status.success and len(a.solutions) > 1
    assert [(s.candidate, s.giving_grasp, s.receiving_grasp) for s in a.solutions] == [
        (s.candidate, s.giving_grasp, s.receiving_grasp) for s in b.solutions
    ]
    for x, y in zip(a.solutions, b.solutions):
        np.testing.assert_array_equal(x.q["handover"], y.q["handover"])
        np.testing.assert_array_equal(x.q["pregrasp"], y.q["pregrasp"])
    assert [(f.name, f.arm, f.tested, f.passed, f.reasons) for f in a.funnel] == [
        (f.name, f.arm, f.tested, f.passed, f.reasons) for f in b.funnel
    ]
    assert a.candidates_examined == a.num_candidates == 12 * 4


def test_world_and_candidates(robot, hand):
    """With a World the part is named and its table and hand are used; candidates put the
    part's bounding-box centre at the point."""
    task = dualasm.load_task(PARTS / "peg_hole" / "task.toml")
    world = dualasm.World.from_task(task, robot=robot)
    name = task.assembly.base
    grasps = dualasm.plan_grasps(_block("peg_hole"))
    r = search_handover(world, name, grasps, giving_arm="left", max_solutions=3)
    assert r.ok and len(r.solutions) == 3
    V = np.asarray(world.meshes[name].vertices)
    T = handover_candidates(V, (0.4, 0.05, 0.1), level=0, spins=2)
    centre = 0.5 * (V.min(axis=0) + V.max(axis=0))
    np.testing.assert_allclose(T[:, :3, :3] @ centre + T[:, :3, 3], [[0.4, 0.05, 0.1]] * 24)


# ---------------------------------------------------------------------- infeasible and stops
def test_empty_grasp_lists_are_infeasible(robot, hand):
    mesh = _block("peg_hole")
    grasps = dualasm.plan_grasps(mesh)
    for kw in ({"giving_indices": []}, {"receiving_indices": []}):
        r = search_handover(robot, mesh, grasps, hand=hand, level=0, spins=1, **kw)
        assert r.status == dualasm.Status.infeasible and r.solutions == []
        assert r.stage("pairs").tested == 0 and r.stage("candidates").tested == 12
    empty = (np.zeros((0, 4, 4)), np.zeros(0), np.zeros(0))
    r = search_handover(robot, mesh, empty, grasps, hand=hand, level=0, spins=1)
    assert r.status == dualasm.Status.infeasible


def test_infeasible_funnel_says_where(robot, hand):
    """A handover point far out of reach: infeasible, and the funnel shows the reach stage
    emptied."""
    mesh = _block("peg_hole")
    grasps = dualasm.plan_grasps(mesh)
    r = search_handover(robot, mesh, grasps, hand=hand, point=(2.0, 0.0, 0.1), level=0, spins=2)
    assert r.status == dualasm.Status.infeasible
    assert r.emptied_stage is not None and r.emptied_stage.name == "reach"
    assert "beyond the arm's reach" in next(iter(r.emptied_stage.reasons))


def test_termination(robot, hand):
    mesh = _block("peg_hole")
    grasps = dualasm.plan_grasps(mesh)
    stop = dualasm.Termination()
    stop.cancel()
    r = search_handover(robot, mesh, grasps, hand=hand, termination=stop, max_solutions=0)
    assert r.status == dualasm.Status.cancelled and r.candidates_examined == 0
    r = search_handover(robot, mesh, grasps, hand=hand, time_budget=0.05, max_solutions=0)
    assert r.status == dualasm.Status.timeout
    assert r.timings["wall"] < 1.0


def _long_search(robot, hand):
    """A search that runs for minutes: every pair of the peg_hole block's grasps."""
    mesh = _block("peg_hole")
    grasps = dualasm.plan_grasps(mesh)
    engine = HandoverSearch(robot, mesh, hand=hand, table=TABLE)
    return lambda **kw: engine.search(grasps, grasps, "right", max_solutions=0, **kw)


def test_cancel_from_another_thread(robot, hand):
    run = _long_search(robot, hand)
    stop = dualasm.Termination()
    timer = threading.Timer(0.3, stop.cancel)
    timer.start()
    try:
        t0 = time.monotonic()
        r = run(termination=stop)
    finally:
        timer.cancel()
    assert r.status == dualasm.Status.cancelled
    assert time.monotonic() - t0 < 3.0


def test_ctrl_c_raises_keyboard_interrupt(robot, hand):
    run = _long_search(robot, hand)
    # Python's own SIGINT handler, as at a terminal (see test_assembly's test of the same).
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    timer = threading.Timer(0.3, _thread.interrupt_main)
    t0 = time.monotonic()
    try:
        timer.start()
        with pytest.raises(KeyboardInterrupt):
            run()
    finally:
        timer.cancel()
        signal.signal(signal.SIGINT, previous)
    assert time.monotonic() - t0 < 3.0


# ---------------------------------------------------------------------- bad input
@pytest.mark.parametrize(
    ("kwargs", "names"),
    [
        ({"giving_arm": "up"}, "giving_arm"),
        ({"giving_indices": [99999]}, "giving_indices"),
        ({"receiving_indices": [-1]}, "receiving_indices"),
        ({"receiving_indices": [0.5]}, "receiving_indices"),
        ({"time_budget": -1.0}, "time_budget"),
        ({"spins": 0}, "spins"),
        ({"level": 9}, "level"),
        ({"level": "one"}, "level"),
        ({"point": (1.0, 2.0)}, "point"),
        ({"open_width": 0.5}, "open_width"),
        ({"approach_distance": float("nan")}, "approach_distance"),
        ({"max_solutions": -2}, "max_solutions"),
        ({"retreat_distance": 0.9}, "retreat_distance"),
        ({"seed": -1}, "seed"),
        ({"termination": 3.0}, "termination"),
    ],
)
def test_bad_arguments(robot, hand, kwargs, names):
    mesh = _block("peg_hole")
    grasps = dualasm.plan_grasps(mesh)
    with pytest.raises(_core.InputError, match=names):
        search_handover(robot, mesh, grasps, hand=hand, **kwargs)


def test_bad_where_part_and_grasps(robot, hand):
    mesh = _block("peg_hole")
    grasps = dualasm.plan_grasps(mesh)
    with pytest.raises(_core.InputError, match="where"):
        search_handover("nextage", mesh, grasps)
    task = dualasm.load_task(PARTS / "peg_hole" / "task.toml")
    world = dualasm.World.from_task(task, robot=robot)
    with pytest.raises(_core.InputError, match="part"):
        search_handover(world, "nut", grasps)
    with pytest.raises(_core.InputError, match="giving_grasps"):
        search_handover(robot, mesh, (grasps.poses, grasps.widths[:3], grasps.scores))
    with pytest.raises(_core.InputError, match="receiving_grasps"):
        search_handover(robot, mesh, grasps, "grasps")


# ---------------------------------------------------------------------- the case
def _direct(task, world):
    """The task's assembly search on ``world`` (as the pipeline runs it)."""
    from dualasm.assembly import CandidateSettings, search_assembly

    a = task.assembly
    grasps = {n: dualasm.plan_grasps(world.parts[n].mesh) for n in (a.base, a.other)}
    search_task = AssemblyTask(
        world.mesh_arrays(a.base),
        world.mesh_arrays(a.other),
        grasps[a.base],
        grasps[a.other],
        a.T_base_other,
        direction=a.direction,
        retreat=a.retreat,
        T_world_A_table=world.T_world_part[a.base],
        T_world_B_table=world.T_world_part[a.other],
        table=world.table,
        arms="right",
        candidates=CandidateSettings(level=task.search.level, spins=task.search.spins),
        robot=world.robot,
        hand=world.hand,
    )
    return search_assembly(search_task, "exhaustive", seed=task.seed, max_solutions=200)


def test_flat_block_bore_up_is_handed_into_an_assembly_grasp(robot):
    """The issue's example: flat_block lying bore up has no direct solution and none of the
    grasps that pick it from above serves the assembly; a handover takes it from such a grasp
    into one the assembly uses (a block grasp of a direct solution of its flipped placement)."""
    task = dualasm.load_task(PARTS / "flat_block" / "task.toml")
    world = dualasm.World.from_task(task, robot=robot)
    base = task.assembly.base
    bore_up = world.placed({base: 0})
    assert np.allclose(bore_up.T_world_part[base][:3, 2], [0, 0, 1])  # the bore points up
    assert _direct(task, bore_up).status == dualasm.Status.infeasible
    usable = []
    for k in range(1, len(world.placements[base])):
        sols = _direct(task, world.placed({base: k})).solutions
        usable = sorted({s.grasp_id[a] for s in sols for a in s.part if s.part[a] == "A"})
        if usable:
            break
    grasps = dualasm.plan_grasps(world.parts[base].mesh)
    z = np.einsum("ij,njk->nik", bore_up.T_world_part[base][:3, :3], grasps.poses[:, :3, :3])
    top = [int(i) for i in np.flatnonzero(z[:, 2, 2] <= -np.cos(np.pi / 4))]
    assert usable and top and not set(usable) & set(top)
    r = search_handover(
        bore_up, base, grasps, grasps, "left", giving_indices=top, receiving_indices=usable
    )
    assert r.ok
    for s in r.solutions:
        assert s.giving_grasp in top and s.receiving_grasp in usable
        q = s.q["handover"][6:]  # the left arm gives
        dp, dr = _pose_error(robot.fk("left", q), s.T_world_part @ grasps.poses[s.giving_grasp])
        assert dp < 1e-4 and dr < 1e-3
