"""12-D dual-arm motion: planning, straight TCP lines, time parameterisation, the assembly motion.

Both arms are one 12-D problem, ``q12 = [RARM_JOINT0..5, LARM_JOINT0..5]`` (rad), planned by
the C++ :class:`_core.MotionPlanner` (OMPL; the paper's RRT with goal bias 0.3 and 500
shortcuts by default). Straight approach / lift / insertion lines are IK-interpolated in C++
(:class:`_core.StraightLinePlanner`). Every motion is time-parameterised by TOPP-RA (C++,
:func:`_core.time_optimal_trajectory`) within the URDF joint velocity limits and a configurable
acceleration limit; as one 12-D path, both arms start and stop each segment together.

Long calls take ``termination``: a :class:`dualasm.Termination` (time budget and stop flag) or
None for their default; they report ``Status.timeout`` / ``Status.cancelled`` when it fires, and
Ctrl-C raises KeyboardInterrupt.

Validity ("scene") arguments accept a :class:`dualasm.StateValidator` (C++, fast; e.g. a
collision scene's validator) or any Python callable ``f(q12) -> bool`` (slow, for tests and
foreign checkers).
"""

from __future__ import annotations

import logging
import time
import weakref
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from . import _core
from .plan import SegmentName

Status = _core.Status
Termination = _core.Termination
StateValidator = _core.StateValidator
CallbackValidator = _core.CallbackValidator
MotionPlanResult = _core.MotionPlanResult
StraightLineResult = _core.StraightLineResult

PLANNERS = ("rrt", "rrtconnect", "bitrrt", "rrtstar", "prm")

_log = logging.getLogger(__name__)


# --------------------------------------------------------------------------- validators
def as_validator(scene: Any, held: Any = None, *, jaw_width=None, allowed=()) -> StateValidator:
    """The :class:`StateValidator` for ``scene`` with ``held`` parts attached.

    ``scene`` may be a :class:`dualasm.Scene` (C++ check; ``held`` = {arm: (part, T_tcp_obj
    (4, 4))}, None = the scene's attached parts, or a ``_core.HeldParts``; ``jaw_width`` m,
    one value or (right, left), None = the scene's; ``allowed`` = body pairs ignored for this
    validator only), a StateValidator (returned as is), or a callable ``f(q12) -> bool``
    (optionally with a ``describe_collision(q12)`` attribute naming the pairs).
    """
    from .scene import Scene

    if isinstance(scene, Scene):
        scene._require_robot()
        # Scene._held is the scene's own conversion of held / jaw_width to HeldParts.
        h = scene._held(held, jaw_width)
        return _core.SceneValidator(scene.core, h, allowed=[tuple(p) for p in allowed])
    if held is not None or jaw_width is not None or allowed:
        raise _core.InputError(
            "held parts, jaw widths and allowed pairs need a dualasm.Scene, not a "
            f"{type(scene).__name__}"
        )
    if isinstance(scene, StateValidator):
        return scene
    if callable(scene):
        describe = getattr(scene, "describe_collision", None)
        return CallbackValidator(scene, describe=describe)
    raise _core.InputError(
        f"scene must be a dualasm.Scene, a dualasm.StateValidator or a callable q12 -> bool, "
        f"got {type(scene).__name__}"
    )


def _termination(termination) -> Termination | None:
    """``termination`` checked: a Termination or None (a number is refused, it says nothing of
    what it is; ``Termination(5.0)`` does)."""
    if termination is None or isinstance(termination, Termination):
        return termination
    raise _core.InputError(
        f"termination must be a dualasm.Termination or None, got {type(termination).__name__} "
        f"{termination!r} (a time budget of 5 s is Termination(5.0))"
    )


