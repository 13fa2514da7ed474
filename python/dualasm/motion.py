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
import weakref
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from . import _core
from .plan import Segment, SegmentName, Trajectory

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
def _limits12(robot, value, what: str, unit: str) -> np.ndarray:
    v = np.broadcast_to(np.asarray(value, dtype=float), (12,)).copy()
    if not np.all(np.isfinite(v)) or np.any(v <= 0):
        raise _core.InputError(f"{what} must be > 0 {unit} (a number or (12,)), got {value!r}")
    return v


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
    s) never exceed a limit. Returns a :class:`dualasm.plan.Trajectory` with ``qd``, ``qdd``.
    (C++: ``time_parameterize`` in planning/time_parameterization.h.)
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
    r = _core.time_parameterize(
        path,
        vmax,
        amax,
        dt=dt,
        validator=None if validator is None else as_validator(validator),
        resolution=resolution,
        max_deviation=np.inf if max_deviation is None else float(max_deviation),
    )
    if r.exact:
        _log.info("time_parameterize: %s", r.message)
    return Trajectory(r.t, r.q, qd=r.qd, qdd=r.qdd)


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
    move, arms at rest). ``path`` (N, 12) rad waypoints; ``trajectory`` its timing (a
    :class:`dualasm.plan.Trajectory` from t = 0 with the jaw widths, None unless solved);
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
    (``failed_segment`` names it). ``trajectory`` (a :class:`dualasm.plan.Trajectory`: times,
    q, qd, qdd, gripper_widths, segments, attached) and ``gripper`` (M, 2) jaw widths (m) per
    sample cover the solved segments. ``planning_time`` (s) is the total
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
                "t": self.trajectory.times.tolist(),
                "q": self.trajectory.q.tolist(),
                "gripper": self.gripper.tolist(),
            },
        }


#: The segments that move the arms, each checked by its own validator.
_MOVING = (
    SegmentName.TO_PREGRASP,
    SegmentName.APPROACH,
    SegmentName.LIFT,
    SegmentName.TRANSFER,
    SegmentName.INSERT,
    SegmentName.RETREAT,
)
#: Those that move with the parts held (and the hands closed).
_HOLDING = (SegmentName.LIFT, SegmentName.TRANSFER, SegmentName.INSERT)


def plan_assembly_motion(
    task: AssemblyMotionTask,
    solution: AssemblyKeyframes,
    *,
    termination: Termination | None = None,
    seed: int | None = None,
) -> MotionPlan:
    """The whole motion for a search solution, segment by segment (C++:
    ``plan_assembly_motion`` in planning/assembly_motion.h).

    home → pre-grasp (12-D plan, grippers open) → grasp (straight lines along the approach
    axes) → close both grippers (parts attached) → lift (straight lines) → pre-assembly (12-D
    plan with both parts held) → assembly (straight lines along the assembly direction) →
    optionally release and retreat. Stops at the first failed segment. ``termination`` bounds
    the whole motion (None: no budget; each 12-D segment also has the task's
    ``segment_time_budget``); ``seed`` overrides the task's.
    """
    robot = task.robot
    seed = task.seed if seed is None else int(seed)
    q_home = robot.initial_pose if task.q_home is None else robot._q12(task.q_home, "q_home")
    sol = {
        k: robot._q12(getattr(solution, k), f"solution.{k}")
        for k in ("q_pregrasp", "q_grasp", "q_preassembly", "q_assembly")
    }
    q_lift = None if solution.q_lift is None else robot._q12(solution.q_lift, "solution.q_lift")
    g_open = np.broadcast_to(np.asarray(solution.gripper_open, dtype=float), (2,)).copy()
    g_closed = np.broadcast_to(np.asarray(solution.gripper_closed, dtype=float), (2,)).copy()
    T_tcp_part = np.asarray(solution.T_tcp_part, dtype=float)
    if T_tcp_part.shape != (2, 4, 4):
        raise _core.InputError(
            f"solution.T_tcp_part has shape {T_tcp_part.shape}, expected (2, 4, 4) (right, left)"
        )
    parts = tuple(solution.parts)
    validators = {
        str(stage): _stage_validator(task, stage, parts, T_tcp_part, g_open, g_closed)
        for stage in _MOVING
        if stage != SegmentName.RETREAT or task.release
    }
    r = _core.plan_assembly_motion(
        robot.model,
        robot.ik_solver("right"),
        robot.ik_solver("left"),
        validators,
        q_home=q_home,
        q_pregrasp=sol["q_pregrasp"],
        q_grasp=sol["q_grasp"],
        q_preassembly=sol["q_preassembly"],
        q_assembly=sol["q_assembly"],
        parts=parts,
        gripper_open=g_open,
        gripper_closed=g_closed,
        q_lift=q_lift,
        termination=_termination(termination),
        planner=task.planner,
        seed=seed,
        segment_time_budget=float(task.segment_time_budget),
        resolution=float(task.resolution),
        velocity_scale=float(task.velocity_scale),
        acceleration_limits=_limits12(
            robot, task.acceleration_limit, "acceleration_limit", "rad/s²"
        ),
        dt=float(task.dt),
        gripper_time=float(task.gripper_time),
        line_step=float(task.line_step),
        lift_height=float(task.lift_height),
        release=bool(task.release),
        retreat_distance=float(task.retreat_distance),
    )
    return MotionPlan(
        status=r.status,
        segments=[_segment(s) for s in r.segments],
        trajectory=None
        if len(r.t) == 0
        else Trajectory(
            r.t,
            r.q,
            r.gripper,
            segments=[Segment(name, first, last) for name, first, last in r.spans],
            attached=r.attached,
            qd=r.qd,
            qdd=r.qdd,
        ),
        gripper=r.gripper,
        planning_time=r.planning_time,
        failed_segment=None if r.failed_segment is None else SegmentName(r.failed_segment),
    )


def _stage_validator(task, stage, parts, T_tcp_part, g_open, g_closed) -> StateValidator:
    """The validator of one moving segment: the task's override, or the scene with the parts
    held from the lift on (hands closed) and the contacts intended there allowed (the parts
    leave the table at the lift and mate during the insertion)."""
    from .scene import Scene

    if str(stage) in task.validators:
        return as_validator(task.validators[str(stage)])
    if not isinstance(task.scene, Scene):
        return as_validator(task.scene)  # a validity callable knows nothing of held parts
    if stage not in _HOLDING:
        return as_validator(task.scene, {}, jaw_width=tuple(g_open))
    held = {
        arm: (name, T_tcp_part[k])
        for k, (arm, name) in enumerate(zip(("right", "left"), parts))
        if name is not None
    }
    intended = {
        SegmentName.LIFT: [(p, "table") for p in parts if p is not None],
        SegmentName.INSERT: [parts] if None not in parts else [],
    }
    return as_validator(
        task.scene, held, jaw_width=tuple(g_closed), allowed=intended.get(stage, ())
    )


def _segment(s) -> MotionSegment:
    return MotionSegment(
        SegmentName(s.name),
        s.kind,
        s.status,
        s.message,
        s.path,
        None if len(s.t) == 0 else Trajectory(s.t, s.q, s.gripper, qd=s.qd, qdd=s.qdd),
        s.width,
        s.held,
        s.raw_length,
        s.length,
        s.planning_time,
        s.colliding_pairs,
    )
