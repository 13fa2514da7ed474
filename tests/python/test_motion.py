"""12-D motion planning, straight lines, time parameterisation and the assembly motion.

Validity here is a real geometric check written in the test (points along the arm links, from
FK, against a box and the table), not a canned answer; the collision scene has its own tests.
"""

from __future__ import annotations

import _thread
import signal
import time

import numpy as np
import pytest

import dualasm
from dualasm._core import Status, Termination
from dualasm.motion import tcp_poses

RESOLUTION = 0.02


class LinkPoints:
    """Points along every arm link (parent origin → child origin) and on the hand, each with a
    radius, against axis-aligned boxes. describe_collision names (link, box)."""

    def __init__(self, robot, boxes: dict[str, tuple], radius: float = 0.03):
        self.robot = robot
        self.boxes = {
            k: (np.asarray(lo, float), np.asarray(hi, float)) for k, (lo, hi) in boxes.items()
        }
        self.radius = radius
        names = robot.link_names()
        self.names = names
        self.arm_links = [i for i, n in enumerate(names) if robot.model.link_arm(n) is not None]
        self.parent = [names.index(robot.model.link_parent(names[i])) for i in self.arm_links]
        self.calls = 0

    def points(self, q):
        P = self.robot.link_poses(q)[:, :3, 3]
        pts, owner = [], []
        for i, p in zip(self.arm_links, self.parent):
            for s in np.linspace(0.0, 1.0, 4):
                pts.append(P[p] + s * (P[i] - P[p]))
                owner.append(self.names[i])
        return np.array(pts), owner

    def hits(self, q):
        pts, owner = self.points(q)
        out = []
        for name, (lo, hi) in self.boxes.items():
            d = np.linalg.norm(pts - np.clip(pts, lo, hi), axis=1)
            for k in np.flatnonzero(d < self.radius):
                out.append((owner[k], name))
        return out

    def __call__(self, q) -> bool:
        self.calls += 1
        return not self.hits(q)

    def describe_collision(self, q):
        return list(dict.fromkeys(self.hits(q)))


# Right hand facing left (z_tcp = +y, x_tcp = +z); the left hand is its mirror image.
SIDE_R = np.array([[0, 0, 1], [1, 0, 0], [0, 1, 0]], float).T
MIRROR = np.diag([1.0, -1.0, 1.0])
SIDE_L = MIRROR @ SIDE_R @ MIRROR


def reference_goal(robot):
    """Both TCPs close together in front of the chest, hands facing each other."""
    Tr, Tl = np.eye(4), np.eye(4)
    Tr[:3, :3], Tr[:3, 3] = SIDE_R, [0.38, -0.06, 0.05]
    Tl[:3, :3], Tl[:3, 3] = SIDE_L, [0.38, 0.06, 0.05]
    qr = robot.ik("right", Tr)
    ql = robot.ik("left", Tl)
    assert qr is not None and ql is not None
    return np.r_[qr, ql]


@pytest.fixture(scope="module")
def problem(robot):
    """The reference problem: initial pose → hands together, past a plate that blocks the
    straight joint-space line."""
    plate = ((0.25, -0.12, -0.04), (0.5, 0.12, 0.0))
    check = LinkPoints(robot, {"plate": plate})
    q0, qg = robot.initial_pose, reference_goal(robot)
    assert check(q0) and check(qg)
    return check, q0, qg


def shrunk(check: LinkPoints, by: float = 0.02) -> LinkPoints:
    """The same obstacles with smaller points: validity at the planner's resolution holds for
    states between its checks only up to how far the links move in one step (≈ 2 cm here)."""
    return LinkPoints(check.robot, {k: v for k, v in check.boxes.items()}, check.radius - by)


def sweep_valid(check, path, resolution=RESOLUTION) -> bool:
    """Independent dense sweep (not the C++ check_path)."""
    for a, b in zip(path[:-1], path[1:]):
        n = max(1, int(np.ceil(np.max(np.abs(b - a)) / resolution)))
        for s in np.linspace(0.0, 1.0, n + 1):
            if not check(a + s * (b - a)):
                return False
    return True


