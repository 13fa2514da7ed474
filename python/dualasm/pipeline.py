"""The whole pipeline: task → grasp sets → assembly search → motion → a :class:`Plan`.

``dualasm.plan(task)`` is what ``dualasm plan TASK.toml`` runs. Each stage consumes the
previous one's output; an infeasible task returns a Plan whose status says so, with the
funnel that shows where the candidates died.
"""

from __future__ import annotations

import json
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ._core import Termination
from .plan import AssemblyPose, FunnelStage, Grasp, Part, Plan, SegmentName, Status
from .robot import ARMS, Robot
from .task import Task, TaskError, load_task
from .world import World

if TYPE_CHECKING:
    from .hand import Hand

#: The stages ``plan`` reports progress for, in order.
STAGES = ("robot", "grasps", "search", "motion", "verify")


@dataclass
class Progress:
    """Reports stage starts and ends: human lines on stderr, JSON lines, or nothing."""

    mode: str = "human"  # human | json | quiet
    stream: object = field(default_factory=lambda: sys.stderr)
    _t0: dict = field(default_factory=dict)

    def start(self, stage: str, detail: str = "") -> None:
        self._t0[stage] = time.perf_counter()
        if self.mode == "human":
            # A stage outside STAGES (the placement tried, when the task has automatic ones)
            # is a sub-step: no number of its own.
            k = f"[{STAGES.index(stage) + 1}/{len(STAGES)}]" if stage in STAGES else "     "
            print(f"{k} {stage:<7} {detail}", file=self.stream)
        elif self.mode == "json":
            self.record({"event": "start", "stage": stage, "detail": detail})

    def done(self, stage: str, summary: str, seconds: float | None = None, **fields) -> float:
        """Report ``stage`` done; ``seconds``: its time when it was not one stretch since
        :meth:`start` (verify runs inside the motion loop)."""
        dt = time.perf_counter() - self._t0.get(stage, time.perf_counter())
        dt = dt if seconds is None else float(seconds)
        if self.mode == "human":
            print(f"      {stage:<7} {summary} ({dt:.2f} s)", file=self.stream)
        elif self.mode == "json":
            self.record({"event": "done", "stage": stage, "seconds": round(dt, 4),
                        "summary": summary, **fields})  # fmt: skip
        return dt

    def record(self, record: dict) -> None:
        """Print ``record`` as one JSON line on the stream (sorted keys, flushed)."""
        print(json.dumps(record, sort_keys=True), file=self.stream, flush=True)


def make_robot(task: Task) -> Robot:
    """The task's robot: the bundled Nextage or a URDF, with the task's ``robot.srdf``,
    ``robot.tcp`` and ``robot.home`` (its ``initial_pose``, where every plan starts). A
    ``robot.base_link`` or ``robot.tip_links`` that is not a link of the robot (the bundled
    Nextage's are always WAIST and RARM_TCP / LARM_TCP), a ``robot.chest`` outside the chest
    joint's limits, an SRDF naming a link or joint the URDF lacks (``robot.srdf``, naming the
    file and the link), a ``robot.tcp`` that is not a rigid transform, a ``robot.home`` outside
    the joint limits or naming a group state the SRDF lacks (listing those it has) is a
    :class:`TaskError` naming the field. Whether the home pose collides is checked with the
    hand and table (:meth:`World.check_home`)."""
    import difflib

    from ._core import InputError, SrdfError, UrdfError
    from .task import TaskError

    spec = task.robot

    def fail(where: str, message: str):
        raise TaskError(f"{task.path or '<task>'}: {where}: {message}") from None

    def urdf_links() -> list[str]:  # the URDF's link names ([] if unreadable), for messages
        from xml.etree import ElementTree

        try:
            return [
                el.get("name", "")
                for _, el in ElementTree.iterparse(str(spec.urdf))
                if el.tag == "link" and el.get("name")
            ]
        except Exception:  # the loader has already said what is wrong with the file
            return []

    def close_links(name: str, links) -> str:
        links = list(links)
        close = difflib.get_close_matches(name, links, n=3, cutoff=0.5)
        if close:
            return f" (close link names: {', '.join(close)})"
        more = ", ..." if len(links) > 20 else ""
        return f" (its links: {', '.join(links[:20])}{more})" if links else ""

    try:
        if spec.name == "nextage":
            robot = Robot.nextage(chest=spec.chest, tcp=spec.tcp)
        else:
            robot = Robot.from_urdf(
                spec.urdf,
                package_dirs=spec.package_dirs,
                base_link=spec.base_link,
                tip_links=spec.tip_links,
                held_joints={"CHEST_JOINT0": spec.chest} if spec.chest else None,
                srdf=spec.srdf,
                tcp=spec.tcp,
            )
    except SrdfError as e:
        fail("robot.srdf", str(e))
    except UrdfError as e:
        text = str(e)
        if f'base link "{spec.base_link}"' in text:
            close = "" if "did you mean" in text else close_links(spec.base_link, urdf_links())
            fail("robot.base_link", text + close)
        for tip in spec.tip_links:
            if f'tip link "{tip}"' in text:
                close = "" if "did you mean" in text else close_links(tip, urdf_links())
                fail("robot.tip_links", text + close)
        raise
    except InputError as e:
        if "CHEST_JOINT0" in str(e):
            fail("robot.chest", str(e))
        if "T_tip_tcp" in str(e):
            fail("robot.tcp", str(e))
        raise
    if spec.home is not None:
        try:
            robot.initial_pose = robot.resolve_q12(spec.home, "robot.home")
        except InputError as e:  # the message starts with the field: robot.home[i] or robot.home
            raise TaskError(f"{task.path or '<task>'}: {e}") from None
    links = robot.link_names()
    if spec.name == "nextage":  # the bundled robot's frames are fixed: say so, never ignore
        if spec.base_link != robot.model.base_link:
            unknown = spec.base_link not in links
            fail(
                "robot.base_link",
                f"{spec.base_link!r}{f' is not a link of {robot.name}' if unknown else ''}: "
                f"the bundled Nextage's world frame is always {robot.model.base_link!r} "
                "(another base needs robot.urdf)"
                + (close_links(spec.base_link, links) if unknown else ""),
            )
        tips = (robot.tip_link("right"), robot.tip_link("left"))
        if tuple(spec.tip_links) != tips:
            fail(
                "robot.tip_links",
                f"{list(spec.tip_links)}: the bundled Nextage's TCP links are always "
                f"{list(tips)} (other tips need robot.urdf)",
            )
    return robot


