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
    from .placement import Placement
    from .robot import Robot
    from .scene import Scene
    from .task import Task


#: How far (m) a part's lowest point may lie from the table top, and two parts overlap, at
#: their table poses (:meth:`World.check_placement`).
REST_TOLERANCE = 0.002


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
    #: name → stable placements (most probable first) of the parts with placement = "auto";
    #: ``T_world_part`` holds the one in use (:meth:`placed`).
    placements: dict[str, list[Placement]] = dataclasses.field(default_factory=dict)
    #: name → (x, y) m on the table top the centre of mass of an automatic placement goes to.
    spots: dict[str, tuple[float, float]] = dataclasses.field(default_factory=dict)
    #: Parts that sit on a fixture (resting = false): not checked against the table top.
    fixtured: frozenset = frozenset()
    #: name → index of the placement in use (parts with placement = "auto").
    placement_index: dict[str, int] = dataclasses.field(default_factory=dict)

    @classmethod
    def from_task(
        cls,
        task: Task,
        *,
        robot: Robot | None = None,
        hand: Hand | None = None,
        check: bool = True,
        tolerance: float = REST_TOLERANCE,
    ):
        """Load the task's robot (unless given), hand (unless given) and part meshes, once.

        ``check``: the task's placement is checked (:meth:`check_placement`, ``tolerance``
        m) and a :class:`dualasm.TaskError` naming the field raised: parts that float above
        the table, sink into it, lie off it or overlap each other, a table the arms cannot
        work on, a home pose that collides (:meth:`check_home`)."""
        from .pipeline import make_robot

        robot = make_robot(task) if robot is None else robot
        hand = task.make_hand() if hand is None else hand
        meshes, parts = {}, {}
        for name, spec in task.parts.items():
            meshes[name], parts[name] = load_part_mesh(spec.mesh, spec.unit, name)
        poses = {n: np.array(p.T_world_part, dtype=float) for n, p in task.parts.items()}
        placements, spots = {}, {}
        for name, spec in task.parts.items():
            if spec.placement == "auto":
                placements[name] = _placements(task, name, meshes[name], parts[name])
                spots[name] = spec.spot
        fixtured = frozenset(n for n, p in task.parts.items() if not p.resting)
        world = cls(robot, hand, meshes, parts, poses, task.table, placements, spots, fixtured)
        if check:
            world.check_home(task.path)
        choices = world.placement_choices()
        first_error = None
        for choice in choices:  # the most probable automatic placement that passes the checks
            placed = world.placed(choice) if choice else world
            if not check:
                return placed
            try:
                placed.check_placement(task.path, tolerance=tolerance)
                return placed
            except _task_error() as e:
                first_error = first_error or e
        raise first_error

    def placed(self, choice: dict[str, int]) -> World:
        """This world with the automatically placed parts in placements ``choice`` (name →
        index into :attr:`placements`); meshes and models are shared, not reloaded."""
        poses = dict(self.T_world_part)
        for name, k in choice.items():
            x, y = self.spots[name]
            poses[name] = self.placements[name][k].at(x, y, self.table.height)
        return dataclasses.replace(self, T_world_part=poses, placement_index=dict(choice))

    def placement_choices(self, limit: int = 8) -> list[dict[str, int]]:
        """The combinations of automatic placements to try, most probable (the product of
        the parts' probabilities) first, at most ``limit``; [{}] without automatic parts."""
        import itertools

        names = sorted(self.placements)
        combos = itertools.product(*(range(len(self.placements[n])) for n in names))
        scored = [
            (-math.prod(self.placements[n][k].probability for n, k in zip(names, c)), c)
            for c in combos
        ]
        return [dict(zip(names, c)) for _, c in sorted(scored)[:limit]]

    def check_placement(self, path=None, *, tolerance: float = REST_TOLERANCE) -> None:
        """Raise a :class:`dualasm.TaskError` (naming the task file ``path`` and the field)
        unless the scene is one the robot can start from:

        - ``table.height``: the table top lies below both arms' shoulders (the first link of
          each arm, at the initial pose) and within each arm's reach below them (the summed
          lengths of its links, a bound on how far it reaches);
        - ``parts.NAME.pose``: each part rests on the table top: its lowest point (mesh
          vertices at its table pose) within ``tolerance`` m of the top (else it "floats" or
          "sinks" so many mm), its footprint (the vertices within ``tolerance`` of the lowest)
          on the table's x-y extent;
        - ``parts.NAME.pose``: the parts do not overlap each other at their table poses
          (touching, or overlapping by less than ``tolerance``, is allowed).
        """
        from .task import TaskError

        where = str(path) if path is not None else "<task>"

        def fail(field: str, message: str):
            raise TaskError(f"{where}: {field}: {message}")

        self._check_table_height(fail)
        t = self.table
        cx, cy = t.center
        hx, hy = t.size[0] / 2, t.size[1] / 2
        fix = (
            ' (or placement = "auto" for its stable placements, resting = false for a part on '
            "a fixture)"
        )
        for name in self.meshes:
            if name in self.fixtured:
                continue
            V = self._world_vertices(name)
            field = f"parts.{name}.pose"
            low = float(V[:, 2].min())
            foot = V[V[:, 2] <= low + tolerance]
            beyond = max(
                float(np.max(np.abs(foot[:, 0] - cx)) - hx),
                float(np.max(np.abs(foot[:, 1] - cy)) - hy),
            )
            if beyond > tolerance:
                fail(
                    field,
                    f"part {name!r} lies off the table: its footprint reaches {beyond * 1e3:.1f} "
                    f"mm beyond the table's edge (the table spans x {cx - hx:.3f}..{cx + hx:.3f} "
                    f"m, y {cy - hy:.3f}..{cy + hy:.3f} m)",
                )
            gap = low - t.height
            if gap > tolerance:
                fail(
                    field,
                    f"part {name!r} floats {gap * 1e3:.1f} mm above the table (its lowest point is "
                    f"at z = {low:.4f} m, the table top at z = {t.height:.4f} m): a part must "
                    "rest on the table" + fix,
                )
            if gap < -tolerance:
                fail(
                    field,
                    f"part {name!r} sinks {-gap * 1e3:.1f} mm into the table (its lowest point is "
                    f"at z = {low:.4f} m, the table top at z = {t.height:.4f} m): a part must "
                    "rest on the table" + fix,
                )
            outside = _outside_support(self._world_com(name)[:2], foot[:, :2], tolerance)
            if outside > tolerance:
                fail(
                    field,
                    f"part {name!r} would tip over: its centre of mass lies {outside * 1e3:.1f} "
                    "mm outside the footprint it stands on" + fix,
                )
        names = list(self.meshes)
        for i, a in enumerate(names):
            for b in names[i + 1 :]:
                depth = self._overlap(a, b, tolerance)
                if depth is not None:
                    fail(
                        f"parts.{a}.pose",
                        f"part {a!r} overlaps part {b} at their table poses (by about "
                        f"{depth * 1e3:.1f} mm: the shortest shift along x, y or z that parts "
                        "them)",
                    )

    def check_home(self, path=None) -> None:
        """Raise a :class:`dualasm.TaskError` naming ``robot.home`` and the colliding bodies
        (link names, ``right_hand`` / ``left_hand``, ``table``, part names) unless the robot's
        home pose (``robot.initial_pose``, where every plan starts) is free of collision: the
        robot with this world's hands open, against itself (but the SRDF's disabled pairs),
        the table and the parts whose table pose is given (automatic placements vary, and are
        checked by the motion)."""
        from .scene import Scene
        from .task import TaskError

        if self.robot is None:
            return
        scene = Scene(self.robot, self.hand)
        self.table.add_to(scene)
        for name, mesh in self.meshes.items():
            if name not in self.placements:
                scene.core.add_object(name, mesh, self.T_world_part[name])
        q = self.robot.initial_pose
        pairs = scene.colliding_pairs(q, {})
        if not pairs:
            return
        shown = ", ".join(f"{a} with {b}" for a, b in pairs[:8])
        more = f" and {len(pairs) - 8} more pairs" if len(pairs) > 8 else ""
        angles = ", ".join(f"{x:.4g}" for x in q)
        raise TaskError(
            f"{path if path is not None else '<task>'}: robot.home: the home pose [{angles}] "
            f"(rad) collides: {shown}{more}. Give robot.home = [12 angles] or the name of a "
            "group state that is free of collision, or disable pairs that overlap by design in "
            "robot.srdf"
        )

    def _world_com(self, name: str) -> np.ndarray:
        T = self.T_world_part[name]
        return T[:3, :3] @ _centroid(self.meshes[name]) + T[:3, 3]

    def _world_vertices(self, name: str) -> np.ndarray:
        T = self.T_world_part[name]
        return np.asarray(self.meshes[name].vertices) @ T[:3, :3].T + T[:3, 3]

    def _check_table_height(self, fail) -> None:
        """The table top below both shoulders and within both arms' reach below them."""
        model, q0 = self.robot.model, self.robot.initial_pose
        h = self.table.height
        for arm in ("right", "left"):
            try:
                chain = [self.robot.tcp_link(arm)]
                while True:
                    parent = model.link_parent(chain[-1])
                    if parent is None or model.link_arm(parent) != arm:
                        break
                    chain.append(parent)
                P = np.array([self.robot.link_pose(link, q0)[:3, 3] for link in chain])
            except (_core.InputError, RuntimeError):  # a model without a plain arm chain
                continue
            shoulder, z = chain[-1], float(P[-1, 2])
            reach = float(np.sum(np.linalg.norm(np.diff(P, axis=0), axis=1)))
            if h >= z:
                fail(
                    "table.height",
                    f"the table top at z = {h:.3f} m is not below the {arm} arm's shoulder "
                    f"({shoulder} at z = {z:.3f} m, world frame {model.base_link}): the arms "
                    "work on a table below them",
                )
            if h < z - reach:
                fail(
                    "table.height",
                    f"the table top at z = {h:.3f} m is out of the {arm} arm's reach: it reaches "
                    f"at most {reach:.3f} m below its shoulder ({shoulder} at z = {z:.3f} m), to "
                    f"z = {z - reach:.3f} m",
                )

    def _overlap(self, a: str, b: str, tolerance: float) -> float | None:
        """None if parts ``a`` and ``b`` at their table poses are apart, touch or overlap by
        less than ``tolerance`` m (an axis shift of ``tolerance`` parts them); else about
        how deep they overlap (m): the shortest shift along ±x, ±y, ±z that parts them."""
        from .scene import Scene

        scene = Scene(None, self.hand)
        for name in (a, b):
            scene.core.add_object(name, self.meshes[name], self.T_world_part[name])
        # The scene checks free parts only against moving bodies: hold ``a`` in a hand far
        # away, so the only body that can meet ``b`` is ``a`` itself.
        far = np.eye(4)
        far[:3, 3] = 1e3
        T_a = self.T_world_part[a]

        def collides(shift) -> bool:
            T = T_a.copy()
            T[:3, 3] += shift
            held = (a, np.linalg.inv(far) @ T)
            return bool(scene.check_hand(self.hand.max_width, far[None], [b], held=held)[0])

        if not collides(np.zeros(3)):
            return None
        Va, Vb = self._world_vertices(a), self._world_vertices(b)
        span = float(np.max(np.maximum(Va.max(0), Vb.max(0)) - np.minimum(Va.min(0), Vb.min(0))))
        best = None
        for axis in range(3):
            for sign in (1.0, -1.0):
                step = np.zeros(3)
                step[axis] = sign
                if not collides(step * tolerance):
                    return None  # only touching: a shift of ``tolerance`` parts them
                lo, hi = tolerance, span + tolerance  # colliding at lo; apart at hi
                for _ in range(12):
                    mid = (lo + hi) / 2
                    lo, hi = (mid, hi) if collides(step * mid) else (lo, mid)
                best = hi if best is None else min(best, hi)
        return best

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