def test_reference_straight_line_collides(problem):
    check, q0, qg = problem
    assert not sweep_valid(check, np.array([q0, qg]))


# The paper's rrt is exercised statistically in C++ (tests/cpp/planning) and in bench/motion.py;
# with this slow Python check it needs seconds per plan.
@pytest.mark.parametrize("planner", ["rrtconnect", "bitrrt"])
def test_path_is_valid_and_simplified_not_longer(robot, problem, planner):
    check, q0, qg = problem
    r = dualasm.plan_motion(
        robot, check, q0, qg, planner=planner, seed=1, termination=Termination(10.0)
    )
    assert r.status == Status.success, r.message
    assert r.solved
    np.testing.assert_array_equal(r.path[0], q0)
    np.testing.assert_array_equal(r.path[-1], qg)
    assert sweep_valid(check, r.path)
    assert sweep_valid(check, r.raw_path)
    assert r.length <= r.raw_length + 1e-12
    assert r.length == pytest.approx(dualasm._core.path_length(r.path))
    lo = np.r_[robot.joint_limits("right")[0], robot.joint_limits("left")[0]]
    hi = np.r_[robot.joint_limits("right")[1], robot.joint_limits("left")[1]]
    assert np.all(r.path >= lo - 1e-12) and np.all(r.path <= hi + 1e-12)


def test_same_seed_same_path(robot, problem):
    check, q0, qg = problem
    # A generous cap: the same seed gives the same path whenever the work fits the budget
    # (a loaded machine may otherwise cut the shortcutting short at the default 5 s).
    a = dualasm.plan_motion(
        robot, check, q0, qg, planner="rrtconnect", seed=7, termination=Termination(120)
    )
    b = dualasm.plan_motion(
        robot, check, q0, qg, planner="rrtconnect", seed=7, termination=Termination(120)
    )
    assert a.solved and b.solved
    assert not a.simplification_cut_short and not b.simplification_cut_short
    np.testing.assert_array_equal(a.raw_path, b.raw_path)
    np.testing.assert_array_equal(a.path, b.path)


def test_invalid_start_names_the_pair(robot, problem):
    check, _, qg = problem
    q_bad = reference_goal(robot)
    q_bad[[2, 8]] = -0.3  # elbows up into the plate region
    q_bad = robot.initial_pose.copy()
    right_up = robot.ik("right", _pose([0.35, -0.1, -0.05]))
    assert right_up is not None
    q_bad[:6] = right_up
    assert not check(q_bad)
    r = dualasm.plan_motion(robot, check, q_bad, qg)
    assert r.status == Status.invalid_start
    assert ("RARM_TCP", "plate") in r.colliding_pairs or any(
        b == "plate" and a.startswith("R") for a, b in r.colliding_pairs
    )
    assert "plate" in r.message


def _pose(p):
    T = np.eye(4)
    T[:3, :3] = np.diag([-1.0, 1.0, -1.0])
    T[:3, 3] = p
    return T


def test_out_of_limits_goal_and_bad_input(robot, problem):
    check, q0, qg = problem
    q = qg.copy()
    q[9] = 10.0
    r = dualasm.plan_motion(robot, check, q0, q)
    assert r.status == Status.invalid_goal
    assert "LARM_JOINT3" in r.message
    with pytest.raises(dualasm.InputError, match="expected one of"):
        dualasm.plan_motion(robot, check, q0, qg, planner="rrt_connect")
    with pytest.raises(dualasm.InputError, match=r"\(12,\)"):
        dualasm.plan_motion(robot, check, q0[:6], qg)
    with pytest.raises(ValueError, match="time_budget"):
        dualasm.plan_motion(robot, check, q0, qg, termination=Termination(-1))
    with pytest.raises(dualasm.InputError, match="termination must be"):
        dualasm.plan_motion(robot, check, q0, qg, termination=5.0)
    with pytest.raises(dualasm.InputError, match="scene must be"):
        dualasm.plan_motion(robot, 42, q0, qg)