def plan(
    task: Task | str | Path,
    *,
    grasp_db=None,
    progress: Progress | Callable | None = None,
    max_motion_attempts: int = 5,
    world: World | None = None,
    termination: Termination | None = None,
) -> Plan:
    """Plan ``task`` end to end and return the :class:`Plan` (not yet saved).

    ``termination`` (a :class:`dualasm.Termination`, default none) bounds the whole plan:
    each stage runs within it and its own budget from the task (``grasps.time_budget`` per
    part, ``search.time_budget``, ``planner.time_budget`` per 12-D segment); when it fires
    the plan ends with status ``timeout`` or ``cancelled`` (``termination.cancel()`` from
    another thread). Ctrl-C raises KeyboardInterrupt as ever.

    ``grasp_db``: a :class:`dualasm.GraspDB` or a path (default: the user's cache DB);
    grasp sets are loaded from it and planned only on a miss. The motion is tried for the
    best ``max_motion_attempts`` search solutions in turn. ``world``: the task's
    :class:`dualasm.World` when the caller already built it (to save the plan with its
    pictures from it, as the CLI does); else it is built here. Deterministic for
    ``task.seed``. The plan keeps the world (``plan.world``), so saving it with its pictures
    reads no file again.
    """
    if not isinstance(task, Task):
        task = load_task(task)
    progress = progress if isinstance(progress, Progress) else Progress("quiet")
    termination = Termination() if termination is None else termination
    timings: dict[str, float] = {}
    funnel: list[FunnelStage] = []

    progress.start("robot", task.robot.name)
    # Robot, hand, part meshes and table, each file read once; every stage takes objects.
    world = World.from_task(task) if world is None else world
    robot, hand = world.robot, world.hand
    timings["robot"] = progress.done(
        "robot", f"{robot.name}, {len(robot.link_names())} links, hand {hand.name}"
    )

    _check_place_xy(task, world)
    base, other = task.assembly.base, task.assembly.other
    progress.start("grasps", f"{base}, {other}")
    grasp_sets = _grasp_sets(world, grasp_db, task, termination)
    for name in (base, other):
        gs = grasp_sets[name]
        funnel.append(FunnelStage(f"grasps {name}", len(gs.widths), _grasp_reasons(gs)))
    cached = [n for n, g in grasp_sets.items() if getattr(g, "cached", False)]
    timings["grasps"] = progress.done(
        "grasps",
        ", ".join(f"{n}: {len(g.widths)}" for n, g in grasp_sets.items())
        + (f" (from the database: {', '.join(cached)})" if cached else ""),
    )
    result_plan = _base_plan(task, world, funnel, timings)
    result_plan.hand = _hand_record(task, hand)
    if any(len(grasp_sets[n].widths) == 0 for n in (base, other)):
        empty = [n for n in (base, other) if len(grasp_sets[n].widths) == 0]
        stopped = {str(grasp_sets[n].status.value) for n in empty} & {"timeout", "cancelled"}
        result_plan.status = getattr(Status, stopped.pop()) if stopped else Status.infeasible
        result_plan.message = f"no grasps for {', '.join(empty)}: " + "; ".join(
            grasp_sets[n].message for n in empty
        )
        return result_plan

    choices = world.placement_choices()
    failed: list[str] = []  # why each automatic placement tried before did not plan
    for i, choice in enumerate(choices):
        placed = world.placed(choice) if choice else world
        result_plan = _base_plan(task, placed, list(funnel), timings)
        result_plan.hand = _hand_record(task, hand)
        if choice:
            progress.start("placement", _placement_text(placed, choice, i, len(choices)))
            try:
                placed.check_placement(task.path)
            except TaskError as e:
                failed.append(f"{_placement_name(placed, choice)}: {_after_field(e)}")
                progress.done("placement", f"skipped: {_after_field(e)}")
                continue
            progress.done("placement", "on the table")
        _plan_placed(task, placed, grasp_sets, result_plan, progress, max_motion_attempts,
                     termination)  # fmt: skip
        if not choice or result_plan.ok or result_plan.status in (Status.timeout, Status.cancelled):
            break
        failed.append(f"{_placement_name(placed, choice)}: {result_plan.message}")
    if choices != [{}]:
        _record_placements(result_plan, failed, len(choices))
    if task.regrasp.enabled and result_plan.status is Status.infeasible:
        from .regrasp import plan_regrasp

        # Only now (the direct plan infeasible, not stopped), so that a direct plan costs
        # nothing more: the last world tried (with automatic placements, its placement) is
        # the one the parts are regrasped in.
        result_plan = plan_regrasp(task, result_plan.world, grasp_sets, result_plan, progress,
                                   max_motion_attempts, termination)  # fmt: skip
    return result_plan


def _check_place_xy(task: Task, world: World) -> None:
    """``cycle.place_xy`` on the table top within reach of an arm that may place (the arm
    holding the base part: ``assembly.arm_for_base``, either for "auto"), else TaskError."""
    if task.cycle.place_xy is None or not task.cycle.place:
        return
    x, y = task.cycle.place_xy
    point = np.array([x, y, world.table.height])
    arms = ARMS if task.arm_for_base == "auto" else (task.arm_for_base,)
    reach = {}
    for arm in arms:
        ik = world.robot.ik_solver(arm)
        reach[arm] = (float(np.linalg.norm(point - ik.shoulder)), float(ik.reach_radius))
    if all(d > r for d, r in reach.values()):
        shown = ", ".join(f"{a} arm {d:.3f} m from its shoulder, reach {r:.3f} m"
                          for a, (d, r) in reach.items())  # fmt: skip
        raise TaskError(f"{task.path or '<task>'}: cycle.place_xy: [{x:g}, {y:g}] m on the table "
                        f"top is out of reach of the placing arm ({shown})")  # fmt: skip


