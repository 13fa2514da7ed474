"""Assembly-pose search: candidates, filters, the three methods, re-verification, brute force."""

from __future__ import annotations

import _thread
import signal
import threading
import time

import numpy as np
import pytest

import dualasm
from dualasm import _core
from dualasm.assembly import (
    AssemblyTask,
    CandidateSettings,
    icosphere_directions,
    icosphere_rotations,
    search_assembly,
)

ARMS = ("right", "left")


# ---------------------------------------------------------------------------------- fixtures
@pytest.fixture(scope="module")
def task() -> AssemblyTask:
    """The bundled peg-and-hole pair with planned grasps, all 336 default rotations."""
    return AssemblyTask.from_sample("peg_hole")


@pytest.fixture(scope="module")
def exhaustive(task):
    return search_assembly(task, "exhaustive", workers=2)


@pytest.fixture(scope="module")
def small_task() -> AssemblyTask:
    """Level 0 x 8 spins: 96 rotations (the first 96 of level 1), brute-forceable."""
    return AssemblyTask.from_sample("peg_hole", candidates=CandidateSettings(level=0, spins=8))


@pytest.fixture(scope="module")
def verify_scene(task):
    """An independent full-state scene built from the public dualasm.Scene API."""
    scene = dualasm.Scene(task.robot, task.hand)
    t = task.table
    scene.set_table(t.height, size=t.size, center=t.center)
    scene.add_object("A", task.mesh_A, task.T_world_A_table)
    scene.add_object("B", task.mesh_B, task.T_world_B_table)
    for a, b in task.allowed:
        scene.allow(a, b)
    return scene


def triples(result) -> set[tuple[int, str, int, int]]:
    return {
        (s.candidate, s.arm_for_A, s.grasp_id["right"], s.grasp_id["left"])
        for s in result.solutions
    }


# ---------------------------------------------------------------------------------- candidates
@pytest.mark.parametrize("level, n", [(0, 12), (1, 42), (2, 162), (3, 642)])
def test_icosphere_vertex_counts(level, n):
    d = icosphere_directions(level)
    assert d.shape == (n, 3)
    np.testing.assert_allclose(np.linalg.norm(d, axis=1), 1.0, atol=1e-12)
    assert len(np.unique(np.round(d, 9), axis=0)) == n


def test_icosphere_rotations_take_z_to_the_vertex_and_spin_about_it():
    R = icosphere_rotations(1, 8)
    assert R.shape == (336, 3, 3)
    np.testing.assert_allclose(
        R @ R.transpose(0, 2, 1), np.tile(np.eye(3), (336, 1, 1)), atol=1e-12
    )
    np.testing.assert_allclose(np.linalg.det(R), 1.0, atol=1e-12)
    d = icosphere_directions(1)
    np.testing.assert_allclose(R[:, :, 2], np.repeat(d, 8, axis=0), atol=1e-12)
    # The 8 spins of one vertex are 45° apart about it.
    x = R[:8, :, 0]
    np.testing.assert_allclose(x @ x[0], np.cos(np.arange(8) * np.pi / 4), atol=1e-12)


def test_candidate_poses_put_the_pair_centre_at_the_assembly_point(task):
    T = task.candidate_poses()
    assert T.shape == (336, 4, 4)
    c = task.pivot_A
    centre = T[:, :3, :3] @ c + T[:, :3, 3]
    np.testing.assert_allclose(centre, np.tile(task.candidates.point, (336, 1)), atol=1e-12)


def test_bad_inputs_name_the_problem(task):
    with pytest.raises(dualasm.InputError, match="method"):
        search_assembly(task, "method4")
    with pytest.raises(dualasm.InputError, match="candidate_order"):
        search_assembly(task, "method1", candidates=[336])
    with pytest.raises(dualasm.InputError, match="workers"):
        search_assembly(task, "method1", workers=0)
    with pytest.raises(dualasm.InputError, match="level"):
        icosphere_directions(9)
    with pytest.raises(dualasm.InputError, match="arms"):
        AssemblyTask.from_sample("peg_hole", arms="middle", grasps_A=task.grasps_A,
                                 grasps_B=task.grasps_B)  # fmt: skip