# --------------------------------------------------------------------------- 12-D planning
_planner_cache: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def plan_motion(
    robot,
    scene,
    q_start,
    q_goal,
    *,
    planner: str = "rrt",
    termination: Termination | None = None,
    seed: int = 0,
    held=None,
    jaw_width=None,
    range: float = 0.0,  # noqa: A002 - OMPL's name for the extension length
    goal_bias: float = 0.3,
    resolution: float = 0.02,
    shortcut_attempts: int = 500,
    shortcut_range_ratio: float = 0.33,
    reduce_vertices: bool = False,
    smooth: bool = False,
    max_iterations: int = 0,
) -> MotionPlanResult:
    """Plan one collision-free 12-D motion from ``q_start`` to ``q_goal`` ((12,), rad).

    ``planner``: one of ``PLANNERS`` (``"rrt"``: the paper's goal bias 0.3). ``termination``
    (None: ``Termination(5.0)``) covers planning, simplification and the final check.
    ``range`` (rad, 12-D Euclidean; 0 = OMPL's choice, 20 % of the space's extent, 2.77 rad
    for Nextage; 0.2 rad makes RRT stall in local minima, see bench/motion.py).
    ``resolution`` (rad): largest joint step between checked states; the returned path is
    re-checked at it. ``shortcut_attempts`` random shortcuts (the paper: 500), then optional
    vertex reduction and B-spline ``smooth``-ing.
    Same seed and inputs → the same path, bit for bit. Ctrl-C raises KeyboardInterrupt.

    ``held`` / ``jaw_width``: what the hands hold for a :class:`dualasm.Scene` (see
    :func:`as_validator`).

    Returns a :class:`MotionPlanResult`: ``status`` (:class:`dualasm.Status`), ``path`` (M, 12),
    ``raw_path``, ``length`` ≤ ``raw_length`` (rad), timings (s) and, for an invalid start or
    goal, ``colliding_pairs``.
    """
    if planner not in PLANNERS:
        raise _core.InputError(f"unknown planner {planner!r}; expected one of {PLANNERS}")
    q_start = robot._q12(q_start, "q_start")
    q_goal = robot._q12(q_goal, "q_goal")
    validator = as_validator(scene, held, jaw_width=jaw_width)
    mp = _core.MotionPlanner(robot.model, validator)
    return mp.plan(
        q_start,
        q_goal,
        planner=planner,
        termination=_termination(termination),
        seed=int(seed),
        range=float(range),
        goal_bias=float(goal_bias),
        resolution=float(resolution),
        shortcut_attempts=int(shortcut_attempts),
        shortcut_range_ratio=float(shortcut_range_ratio),
        reduce_vertices=bool(reduce_vertices),
        smooth=bool(smooth),
        max_iterations=int(max_iterations),
    )


def _line_planner(robot) -> _core.StraightLinePlanner:
    lp = _planner_cache.get(robot)
    if lp is None:
        # The robot's IK solvers, shared: their seed tables are built once per robot.
        lp = _core.StraightLinePlanner(
            robot.model, ik_right=robot.ik_solver("right"), ik_left=robot.ik_solver("left")
        )
        _planner_cache[robot] = lp
    return lp