def _plan_placed(
    task, world, grasp_sets, result_plan, progress, max_motion_attempts, termination
) -> Plan:
    """Search, motion and verify with the parts where ``world`` has them; fills in and
    returns ``result_plan`` (its funnel and timings grow)."""
    robot, hand = world.robot, world.hand
    funnel, timings = result_plan.funnel, result_plan.timings

    progress.start("search", f"{task.search.method}, level {task.search.level} × "
                   f"{task.search.spins} spins")  # fmt: skip
    search_task, search = _search(task, world, grasp_sets, termination)
    for s in search.funnel:
        # What the search says rejected them (the hand piece and what it touched, the pose
        # out of reach or without IK, ...); "rejected" keeps a remainder without a reason.
        reasons = dict(s.reasons)
        rest = int(s.tested - s.passed) - sum(reasons.values())
        if rest > 0:
            reasons["rejected"] = rest
        funnel.append(FunnelStage(f"{s.name} ({s.arm})", int(s.passed), reasons))
    timings["search"] = timings.get("search", 0.0) + progress.done(
        "search", f"{len(search.solutions)} solutions, {search.candidates_examined} "
        f"orientations examined, status {search.status}",
        funnel=[{"stage": s.name, "arm": s.arm, "tested": s.tested, "passed": s.passed,
                 "reasons": s.reasons} for s in search.funnel],
    )  # fmt: skip
    if progress.mode == "human":
        for s in search.funnel:  # the stages that rejected, with their top reasons
            if s.tested and s.tested > s.passed and s.reasons:
                print(f"        {s.name} ({s.arm}): {s.tested - s.passed:,} rejected — "
                      f"{s.reasons_text(2)}", file=progress.stream)  # fmt: skip
    if not search.solutions:
        emptied = search.emptied_stage
        result_plan.status = (
            getattr(Status, search.status.label)
            if search.status in (Status.timeout, Status.cancelled)
            else Status.infeasible
        )
        result_plan.message = "no assembly pose: " + (
            f"stage '{emptied.name}' ({emptied.arm}) let none of {emptied.tested} through"
            if emptied
            else f"search ended with status {search.status}"
        )
        return result_plan

    progress.start("motion", f"{task.planner.name}, up to {max_motion_attempts} solutions")
    # Each solution's motion is verified at once: a trajectory the dense re-check refuses (a
    # sliver of collision between the planner's checked states) sends the next solution in.
    motion = solution = None
    tried, rejected, verify_time, problems = 0, [], 0.0, []
    product = Product.of(task, world) if task.cycle.place else None
    if product is not None and not product.candidates:
        raise TaskError(f"{task.path or '<task>'}: cycle.place_xy: the assembled product at "
                        f"[{product.xy[0]:g}, {product.xy[1]:g}] m reaches over the table's "
                        "edge in every resting pose")  # fmt: skip
    for solution in _placeable_first(task, world, search.solutions, product, max_motion_attempts):
        tried += 1
        motion = _motion(task, world, solution, termination, product)
        if motion.status in (Status.timeout, Status.cancelled) and termination.should_stop():
            break  # the whole plan's termination fired: no next solution
        if not motion.solved:
            continue
        _fill(result_plan, task, robot, solution, motion, product)
        t0 = time.perf_counter()
        problems = verify(result_plan, robot, hand=hand, world=world)
        verify_time += time.perf_counter() - t0
        if not problems:
            break
        rejected.append("; ".join(problems))
    planned = 1 if motion is not None and motion.solved else 0
    failed = tried - planned - len(rejected) + (1 if problems else 0)
    reasons = {"motion failed": failed} if failed > 0 else {}
    if rejected:
        reasons["verification failed"] = len(rejected)
    funnel.append(FunnelStage("motion planned", 1 if planned and not problems else 0, reasons))
    timings["motion"] = (
        timings.get("motion", 0.0)
        + progress.done(
            "motion",
            f"{motion.status} after {tried} solution(s), trajectory {motion.duration:.2f} s"
            + ("" if motion.solved else f", failed at '{motion.failed_segment}'")
            + (f"; {len(rejected)} refused by verify" if rejected else ""),
        )
        - verify_time
    )
    if not motion.solved and not rejected:
        _fill(result_plan, task, robot, solution, motion, product)
        if termination.should_stop():  # the plan's own termination, not a segment's budget
            result_plan.status = getattr(Status, termination.reason.label)
            result_plan.message = (
                f"{termination.reason.label} during the motion of assembly pose {tried} "
                f"(segment '{motion.failed_segment}')"
            )
            return result_plan
        result_plan.status = Status.infeasible
        result_plan.message = motion_failure_message(motion, tried)
        return result_plan
    timings["verify"] = timings.get("verify", 0.0) + verify_time
    progress.start("verify", "dense re-check of the trajectory")
    progress.done("verify", "ok" if not problems else "; ".join(problems), seconds=verify_time)
    if not motion.solved or problems:
        result_plan.status = Status.infeasible
        result_plan.message = "verification failed: " + rejected[-1]
        return result_plan
    result_plan.status = Status.success
    result_plan.message = ""
    return result_plan


def motion_failure_message(motion, tried: int) -> str:
    """Why no motion was planned: the last failed segment and its status, and for a start or
    goal in collision the bodies that touch there (link, hand, table or part names)."""
    text = (f"no motion for the best {tried} assembly poses (last failure: segment "
            f"'{motion.failed_segment}', {motion.status}")  # fmt: skip
    seg = next((s for s in motion.segments if s.name == motion.failed_segment), None)
    pairs = list(getattr(seg, "colliding_pairs", None) or [])
    where = {Status.invalid_start: "its start", Status.invalid_goal: "its goal"}.get(motion.status)
    if where and pairs:
        shown = ", ".join(f"{a} with {b}" for a, b in pairs[:6])
        more = f" and {len(pairs) - 6} more pairs" if len(pairs) > 6 else ""
        text += f"; {where} collides: {shown}{more}"
    elif seg is not None and seg.message and motion.failed_segment in _PLACING:
        text += f"; {seg.message}"  # which place candidates failed, and how
    return text + ")"


#: The cycle's segments that put the product down: their failures say why no place planned.
_PLACING = (SegmentName.TO_PREPLACE, SegmentName.PLACE_DOWN, SegmentName.PLACE_RETREAT,
            SegmentName.TO_HOME)  # fmt: skip


def _placement_name(world: World, choice: dict) -> str:
    return ", ".join(
        f"{n} placement {k} (p = {world.placements[n][k].probability:.2f})"
        for n, k in sorted(choice.items())
    )


def _placement_text(world: World, choice: dict, i: int, n: int) -> str:
    return f"{i + 1} of {n}: {_placement_name(world, choice)}"


def _after_field(e: Exception) -> str:
    """A TaskError's message without its "file: field:" prefix."""
    text = str(e)
    return text.split(": ", 2)[-1] if text.count(": ") >= 2 else text


def _record_placements(result_plan: Plan, failed: list[str], tried_of: int) -> None:
    """The automatic placements in plan.json (per part: which, of how many) and the funnel:
    how many combinations were tried and what the ones before died of."""
    world = result_plan.world
    for name, k in world.placement_index.items():
        result_plan.parts[name].placement = {
            "index": int(k),
            "probability": float(world.placements[name][k].probability),
            "of": len(world.placements[name]),
        }
    reasons: dict[str, int] = {}
    for why in failed:
        key = why if len(why) <= 160 else why[:157] + "..."
        reasons[key] = reasons.get(key, 0) + 1
    ok = 0 if not result_plan.ok else 1
    result_plan.funnel.insert(
        2, FunnelStage(f"placements ({len(failed) + ok} of {tried_of} tried)", ok, reasons)
    )
    if failed and not result_plan.ok and result_plan.status is Status.infeasible:
        result_plan.message = "no placement planned: " + "; ".join(failed)


# ---------------------------------------------------------------------------- stages
def _grasp_sets(world: World, grasp_db, task: Task | None = None, termination=None) -> dict:
    """Each part's grasp set, from the DB or planned with the task's ``[grasps]`` settings
    and seed (defaults without a task), each planning within ``grasps.time_budget``."""
    from .grasps import GraspDB
    from .task import GraspsSpec

    spec, seed = (task.grasps, task.seed) if task is not None else (GraspsSpec(), 0)
    settings = spec.settings(seed)
    own = not isinstance(grasp_db, GraspDB)
    db = GraspDB(grasp_db) if own else grasp_db
    try:
        return {
            name: db.get_or_plan(
                part,
                hand=world.hand,
                settings=settings,
                termination=_within(termination, spec.time_budget),
            )
            for name, part in world.parts.items()
        }
    finally:
        if own:  # a long-lived worker process must not gather open connections
            db.close()


