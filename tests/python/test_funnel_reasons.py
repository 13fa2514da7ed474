"""The search's funnel says why (issue 13, item 4) and checks the straight segments (issue 15,
item 4): the reasons of a case whose answer is known analytically, their independence of the
worker count, and the straight lines of accepted and rejected solutions against the motion's
own straight-line planner."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

import dualasm
from dualasm.assembly import AssemblyTask, CandidateSettings, search_assembly
from dualasm.motion import plan_straight_line

SMALL = CandidateSettings(level=0, spins=8)  # 96 rotations


@pytest.fixture(scope="module")
def small_task() -> AssemblyTask:
    return AssemblyTask.from_sample("peg_hole", candidates=SMALL)


def _side_grasps(z_closing: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Grasps of a flat plate (its frame at its centre, thickness along z) from the side:
    approach horizontal in 8 directions, TCP at the plate's mid-height; fingers closing
    vertically across the 2 mm thickness, or horizontally across the 60 mm plate."""
    poses, widths = [], []
    for k in range(8):
        a = 2 * np.pi * k / 8
        z = np.array([np.cos(a), np.sin(a), 0.0])  # approach, horizontal
        y = np.array([0.0, 0.0, 1.0]) if z_closing else np.array([-np.sin(a), np.cos(a), 0.0])
        T = np.eye(4)
        T[:3, 0], T[:3, 1], T[:3, 2] = np.cross(y, z), y, z
        T[:3, 3] = -0.03 * z  # the TCP 30 mm inside the plate's rim
        poses.append(T)
        widths.append(0.002 if z_closing else 0.06)
    return np.array(poses), np.array(widths), np.ones(len(poses))


@pytest.mark.parametrize("z_closing", [True, False])
def test_side_grasps_of_a_flat_plate_are_rejected_for_fingers_below_the_table_top(
    small_task, z_closing
):
    # Analytic: the plate lies on the table, 2 mm thick, the TCP 1 mm above the table top.
    # Closing vertically, the lower finger's pad sits at the TCP's height − 1 mm and is 8 mm
    # deep; closing horizontally, each pad reaches 11 mm (half its 22 mm width) below the TCP.
    # Either way every grasp's fingers are below the table top, and the fingers are the first
    # pieces the hand check tests.
    t = small_task
    plate = trimesh.creation.box((0.06, 0.06, 0.002))
    T_plate = np.eye(4)
    T_plate[:3, 3] = [0.35, 0.15, t.table.height + 0.001]
    task = AssemblyTask(
        t.mesh_A,
        (np.asarray(plate.vertices), np.asarray(plate.faces)),
        t.grasps_A,
        _side_grasps(z_closing),
        t.T_A_B,
        direction=t.direction,
        T_world_A_table=t.T_world_A_table,
        T_world_B_table=T_plate,
        table=t.table,
        candidates=SMALL,
        robot=t.robot,
        hand=t.hand,
        allowed=t.allowed,
        retreat=0.005,  # no hand check along the insertion: the plate sits in the block
    )
    r = search_assembly(task, "method2")  # Method 2 checks every grasp of both arms
    assert r.status == dualasm.Status.infeasible
    stage = r.stage("table_hand", "left")  # arms="right": the left hand holds B
    assert stage.tested > 0 and stage.passed == 0
    assert stage.reasons == {"fingers below the table top at grasp": stage.tested}
    assert stage.top_reasons(1)[0][2] == pytest.approx(100.0)


@pytest.mark.parametrize("method", ["method1", "method2", "exhaustive"])
def test_reasons_sum_to_the_rejections_and_do_not_depend_on_the_workers(small_task, method):
    runs = [search_assembly(small_task, method, workers=w, retreat_distance=0.1) for w in (1, 3)]
    one, three = ([(s.name, s.arm, s.tested, s.passed, s.reasons) for s in r.funnel] for r in runs)
    assert one == three
    rejecting = [s for s in runs[0].funnel if s.tested > s.passed]
    assert rejecting
    for s in rejecting:  # every rejection has its reason
        assert sum(s.reasons.values()) == s.tested - s.passed, s
    names = {k for s in runs[0].funnel for k in s.reasons}
    assert any("below the table top" in k for k in names)
    off = search_assembly(small_task, method, reasons=False)
    assert all(not s.reasons for s in off.funnel)
    assert [(s.name, s.tested, s.passed) for s in off.funnel] == [
        (s.name, s.tested, s.passed)
        for s in search_assembly(small_task, method, retreat_distance=0.0).funnel
    ]


ARMS = ("right", "left")