def _centroid(mesh) -> np.ndarray:
    """The centre of mass (3,) m of a closed mesh as a uniform solid (signed tetrahedra from
    the origin); of its surface when it encloses no volume. numpy only: the placement check
    runs in every plan, and importing trimesh for it costs more than the check."""
    V = np.asarray(mesh.vertices, float)
    F = np.asarray(mesh.faces)
    a, b, c = V[F[:, 0]], V[F[:, 1]], V[F[:, 2]]
    vol = np.einsum("ij,ij->i", a, np.cross(b, c)) / 6.0
    if abs(vol.sum()) > 1e-15 * max(float(np.ptp(V)), 1e-300) ** 3:
        return (vol[:, None] * (a + b + c)).sum(axis=0) / (4.0 * vol.sum())
    area = np.linalg.norm(np.cross(b - a, c - a), axis=1)
    return (area[:, None] * (a + b + c) / 3.0).sum(axis=0) / max(area.sum(), 1e-300)


def _outside_support(com: np.ndarray, foot: np.ndarray, tolerance: float) -> float:
    """How far (m) the point ``com`` (2,) lies outside the convex hull of ``foot`` (N, 2):
    0 inside. A footprint thinner than ``tolerance`` (a cylinder on its side, a sphere) is
    its segment or point."""
    centre = foot.mean(axis=0)
    _, sv, vt = np.linalg.svd(foot - centre, full_matrices=False)
    spread = sv / max(np.sqrt(len(foot)), 1.0)
    if len(foot) < 3 or spread[-1] * 4 < tolerance:  # a segment (or a point)
        u = (foot - centre) @ vt[0]
        along = float((com - centre) @ vt[0])
        across = float(abs((com - centre) @ vt[1])) if vt.shape[0] > 1 else 0.0
        beyond = max(along - float(u.max()), float(u.min()) - along, 0.0)
        return float(np.hypot(beyond, across))
    hull = _hull_2d(foot)
    edges = np.roll(hull, -1, axis=0) - hull  # counter-clockwise: inside is to the left
    normals = np.column_stack([edges[:, 1], -edges[:, 0]])
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    return max(float(((com - hull) * normals).sum(axis=1).max()), 0.0)