def plan_straight_line(
    robot,
    scene,
    q_start,
    T_world_tcp_goal=None,
    *,
    displacement=None,
    held=None,
    jaw_width=None,
    allowed=(),
    step: float = 0.005,
    rotation_step: float = 0.05,
    max_joint_step: float = 0.15,
    resolution: float = 0.02,
    line_tolerance: float = 1e-3,
    termination: Termination | None = None,
) -> StraightLineResult:
    """Move both TCPs along straight lines from their poses at ``q_start`` (12,) rad.

    Give either ``T_world_tcp_goal`` (2, 4, 4) = (right, left) goal TCP poses (orientation is
    slerped) or ``displacement`` (2, 3) m in the world frame at fixed orientation; an arm with a
    zero move holds still. Waypoints every ``step`` m / ``rotation_step`` rad are solved by IK
    seeded with the previous one; a joint change over ``max_joint_step`` rad is a jump
    (infeasible); motions between waypoints are checked at ``resolution`` rad and the TCPs
    must stay within ``line_tolerance`` m of their lines. ``held`` / ``jaw_width`` /
    ``allowed`` (body pairs whose contact is intended on this line) for a Scene: see
    :func:`as_validator`. The line (its IK included) stops with ``Status.timeout`` /
    ``Status.cancelled`` once ``termination`` fires (None: no budget).
    """
    q_start = robot._q12(q_start, "q_start")
    if (T_world_tcp_goal is None) == (displacement is None):
        raise _core.InputError("give exactly one of T_world_tcp_goal and displacement")
    if T_world_tcp_goal is None:
        d = np.asarray(displacement, dtype=float)
        if d.shape != (2, 3):
            raise _core.InputError(
                f"displacement has shape {d.shape}, expected (2, 3): (right, left) xyz in m"
            )
        T_world_tcp_goal = tcp_poses(robot, q_start)
        T_world_tcp_goal[:, :3, 3] += d
    validator = as_validator(scene, held, jaw_width=jaw_width, allowed=allowed)
    return _line_planner(robot).plan(
        validator,
        q_start,
        np.asarray(T_world_tcp_goal, dtype=float),
        step=step,
        rotation_step=rotation_step,
        max_joint_step=max_joint_step,
        resolution=resolution,
        line_tolerance=line_tolerance,
        termination=_termination(termination),
    )


def tcp_poses(robot, q12) -> np.ndarray:
    """T_world_tcp (2, 4, 4) of (right, left) at q12 (12,) rad."""
    q12 = robot._q12(q12)
    return np.stack([robot.fk("right", q12[:6]), robot.fk("left", q12[6:])])


# --------------------------------------------------------------------------- timing
@dataclass(frozen=True)
class Trajectory:
    """A timed 12-D trajectory sampled every ``dt``: ``t`` (M,) s, ``q`` (M, 12) rad,
    ``qd`` (M, 12) rad/s, ``qdd`` (M, 12) rad/s². Starts and ends at rest."""

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray

    @property
    def duration(self) -> float:
        return float(self.t[-1]) if len(self.t) else 0.0

    def shifted(self, t0: float) -> Trajectory:
        return Trajectory(self.t + t0, self.q, self.qd, self.qdd)


def _limits12(robot, value, what: str, unit: str) -> np.ndarray:
    v = np.broadcast_to(np.asarray(value, dtype=float), (12,)).copy()
    if not np.all(np.isfinite(v)) or np.any(v <= 0):
        raise _core.InputError(f"{what} must be > 0 {unit} (a number or (12,)), got {value!r}")
    return v


def _dedupe(path: np.ndarray) -> np.ndarray:
    keep = np.r_[True, np.linalg.norm(np.diff(path, axis=0), axis=1) > 1e-12]
    return path[keep]


def _time_optimal(path: np.ndarray, vmax: np.ndarray, amax: np.ndarray, dt: float) -> Trajectory:
    """TOPP-RA (C++) along a clamped cubic spline through the waypoints (chord-length parameter).

    TOPP-RA meets 0.98 × vmax and 0.95 × amax at its grid points; the C++ call slows the whole
    timing if a sample between grid points still exceeds a full limit, _stretch re-checks it.
    """
    r = _core.time_optimal_trajectory(path, vmax, amax, dt=dt)
    if not r.solved:
        raise RuntimeError(f"TOPP-RA found no parameterisation: {r.message}")
    return _stretch(Trajectory(r.t, r.q, r.qd, r.qdd), vmax, amax)


def _stretch(traj: Trajectory, vmax: np.ndarray, amax: np.ndarray) -> Trajectory:
    """Slows the whole trajectory uniformly until every sample is within the limits."""
    r = max(
        1.0,
        float(np.max(np.abs(traj.qd) / vmax)),
        float(np.sqrt(np.max(np.abs(traj.qdd) / amax))),
    )
    if r <= 1.0:
        return traj
    return Trajectory(traj.t * r, traj.q, traj.qd / r, traj.qdd / r**2)


