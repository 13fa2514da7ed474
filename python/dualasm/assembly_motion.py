"""The assembly motion of a search solution (C++: ``plan_assembly_motion`` in
planning/assembly_motion.h): home → pre-grasp (12-D plan) → grasp (straight lines) → close →
lift → pre-assembly (12-D plan, parts held) → assembly (straight lines) → optionally release
and retreat, or the cycle (:class:`AssemblyCycle`: the inserting hand lets go and backs off,
the other hand puts the product down and backs off, both arms go home), every segment timed
from rest to rest and joined into one :class:`dualasm.plan.Trajectory`. This module builds
the validators of the segments and converts to and from the C++ call.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from . import _checks, _core
from .motion import StateValidator, Status, Termination, _termination, as_validator
from .plan import Segment, SegmentName, Trajectory
from .timing import _limits12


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
    range: float = 0.0  # rad, longest tree extension (0: OMPL's choice)
    goal_bias: float = 0.3
    shortcut_attempts: int = 500
    segment_time_budget: float = 5.0  # s, per 12-D segment (a child of the call's termination)
    resolution: float = 0.02  # rad
    #: m, the 12-D segments keep the hands and held parts this far off the parts they do not
    #: hold where start and goal allow (0: none): a collision thinner than the checks' spacing
    #: then cannot hide between checked states.
    clearance: float = 0.0
    #: threads planning 12-D segments at once; the motion is the same for any number
    workers: int = 1
    acceleration_limit: float = 2.0  # rad/s²
    velocity_scale: float = 1.0
    dt: float = 0.01  # s, trajectory sampling
    gripper_time: float = 0.5  # s, to close or open the grippers
    line_step: float = 0.005  # m
    lift_height: float = 0.05  # m, straight up from the grasp when the keyframes have no q_lift
    release: bool = False  # open both grippers and retreat at the end (not with the cycle)
    retreat_distance: float = 0.05  # m, back along each TCP's -z after release
    cycle: AssemblyCycle | None = None  # what follows the insertion (None: nothing)


#: The scene object standing for the assembled product in the cycle's scenes.
PRODUCT = "product"


@dataclass
class AssemblyCycle:
    """What follows the insertion (C++: ``AssemblyCycle`` in planning/assembly_motion.h).

    ``release``: the ``insert_arm`` hand (the one holding the part that moved along the
    assembly direction) opens to its pre-grasp width and backs off along its TCP -z
    (segments release_insert, retreat_insert); the other hand then holds the product.
    ``place``: that hand puts it down at the first of ``place_candidates`` (T_world_product
    (4, 4) each, the product = the placing hand's part frame, resting on the table) whose
    motion plans: to_preplace (12-D plan, ``preplace_height`` m above; the inserting arm goes
    home), place_down (line), place_release, place_retreat (line back along its TCP -z).
    ``home``: to_home (12-D plan, both arms). ``T_tcp_product`` (4, 4): the product in the
    placing TCP's frame. ``carry_scene``: a :class:`dualasm.Scene` with the table and the
    product as the object :data:`PRODUCT` (held by the placing hand from the release on);
    ``placed_scene(T_world_product)`` returns the Scene with the product resting there.
    """

    insert_arm: str
    T_tcp_product: np.ndarray
    carry_scene: Any
    placed_scene: Any = None
    place_candidates: list = field(default_factory=list)
    release: bool = True
    place: bool = True
    home: bool = True
    preplace_height: float = 0.05  # m
    #: m, how far the inserting hand opens at release_insert; None: its pre-grasp (open)
    #: width, or, when the open fingers would hit the other hand at the assembly pose, the
    #: widest of 8 steps down to the closed width + 2 mm that does not (fully open later, at
    #: place_release, with the arm home).
    release_width: float | None = None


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
    #: With the cycle's place: {"index": candidate used, "T_world_product": its planned pose,
    #: "T_world_product_reached": where place_down ended (FK)}; None otherwise.
    placed: dict | None = None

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
    seed = _checks.seed(task.seed if seed is None else seed)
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
    cycle = task.cycle if task.cycle is not None and task.cycle.release else None
    cycle_args = (
        {} if cycle is None else _cycle_args(cycle, validators, g_open, g_closed, sol["q_assembly"])
    )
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
        range=float(task.range),
        goal_bias=float(task.goal_bias),
        shortcut_attempts=int(task.shortcut_attempts),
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
        clearance=float(task.clearance),
        workers=int(task.workers),
        **cycle_args,
    )
    placed = None
    if r.place_index is not None:
        placed = {
            "index": int(r.place_index),
            "T_world_product": np.asarray(cycle.place_candidates[r.place_index], float),
            "T_world_product_reached": np.asarray(r.T_world_product_placed),
        }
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
        placed=placed,
    )


def _cycle_args(cycle: AssemblyCycle, validators: dict, g_open, g_closed, q_assembly) -> dict:
    """The C++ call's cycle arguments; adds the cycle's validators to ``validators``: the
    product held by the placing hand (touching the table allowed while placing it down), and
    per place candidate the scene with the product resting there, both hands open."""
    arms = ("right", "left")
    if cycle.insert_arm not in arms:
        raise _core.InputError(
            f"cycle.insert_arm must be 'right' or 'left', got {cycle.insert_arm!r}"
        )
    ia = arms.index(cycle.insert_arm)
    place_arm = arms[1 - ia]
    T_tcp_product = np.asarray(cycle.T_tcp_product, float)
    held = {place_arm: (PRODUCT, T_tcp_product)}
    width = _release_width(cycle, held, ia, g_open, g_closed, q_assembly)
    widths = np.array(g_closed, float)
    widths[ia] = width
    carry = as_validator(cycle.carry_scene, held, jaw_width=tuple(widths))
    validators[str(SegmentName.RETREAT_INSERT)] = carry
    if cycle.place:
        validators[str(SegmentName.TO_PREPLACE)] = carry
        validators[str(SegmentName.PLACE_DOWN)] = as_validator(
            cycle.carry_scene, held, jaw_width=tuple(widths), allowed=[(PRODUCT, "table")]
        )
    elif cycle.home:
        validators[str(SegmentName.TO_HOME)] = carry
    candidates = []
    if cycle.place:
        for T in cycle.place_candidates:
            scene = cycle.placed_scene(np.asarray(T, float))
            v = as_validator(scene, {}, jaw_width=tuple(g_open), allowed=[(PRODUCT, "table")])
            candidates.append((np.asarray(T, float), v))
    return {
        "cycle_release": True,
        "cycle_place": bool(cycle.place),
        "cycle_home": bool(cycle.home),
        "insert_arm": cycle.insert_arm,
        "T_tcp_product": T_tcp_product,
        "place_candidates": candidates,
        "preplace_height": float(cycle.preplace_height),
        "release_width": float(width),
    }


#: m, the least the inserting hand opens past its grasp width to let go: release_insert tries
#: widths from its pre-grasp width down to this, and the search checks the hands with it.
RELEASE_OPENING = 0.002


def _release_width(cycle, held, ia, g_open, g_closed, q_assembly) -> float:
    """The cycle's release width (see :class:`AssemblyCycle`), checked at ``q_assembly``."""
    if cycle.release_width is not None:
        return float(cycle.release_width)
    lo = min(float(g_closed[ia]) + RELEASE_OPENING, float(g_open[ia]))
    for w in np.linspace(float(g_open[ia]), lo, 8):
        widths = np.array(g_closed, float)
        widths[ia] = w
        if as_validator(cycle.carry_scene, held, jaw_width=tuple(widths)).is_valid(q_assembly):
            return float(w)
    return float(g_open[ia])  # the retreat then reports the collision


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
