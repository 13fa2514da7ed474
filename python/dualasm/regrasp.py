"""Regrasping (issue 16): when no direct plan exists, a part changes its grasp on the way.

Place-and-regrasp (``[regrasp] allow = ["place"]``): one arm picks part P from where it lies
(a grasp clear of the table with IK there), puts it down in another stable placement at a
free spot of the table (the same grasp, clear of the table and reachable there too),
releases it, backs off and goes home: the *transfer prefix*. The direct pipeline (search,
motion, verify) then runs on the world with P at its new pose, and the prefix is prepended
to its trajectory. An option (placement × spot) is planned only when a transfer grasp
exists for it (hand-only checks and IK, no motion), so options that cannot be reached cost
little; the direct pipeline runs at most once per placement.

The prefix's segments (:class:`dualasm.plan.SegmentName`): regrasp_to_pregrasp (12-D plan),
regrasp_approach (line down the approach axis), regrasp_close, regrasp_lift (line up, P
held; P may touch the table), regrasp_to_preplace (12-D plan, P held), regrasp_place_down
(line; P may touch the table), regrasp_release, regrasp_retreat (line back along the TCP
-z), regrasp_to_home (12-D plan). Each is planned with the C++ building blocks (the 12-D
motion planner, the straight-line planner, TOPP-RA timing checked against the segment's
validator) and the segments join as in the assembly motion: consecutive ones share their
boundary sample, at rest.

The second kind, ``"handover"`` (:mod:`dualasm.regrasp_handover`: one arm hands the part to
the other in the air), plugs in through :data:`PLANNERS` (kind -> planner with the signature
of :func:`plan_place_regrasp`); :func:`plan_regrasp` plans each of the task's kinds in its
``[regrasp] allow`` order (each up to its first option that plans) and takes the plan with
the fewest regrasps, then the shortest trajectory. Its :attr:`Plan.regrasps` entries carry
their own ``kind``.
Frames: world = robot base (WAIST); metres, radians, seconds.
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass, field

import numpy as np

from ._core import InputError, Termination
from .plan import FunnelStage, Plan, Segment, SegmentName, Status, Trajectory
from .robot import ARMS

#: The regrasp kinds planned here; :data:`PLANNERS` maps each kind to its planner.
KINDS = ("place", "handover")
#: m, how far the part is lifted after the pick and the pre-place pose lies above the put-down.
LIFT_HEIGHT = 0.05
#: m, the pre-grasp distance along the TCP -z (the assembly search's approach distance).
APPROACH_DISTANCE = 0.06
#: m, how far the hand backs off along its TCP -z after releasing the part.
RETREAT_DISTANCE = 0.05
#: m, offsets of the put-down spots from where the part lies (tried in order).
SPOT_OFFSETS = ((0.0, 0.0), (0.06, 0.0), (-0.06, 0.0), (0.0, -0.08), (0.0, 0.08))
#: (x offset from where the part lies, y) m of the spots in the robot's middle a part is moved
#: to in the placement it lies in (tried in order).
MIDDLE_SPOTS = ((0.0, 0.0), (0.0, 0.06), (0.0, -0.06), (0.08, 0.0), (-0.08, 0.0))
#: Most transfer grasps whose motion is tried per option.
MAX_TRANSFER_GRASPS = 6
#: Stable placements considered per part (the current one is skipped).
PLACEMENT_LIMIT = 6
#: Prefix segments in order, with what the hand holds and which contacts are intended.
PREFIX = (
    SegmentName.REGRASP_TO_PREGRASP,
    SegmentName.REGRASP_APPROACH,
    SegmentName.REGRASP_CLOSE,
    SegmentName.REGRASP_LIFT,
    SegmentName.REGRASP_TO_PREPLACE,
    SegmentName.REGRASP_PLACE_DOWN,
    SegmentName.REGRASP_RELEASE,
    SegmentName.REGRASP_RETREAT,
    SegmentName.REGRASP_TO_HOME,
)
#: Prefix segments in which the held part may touch the table (it leaves / reaches it).
TABLE_CONTACT = (
    SegmentName.REGRASP_CLOSE,
    SegmentName.REGRASP_LIFT,
    SegmentName.REGRASP_PLACE_DOWN,
    SegmentName.REGRASP_RELEASE,
)


@dataclass
class RegraspOption:
    """One way to regrasp ``part``: ``kind`` "place", put down in stable ``placement``
    (index, probability) at ``xy`` (m, its centre of mass), resting at ``T_world_part``
    (4, 4); ``T_world_part_from`` (4, 4) where it lies before; ``turned``: in another
    placement than before (else only moved)."""

    kind: str
    part: str
    placement: int
    probability: float
    xy: tuple[float, float]
    T_world_part: np.ndarray
    T_world_part_from: np.ndarray
    turned: bool = True
    #: turned by the least rotation from where it lies (tipped over about a horizontal
    #: axis), not at the placement's own heading about the vertical
    tipped: bool = False

    @property
    def name(self) -> str:
        how = "turned to placement" if self.turned else "moved in placement"
        how = "tipped over to placement" if self.tipped else how
        return (
            f"{self.kind} {self.part} {how} {self.placement} (p = {self.probability:.2f}) "
            f"at [{self.xy[0]:.3f}, {self.xy[1]:.3f}] m"
        )


@dataclass
class TransferGrasp:
    """A grasp ``arm`` can pick the part with where it lies and put it down with:
    ``T_part_tcp`` (4, 4), closed jaw ``width`` (m), and the arm's joints (6,) rad at the
    pre-grasp / grasp of the pick (``q_pre_pick``, ``q_pick``) and of the put-down."""

    arm: str
    index: int  # in the part's grasp set
    T_part_tcp: np.ndarray
    width: float
    q_pre_pick: np.ndarray
    q_pick: np.ndarray
    q_pre_put: np.ndarray
    q_put: np.ndarray


@dataclass
class Transfer:
    """The planned prefix: ``status``, its :class:`Trajectory` (None unless solved), the
    segment that failed and why."""

    status: Status
    trajectory: Trajectory | None = None
    failed_segment: SegmentName | None = None
    message: str = ""
    planning_time: float = 0.0
    grasp: TransferGrasp | None = None
    segments: list = field(default_factory=list)


# ----------------------------------------------------------------------------- options
def place_options(world, part: str, other: str, origin=None) -> list[RegraspOption]:
    """The put-down options of ``part``, in the order they are tried (``origin``: the
    (x, y) m the spots are offset from, default the part's centre of mass where it lies; a
    second regrasp passes the first's, so its put-down spots are the first one's):

    - each stable placement but the one it lies in, most probable first, at the first of
      :data:`SPOT_OFFSETS` from where it lies whose pose is on the table and clear of
      ``other`` (:meth:`World.check_placement`): the part turned over;
    - then the placement it lies in, as it lies, moved to the first free spot of
      :data:`MIDDLE_SPOTS` (x as it lies, y on the robot's middle): within both arms' reach,
      so that the other arm can take it (a hand-over through the table);
    - then each turned placement again, *tipped over*: turned about the vertical through its
      centre of mass so that it is reached by the least rotation from where it lies (a hand
      turning the part about its closing axis puts it down so; the placement's own heading
      may need a grasp no hand has at both ends). Last, so that a task that plans with the
      options before plans as it did.
    """
    from .placement import stable_placements

    T_from = np.asarray(world.T_world_part[part], float)
    down_now = T_from[:3, :3].T @ np.array([0.0, 0.0, -1.0])  # the table's normal, part frame
    com = T_from[:3, :3] @ world.parts[part].center_mass + T_from[:3, 3]
    at = com[:2] if origin is None else np.asarray(origin, float)  # the spots' origin
    out, same, tipped = [], None, []
    for p in stable_placements(
        world.meshes[part], center_mass=world.parts[part].center_mass, limit=PLACEMENT_LIMIT
    ):
        down = p.T_table_part[:3, :3].T @ np.array([0.0, 0.0, -1.0])
        if float(down @ down_now) > math.cos(1e-3):
            same = same or p  # the placement it lies in (up to a turn about the vertical)
            continue
        for dx, dy in SPOT_OFFSETS:
            xy = (float(at[0] + dx), float(at[1] + dy))
            T = p.at(xy[0], xy[1], world.table.height)
            if _free(world, part, T):
                out.append(RegraspOption("place", part, p.index, p.probability, xy, T, T_from))
                break
        for dx, dy in SPOT_OFFSETS:
            xy = (float(at[0] + dx), float(at[1] + dy))
            T = _tipped(p.at(xy[0], xy[1], world.table.height), T_from, world.parts[part])
            if T is not None and _free(world, part, T):
                tipped.append(
                    RegraspOption("place", part, p.index, p.probability, xy, T, T_from, tipped=True)
                )
                break
    if same is not None:
        for dx, y in MIDDLE_SPOTS:
            xy = (float(at[0] + dx), float(y))
            if np.hypot(xy[0] - com[0], xy[1] - com[1]) < 0.02:
                continue  # where it lies already
            T = T_from.copy()
            T[:2, 3] += (xy[0] - com[0], xy[1] - com[1])
            if _free(world, part, T):
                out.append(
                    RegraspOption(
                        "place", part, same.index, same.probability, xy, T, T_from, turned=False
                    )
                )
                break
    return out + tipped


def _tipped(T_place: np.ndarray, T_from: np.ndarray, part) -> np.ndarray | None:
    """``T_place`` (4, 4, a stable placement with its centre of mass above a spot) turned
    about the vertical through its centre of mass so that it is reached from ``T_from`` by
    the least rotation (a tip over a horizontal axis: the put-down a hand turning the part
    about its closing axis makes); None when that is the placement's own heading already or
    the turn is a flip (180 degrees: no least rotation)."""
    down_world = T_from[:3, :3] @ _down(T_place)  # where the new bottom points as it lies
    z = np.array([0.0, 0.0, -1.0])
    axis = np.cross(down_world, z)
    s, c = float(np.linalg.norm(axis)), float(down_world @ z)
    if s < 1e-6:
        return None
    k = axis / s
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    R = np.eye(3) + s * K + (1 - c) * K @ K  # Rodrigues: down_world onto -z
    R_new = R @ T_from[:3, :3]
    yaw = R_new @ T_place[:3, :3].T  # a turn about the vertical (both put the bottom down)
    if abs(math.atan2(yaw[1, 0], yaw[0, 0])) < 1e-3:
        return None
    com = T_place[:3, :3] @ part.center_mass + T_place[:3, 3]
    T = np.eye(4)
    T[:3, :3] = R_new
    T[:3, 3] = com + yaw @ (T_place[:3, 3] - com)
    return T


def _free(world, part: str, T_world_part: np.ndarray) -> bool:
    """``part`` at ``T_world_part`` rests on the table, clear of the other part."""
    from .task import TaskError

    moved = dataclasses.replace(world, T_world_part={**world.T_world_part, part: T_world_part})
    try:
        moved.check_placement()
    except TaskError:
        return False
    return True


def transfer_grasps(
    world, grasp_set, option: RegraspOption, other: str, arms=ARMS, limit: int = MAX_TRANSFER_GRASPS
) -> tuple[list[TransferGrasp], dict]:
    """The grasps of ``grasp_set`` (best first) that pick ``option.part`` where it lies and
    put it down at ``option.T_world_part``: the open hand at the grasp and pre-grasp
    (:data:`APPROACH_DISTANCE` back along the TCP -z) clear of the table and the ``other``
    part at both poses, IK for ``arm`` at all four. At most ``limit``, arms in ``arms``
    order per grasp. Returns (grasps, reasons: why the others were dropped, counts)."""
    robot, hand = world.robot, world.hand
    scene = world.scene()
    poses = np.asarray(grasp_set.poses, float)
    back = np.eye(4)
    back[2, 3] = -APPROACH_DISTANCE
    reasons = {"hand hits the table or the other part": 0, "out of reach (no IK)": 0}
    if len(poses) == 0:
        return [], reasons
    T_pick = option.T_world_part_from @ poses
    T_put = option.T_world_part @ poses
    hits = np.zeros(len(poses), bool)
    for T in (T_pick, T_pick @ back, T_put, T_put @ back):
        for arm in ARMS:
            hits |= scene.check_hand(hand.max_width, T, ["table", other], arm=arm)
    reasons["hand hits the table or the other part"] = int(hits.sum())
    out: list[TransferGrasp] = []
    for i in np.flatnonzero(~hits):
        for arm in arms:
            q_pre_pick = robot.ik(arm, T_pick[i] @ back)
            q_pick = None if q_pre_pick is None else robot.ik(arm, T_pick[i], q_pre_pick)
            q_pre_put = None if q_pick is None else robot.ik(arm, T_put[i] @ back, q_pick)
            q_put = None if q_pre_put is None else robot.ik(arm, T_put[i], q_pre_put)
            if q_put is None:
                reasons["out of reach (no IK)"] += 1
                continue
            out.append(
                TransferGrasp(
                    arm,
                    int(i),
                    poses[i],
                    float(grasp_set.widths[i]),
                    q_pre_pick,
                    q_pick,
                    q_pre_put,
                    q_put,
                )
            )
            break
        if len(out) >= limit:
            break
    return out, {k: v for k, v in reasons.items() if v}


def arms_nearest(world, T_world_part: np.ndarray) -> tuple[str, str]:
    """Both arms, the one whose shoulder is nearer the part first."""
    d = {
        a: float(np.linalg.norm(T_world_part[:3, 3] - world.robot.ik_solver(a).shoulder))
        for a in ARMS
    }
    return tuple(sorted(ARMS, key=lambda a: d[a]))


# ----------------------------------------------------------------------------- the prefix
@dataclass
class TransferSettings:
    """The prefix's motion settings (the task's planner and the assembly motion's)."""

    planner: str = "rrtconnect"
    seed: int = 0
    range: float = 0.0
    goal_bias: float = 0.3
    shortcut_attempts: int = 500
    segment_time_budget: float = 5.0  # s per 12-D segment
    resolution: float = 0.005  # rad, as the pipeline's motion
    acceleration_limit: float = 2.0  # rad/s²
    dt: float = 0.01  # s
    gripper_time: float = 0.5  # s


class _Sequence:
    """The prefix's segments in order, each timed from rest to rest (as the C++ assembly
    motion's ``Sequence``): every step returns False once a segment failed (``failed``,
    ``status``, ``message`` then say which and why). Arm ``k`` moves; the other rests."""

    def __init__(self, robot, settings: TransferSettings, termination, k: int):
        self.robot, self.settings, self.termination, self.k = robot, settings, termination, k
        self.pieces: list[tuple[SegmentName, Trajectory, bool]] = []  # (name, timing, held)
        self.plans = 0
        self.failed: SegmentName | None = None
        self.status, self.message = Status.success, ""

    def last_q(self) -> np.ndarray:
        return self.pieces[-1][1].q[-1].copy()

    def tcp_goal(self, T_arm: np.ndarray) -> np.ndarray:
        """(2, 4, 4) TCP goals from the last q: the moving arm's at ``T_arm``."""
        from .motion import tcp_poses

        T = tcp_poses(self.robot, self.last_q())
        T[self.k] = T_arm
        return T

    def _stopped(self, name) -> bool:
        t = self.termination
        if t is not None and t.should_stop():
            return self._fail(name, t.reason, f"{t.reason.label} before '{name}'")
        return False

    def _fail(self, name, status, message) -> bool:
        self.failed, self.status, self.message = name, getattr(Status, status.label), message
        return False

    def _timed(self, name, path, validator, widths, holding: bool) -> bool:
        from .timing import time_parameterize

        s = self.settings
        tr = time_parameterize(self.robot, path, acceleration_limit=s.acceleration_limit,
                               dt=s.dt, validator=validator, resolution=s.resolution)  # fmt: skip
        tr.gripper_widths = np.repeat(widths[None], len(tr.times), axis=0)
        self.pieces.append((name, tr, holding))
        return True

    def plan(self, name, a, b, scene, held, widths, allowed=()) -> bool:
        """A 12-D plan from ``a`` to ``b``; the k-th such segment plans with seed + k.
        ``allowed``: body pairs whose contact is intended (a placed part on the table)."""
        from .motion import as_validator, plan_motion

        if self._stopped(name):
            return False
        s, t = self.settings, self.termination
        budget = Termination(s.segment_time_budget) if t is None else t.within(
            s.segment_time_budget)  # fmt: skip
        v = as_validator(scene, held, jaw_width=tuple(widths), allowed=allowed)
        r = plan_motion(self.robot, v, a, b, planner=s.planner, termination=budget,
                        seed=s.seed + self.plans, range=s.range, goal_bias=s.goal_bias,
                        resolution=s.resolution,
                        shortcut_attempts=s.shortcut_attempts)  # fmt: skip
        self.plans += 1
        if r.status != Status.success:
            return self._fail(name, r.status, r.message or str(r.status))
        return self._timed(name, np.asarray(r.path), v, widths, bool(held))

    def line(self, name, T_goal, scene, held, widths, allowed=()) -> bool:
        """Straight TCP lines from the last q to ``T_goal`` (2, 4, 4)."""
        from .motion import as_validator, plan_straight_line

        if self._stopped(name):
            return False
        r = plan_straight_line(self.robot, scene, self.last_q(), T_goal, held=held,
                               jaw_width=tuple(widths), allowed=allowed,
                               resolution=self.settings.resolution,
                               termination=self.termination)  # fmt: skip
        if r.status != Status.success:
            return self._fail(name, r.status, r.message or str(r.status))
        v = as_validator(scene, held, jaw_width=tuple(widths), allowed=allowed)
        return self._timed(name, np.asarray(r.path), v, widths, bool(held))

    def gripper(self, name, w_from, w_to, holding: bool) -> bool:
        """The jaws move from ``w_from`` to ``w_to`` (2,) m, the arms at rest."""
        s = self.settings
        n = max(2, int(math.ceil(s.gripper_time / s.dt)) + 1)
        t = np.linspace(0.0, s.gripper_time, n)
        q = np.repeat(self.last_q()[None], n, axis=0)
        w = w_from + (w_to - w_from) * (t / s.gripper_time)[:, None]
        z = np.zeros((n, 12))
        self.pieces.append((name, Trajectory(t, q, w, qd=z, qdd=z), holding))
        return True


def plan_transfer(
    world,
    moved_world,
    option: RegraspOption,
    g: TransferGrasp,
    settings: TransferSettings,
    termination=None,
) -> Transfer:
    """The transfer prefix of ``option`` with grasp ``g``: from the robot's home pose (the
    other arm staying there) back to it, the part left at ``option.T_world_part``.
    ``world``: the part where it lies; ``moved_world``: where it is put down. The held part
    may touch the table in regrasp_lift and regrasp_place_down."""
    t0 = time.perf_counter()
    robot = world.robot
    k = ARMS.index(g.arm)
    q_home = np.asarray(robot.initial_pose, float)
    open_w = np.full(2, world.hand.max_width)
    closed_w = open_w.copy()
    closed_w[k] = g.width
    held = {g.arm: (option.part, np.linalg.inv(g.T_part_tcp))}
    before, after = world.scene(), moved_world.scene()
    table = [(option.part, "table")]

    def q12(q6):
        q = q_home.copy()
        q[6 * k : 6 * k + 6] = q6
        return q

    T_put = option.T_world_part @ g.T_part_tcp
    seq = _Sequence(robot, settings, termination, k)
    S = SegmentName
    ok = (
        seq.plan(S.REGRASP_TO_PREGRASP, q_home, q12(g.q_pre_pick), before, {}, open_w)
        and seq.line(S.REGRASP_APPROACH, seq.tcp_goal(option.T_world_part_from @ g.T_part_tcp),
                     before, {}, open_w)
        and seq.gripper(S.REGRASP_CLOSE, open_w, closed_w, True)
        and seq.line(S.REGRASP_LIFT, seq.tcp_goal(_raised(robot, seq.last_q(), k, LIFT_HEIGHT)),
                     before, held, closed_w, table)
        and seq.plan(S.REGRASP_TO_PREPLACE, seq.last_q(), q12(g.q_pre_put), before, held,
                     closed_w)
        and seq.line(S.REGRASP_PLACE_DOWN, seq.tcp_goal(T_put), before, held, closed_w, table)
        and seq.gripper(S.REGRASP_RELEASE, closed_w, open_w, False)
        and seq.line(S.REGRASP_RETREAT, _backed_off(robot, seq.last_q(), k, RETREAT_DISTANCE),
                     after, {}, open_w)
        and seq.plan(S.REGRASP_TO_HOME, seq.last_q(), q_home, after, {}, open_w)
    )  # fmt: skip
    names = [n for n, _, _ in seq.pieces]
    if not ok:
        return Transfer(seq.status, None, seq.failed, seq.message, time.perf_counter() - t0, g,
                        names)  # fmt: skip
    traj = join(seq.pieces, k)
    return Transfer(Status.success, traj, None, "", time.perf_counter() - t0, g, names)


def _raised(robot, q, k: int, dz: float) -> np.ndarray:
    """Arm ``k``'s TCP pose (4, 4) at q, ``dz`` m higher."""
    from .motion import tcp_poses

    T = tcp_poses(robot, q)[k]
    T[2, 3] += dz
    return T


def _backed_off(robot, q, k: int, d: float) -> np.ndarray:
    """Both TCP poses at q, arm ``k``'s moved ``d`` m back along its own -z."""
    from .motion import tcp_poses

    T = tcp_poses(robot, q)
    T[k, :3, 3] -= d * T[k, :3, 2]
    return T


def join(pieces, k: int) -> Trajectory:
    """Timed pieces (name, Trajectory from t = 0, held) one after the other: consecutive ones
    share their boundary sample (which belongs to the earlier one for ``attached``), as the
    assembly motion joins its segments; arm ``k`` holds the part in the held pieces."""
    times, q, w, qd, qdd, att, segs = [], [], [], [], [], [], []
    t_end, start = 0.0, 0
    for n, (name, tr, holding) in enumerate(pieces):
        skip = 1 if n > 0 else 0
        m = len(tr.times)
        times.append(tr.times[skip:] + t_end)
        q.append(tr.q[skip:])
        w.append(tr.gripper_widths[skip:])
        qd.append(np.zeros((m - skip, 12)) if tr.qd is None else tr.qd[skip:])
        qdd.append(np.zeros((m - skip, 12)) if tr.qdd is None else tr.qdd[skip:])
        a = np.zeros((m - skip, 2), bool)
        if isinstance(holding, tuple):  # (right, left): which hands hold (a handover)
            a[:] = holding
        else:
            a[:, k] = holding
        att.append(a)
        end = start + m - 1
        segs.append(Segment(name, start, end))
        start, t_end = end, float(times[-1][-1])
    return Trajectory(
        np.concatenate(times),
        np.vstack(q),
        np.vstack(w),
        segs,
        np.vstack(att),
        np.vstack(qd),
        np.vstack(qdd),
    )


def prepend(prefix: Trajectory, direct: Trajectory) -> Trajectory:
    """``prefix`` then ``direct`` (which starts where the prefix ends, both at rest): the
    direct samples after its first follow, its segments shifted to share the boundary."""
    off = len(prefix.times) - 1
    t0 = float(prefix.times[-1]) - float(direct.times[0])

    def cat(a, b, n):
        a = np.zeros((len(prefix.times), n)) if a is None else a
        b = np.zeros((len(direct.times), n)) if b is None else b
        return np.vstack([a, b[1:]])

    segs = list(prefix.segments) + [
        Segment(s.name, s.start + off, s.end + off) for s in direct.segments
    ]
    return Trajectory(
        np.concatenate([prefix.times, direct.times[1:] + t0]),
        np.vstack([prefix.q, direct.q[1:]]),
        np.vstack([prefix.gripper_widths, direct.gripper_widths[1:]]),
        segs,
        np.vstack([prefix.attached, direct.attached[1:]]),
        cat(prefix.qd, direct.qd, 12),
        cat(prefix.qdd, direct.qdd, 12),
    )


def record(option: RegraspOption, transfer: Transfer, n_options: int) -> dict:
    """plan.json's entry for a place-and-regrasp (see :attr:`Plan.regrasps`)."""
    g = transfer.grasp
    end = len(transfer.trajectory.times) - 1
    return {
        "kind": option.kind,
        "part": option.part,
        "arm": g.arm,
        "grasp": {
            "T_part_tcp": np.asarray(g.T_part_tcp, float),
            "width": float(g.width),
            "index": int(g.index),
        },
        "T_world_part_from": np.asarray(option.T_world_part_from, float),
        "T_world_part": np.asarray(option.T_world_part, float),
        "placement": {"index": int(option.placement), "probability": float(option.probability)},
        "xy": [float(option.xy[0]), float(option.xy[1])],
        "turned": bool(option.turned),
        "samples": [0, int(end)],
        "options": int(n_options),
    }


# ----------------------------------------------------------------------------- the search
def plan_place_regrasp(
    task, world, grasp_sets, direct: Plan, progress, max_motion_attempts, termination,
    finals=None,
) -> Plan:  # fmt: skip
    """After ``direct`` came out infeasible: try place-and-regrasp of each part (the base
    part first), each placement option in turn (see the module doc). Returns the first plan
    that succeeds and verifies, else ``direct`` with a funnel stage and message saying which
    options were tried and why each failed. Never raises for an infeasible option.
    ``finals``: a dict the direct pipeline's results per final pose are kept in (shared with
    :func:`plan_place_twice` by :func:`plan_regrasp`)."""
    t0 = time.perf_counter()
    a = task.assembly
    progress.start(
        "regrasp", f"direct plan infeasible ({direct.message}); trying place-and-regrasp"
    )
    tried: list[tuple[str, str]] = []  # (option, why it failed)
    n_options = 0
    settings = TransferSettings(
        planner=task.planner.name,
        seed=task.seed,
        range=task.planner.range,
        goal_bias=task.planner.goal_bias,
        shortcut_attempts=task.planner.shortcut_attempts,
        segment_time_budget=task.planner.time_budget,
    )
    stopped = None
    first, at_table = _blamed(task, direct)
    order = [(a.base, a.other), (a.other, a.base)]
    order.sort(key=lambda po: po[0] != first)
    for part, other in order:
        if part in world.fixtured:
            continue
        options = place_options(world, part, other)
        if at_table and part == first:  # out of reach where it lies: move it first
            options.sort(key=lambda o: o.turned)
        n_options += len(options)
        for option in options:
            if termination.should_stop():
                stopped = termination.reason
                break
            why, plan, transfer = _try_option(
                task,
                world,
                grasp_sets,
                direct,
                option,
                other,
                settings,
                progress,
                max_motion_attempts,
                termination,
                finals,
            )
            if plan is not None:
                plan.regrasps = [record(option, transfer, n_options)]
                _funnel(task, plan, direct, tried, n_options, ok=True)
                plan.timings["regrasp"] = progress.done(
                    "regrasp",
                    f"planned with {option.name} ({len(tried)} other option(s) failed before)",
                )
                return plan
            tried.append((option.name, why))
            if why.startswith(("timeout", "cancelled")):
                stopped = termination.reason if termination.should_stop() else None
        if stopped is not None:
            break
    return _none_planned(task, direct, tried, n_options, stopped, progress, t0, kind="place",
                         what="place-and-regrasp", empty="no other stable placement on the table",
                         unit="option", timing="regrasp")  # fmt: skip


# ----------------------------------------------------------------------------- two regrasps
def plan_place_twice(
    task, world, grasp_sets, direct: Plan, progress, max_motion_attempts, termination,
    finals=None,
) -> Plan:  # fmt: skip
    """Two place-and-regrasps of one part in a row (``max_regrasps >= 2``; :func:`plan_regrasp`
    calls it only once no one-regrasp plan exists): the part turned into placement I, then
    from there into placement F, and the direct pipeline run with it in F. The classic case:
    a part whose needed face is on the table is turned over by two 90-degree turns (a
    180-degree turn in one put-down has no grasp clear of the table at both ends).

    Sequences are tried part by part (the blamed part first), first put-downs in
    :func:`place_options` order, second ones from there (:func:`place_options` with its spots
    about the first put-down's origin, so the final poses are the one-regrasp options' own)
    skipping those that put the part back in the placement it lay in; per sequence the cheap
    checks first (transfer grasps of both put-downs: hand-only checks and IK), then the
    direct pipeline in F (once per final pose), then the two transfer motions (the first's
    planned once per first put-down) and verify. Returns the first plan that verifies (two
    :attr:`Plan.regrasps` entries), else ``direct`` with a funnel stage ``regrasp place,
    place`` and message saying which sequences were tried and why each failed."""
    t0 = time.perf_counter()
    a = task.assembly
    progress.start("regrasp", "no plan with one regrasp; trying two place-and-regrasps")
    settings = _settings(task)
    tried: list[tuple[str, str]] = []
    n_seq, stopped = 0, None
    finals = {} if finals is None else finals  # final pose -> (why, direct plan)
    first, _ = _blamed(task, direct)
    order = sorted([(a.base, a.other), (a.other, a.base)], key=lambda po: po[0] != first)
    for part, other in order:
        if part in world.fixtured or stopped is not None:
            continue
        T0 = np.asarray(world.T_world_part[part], float)
        com0 = T0[:3, :3] @ world.parts[part].center_mass + T0[:3, 3]
        down0 = T0[:3, :3].T @ np.array([0.0, 0.0, -1.0])
        for o1 in sorted(place_options(world, part, other), key=lambda o: not o.turned):
            if termination.should_stop():
                stopped = termination.reason
                break
            arms = arms_nearest(world, o1.T_world_part_from)
            g1s, dropped = transfer_grasps(world, grasp_sets[part], o1, other, arms=arms)
            if not g1s:
                tried.append((f"{o1.name}, then any", _no_grasp(dropped)))
                n_seq += 1
                continue
            w1 = _moved(world, part, o1.T_world_part)
            seconds = [o for o in place_options(w1, part, other, origin=com0[:2])
                       if float(_down(o.T_world_part) @ down0) < math.cos(1e-3)]  # fmt: skip
            seconds.sort(key=lambda o: not o.turned)
            n_seq += len(seconds)
            tr1: Transfer | None = None  # the first put-down's motion, planned once
            for o2 in seconds:
                if termination.should_stop():
                    stopped = termination.reason
                    break
                name = f"{o1.name}, then {o2.name.removeprefix('place ' + part + ' ')}"
                arms = arms_nearest(w1, o2.T_world_part_from)
                g2s, dropped = transfer_grasps(w1, grasp_sets[part], o2, other, arms=arms)
                if not g2s:
                    tried.append((name, "second put-down: " + _no_grasp(dropped)))
                    continue
                why, plan = _direct_at(task, world, grasp_sets, direct, part, o2.T_world_part,
                                       progress, max_motion_attempts, termination,
                                       finals)  # fmt: skip
                if plan is None:
                    tried.append((name, why))
                    continue
                if tr1 is None or tr1.status != Status.success:
                    tr1 = _first_transfer(world, w1, o1, g1s, settings, termination)
                if tr1.status != Status.success:
                    tried.append((name, f"first put-down: no transfer motion ({tr1.message})"))
                    break  # the same for every second put-down
                whole, why = _two_transfers(world, w1, plan, o1, tr1, o2, g2s, settings,
                                            termination)  # fmt: skip
                if whole is None:
                    tried.append((name, why))
                    continue
                whole.regrasps[0]["options"] = whole.regrasps[1]["options"] = n_seq
                _funnel(task, whole, direct, tried, n_seq, ok=True, kind="place, place")
                whole.timings = dict(whole.timings)
                whole.timings["regrasp"] = progress.done(
                    "regrasp", f"planned with {name} ({len(tried)} other sequence(s) failed)"
                )
                return whole
    return _none_planned(task, direct, tried, n_seq, stopped, progress, t0, kind="place, place",
                         what="two place-and-regrasps", empty="no sequence of two put-downs",
                         unit="sequence", timing="regrasp place, place")  # fmt: skip


def _none_planned(task, direct: Plan, tried, n: int, stopped, progress, t0: float, *, kind: str,
                  what: str, empty: str, unit: str, timing: str) -> Plan:  # fmt: skip
    """The direct plan, when no option of ``kind`` planned: the funnel's regrasp stage, the
    status of a termination that fired (``stopped``), every option's failure in the message
    (``empty`` when there was none to try) and the stage's time."""
    _funnel(task, direct, direct, tried, n, ok=False, kind=kind)
    if stopped is not None:
        direct.status = getattr(Status, stopped.label)
    detail = "; ".join(f"{o}: {w}" for o, w in tried) or empty
    direct.message = f"{direct.message}; {what}: {detail}"
    direct.timings[timing] = progress.done(
        "regrasp", f"none of {len(tried)} {unit}(s) planned", seconds=time.perf_counter() - t0
    )
    return direct


def _settings(task) -> TransferSettings:
    """The transfer prefix's motion settings from the task's planner."""
    return TransferSettings(
        planner=task.planner.name,
        seed=task.seed,
        range=task.planner.range,
        goal_bias=task.planner.goal_bias,
        shortcut_attempts=task.planner.shortcut_attempts,
        segment_time_budget=task.planner.time_budget,
    )


def _down(T_world_part: np.ndarray) -> np.ndarray:
    """The table's normal into the table (world -z) in the part's frame."""
    return np.asarray(T_world_part, float)[:3, :3].T @ np.array([0.0, 0.0, -1.0])


def _moved(world, part: str, T_world_part: np.ndarray):
    """``world`` with ``part`` at ``T_world_part``."""
    return dataclasses.replace(world, T_world_part={**world.T_world_part, part: T_world_part})


def _no_grasp(dropped: dict) -> str:
    return ("no grasp picks it where it lies and puts it down there ("
            + ", ".join(f"{v} {k}" for k, v in dropped.items()) + ")")  # fmt: skip


def _direct_at(task, world, grasp_sets, direct, part, T_world_part, progress,
               max_motion_attempts, termination,
               finals=None) -> tuple[str, Plan | None]:  # fmt: skip
    """The direct pipeline (search, motion) with ``part`` at ``T_world_part``: ("", plan)
    if it planned, else (why, None). ``finals``: a dict keeping each final pose's planned or
    infeasible result (not one stopped by the termination), so that a final pose reached by
    several sequences, or by one regrasp and by two, is planned once."""
    key = (part, tuple(np.round(np.asarray(T_world_part, float), 6).ravel()))
    if finals is not None and key in finals:
        return finals[key]
    why, plan = _plan_direct_at(task, world, grasp_sets, direct, part, T_world_part, progress,
                                max_motion_attempts, termination)  # fmt: skip
    if finals is not None and not why.startswith(("timeout", "cancelled")):
        finals[key] = (why, plan)
    return why, plan


def _plan_direct_at(task, world, grasp_sets, direct, part, T_world_part, progress,
                    max_motion_attempts, termination) -> tuple[str, Plan | None]:  # fmt: skip
    """:func:`_direct_at` without the cache."""
    from . import pipeline

    moved = _moved(world, part, T_world_part)
    plan = pipeline._base_plan(
        task, moved, direct.funnel[: _grasp_stages(task, direct)], direct.timings
    )
    plan.hand = direct.hand
    try:
        pipeline._plan_placed(
            task, moved, grasp_sets, plan, progress, max_motion_attempts, termination
        )
    except InputError as e:
        # A stage refusing what it was handed for this pose (seen: the motion's timing of a
        # degenerate path, "dt gives over 1e7 samples") ends this option, not the plan: the
        # task itself was valid, and the next option may plan.
        return f"error in the direct pipeline: {e}", None
    if not plan.ok:
        return f"{plan.status.label}: {plan.message}", None
    return "", plan


def _first_transfer(world, moved, option, grasps, settings, termination) -> Transfer:
    """The transfer prefix of ``option`` with the first of ``grasps`` whose motion plans
    (else the failure, its message naming each grasp's failed segment)."""
    failures = []
    for g in grasps:
        tr = plan_transfer(world, moved, option, g, settings, termination)
        if tr.status == Status.success:
            return tr
        failures.append(f"{g.arm} grasp {g.index}: '{tr.failed_segment}' {tr.status.label}")
        if tr.status in (Status.timeout, Status.cancelled) and termination.should_stop():
            break
    return Transfer(Status.infeasible, message="; ".join(failures))


def _two_transfers(world, w1, plan, o1, tr1, o2, grasps, settings, termination):
    """(the verified plan: ``tr1``'s prefix, the second put-down's, the direct ``plan``;
    None if none of ``grasps`` gives one, why)."""
    from . import pipeline

    w2 = _moved(w1, o2.part, o2.T_world_part)
    failures = []
    for g in grasps:
        tr2 = plan_transfer(w1, w2, o2, g, settings, termination)
        if tr2.status != Status.success:
            failures.append(f"{g.arm} grasp {g.index}: '{tr2.failed_segment}' {tr2.status.label}")
            if tr2.status in (Status.timeout, Status.cancelled) and termination.should_stop():
                break
            continue
        prefix = prepend(tr1.trajectory, tr2.trajectory)
        whole = dataclasses.replace(plan, trajectory=prepend(prefix, plan.trajectory))
        whole.parts = {n: dataclasses.replace(p) for n, p in plan.parts.items()}
        whole.parts[o1.part].T_world_part = np.asarray(o1.T_world_part_from, float)
        whole.world = world
        second = record(o2, tr2, 0)
        off = len(tr1.trajectory.times) - 1  # the prefixes share their boundary sample
        second["samples"] = [off, off + second["samples"][1]]
        whole.regrasps = [record(o1, tr1, 0), second]
        problems = pipeline.verify(whole, world.robot, hand=world.hand, world=world)
        if problems:
            failures.append(f"{g.arm} grasp {g.index}: verify: {problems[0]}")
            continue
        return whole, ""
    return None, "second put-down: no transfer motion (" + "; ".join(failures) + ")"


def _blamed(task, direct: Plan) -> tuple[str | None, bool]:
    """(the part whose arm's search stage let none through first, whether that stage is
    one at the table: the part is out of that arm's reach or blocked where it lies). With
    ``assembly.arm_for_base = "auto"`` (or no emptied stage) no part is blamed."""
    arms = {"right": "left", "left": "right"}
    if task.arm_for_base not in arms:
        return None, False
    part_of = {task.arm_for_base: task.assembly.base, arms[task.arm_for_base]: task.assembly.other}
    for s in direct.funnel:
        name, _, rest = s.stage.partition(" (")
        arm = rest.rstrip(")")
        if s.count == 0 and arm in part_of:
            return part_of[arm], name.startswith("table_")
    return None, False


def _try_option(
    task,
    world,
    grasp_sets,
    direct,
    option,
    other,
    settings,
    progress,
    max_motion_attempts,
    termination,
    finals=None,
):
    """(why it failed, None, None) or ("", the verified plan with its prefix, the
    :class:`Transfer`). ``finals``: the direct pipeline's results per final pose (see
    :func:`_direct_at`)."""
    from . import pipeline

    moved = dataclasses.replace(
        world, T_world_part={**world.T_world_part, option.part: option.T_world_part}
    )
    progress.start("option", option.name)
    grasps, dropped = transfer_grasps(
        world,
        grasp_sets[option.part],
        option,
        other,
        arms=arms_nearest(world, option.T_world_part_from),
    )
    if not grasps:
        why = (
            "no grasp picks it where it lies and puts it down there ("
            + ", ".join(f"{v} {k}" for k, v in dropped.items())
            + ")"
        )
        progress.done("option", why)
        return why, None, None
    why, plan = _direct_at(task, world, grasp_sets, direct, option.part, option.T_world_part,
                           progress, max_motion_attempts, termination, finals)  # fmt: skip
    if plan is None:
        progress.done("option", why)
        return why, None, None
    failures = []
    for g in grasps:
        tr = plan_transfer(world, moved, option, g, settings, termination)
        if tr.status != Status.success:
            failures.append(f"{g.arm} grasp {g.index}: '{tr.failed_segment}' {tr.status.label}")
            if tr.status in (Status.timeout, Status.cancelled) and termination.should_stop():
                break
            continue
        whole = dataclasses.replace(plan, trajectory=prepend(tr.trajectory, plan.trajectory))
        whole.parts = {n: dataclasses.replace(p) for n, p in plan.parts.items()}
        whole.parts[option.part].T_world_part = np.asarray(option.T_world_part_from, float)
        whole.world = world
        whole.regrasps = [record(option, tr, 0)]
        problems = pipeline.verify(whole, world.robot, hand=world.hand, world=world)
        if problems:
            failures.append(f"{g.arm} grasp {g.index}: verify: {problems[0]}")
            continue
        progress.done(
            "option",
            f"planned: {g.arm} arm, grasp {g.index}, transfer {tr.trajectory.duration:.2f} s",
        )
        return "", whole, tr
    why = "no transfer motion (" + "; ".join(failures) + ")"
    progress.done("option", why)
    return why, None, None


def _grasp_stages(task, p: Plan) -> int:
    """How many stages lead ``p``'s funnel with the parts' grasp sets ("grasps NAME")."""
    names = {f"grasps {task.assembly.base}", f"grasps {task.assembly.other}"}
    n = 0
    while n < len(p.funnel) and p.funnel[n].stage in names:
        n += 1
    return n


def _funnel(plan_task, plan: Plan, direct: Plan, tried, n_options: int, ok: bool,
            kind: str = "place") -> None:  # fmt: skip
    """The regrasp stage of the funnel (``regrasp KIND``): options tried, how many planned,
    why the others failed; on success the direct plan's failure leads it."""
    reasons: dict[str, int] = {}
    for name, why in tried:
        key = f"{name}: {why}"
        key = key if len(key) <= 200 else key[:197] + "..."
        reasons[key] = reasons.get(key, 0) + 1
    stage = FunnelStage(
        f"regrasp {kind} ({len(tried) + ok} of {n_options} "
        f"{'sequences' if ',' in kind else 'options'} tried)",
        int(ok),
        reasons,
    )
    if ok:
        at = _grasp_stages(plan_task, plan)
        plan.funnel.insert(at, FunnelStage("direct assembly", 0, {direct.message[:200]: 1}))
        plan.funnel.insert(at + 1, stage)
    else:
        plan.funnel.append(stage)


#: kind -> planner(task, world, grasp_sets, direct, progress, max_motion_attempts,
#: termination) -> Plan: the regrasp kinds :func:`plan_regrasp` can try. A kind the task
#: allows but no planner is registered for is reported in the funnel, not planned.
def _plan_handover(*args) -> Plan:
    """:func:`dualasm.regrasp_handover.plan_handover_regrasp` (imported on first use)."""
    from .regrasp_handover import plan_handover_regrasp

    return plan_handover_regrasp(*args)


#: Two-regrasp sequences (``max_regrasps >= 2``) -> the kinds they need in ``allow``; each
#: has its planner in :data:`PLANNERS` too, tried only when no one-regrasp kind planned.
SEQUENCES = {"place, place": ("place", "place")}

PLANNERS = {
    "place": plan_place_regrasp,
    "handover": _plan_handover,
    "place, place": plan_place_twice,
}


def plan_regrasp(task, world, grasp_sets, direct: Plan, progress, max_motion_attempts,
                 termination) -> Plan:  # fmt: skip
    """After ``direct`` came out infeasible: every kind of ``task.regrasp.allow``
    (:data:`PLANNERS`), in that order, each planning its options until its first that plans
    and verifies (at most one plan per kind: the cost is bounded by the number of kinds, not
    of options); of those that planned, the one with the fewest regrasps, then the shortest
    trajectory (ties: ``allow`` order). Returns it, with :attr:`Plan.regrasp_options` (each
    kind's outcome and trajectory duration) and a ``regrasp choice`` funnel stage; else the
    infeasible plan with every kind's funnel stage. When the plan's termination fires, the
    kinds not yet planned are skipped and the best of those that planned is returned.

    Breadth-first by the number of regrasps: with ``max_regrasps >= 2`` the two-regrasp
    sequences of :data:`SEQUENCES` whose kinds are allowed (``"place, place"``:
    :func:`plan_place_twice`) are planned only when no one-regrasp kind planned, so a
    one-regrasp plan is always taken before any two-regrasp one."""
    t0 = time.perf_counter()
    message = direct.message  # the direct plan's own failure (the planners extend it)
    planned: list[tuple[str, Plan]] = []
    outcomes: list[dict] = []
    stages: dict[str, FunnelStage] = {}  # each kind's own funnel stage
    seconds: dict[str, float] = {}
    finals: dict = {}  # final pose -> the direct pipeline's result there (the place planners)
    levels = [list(task.regrasp.allow)]  # breadth-first: every one-regrasp kind first
    if task.regrasp.max_regrasps >= 2:
        levels.append([k for k, kinds in SEQUENCES.items()
                       if all(x in task.regrasp.allow for x in kinds)])  # fmt: skip
    for kind in (k for level in levels for k in level):
        if planned and kind in SEQUENCES:
            break  # a one-regrasp plan exists: two are never planned
        planner = PLANNERS.get(kind)
        if planner is None:
            why = f"regrasp kind {kind!r} is not planned by this version of dualasm"
            stages[kind] = FunnelStage(f"regrasp {kind}", 0, {why: 1})
            direct.funnel.append(stages[kind])
            direct.message = f"{direct.message}; {why}"
            outcomes.append(_outcome(kind, "not planned"))
            continue
        if termination.should_stop():
            outcomes.append(_outcome(kind, f"not tried ({termination.reason.label})"))
            continue
        t = time.perf_counter()
        n = len(direct.funnel)
        # The place planners share the direct pipeline's results per final pose.
        shared = {"finals": finals} if planner in (plan_place_regrasp, plan_place_twice) else {}
        result = planner(task, world, grasp_sets, direct, progress, max_motion_attempts,
                         termination, **shared)  # fmt: skip
        seconds[kind] = time.perf_counter() - t
        if result.ok:
            planned.append((kind, result))
            stages[kind] = next(
                st for st in result.funnel if st.stage.startswith(f"regrasp {kind}")
            )
            outcomes.append(_outcome(kind, "success", result))
        else:
            stages[kind] = direct.funnel[n] if len(direct.funnel) > n else None
            outcomes.append(_outcome(kind, result.status.label))
    if not planned:
        if "regrasp" in direct.timings:
            direct.timings["regrasp"] = time.perf_counter() - t0
        return direct
    best_kind, best = min(planned, key=lambda kp: (len(kp[1].regrasps), kp[1].trajectory.duration))
    for o in outcomes:
        o["chosen"] = o["kind"] == best_kind
    best.regrasp_options = outcomes
    at = next(i for i, st in enumerate(best.funnel) if st.stage == "direct assembly")
    best.funnel[at] = FunnelStage("direct assembly", 0, {message[:200]: 1})
    del best.funnel[at + 1]  # its own kind's stage, put back in allow order below
    reasons = {}
    for o in outcomes:
        how = (f"{o['regrasps']} regrasp(s), trajectory {o['duration']:.2f} s"
               if o["status"] == "success" else o["status"])  # fmt: skip
        reasons[f"{o['kind']}: {how}{', chosen' if o['chosen'] else ''}"] = 1
    choice = FunnelStage(f"regrasp choice ({len(planned)} of {len(outcomes)} kinds planned)", 1,
                         reasons)  # fmt: skip
    best.funnel[at + 1 : at + 1] = [st for st in stages.values() if st is not None] + [choice]
    best.timings = dict(best.timings)
    for kind, sec in seconds.items():
        best.timings[f"regrasp {kind}"] = sec
    best.timings["regrasp"] = time.perf_counter() - t0
    return best


def _outcome(kind: str, status: str, plan: Plan | None = None) -> dict:
    """One entry of :attr:`Plan.regrasp_options`."""
    ok = plan is not None
    return {
        "kind": kind,
        "status": status,
        "regrasps": len(plan.regrasps) if ok else None,
        "duration": float(plan.trajectory.duration) if ok else None,
        "chosen": False,
    }
