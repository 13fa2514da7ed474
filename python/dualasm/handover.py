"""Handover-pose search (issue 16, item 1): a part held by one arm is passed to the other in
the air.

The search runs like the assembly-pose search (:mod:`dualasm.assembly`): candidate part poses
``T_world_part`` put the part's bounding-box centre at a handover point in front of the chest
at icosphere orientations x spins; grasp pairs (giving grasp, receiving grasp) go through
hand-only prefilters with both hands on the one part (hands vs hands, the receiving hand's
pre-grasp vs the part and the giving hand, all once per pair in the part's frame), then per
candidate the symmetry prefilter, hands vs the table, the workspace test, IK for both arms,
the receiving arm's straight approach and full-state checks of the whole robot. All of it
runs in C++ (:class:`dualasm._core.HandoverSearch`) with the GIL released.

Each hand's own contact with the part at its grasp is not checked again: the grasp planner
made the grasp, with the pads touching the part by design.

Frames and units as everywhere: world = robot base (x forward, y left, z up), m, rad, s; the
12-D joint vector is ``[RARM_JOINT0..5, LARM_JOINT0..5]``. See ``docs/handover.md``.
"""

from __future__ import annotations

import hashlib
from collections import OrderedDict
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from . import _checks, _core
from .assembly import (
    DEFAULT_ASSEMBLY_POINT,
    AssemblyTask,
    _FunnelResult,
    _grasp_arrays,
    _icosphere_rotations,
    _mesh_arrays,
)
from .hand import Hand, as_hand
from .plan import FunnelStage
from .robot import Robot

__all__ = [
    "DEFAULT_HANDOVER_POINT",
    "HandoverResult",
    "HandoverSearch",
    "HandoverSolution",
    "handover_candidates",
    "search_handover",
]

ARMS = ("right", "left")

#: The default handover point (world, m): the assembly point, in front of the chest between
#: the arms, where both reach the most orientations (docs/reachability.png).
DEFAULT_HANDOVER_POINT = DEFAULT_ASSEMBLY_POINT


def handover_candidates(vertices, point=DEFAULT_HANDOVER_POINT, level: int = 1, spins: int = 8):
    """Candidate part poses T_world_part (K, 4, 4): icosphere rotation k
    (:func:`dualasm.assembly.icosphere_rotations`) about the part's bounding-box centre, which
    sits at ``point`` (3,) m. ``vertices`` (n, 3) m in the part frame."""
    V = np.asarray(vertices, dtype=float)
    p = _point(point)
    R = _icosphere_rotations(level, spins, None)  # checks level, then spins
    centre = 0.5 * (V.min(axis=0) + V.max(axis=0))
    T = np.tile(np.eye(4), (len(R), 1, 1))
    T[:, :3, :3] = R
    T[:, :3, 3] = p - R @ centre
    return T


def _point(point) -> np.ndarray:
    p = np.asarray(point, dtype=float).reshape(-1)
    if p.shape != (3,) or not np.all(np.isfinite(p)):
        raise _core.InputError(f"point must be a finite (3,) position in m, got {point!r}")
    return p


def _arm(arm, what: str) -> str:
    if arm not in ARMS:
        raise _core.InputError(f'{what} must be "right" or "left", got {arm!r}')
    return arm


def _indices(indices, n: int, what: str) -> list[int]:
    """``indices`` (None = all of the n grasps) as a list, each checked to be in 0..n-1."""
    if indices is None:
        return list(range(n))
    try:
        out = [int(i) for i in np.asarray(indices).reshape(-1)]
        ok = all(float(i) == float(j) for i, j in zip(out, np.asarray(indices).reshape(-1)))
    except (TypeError, ValueError):
        ok = False
    if not ok:
        raise _core.InputError(f"{what} must be a sequence of grasp indices, got {indices!r}")
    for k, i in enumerate(out):
        if not 0 <= i < n:
            raise _core.InputError(f"{what}[{k}] = {i} is not an index of the {n} grasps")
    return out


def _number(value, what: str, *, low: float = 0.0, positive: bool = False) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise _core.InputError(f"{what} must be a number, got {value!r}") from None
    if not np.isfinite(v) or v < low or (positive and v <= low):
        raise _core.InputError(f"{what} must be a finite number {'>' if positive else '>='} "
                               f"{low}, got {value!r}")  # fmt: skip
    return v