def _rest_to_rest(a: np.ndarray, b: np.ndarray, vmax, amax, dt: float) -> Trajectory:
    """Exact straight joint motion a → b, trapezoidal in time, all joints synchronised."""
    d = b - a
    # Per-joint limits on the path parameter's speed and acceleration (s in [0, 1]).
    with np.errstate(divide="ignore"):
        sv = float(np.min(np.where(np.abs(d) > 0, vmax / np.abs(d), np.inf)))
        sa = float(np.min(np.where(np.abs(d) > 0, amax / np.abs(d), np.inf)))
    if not np.isfinite(sv):
        return Trajectory(np.zeros(1), a[None].copy(), np.zeros((1, 12)), np.zeros((1, 12)))
    t_acc = sv / sa
    if sa * t_acc**2 >= 1.0:  # triangular profile
        t_acc = float(np.sqrt(1.0 / sa))
        sv = sa * t_acc
        t_total = 2 * t_acc
    else:
        t_total = 2 * t_acc + (1.0 - sa * t_acc**2) / sv
    n = max(2, int(np.ceil(t_total / dt)) + 1)
    t = np.linspace(0.0, t_total, n)
    s, sd, sdd = np.empty(n), np.empty(n), np.empty(n)
    for i, ti in enumerate(t):
        if ti < t_acc:
            s[i], sd[i], sdd[i] = 0.5 * sa * ti**2, sa * ti, sa
        elif ti > t_total - t_acc:
            tr = t_total - ti
            s[i], sd[i], sdd[i] = 1.0 - 0.5 * sa * tr**2, sa * tr, -sa
        else:
            s[i], sd[i], sdd[i] = 0.5 * sa * t_acc**2 + sv * (ti - t_acc), sv, 0.0
    s[-1], sd[-1] = 1.0, 0.0
    return Trajectory(t, a + s[:, None] * d, sd[:, None] * d, sdd[:, None] * d)


def _concat(parts: Sequence[Trajectory]) -> Trajectory:
    ts, qs, qds, qdds = [], [], [], []
    t0 = 0.0
    for k, p in enumerate(parts):
        skip = 1 if k > 0 else 0  # the junction sample is shared (both at rest)
        ts.append(p.t[skip:] + t0)
        qs.append(p.q[skip:])
        qds.append(p.qd[skip:])
        qdds.append(p.qdd[skip:])
        t0 += p.duration
    return Trajectory(
        np.concatenate(ts), np.concatenate(qs), np.concatenate(qds), np.concatenate(qdds)
    )


def time_parameterize(
    robot,
    path,
    *,
    acceleration_limit=2.0,
    velocity_scale: float = 1.0,
    dt: float = 0.01,
    validator=None,
    resolution: float = 0.02,
    max_deviation: float | None = None,
) -> Trajectory:
    """Time-optimal timing of a 12-D path (N, 12) rad within the limits, at rest at both ends.

    Velocity limits are the URDF's (rad/s) times ``velocity_scale``; ``acceleration_limit``
    (rad/s², a number or (12,)). TOPP-RA runs along a cubic spline through the waypoints; the
    spline must stay valid (``validator``, checked at ``resolution`` rad) and, if
    ``max_deviation`` (rad) is given, within that distance of the polyline — otherwise the path
    is timed exactly, segment by segment, stopping at each waypoint. The samples (every ``dt``
    s) never exceed a limit.
    """
    path = np.asarray(path, dtype=float)
    if path.ndim != 2 or path.shape[1] != 12 or len(path) < 1:
        raise _core.InputError(f"path has shape {path.shape}, expected (N, 12) rad, N ≥ 1")
    if not np.all(np.isfinite(path)):
        raise _core.InputError("path has non-finite values")
    if not (dt > 0 and velocity_scale > 0):
        raise _core.InputError("dt and velocity_scale must be > 0")
    vmax = velocity_scale * np.r_[robot.velocity_limits("right"), robot.velocity_limits("left")]
    amax = _limits12(robot, acceleration_limit, "acceleration_limit", "rad/s²")
    path = _dedupe(path)
    if len(path) == 1:
        z = np.zeros((1, 12))
        return Trajectory(np.zeros(1), path.copy(), z, z.copy())
    if len(path) == 2:
        return _rest_to_rest(path[0], path[1], vmax, amax, dt)
    validator = None if validator is None else as_validator(validator)
    try:
        traj = _time_optimal(path, vmax, amax, dt)
        if _spline_ok(traj, path, validator, resolution, max_deviation):
            return traj
        _log.info("time_parameterize: the spline leaves the checked path; timing it exactly")
    except RuntimeError as e:  # TOPP-RA failure: fall back to the exact timing
        _log.info("time_parameterize: %s; timing the path exactly", e)
    return _concat([_rest_to_rest(a, b, vmax, amax, dt) for a, b in zip(path[:-1], path[1:])])