def _grasp_reasons(gs) -> dict:
    """Why the grasp planner dropped candidates (its counters): hand poses by the hand piece
    that hit the part (jaw open, or sinking past the penetration tolerance at the grasp; a
    pose that hits with two pieces counts for both), contact pairs outside the friction cone
    or the jaw's stroke. Sets planned before the per-piece counters say open / closed."""
    stats = getattr(gs, "stats", None) or {}
    tol = getattr(getattr(gs, "settings", None), "penetration_tol", None)
    sinks = f"sinks > {tol * 1000:g} mm into the part" if tol is not None else "sinks into it"
    pieces = [k[len("hit_open_") :] for k in stats if k.startswith("hit_open_")]
    reasons: dict[str, int] = {}
    for p in pieces:
        reasons[f"{p} hits the part (jaw open)"] = stats.get(f"hit_open_{p}", 0)
        reasons[f"{p} {sinks} (at the grasp)"] = stats.get(f"hit_grasp_{p}", 0)
    if not pieces:
        reasons["hits the part open"] = stats.get("collide_open", 0)
        reasons["hits the part closed"] = stats.get("collide_grasp", 0)
    friction = getattr(getattr(gs, "settings", None), "friction", None)
    cone = "outside the friction cone" + (f" (mu {friction:g})" if friction else "")
    reasons[f"contact pairs {cone}"] = stats.get("contacts_friction", 0) + stats.get(
        "antipodal_friction", 0
    )
    reasons["contact pairs wider than the stroke"] = stats.get(
        "contacts_over_stroke", 0
    ) + stats.get("antipodal_too_wide", 0)
    reasons["contact pairs narrower than the jaw's minimum"] = stats.get("antipodal_too_narrow", 0)
    return {k: int(v) for k, v in reasons.items() if int(v) > 0}


def _within(termination: Termination | None, seconds: float) -> Termination:
    """A stage's termination: its own budget (s), within the plan's when there is one."""
    return Termination(seconds) if termination is None else termination.within(seconds)


def _search(task: Task, world: World, grasp_sets: dict, termination=None):
    from .assembly import AssemblyTask, CandidateSettings, search_assembly

    a = task.assembly
    cand = {"level": task.search.level, "spins": task.search.spins}
    if task.search.position is not None:
        cand["point"] = tuple(task.search.position)
    arms = {"right": "right", "left": "left", "auto": "both"}[task.arm_for_base]
    search_task = AssemblyTask(
        world.mesh_arrays(a.base),
        world.mesh_arrays(a.other),
        grasp_sets[a.base],
        grasp_sets[a.other],
        a.T_base_other,
        direction=a.direction,
        retreat=a.retreat,
        T_world_A_table=world.T_world_part[a.base],
        T_world_B_table=world.T_world_part[a.other],
        table=world.table,
        arms=arms,
        candidates=CandidateSettings(**cand),
        robot=world.robot,
        hand=world.hand,
    )
    from .assembly_motion import RELEASE_OPENING, AssemblyMotionTask

    result = search_assembly(
        search_task,
        task.search.method,
        seed=task.seed,
        workers=task.search.workers,
        max_solutions=task.search.max_solutions,
        termination=_within(termination, task.search.time_budget),
        # The straight lines the motion will take, checked in the search: the lift, and with
        # the cycle the inserting hand's retreat after it lets go.
        lift_height=AssemblyMotionTask.lift_height,
        retreat_distance=AssemblyMotionTask.retreat_distance if task.cycle.release else 0.0,
        retreat_arms="insert",
        # The inserting hand opens at least this much to let go (AssemblyCycle's release).
        release_opening=RELEASE_OPENING if task.cycle.release else 0.0,
    )
    return search_task, result


def make_scene(task: Task, robot: Robot, hand: Hand | None = None):
    """The collision scene of the task: table and both parts at their table poses, ``hand``
    (default: the task's) on both wrists. Loads the part meshes: inside a plan, use
    :meth:`World.scene` of the plan's world instead."""
    return World.from_task(task, robot=robot, hand=hand).scene()


def keyframes(task: Task, solution):
    """The motion's :class:`AssemblyKeyframes` for an assembly-search solution."""
    from .motion import AssemblyKeyframes

    names = {"A": task.assembly.base, "B": task.assembly.other}
    return AssemblyKeyframes(
        q_pregrasp=solution.q["pregrasp"],
        q_grasp=solution.q["grasp"],
        q_preassembly=solution.q["preassembly"],
        q_assembly=solution.q["assembly"],
        parts=tuple(names[solution.part[arm]] for arm in ARMS),
        T_tcp_part=np.stack([solution.T_tcp_part[arm] for arm in ARMS]),
        gripper_open=np.full(2, solution.open_width),
        gripper_closed=np.array([solution.jaw_width[arm] for arm in ARMS]),
    )


@dataclass
class Product:
    """The assembled pair for placing it: its mesh (vertices (V, 3) m, faces) in the base
    part's frame, and the poses it may rest in on the table, T_world_product (4, 4) each,
    most probable placement first and each at yaws 0, ±π/2, π about z through its centre of
    mass above ``xy`` (m); candidates reaching over the table's edge are left out."""

    vertices: np.ndarray
    faces: np.ndarray
    candidates: list[np.ndarray]
    placements: list  # (placement index, probability, yaw rad) per candidate
    xy: tuple[float, float]

    @classmethod
    def of(cls, task: Task, world: World) -> Product:
        from .placement import stable_placements

        a = task.assembly
        V, F, masses = [], [], []
        for name, T in ((a.base, np.eye(4)), (a.other, a.T_base_other)):
            v, f = world.mesh_arrays(name)
            V.append(v @ T[:3, :3].T + T[:3, 3])
            F.append(f + sum(len(x) for x in V[:-1]))
            masses.append(_mass_centre(V[-1], f))
        vertices, faces = np.vstack(V), np.vstack(F)
        vol = np.array([m[0] for m in masses])
        com = sum(w * c for w, (_, c) in zip(vol, masses)) / max(vol.sum(), 1e-18)
        xy = task.cycle.place_xy or tuple((world.T_world_part[a.base] @ np.r_[masses[0][1], 1])[:2])
        cands, info = [], []
        for p in stable_placements((vertices, faces), center_mass=com):
            for yaw in (0.0, np.pi / 2, -np.pi / 2, np.pi):
                T = np.eye(4)
                T[:2, :2] = [[np.cos(yaw), -np.sin(yaw)], [np.sin(yaw), np.cos(yaw)]]
                T = T @ p.T_table_part
                T[:3, 3] += (xy[0], xy[1], world.table.height)
                if _on_table(world.table, vertices @ T[:3, :3].T + T[:3, 3]):
                    cands.append(T)
                    info.append((p.index, p.probability, yaw))
        return cls(vertices, faces, cands, info, (float(xy[0]), float(xy[1])))

    def scene(self, world: World, T_world_product=None):
        """A collision scene of the world's robot, hand and table with the product (the
        object :data:`dualasm.assembly_motion.PRODUCT`) at ``T_world_product`` (default:
        identity; it is held then) and no parts."""
        from . import _core
        from .assembly_motion import PRODUCT
        from .scene import Scene

        scene = Scene(world.robot, world.hand)
        world.table.add_to(scene)
        T = np.eye(4) if T_world_product is None else T_world_product
        scene.core.add_object(PRODUCT, _core.TriangleMesh(self.vertices, self.faces), T)
        return scene