# ---------------------------------------------------------------------------------- filters alone
def test_side_and_symmetry_filters_alone():
    assert _core.side_ok("right", [0.3, -0.01, 0.0], 0.0)
    assert not _core.side_ok("right", [0.3, 0.01, 0.0], 0.0)
    assert _core.side_ok("right", [0.3, 0.01, 0.0], 0.02)
    assert _core.side_ok("left", [0.3, 0.01, 0.0], 0.0)
    assert not _core.side_ok("left", [0.3, -0.01, 0.0], 0.0)
    assert _core.symmetry_ok([0, -0.1, 0], [0, 0.1, 0], 0.0)
    assert not _core.symmetry_ok([0, 0.2, 0], [0, 0.1, 0], 0.05)
    assert _core.symmetry_ok([0, 0.14, 0], [0, 0.1, 0], 0.05)


def _centre(task, part, T_world_part):
    V = (task.mesh_A if part == "A" else task.mesh_B)[0]
    c = 0.5 * (V.min(axis=0) + V.max(axis=0))
    return T_world_part[:3, :3] @ c + T_world_part[:3, 3]


def test_filters_never_remove_a_solution_that_satisfies_them(small_task):
    """Without the filters the search finds a superset; the filtered set is exactly the
    unfiltered solutions that satisfy both constraints (checked here, independently)."""
    c = small_task.candidates
    free = search_assembly(small_task, "exhaustive", side_constraint=False, symmetry_filter=False)
    kept = search_assembly(small_task, "exhaustive")
    assert free.status == _core.Status.success
    expect = set()
    for s in free.solutions:
        T = {"A": s.T_world_A, "B": s.T_world_B}
        side = all(
            _core.side_ok(arm, _centre(small_task, s.part[arm], T[s.part[arm]]), c.side_margin)
            for arm in ARMS
        )
        p = {arm: (T[s.part[arm]] @ np.linalg.inv(s.T_tcp_part[arm]))[:3, 3] for arm in ARMS}
        sym = _core.symmetry_ok(p["right"], p["left"], c.symmetry_margin)
        if side and sym:
            expect.add((s.candidate, s.arm_for_A, s.grasp_id["right"], s.grasp_id["left"]))
    assert triples(kept) == expect
    assert len(free.solutions) >= len(kept.solutions)


# ---------------------------------------------------------------------------------- verification
def test_every_solution_verifies_independently(task, exhaustive, verify_scene):
    robot = task.robot
    assert exhaustive.status == _core.Status.success
    assert exhaustive.solutions
    grasps = {"A": task.grasps_A, "B": task.grasps_B}
    for s in exhaustive.solutions:
        T_assembly = {"A": s.T_world_A, "B": s.T_world_B}
        np.testing.assert_allclose(s.T_world_B, s.T_world_A @ task.T_A_B, atol=1e-12)
        T_pre = dict(T_assembly)
        shift = np.eye(4)
        shift[:3, 3] = -s.insertion_world * task.retreat
        T_pre["B"] = shift @ s.T_world_B
        T_table = {"A": task.T_world_A_table, "B": task.T_world_B_table}
        held = {}
        for i, arm in enumerate(ARMS):
            part, g = s.part[arm], s.grasp_id[arm]
            T_part_tcp = grasps[part][0][g]
            np.testing.assert_allclose(np.linalg.inv(s.T_tcp_part[arm]), T_part_tcp, atol=1e-12)
            assert s.jaw_width[arm] == pytest.approx(grasps[part][1][g])
            q = {k: v[6 * i : 6 * i + 6] for k, v in s.q.items()}
            lo, hi = robot.joint_limits(arm)
            for stage in ("pregrasp", "grasp", "preassembly", "assembly"):
                assert np.all(q[stage] >= lo - 1e-9) and np.all(q[stage] <= hi + 1e-9)
            # FK of each configuration equals the intended TCP pose.
            want = {
                "grasp": T_table[part] @ T_part_tcp,
                "assembly": T_assembly[part] @ T_part_tcp,
                "preassembly": T_pre[part] @ T_part_tcp,
            }
            pre = want["grasp"].copy()
            pre[:3, 3] -= task.approach_distance * pre[:3, 2]
            want["pregrasp"] = pre
            for stage, T in want.items():
                F = robot.fk(arm, q[stage])
                np.testing.assert_allclose(F[:3, 3], T[:3, 3], atol=1e-5, err_msg=stage)
                np.testing.assert_allclose(F[:3, :3], T[:3, :3], atol=1e-4, err_msg=stage)
            # The hand holds the part where the grasp says.
            np.testing.assert_allclose(
                robot.fk(arm, q["assembly"]) @ s.T_tcp_part[arm], T_assembly[part], atol=1e-5
            )
            np.testing.assert_allclose(s.approach_world[arm], want["grasp"][:3, 2], atol=1e-12)
            held[arm] = (part, s.T_tcp_part[arm])
        widths = (s.jaw_width["right"], s.jaw_width["left"])
        # The full state at assembly and pre-assembly, both parts held, is valid.
        for stage in ("assembly", "preassembly"):
            assert verify_scene.colliding_pairs(s.q[stage], held, jaw_width=widths) == [], stage
        assert verify_scene.is_valid(s.q["pregrasp"], {}, jaw_width=task.open_width)