def enclosed(goal, inner=0.2, outer=0.35):
    """Valid only outside a shell around the goal (the goal itself valid, but enclosed)."""

    def check(q):
        d = np.linalg.norm(q - goal)
        return not (inner <= d < outer)

    return check


def test_enclosed_goal_times_out_within_the_limit(robot):
    q0 = robot.initial_pose
    qg = q0.copy()
    qg[1] -= 0.8
    t0 = time.perf_counter()
    r = dualasm.plan_motion(
        robot, dualasm.CallbackValidator(enclosed(qg)), q0, qg, termination=Termination(0.5)
    )
    wall = time.perf_counter() - t0
    assert r.status == Status.timeout
    assert len(r.path) == 0
    assert 0.5 <= wall <= 0.5 + 0.4  # the budget is honoured (slack for a loaded CI machine)
    assert "0.5" in r.message


def test_ctrl_c_stops_a_long_plan(robot):
    """Ctrl-C while the planner runs (sent from inside the validity callable once planning is
    under way, so no timer races a loaded machine) raises KeyboardInterrupt promptly."""
    q0 = robot.initial_pose
    qg = q0.copy()
    qg[1] -= 0.8
    inner = enclosed(qg)
    calls = []

    def check(q):
        calls.append(1)
        if len(calls) == 200:
            _thread.interrupt_main()
        return inner(q)

    # Python's own SIGINT handler, as at a terminal (a shell starts background jobs, CI's for
    # one, with SIGINT ignored, and then interrupt_main does nothing).
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        t0 = time.perf_counter()
        with pytest.raises(KeyboardInterrupt):
            dualasm.plan_motion(robot, check, q0, qg, termination=Termination(30.0))
        assert time.perf_counter() - t0 < 5.0  # far below the 30 s limit, with slack for load
    finally:
        signal.signal(signal.SIGINT, previous)
    assert len(calls) >= 200


def test_exception_in_the_validity_callable_propagates(robot, problem):
    _, q0, qg = problem
    calls = []

    def broken(q):
        calls.append(1)
        if len(calls) > 5:
            raise RuntimeError("boom")
        return True

    with pytest.raises(RuntimeError, match="boom"):
        dualasm.plan_motion(robot, broken, q0, qg)


# --------------------------------------------------------------------------- straight lines
def test_straight_lines_stay_on_the_line(robot):
    free = LinkPoints(robot, {})
    q0 = robot.initial_pose
    d = np.array([[0.0, 0.0, 0.08], [0.03, -0.02, 0.06]])
    r = dualasm.plan_straight_line(robot, free, q0, displacement=d)
    assert r.solved, r.message
    assert r.max_line_error < 1e-3
    T0 = tcp_poses(robot, q0)
    for k, arm in enumerate(("right", "left")):
        p0, p1 = T0[k, :3, 3], T0[k, :3, 3] + d[k]
        u = (p1 - p0) / np.linalg.norm(p1 - p0)
        dense = dualasm._core.densify_path(r.path, 0.005)
        for q in dense:
            T = robot.fk(arm, q[6 * k : 6 * k + 6])
            e = T[:3, 3] - p0
            assert np.linalg.norm(e - (e @ u) * u) < 1e-3
            assert np.allclose(T[:3, :3], T0[k, :3, :3], atol=1e-3)
        np.testing.assert_allclose(
            robot.fk(arm, r.path[-1][6 * k : 6 * k + 6])[:3, 3], p1, atol=1e-5
        )
    assert np.max(np.abs(np.diff(r.path, axis=0))) <= 0.15


def test_straight_line_into_an_obstacle_is_infeasible(robot):
    q0 = robot.initial_pose
    p = tcp_poses(robot, q0)[1, :3, 3]
    box = LinkPoints(robot, {"lid": (p - [0.1, 0.1, 0.08], p - [-0.1, -0.1, 0.06])}, radius=0.01)
    assert box(q0)
    r = dualasm.plan_straight_line(robot, box, q0, displacement=[[0, 0, 0], [0, 0, -0.1]])
    assert r.status == Status.infeasible
    assert any(b == "lid" for _, b in r.colliding_pairs)
    with pytest.raises(dualasm.InputError, match="exactly one"):
        dualasm.plan_straight_line(robot, box, q0)