def _mass_centre(vertices: np.ndarray, faces: np.ndarray) -> tuple[float, np.ndarray]:
    """(volume m³, centre of mass (3,) m) of a closed mesh (its hull's when it is not), kept
    in the mesh-facts cache: computing it imports trimesh."""
    from .mesh_cache import cached

    def compute() -> dict:
        import trimesh

        tm = trimesh.Trimesh(vertices, faces, process=True)
        tm = tm if tm.is_volume else tm.convex_hull
        return {"volume": float(tm.volume), "center_mass": [float(c) for c in tm.center_mass]}

    found = cached("solid-mass", (vertices, faces), {}, compute)
    return float(found["volume"]), np.asarray(found["center_mass"], float)


def _on_table(table, points: np.ndarray) -> bool:
    (cx, cy), (sx, sy) = table.center, table.size
    return bool(np.all(np.abs(points[:, 0] - cx) <= sx / 2) and np.all(
        np.abs(points[:, 1] - cy) <= sy / 2))  # fmt: skip


def _arms_of(task: Task, solution) -> tuple[str, str]:
    """(inserting arm, placing arm) of a search solution: the inserting hand holds the other
    part."""
    names = {"A": task.assembly.base, "B": task.assembly.other}
    insert_arm = next(arm for arm in ARMS if names[solution.part[arm]] == task.assembly.other)
    return insert_arm, ARMS[1 - ARMS.index(insert_arm)]


def _placeable_first(
    task: Task, world: World, solutions, product, limit: int, state_ok=None
) -> list:
    """The first ``limit`` search solutions to plan the motion of, those whose placing hand
    reaches a place pose (IK at a place candidate and above it) first, each group in search
    order. Without it a task whose best assembly poses grasp the product where no resting
    pose can be reached plans a whole motion per solution before failing each at
    to_preplace. Solutions are scanned up to 10 x ``limit``; the check is cached per grasp.
    When none reaches one, only the first is planned: the motion's own check (the same IK)
    then says why, and the other solutions would fail where it does."""
    if product is None or not task.cycle.release:
        return list(solutions[:limit])
    from .assembly_motion import AssemblyCycle

    rise = AssemblyCycle.preplace_height
    good, bad, known = [], [], {}
    state_ok = state_ok or _place_state_check(world, product)
    for solution in solutions[: 10 * limit]:
        arm = _arms_of(task, solution)[1]
        T_tcp_product = np.asarray(solution.T_tcp_part[arm], float)
        key = (arm, T_tcp_product.round(9).tobytes(), float(solution.jaw_width[arm]))
        if key not in known:
            known[key] = _reaches_a_place_pose(
                world.robot, arm, T_tcp_product, product, rise,
                lambda q, a=arm, T=T_tcp_product, s=solution: state_ok(a, T, s, q),
            )  # fmt: skip
        (good if known[key] else bad).append(solution)
        if len(good) >= limit:
            break
    return (good + bad)[:limit] if good else bad[:1]


def _place_state_check(world: World, product):
    """``ok(arm, T_tcp_product, solution, q (6,))``: whether the placing arm at q with the
    product in its hand (closed on it, touching the table allowed) and the other arm home,
    its hand open, is collision-free (the scene is built on first use)."""
    from .assembly_motion import PRODUCT
    from .motion import as_validator

    scene = []

    def ok(arm: str, T_tcp_product, solution, q) -> bool:
        if not scene:
            scene.append(product.scene(world))
        widths = np.full(2, float(solution.open_width))
        k = ARMS.index(arm)
        widths[k] = float(solution.jaw_width[arm])
        held = {arm: (PRODUCT, T_tcp_product)}
        v = as_validator(scene[0], held, jaw_width=tuple(widths), allowed=[(PRODUCT, "table")])
        q12 = np.array(world.robot.initial_pose, float)
        q12[6 * k : 6 * k + 6] = q
        return bool(v.is_valid(q12))

    return ok


def _reaches_a_place_pose(robot, arm, T_tcp_product, product, rise: float, state_ok) -> bool:
    """Whether the placing arm has IK at a place candidate and above it, and ``state_ok``
    (q (6,)) there (as to_preplace ends)."""
    T_product_tcp = np.linalg.inv(T_tcp_product)
    for T_world_product in product.candidates:
        T_place = T_world_product @ T_product_tcp
        q = robot.ik(arm, T_place)
        if q is None:
            continue
        if not state_ok(q):
            continue
        T_pre = T_place.copy()
        T_pre[2, 3] += rise
        if robot.ik(arm, T_pre, q_seed=q) is not None:
            return True
    return False


def _cycle(task: Task, world: World, solution, product: Product | None):
    """The motion's :class:`AssemblyCycle` for a solution (None: the task ends at insert)."""
    from .motion import AssemblyCycle

    c = task.cycle
    if not c.release:
        return None
    insert_arm, place_arm = _arms_of(task, solution)
    prod = product or Product.of(task, world)
    return AssemblyCycle(
        insert_arm=insert_arm,
        T_tcp_product=solution.T_tcp_part[place_arm],
        carry_scene=prod.scene(world),
        placed_scene=lambda T: prod.scene(world, T),
        place_candidates=prod.candidates if c.place else [],
        release=True,
        place=c.place,
        home=c.home,
    )


def _motion(task: Task, world: World, solution, termination=None, product=None):
    """The assembly motion of one search solution (the task's planner settings and cycle)."""
    from .motion import AssemblyMotionTask, plan_assembly_motion

    mtask = AssemblyMotionTask(
        robot=world.robot,
        scene=world.scene(),
        planner=task.planner.name,
        seed=task.seed,
        range=task.planner.range,
        goal_bias=task.planner.goal_bias,
        shortcut_attempts=task.planner.shortcut_attempts,
        segment_time_budget=task.planner.time_budget,
        # 0.005 rad per joint between checked states moves the hand at most ~3 mm at full
        # reach: the 2 cm default can step over a finger grazing a part.
        resolution=0.005,
        # A 12-D segment whose timed samples graze a part between the checked states (a
        # collision thinner than 0.005 rad) is planned again 1.5 mm off the free parts.
        clearance=0.0015,
        workers=task.search.workers,  # the task's thread count (same motion for any)
        cycle=_cycle(task, world, solution, product),
    )
    return plan_assembly_motion(mtask, keyframes(task, solution), termination=termination)


# ---------------------------------------------------------------------------- the Plan
def _base_plan(task: Task, world: World, funnel, timings) -> Plan:
    robot = world.robot
    return Plan(
        status=Status.infeasible,
        seed=task.seed,
        task=_jsonable(task.raw),
        robot=_robot_spec(task, robot),
        joint_names=robot.joint_names("right") + robot.joint_names("left"),
        parts={
            n: Part(n, str(p.mesh), world.T_world_part[n], scale=p.unit)
            for n, p in task.parts.items()
        },
        table=world.table,
        funnel=funnel,
        timings=timings,
        world=world,
    )


def _hand_record(task: Task, hand: Hand) -> dict | None:
    """plan.json's ``hand``: None for the bundled hand, so such plans read as before."""
    if task.hand.file is None:
        return None
    return {"name": hand.name, "file": str(task.hand.file)}


