"""Assembly-pose search (the paper, sections 2.2-2.4): where in the air and at what orientation
the two parts meet, with one grasp per part and IK for both arms.

* :func:`icosphere_directions` / :func:`icosphere_rotations` sample candidate orientations:
  icosphere vertices (12, 42, 162, 642 for levels 0-3), each turned into a rotation whose z axis
  is the vertex direction, times ``spins`` turns about it (level 1 x 8 spins = 336 rotations).
* :class:`AssemblyTask` holds the parts, their grasps, how they fit (``T_A_B``, direction,
  retreat), where they lie on the table, which arm holds which, and the candidate settings.
* :func:`search_assembly` runs the paper's Method 1, Method 2 or our exhaustive Method 3 in C++
  (GIL released, candidates on worker threads) and returns a :class:`SearchResult` whose
  ``status`` is a :class:`dualasm.Status` (success, infeasible, timeout, cancelled). A
  :class:`dualasm.Termination` (``termination=``) bounds it, candidate generation included.

Frames: the world is the robot base (``WAIST``: x forward, y left, z up). Part A (the base part)
takes the candidate pose ``T_world_A``; B is at ``T_world_A @ T_A_B`` when assembled and at
``Trans(R_world_A @ direction * retreat) @ T_world_B`` before insertion (pre-assembly). Units:
m, rad, s. The 12-D joint vector is ``[RARM_JOINT0..5, LARM_JOINT0..5]``.
"""

from __future__ import annotations

import json
import time
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from . import _checks, _core
from ._paths import data_dir
from .hand import Hand, as_hand
from .plan import FunnelStage
from .robot import Robot
from .world import Table

__all__ = [
    "AssemblyTask",
    "CandidateSettings",
    "SearchResult",
    "Solution",
    "Solutions",
    "Table",
    "icosphere_directions",
    "icosphere_rotations",
    "search_assembly",
]

ARMS = ("right", "left")
STAGES = ("home", "pregrasp", "grasp", "preassembly", "assembly")

#: The default assembly point (world, m): in front of the chest, between the arms. See
#: :mod:`dualasm.reachability` and its picture ``docs/reachability.png``
#: (``python -m dualasm.reachability docs/reachability.png``): with the table top at
#: z = -0.19 m it lies on the plateau of the search's solutions (x = 0.45-0.55 m), where the
#: arms reach the parts without folding into each other or the chest.
DEFAULT_ASSEMBLY_POINT = (0.45, 0.0, 0.10)


# ====================================================================== icosphere sampling
def icosphere_directions(level: int = 1) -> np.ndarray:
    """Unit vertex directions (V, 3) of an icosphere subdivided ``level`` times.

    V = 10 * 4**level + 2: 12, 42, 162, 642 for levels 0-3. The order is deterministic
    (the 12 icosahedron vertices first, then the midpoints of each subdivision).

    The same vertex set as ``trimesh.creation.icosphere(level)`` (tested); written here
    because importing trimesh costs about 0.6 s, a third of a warm ``dualasm demo``.
    """
    if not isinstance(level, (int, np.integer)) or not 0 <= level <= 6:
        raise _core.InputError(f"icosphere level must be an integer in 0..6, got {level!r}")
    t = (1.0 + 5.0**0.5) / 2.0
    verts = [
        (-1, t, 0), (1, t, 0), (-1, -t, 0), (1, -t, 0),
        (0, -1, t), (0, 1, t), (0, -1, -t), (0, 1, -t),
        (t, 0, -1), (t, 0, 1), (-t, 0, -1), (-t, 0, 1),
    ]  # fmt: skip
    faces = [
        (0, 11, 5), (0, 5, 1), (0, 1, 7), (0, 7, 10), (0, 10, 11),
        (1, 5, 9), (5, 11, 4), (11, 10, 2), (10, 7, 6), (7, 1, 8),
        (3, 9, 4), (3, 4, 2), (3, 2, 6), (3, 6, 8), (3, 8, 9),
        (4, 9, 5), (2, 4, 11), (6, 2, 10), (8, 6, 7), (9, 8, 1),
    ]  # fmt: skip
    v = [np.array(p, dtype=float) / np.linalg.norm(p) for p in verts]
    for _ in range(level):
        mid: dict[tuple[int, int], int] = {}
        new_faces = []
        for a, b, c in faces:
            m = []
            for i, j in ((a, b), (b, c), (c, a)):
                key = (i, j) if i < j else (j, i)
                if key not in mid:
                    p = v[i] + v[j]
                    v.append(p / np.linalg.norm(p))
                    mid[key] = len(v) - 1
                m.append(mid[key])
            ab, bc, ca = m
            new_faces += [(a, ab, ca), (b, bc, ab), (c, ca, bc), (ab, bc, ca)]
        faces = new_faces
    return np.array(v)