# --------------------------------------------------------------------------- timing
def _check_limits(robot, traj, amax):
    vmax = np.r_[robot.velocity_limits("right"), robot.velocity_limits("left")]
    assert np.all(np.abs(traj.qd) <= vmax * (1 + 1e-9))
    assert np.all(np.abs(traj.qdd) <= amax * (1 + 1e-9))
    # Independent: finite differences of the sampled positions.
    dt = np.diff(traj.times)
    v_fd = np.diff(traj.q, axis=0) / dt[:, None]
    assert np.all(np.abs(v_fd) <= vmax * 1.02)
    np.testing.assert_array_equal(traj.qd[0], 0.0)
    np.testing.assert_array_equal(traj.qd[-1], 0.0)


@pytest.mark.parametrize("amax", [0.5, 2.0])
def test_timed_trajectory_within_limits(robot, problem, amax):
    check, q0, qg = problem
    r = dualasm.plan_motion(robot, check, q0, qg, planner="rrtconnect", seed=2)
    assert r.solved
    traj = dualasm.time_parameterize(robot, r.path, acceleration_limit=amax, validator=check)
    _check_limits(robot, traj, amax)
    np.testing.assert_allclose(traj.q[0], q0)
    np.testing.assert_allclose(traj.q[-1], qg)
    assert all(shrunk(check)(q) for q in traj.q)
    # Both arms start moving and come to rest together: each arm moves in the first and the
    # last 10 % of the time (one 12-D timing, no arm waits for the other at the ends).
    n = len(traj.times)
    for sl in (slice(0, 6), slice(6, 12)):
        speed = np.linalg.norm(traj.qd[:, sl], axis=1)
        assert speed[1 : n // 10].max() > 0
        assert speed[-n // 10 : -1].max() > 0


def test_exact_fallback_follows_the_polyline(robot):
    q0 = robot.initial_pose
    path = np.array([q0, q0 + 0.3 * np.eye(12)[0], q0 + 0.3 * np.eye(12)[0] + 0.3 * np.eye(12)[7]])

    # A validator that only accepts states on the polyline forces the exact timing.
    def on_polyline(q):
        d = q - q0
        return abs(d[0]) < 0.3 + 1e-9 and (abs(d[7]) < 1e-9 or abs(d[0] - 0.3) < 1e-9)

    traj = dualasm.time_parameterize(robot, path, validator=on_polyline, acceleration_limit=1.0)
    _check_limits(robot, traj, 1.0)
    assert all(on_polyline(q) for q in traj.q)
    np.testing.assert_allclose(traj.q[-1], path[-1])


# --------------------------------------------------------------------------- assembly motion
def synthetic_solution(robot):
    """Key configurations by IK: parts on the table in front of each arm, lifted, then
    brought together in front of the chest and pushed 3 cm towards each other."""
    down = np.diag([-1.0, 1.0, -1.0])

    def q_at(pr, pl, Rr=down, Rl=down):
        Tr, Tl = np.eye(4), np.eye(4)
        Tr[:3, :3], Tr[:3, 3] = Rr, pr
        Tl[:3, :3], Tl[:3, 3] = Rl, pl
        qr = robot.ik("right", Tr)
        ql = robot.ik("left", Tl)
        assert qr is not None and ql is not None
        return np.r_[qr, ql]

    side_r, side_l = SIDE_R, SIDE_L
    return dualasm.AssemblyKeyframes(
        q_pregrasp=q_at([0.40, -0.18, -0.06], [0.40, 0.18, -0.06]),
        q_grasp=q_at([0.40, -0.18, -0.11], [0.40, 0.18, -0.11]),
        q_preassembly=q_at([0.38, -0.10, 0.05], [0.38, 0.10, 0.05], side_r, side_l),
        q_assembly=q_at([0.38, -0.085, 0.05], [0.38, 0.085, 0.05], side_r, side_l),
        parts=("block", "peg"),
        T_tcp_part=np.stack([np.eye(4), np.eye(4)]),
        q_lift=q_at([0.40, -0.18, -0.01], [0.40, 0.18, -0.01]),
    )


def test_assembly_motion(robot):
    table = LinkPoints(robot, {"table": ((0.15, -0.7, -0.25), (0.95, 0.7, -0.17))}, radius=0.025)
    task = dualasm.AssemblyMotionTask(robot=robot, scene=table, planner="rrtconnect")
    sol = synthetic_solution(robot)
    plan = dualasm.plan_assembly_motion(task, sol)
    assert plan.solved, (plan.failed_segment, [s.message for s in plan.segments])
    names = [s.name for s in plan.segments]
    assert names == ["to_pregrasp", "approach", "close", "lift", "transfer", "insert"]
    kinds = [s.kind for s in plan.segments]
    assert kinds == ["plan", "line", "gripper", "line", "plan", "line"]
    traj = plan.trajectory
    assert len(plan.gripper) == len(traj.times)
    assert np.all(np.diff(traj.times) > 0)
    _check_limits(robot, traj, task.acceleration_limit)
    assert all(shrunk(table)(q) for q in traj.q)
    # Segments join: each starts where the previous ended.
    ends = [s.path[-1] for s in plan.segments]
    for prev_end, s in zip(ends[:-1], plan.segments[1:]):
        np.testing.assert_allclose(s.path[0], prev_end, atol=1e-12)
    np.testing.assert_allclose(plan.gripper[0], sol.gripper_open)
    np.testing.assert_allclose(plan.gripper[-1], sol.gripper_closed)
    assert plan.duration == pytest.approx(traj.times[-1])
    d = plan.to_dict()
    assert d["status"] == "success" and len(d["segments"]) == 6
    # The insertion ends where the solution says (TCP poses of q_assembly).
    np.testing.assert_allclose(
        tcp_poses(robot, traj.q[-1]), tcp_poses(robot, sol.q_assembly), atol=1e-5
    )


def test_assembly_motion_reports_the_failed_segment(robot):
    sol = synthetic_solution(robot)
    # An obstacle on the right hand's insertion line (y -0.10 → -0.085).
    wall = LinkPoints(robot, {"wall": ((0.3, -0.088, 0.0), (0.5, -0.06, 0.1))}, radius=0.01)
    task = dualasm.AssemblyMotionTask(robot=robot, scene=wall, planner="rrtconnect")
    plan = dualasm.plan_assembly_motion(task, sol)
    assert not plan.solved
    assert plan.failed_segment == "insert"
    assert plan.status == Status.infeasible
    assert any(b == "wall" for _, b in plan.segments[-1].colliding_pairs)


def test_default_lift_is_straight_up(robot):
    table = LinkPoints(robot, {"table": ((0.15, -0.7, -0.25), (0.95, 0.7, -0.17))}, radius=0.025)
    sol = synthetic_solution(robot)
    sol.q_lift = None
    task = dualasm.AssemblyMotionTask(
        robot=robot, scene=table, planner="rrtconnect", lift_height=0.04
    )
    plan = dualasm.plan_assembly_motion(task, sol)
    assert plan.solved, plan.segments[-1].message
    lift = next(s for s in plan.segments if s.name == "lift")
    dz = tcp_poses(robot, lift.path[-1])[:, :3, 3] - tcp_poses(robot, lift.path[0])[:, :3, 3]
    np.testing.assert_allclose(dz, [[0, 0, 0.04], [0, 0, 0.04]], atol=1e-5)


# --------------------------------------------------------------------------- with the scene
@pytest.fixture(scope="module")
def plate_scene(robot):
    trimesh = pytest.importorskip("trimesh")
    scene = dualasm.Scene(robot)  # the SRDF's disabled pairs only: the initial pose is valid
    T = np.eye(4)
    T[:3, 3] = [0.375, 0.0, -0.02]
    scene.add_object("plate", trimesh.creation.box(extents=[0.25, 0.24, 0.04]), T)
    return scene


def test_scene_plan_is_valid_densely(robot, plate_scene):
    q0, qg = robot.initial_pose, reference_goal(robot)
    assert plate_scene.is_valid(q0, {}) and plate_scene.is_valid(qg, {})
    line = dualasm._core.densify_path(np.array([q0, qg]), RESOLUTION)
    assert not np.all(plate_scene.is_valid_batch(line, {}))
    r = dualasm.plan_motion(robot, plate_scene, q0, qg, planner="rrtconnect", seed=0, held={})
    assert r.solved, r.message
    dense = dualasm._core.densify_path(r.path, RESOLUTION)
    assert np.all(plate_scene.is_valid_batch(dense, {}))
    assert r.length <= r.raw_length


def test_scene_invalid_start_names_the_pair(robot, plate_scene):
    q = robot.initial_pose.copy()
    T = tcp_poses(robot, q)[0]
    T[:3, 3] = [0.35, -0.05, -0.02]  # right TCP inside the plate
    q[:6] = robot.ik("right", T, q_seed=q[:6])
    r = dualasm.plan_motion(robot, plate_scene, q, reference_goal(robot), held={})
    assert r.status == Status.invalid_start
    assert any("plate" in p for p in r.colliding_pairs), r.colliding_pairs
    assert "plate" in r.message


def test_scene_validator_allowed_pairs(robot, plate_scene):
    q = robot.initial_pose.copy()
    T = tcp_poses(robot, q)[0]
    T[:3, 3] = [0.35, -0.05, -0.02]
    q[:6] = robot.ik("right", T, q_seed=q[:6])
    pairs = plate_scene.colliding_pairs(q, {})
    v = dualasm.motion.as_validator(plate_scene, {}, allowed=pairs)
    assert not dualasm.motion.as_validator(plate_scene, {}).is_valid(q)
    assert v.is_valid(q) and v.describe_collision(q) == []
    with pytest.raises(dualasm.InputError, match="unknown body"):
        dualasm.motion.as_validator(plate_scene, {}, allowed=[("plate", "nope")])


def test_scene_rrt_default_range_does_not_stall(robot, plate_scene):
    """The paper's RRT (goal bias 0.3) at the default range (OMPL's, 20 % of the extent) on the
    reference problem: with 0.2 rad about half the seeds stall for good (bench/motion.py)."""
    q0, qg = robot.initial_pose, reference_goal(robot)
    for seed in range(6):
        r = dualasm.plan_motion(robot, plate_scene, q0, qg, planner="rrt", seed=seed, held={})
        assert r.solved, f"seed {seed}: {r.message}"
        # Work, not wall time (a loaded machine is slower): about 7k-45k checks for these
        # seeds; a stalled RRT runs to its 5 s cap, hundreds of thousands.
        assert r.validity_checks < 150_000, f"seed {seed}: {r.validity_checks} checks"
        dense = dualasm._core.densify_path(r.path, RESOLUTION)
        assert np.all(plate_scene.is_valid_batch(dense, {}))


def test_cancel_from_another_thread_gives_cancelled(robot):
    """termination.cancel() from another thread ends the plan with Status.cancelled, no
    exception (Ctrl-C raises KeyboardInterrupt, see above)."""
    import threading

    q0 = robot.initial_pose
    qg = q0.copy()
    qg[1] -= 0.8
    termination = Termination()  # no budget: only the cancel ends this unreachable goal
    timer = threading.Timer(0.2, termination.cancel)
    timer.start()
    try:
        r = dualasm.plan_motion(
            robot, dualasm.CallbackValidator(enclosed(qg)), q0, qg, termination=termination
        )
    finally:
        timer.cancel()
    assert r.status == Status.cancelled, r.message
    assert len(r.path) == 0