def _robot_spec(task: Task, robot: Robot) -> dict:
    """plan.json's ``robot``: how :meth:`Plan.make_robot` rebuilds it (keys beyond the old
    ones only when the task set them, so such plans read as before)."""
    spec = task.robot
    out: dict = (
        {"name": "nextage"}
        if spec.name == "nextage"
        else {
            "urdf": str(spec.urdf),
            "package_dirs": [str(p) for p in spec.package_dirs],
            "tip_links": list(spec.tip_links),
        }
    )
    if spec.chest and spec.name == "nextage":
        out["chest"] = spec.chest
    elif spec.chest:
        out["held_joints"] = {"CHEST_JOINT0": spec.chest}
    if spec.srdf is not None:
        out["srdf"] = str(spec.srdf)
    if spec.tcp is not None:
        out["tcp"] = np.asarray(spec.tcp, dtype=float).tolist()
    if spec.home is not None:
        out["initial_pose"] = [float(x) for x in robot.initial_pose]
    return out


def _jsonable(value):
    """The task as read from TOML, with anything non-JSON (dates) as strings."""
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_jsonable(v) for v in value]
    if isinstance(value, (str, int, float, bool)) or value is None:
        return value
    return str(value)


def _fill(p: Plan, task: Task, robot: Robot, solution, motion, product=None) -> None:
    names = {"A": task.assembly.base, "B": task.assembly.other}
    p.cycle = _cycle_record(task, solution, motion, product)
    p.assembly = AssemblyPose(names["A"], names["B"], solution.T_world_A, solution.T_world_B)
    for arm in ARMS:
        T_part_tcp = np.linalg.inv(solution.T_tcp_part[arm])
        p.grasps[arm] = Grasp(arm, names[solution.part[arm]], T_part_tcp, solution.jaw_width[arm])
    p.key_configurations = {k: np.asarray(v, dtype=float) for k, v in solution.q.items()}
    if motion.trajectory is not None and len(motion.trajectory.times) > 1:
        p.trajectory = motion.trajectory  # segments and attachment flags from the motion


def _cycle_record(task: Task, solution, motion, product: Product | None) -> dict | None:
    """plan.json's ``cycle``: which parts of it ran and where the product was put down."""
    c = task.cycle
    if not c.release:
        return None
    names = {"A": task.assembly.base, "B": task.assembly.other}
    insert_arm = next(arm for arm in ARMS if names[solution.part[arm]] == task.assembly.other)
    out = {"release": True, "place": c.place, "home": c.home, "insert_arm": insert_arm,
           "placed": None}  # fmt: skip
    placed = getattr(motion, "placed", None)
    if placed is not None and product is not None:
        k = placed["index"]
        index, probability, yaw = product.placements[k]
        out["placed"] = {
            "part": task.assembly.base,
            "T_world_product": placed["T_world_product"],
            "placement": {"index": index, "probability": probability, "yaw": yaw},
            "xy": list(product.xy),
            "candidate": k,
            "of": len(product.candidates),
        }
    return out


# ---------------------------------------------------------------------------- checks
def part_poses_at(p: Plan, robot: Robot, index: int) -> dict[str, np.ndarray]:
    """World poses of both parts at trajectory sample ``index``: :meth:`Plan.part_poses`, the
    one definition (held parts follow their TCP, released parts stay where they were left)."""
    return {name: P[index] for name, P in p.part_poses(robot).items()}


def verify(
    p: Plan,
    robot: Robot,
    *,
    hand: Hand | None = None,
    world: World | None = None,
    tol_pos: float = 1e-3,
    tol_rot: float = 1e-3,
) -> list[str]:
    """Independent checks of a planned trajectory; returns the problems found ([] if none).
    ``hand``: the plan's hand (default: :meth:`Plan.make_hand`). ``world``: the world the
    plan was made in, whose meshes are used as loaded (default: the plan's mesh files are
    read). The table is always the plan's own.

    - every sample inside the joint limits;
    - every sample collision-free with the parts where they are at that sample (held parts
      moving with their TCP, the rest on the table), except contacts the motion intends:
      held parts with the table while lifting, the two parts while inserting;
    - while inserting, B moves relative to A along one straight line without turning, so
      the contact the check above allows between the parts is that of a straight insertion
      (within ``tol_pos`` m off the line / ``tol_rot`` rad);
    - at the end, B relative to A equals ``T_A_B`` within ``tol_pos`` m / ``tol_rot`` rad;
    - with the cycle's place (``p.cycle["placed"]``): both hands open at the end, the product
      (the base part's pose) at its planned place pose and its lowest point at the table top,
      within ``tol_pos`` / ``tol_rot``. The parts stay mated after the insertion (their
      contact allowed) and may touch the table once the product is put down.
    - with regrasps (``p.regrasps``): the regrasped part rides on the regrasping hand with
      the regrasp's grasp (the contacts of picking it up and putting it down with the table
      allowed), is taken where it lay, ends its regrasp at the planned put-down pose with
      the hand open and its lowest point at the table top, and the direct motion picks it
      up from there without a jump (tol_pos / tol_rot).
    """
    traj = p.trajectory
    problems = []
    lo = np.r_[robot.joint_limits("right")[0], robot.joint_limits("left")[0]]
    hi = np.r_[robot.joint_limits("right")[1], robot.joint_limits("left")[1]]
    if np.any(traj.q < lo - 1e-9) or np.any(traj.q > hi + 1e-9):
        problems.append("a sample leaves the joint limits")
    hand = (world.hand if world else p.make_hand()) if hand is None else hand
    scene = _verify_scene(p, robot, hand, world)
    base, other = p.assembly.base, p.assembly.other
    all_poses = p.part_poses(robot)
    problems += _regrasp_problems(p, world, all_poses, tol_pos, tol_rot, robot)
    rel = list(np.linalg.inv(np.asarray(all_poses[base])) @ np.asarray(all_poses[other]))
    on_table, mated = {(base, "table"), (other, "table")}, {(base, other)}
    allowed_in = {
        SegmentName.LIFT: on_table,
        SegmentName.CLOSE: on_table,
        SegmentName.INSERT: mated,
        # The cycle: the parts stay mated; the product touches the table once put down.
        SegmentName.RELEASE_INSERT: mated,
        SegmentName.RETREAT_INSERT: mated,
        SegmentName.TO_PREPLACE: mated,
        SegmentName.PLACE_DOWN: mated | on_table,
        SegmentName.PLACE_RELEASE: mated | on_table,
        SegmentName.PLACE_RETREAT: mated | on_table,
        SegmentName.TO_HOME: mated | on_table,
    }
    for r in p.regrasps:  # the regrasped part leaves and reaches the table
        for seg in _REGRASP_ON_TABLE:
            allowed_in[seg] = allowed_in.get(seg, set()) | {(r["part"], "table")}
    bad = 0
    # From the cycle's release on the parts stay mated (allowed below): a scene that skips
    # the pair saves enumerating their contact at every sample.
    release = next((s for s in traj.segments if s.name == SegmentName.RELEASE_INSERT), None)
    mated_scene = None
    if release is not None:
        mated_scene = _verify_scene(p, robot, hand, world)
        mated_scene.allow(base, other)
    split = len(traj.times) if release is None else release.start + 1
    along = _colliding_pairs_along(p, scene, all_poses, 0, split)
    if mated_scene is not None:
        along += _colliding_pairs_along(p, mated_scene, all_poses, split, len(traj.times))
    spans = _regrasp_holds(p)
    for i, pairs in enumerate(along):
        seg = traj.segment_at(i).name
        allowed = allowed_in.get(seg, set())
        pairs = [
            (a, b) for a, b in pairs if (a, b) not in allowed and (b, a) not in allowed
            and not _hand_holds(p, a, b, traj, i, seg, spans)
        ]  # fmt: skip
        if pairs:
            bad += 1
            if bad == 1:
                problems.append(f"sample {i} ({seg}, t={traj.times[i]:.2f} s) collides: {pairs}")
    if bad > 1:
        problems.append(f"{bad} samples collide in all")
    insert = next((s for s in traj.segments if s.name == SegmentName.INSERT), None)
    if insert is not None:
        problems += _insertion_problems(rel[insert.start : insert.end + 1], tol_pos, tol_rot)
    T_A_B = rel[-1]
    want = np.linalg.inv(p.assembly.T_world_A) @ p.assembly.T_world_B
    dp = np.linalg.norm(T_A_B[:3, 3] - want[:3, 3])
    dr = _angle(want[:3, :3].T @ T_A_B[:3, :3])
    if dp > tol_pos or dr > tol_rot:
        problems.append(f"final B relative to A is off by {dp * 1e3:.2f} mm / {dr * 1e3:.2f} mrad")
    placed = (p.cycle or {}).get("placed")
    if placed is not None:
        problems += _resting_problems(p, world, all_poses, placed, tol_pos, tol_rot)
    return problems