def rotation_from_z(direction) -> np.ndarray:
    """The rotation (3, 3) taking +z to the unit ``direction`` (3,) by the shortest arc.

    For ``direction`` = -z (no unique shortest arc) it is a half turn about x.
    """
    d = np.asarray(direction, dtype=float)
    d = d / np.linalg.norm(d)
    z = np.array([0.0, 0.0, 1.0])
    c = float(z @ d)
    if c < -1.0 + 1e-12:
        return np.diag([1.0, -1.0, -1.0])
    k = np.cross(z, d)
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + K + K @ K / (1.0 + c)


def _axis_angle(axis: np.ndarray, angle: float) -> np.ndarray:
    a = axis / np.linalg.norm(axis)
    K = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K


#: Most turns about each icosphere direction (the paper: 8). Beyond it the candidates alone
#: take minutes to generate and gigabytes to hold (1,000,000 spins: 42 million poses).
MAX_SPINS = 10_000
#: Most candidate rotations (icosphere vertices x spins): level 1 x 10,000 spins is 420,000.
MAX_CANDIDATES = 500_000


class _Stopped(Exception):
    """The termination fired while the candidates were generated."""


def check_candidate_count(level: int, spins: int, field: str = "spins") -> None:
    """InputError naming ``field`` unless 1 <= spins <= MAX_SPINS and there are at most
    MAX_CANDIDATES rotations."""
    if isinstance(spins, bool) or not isinstance(spins, (int, np.integer)) or spins < 1:
        raise _core.InputError(f"{field} must be an integer >= 1, got {spins!r}")
    if spins > MAX_SPINS:
        raise _core.InputError(f"{field} must be at most {MAX_SPINS}, got {spins}")
    n = (10 * 4 ** int(level) + 2) * int(spins)
    if n > MAX_CANDIDATES:
        raise _core.InputError(
            f"{field} = {spins} at icosphere level {level} gives {n} candidate rotations, "
            f"more than the {MAX_CANDIDATES} accepted"
        )


def icosphere_rotations(level: int = 1, spins: int = 8) -> np.ndarray:
    """Candidate rotations R_world_A (V * spins, 3, 3): vertex-major, spin-minor.

    Rotation ``v * spins + k`` takes A's z axis to vertex direction v and then turns about that
    direction by ``2 pi k / spins``. Level 1 with 8 spins gives the paper's 336 rotations.
    ``spins`` is at most :data:`MAX_SPINS`, V * spins at most :data:`MAX_CANDIDATES`.
    """
    return _icosphere_rotations(level, spins, None)


def _icosphere_rotations(
    level: int, spins: int, termination: _core.Termination | None
) -> np.ndarray:
    """icosphere_rotations; raises _Stopped once ``termination`` fires (checked per vertex)."""
    dirs = icosphere_directions(level)
    check_candidate_count(level, spins)
    spins = int(spins)
    out = np.empty((len(dirs) * spins, 3, 3))
    angles = 2.0 * np.pi * np.arange(spins) / spins
    sin = np.sin(angles)[:, None, None]
    one_minus_cos = (1 - np.cos(angles))[:, None, None]
    for i, d in enumerate(dirs):
        if termination is not None and termination.should_stop():
            raise _Stopped
        a = d / np.linalg.norm(d)
        K = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
        # _axis_angle(d, angle_k) for every k at once (the same operations, bit for bit), @ R0.
        R = np.eye(3) + sin * K + (one_minus_cos * K) @ K
        out[i * spins : (i + 1) * spins] = R @ rotation_from_z(d)
    return out


# ====================================================================== task description
@dataclass
class CandidateSettings:
    """Where and at which orientations the parts meet.

    ``point`` (3,) m, world: where the centre of the assembled pair's bounding box is placed
    (default :data:`DEFAULT_ASSEMBLY_POINT`, in front of the chest). ``level`` / ``spins``:
    icosphere sampling (:func:`icosphere_rotations`). ``side_margin`` (m): slack of the side
    constraint (the centre of the part each arm holds lies on that arm's side of y = 0).
    ``symmetry_margin`` (m): the right TCP may lie at most this far left of the left TCP.
    """

    point: tuple[float, float, float] = DEFAULT_ASSEMBLY_POINT
    level: int = 1
    spins: int = 8
    side_margin: float = 0.005
    symmetry_margin: float = 0.05


