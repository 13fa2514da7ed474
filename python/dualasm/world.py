"""The world a plan happens in, loaded once: robot, hand, part meshes, table.

``World.from_task(task)`` reads every file the task names exactly once; the stages (grasps,
search, motion, verify, pictures) then take the objects, never file paths. The collision
scene of a world is built from its meshes in memory (:meth:`World.scene`).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from . import _core

if TYPE_CHECKING:
    from .grasps.part import Part
    from .hand import Hand
    from .robot import Robot
    from .scene import Scene
    from .task import Task


@dataclass(frozen=True)
class Table:
    """A box table: its top face at z = ``height`` (m, world), ``size`` (x, y) m centred at
    ``center`` (x, y) m, ``thickness`` m deep below the top. The one table type of every
    stage, from the task file to plan.json."""

    height: float = -0.19
    size: tuple[float, float] = (0.8, 1.4)
    center: tuple[float, float] = (0.55, 0.0)
    thickness: float = 0.05

    def __post_init__(self):
        set_ = object.__setattr__  # frozen: normalise once, here
        set_(self, "height", _finite(self.height, "table height"))
        set_(self, "size", _vec2(self.size, "table size"))
        set_(self, "center", _vec2(self.center, "table center"))
        set_(self, "thickness", _finite(self.thickness, "table thickness"))
        if min(self.size) <= 0 or self.thickness <= 0:
            raise _core.InputError(
                f"table size and thickness must be > 0 m, got size {list(self.size)}, "
                f"thickness {self.thickness}"
            )

    def box(self) -> tuple[np.ndarray, np.ndarray]:
        """(T_world_box (4, 4) at the slab's centre, extents (3,) m) of the table-top slab."""
        T = np.eye(4)
        T[:3, 3] = [self.center[0], self.center[1], self.height - self.thickness / 2]
        return T, np.array([self.size[0], self.size[1], self.thickness])

    def add_to(self, scene: Scene) -> None:
        """Set this table as ``scene``'s ``"table"`` body."""
        scene.set_table(self.height, self.size, self.center, thickness=self.thickness)


@dataclass(frozen=True)
class World:
    """Robot, hand, the task's parts (meshes in metres in their own frames, and their table
    poses) and the table; immutable, shared by every stage of one plan.

    ``parts`` are the grasp planner's :class:`dualasm.grasps.Part` objects (vertices in m,
    the mesh hash the grasp DB is keyed by), built from the same arrays as ``meshes``.
    """

    robot: Robot
    hand: Hand
    meshes: dict[str, _core.TriangleMesh]
    parts: dict[str, Part]
    T_world_part: dict[str, np.ndarray]
    table: Table

    @classmethod
    def from_task(cls, task: Task, *, robot: Robot | None = None, hand: Hand | None = None):
        """Load the task's robot (unless given), hand (unless given) and part meshes, once."""
        from .pipeline import make_robot

        robot = make_robot(task) if robot is None else robot
        hand = task.make_hand() if hand is None else hand
        meshes, parts = {}, {}
        for name, spec in task.parts.items():
            meshes[name], parts[name] = load_part_mesh(spec.mesh, spec.unit, name)
        poses = {n: np.array(p.T_world_part, dtype=float) for n, p in task.parts.items()}
        return cls(robot, hand, meshes, parts, poses, task.table)

    def scene(self) -> Scene:
        """A new collision scene: the robot with this world's hand on both wrists, the table,
        and every part at its table pose (BVHs built from the meshes in memory)."""
        from .scene import Scene

        scene = Scene(self.robot, self.hand)
        self.table.add_to(scene)
        for name, mesh in self.meshes.items():
            scene.core.add_object(name, mesh, self.T_world_part[name])  # warned on load
        return scene

    def mesh_arrays(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """(vertices (V, 3) m, faces (F, 3)) of part ``name``."""
        m = self.meshes[name]
        return np.asarray(m.vertices), np.asarray(m.faces)


def load_part_mesh(path, unit: float, name: str) -> tuple[_core.TriangleMesh, Part]:
    """Read a part's mesh file once: the :class:`TriangleMesh` in metres (warning on open or
    degenerate meshes) and the grasp planner's :class:`Part` made from the same arrays."""
    from .grasps.part import load_part
    from .mesh import load_mesh

    raw = load_mesh(path, 1.0)  # the file's own coordinates: the grasp DB hashes these × unit
    part = load_part((np.asarray(raw.vertices), np.asarray(raw.faces)), unit=unit, name=name)
    part = dataclasses.replace(part, source_path=str(_resolved(path)))
    mesh = raw if unit == 1.0 else _core.TriangleMesh(part.vertices, part.faces)
    return mesh, part


def _resolved(path):
    from pathlib import Path

    return Path(path).resolve()


def _finite(v, what: str) -> float:
    try:
        x = float(v)
    except (TypeError, ValueError):
        raise _core.InputError(f"{what}: expected a number (m), got {v!r}") from None
    if not math.isfinite(x):
        raise _core.InputError(f"{what}: expected a finite number (m), got {x}")
    return x


def _vec2(v, what: str) -> tuple[float, float]:
    try:
        a, b = v
    except (TypeError, ValueError):
        raise _core.InputError(f"{what}: expected two numbers (x, y) m, got {v!r}") from None
    return _finite(a, what), _finite(b, what)


__all__ = ["Table", "World", "load_part_mesh"]