def _resting_problems(p: Plan, world, all_poses: dict, placed: dict, tol_pos, tol_rot):
    """After placing: both hands open, the product where it was planned (the base part's
    final pose) and its lowest point on the table top, within tol_pos m / tol_rot rad."""
    traj, out = p.trajectory, []
    if traj.attached[-1].any():
        out.append("the product was placed but a hand still holds a part at the end")
    T_end, T_plan = all_poses[p.assembly.base][-1], np.asarray(placed["T_world_product"])
    dp = float(np.linalg.norm(T_end[:3, 3] - T_plan[:3, 3]))
    dr = _angle(T_plan[:3, :3].T @ T_end[:3, :3])
    if dp > tol_pos or dr > tol_rot:
        out.append(f"the product ends {dp * 1e3:.2f} mm / {dr * 1e3:.2f} mrad off its planned "
                   "place pose")  # fmt: skip
    low = min(float((_part_vertices(p, world, n) @ P[-1][:3, :3].T + P[-1][:3, 3])[:, 2].min())
              for n, P in all_poses.items())  # fmt: skip
    if abs(low - p.table.height) > tol_pos:
        out.append(f"the product's lowest point ends {(low - p.table.height) * 1e3:+.2f} mm from "
                   "the table top, not resting on it")  # fmt: skip
    return out


def _part_vertices(p: Plan, world, name: str) -> np.ndarray:
    """(V, 3) m vertices of a part: the world's mesh, else the plan's mesh file."""
    if world is not None:
        return np.asarray(world.meshes[name].vertices, float)
    import trimesh

    part = p.parts[name]
    return np.asarray(trimesh.load(part.mesh, force="mesh").vertices, float) * part.scale


def _verify_scene(p: Plan, robot, hand, world):
    """The plan's table and parts (the world's meshes as loaded, else the plan's files)."""
    from .scene import Scene

    scene = Scene(robot, hand)
    p.table.add_to(scene)
    for name, part in p.parts.items():
        if world is not None:  # the meshes as loaded (and warned about) once
            scene.core.add_object(name, world.meshes[name], part.T_world_part)
        else:
            scene.add_object(name, part.mesh, part.T_world_part, unit=part.scale)
    return scene


def _colliding_pairs_along(
    p: Plan, scene, all_poses: dict, first: int = 0, stop: int | None = None
) -> list[list[tuple[str, str]]]:
    """Every colliding pair at trajectory samples first .. stop - 1 (default: all), checked
    in C++ in one call per run of samples whose free (not held) parts stay put: held parts
    ride on their hand (HeldParts), the others are placed where :meth:`Plan.part_poses` puts
    them (on the table, or where a hand released them)."""
    from . import _core

    traj = p.trajectory
    n = len(traj.times) if stop is None else stop
    holds = [(k, arm, p.grasps[arm]) for k, arm in enumerate(ARMS) if arm in p.grasps]
    spans = _regrasp_holds(p)
    T_tcp_part = {}  # per Grasp object: inverted once, not per sample
    held, free_key = [None] * first, [None] * first
    for i in range(first, n):
        h = _core.HeldParts()
        held_names = set()
        for k, arm, g in _holds_at(spans, i, holds):
            if traj.attached[i, k] and g.part not in held_names:  # a handover: both hold it
                if id(g) not in T_tcp_part:
                    T_tcp_part[id(g)] = np.linalg.inv(g.T_part_tcp)
                h.hold(arm, g.part, T_tcp_part[id(g)])
                held_names.add(g.part)
        for k, arm in enumerate(ARMS):
            h.set_jaw_width(arm, float(traj.gripper_widths[i, k]))
        held.append(h)
        free = sorted(name for name in all_poses if name not in held_names)
        free_key.append(b"".join(f.encode() + all_poses[f][i].tobytes() for f in free))
    out: list[list[tuple[str, str]]] = []
    start = first
    while start < n:
        end = start
        while end + 1 < n and free_key[end + 1] == free_key[start]:
            end += 1
        for name, P in all_poses.items():
            scene.set_object_pose(name, P[start])
        Q = np.ascontiguousarray(traj.q[start : end + 1])
        batch = scene.core.colliding_pairs_batch(Q, held[start : end + 1], workers=2)
        out += [[tuple(pair) for pair in pairs] for pairs in batch]
        start = end + 1
    return out


def _insertion_problems(rel: list[np.ndarray], tol_pos: float, tol_rot: float) -> list[str]:
    """``rel``: T_A_B over the 'insert' segment. B must stay on the line from its first to its
    last relative position, with the last relative orientation."""
    start, end = rel[0][:3, 3], rel[-1][:3, 3]
    axis = (start - end) / max(np.linalg.norm(start - end), 1e-12)
    worst_off = worst_turn = 0.0
    for T in rel:
        d = T[:3, 3] - end
        worst_off = max(worst_off, float(np.linalg.norm(d - (d @ axis) * axis)))
        worst_turn = max(worst_turn, _angle(rel[-1][:3, :3].T @ T[:3, :3]))
    if worst_off > tol_pos or worst_turn > tol_rot:
        return [
            f"insertion is not straight: B leaves the line by {worst_off * 1e3:.2f} mm and "
            f"turns by {worst_turn * 1e3:.2f} mrad relative to A"
        ]
    return []


def _angle(R: np.ndarray) -> float:
    return float(np.arccos(np.clip((np.trace(R) - 1) / 2, -1, 1)))


#: Gripper segments in which a hand lets go of its part: its pads leave the part (from up to
#: the grasp's penetration tolerance inside it) as the jaw opens.
_RELEASING = (SegmentName.RELEASE_INSERT, SegmentName.PLACE_RELEASE, SegmentName.REGRASP_RELEASE,
              SegmentName.HANDOVER_RELEASE)  # fmt: skip