def _pose(xyz, quat_xyzw) -> np.ndarray:
    x, y, z, w = (float(v) for v in quat_xyzw)
    n = np.sqrt(x * x + y * y + z * z + w * w)
    if not np.isfinite(n) or n == 0.0:
        raise _core.InputError(f"quaternion (qx, qy, qz, qw) = {tuple(quat_xyzw)} has zero norm")
    x, y, z, w = x / n, y / n, z / n, w / n
    T = np.eye(4)
    T[:3, :3] = [
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ]
    T[:3, 3] = np.asarray(xyz, dtype=float)
    return T


def _mesh_arrays(mesh, what: str) -> tuple[np.ndarray, np.ndarray]:
    """(V (n, 3) float64 m, F (m, 3) int32) from a trimesh.Trimesh, a (V, F) pair or a path."""
    if isinstance(mesh, (str, Path)):
        import trimesh

        mesh = trimesh.load(str(mesh), force="mesh")
    if hasattr(mesh, "vertices") and hasattr(mesh, "faces"):
        V, F = mesh.vertices, mesh.faces
    else:
        try:
            V, F = mesh
        except (TypeError, ValueError):
            raise _core.InputError(
                f"{what} must be a trimesh.Trimesh, a (vertices, faces) pair or a path"
            ) from None
    V = np.ascontiguousarray(V, dtype=np.float64)
    F = np.ascontiguousarray(F, dtype=np.int32)
    if V.ndim != 2 or V.shape[1] != 3 or F.ndim != 2 or F.shape[1] != 3 or len(F) == 0:
        raise _core.InputError(
            f"{what}: vertices {V.shape} and faces {F.shape}, expected (n, 3) and (m >= 1, 3)"
        )
    return V, F