def _spline_ok(traj, path, validator, resolution, max_deviation) -> bool:
    q = traj.q
    if validator is not None:
        dense = _core.densify_path(q, resolution)
        if not bool(np.all(validator.is_valid_batch(dense))):
            return False
    if max_deviation is not None:
        if _max_distance_to_polyline(q, path) > max_deviation:
            return False
    return True


def _max_distance_to_polyline(q: np.ndarray, path: np.ndarray) -> float:
    a, b = path[:-1], path[1:]
    d = b - a
    len2 = np.maximum(np.einsum("ij,ij->i", d, d), 1e-300)
    worst = 0.0
    for x in q:
        t = np.clip(np.einsum("ij,ij->i", x - a, d) / len2, 0.0, 1.0)
        worst = max(worst, float(np.min(np.linalg.norm(a + t[:, None] * d - x, axis=1))))
    return worst


# --------------------------------------------------------------------------- assembly motion
@dataclass
class AssemblyMotionTask:
    """What the motion needs besides a solution: the robot, the scene and the settings.

    ``scene``: validity for free motion (parts on the table as scene objects named as in
    ``AssemblyKeyframes.parts``); a :class:`dualasm.Scene` (the held parts are attached per
    segment, the hands closed once they hold; the held parts may touch the table during the
    lift and each other during the insertion), a StateValidator or a callable.
    ``validators`` overrides the validator of a stage by name (``"to_pregrasp"``,
    ``"approach"``, ``"lift"``, ``"transfer"``, ``"insert"``, ``"retreat"``).
    ``q_home`` (12,) rad defaults to the robot's initial pose.
    """

    robot: Any
    scene: Any
    q_home: np.ndarray | None = None
    validators: Mapping[str, Any] = field(default_factory=dict)
    planner: str = "rrt"
    seed: int = 0
    segment_time_budget: float = 5.0  # s, per 12-D segment (a child of the call's termination)
    resolution: float = 0.02  # rad
    acceleration_limit: float = 2.0  # rad/s²
    velocity_scale: float = 1.0
    dt: float = 0.01  # s, trajectory sampling
    gripper_time: float = 0.5  # s, to close or open the grippers
    line_step: float = 0.005  # m
    lift_height: float = 0.05  # m, straight up from the grasp when the keyframes have no q_lift
    release: bool = False  # open both grippers and retreat at the end
    retreat_distance: float = 0.05  # m, back along each TCP's -z after release