# ---------------------------------------------------------------------------------- methods
def test_first_solutions_of_all_methods_lie_in_the_exhaustive_set(task, exhaustive):
    full = triples(exhaustive)
    for method in ("method1", "method2"):
        r = search_assembly(task, method)
        assert r.status in (_core.Status.success, _core.Status.infeasible)
        assert triples(r) <= full, method
        if r.ok:
            assert len(r.solutions) == 1
    # Method 2 finds a solution wherever the exhaustive search does (it tries every pair).
    m2 = search_assembly(task, "method2")
    assert m2.ok
    first = min(s.candidate for s in exhaustive.solutions)
    assert m2.solution.candidate == first
    # Exhaustive with max_solutions=1 returns a member of the full set.
    one = search_assembly(task, "exhaustive", max_solutions=1)
    assert len(one.solutions) == 1 and triples(one) <= full
    # Ranked best first.
    scores = [s.score for s in exhaustive.solutions]
    assert scores == sorted(scores, reverse=True)


def test_solutions_are_a_sequence_built_on_access(exhaustive):
    sols = exhaustive.solutions
    n = len(sols)
    assert n > 3 and bool(sols)
    assert sols[-1] is sols[n - 1] and sols[0] is exhaustive.solution  # built once, then kept
    assert [s.candidate for s in sols[:3]] == [s.candidate for s in list(sols)[:3]]
    assert sum(1 for _ in sols) == n
    with pytest.raises(IndexError):
        sols[n]


def test_the_workspace_test_removes_only_poses_without_ik(task, exhaustive):
    # The reach sphere and the wrist bound are necessary conditions for IK: switching them
    # off changes the IK work, never an answer.
    for method in ("method1", "method2", "exhaustive"):
        on = exhaustive if method == "exhaustive" else search_assembly(task, method)
        off = search_assembly(task, method, workers=2, workspace_test=False)
        assert on.status == off.status, method
        assert triples(on) == triples(off), method
        assert on.ik_calls <= off.ik_calls, method
    assert (
        exhaustive.stage("assembly_reach", "right").passed
        < exhaustive.stage("assembly_reach", "right").tested
    ), "the wrist bound should reject some assembly poses on the peg-and-hole pair"


def test_parts_vs_parts_is_asked_at_their_relative_pose(task):
    # The search tests the held parts against each other once per search, at T_A_B and
    # retreated, instead of in every full-state check at (pre-)assembly.
    eng = task.engine()
    assert not eng.parts_collide(task.T_A_B)  # the peg in its hole, 0.2 mm clearance
    retreated = task.T_A_B.copy()
    retreated[:3, 3] += task.direction * task.retreat
    assert not eng.parts_collide(retreated)
    across = task.T_A_B.copy()
    across[:3, :3] = [[1, 0, 0], [0, 0, -1], [0, 1, 0]]  # the peg lying across the block
    assert eng.parts_collide(across)
    sideways = task.T_A_B.copy()
    sideways[:3, 3] += np.array([0.015, 0.0, 0.0])  # 5 mm into the hole's wall
    assert eng.parts_collide(sideways)
    far = task.T_A_B.copy()
    far[:3, 3] += np.array([0.2, 0.0, 0.0])
    assert not eng.parts_collide(far)