def _grasp_arrays(grasps, what: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(poses (N, 4, 4) T_part_tcp, widths (N,) m, scores (N,)) from a GraspSet or a tuple."""
    if hasattr(grasps, "poses"):
        poses, widths, scores = grasps.poses, grasps.widths, grasps.scores
    else:
        try:
            poses, widths, scores = grasps
        except (TypeError, ValueError):
            raise _core.InputError(
                f"{what} must be a GraspSet or (poses (N,4,4), widths (N,), scores (N,))"
            ) from None
    poses = np.ascontiguousarray(poses, dtype=np.float64).reshape(-1, 4, 4)
    widths = np.ascontiguousarray(widths, dtype=np.float64).reshape(-1)
    scores = np.ascontiguousarray(scores, dtype=np.float64).reshape(-1)
    if not len(poses) == len(widths) == len(scores):
        raise _core.InputError(
            f"{what}: {len(poses)} poses, {len(widths)} widths, {len(scores)} scores; "
            "expected one width and one score per pose"
        )
    return poses, widths, scores


def _parse_arms(arms: str) -> list[str]:
    """ "right" -> A held by the right arm; "left" -> by the left; "both" -> try right then left."""
    if arms == "both":
        return ["right", "left"]
    if arms in ARMS:
        return [arms]
    raise _core.InputError(f'arms must be "right", "left" or "both", got {arms!r}')


class AssemblyTask:
    """One assembly problem: two parts, their grasps and how they go together.

    Parameters
    ----------
    mesh_A, mesh_B:
        Part meshes in their own frames, m (trimesh.Trimesh, (V, F) or a path). A is the base
        part that takes the candidate pose; B moves along ``direction``.
    grasps_A, grasps_B:
        :class:`dualasm.GraspSet` or (poses (N, 4, 4) T_part_tcp, widths (N,) m, scores (N,)).
    T_A_B:
        (4, 4) pose of B in A's frame when assembled.
    direction:
        (3,) unit axis in A's frame along which B leaves A.
    retreat:
        m; pre-assembly has B moved by ``retreat * direction`` (default 0.07).
    T_world_A_table, T_world_B_table:
        (4, 4) initial poses on the table (world).
    table:
        :class:`Table` or None.
    arms:
        Which arm holds A: "right" (the paper's reference), "left", or "both" (each candidate
        is tried with the right arm holding A, then with the left).
    candidates:
        :class:`CandidateSettings` (assembly point, icosphere level and spins, margins).
    approach_distance:
        m; pre-grasp = the grasp TCP backed off along its own -z (default 0.06).
    open_width:
        m; jaw width at pre-grasp (default: the hand's maximum).
    robot, hand:
        :class:`dualasm.Robot` (default Nextage) and a :class:`dualasm.Hand` (default the
        bundled Robotiq 2F-85).
    allowed:
        (body, body) pairs never reported by the full-state checks. Default: the robot's own
        link pairs that collide at its home pose (``robot.initial_pose``) — geometry that
        overlaps by design, as MoveIt's setup assistant disables them.
    """

    def __init__(
        self,
        mesh_A,
        mesh_B,
        grasps_A,
        grasps_B,
        T_A_B,
        *,
        direction=(0.0, 0.0, 1.0),
        retreat: float = 0.07,
        T_world_A_table,
        T_world_B_table,
        table: Table | None = None,
        arms: str = "right",
        candidates: CandidateSettings | None = None,
        approach_distance: float = 0.06,
        open_width: float | None = None,
        robot: Robot | None = None,
        hand=None,
        allowed: Sequence[tuple[str, str]] | None = None,
    ):
        self.mesh_A = _mesh_arrays(mesh_A, "mesh_A")
        self.mesh_B = _mesh_arrays(mesh_B, "mesh_B")
        self.grasps_A = _grasp_arrays(grasps_A, "grasps_A")
        self.grasps_B = _grasp_arrays(grasps_B, "grasps_B")
        self.T_A_B = _check_pose(T_A_B, "T_A_B")
        d = np.asarray(direction, dtype=float).reshape(-1)
        if d.shape != (3,) or not np.all(np.isfinite(d)) or np.linalg.norm(d) == 0:
            raise _core.InputError(f"direction must be a non-zero (3,) vector, got {direction!r}")
        self.direction = d / np.linalg.norm(d)
        self.retreat = float(retreat)
        self.T_world_A_table = _check_pose(T_world_A_table, "T_world_A_table")
        self.T_world_B_table = _check_pose(T_world_B_table, "T_world_B_table")
        self.table = table
        self.arms = arms
        self.arm_for_A = _parse_arms(arms)
        self.candidates = candidates or CandidateSettings()
        self.approach_distance = float(approach_distance)
        self.robot = robot or Robot.nextage()
        self.hand = Hand.robotiq_2f85() if hand is None else as_hand(hand)
        self._hand_model = self.hand.model
        self.open_width = float(self.hand.max_width if open_width is None else open_width)
        self.allowed = (
            self.default_allowed(self.robot, self.hand)
            if allowed is None
            else [(str(a), str(b)) for a, b in allowed]
        )
        self._engine: _core.AssemblySearch | None = None
        self._engine_key = None

    # ------------------------------------------------------------------ construction
    @classmethod
    def from_sample(
        cls,
        name: str = "peg_hole",
        *,
        grasps_A=None,
        grasps_B=None,
        max_grasps: int | None = None,
        **kwargs,
    ) -> AssemblyTask:
        """A bundled sample assembly (``meshes/parts/<name>/assembly.json``).

        Grasps default to :func:`dualasm.plan_grasps` on each part (best first); with
        ``max_grasps`` only the best ``max_grasps`` of each part are kept. Other keyword
        arguments go to :class:`AssemblyTask`.
        """
        folder = data_dir() / "meshes" / "parts" / name
        spec_path = folder / "assembly.json"
        if not spec_path.is_file():
            known = sorted(
                p.name for p in (data_dir() / "meshes" / "parts").glob("*/assembly.json")
            )
            raise _core.InputError(f"no sample assembly {name!r} ({spec_path}); known: {known}")
        spec = json.loads(spec_path.read_text())
        if spec.get("unit", "m") != "m":
            raise _core.InputError(f"{spec_path}: unit {spec['unit']!r}, expected 'm'")
        base, other = spec["base"], spec["other"]
        mesh_A = folder / spec["parts"][base]
        mesh_B = folder / spec["parts"][other]
        if grasps_A is None or grasps_B is None:
            import trimesh

            from . import plan_grasps  # the grasp planner (issue 4)

            if grasps_A is None:
                grasps_A = plan_grasps(trimesh.load(str(mesh_A), force="mesh"))
            if grasps_B is None:
                grasps_B = plan_grasps(trimesh.load(str(mesh_B), force="mesh"))
        if max_grasps is not None:
            grasps_A = _best(grasps_A, max_grasps)
            grasps_B = _best(grasps_B, max_grasps)
        t = spec["table"]
        kwargs.setdefault(
            "table",
            Table(
                height=float(t["height"]),
                size=tuple(t.get("size", (0.8, 1.4))),
                center=tuple(t.get("center_xy", (0.55, 0.0))),
            ),
        )
        kwargs.setdefault("retreat", float(spec.get("retreat", 0.07)))
        Tab = spec["T_base_other"]
        init = spec["initial_poses"]
        return cls(
            mesh_A,
            mesh_B,
            grasps_A,
            grasps_B,
            _pose(Tab["xyz"], Tab["quat_xyzw"]),
            direction=spec.get("direction", (0.0, 0.0, 1.0)),
            T_world_A_table=_pose(init[base]["xyz"], init[base]["quat_xyzw"]),
            T_world_B_table=_pose(init[other]["xyz"], init[other]["quat_xyzw"]),
            **kwargs,
        )

    @staticmethod
    def default_allowed(robot: Robot, hand: Hand | None) -> list[tuple[str, str]]:
        """Link pairs of the robot alone (no hands, table or parts) that collide at its home
        pose: they overlap by design and are never reported."""
        from .scene import Scene

        scene = Scene(robot, hand)
        hands = {"right_hand", "left_hand"}
        pairs = scene.colliding_pairs(robot.initial_pose, {})
        disabled = list(getattr(robot, "disabled_collisions", ()))  # from the robot's SRDF
        return disabled + [(a, b) for a, b in pairs if a not in hands and b not in hands]

    # ------------------------------------------------------------------ candidates
    @property
    def pivot_A(self) -> np.ndarray:
        """(3,) m in A's frame: centre of the assembled pair's bounding box; it is placed at
        the assembly point for every orientation."""
        VA = self.mesh_A[0]
        VB = self.mesh_B[0] @ self.T_A_B[:3, :3].T + self.T_A_B[:3, 3]
        allv = np.vstack([VA, VB])
        return 0.5 * (allv.min(axis=0) + allv.max(axis=0))

    @staticmethod
    def _center(V: np.ndarray) -> np.ndarray:
        return 0.5 * (V.min(axis=0) + V.max(axis=0))

    def rotations(self) -> np.ndarray:
        """Candidate rotations R_world_A (K, 3, 3), see :func:`icosphere_rotations`."""
        return icosphere_rotations(self.candidates.level, self.candidates.spins)

    def candidate_poses(self, *, _termination: _core.Termination | None = None) -> np.ndarray:
        """Candidate assembly poses T_world_A (K, 4, 4): rotation k about the pair's centre,
        which sits at the assembly point."""
        R = _icosphere_rotations(self.candidates.level, self.candidates.spins, _termination)
        p = np.asarray(self.candidates.point, dtype=float)
        T = np.tile(np.eye(4), (len(R), 1, 1))
        T[:, :3, :3] = R
        T[:, :3, 3] = p - R @ self.pivot_A
        return T

    # ------------------------------------------------------------------ engine
    def engine(self, *, _termination: _core.Termination | None = None) -> _core.AssemblySearch:
        """The C++ search for this task (collision scenes; the robot's own IK solvers, so no
        seed table is built again), built on first use and rebuilt when a setting changed."""
        c = self.candidates
        key = (
            tuple(c.point), c.level, c.spins, c.side_margin, c.symmetry_margin,
            tuple(self.arm_for_A), self.approach_distance, self.open_width,
        )  # fmt: skip
        if self._engine is None or key != self._engine_key:
            candidates = self.candidate_poses(_termination=_termination)
            if _termination is not None and _termination.should_stop():
                raise _Stopped
            table = None
            if self.table is not None:
                t = self.table
                table = (t.height, tuple(t.size), tuple(t.center), t.thickness)
            self._engine = _core.AssemblySearch(
                self.robot.model,
                self._hand_model,
                mesh_A=self.mesh_A,
                mesh_B=self.mesh_B,
                grasps_A=self.grasps_A,
                grasps_B=self.grasps_B,
                T_A_B=self.T_A_B,
                direction_A=self.direction,
                retreat=self.retreat,
                T_world_A_table=self.T_world_A_table,
                T_world_B_table=self.T_world_B_table,
                center_A=self._center(self.mesh_A[0]),
                center_B=self._center(self.mesh_B[0]),
                candidates=candidates,
                arm_for_A=self.arm_for_A,
                approach_distance=self.approach_distance,
                open_width=self.open_width,
                side_margin=c.side_margin,
                symmetry_margin=c.symmetry_margin,
                q_home=self.robot.initial_pose,
                table=table,
                allowed=self.allowed,
                ik_right=self.robot.ik_solver("right"),
                ik_left=self.robot.ik_solver("left"),
            )
            self._engine_key = key
        return self._engine

    def grasps(self, part: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(poses (N, 4, 4) T_part_tcp, widths (N,) m, scores (N,)) of part "A" or "B"."""
        return {"A": self.grasps_A, "B": self.grasps_B}[part]

    def __repr__(self) -> str:
        return (
            f"AssemblyTask(grasps A {len(self.grasps_A[0])}, B {len(self.grasps_B[0])}, "
            f"arms={self.arms!r}, {len(self.rotations())} rotations at {self.candidates.point})"
        )


def _best(grasps, n: int):
    poses, widths, scores = _grasp_arrays(grasps, "grasps")
    order = np.argsort(-scores, kind="stable")[: int(n)]
    return poses[order], widths[order], scores[order]


def _check_pose(T, what: str) -> np.ndarray:
    T = np.asarray(T, dtype=float)
    if T.shape != (4, 4) or not np.all(np.isfinite(T)):
        raise _core.InputError(f"{what} must be a finite (4, 4) pose, got shape {T.shape}")
    R = T[:3, :3]
    if np.abs(R.T @ R - np.eye(3)).max() > 1e-6 or np.linalg.det(R) < 0:
        raise _core.InputError(f"{what} is not a rigid transform (orthonormal rotation, det +1)")
    return T.copy()


# ====================================================================== results
@dataclass
class Solution:
    """One feasible assembly.

    ``q`` maps each stage ("home", "pregrasp", "grasp", "preassembly", "assembly") to q12
    (12,) rad. Per arm ("right", "left"): ``part`` ("A"/"B"), ``grasp_id``, ``T_tcp_part``
    (4, 4), ``jaw_width`` (m, holding), ``approach_world`` (3,): unit direction in which the
    hand moves from pre-grasp to grasp (its TCP +z at grasp). ``open_width`` (m) at pre-grasp.
    ``insertion_world`` (3,): unit direction in which B moves from pre-assembly to assembly;
    ``retreat`` (m) the distance. ``rotation`` is R_world_A.
    """

    candidate: int
    arm_for_A: str
    rotation: np.ndarray
    T_world_A: np.ndarray
    T_world_B: np.ndarray
    part: dict[str, str]
    grasp_id: dict[str, int]
    q: dict[str, np.ndarray]
    T_tcp_part: dict[str, np.ndarray]
    jaw_width: dict[str, float]
    open_width: float
    approach_world: dict[str, np.ndarray]
    insertion_world: np.ndarray
    retreat: float
    score: float
    score_terms: dict[str, float]

    @property
    def q_arm(self) -> dict[str, dict[str, np.ndarray]]:
        """The eight arm configurations: {arm: {stage: (6,) rad}} (home omitted)."""
        return {
            arm: {s: (q[:6] if arm == "right" else q[6:]).copy() for s, q in self.q.items()
                  if s != "home"}
            for arm in ARMS
        }  # fmt: skip


class Solutions(Sequence):
    """A search's solutions, best first: a read-only sequence of :class:`Solution`, each built
    from the C++ answer on first access (an exhaustive search may hold thousands; a plan
    reads the best few)."""

    def __init__(self, task: AssemblyTask, raw: Sequence):
        self._task = task
        self._raw = raw
        self._made: dict[int, Solution] = {}

    def __len__(self) -> int:
        return len(self._raw)

    def __getitem__(self, i):
        if isinstance(i, slice):
            return [self[j] for j in range(*i.indices(len(self)))]
        n = len(self._raw)
        k = int(i) + n if int(i) < 0 else int(i)
        if not 0 <= k < n:
            raise IndexError(f"solution {i} of {n}")
        if k not in self._made:
            self._made[k] = _solution(self._task, self._raw[k])
        return self._made[k]

    def __iter__(self) -> Iterator[Solution]:
        return (self[k] for k in range(len(self)))

    def __eq__(self, other) -> bool:
        return isinstance(other, Sequence) and list(self) == list(other)

    def __repr__(self) -> str:
        return f"Solutions({len(self)})"


class _FunnelResult:
    """What a search result with ``status``, ``solutions`` (best first) and ``funnel``
    offers (SearchResult, dualasm.handover.HandoverResult)."""

    @property
    def ok(self) -> bool:
        return self.status == _core.Status.success

    @property
    def solution(self):
        """The best solution, or None."""
        return self.solutions[0] if self.solutions else None

    def stage(self, name: str, arm: str = "both") -> FunnelStage:
        """The funnel stage ``name`` of ``arm`` ("right", "left", "both")."""
        for s in self.funnel:
            if s.name == name and s.arm == arm:
                return s
        raise KeyError(f"no funnel stage {name!r} for arm {arm!r}")

    @property
    def emptied_stage(self) -> FunnelStage | None:
        """The first stage that let nothing through although it examined something."""
        for s in self.funnel:
            if s.tested > 0 and s.passed == 0:
                return s
        return None

    def funnel_table(self) -> str:
        """The funnel as an aligned text table."""
        lines = [f"{'stage':<18} {'arm':<6} {'tested':>9} {'passed':>9}  top reason"]
        for s in self.funnel:
            top = s.reasons_text(1)
            lines.append(f"{s.name:<18} {s.arm:<6} {s.tested:>9} {s.passed:>9}  {top}".rstrip())
        return "\n".join(lines)


@dataclass
class SearchResult(_FunnelResult):
    """The answer of :func:`search_assembly`.

    ``status``: :class:`dualasm.Status` (success: at least one solution; infeasible: every
    candidate examined, none feasible, see the funnel; timeout / cancelled: the termination
    fired, the solutions so far are kept). ``solutions``: best score first (one for Method 1
    / 2). ``funnel``: the filter stages in the order the method applies them, as
    :class:`dualasm.plan.FunnelStage` records (stage name, ``count`` = passed, ``arm``
    "right" / "left" / "both", ``tested``); a candidate is an orientation (arm "both",
    stages "candidates", "side"), an (orientation, grasp) of one arm, or an (orientation,
    right grasp, left grasp) pair. ``pairs_per_candidate``: [(candidate, arm_for_A, feasible
    (right, left) grasp pairs found)] for each candidate examined. ``timings`` (s): ``wall``,
    and thread time in ``hand`` checks, ``ik`` and full ``state`` checks.
    """

    status: _core.Status
    method: str
    solutions: Sequence[Solution]
    funnel: list[FunnelStage]
    pairs_per_candidate: list[tuple[int, str, int]]
    candidates_examined: int
    timings: dict[str, float]
    ik_calls: int
    num_candidates: int = 0
    _raw: object = field(default=None, repr=False)


def _funnel_stage(raw) -> FunnelStage:
    """The one funnel record (:class:`dualasm.plan.FunnelStage`) of a C++ stage: ``passed``
    candidates of ``tested`` got through; ``reasons`` (most frequent first) why the others
    did not."""
    reasons = {str(k): int(v) for k, v in raw.reasons}
    return FunnelStage(raw.name, int(raw.passed), reasons, arm=raw.arm, tested=int(raw.tested))


def _solution(task: AssemblyTask, raw) -> Solution:
    parts = {arm: "AB"[raw.part[i]] for i, arm in enumerate(ARMS)}
    grasp_id = {arm: int(raw.grasp[i]) for i, arm in enumerate(ARMS)}
    T_tcp_part, width, approach = {}, {}, {}
    T_table = {"A": task.T_world_A_table, "B": task.T_world_B_table}
    for arm in ARMS:
        poses, widths, _ = task.grasps(parts[arm])
        T_part_tcp = poses[grasp_id[arm]]
        T_tcp_part[arm] = np.linalg.inv(T_part_tcp)
        width[arm] = float(widths[grasp_id[arm]])
        approach[arm] = (T_table[parts[arm]] @ T_part_tcp)[:3, 2].copy()
    T_world_A = np.asarray(raw.T_world_A)
    terms = dict(zip(("grasp", "joint_margin", "manipulability", "separation"), raw.score_terms))
    return Solution(
        candidate=int(raw.candidate),
        arm_for_A=raw.arm_for_A,
        rotation=T_world_A[:3, :3].copy(),
        T_world_A=T_world_A,
        T_world_B=np.asarray(raw.T_world_B),
        part=parts,
        grasp_id=grasp_id,
        q={
            "home": task.robot.initial_pose.copy(),
            "pregrasp": np.asarray(raw.q_pregrasp),
            "grasp": np.asarray(raw.q_grasp),
            "preassembly": np.asarray(raw.q_preassembly),
            "assembly": np.asarray(raw.q_assembly),
        },
        T_tcp_part=T_tcp_part,
        jaw_width=width,
        open_width=task.open_width,
        approach_world=approach,
        insertion_world=-(T_world_A[:3, :3] @ task.direction),
        retreat=task.retreat,
        score=float(raw.score),
        score_terms={k: float(v) for k, v in terms.items()},
    )


METHODS = ("method1", "method2", "exhaustive")


def search_assembly(
    task: AssemblyTask,
    method: str = "exhaustive",
    *,
    seed: int = 0,
    workers: int = 1,
    max_solutions: int = 0,
    termination: _core.Termination | None = None,
    candidates: Sequence[int] | None = None,
    ik_max_attempts: int = 7,
    side_constraint: bool = True,
    symmetry_filter: bool = True,
    workspace_test: bool = True,
    weights: tuple[float, float, float, float] = (1.0, 1.0, 1.0, 0.5),
    reasons: bool = True,
    straight_lines: bool = True,
    lift_height: float = 0.05,
    retreat_distance: float = 0.0,
    retreat_arms: str = "both",
    release_opening: float = 0.0,
) -> SearchResult:
    """Search assembly poses for ``task``.

    ``method``: "method1" (the paper's: per candidate, the first right grasp with IK at all
    four poses, then a left grasp against it), "method2" (the paper's: hand-only lists first,
    then a double loop with IK) or "exhaustive" (every feasible (candidate, right grasp, left
    grasp), ranked by score). ``candidates``: indices into ``task.candidate_poses()`` to try,
    in order (default all). ``max_solutions`` (exhaustive): stop once the first candidates hold
    that many (0 = all). ``termination``: a :class:`dualasm.Termination` (time budget and
    stop flag; None = none) that ends the search, candidate generation included, with
    ``Status.timeout`` / ``Status.cancelled`` and the solutions so far; Ctrl-C raises
    KeyboardInterrupt. ``weights``: (grasp, joint margin, manipulability, separation) of the
    score. ``reasons``: record why each stage rejects (each funnel stage's ``reasons``: what
    the hand touched first, which pose was out of reach or had no IK; off only saves that
    bookkeeping). ``straight_lines``: the last stage, "straight_lines", rejects a solution
    unless each arm follows its straight TCP segments in one IK branch (samples 5 mm apart, no
    joint jump over 0.15 rad: the motion's own line settings; IK only, no collision checks), as
    the motion plans them: the approach (pre-grasp → grasp), the lift (``lift_height`` m
    straight up, 0 = none), the insertion (pre-assembly → assembly) and the retreat
    (``retreat_distance`` m back along the TCP's −z, 0 = none; by both hands, or
    ``retreat_arms="insert"``: the hand holding B only, as the cycle's retreat_insert).
    ``release_opening`` (m): the hands are checked against each other at assembly with the hand
    holding B that much wider than its grasp width, as it must open to let B go (0: at the grasp
    width). The result is the same for any ``workers`` and
    deterministic for a ``seed``; an infeasible task returns ``Status.infeasible`` with the
    funnel, not an exception.
    """
    if not isinstance(task, AssemblyTask):
        raise _core.InputError(
            f"task must be a dualasm.AssemblyTask, got {type(task).__name__} (build one with "
            "AssemblyTask(...) or plan a task file with dualasm.plan)"
        )
    if method not in METHODS:
        raise _core.InputError(f"method must be one of {METHODS}, got {method!r}")
    if termination is not None and not isinstance(termination, _core.Termination):
        raise _core.InputError(
            f"termination must be a dualasm.Termination or None, got {type(termination).__name__}"
        )
    started = time.monotonic()
    try:  # generating the candidates is part of the termination's budget
        engine = task.engine(_termination=termination)
    except _Stopped:
        return SearchResult(
            status=termination.reason,
            method=method,
            solutions=[],
            funnel=[FunnelStage("candidates", 0, arm="both", tested=0)],
            pairs_per_candidate=[],
            candidates_examined=0,
            timings={"wall": time.monotonic() - started, "hand": 0.0, "ik": 0.0, "state": 0.0},
            ik_calls=0,
        )
    order = [] if candidates is None else [int(c) for c in candidates]
    raw = engine.search(
        method,
        seed=_checks.seed(seed),
        workers=int(workers),
        max_solutions=int(max_solutions),
        termination=termination,
        candidate_order=order,
        ik_max_attempts=int(ik_max_attempts),
        side_constraint=bool(side_constraint),
        symmetry_filter=bool(symmetry_filter),
        workspace_test=bool(workspace_test),
        weights=tuple(float(w) for w in weights),
        reasons=bool(reasons),
        straight_lines=bool(straight_lines),
        lift_height=float(lift_height),
        retreat_distance=float(retreat_distance),
        retreat_arms=str(retreat_arms),
        release_opening=float(release_opening),
    )
    return SearchResult(
        status=raw.status,
        method=method,
        solutions=Solutions(task, raw.solutions),
        funnel=[_funnel_stage(f) for f in raw.funnel],
        pairs_per_candidate=[tuple(p) for p in raw.pairs_per_candidate],
        candidates_examined=int(raw.candidates_examined),
        timings={
            "wall": raw.wall_time,
            "hand": raw.time_hand,
            "ik": raw.time_ik,
            "state": raw.time_state,
        },
        ik_calls=int(raw.ik_calls),
        num_candidates=engine.num_candidates,
        _raw=raw,
    )
