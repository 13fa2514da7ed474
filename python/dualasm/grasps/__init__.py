"""Grasp planning for a parallel-jaw hand and the persistent grasp database.

:func:`plan_grasps` plans the antipodal grasps of one part (poses ``T_part_tcp`` (N, 4, 4)
in the part frame, m) into a :class:`GraspSet`; :class:`GraspDB` keeps them in an SQLite
file keyed by (mesh sha256, hand, settings sha256). ``Hand`` here is
:class:`dualasm.Hand`, the one hand class every stage takes.
"""

from ..hand import Hand, HandPiece
from .db import GraspDB, GraspDBError, GraspSetInfo, default_path
from .part import Part, load_part
from .planner import GraspPlannerSettings, GraspSet, GraspStatus, plan_grasps

__all__ = [
    "GraspDB",
    "GraspDBError",
    "GraspPlannerSettings",
    "GraspSet",
    "GraspSetInfo",
    "GraspStatus",
    "Hand",
    "HandPiece",
    "Part",
    "default_path",
    "load_part",
    "plan_grasps",
]