def test_same_answer_for_one_and_two_workers_and_repeated_seeds(small_task):
    for method in ("method1", "method2", "exhaustive"):
        a = search_assembly(small_task, method, workers=1, seed=3)
        b = search_assembly(small_task, method, workers=2, seed=3)
        c = search_assembly(small_task, method, workers=2, seed=3)
        assert a.status == b.status == c.status
        assert triples(a) == triples(b) == triples(c)
        assert a.funnel == b.funnel == c.funnel
        assert a.pairs_per_candidate == b.pairs_per_candidate
        for sa, sb in zip(a.solutions, b.solutions):
            for k in sa.q:
                np.testing.assert_array_equal(sa.q[k], sb.q[k])
            assert sa.score == sb.score


def _brute_force(task: AssemblyTask, seed: int = 0) -> set[tuple[int, str, int, int]]:
    """Every (candidate, right grasp, left grasp) checked one query at a time, in Python,
    with the search's own single queries and seeds but none of its ordering or caching."""
    eng = task.engine()
    c = task.candidates
    home = task.robot.initial_pose
    grasps = {"A": task.grasps_A, "B": task.grasps_B}
    T_table = {"A": task.T_world_A_table, "B": task.T_world_B_table}
    reach = {arm: (task.robot.ik_solver(arm).shoulder, task.robot.ik_solver(arm).reach_radius)
             for arm in ARMS}  # fmt: skip

    def reachable(arm, T):
        s, r = reach[arm]
        return np.linalg.norm(T[:3, 3] - s) <= r

    def ik(arm, T, q0, part, g, cand, pose):
        ai, pi = ARMS.index(arm), "AB".index(part)
        return eng.ik(arm, T, q0, seed=_core.assembly_ik_seed(seed, ai, pi, g, cand, pose))

    def arm_q(arm, q12):
        return q12[:6] if arm == "right" else q12[6:]

    out = set()
    poses = task.candidate_poses()
    for k, T_A in enumerate(poses):
        T_B = T_A @ task.T_A_B
        shift = np.eye(4)
        shift[:3, 3] = T_A[:3, :3] @ task.direction * task.retreat
        asm = {"A": T_A, "B": T_B}
        pre = {"A": T_A, "B": shift @ T_B}
        parts = {"right": "A", "left": "B"}
        if not all(
            _core.side_ok(arm, _centre(task, parts[arm], asm[parts[arm]]), c.side_margin)
            for arm in ARMS
        ):
            continue
        ok = {}
        for arm in ARMS:
            part = parts[arm]
            other = "B" if part == "A" else "A"
            ok[arm] = {}
            for g, (T_pt, w, _) in enumerate(zip(*grasps[part])):
                Tg = T_table[part] @ T_pt
                Tp = Tg.copy()
                Tp[:3, 3] -= task.approach_distance * Tg[:3, 2]
                kw = {f"T_world_{other}": T_table[other]}
                if eng.check_hand(arm, Tg, w, table=True, **kw):
                    continue
                kw[f"T_world_{part}"] = T_table[part]
                if eng.check_hand(arm, Tp, task.open_width, table=True, **kw):
                    continue
                Ta, Tpa = asm[part] @ T_pt, pre[part] @ T_pt
                if not all(reachable(arm, T) for T in (Tg, Tp, Ta, Tpa)):
                    continue
                if eng.check_hand(arm, Ta, w, table=True, **{f"T_world_{other}": asm[other]}):
                    continue
                if eng.check_hand(arm, Tpa, w, table=True, **{f"T_world_{other}": pre[other]}):
                    continue
                q_pre = ik(arm, Tp, arm_q(arm, home), part, g, -1, 0)
                q_g = None if q_pre is None else ik(arm, Tg, q_pre, part, g, -1, 1)
                q_a = None if q_g is None else ik(arm, Ta, arm_q(arm, home), part, g, k, 2)
                if q_a is None:
                    continue
                q_pa = q_a if part == "A" else ik(arm, Tpa, q_a, part, g, k, 3)
                if q_pa is None:
                    continue
                ok[arm][g] = dict(Ta=Ta, Tpa=Tpa, w=w, T_pt=T_pt, q=(q_pre, q_g, q_pa, q_a))
        for gr, r in ok["right"].items():
            for gl, lft in ok["left"].items():
                if not _core.symmetry_ok(r["Ta"][:3, 3], lft["Ta"][:3, 3], c.symmetry_margin):
                    continue
                if eng.hands_collide(r["Ta"], r["w"], lft["Ta"], lft["w"]) or eng.hands_collide(
                    r["Tpa"], r["w"], lft["Tpa"], lft["w"]
                ):
                    continue
                held = (
                    (0, np.linalg.inv(r["T_pt"]), r["w"]),
                    (1, np.linalg.inv(lft["T_pt"]), lft["w"]),
                )
                q = [np.concatenate([r["q"][i], lft["q"][i]]) for i in range(4)]
                if not (eng.state_valid(q[3], held) and eng.state_valid(q[2], held)):
                    continue
                if not eng.state_valid(q[1], held, held_on_table=True):
                    continue
                empty = ((-1, np.eye(4), task.open_width), (-1, np.eye(4), task.open_width))
                if not eng.state_valid(q[0], empty):
                    continue
                out.add((k, "right", gr, gl))
    return out


