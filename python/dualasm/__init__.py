"""dualasm: a dual-arm assembly planner (grasps, assembly-pose search, IK, 12-D motion).

Units are SI (m, rad, s); poses are (4, 4) float64 homogeneous transforms named
``T_<to>_<from>``; the 12-D joint vector is ``[RARM_JOINT0..5, LARM_JOINT0..5]``.
"""

from ._core import (
    HandError,
    InputError,
    MeshError,
    SrdfError,
    Status,
    Termination,
    UrdfError,
    __version__,
)
from .mesh import MeshWarning, TriangleMesh, load_mesh
from .plan import Plan
from .robot import Robot, VisualGeometry, VisualMeshWarning
from .scene import Hand, Scene
from .task import Task, TaskError, load_task


def plan(task, **kwargs) -> Plan:
    """Plan a task (a :class:`Task` or a task-file path) end to end; see
    :func:`dualasm.pipeline.plan` for the keyword arguments. Returns a :class:`Plan`."""
    from .pipeline import plan as _plan

    return _plan(task, **kwargs)


# Imported on first use (PEP 562) so that `import dualasm` stays fast: name -> (module, attr).
_LAZY = {
    **{
        n: ("grasps", n)
        for n in (
            "plan_grasps",
            "GraspSet",
            "GraspDB",
            "GraspDBError",
            "GraspPlannerSettings",
            "GraspStatus",
        )
    },
    **{
        n: ("motion", n)
        for n in (
            "AssemblyCycle",
            "AssemblyKeyframes",
            "AssemblyMotionTask",
            "CallbackValidator",
            "MotionPlan",
            "MotionPlanResult",
            "MotionSegment",
            "StateValidator",
            "StraightLineResult",
            "Trajectory",
            "plan_assembly_motion",
            "plan_motion",
            "plan_straight_line",
            "time_parameterize",
        )
    },
    **{
        n: ("assembly", n)
        for n in (
            "AssemblyTask",
            "CandidateSettings",
            "SearchResult",
            "search_assembly",
        )
    },
    **{n: ("handover", n) for n in ("HandoverResult", "HandoverSearch", "search_handover")},
    "SegmentName": ("plan", "SegmentName"),
    "Table": ("world", "Table"),
    "World": ("world", "World"),
    # The old name of a motion query's status: the one Status now.
    "MotionStatus": ("motion", "Status"),
}

__all__ = [
    "Hand",
    "HandError",
    "InputError",
    "MeshError",
    "MeshWarning",
    "Plan",
    "Status",
    "Termination",
    "Robot",
    "Scene",
    "SrdfError",
    "Task",
    "TaskError",
    "TriangleMesh",
    "UrdfError",
    "VisualGeometry",
    "VisualMeshWarning",
    "__version__",
    "load_mesh",
    "load_task",
    "plan",
    *_LAZY,
]


def __getattr__(name: str):
    if name in _LAZY:
        import importlib

        module, attr = _LAZY[name]
        value = getattr(importlib.import_module(f".{module}", __name__), attr)
        globals()[name] = value
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(_LAZY))
