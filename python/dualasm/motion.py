"""12-D dual-arm motion: validators, planning, straight TCP lines (timing: :mod:`.timing`; the
assembly motion: :mod:`.assembly_motion`, both also importable from here).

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

import weakref
from typing import Any

import numpy as np

from . import _checks, _core
from .plan import Trajectory  # the one trajectory type, re-exported (dualasm.Trajectory)

Status = _core.Status
Termination = _core.Termination
StateValidator = _core.StateValidator
CallbackValidator = _core.CallbackValidator
MotionPlanResult = _core.MotionPlanResult
StraightLineResult = _core.StraightLineResult

PLANNERS = ("rrt", "rrtconnect", "bitrrt", "rrtstar", "prm")

#: Names that moved to their own modules, still importable from here (PEP 562, so that these
#: modules may import this one).
_MOVED = {
    "time_parameterize": "timing",
    "AssemblyMotionTask": "assembly_motion",
    "AssemblyCycle": "assembly_motion",
    "AssemblyKeyframes": "assembly_motion",
    "MotionSegment": "assembly_motion",
    "MotionPlan": "assembly_motion",
    "plan_assembly_motion": "assembly_motion",
}

__all__ = [
    "PLANNERS",
    "CallbackValidator",
    "MotionPlanResult",
    "StateValidator",
    "Status",
    "StraightLineResult",
    "Termination",
    "Trajectory",
    "as_validator",
    "plan_motion",
    "plan_straight_line",
    "tcp_poses",
    *_MOVED,
]


def __getattr__(name: str):
    if name in _MOVED:
        import importlib

        value = getattr(importlib.import_module(f".{_MOVED[name]}", __package__), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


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
        seed=_checks.seed(seed),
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