def _hull_2d(points: np.ndarray) -> np.ndarray:
    """The convex hull (H, 2) of 2-D points, counter-clockwise (Andrew's monotone chain).
    Written here rather than taken from scipy: importing scipy would cost every plan more
    than this check (it runs on every part of every task)."""
    pts = sorted(set(map(tuple, np.round(points, 12))))

    def half(seq):
        out: list = []
        for p in seq:
            while (
                len(out) >= 2
                and (
                    (out[-1][0] - out[-2][0]) * (p[1] - out[-2][1])
                    - (out[-1][1] - out[-2][1]) * (p[0] - out[-2][0])
                )
                <= 0
            ):
                out.pop()
            out.append(p)
        return out

    lower, upper = half(pts), half(reversed(pts))
    return np.array(lower[:-1] + upper[:-1], dtype=float)


def _task_error():
    from .task import TaskError

    return TaskError


def _placements(task: Task, name: str, mesh, part: Part) -> list[Placement]:
    from .placement import stable_placements
    from .task import TaskError

    try:
        return stable_placements(mesh, center_mass=part.center_mass)
    except _core.InputError as e:
        raise TaskError(f"{task.path or '<task>'}: parts.{name}.placement: {e}") from None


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


__all__ = ["REST_TOLERANCE", "Table", "World", "load_part_mesh"]