def test_exhaustive_equals_brute_force_on_a_small_candidate_set(small_task):
    found = search_assembly(small_task, "exhaustive", workers=2)
    brute = _brute_force(small_task)
    assert brute, "the small task should have solutions"
    assert triples(found) == brute


# ---------------------------------------------------------------------------------- infeasible
def test_parts_too_large_to_grasp_are_infeasible_with_the_grasp_stage_empty(task):
    import trimesh

    big = trimesh.creation.box((0.2, 0.2, 0.2))
    grasps = dualasm.plan_grasps(big)
    assert len(grasps.poses) == 0
    t = AssemblyTask(
        big, task.mesh_B, grasps, task.grasps_B, task.T_A_B,
        T_world_A_table=task.T_world_A_table, T_world_B_table=task.T_world_B_table,
        table=task.table, robot=task.robot, hand=task.hand, allowed=task.allowed,
    )  # fmt: skip
    r = search_assembly(t, "exhaustive")
    assert r.status == _core.Status.infeasible and not r.solutions
    assert r.stage("grasps", "right").tested == 0
    assert r.stage("solutions").passed == 0


def test_assembly_point_out_of_reach_is_infeasible_at_the_reach_stage(task):
    far = AssemblyTask(
        task.mesh_A, task.mesh_B, task.grasps_A, task.grasps_B, task.T_A_B,
        T_world_A_table=task.T_world_A_table, T_world_B_table=task.T_world_B_table,
        table=task.table, robot=task.robot, hand=task.hand, allowed=task.allowed,
        candidates=CandidateSettings(point=(1.6, 0.0, 0.4), level=0, spins=2),
    )  # fmt: skip
    for method in ("method1", "method2", "exhaustive"):
        r = search_assembly(far, method)
        assert r.status == _core.Status.infeasible, method
        emptied = r.emptied_stage
        assert emptied is not None and emptied.name == "assembly_reach", r.funnel_table()


def test_time_budget_returns_timeout(task):
    r = search_assembly(task, "exhaustive", termination=_core.Termination(1e-4))
    assert r.status == _core.Status.timeout
    assert r.candidates_examined < 336


def test_a_cancelled_termination_returns_cancelled_without_an_exception(task):
    stop = _core.Termination()
    stop.cancel()
    r = search_assembly(task, "exhaustive", termination=stop)
    assert r.status == _core.Status.cancelled and str(r.status) == "cancelled"
    assert r.candidates_examined == 0 and not r.solutions


@pytest.fixture(scope="module")
def long_task(task) -> AssemblyTask:
    """Level 2 x 8 spins: 1296 rotations, seconds of exhaustive search on one worker."""
    return AssemblyTask(
        task.mesh_A, task.mesh_B, task.grasps_A, task.grasps_B, task.T_A_B,
        T_world_A_table=task.T_world_A_table, T_world_B_table=task.T_world_B_table,
        table=task.table, robot=task.robot, hand=task.hand, allowed=task.allowed,
        candidates=CandidateSettings(level=2, spins=8),
    )  # fmt: skip


