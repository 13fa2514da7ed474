"""Handover as a regrasp kind (issue 16, ``[regrasp] allow = ["handover"]``): when no direct
plan exists, one arm (the *giving* arm) picks part P from the table with a grasp that clears
the table there, hands it in the air to the other arm (the *receiving* arm), which takes it
with a grasp the assembly can use; the giving arm then picks the other part Q and the two
meet at the assembly pose.

The search, in three steps (each cheap; no motion is planned before all three hold):

1. *Assembly-usable receiving grasps*: the direct assembly search with P held by the
   receiving arm and "in the air" (its table pose replaced by a pose at the handover point,
   clear of the table; its orientation as it lies, then as in each other stable placement,
   until one gives solutions). The receiving grasps of those solutions are the ones the
   assembly can use.
2. :func:`dualasm.handover.search_handover` from P's table-clear grasps (hand clear of the
   table at the grasp and the pre-grasp where P lies) of the giving arm into those.
3. Per handover solution (best first): IK for the giving arm's pick from the table, and the
   direct search again with P at the handover pose and only the receiving grasp, giving the
   assembly pose, Q's grasp and the configurations of the rest.

The motion (one 12-D trajectory, each segment timed from rest to rest as the transfer prefix
of place-and-regrasp, :class:`dualasm.regrasp._Sequence`):

- the *prefix* (the regrasp's samples): ``regrasp_to_pregrasp`` (12-D plan, giving arm),
  ``regrasp_approach``, ``regrasp_close``, ``regrasp_lift`` (P may touch the table),
  ``handover_carry`` (12-D plan: P carried to the handover pose, the receiving arm to its
  pre-grasp, jaw open), ``handover_approach`` (line, receiving arm), ``handover_close``
  (both hands hold P from here), ``handover_release`` (the giving jaw opens),
  ``handover_retreat`` (line back along the giving TCP's -z);
- the *rest*: ``to_pregrasp`` (12-D plan: the giving arm above Q, the receiving arm holding
  P still), ``approach``, ``close``, ``lift`` (Q held), ``transfer`` (12-D plan to the
  pre-assembly pose), ``insert``;
- the task's ``[cycle]`` (:func:`_plan_cycle`, the segments of the direct plan's cycle):
  ``release_insert``, ``retreat_insert`` (the inserting hand lets go, backs off),
  ``to_preplace``, ``place_down``, ``place_release``, ``place_retreat`` (the other hand puts
  the product down), ``to_home``; with ``[cycle] release = false`` the plan ends at
  ``insert``, both hands holding.

Frames: world = robot base (WAIST); metres, radians, seconds.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from .motion import as_validator
from .plan import FunnelStage, Plan, SegmentName, Status, Trajectory
from .regrasp import (
    APPROACH_DISTANCE,
    LIFT_HEIGHT,
    RETREAT_DISTANCE,
    TransferSettings,
    _backed_off,
    _grasp_stages,
    _raised,
    _Sequence,
    join,
)
from .robot import ARMS

#: The receiving grasps (assembly-usable) passed to the handover search, best first.
MAX_RECEIVING = 40
#: Handover solutions whose rest (search and motion) is tried, best first.
MAX_HANDOVERS = 6
#: Assembly solutions of the rest whose motion is tried per handover.
MAX_REST_SOLUTIONS = 3
#: m, the giving jaw opens this much beyond its grasp width to let go.
HANDOVER_RELEASE_OPENING = 0.01
#: The cycle's segments that put the product down: their failures say why no place planned.
_PLACING = (SegmentName.TO_PREPLACE, SegmentName.PLACE_DOWN, SegmentName.PLACE_RETREAT,
            SegmentName.TO_HOME)  # fmt: skip


@dataclass
class HandoverChoice:
    """One handover the rest of the assembly can follow: the :class:`HandoverSolution`
    ``handover``, the giving arm's pick where P lies (``q_pre_pick``, ``q_pick`` (6,) rad),
    the assembly ``solutions`` (P's grasp in them indexes the receiving grasp alone), and
    ``T_part_tcp`` {arm: (4, 4)}: the giving and the receiving grasp of P."""

    handover: object
    q_pre_pick: np.ndarray
    q_pick: np.ndarray
    solutions: list
    T_part_tcp: dict


# ----------------------------------------------------------------------------- search
def _search_rest(task, world, grasp_sets, part, T_world_part, receiving_arm, only=None,
                 max_solutions=200, termination=None):  # fmt: skip
    """The direct assembly search with ``part`` at ``T_world_part`` (in the air: its table
    stages pass trivially there) held by ``receiving_arm``, its grasps restricted to ``only``
    (indices; None = all). Returns (solutions, the grasp indices of ``only`` they map to)."""
    from .assembly import AssemblyTask, CandidateSettings, search_assembly
    from .assembly_motion import RELEASE_OPENING, AssemblyMotionTask
    from .pipeline import _within

    a = task.assembly
    gs = grasp_sets[part]
    idx = np.arange(len(gs.widths)) if only is None else np.asarray(only, int)
    sub = (np.asarray(gs.poses)[idx], np.asarray(gs.widths)[idx], np.asarray(gs.scores)[idx])
    grasps = {part: sub, _other(task, part): grasp_sets[_other(task, part)]}
    poses = {**world.T_world_part, part: T_world_part}
    arm_for_A = receiving_arm if part == a.base else _other_arm(receiving_arm)
    cand = {"level": task.search.level, "spins": task.search.spins}
    if task.search.position is not None:
        cand["point"] = tuple(task.search.position)
    st = AssemblyTask(
        world.mesh_arrays(a.base),
        world.mesh_arrays(a.other),
        grasps[a.base],
        grasps[a.other],
        a.T_base_other,
        direction=a.direction,
        retreat=a.retreat,
        T_world_A_table=poses[a.base],
        T_world_B_table=poses[a.other],
        table=world.table,
        arms=arm_for_A,
        candidates=CandidateSettings(**cand),
        robot=world.robot,
        hand=world.hand,
    )
    r = search_assembly(
        st,
        "exhaustive",
        seed=task.seed,
        max_solutions=max_solutions,
        termination=_within(termination, task.search.time_budget),  # the task's search budget
        lift_height=AssemblyMotionTask.lift_height,
        # With the cycle, the inserting hand's retreat after it lets go (as the direct search).
        retreat_distance=AssemblyMotionTask.retreat_distance if task.cycle.release else 0.0,
        retreat_arms="insert",
        release_opening=RELEASE_OPENING if task.cycle.release else 0.0,
    )
    return list(r.solutions), idx


def _other(task, part: str) -> str:
    a = task.assembly
    return a.other if part == a.base else a.base


def _other_arm(arm: str) -> str:
    return ARMS[1 - ARMS.index(arm)]


def _in_air(world, part: str, T_world_part: np.ndarray, point) -> np.ndarray:
    """``part`` with the orientation of ``T_world_part`` (4, 4), its bounding-box centre at
    ``point`` (3,) m."""
    V = np.asarray(world.meshes[part].vertices, float)
    centre = 0.5 * (V.min(axis=0) + V.max(axis=0))
    T = np.array(T_world_part, float)
    T[:3, 3] = np.asarray(point, float) - T[:3, :3] @ centre
    return T


def usable_receiving(task, world, grasp_sets, part, receiving_arm, termination=None,
                     progress=None):  # fmt: skip
    """Step 1: the grasps of ``part`` (indices, best first) the assembly can use with
    ``receiving_arm`` holding it, from the direct search with the part in the air at the
    handover point (as it lies, then as in each other stable placement). Returns (indices,
    which orientation gave them, or "")."""
    from .handover import DEFAULT_HANDOVER_POINT
    from .placement import stable_placements

    T_lying = np.asarray(world.T_world_part[part], float)
    orientations = [("as it lies", T_lying)]
    for p in stable_placements(world.meshes[part], center_mass=world.parts[part].center_mass,
                               limit=6):  # fmt: skip
        orientations.append((f"as in stable placement {p.index}", p.T_table_part))
    k = ARMS.index(receiving_arm)
    for name, T in orientations:
        if termination is not None and termination.should_stop():
            break
        T_air = _in_air(world, part, T, DEFAULT_HANDOVER_POINT)
        _start(
            progress, f"assembly with {part} in the air, {name}, held by the {receiving_arm} arm"
        )
        sols, idx = _search_rest(task, world, grasp_sets, part, T_air, receiving_arm,
                                 termination=termination)  # fmt: skip
        _done(progress, f"{len(sols)} solutions")
        scores = {}
        for s in sols:
            g = int(idx[s.grasp_id[ARMS[k]]])
            scores[g] = max(scores.get(g, -np.inf), s.score)
        if scores:
            return sorted(scores, key=lambda g: -scores[g])[:MAX_RECEIVING], name
    return [], ""


def table_clear(world, grasp_set, part: str, arm: str) -> list[int]:
    """The grasps of ``part`` (indices) whose open hand is clear of the table and the other
    parts at the grasp and the pre-grasp where the part lies (``arm``'s hand)."""
    scene = world.scene()
    T_lying = np.asarray(world.T_world_part[part], float)
    poses = np.asarray(grasp_set.poses, float)
    if len(poses) == 0:
        return []
    back = np.eye(4)
    back[2, 3] = -APPROACH_DISTANCE
    others = ["table"] + [n for n in world.T_world_part if n != part]
    T = T_lying @ poses
    hits = scene.check_hand(world.hand.max_width, T, others, arm=arm)
    hits |= scene.check_hand(world.hand.max_width, T @ back, others, arm=arm)
    return [int(i) for i in np.flatnonzero(~hits)]


def _picks(world, grasp_set, part: str, arm: str, indices) -> dict:
    """{grasp index: (q pre-grasp, q grasp) (6,) rad} of ``arm`` picking ``part`` where it
    lies, for the grasps of ``indices`` with IK at both."""
    from .motion import as_validator

    T_lying = np.asarray(world.T_world_part[part], float)
    back = np.eye(4)
    back[2, 3] = -APPROACH_DISTANCE
    valid = as_validator(world.scene(), {}, jaw_width=float(world.hand.max_width))
    k = ARMS.index(arm)
    out = {}
    for i in indices:
        T_pick = T_lying @ np.asarray(grasp_set.poses[i], float)
        q_pre = world.robot.ik(arm, T_pick @ back)
        q_pick = None if q_pre is None else world.robot.ik(arm, T_pick, q_pre)
        if q_pick is None:
            continue
        q = np.asarray(world.robot.initial_pose, float).copy()
        q[6 * k : 6 * k + 6] = q_pre  # the other arm at home, as the pick plans it
        if valid.is_valid(q):
            out[int(i)] = (q_pre, q_pick)
    return out


def _start(progress, detail: str) -> None:
    if progress is not None:
        progress.start("search", detail)


def _done(progress, summary: str) -> None:
    if progress is not None:
        progress.done("search", summary)


def find_handovers(task, world, grasp_sets, part, giving_arm, termination=None, progress=None):
    """Steps 1-3: the handovers of ``part`` from ``giving_arm`` the rest can follow, best
    first (a generator of :class:`HandoverChoice`), and a dict ``why`` filled with the
    reasons when there are none (read it after the generator ends)."""
    why: dict[str, int] = {}

    def gen():
        from .handover import search_handover

        receiving_arm = _other_arm(giving_arm)
        receiving, _ = usable_receiving(task, world, grasp_sets, part, receiving_arm,
                                        termination, progress)  # fmt: skip
        if not receiving:
            why["no grasp the assembly can use with the receiving arm, even in the air"] = 1
            return
        clear = [g for g in table_clear(world, grasp_sets[part], part, giving_arm)
                 if g not in set(receiving)]  # fmt: skip
        picks = _picks(world, grasp_sets[part], part, giving_arm, clear)
        giving = list(picks)
        if not giving:
            why["no grasp clear of the table where it lies" if not clear else
                f"the {giving_arm} arm picks it by none of its {len(clear)} grasps clear of the "
                "table where it lies (no IK, or the other arm at home in the way)"] = 1  # fmt: skip
            return
        from .assembly_motion import RELEASE_OPENING
        from .pipeline import _within

        _start(
            progress,
            f"handover of {part}: {len(giving)} giving x {len(receiving)} receiving grasps",
        )
        r = search_handover(
            world, part, grasp_sets[part], grasp_sets[part], giving_arm,
            giving_indices=giving, receiving_indices=receiving, seed=task.seed,
            termination=_within(termination, task.search.time_budget),
            release_opening=max(RELEASE_OPENING, HANDOVER_RELEASE_OPENING),
            max_solutions=2 * MAX_HANDOVERS,
        )  # fmt: skip
        _done(progress, f"{len(r.solutions)} handover(s), status {r.status.label}")
        if not r.solutions:
            top = next((s for s in r.funnel if s.count == 0), None)
            why[f"handover search {r.status.label}"
                + (f": stage '{top.stage}' let none through" if top else "")] = 1  # fmt: skip
            return
        for s in r.solutions[:MAX_HANDOVERS]:
            q_pre, q_pick = picks[s.giving_grasp]
            _start(progress, f"assembly after handover candidate {s.candidate}")
            sols, idx = _search_rest(task, world, grasp_sets, part, s.T_world_part,
                                     receiving_arm, only=[s.receiving_grasp],
                                     max_solutions=MAX_REST_SOLUTIONS,
                                     termination=termination)  # fmt: skip
            _done(progress, f"{len(sols)} solutions")
            if not sols:
                key = "no assembly pose after the handover"
                why[key] = why.get(key, 0) + 1
                continue
            poses = grasp_sets[part].poses
            T = {giving_arm: np.asarray(poses[s.giving_grasp], float),
                 receiving_arm: np.asarray(poses[s.receiving_grasp], float)}  # fmt: skip
            yield HandoverChoice(s, q_pre, q_pick, sols[:MAX_REST_SOLUTIONS], T)

    return gen(), why


# ----------------------------------------------------------------------------- motion
def plan_handover_motion(task, world, part, choice: HandoverChoice, solution,
                         settings: TransferSettings, termination=None,
                         product=None):  # fmt: skip
    """The whole trajectory of one handover and the rest (see the module doc), with the
    task's ``[cycle]`` after the insertion (``product``: the pipeline's
    :class:`dualasm.pipeline.Product` when the cycle places it). Returns (Trajectory or
    None, the end sample of the prefix, the failed segment, message, the :class:`Status` of
    the failed segment or success, the place candidate used ({"index", "T_world_product"})
    or None)."""
    from .assembly_motion import AssemblyMotionTask
    from .motion import tcp_poses

    robot, s = world.robot, choice.handover
    giving, receiving = s.giving_arm, s.receiving_arm
    kg, kr = ARMS.index(giving), ARMS.index(receiving)
    other = _other(task, part)
    q_home = np.asarray(robot.initial_pose, float)
    open_w = float(world.hand.max_width)
    w_g, w_r = float(s.jaw_width[giving]), float(s.jaw_width[receiving])
    T_tcp_part_g = np.linalg.inv(choice.T_part_tcp[giving])
    T_tcp_part_r = np.linalg.inv(choice.T_part_tcp[receiving])
    T_tcp_q = solution.T_tcp_part[giving]
    w_q = float(solution.jaw_width[giving])

    def w(g=open_w, r=open_w):
        out = np.zeros(2)
        out[kg], out[kr] = g, r
        return out

    def q12(qg=None, qr=None, base=None):
        q = (q_home if base is None else base).copy()
        if qg is not None:
            q[6 * kg : 6 * kg + 6] = qg
        if qr is not None:
            q[6 * kr : 6 * kr + 6] = qr
        return q

    def held_flags(*arms):
        return tuple(a in arms for a in ARMS)

    scene = world.scene()
    table = [(part, "table")]
    by_g = {giving: (part, T_tcp_part_g)}
    by_r = {receiving: (part, T_tcp_part_r)}
    both = {receiving: (part, T_tcp_part_r), giving: (other, T_tcp_q)}
    T_lying = np.asarray(world.T_world_part[part], float)
    T_pick = T_lying @ np.linalg.inv(T_tcp_part_g)
    T_q = np.asarray(world.T_world_part[other], float) @ np.linalg.inv(T_tcp_q)
    seq = _HandoverSequence(robot, settings, termination, kg)
    S = SegmentName
    ok = (
        seq.plan(S.REGRASP_TO_PREGRASP, q_home, q12(choice.q_pre_pick), scene, {}, w(), ())
        and seq.line(S.REGRASP_APPROACH, seq.tcp_goal(T_pick), scene, {}, w(), ())
        and seq.gripper(S.REGRASP_CLOSE, w(), w(w_g), held_flags(giving))
        and seq.line(S.REGRASP_LIFT, seq.tcp_goal(_raised(robot, seq.last_q(), kg, LIFT_HEIGHT)),
                     scene, by_g, w(w_g), held_flags(giving), table)
        and seq.plan(S.HANDOVER_CARRY, seq.last_q(), s.q["pregrasp"], scene, by_g, w(w_g),
                     held_flags(giving))
        and seq.line(S.HANDOVER_APPROACH, seq.tcp_goal(s.T_world_tcp[receiving], kr), scene,
                     by_g, w(w_g), held_flags(giving))
        and seq.gripper(S.HANDOVER_CLOSE, w(w_g), w(w_g, w_r), held_flags(giving, receiving))
        and seq.gripper(S.HANDOVER_RELEASE, w(w_g, w_r),
                        w(min(open_w, w_g + HANDOVER_RELEASE_OPENING), w_r),
                        held_flags(receiving))
        and seq.line(S.HANDOVER_RETREAT, _backed_off(robot, seq.last_q(), kg, RETREAT_DISTANCE),
                     scene, by_r, w(min(open_w, w_g + HANDOVER_RELEASE_OPENING), w_r),
                     held_flags(receiving))
    )  # fmt: skip
    end_prefix = None
    if ok:
        end_prefix = sum(len(tr.times) for _, tr, _ in seq.pieces) - (len(seq.pieces) - 1) - 1
        q_pre_q = solution.q["pregrasp"][6 * kg : 6 * kg + 6]
        q_ins = tcp_poses(robot, solution.q["assembly"])
        ok = (
            seq.gripper(S.RELEASE, w(min(open_w, w_g + HANDOVER_RELEASE_OPENING), w_r),
                        w(open_w, w_r), held_flags(receiving))
            and seq.plan(S.TO_PREGRASP, seq.last_q(), q12(q_pre_q, base=seq.last_q()), scene,
                         by_r, w(open_w, w_r), held_flags(receiving))
            and seq.line(S.APPROACH, seq.tcp_goal(T_q), scene, by_r, w(open_w, w_r),
                         held_flags(receiving))
            and seq.gripper(S.CLOSE, w(open_w, w_r), w(w_q, w_r), held_flags(giving, receiving))
            and seq.line(S.LIFT, seq.tcp_goal(_raised(robot, seq.last_q(), kg,
                                                      AssemblyMotionTask.lift_height)),
                         scene, both, w(w_q, w_r), held_flags(giving, receiving),
                         [(other, "table")])
            and seq.plan(S.TRANSFER, seq.last_q(), solution.q["preassembly"], scene, both,
                         w(w_q, w_r), held_flags(giving, receiving))
            and seq.line(S.INSERT, q_ins, scene, both, w(w_q, w_r),
                         held_flags(giving, receiving), [(part, other)])
        )  # fmt: skip
    placed = None
    if ok and task.cycle.release:
        ok, placed = _plan_cycle(seq, task, world, solution, product, w(w_q, w_r))
    if not ok:
        return None, None, seq.failed, seq.message, seq.status, None
    return join(seq.pieces, kg), end_prefix, None, "", Status.success, placed


def _plan_cycle(seq, task, world, solution, product, closed: np.ndarray):
    """The task's cycle after the insertion (as the C++ assembly motion's ``cycle``, with the
    same segments, validators and place candidates: :func:`dualasm.pipeline._cycle`): the
    inserting hand lets go (``release_insert``) and backs off (``retreat_insert``); with
    ``place``, the first place candidate the placing arm reaches (IK there and
    ``preplace_height`` above, collision-free there) whose segments all plan: ``to_preplace``
    (the inserting arm home), ``place_down``, ``place_release``, ``place_retreat``, with
    ``home`` ``to_home``; without ``place``, ``to_home`` holding the product. ``closed``
    (2,) m: the jaws at the insertion. Returns (ok, {"index", "T_world_product"} or None);
    on failure ``seq`` names the segment (a place candidate's failure its last)."""
    from .assembly_motion import PRODUCT, AssemblyMotionTask, _release_width
    from .motion import tcp_poses
    from .pipeline import _arms_of, _cycle

    robot = world.robot
    cyc = _cycle(task, world, solution, product)
    insert_arm, place_arm = _arms_of(task, solution)
    ia, pa = ARMS.index(insert_arm), ARMS.index(place_arm)
    T_tcp_product = np.asarray(cyc.T_tcp_product, float)
    held = {place_arm: (PRODUCT, T_tcp_product)}
    open_w = np.full(2, float(world.hand.max_width))
    carry_w = np.array(closed, float)
    carry_w[ia] = _release_width(cyc, held, ia, open_w, closed, seq.last_q())
    flags = tuple(k == pa for k in range(2))
    back = AssemblyMotionTask.retreat_distance
    S = SegmentName
    if not (seq.gripper(S.RELEASE_INSERT, closed, carry_w, flags)
            and seq.line(S.RETREAT_INSERT, _backed_off(robot, seq.last_q(), ia, back),
                         cyc.carry_scene, held, carry_w, flags)):  # fmt: skip
        return False, None
    if not cyc.place:
        if cyc.home:
            q_home = np.asarray(robot.initial_pose, float)
            return seq.plan(S.TO_HOME, seq.last_q(), q_home, cyc.carry_scene, held, carry_w,
                            flags), None  # fmt: skip
        return True, None
    on_table = [(PRODUCT, "table")]
    down_v = as_validator(cyc.carry_scene, held, jaw_width=tuple(carry_w), allowed=on_table)
    q0, mark = seq.last_q(), len(seq.pieces)
    unreachable = colliding = 0
    failure = None
    for i, T in enumerate(cyc.place_candidates):
        if seq.termination is not None and seq.termination.should_stop():
            break
        T_place = np.asarray(T, float) @ np.linalg.inv(T_tcp_product)
        T_pre = T_place.copy()
        T_pre[2, 3] += cyc.preplace_height
        q_place = robot.ik(place_arm, T_place, q0[6 * pa : 6 * pa + 6])
        q_pre = None if q_place is None else robot.ik(place_arm, T_pre, q_place)
        if q_pre is None:
            unreachable += 1
            continue
        q_down = np.asarray(robot.initial_pose, float).copy()  # the inserting arm home
        q_down[6 * pa : 6 * pa + 6] = q_place
        q_up = q_down.copy()
        q_up[6 * pa : 6 * pa + 6] = q_pre
        placed_scene = cyc.placed_scene(np.asarray(T, float))
        placed_v = as_validator(placed_scene, {}, jaw_width=tuple(open_w), allowed=on_table)
        if not (down_v.is_valid(q_down) and placed_v.is_valid(q_down)):
            colliding += 1
            continue
        ok = (
            seq.plan(S.TO_PREPLACE, q0, q_up, cyc.carry_scene, held, carry_w, flags)
            and seq.line(S.PLACE_DOWN, tcp_poses(robot, q_down), cyc.carry_scene, held,
                         carry_w, flags, on_table)
            and seq.gripper(S.PLACE_RELEASE, carry_w, open_w, (False, False))
            and seq.line(S.PLACE_RETREAT, _backed_off(robot, seq.last_q(), pa, back),
                         placed_scene, {}, open_w, (), on_table)
            and (not cyc.home or seq.plan(S.TO_HOME, seq.last_q(),
                                          np.asarray(robot.initial_pose, float), placed_scene,
                                          {}, open_w, (), on_table))
        )  # fmt: skip
        if ok:
            return True, {"index": i, "T_world_product": np.asarray(T, float)}
        failure = (seq.failed, seq.status, f"place candidate {i}: {seq.message}")
        del seq.pieces[mark:]
        seq.failed, seq.status, seq.message = None, Status.success, ""
    counts = (f"{len(cyc.place_candidates)} place candidates: {unreachable} out of the placing "
              f"arm's reach, {colliding} in collision")  # fmt: skip
    if failure is not None:
        seq.failed, seq.status, seq.message = failure[0], failure[1], f"{failure[2]} ({counts})"
    else:
        stop = seq.termination is not None and seq.termination.should_stop()
        status = getattr(Status, seq.termination.reason.label) if stop else Status.infeasible
        seq.failed, seq.status = S.TO_PREPLACE, status
        seq.message = f"no place pose planned of {counts}"
    return False, None


class _HandoverSequence(_Sequence):
    """A :class:`dualasm.regrasp._Sequence` whose pieces say which hands hold (a (right,
    left) tuple) and whose TCP goals may move either arm."""

    def tcp_goal(self, T_arm, k=None):
        from .motion import tcp_poses

        T = tcp_poses(self.robot, self.last_q())
        T[self.k if k is None else k] = T_arm
        return T

    def plan(self, name, a, b, scene, held, widths, holding=(), allowed=()):
        if not super().plan(name, a, b, scene, held, widths, allowed):
            return False
        self._flags(holding)
        return True

    def line(self, name, T_goal, scene, held, widths, holding=(), allowed=()):
        if not super().line(name, T_goal, scene, held, widths, allowed):
            return False
        self._flags(holding)
        return True

    def gripper(self, name, w_from, w_to, holding):
        super().gripper(name, np.asarray(w_from, float), np.asarray(w_to, float), False)
        self._flags(holding)
        return True

    def _flags(self, holding):
        n, tr, _ = self.pieces[-1]
        self.pieces[-1] = (n, tr, tuple(bool(h) for h in holding) if holding else (False, False))

    def last_q(self):
        if not self.pieces:
            return np.asarray(self.robot.initial_pose, float).copy()
        return super().last_q()


# ----------------------------------------------------------------------------- planner
def record(choice: HandoverChoice, grasp_set, part: str, T_world_part_from, end: int) -> dict:
    """plan.json's entry for a handover (see :attr:`Plan.regrasps`): ``arm`` is the giving
    arm and ``grasp`` its grasp; ``receiving_arm``, ``receiving_grasp``; ``T_world_part`` the
    part at the handover; ``samples`` the prefix (pick, carry, handover, retreat)."""
    s = choice.handover

    def grasp(i):
        return {"T_part_tcp": np.asarray(grasp_set.poses[i], float),
                "width": float(grasp_set.widths[i]), "index": int(i)}  # fmt: skip

    return {
        "kind": "handover",
        "part": part,
        "arm": s.giving_arm,
        "grasp": grasp(s.giving_grasp),
        "receiving_arm": s.receiving_arm,
        "receiving_grasp": grasp(s.receiving_grasp),
        "T_world_part_from": np.asarray(T_world_part_from, float),
        "T_world_part": np.asarray(s.T_world_part, float),
        "samples": [0, int(end)],
    }


def plan_handover_regrasp(task, world, grasp_sets, direct: Plan, progress, max_motion_attempts,
                          termination) -> Plan:  # fmt: skip
    """After ``direct`` came out infeasible: a handover of each part in turn (the base part
    first), the giving arm the one that does not hold it in the assembly (for
    ``assembly.arm_for_base = "auto"`` both ways). Returns the first plan that verifies, else
    ``direct`` with a funnel stage saying what was tried and why it failed."""
    from . import pipeline

    t0 = time.perf_counter()
    a = task.assembly
    progress.start("regrasp", f"direct plan infeasible ({direct.message}); trying handover")
    settings = TransferSettings(
        planner=task.planner.name, seed=task.seed, range=task.planner.range,
        goal_bias=task.planner.goal_bias, shortcut_attempts=task.planner.shortcut_attempts,
        segment_time_budget=task.planner.time_budget,
    )  # fmt: skip
    tried: dict[str, int] = {}
    n = 0
    product = _product(task, world)
    for part in (a.base, a.other):
        if part in world.fixtured:
            continue
        if task.arm_for_base == "auto":
            givers = ARMS
        else:
            holder = task.arm_for_base if part == a.base else _other_arm(task.arm_for_base)
            givers = (_other_arm(holder),)
        for giving in givers:
            label = f"handover {part} from the {giving} arm"
            progress.start("option", label)
            choices, why = find_handovers(task, world, grasp_sets, part, giving, termination,
                                          progress)  # fmt: skip
            failures = []
            for choice in choices:
                sols = _placeable_first(task, world, choice.solutions, product,
                                        max_motion_attempts)  # fmt: skip
                for sol in sols:
                    n += 1
                    if termination.should_stop():
                        break
                    traj, end, failed, msg, status, placed = plan_handover_motion(
                        task, world, part, choice, sol, settings, termination, product)  # fmt: skip
                    if traj is None:
                        failures.append(f"'{failed}' {status.label}"
                                        + (f" ({msg})" if failed in _PLACING else ""))  # fmt: skip
                        continue
                    plan = _assemble(task, world, direct, part, choice, sol, traj, end, grasp_sets,
                                     product, placed)  # fmt: skip
                    problems = pipeline.verify(plan, world.robot, hand=world.hand, world=world)
                    if problems:
                        failures.append(f"verify: {problems[0]}")
                        continue
                    _funnel(task, plan, direct, tried, n, ok=True)
                    progress.done("option", "planned")
                    plan.timings["regrasp"] = progress.done(
                        "regrasp",
                        f"planned with {label}{'' if plan.cycle else ', ending at insert'} "
                        f"(handover candidate "
                        f"{choice.handover.candidate}, {len(failures)} motion(s) failed before)",
                    )
                    return plan
                if termination.should_stop():
                    break
            for f in failures:
                why[f"motion: {f}"[:200]] = why.get(f"motion: {f}"[:200], 0) + 1
            for k, v in why.items():
                tried[f"{label}: {k}"[:200]] = v
            if not why:
                tried[f"{label}: no handover found"] = 1
            progress.done("option", "; ".join(why) or "no handover found")
            if termination.should_stop():
                break
    _funnel(task, direct, direct, tried, n, ok=False)
    if termination.should_stop():
        direct.status = getattr(Status, termination.reason.label)
    detail = "; ".join(tried) or "no part to hand over"
    direct.message = f"{direct.message}; handover: {detail}"
    direct.timings["regrasp"] = progress.done(
        "regrasp", "no handover planned", seconds=time.perf_counter() - t0)  # fmt: skip
    return direct


def _product(task, world):
    """The pipeline's :class:`dualasm.pipeline.Product` when the cycle places it, else None;
    a ``cycle.place_xy`` whose every resting pose reaches over the table's edge is the
    pipeline's TaskError."""
    from .pipeline import Product
    from .task import TaskError

    if not (task.cycle.release and task.cycle.place):
        return None
    product = Product.of(task, world)
    if not product.candidates:
        raise TaskError(f"{task.path or '<task>'}: cycle.place_xy: the assembled product at "
                        f"[{product.xy[0]:g}, {product.xy[1]:g}] m reaches over the table's "
                        "edge in every resting pose")  # fmt: skip
    return product


def _placeable_first(task, world, solutions, product, limit: int) -> list:
    """The pipeline's order of the solutions to plan the motion of (those whose placing hand
    reaches a place pose first): :func:`dualasm.pipeline._placeable_first`."""
    from .pipeline import _placeable_first as order

    return order(task, world, solutions, product, limit)


def _assemble(task, world, direct, part, choice, solution, traj: Trajectory, end: int,
              grasp_sets, product=None, placed=None) -> Plan:  # fmt: skip
    """The plan of one handover and its rest: the assembly of ``solution`` (P's grasp
    index mapped back), the trajectory with the cycle (``placed``: the place candidate
    used), the regrasp record."""
    from . import pipeline

    plan = pipeline._base_plan(task, world, direct.funnel[: _grasp_stages(task, direct)],
                               dict(direct.timings))  # fmt: skip
    plan.hand = direct.hand

    class _Motion:
        trajectory = traj

    _Motion.placed = placed
    pipeline._fill(plan, task, world.robot, solution, _Motion, product)
    for name, q in choice.handover.q.items():
        plan.key_configurations[f"handover_{name}"] = np.asarray(q, float)
    plan.regrasps = [record(choice, grasp_sets[part], part, world.T_world_part[part], end)]
    plan.status, plan.message = Status.success, ""
    return plan


def _funnel(task, plan: Plan, direct: Plan, tried: dict, n: int, ok: bool) -> None:
    """The handover stage of the funnel: what was tried, why it failed."""
    stage = FunnelStage(f"regrasp handover ({n} motion(s) tried)", int(ok), dict(tried))
    if ok:
        at = _grasp_stages(task, plan)
        plan.funnel.insert(at, FunnelStage("direct assembly", 0, {direct.message[:200]: 1}))
        plan.funnel.insert(at + 1, stage)
    else:
        plan.funnel.append(stage)