def _hand_holds(p: Plan, a: str, b: str, traj, i: int, seg: SegmentName, spans: list) -> bool:
    """A hand touching the part it holds at sample ``i`` (of segment ``seg``), or is letting
    go of, is intended (``spans``: :func:`_regrasp_holds`)."""
    releasing = seg in _RELEASING
    holds = [(k, arm, p.grasps[arm]) for k, arm in enumerate(ARMS) if arm in p.grasps]
    for k, arm, g in _holds_at(spans, i, holds):
        if not (traj.attached[i, k] or releasing):
            continue
        if {a, b} == {f"{arm}_hand", g.part}:
            return True
    return False


#: The regrasp segments in which the regrasped part may touch the table.
_REGRASP_ON_TABLE = (SegmentName.REGRASP_CLOSE, SegmentName.REGRASP_LIFT,
                     SegmentName.REGRASP_PLACE_DOWN, SegmentName.REGRASP_RELEASE)  # fmt: skip


def _holds_at(spans: list, i: int, holds: list) -> list:
    """(arm index, arm, Grasp) of what the hands may hold at sample ``i``: within a regrasp's
    samples (``spans``: :func:`_regrasp_holds`) its hand with its grasp, else the direct
    ``holds``."""
    for (s, e), out in spans:
        if s <= i <= e:
            return out
    return holds


def _regrasp_holds(p: Plan) -> list:
    """((first, last) sample, holds) per regrasp of ``p``: built once per check, since a Grasp
    validates its pose, which per sample cost more than the collision checks."""
    spans = []
    for r in p.regrasps:
        g = Grasp(r["arm"], r["part"], r["grasp"]["T_part_tcp"], r["grasp"]["width"])
        out = [(ARMS.index(r["arm"]), r["arm"], g)]
        if r.get("kind") == "handover":  # the receiving hand takes it on the way
            b, gb = r["receiving_arm"], r["receiving_grasp"]
            out.append((ARMS.index(b), b, Grasp(b, r["part"], gb["T_part_tcp"], gb["width"])))
        spans.append((tuple(r["samples"]), out))
    return spans


def _regrasp_problems(p: Plan, world, all_poses: dict, tol_pos, tol_rot, robot=None) -> list[str]:
    """Each regrasp's prefix: the part taken where it lay (its pose when the hand closes
    within tol of where it was), its hand open at the end of the prefix, the part then at
    its planned put-down pose and resting on the table top (lowest point within tol_pos m),
    and the direct motion taking it from there (no jump when its hand closes on it)."""
    out, traj = [], p.trajectory
    for j, r in enumerate(p.regrasps):
        s, e = r["samples"]
        name, k = r["part"], ARMS.index(r["arm"])
        if e >= len(traj.times):
            out.append(f"regrasp {j}: samples {s}..{e} beyond the trajectory's {len(traj.times)}")
            continue
        P = all_poses[name]
        grabbed = [i for i in range(max(s, 1), e + 1) if traj.attached[i, k]
                   and not traj.attached[i - 1, k]]  # fmt: skip
        if not grabbed:
            out.append(f"regrasp {j}: the {r['arm']} hand never holds {name!r}")
            continue
        i = grabbed[0]
        out += _pose_off(
            P[i - 1],
            P[i],
            tol_pos,
            tol_rot,
            f"regrasp {j}: {name!r} jumps when the {r['arm']} hand closes on it",
        )
        if r.get("kind") == "handover":
            out += _handover_problems(p, robot or p.make_robot(), r, j, P, i, tol_pos, tol_rot)
            continue
        if traj.attached[e].any():
            out.append(f"regrasp {j}: a hand still holds a part at the end of the regrasp")
        out += _pose_off(
            np.asarray(r["T_world_part"]),
            P[e],
            tol_pos,
            tol_rot,
            f"regrasp {j}: {name!r} is put down off its planned pose",
        )
        V = _part_vertices(p, world, name)
        low = float((V @ P[e][:3, :3].T + P[e][:3, 3])[:, 2].min())
        if abs(low - p.table.height) > tol_pos:
            gap = (low - p.table.height) * 1e3
            out.append(f"regrasp {j}: {name!r}'s lowest point is {gap:+.2f} mm from the table "
                       "top after the put-down, not resting on it")  # fmt: skip
        for arm_k in range(2):  # the direct motion picks it up where it was put down
            after = [i for i in range(e + 1, len(traj.times)) if traj.attached[i, arm_k]
                     and not traj.attached[i - 1, arm_k]]  # fmt: skip
            g = p.grasps.get(ARMS[arm_k])
            if after and g is not None and g.part == name:
                i = after[0]
                out += _pose_off(P[i - 1], P[i], tol_pos, tol_rot,
                                 f"{name!r} jumps when the {ARMS[arm_k]} hand picks it up after "
                                 "the regrasp")  # fmt: skip
    return out


def _handover_problems(p: Plan, robot, r: dict, j: int, P, grabbed: int, tol_pos, tol_rot):
    """A handover's prefix: the receiving hand closes on the part where it is (no jump), the
    two hands agree on the part's pose at every sample both hold it (each TCP at
    T_world_part @ T_part_tcp of its grasp), the giving hand lets go of it before the prefix
    ends, at the planned handover pose, and the receiving hand holds it from there on."""
    traj, out = p.trajectory, []
    s, e = r["samples"]
    kg, kr = ARMS.index(r["arm"]), ARMS.index(r["receiving_arm"])
    Tg = np.linalg.inv(np.asarray(r["grasp"]["T_part_tcp"], float))
    Tr = np.linalg.inv(np.asarray(r["receiving_grasp"]["T_part_tcp"], float))
    tip_g, tip_r = robot.tcp_link(r["arm"]), robot.tcp_link(r["receiving_arm"])
    both = [i for i in range(grabbed, e + 1) if traj.attached[i, kg] and traj.attached[i, kr]]
    if not both:
        return [f"regrasp {j}: the two hands never hold {r['part']!r} together"]
    for i in both:
        Ta = robot.link_pose(tip_g, traj.q[i]) @ Tg
        Tb = robot.link_pose(tip_r, traj.q[i]) @ Tr
        bad = _pose_off(Ta, Tb, tol_pos, tol_rot, f"regrasp {j}: the hands disagree on "
                        f"{r['part']!r}'s pose at sample {i}")  # fmt: skip
        if bad:
            return out + bad
    out += _pose_off(np.asarray(r["T_world_part"]), P[both[0]], tol_pos, tol_rot,
                     f"regrasp {j}: {r['part']!r} is handed over off its planned pose")  # fmt: skip
    if traj.attached[e, kg] or not traj.attached[e, kr]:
        out.append(f"regrasp {j}: the {r['receiving_arm']} hand does not hold {r['part']!r} "
                   f"alone from the end of the handover on")  # fmt: skip
    return out


def _pose_off(T_want, T_got, tol_pos, tol_rot, what: str) -> list[str]:
    dp = float(np.linalg.norm(T_got[:3, 3] - T_want[:3, 3]))
    dr = _angle(T_want[:3, :3].T @ T_got[:3, :3])
    if dp > tol_pos or dr > tol_rot:
        return [f"{what} ({dp * 1e3:.2f} mm / {dr * 1e3:.2f} mrad)"]
    return []