# ====================================================================== results
@dataclass
class HandoverSolution:
    """One feasible handover.

    ``T_world_part`` (4, 4): the part at the handover. ``giving_grasp`` / ``receiving_grasp``:
    indices into the giving / receiving grasps. ``q`` maps "handover" (both hands on the part:
    each arm's TCP at ``T_world_part @ T_part_tcp`` of its grasp) and "pregrasp" (the giving
    arm as at the handover, the receiving arm at its pre-grasp: its grasp TCP backed off by
    ``approach_distance`` along its own -z, jaw at ``open_width``) to q12 (12,) rad.
    ``T_world_tcp``: {arm: (4, 4)} at the handover; ``T_world_pregrasp`` (4, 4) the receiving
    TCP at pre-grasp. ``jaw_width`` {arm: m} at the grasps. ``approach_world`` (3,): unit
    direction of the receiving hand's approach (its TCP +z).
    """

    candidate: int
    T_world_part: np.ndarray
    giving_arm: str
    receiving_arm: str
    giving_grasp: int
    receiving_grasp: int
    q: dict[str, np.ndarray]
    T_world_tcp: dict[str, np.ndarray]
    T_world_pregrasp: np.ndarray
    jaw_width: dict[str, float]
    open_width: float
    approach_world: np.ndarray
    score: float
    score_terms: dict[str, float]


@dataclass
class HandoverResult(_FunnelResult):
    """The answer of :func:`search_handover`.

    ``status``: :class:`dualasm.Status` (success: at least one solution; infeasible: every
    candidate examined, none feasible, see the funnel; timeout / cancelled: the termination
    or time budget fired, the solutions so far are kept). ``solutions``: best score first.
    ``funnel``: :class:`dualasm.plan.FunnelStage` records in the order applied (arm "both"
    for candidates and grasp pairs, the arm's name for its per-grasp stages). ``timings``
    (s): ``wall`` and the time in ``ik``, ``hand`` and full ``state`` checks.
    """

    status: _core.Status
    solutions: list[HandoverSolution]
    funnel: list[FunnelStage]
    candidates_examined: int
    num_candidates: int
    timings: dict[str, float]
    ik_calls: int
    _raw: object = field(default=None, repr=False)