def test_cancel_from_another_thread_ends_the_search_as_cancelled(long_task):
    stop = _core.Termination()
    long_task.engine()  # built before the timer starts
    timer = threading.Timer(0.3, stop.cancel)
    timer.start()
    try:
        r = search_assembly(long_task, "exhaustive", termination=stop)
    finally:
        timer.cancel()
    assert r.status == _core.Status.cancelled
    assert 0 < r.candidates_examined < 1296


def test_ctrl_c_raises_keyboard_interrupt_from_the_search(long_task):
    long_task.engine()
    # Python's own SIGINT handler, as at a terminal (a shell starts background jobs with
    # SIGINT ignored, and then interrupt_main does nothing).
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    timer = threading.Timer(0.3, _thread.interrupt_main)
    raised = False
    try:
        timer.start()
        t0 = time.monotonic()
        try:
            search_assembly(long_task, "exhaustive", workers=2)
        except KeyboardInterrupt:
            raised = True
    finally:
        timer.cancel()
        signal.signal(signal.SIGINT, previous)
    assert raised, f"the search ended after {time.monotonic() - t0:.2f} s without Ctrl-C"


@pytest.mark.parametrize("level", [0, 1, 2, 3])
def test_icosphere_directions_are_trimesh_icosphere_vertices(level):
    """The own icosphere (kept to avoid importing trimesh on the planning path) has exactly
    trimesh's vertices, in another order."""
    import trimesh

    ours = icosphere_directions(level)
    ref = np.asarray(trimesh.creation.icosphere(subdivisions=level, radius=1.0).vertices)
    assert ours.shape == ref.shape
    # every vertex of one is a vertex of the other (to 1e-9)
    d = np.linalg.norm(ours[:, None, :] - ref[None, :, :], axis=2)
    assert d.min(axis=1).max() < 1e-9 and d.min(axis=0).max() < 1e-9


def test_hands_clear_the_other_part_all_along_the_insertion():
    """The hand checks at pre-assembly and assembly miss a hand that the moving part sweeps
    through on the way in (the bracket onto the block, 3 of its first 4 motions once failed
    at insert). Every solution's hands clear the other part at 14 poses along the insertion
    (python-fcl, the hand pieces at the grasp width), and the funnel names the rejections."""
    fcl = pytest.importorskip("fcl")
    task = AssemblyTask.from_sample("bracket_block")
    r = search_assembly(task, "exhaustive", workers=2)
    assert r.solutions
    reasons = {k for s in r.funnel for k in s.reasons}
    assert any("mid-insertion" in k for k in reasons), reasons

    def bvh(v, f):
        m = fcl.BVHModel()
        m.beginModel(len(v), len(f))
        m.addSubModel(np.asarray(v, float), np.asarray(f, np.int64))
        m.endModel()
        return m

    def obj(geom, T):
        return fcl.CollisionObject(geom, fcl.Transform(T[:3, :3], T[:3, 3]))

    meshes = {"A": bvh(*task.mesh_A), "B": bvh(*task.mesh_B)}
    pieces = [bvh(p.vertices, p.faces) for p in task.hand.pieces]
    req = fcl.CollisionRequest()
    for s in list(r.solutions)[:60]:
        for f in np.linspace(0.0, 1.0, 14):
            T_B = s.T_world_B.copy()
            T_B[:3, 3] -= (1.0 - f) * task.retreat * s.insertion_world
            T = {"A": s.T_world_A, "B": T_B}
            for arm in ARMS:
                mine, other = s.part[arm], "B" if s.part[arm] == "A" else "A"
                T_tcp = T[mine] @ np.linalg.inv(s.T_tcp_part[arm])
                target = obj(meshes[other], T[other])
                for g, Tp in zip(pieces, task.hand.piece_poses(s.jaw_width[arm])):
                    hit = fcl.collide(obj(g, T_tcp @ Tp), target, req, fcl.CollisionResult())
                    assert hit == 0, (s.candidate, arm, f)