@dataclass
class AssemblyKeyframes:
    """The key configurations of an assembly-search solution, for the motion.

    All q are (12,) rad ``[RARM_JOINT0..5, LARM_JOINT0..5]`` (from the search's per-arm
    values: ``np.r_[q_right, q_left]``): ``q_pregrasp`` (hands above the parts), ``q_grasp``
    (reached from q_pregrasp by straight TCP lines along each approach axis), ``q_lift``
    (parts lifted; None: straight up by ``AssemblyMotionTask.lift_height``), ``q_preassembly``
    (both parts apart in front of the chest, aligned on the assembly axis), ``q_assembly``
    (reached from q_preassembly by straight lines along the assembly direction). The straight
    segments follow the TCP poses of these configurations; IK keeps joint continuity from the
    segment's start. ``parts`` = (right part, left part) names in the scene (None: that hand
    holds nothing), ``T_tcp_part`` (2, 4, 4) each part in its TCP frame (T_tcp_part =
    inv(T_world_tcp) @ T_world_part at the grasp), ``gripper_open`` / ``gripper_closed``
    (2,) jaw widths in m.
    """

    q_pregrasp: np.ndarray
    q_grasp: np.ndarray
    q_preassembly: np.ndarray
    q_assembly: np.ndarray
    parts: tuple[str | None, str | None]
    T_tcp_part: np.ndarray
    q_lift: np.ndarray | None = None
    gripper_open: np.ndarray = field(default_factory=lambda: np.array([0.085, 0.085]))
    gripper_closed: np.ndarray = field(default_factory=lambda: np.array([0.02, 0.02]))


@dataclass
class MotionSegment:
    """One segment of the assembly motion.

    ``kind``: ``"plan"`` (12-D plan), ``"line"`` (straight TCP lines) or ``"gripper"`` (jaws
    move, arms at rest). ``path`` (N, 12) rad waypoints; ``trajectory`` its timing;
    ``gripper`` (2,) jaw widths (m) during the segment (at its end for ``"gripper"``);
    ``held`` = (right, left) part names held. Lengths in rad, times in s.
    """

    name: SegmentName
    kind: str
    status: Status
    message: str
    path: np.ndarray
    trajectory: Trajectory | None
    gripper: np.ndarray
    held: tuple[str | None, str | None]
    raw_length: float = 0.0
    length: float = 0.0
    planning_time: float = 0.0
    colliding_pairs: list = field(default_factory=list)


@dataclass
class MotionPlan:
    """The whole assembly motion: segments in order and the concatenated trajectory.

    ``status`` is success when every segment is, else that of the first failed segment
    (``failed_segment`` names it). ``trajectory`` (t, q, qd, qdd) and ``gripper`` (M, 2) jaw
    widths (m) per sample cover the solved segments. ``planning_time`` (s) is the total
    computation, ``duration`` (s) the trajectory's length.
    """

    status: Status
    segments: list[MotionSegment]
    trajectory: Trajectory | None
    gripper: np.ndarray
    planning_time: float
    failed_segment: str | None = None

    @property
    def solved(self) -> bool:
        return self.status == Status.success

    @property
    def duration(self) -> float:
        return 0.0 if self.trajectory is None else self.trajectory.duration

    def to_dict(self) -> dict:
        """JSON-able summary and trajectory (lists of floats)."""
        return {
            "status": str(self.status),
            "failed_segment": self.failed_segment,
            "planning_time_s": self.planning_time,
            "duration_s": self.duration,
            "segments": [
                {
                    "name": s.name,
                    "kind": s.kind,
                    "status": str(s.status),
                    "message": s.message,
                    "waypoints": s.path.tolist(),
                    "gripper_m": s.gripper.tolist(),
                    "held": list(s.held),
                    "raw_length_rad": s.raw_length,
                    "length_rad": s.length,
                    "planning_time_s": s.planning_time,
                    "duration_s": 0.0 if s.trajectory is None else s.trajectory.duration,
                }
                for s in self.segments
            ],
            "trajectory": None
            if self.trajectory is None
            else {
                "t": self.trajectory.t.tolist(),
                "q": self.trajectory.q.tolist(),
                "gripper": self.gripper.tolist(),
            },
        }