# ====================================================================== search
class HandoverSearch:
    """The handover search for one part: the C++ engine with its collision scenes (the table,
    the part, the robot with a copy of the part in each hand), built once; :meth:`search` as
    often as needed (different grasps, arms, points, seeds).

    ``robot``: :class:`dualasm.Robot`; ``mesh``: the part in its own frame, m (trimesh,
    (V, F), TriangleMesh or a path); ``hand``: :class:`dualasm.Hand` (default the bundled
    Robotiq 2F-85); ``table``: :class:`dualasm.Table` or None; ``allowed``: (body, body) pairs
    never reported in full-state checks (default: as :meth:`AssemblyTask.default_allowed`).
    """

    def __init__(self, robot: Robot, mesh, *, hand=None, table=None, allowed=None):
        if not isinstance(robot, Robot):
            raise _core.InputError(f"robot must be a dualasm.Robot, got {type(robot).__name__}")
        self.robot = robot
        self.hand = Hand.robotiq_2f85() if hand is None else as_hand(hand)
        self.vertices, self.faces = _mesh_arrays(mesh, "mesh")
        self.table = table
        self.allowed = (
            AssemblyTask.default_allowed(robot, self.hand)
            if allowed is None
            else [(str(a), str(b)) for a, b in allowed]
        )
        box = None
        if table is not None:
            box = (table.height, tuple(table.size), tuple(table.center), table.thickness)
        self._engine = _core.HandoverSearch(
            robot.model,
            self.hand.model,
            mesh=(self.vertices, self.faces),
            table=box,
            allowed=self.allowed,
            ik_right=robot.ik_solver("right"),
            ik_left=robot.ik_solver("left"),
        )

    def search(
        self,
        giving_grasps,
        receiving_grasps=None,
        giving_arm: str = "right",
        *,
        giving_indices: Sequence[int] | None = None,
        receiving_indices: Sequence[int] | None = None,
        point=DEFAULT_HANDOVER_POINT,
        level: int = 1,
        spins: int = 8,
        seed: int = 0,
        termination: _core.Termination | None = None,
        time_budget: float | None = None,
        max_solutions: int = 10,
        approach_distance: float = 0.06,
        open_width: float | None = None,
        symmetry_margin: float = 0.05,
        ik_max_attempts: int = 7,
        symmetry_filter: bool = True,
        approach_line: bool = True,
        release_opening: float = 0.0,
        retreat_distance: float = 0.05,
        reasons: bool = True,
    ) -> HandoverResult:
        """Search handover poses; see :func:`search_handover` for the arguments."""
        G = _grasp_arrays(giving_grasps, "giving_grasps")
        R = G if receiving_grasps is None else _grasp_arrays(receiving_grasps, "receiving_grasps")
        giving_arm = _arm(giving_arm, "giving_arm")
        receiving_arm = "left" if giving_arm == "right" else "right"
        gi = _indices(giving_indices, len(G[0]), "giving_indices")
        ri = _indices(receiving_indices, len(R[0]), "receiving_indices")
        if termination is not None and not isinstance(termination, _core.Termination):
            raise _core.InputError(
                "termination must be a dualasm.Termination or None, got "
                f"{type(termination).__name__}"
            )
        budget = 0.0 if time_budget is None else _number(time_budget, "time_budget", positive=True)
        if isinstance(max_solutions, bool) or not isinstance(max_solutions, (int, np.integer)) \
                or max_solutions < 0:  # fmt: skip
            raise _core.InputError(f"max_solutions must be an integer >= 0, got {max_solutions!r}")
        width = self.hand.max_width if open_width is None else open_width
        width = _number(width, "open_width", positive=True)
        if width > self.hand.max_width + 1e-12:
            raise _core.InputError(
                f"open_width = {width} m is wider than the hand's {self.hand.max_width} m"
            )
        candidates = handover_candidates(self.vertices, point, level, spins)
        raw = self._engine.search(
            giving_grasps=G,
            receiving_grasps=R,
            giving_ids=gi,
            receiving_ids=ri,
            giving_arm=giving_arm,
            candidates=candidates,
            approach_distance=_number(approach_distance, "approach_distance"),
            open_width=width,
            symmetry_margin=_number(symmetry_margin, "symmetry_margin", low=-np.inf),
            q_home=self.robot.initial_pose,
            seed=_checks.seed(seed),
            max_solutions=int(max_solutions),
            termination=termination,
            time_budget=budget,
            ik_max_attempts=int(ik_max_attempts),
            symmetry_filter=bool(symmetry_filter),
            approach_line=bool(approach_line),
            release_opening=_number(release_opening, "release_opening"),
            retreat_distance=_number(retreat_distance, "retreat_distance"),
            reasons=bool(reasons),
        )
        sols = [
            self._solution(s, G, R, giving_arm, receiving_arm, width, float(approach_distance))
            for s in raw.solutions
        ]
        return HandoverResult(
            status=raw.status,
            solutions=sols,
            funnel=[_funnel_stage(f) for f in raw.funnel],
            candidates_examined=int(raw.candidates_examined),
            num_candidates=len(candidates),
            timings={
                "wall": raw.wall_time,
                "ik": raw.time_ik,
                "hand": raw.time_hand,
                "state": raw.time_state,
            },
            ik_calls=int(raw.ik_calls),
            _raw=raw,
        )

    @staticmethod
    def _solution(raw, G, R, giving_arm, receiving_arm, open_width, approach_distance):
        T = np.asarray(raw.T_world_part)
        g, r = int(raw.giving_grasp), int(raw.receiving_grasp)
        T_give = T @ G[0][g]
        T_recv = T @ R[0][r]
        T_pre = T_recv.copy()
        T_pre[:3, 3] -= approach_distance * T_recv[:3, 2]
        terms = ("grasp", "joint_margin", "manipulability", "separation")
        return HandoverSolution(
            candidate=int(raw.candidate),
            T_world_part=T,
            giving_arm=giving_arm,
            receiving_arm=receiving_arm,
            giving_grasp=g,
            receiving_grasp=r,
            q={"handover": np.asarray(raw.q_handover), "pregrasp": np.asarray(raw.q_pregrasp)},
            T_world_tcp={giving_arm: T_give, receiving_arm: T_recv},
            T_world_pregrasp=T_pre,
            jaw_width={giving_arm: float(G[1][g]), receiving_arm: float(R[1][r])},
            open_width=open_width,
            approach_world=T_recv[:3, 2].copy(),
            score=float(raw.score),
            score_terms={k: float(v) for k, v in zip(terms, raw.score_terms)},
        )


def _funnel_stage(raw) -> FunnelStage:
    reasons = {str(k): int(v) for k, v in raw.reasons}
    return FunnelStage(raw.name, int(raw.passed), reasons, arm=raw.arm, tested=int(raw.tested))