def _tcp(robot, q12) -> np.ndarray:
    return np.stack([robot.fk(a, q12[6 * i : 6 * i + 6]) for i, a in enumerate(ARMS)])


def _failed_lines(robot, sol, lift: float, retreat: float, **options) -> list[str]:
    """Which of the solution's straight segments the motion's own straight-line planner (IK
    continuity only: every state valid) cannot follow, chained as the motion chains them."""

    def line(q, goal=None, displacement=None):
        r = plan_straight_line(robot, lambda q: True, q, goal, displacement=displacement,
                               **options)  # fmt: skip
        return np.asarray(r.path)[-1] if r.status == dualasm.Status.success else None

    q = {k: np.asarray(v, dtype=float).reshape(12) for k, v in sol.q.items()}
    failed = []
    end = line(q["pregrasp"], _tcp(robot, q["grasp"]))
    if end is None:
        return ["approach"]
    if line(end, displacement=np.array([[0, 0, lift], [0, 0, lift]], dtype=float)) is None:
        failed.append("lift")
    end = line(q["preassembly"], _tcp(robot, q["assembly"]))
    if end is None:
        return failed + ["insert"]
    if line(end, displacement=-retreat * _tcp(robot, end)[:, :3, 2]) is None:
        failed.append("retreat")
    return failed


def test_accepted_lines_pass_the_motions_check_and_rejected_ones_fail_it(small_task):
    # A 0.2 m retreat drives many arms to their joint limits (the Nextage's IK then has no
    # solution on the line): the stage rejects those; 0 = not checked.
    robot = small_task.robot
    lift, retreat = 0.05, 0.2
    on = search_assembly(small_task, "exhaustive", lift_height=lift, retreat_distance=retreat)
    off = search_assembly(small_task, "exhaustive", straight_lines=False)
    stage = on.stage("straight_lines")
    assert stage.tested == len(off.solutions) and stage.passed == len(on.solutions)
    assert 0 < stage.passed < stage.tested
    assert all("retreat line" in k or "lift line" in k for k in stage.reasons)
    key = lambda s: (s.candidate, s.arm_for_A, s.grasp_id["right"], s.grasp_id["left"])  # noqa: E731
    accepted = {key(s) for s in on.solutions}
    rejected = [s for s in off.solutions if key(s) not in accepted]
    assert len(rejected) == stage.tested - stage.passed
    # The motion's defaults (5 mm waypoints, 0.15 rad jumps) on accepted solutions; the
    # search's own sampling (1 mm, 0.1 rad) on rejected ones.
    rng = np.random.default_rng(0)
    for s in rng.choice(on.solutions, size=min(8, len(on.solutions)), replace=False):
        assert _failed_lines(robot, s, lift, retreat) == []
    for s in rng.choice(rejected, size=min(8, len(rejected)), replace=False):
        assert _failed_lines(robot, s, lift, retreat, step=0.001, max_joint_step=0.1) != []


def test_the_inserting_hand_alone_retreats_when_asked(small_task):
    # arms="right": the right hand holds A, the left one inserts B.
    both = search_assembly(small_task, "exhaustive", retreat_distance=0.2).stage("straight_lines")
    insert = search_assembly(
        small_task, "exhaustive", retreat_distance=0.2, retreat_arms="insert"
    ).stage("straight_lines")
    assert insert.tested == both.tested
    assert both.passed <= insert.passed < insert.tested
    assert insert.reasons and all(k.startswith("left arm:") for k in insert.reasons)
    assert any(k.startswith("right arm:") and "retreat" in k for k in both.reasons)
    with pytest.raises(dualasm.InputError, match="retreat_arms"):
        search_assembly(small_task, "exhaustive", retreat_arms="right")


def test_a_release_opening_checks_the_inserting_hand_opened_at_assembly(small_task):
    """The cycle's release: the hand holding B must open past its grasp width at the
    assembly pose; a wider opening can only reject more hand pairs, and those it rejects
    are rejected at assembly, the hands touching."""

    def hands(opening: float):
        r = search_assembly(small_task, "exhaustive", release_opening=opening)
        stage = next(s for s in r.funnel if s.name == "hand_vs_hand")
        return r, stage

    r0, h0 = hands(0.0)
    r1, h1 = hands(0.04)
    assert h1.passed < h0.passed and h1.passed / h1.tested < h0.passed / h0.tested
    assert len(r1.solutions) <= len(r0.solutions)
    extra = dict(h1.reasons)
    assert sum(extra.values()) == h1.tested - h1.passed
    assert any("at assembly" in reason for reason in extra)
    with pytest.raises(dualasm.InputError, match="release_opening"):
        search_assembly(small_task, "exhaustive", release_opening=-0.001)