def _held_spec(solution: AssemblyKeyframes, width) -> dict:
    return {
        "parts": tuple(solution.parts),
        "T_tcp_part": np.asarray(solution.T_tcp_part, dtype=float),
        "jaw_width": np.asarray(width, dtype=float),
    }


def plan_assembly_motion(
    task: AssemblyMotionTask,
    solution: AssemblyKeyframes,
    *,
    termination: Termination | None = None,
    seed: int | None = None,
) -> MotionPlan:
    """The whole motion for a search solution, segment by segment.

    home → pre-grasp (12-D plan, grippers open) → grasp (straight lines along the approach
    axes) → close both grippers (parts attached) → lift (straight lines) → pre-assembly (12-D
    plan with both parts held) → assembly (straight lines along the assembly direction) →
    optionally release and retreat. Stops at the first failed segment. ``termination`` bounds
    the whole motion (None: no budget; each 12-D segment also has the task's
    ``segment_time_budget``); ``seed`` overrides the task's.
    """
    t_start = time.perf_counter()
    robot = task.robot
    termination = _termination(termination)
    if termination is None:
        termination = Termination()
    seed = task.seed if seed is None else int(seed)
    q_home = robot.initial_pose if task.q_home is None else robot._q12(task.q_home, "q_home")
    sol = {
        k: robot._q12(getattr(solution, k), f"solution.{k}")
        for k in ("q_pregrasp", "q_grasp", "q_preassembly", "q_assembly")
    }
    g_open = np.broadcast_to(np.asarray(solution.gripper_open, dtype=float), (2,)).copy()
    g_closed = np.broadcast_to(np.asarray(solution.gripper_closed, dtype=float), (2,)).copy()
    T_tcp_part = np.asarray(solution.T_tcp_part, dtype=float)
    if T_tcp_part.shape != (2, 4, 4):
        raise _core.InputError(
            f"solution.T_tcp_part has shape {T_tcp_part.shape}, expected (2, 4, 4) (right, left)"
        )
    held_closed = _held_spec(solution, g_closed)
    nothing = (None, None)

    from .scene import Scene

    parts = tuple(solution.parts)
    # Contacts intended during a motion: the held parts leave the table at the lift, the two
    # parts mate during the insertion (allowed for that motion only).
    intended = {
        SegmentName.LIFT: [(p, "table") for p in parts if p is not None],
        SegmentName.INSERT: [parts] if None not in parts else [],
    }

    def validator(stage: str, held):
        if stage in task.validators:
            return as_validator(task.validators[stage])
        if not isinstance(task.scene, Scene):
            return as_validator(task.scene)  # a validity callable knows nothing of held parts
        if held is None:
            return as_validator(task.scene, {}, jaw_width=tuple(g_open))
        held_dict = {
            arm: (name, held["T_tcp_part"][k])
            for k, (arm, name) in enumerate(zip(("right", "left"), held["parts"]))
            if name is not None
        }
        return as_validator(
            task.scene,
            held_dict,
            jaw_width=tuple(held["jaw_width"]),
            allowed=intended.get(stage, ()),
        )

    segments: list[MotionSegment] = []
    trajs: list[Trajectory] = []
    widths: list[np.ndarray] = []

    def timing(path, v):
        return time_parameterize(
            robot,
            path,
            acceleration_limit=task.acceleration_limit,
            velocity_scale=task.velocity_scale,
            dt=task.dt,
            validator=v,
            resolution=task.resolution,
        )

    def add(seg: MotionSegment) -> bool:
        segments.append(seg)
        if seg.status != Status.success:
            return False
        if seg.trajectory is not None:
            trajs.append(seg.trajectory)
            widths.append(np.tile(seg.gripper, (len(seg.trajectory.t), 1)))
        return True

    def plan12(name, q_a, q_b, held, width, held_names, k) -> bool:
        v = validator(name, held)
        r = _core.MotionPlanner(robot.model, v).plan(
            q_a,
            q_b,
            planner=task.planner,
            termination=termination.within(task.segment_time_budget),
            seed=seed + k,
            resolution=task.resolution,
        )
        traj = timing(r.path, v) if r.solved else None
        return add(
            MotionSegment(
                name,
                "plan",
                r.status,
                r.message,
                r.path,
                traj,
                width,
                held_names,
                r.raw_length,
                r.length,
                r.total_time,
                r.colliding_pairs,
            )
        )

    def line(name, q_a, T_goal, held, width, held_names) -> MotionSegment:
        v = validator(name, held)
        r = _line_planner(robot).plan(
            v, q_a, T_goal, step=task.line_step, resolution=task.resolution, termination=termination
        )
        traj = timing(r.path, v) if r.solved else None
        length = float(_core.path_length(r.path)) if len(r.path) > 1 else 0.0
        seg = MotionSegment(
            name,
            "line",
            r.status,
            r.message,
            r.path,
            traj,
            width,
            held_names,
            length,
            length,
            r.time,
            r.colliding_pairs,
        )
        add(seg)
        return seg

    def gripper(name, q, w_from, w_to, held_names):
        n = max(2, int(np.ceil(task.gripper_time / task.dt)) + 1)
        t = np.linspace(0.0, task.gripper_time, n)
        z = np.zeros((n, 12))
        traj = Trajectory(t, np.tile(q, (n, 1)), z, z.copy())
        segments.append(
            MotionSegment(
                name, "gripper", Status.success, "", q[None].copy(), traj, w_to, held_names
            )
        )
        trajs.append(traj)
        widths.append(w_from + (w_to - w_from) * (t / task.gripper_time)[:, None])

    def end() -> MotionPlan:
        failed = next((s for s in segments if s.status != Status.success), None)
        return MotionPlan(
            status=Status.success if failed is None else failed.status,
            segments=segments,
            trajectory=_concat(trajs) if trajs else None,
            gripper=np.concatenate([w if k == 0 else w[1:] for k, w in enumerate(widths)])
            if widths
            else np.zeros((0, 2)),
            planning_time=time.perf_counter() - t_start,
            failed_segment=None if failed is None else failed.name,
        )

    if not plan12(SegmentName.TO_PREGRASP, q_home, sol["q_pregrasp"], None, g_open, nothing, 0):
        return end()
    s = line(
        SegmentName.APPROACH,
        sol["q_pregrasp"],
        tcp_poses(robot, sol["q_grasp"]),
        None,
        g_open,
        nothing,
    )
    if s.status != Status.success:
        return end()
    q = s.path[-1]
    held_names = tuple(solution.parts)
    gripper(SegmentName.CLOSE, q, g_open, g_closed, held_names)
    if solution.q_lift is None:
        T_lift = tcp_poses(robot, q)
        T_lift[:, 2, 3] += task.lift_height
    else:
        T_lift = tcp_poses(robot, robot._q12(solution.q_lift, "solution.q_lift"))
    s = line(SegmentName.LIFT, q, T_lift, held_closed, g_closed, held_names)
    if s.status != Status.success:
        return end()
    if not plan12(
        SegmentName.TRANSFER, s.path[-1], sol["q_preassembly"], held_closed, g_closed, held_names, 1
    ):
        return end()
    s = line(
        SegmentName.INSERT,
        sol["q_preassembly"],
        tcp_poses(robot, sol["q_assembly"]),
        held_closed,
        g_closed,
        held_names,
    )
    if s.status != Status.success or not task.release:
        return end()
    q = s.path[-1]
    gripper(SegmentName.RELEASE, q, g_closed, g_open, nothing)
    T = tcp_poses(robot, q)
    T[:, :3, 3] -= task.retreat_distance * T[:, :3, 2]
    line(SegmentName.RETREAT, q, T, None, g_open, nothing)
    return end()