#: Engines kept for reuse (most recent last): building one costs the collision scenes.
_ENGINES: OrderedDict = OrderedDict()
_MAX_ENGINES = 4


def _engine(robot, mesh, hand, table, allowed) -> HandoverSearch:
    V, F = _mesh_arrays(mesh, "part")
    digest = hashlib.sha256(V.tobytes() + F.tobytes()).hexdigest()
    key = (id(robot), id(hand), digest, table, None if allowed is None else tuple(allowed))
    hit = _ENGINES.get(key)
    if hit is not None:  # the value holds robot and hand, so their ids cannot be reused
        _ENGINES.move_to_end(key)
        return hit
    engine = HandoverSearch(robot, (V, F), hand=hand, table=table, allowed=allowed)
    _ENGINES[key] = engine
    while len(_ENGINES) > _MAX_ENGINES:
        _ENGINES.popitem(last=False)
    return engine


def search_handover(
    where,
    part,
    giving_grasps,
    receiving_grasps=None,
    giving_arm: str = "right",
    *,
    hand=None,
    table=None,
    allowed=None,
    **options,
) -> HandoverResult:
    """Search poses at which ``giving_arm`` hands ``part`` to the other arm.

    ``where``: a :class:`dualasm.World` (then ``part`` is the name of one of its parts, and
    its hand and table are used) or a :class:`dualasm.Robot` (then ``part`` is a mesh in its
    own frame, m: trimesh, (V, F), TriangleMesh or a path; ``hand`` default the Robotiq 2F-85,
    ``table`` default none). ``giving_grasps`` / ``receiving_grasps``: :class:`GraspSet` or
    (poses (N, 4, 4) T_part_tcp, widths (N,) m, scores (N,)); the receiving grasps default to
    the giving ones. ``giving_arm``: "right" or "left".

    Keyword options: ``giving_indices`` / ``receiving_indices``: the grasps to try (indices,
    default all), e.g. the giving grasps that pick the part from the table and the receiving
    grasps the assembly can use; ``point`` (3,) m (default :data:`DEFAULT_HANDOVER_POINT`),
    ``level`` / ``spins``: the candidates (:func:`handover_candidates`); ``seed``;
    ``termination`` (:class:`dualasm.Termination`) and/or ``time_budget`` (s): the search
    ends with ``Status.timeout`` / ``.cancelled`` and the solutions so far; Ctrl-C raises
    KeyboardInterrupt; ``max_solutions`` (default 10): stop at the first that many solutions in
    search order (candidates in order; within one, the giving then the receiving grasps in
    the order given, best first for a GraspSet) and return them best score first (0 = all:
    every feasible pair at every candidate, minutes with a thousand grasps a side);
    ``approach_distance`` (m, default 0.06) and ``open_width`` (m, default the hand's
    maximum) of the receiving pre-grasp; ``symmetry_margin`` (m): the right TCP at
    most this far left of the left one; ``ik_max_attempts``; ``symmetry_filter``;
    ``approach_line``: the receiving arm's straight approach must stay in one IK branch;
    ``release_opening`` (m): the hands must also clear each other with the giving jaw opened
    that much (it lets go); ``retreat_distance`` (m, default 0.05, the cycle's; 0 = none):
    the giving arm's straight retreat back along its TCP -z after it lets go must stay in one
    IK branch; ``reasons``: record why each stage rejects.

    Deterministic for a seed. Empty grasp lists give an infeasible result with its funnel,
    not an exception; bad arguments raise :class:`dualasm.InputError` naming the argument.
    """
    from .world import World

    if isinstance(where, World):
        if not isinstance(part, str) or part not in where.meshes:
            raise _core.InputError(
                f"part must name one of the world's parts {sorted(where.meshes)}, got {part!r}"
            )
        mesh = where.meshes[part]
        robot = where.robot
        hand = where.hand if hand is None else hand
        table = where.table if table is None else table
    elif isinstance(where, Robot):
        robot, mesh = where, part
    else:
        raise _core.InputError(
            f"where must be a dualasm.World or a dualasm.Robot, got {type(where).__name__}"
        )
    hand = Hand.robotiq_2f85() if hand is None else as_hand(hand)
    engine = _engine(robot, mesh, hand, table, allowed)
    return engine.search(giving_grasps, receiving_grasps, giving_arm, **options)
