"""The result of planning: :class:`Plan`, its ``plan.json`` / ``trajectory.csv`` files.

A :class:`Plan` is plain data: the task echoed back, the chosen assembly pose, both
grasps, key configurations, the timed 12-D trajectory with gripper widths, the funnel
(how many candidates each stage let through and why the others died), timings and a
:class:`Status`. Frames follow the project convention: the world frame is the robot
base (``WAIST``: x forward, y left, z up), poses are (4, 4) float64 ``T_<to>_<from>``,
metres / radians / seconds, and q12 = ``[RARM_JOINT0..5, LARM_JOINT0..5]``.

``plan.json`` is deterministic: keys sorted, floats rounded to 1e-9 and written with the
shortest round-trip representation, so two runs with the same task and seed give the
same file apart from the ``timings`` block (see :meth:`Plan.to_json`).
"""

from __future__ import annotations

import dataclasses
import enum
import json
import math
import platform
from collections.abc import Mapping
from dataclasses import dataclass, field
from os import PathLike
from pathlib import Path
from typing import Any

import numpy as np

from . import _core
from ._core import InputError
from .world import Table

SCHEMA = "dualasm.plan"
SCHEMA_VERSION = 1
PLAN_FILE = "plan.json"
TRAJECTORY_FILE = "trajectory.csv"
ARMS = ("right", "left")
NEXTAGE_JOINTS = tuple(f"RARM_JOINT{i}" for i in range(6)) + tuple(
    f"LARM_JOINT{i}" for i in range(6)
)
GRIPPER_COLUMNS = ("right_gripper_width", "left_gripper_width")
_DECIMALS = 9  # plan.json / CSV resolution: 1 nm, 1 nrad, 1 ns


#: The outcome of a plan: the one status enum of every long call (C++ ``dualasm::Status``).
#: A plan is success, infeasible, timeout or cancelled; plan.json stores ``status.label``.
Status = _core.Status
PLAN_STATUSES = (Status.success, Status.infeasible, Status.timeout, Status.cancelled)


# ------------------------------------------------------------------------ validation
def _plan_status(value: Any) -> Status:
    # The class attribute, so that `plan.status is Status.success` holds as for a Python enum.
    if isinstance(value, Status) and value in PLAN_STATUSES:
        return getattr(Status, value.label)
    if isinstance(value, str) and value in {s.label for s in PLAN_STATUSES}:
        return getattr(Status, value)
    ok = ", ".join(s.label for s in PLAN_STATUSES)
    raise InputError(f"plan status {value!r} is not one of: {ok}")


def _pose(value: Any, what: str) -> np.ndarray:
    T = np.asarray(value, dtype=float)
    if T.shape != (4, 4):
        raise InputError(f"{what} has shape {T.shape}, expected a (4, 4) homogeneous transform")
    if not np.all(np.isfinite(T)):
        raise InputError(f"{what} has non-finite values")
    R = T[:3, :3]
    if not np.allclose(T[3], [0, 0, 0, 1], atol=1e-9) or not np.allclose(
        R.T @ R, np.eye(3), atol=1e-6
    ):
        raise InputError(f"{what} is not a rigid transform (rotation not orthonormal)")
    return T


def _array(value: Any, shape: tuple, what: str, dtype=float) -> np.ndarray:
    a = np.asarray(value, dtype=dtype)
    if a.ndim != len(shape) or any(s is not None and s != n for s, n in zip(shape, a.shape)):
        want = "(" + ", ".join("N" if s is None else str(s) for s in shape) + ")"
        raise InputError(f"{what} has shape {a.shape}, expected {want}")
    if dtype is float and not np.all(np.isfinite(a)):
        raise InputError(f"{what} has non-finite values")
    return a


def _arm(arm: str, what: str) -> str:
    if arm not in ARMS:
        raise InputError(f'{what} must be "right" or "left", got {arm!r}')
    return arm


def _table_from_dict(t: dict) -> Table:
    """plan.json's ``table`` (``center_xy`` is plan.json's name for :attr:`Table.center`)."""
    return Table(t["height"], tuple(t["size"]), tuple(t["center_xy"]), t.get("thickness", 0.05))


def _hand_from_dict(hand, base_dir) -> dict | None:
    """plan.json's ``hand`` with a relative file resolved like the part meshes."""
    if hand is None:
        return None
    hand = dict(hand)
    file = hand.get("file")
    if isinstance(file, str) and base_dir is not None and not Path(file).is_absolute():
        hand["file"] = str(Path(base_dir) / file)
    return hand


# ------------------------------------------------------------------------ the pieces
@dataclass
class Part:
    """A part as planned: its mesh and where it starts.

    ``mesh``: path of the mesh file (absolute, or relative to the folder of the plan.json
    it was loaded from); ``scale``: metres per mesh unit (1.0 for a mesh in metres);
    ``T_world_part``: (4, 4) initial pose on the table. ``placement``, for a part placed
    automatically (``placement = "auto"``): ``{"index": k, "probability": p, "of": n}``, the
    stable placement used (0 = most probable) among the ``n`` computed.
    """

    name: str
    mesh: str
    T_world_part: np.ndarray
    scale: float = 1.0
    placement: dict | None = None

    def __post_init__(self):
        self.T_world_part = _pose(self.T_world_part, f"part {self.name!r} T_world_part")
        if not (math.isfinite(self.scale) and self.scale > 0):
            raise InputError(f"part {self.name!r} scale must be > 0 (m per unit), got {self.scale}")


@dataclass
class Grasp:
    """How ``arm`` holds ``part``: TCP pose in the part frame ``T_part_tcp`` (4, 4) and the
    jaw ``width`` (m, between the pads) when closed on the part."""

    arm: str
    part: str
    T_part_tcp: np.ndarray
    width: float

    def __post_init__(self):
        _arm(self.arm, "grasp arm")
        self.T_part_tcp = _pose(self.T_part_tcp, f"{self.arm} grasp T_part_tcp")
        self.width = float(self.width)
        if not (math.isfinite(self.width) and self.width >= 0):
            raise InputError(f"{self.arm} grasp width must be >= 0 m, got {self.width}")


@dataclass
class AssemblyPose:
    """The chosen assembly pose: ``base`` part A at ``T_world_A`` and ``other`` part B at
    ``T_world_B`` (both (4, 4)), so that inv(T_world_A) @ T_world_B = T_A_B."""

    base: str
    other: str
    T_world_A: np.ndarray
    T_world_B: np.ndarray

    def __post_init__(self):
        self.T_world_A = _pose(self.T_world_A, "assembly T_world_A")
        self.T_world_B = _pose(self.T_world_B, "assembly T_world_B")

    @property
    def T_A_B(self) -> np.ndarray:
        """(4, 4) pose of B in A's frame at the assembly pose."""
        return np.linalg.inv(self.T_world_A) @ self.T_world_B


class SegmentName(str, enum.Enum):
    """The segments of an assembly motion, in order (a str: ``SegmentName.LIFT == "lift"``;
    plan.json stores the value)."""

    TO_PREGRASP = "to_pregrasp"  #: 12-D plan from home to above the parts, grippers open
    APPROACH = "approach"  #: straight TCP lines down the approach axes to the grasps
    CLOSE = "close"  #: grippers close on the parts
    LIFT = "lift"  #: straight lines up, the parts held
    TRANSFER = "transfer"  #: 12-D plan to the pre-assembly pose, both parts held
    INSERT = "insert"  #: straight lines along the assembly direction
    RELEASE = "release"  #: grippers open
    RETREAT = "retreat"  #: straight lines back along each approach axis
    # The cycle (after insert): the inserting hand lets go, the other one puts the product down.
    RELEASE_INSERT = "release_insert"  #: the inserting hand opens to its pre-grasp width
    RETREAT_INSERT = "retreat_insert"  #: it backs off along its approach axis (TCP -z)
    TO_PREPLACE = "to_preplace"  #: 12-D plan: the product above its place pose, other arm home
    PLACE_DOWN = "place_down"  #: straight line down until the product rests on the table
    PLACE_RELEASE = "place_release"  #: the placing hand opens
    PLACE_RETREAT = "place_retreat"  #: it backs off along its approach axis
    TO_HOME = "to_home"  #: 12-D plan: both arms home
    # Place-and-regrasp (before the direct motion): one arm moves a part to another placement.
    REGRASP_TO_PREGRASP = "regrasp_to_pregrasp"  #: 12-D plan: home to above the part
    REGRASP_APPROACH = "regrasp_approach"  #: straight line down to the grasp
    REGRASP_CLOSE = "regrasp_close"  #: the hand closes on the part
    REGRASP_LIFT = "regrasp_lift"  #: straight line up, the part held
    REGRASP_TO_PREPLACE = "regrasp_to_preplace"  #: 12-D plan: the part above its put-down pose
    REGRASP_PLACE_DOWN = "regrasp_place_down"  #: straight line down until it rests there
    REGRASP_RELEASE = "regrasp_release"  #: the hand opens
    REGRASP_RETREAT = "regrasp_retreat"  #: it backs off along its approach axis
    REGRASP_TO_HOME = "regrasp_to_home"  #: 12-D plan: back home, the part left on the table
    # Handover (after regrasp_lift, before the rest of the assembly): one arm passes a part to
    # the other in the air.
    HANDOVER_CARRY = "handover_carry"  #: 12-D plan: the part to the handover, receiver opposite
    HANDOVER_APPROACH = "handover_approach"  #: the receiving hand's straight approach
    HANDOVER_CLOSE = "handover_close"  #: the receiving hand closes: both hold the part
    HANDOVER_RELEASE = "handover_release"  #: the giving hand opens
    HANDOVER_RETREAT = "handover_retreat"  #: it backs off along its TCP -z

    def __str__(self) -> str:
        return self.value

    def __format__(self, spec: str) -> str:
        return format(self.value, spec)


@dataclass
class Segment:
    """A named piece of the trajectory: samples ``start`` .. ``end`` (inclusive indices)."""

    name: SegmentName
    start: int
    end: int

    def __post_init__(self):
        try:
            self.name = SegmentName(self.name)
        except ValueError:
            known = ", ".join(n.value for n in SegmentName)
            raise InputError(f"unknown trajectory segment {self.name!r} (known: {known})") from None


@dataclass
class Trajectory:
    """A timed 12-D trajectory: the one type for a motion segment and for a whole plan.

    ``times`` (T,) s, strictly increasing; ``q`` (T, 12) rad in q12 order;
    ``gripper_widths`` (T, 2) m, columns (right, left) (None: closed, zeros); ``attached``
    (T, 2) bool: whether the right / left hand holds its part at each sample (the part then
    moves with the TCP, ``T_world_part = T_world_tcp @ inv(T_part_tcp)``); ``segments`` cover
    the samples in order, consecutive segments sharing their boundary sample. ``qd`` (T, 12)
    rad/s and ``qdd`` (T, 12) rad/s² when the timing computed them (not stored in plan.json).
    """

    times: np.ndarray
    q: np.ndarray
    gripper_widths: np.ndarray | None = None
    segments: list[Segment] = field(default_factory=list)
    attached: np.ndarray | None = None
    qd: np.ndarray | None = None
    qdd: np.ndarray | None = None

    def __post_init__(self):
        self.times = _array(self.times, (None,), "trajectory times")
        n = len(self.times)
        if n < 1:
            raise InputError("trajectory has no samples")
        if np.any(np.diff(self.times) <= 0):
            i = int(np.argmax(np.diff(self.times) <= 0))
            raise InputError(
                f"trajectory times must increase strictly: times[{i}] = {self.times[i]} s, "
                f"times[{i + 1}] = {self.times[i + 1]} s"
            )
        self.q = _array(self.q, (n, 12), "trajectory q")
        if self.gripper_widths is None:
            self.gripper_widths = np.zeros((n, 2))
        self.gripper_widths = _array(self.gripper_widths, (n, 2), "trajectory gripper_widths")
        for name in ("qd", "qdd"):
            if getattr(self, name) is not None:
                setattr(self, name, _array(getattr(self, name), (n, 12), f"trajectory {name}"))
        if self.attached is None:
            self.attached = np.zeros((n, 2), dtype=bool)
        self.attached = _array(self.attached, (n, 2), "trajectory attached", dtype=bool)
        self.segments = [s if isinstance(s, Segment) else Segment(**s) for s in self.segments]
        for s in self.segments:
            if not (0 <= s.start <= s.end < n):
                raise InputError(
                    f"trajectory segment '{s.name}' spans samples {s.start}..{s.end}, "
                    f"outside 0..{n - 1}"
                )

    @property
    def duration(self) -> float:
        """Total time (s)."""
        return float(self.times[-1] - self.times[0])

    def shifted(self, t0: float) -> Trajectory:
        """The same trajectory with ``t0`` s added to every time."""
        return dataclasses.replace(self, times=self.times + t0, segments=list(self.segments))

    def index_at(self, t: float) -> int:
        """Index of the last sample at or before time ``t`` (s), clamped to the samples."""
        return int(
            np.clip(np.searchsorted(self.times, t, side="right") - 1, 0, len(self.times) - 1)
        )

    def sample(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(q12 (12,) rad, widths (2,) m, attached (2,) bool) at time ``t`` (s), linearly
        interpolated between samples (``attached`` from the sample at or before t)."""
        t = float(np.clip(t, self.times[0], self.times[-1]))
        i = self.index_at(t)
        j = min(i + 1, len(self.times) - 1)
        a = 0.0 if j == i else (t - self.times[i]) / (self.times[j] - self.times[i])
        q = (1 - a) * self.q[i] + a * self.q[j]
        w = (1 - a) * self.gripper_widths[i] + a * self.gripper_widths[j]
        return q, w, self.attached[i].copy()

    def segment_at(self, index: int) -> Segment | None:
        """The segment containing sample ``index`` (the later one at a shared boundary)."""
        found = None
        for s in self.segments:
            if s.start <= index <= s.end:
                found = s
        return found


@dataclass
class FunnelStage:
    """One stage of the funnel: ``count`` candidates survived it; ``reasons`` counts why the
    others were rejected (reason → number). The search's stages also say which ``arm``
    ("right", "left" or "both") and how many candidates were ``tested``; plan.json stores
    stage, count and reasons."""

    stage: str
    count: int
    reasons: dict[str, int] = field(default_factory=dict)
    arm: str = "both"
    tested: int | None = None

    @property
    def name(self) -> str:
        """The stage's name (alias of ``stage``)."""
        return self.stage

    @property
    def passed(self) -> int:
        """Candidates let through (alias of ``count``)."""
        return self.count

    def top_reasons(self, n: int = 3) -> list[tuple[str, int, float]]:
        """The ``n`` most frequent rejection reasons as (reason, count, percent of the
        rejections), most frequent first, ties by name. The percentages are of ``tested −
        count`` when ``tested`` is known, else of the reasons' sum."""
        items = sorted(((k, int(v)) for k, v in self.reasons.items() if int(v) > 0),
                       key=lambda kv: (-kv[1], kv[0]))  # fmt: skip
        total = self.tested - self.count if self.tested is not None else 0
        total = max(total, sum(v for _, v in items), 1)
        return [(k, v, 100.0 * v / total) for k, v in items[:n]]

    def reasons_text(self, n: int = 3) -> str:
        """The top ``n`` reasons as text: "97 % fingers below the table top at grasp, ..."."""
        return ", ".join(f"{p:.0f} % {k}" for k, _, p in self.top_reasons(n))


def default_versions() -> dict[str, str]:
    """Versions of dualasm, Python and numpy that produced a plan."""
    from ._core import __version__

    return {"dualasm": __version__, "python": platform.python_version(), "numpy": np.__version__}


# ------------------------------------------------------------------------ the plan
@dataclass
class Plan:
    """A planning result (see the module doc for frames and units).

    Fields: ``status`` (:class:`Status`: success, infeasible, timeout or cancelled);
    ``seed``; ``task`` (the task echoed back, a JSON-able dict); ``robot`` (how to rebuild
    the robot: ``{"name": "nextage"}`` or
    ``{"urdf": path, "package_dirs": [...], "tip_links": [r, l], "held_joints": {...}}``,
    and when the task set them ``"srdf"``, ``"tcp"`` (T_tip_tcp [right, left], m) and
    ``"initial_pose"`` (the home q12, rad));
    ``hand`` (the gripper when it is not the bundled Robotiq 2F-85: ``{"name": str, "file":
    hand.json path}``; None = the bundled one); ``joint_names`` (12); ``parts`` (name →
    :class:`Part`); ``table`` (:class:`Table` or None); ``assembly`` (:class:`AssemblyPose`
    or None); ``grasps`` (arm → :class:`Grasp`);
    ``key_configurations`` (name → q12 (12,) rad, in the order they are reached);
    ``trajectory`` (:class:`Trajectory` or None when infeasible); ``funnel`` (ordered
    :class:`FunnelStage` list); ``timings`` (stage → wall time, s); ``message`` (a
    one-line explanation, e.g. why it is infeasible); ``versions``.
    """

    status: Status
    seed: int = 0
    task: dict = field(default_factory=dict)
    robot: dict = field(default_factory=lambda: {"name": "nextage"})
    hand: dict | None = None
    joint_names: list[str] = field(default_factory=lambda: list(NEXTAGE_JOINTS))
    parts: dict[str, Part] = field(default_factory=dict)
    table: Table | None = None
    assembly: AssemblyPose | None = None
    grasps: dict[str, Grasp] = field(default_factory=dict)
    key_configurations: dict[str, np.ndarray] = field(default_factory=dict)
    trajectory: Trajectory | None = None
    funnel: list[FunnelStage] = field(default_factory=list)
    timings: dict[str, float] = field(default_factory=dict)
    message: str = ""
    versions: dict[str, str] = field(default_factory=default_versions)
    #: What followed the insertion (None: the plan ends at insert): ``{"release", "place",
    #: "home": bool, "insert_arm": arm, "placed": None or {"part": the base part,
    #: "T_world_product": (4, 4) its planned resting pose (the product = base part frame),
    #: "placement": {"index", "probability", "yaw"}, "xy": [x, y] m, "candidate": k,
    #: "of": n}}``.
    cycle: dict | None = None
    #: The regrasps before the direct motion, in order (issue 16; [] = a direct plan), each
    #: ``{"kind": "place", "part", "arm", "grasp": {"T_part_tcp" (4, 4), "width" m, "index"},
    #: "T_world_part_from" (4, 4) where it lay, "T_world_part" (4, 4) its planned put-down
    #: pose, "placement": {"index", "probability"}, "xy": [x, y] m, "samples": [first, last]
    #: the trajectory samples of its prefix, "options": regrasp options there were}``, or a
    #: handover ``{"kind": "handover", "part", "arm" (giving), "grasp" (giving),
    #: "receiving_arm", "receiving_grasp", "T_world_part_from", "T_world_part" (4, 4) the
    #: part at the handover, "samples"}`` (:mod:`dualasm.regrasp_handover`).
    regrasps: list = field(default_factory=list)
    #: The regrasp options planned before choosing (issue 16; [] = no regrasp tried or none
    #: planned), in ``[regrasp] allow`` order: ``{"kind", "status": the kind's status label,
    #: "regrasps": how many (None unless planned), "duration": trajectory s (None unless
    #: planned), "chosen": bool}``; the chosen one has the fewest regrasps, then the shortest
    #: trajectory (:func:`dualasm.regrasp.plan_regrasp`).
    regrasp_options: list = field(default_factory=list)
    #: The :class:`dualasm.World` the plan was made in (robot, hand, part meshes), or None
    #: for a plan read from a file; not stored. :meth:`save` draws the pictures from it.
    world: Any = field(default=None, repr=False, compare=False)

    def __getstate__(self) -> dict:
        # The world (C++ models) stays in this process: a pickled plan is its data.
        return {**self.__dict__, "world": None}

    def __post_init__(self):
        self.status = _plan_status(self.status)
        self.seed = int(self.seed)
        if len(self.joint_names) != 12:
            raise InputError(f"plan joint_names has {len(self.joint_names)} names, expected 12")
        self.joint_names = [str(n) for n in self.joint_names]
        if self.hand is not None and not (
            isinstance(self.hand, Mapping) and isinstance(self.hand.get("file"), str)
        ):
            raise InputError(f'plan hand must be {{"name": ..., "file": path}}, got {self.hand!r}')
        for arm, g in self.grasps.items():
            if _arm(arm, "grasps key") != g.arm:
                raise InputError(f"grasps[{arm!r}] is the {g.arm} arm's grasp")
            if self.parts and g.part not in self.parts:
                raise InputError(f"{arm} grasp holds part {g.part!r}, not among {list(self.parts)}")
        self.key_configurations = {
            str(k): _array(v, (12,), f"key configuration {k!r}")
            for k, v in self.key_configurations.items()
        }
        for k, v in self.timings.items():
            if not math.isfinite(float(v)):
                raise InputError(f"timing {k!r} is not finite: {v}")

    @property
    def ok(self) -> bool:
        """True when the plan succeeded."""
        return self.status == Status.success

    # ------------------------------------------------------------------ dict / JSON
    def to_dict(self, *, include_timings: bool = True) -> dict:
        """The plan as JSON-able builtins (the plan.json content; see :meth:`to_json`)."""
        d: dict[str, Any] = {
            "schema": SCHEMA,
            "schema_version": SCHEMA_VERSION,
            "status": self.status.label,
            "message": self.message,
            "seed": self.seed,
            "versions": dict(self.versions),
            "task": self.task,
            "robot": self.robot,
            "joint_names": list(self.joint_names),
            "parts": {
                n: {
                    "mesh": p.mesh,
                    "scale": p.scale,
                    "T_world_part": p.T_world_part,
                    **({} if p.placement is None else {"placement": dict(p.placement)}),
                }
                for n, p in self.parts.items()
            },
            "table": None
            if self.table is None
            else {
                "height": self.table.height,
                "size": list(self.table.size),
                "center_xy": list(self.table.center),
                "thickness": self.table.thickness,
            },
            "assembly": None
            if self.assembly is None
            else {
                "base": self.assembly.base,
                "other": self.assembly.other,
                "T_world_A": self.assembly.T_world_A,
                "T_world_B": self.assembly.T_world_B,
            },
            "grasps": {
                arm: {"part": g.part, "T_part_tcp": g.T_part_tcp, "width": g.width}
                for arm, g in self.grasps.items()
            },
            "key_configurations": {
                "order": list(self.key_configurations),
                "q": dict(self.key_configurations),
            },
            "trajectory": None if self.trajectory is None else _trajectory_dict(self.trajectory),
            "funnel": [
                {"stage": s.stage, "count": int(s.count), "reasons": dict(s.reasons)}
                for s in self.funnel
            ],
        }
        if self.hand is not None:  # only then: plans with the bundled hand read as before
            d["hand"] = dict(self.hand)
        if self.cycle is not None:
            d["cycle"] = self.cycle
        if self.regrasps:  # only then: direct plans read and write as before
            d["regrasps"] = list(self.regrasps)
        if self.regrasp_options:
            d["regrasp_options"] = [dict(o) for o in self.regrasp_options]
        if include_timings:
            d["timings"] = {k: float(v) for k, v in self.timings.items()}
        return _jsonable(d, "plan")

    def to_json(self, *, include_timings: bool = True) -> str:
        """plan.json text: sorted keys, floats rounded to 1e-9, one matrix row or trajectory
        sample per line. With ``include_timings=False`` the (run-dependent) ``timings`` block
        is left out, so the same task and seed always give the same string."""
        return _emit(self.to_dict(include_timings=include_timings), 0) + "\n"

    @classmethod
    def from_dict(cls, d: Mapping, *, base_dir: str | PathLike | None = None, where: str = "plan"):
        """Build a plan from :meth:`to_dict` output. Relative part mesh paths are resolved
        against ``base_dir``. Raises :class:`dualasm.InputError` naming the field."""
        if not isinstance(d, Mapping):
            raise InputError(f"{where}: expected a JSON object, got {type(d).__name__}")
        if d.get("schema") != SCHEMA:
            raise InputError(f"{where}: field 'schema' is {d.get('schema')!r}, expected {SCHEMA!r}")
        version = d.get("schema_version")
        if not isinstance(version, int) or version > SCHEMA_VERSION or version < 1:
            raise InputError(
                f"{where}: field 'schema_version' is {version!r}; this dualasm reads "
                f"versions 1..{SCHEMA_VERSION} (a newer dualasm wrote it?)"
            )
        field_name = "?"
        try:
            field_name = "parts"
            parts = {}
            for n, p in (d.get("parts") or {}).items():
                mesh = str(p["mesh"])
                if base_dir is not None and not Path(mesh).is_absolute():
                    mesh = str(Path(base_dir) / mesh)
                placement = p.get("placement")
                parts[n] = Part(
                    n, mesh, np.array(p["T_world_part"]), float(p.get("scale", 1.0)),
                    None if placement is None else dict(placement),
                )  # fmt: skip
            field_name = "hand"
            hand = _hand_from_dict(d.get("hand"), base_dir)
            field_name = "table"
            t = d.get("table")
            table = None if t is None else _table_from_dict(t)
            field_name = "assembly"
            a = d.get("assembly")
            assembly = None if a is None else AssemblyPose(**a)
            field_name = "grasps"
            grasps = {
                arm: Grasp(arm, g["part"], np.array(g["T_part_tcp"]), g["width"])
                for arm, g in (d.get("grasps") or {}).items()
            }
            field_name = "key_configurations"
            kc = d.get("key_configurations") or {"order": [], "q": {}}
            keys = {k: np.array(kc["q"][k]) for k in kc["order"]}
            field_name = "trajectory"
            tr = d.get("trajectory")
            traj = None if tr is None else _trajectory_from_dict(tr)
            field_name = "funnel"
            funnel = [
                FunnelStage(s["stage"], int(s["count"]), dict(s.get("reasons", {})))
                for s in d.get("funnel", [])
            ]
            field_name = "cycle"
            cycle = _cycle_from_dict(d.get("cycle"))
            field_name = "regrasps"
            regrasps = [_regrasp_from_dict(r, i) for i, r in enumerate(d.get("regrasps") or [])]
            field_name = "regrasp_options"
            regrasp_options = [_regrasp_option_from_dict(o, i)
                               for i, o in enumerate(d.get("regrasp_options") or [])]  # fmt: skip
            field_name = "status"
            return cls(
                status=d["status"],
                seed=d.get("seed", 0),
                task=d.get("task") or {},
                robot=d.get("robot") or {"name": "nextage"},
                hand=hand,
                joint_names=d.get("joint_names", list(NEXTAGE_JOINTS)),
                parts=parts,
                table=table,
                assembly=assembly,
                grasps=grasps,
                key_configurations=keys,
                trajectory=traj,
                funnel=funnel,
                timings=d.get("timings") or {},
                message=d.get("message", ""),
                versions=d.get("versions") or {},
                cycle=cycle,
                regrasps=regrasps,
                regrasp_options=regrasp_options,
            )
        except InputError as e:
            raise InputError(f"{where}: {e}") from None
        except (KeyError, TypeError, ValueError) as e:
            raise InputError(
                f"{where}: field {field_name!r} is malformed ({type(e).__name__}: {e})"
            ) from None

    # ------------------------------------------------------------------ files
    def save(
        self, out_dir: str | PathLike, *, robot=None, pictures=True, world=None
    ) -> dict[str, Path]:
        """Write ``plan.json``, ``trajectory.csv`` (when there is a trajectory) and, with
        ``pictures``, ``assembly.png``, ``keyframes.png``, ``joints.png`` and ``funnel.png``
        into ``out_dir`` (created). ``pictures`` may be a started
        :class:`dualasm.render.PlotWorker` to draw the plots with. ``world`` (the
        :class:`dualasm.World` the plan was made in; default :attr:`world`) gives the pictures
        its robot and part meshes, so no file is read again; else ``robot`` (a
        :class:`dualasm.Robot`), else both are rebuilt from the plan. Returns name → path of
        every file written.

        The folder ends up holding one complete plan or none, and nothing of an earlier
        plan. Everything is first written into a temporary folder beside ``out_dir``
        (``.<name>.tmp-*``; removed again if writing fails or is interrupted), then:

        - ``out_dir`` absent, or holding only dualasm output files (:data:`OUTPUT_FILES`:
          plan.json, trajectory.csv and the four pictures): the whole folder is replaced
          by the new one (two renames).
        - ``out_dir`` holding anything else too (your files, sub-folders; or it is a
          symlink, or the working directory): those are kept; plan.json is removed first,
          stale dualasm outputs of the earlier plan are deleted, the new files are moved in
          one by one (``os.replace``, each atomic) and plan.json comes last, so a
          plan.json always sits beside its own trajectory and pictures. This is also what
          happens when only ``out_dir`` itself is writable, not its parent (the temporary
          folder is then made inside it).

        Raises :class:`dualasm.InputError` when ``out_dir`` exists and is not a folder.
        """
        import os
        import secrets
        import shutil

        out = Path(out_dir)
        if out.exists() and not out.is_dir():
            raise InputError(f"output folder {out} exists and is not a folder")
        parent = out.absolute().parent
        tmp_name = f".{out.absolute().name[:32]}.tmp-{os.getpid()}-{secrets.token_hex(4)}"
        try:
            parent.mkdir(parents=True, exist_ok=True)
            tmp = parent / tmp_name
            tmp.mkdir()  # with the umask's mode: it becomes the output folder
        except OSError as e:
            tmp = out / tmp_name  # a folder we may write in but not beside: work inside it
            try:
                if not out.is_dir():
                    raise
                tmp.mkdir()
            except OSError:
                raise InputError(
                    f"output folder {out}: cannot create files in {parent} ({e.strerror})"
                ) from None
        try:
            names = {"plan": PLAN_FILE}
            (tmp / PLAN_FILE).write_text(self.to_json(), encoding="utf-8")
            if self.trajectory is not None:
                names["trajectory"] = TRAJECTORY_FILE
                write_trajectory_csv(self, tmp / TRAJECTORY_FILE)
            if pictures:
                from .render import save_plan_pictures

                plots = None if pictures is True else pictures
                world = world if world is not None else self.world
                drawn = save_plan_pictures(self, tmp, robot=robot, plots=plots, world=world)
                names.update({k: Path(p).name for k, p in drawn.items()})
            _move_outputs(tmp, out, set(names.values()))
        finally:
            shutil.rmtree(tmp, ignore_errors=True)
        return {k: out / name for k, name in names.items()}

    @classmethod
    def load(cls, path: str | PathLike) -> Plan:
        """Read a plan from ``plan.json`` (or the folder holding it)."""
        if not isinstance(path, (str, PathLike)):
            raise InputError(f"plan file must be a path, got {type(path).__name__}")
        p = Path(path)
        try:
            if p.is_dir():
                p = p / PLAN_FILE
            if not p.is_file():
                raise InputError(f"plan file not found: {p}")
            d = json.loads(p.read_text(encoding="utf-8"))
        except (json.JSONDecodeError, UnicodeDecodeError) as e:
            raise InputError(f"{p}: not valid JSON ({e})") from None
        except OSError as e:  # a name too long, a path through a file, no permission
            raise InputError(f"plan file {p}: {e.strerror}") from None
        except RecursionError:
            raise InputError(f"{p}: not valid JSON (nested too deeply)") from None
        return cls.from_dict(d, base_dir=p.parent, where=str(p))

    @property
    def hand_file(self) -> Path | None:
        """The plan's hand.json, or None for the bundled hand."""
        return None if self.hand is None else Path(self.hand["file"])

    def make_hand(self):
        """The :class:`dualasm.Hand` the plan was made with (see ``hand``)."""
        from .hand import Hand

        file = self.hand_file
        return Hand.robotiq_2f85() if file is None else Hand.from_json(file)

    def make_robot(self):
        """A :class:`dualasm.Robot` as described by ``self.robot``."""
        from .robot import Robot

        spec = self.robot or {}
        tcp = {"tcp": np.asarray(spec["tcp"], dtype=float)} if "tcp" in spec else {}
        if "urdf" in spec:
            kw = {}
            for key in ("package_dirs", "base_link", "held_joints", "initial_pose", "srdf"):
                if key in spec:
                    kw[key] = spec[key]
            if "tip_links" in spec:
                kw["tip_links"] = tuple(spec["tip_links"])
            return Robot.from_urdf(spec["urdf"], **kw, **tcp)
        if spec.get("name", "nextage") != "nextage":
            raise InputError(f"plan robot {spec!r}: unknown bundled robot (expected 'nextage')")
        return Robot.nextage(
            chest=float(spec.get("chest", 0.0)), initial_pose=spec.get("initial_pose"), **tcp
        )

    def part_poses(self, robot=None) -> dict[str, np.ndarray]:
        """T_world_part (T, 4, 4) of every part over the trajectory (T = samples).

        A part lies at its initial pose until its hand holds it; while held it follows the
        TCP (``T_world_tcp @ inv(T_part_tcp)``); once released it stays where it was left,
        except a part let go of at ``release_insert``: it sits in the other part and moves
        with it while the other hand holds that one (the product). A regrasped part
        (:attr:`regrasps`) follows the regrasping hand with the regrasp's grasp over the
        regrasp's samples and stays where it was put down; the direct motion takes it from
        there.
        Without a trajectory every part gets its initial pose, shape (1, 4, 4).
        """
        traj = self.trajectory
        n = 1 if traj is None else len(traj.times)
        poses = {name: np.repeat(p.T_world_part[None], n, axis=0) for name, p in self.parts.items()}
        if traj is None or not (self.grasps or self.regrasps):
            return poses
        robot = robot or self.make_robot()
        first = 0  # the direct motion's first sample: after the regrasps
        for r in self.regrasps:
            s, e = r["samples"]
            self._follow(poses[r["part"]], robot, r["arm"], r["grasp"]["T_part_tcp"], s, e + 1)
            poses[r["part"]][e + 1 :] = poses[r["part"]][e]  # left where it was put down
            first = max(first, e)
        for arm, g in self.grasps.items():
            if g.part in poses:
                self._follow(poses[g.part], robot, arm, g.T_part_tcp, first, n)
        self._carry_inserted(poses, traj)
        return poses

    def _follow(self, P, robot, arm: str, T_part_tcp, start: int, stop: int) -> None:
        """Samples start .. stop - 1 of part poses ``P``: with ``arm``'s TCP while its hand
        holds the part (grasp ``T_part_tcp``), else where it was last (P[start] before)."""
        traj, k = self.trajectory, ARMS.index(arm)
        held = traj.attached[:, k]
        if not held[start:stop].any():
            return
        T_tcp_part = np.linalg.inv(np.asarray(T_part_tcp, float))
        tip = robot.tcp_link(arm)
        for i in range(start, stop):
            if held[i]:
                P[i] = robot.link_pose(tip, traj.q[i]) @ T_tcp_part
            elif i > start:
                P[i] = P[i - 1]

    def _carry_inserted(self, poses: dict[str, np.ndarray], traj) -> None:
        """The cycle: a part its hand lets go of at ``release_insert`` sits in the other
        part, so it moves with it while the other hand holds that one (the product)."""
        seg = next((s for s in traj.segments if s.name == SegmentName.RELEASE_INSERT), None)
        if seg is None:
            return
        r = seg.start
        for k, arm in enumerate(ARMS):
            g, g_other = self.grasps.get(arm), self.grasps.get(ARMS[1 - k])
            if g is None or g_other is None or r + 1 >= len(traj.times):
                continue
            if not (traj.attached[r, k] and not traj.attached[r + 1, k]):
                continue
            X, Y = poses[g.part], poses[g_other.part]
            T_Y_X = np.linalg.inv(Y[r]) @ X[r]
            for i in range(r + 1, len(traj.times)):
                X[i] = Y[i] @ T_Y_X if traj.attached[i, 1 - k] else X[i - 1]


def _regrasp_option_from_dict(o, i: int) -> dict:
    """One entry of plan.json's ``regrasp_options``, checked."""
    where = f"regrasp_options[{i}]"
    out = {"kind": str(o["kind"]), "status": str(o["status"]), "chosen": bool(o["chosen"])}
    for key in ("regrasps", "duration"):
        v = o.get(key)
        if v is not None and not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
            raise InputError(f"{where}.{key} is {v!r}, expected a number >= 0 or null")
        out[key] = v
    return out


def _regrasp_from_dict(r, i: int) -> dict:
    """One entry of plan.json's ``regrasps`` with its poses as (4, 4) arrays, checked."""
    where = f"regrasps[{i}]"
    out = dict(r)
    _arm(out["arm"], f"{where}.arm")
    out["grasp"] = dict(out["grasp"])
    out["grasp"]["T_part_tcp"] = _pose(out["grasp"]["T_part_tcp"], f"{where}.grasp.T_part_tcp")
    for key in ("T_world_part_from", "T_world_part"):
        out[key] = _pose(out[key], f"{where}.{key}")
    if out.get("kind") == "handover":  # the receiving hand and its grasp
        _arm(out["receiving_arm"], f"{where}.receiving_arm")
        g = out["receiving_grasp"] = dict(out["receiving_grasp"])
        g["T_part_tcp"] = _pose(g["T_part_tcp"], f"{where}.receiving_grasp.T_part_tcp")
    s, e = (int(v) for v in out["samples"])
    if not 0 <= s <= e:
        raise InputError(f"{where}.samples [{s}, {e}] is not a sample range")
    out["samples"] = [s, e]
    return out


def _cycle_from_dict(c) -> dict | None:
    """plan.json's ``cycle`` with its place pose as a (4, 4) array."""
    if c is None:
        return None
    out = dict(c)
    if out.get("placed") is not None:
        out["placed"] = dict(out["placed"])
        out["placed"]["T_world_product"] = _array(
            out["placed"]["T_world_product"], (4, 4), "cycle.placed.T_world_product"
        )
    return out


# ------------------------------------------------------------------------ output folder
#: Every file :meth:`Plan.save` may write: the files it replaces or deletes as stale.
OUTPUT_FILES = frozenset(
    {PLAN_FILE, TRAJECTORY_FILE, "assembly.png", "keyframes.png", "joints.png", "funnel.png"}
)


def _move_outputs(tmp: Path, out: Path, names: set[str]) -> None:
    """Put the files ``names`` written in ``tmp`` into ``out`` (see :meth:`Plan.save`)."""
    import contextlib
    import os
    import shutil
    import tempfile

    if not os.path.lexists(out):
        try:
            os.rename(tmp, out)
            return
        except FileExistsError:  # created meanwhile: treat it like an existing folder
            pass
        except OSError as e:
            if not out.is_dir():
                raise InputError(f"output folder {out}: cannot create it ({e.strerror})") from e
    here = Path.cwd().resolve()
    real = out.resolve()
    whole = (
        tmp.parent != out
        and not out.is_symlink()
        and real != here
        and real not in here.parents
        and all(p.name in OUTPUT_FILES and p.is_file() for p in out.iterdir())
    )
    if whole:
        old = Path(tempfile.mkdtemp(prefix=f".{out.absolute().name[:32]}.old-", dir=tmp.parent))
        try:
            os.rename(out, old / "out")
        except OSError:  # e.g. a mount point: replace the files one by one instead
            pass
        else:
            try:
                os.rename(tmp, out)
            except BaseException:
                os.rename(old / "out", out)  # put the earlier plan back
                raise
            finally:
                shutil.rmtree(old, ignore_errors=True)
            return
        shutil.rmtree(old, ignore_errors=True)
    # Other files live here too: replace dualasm's files one by one, plan.json last.
    with contextlib.suppress(FileNotFoundError):
        os.unlink(out / PLAN_FILE)
    for name in sorted(OUTPUT_FILES - names):
        with contextlib.suppress(FileNotFoundError):
            os.unlink(out / name)
    for name in sorted(names - {PLAN_FILE}) + [PLAN_FILE]:
        os.replace(tmp / name, out / name)


# ------------------------------------------------------------------------ CSV
def write_trajectory_csv(plan: Plan, path: str | PathLike) -> Path:
    """Write ``time, <12 joint names>, right_gripper_width, left_gripper_width`` (s, rad, m),
    one row per sample, 9 decimals."""
    traj = plan.trajectory
    if traj is None:
        raise InputError("plan has no trajectory to write")
    cols = ["time", *plan.joint_names, *GRIPPER_COLUMNS]
    data = np.column_stack([traj.times, traj.q, traj.gripper_widths])
    data = np.where(np.round(data, _DECIMALS) == 0, 0.0, data)  # no "-0.000000000"
    lines = [",".join(cols)]
    lines += [",".join(f"{v:.{_DECIMALS}f}" for v in row) for row in data]
    p = Path(path)
    p.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return p


def read_trajectory_csv(path: str | PathLike) -> tuple[list[str], np.ndarray]:
    """(column names, data (T, 15)) from a trajectory.csv."""
    p = Path(path)
    lines = p.read_text(encoding="utf-8").splitlines()
    if not lines:
        raise InputError(f"{p}: empty trajectory CSV")
    cols = lines[0].split(",")
    data = np.array([[float(v) for v in ln.split(",")] for ln in lines[1:] if ln], dtype=float)
    return cols, data.reshape(-1, len(cols))


# ------------------------------------------------------------------------ helpers
def _trajectory_dict(t: Trajectory) -> dict:
    return {
        "times": t.times,
        "q": t.q,
        "gripper_widths": t.gripper_widths,
        "attached": t.attached.astype(bool).tolist(),
        "segments": [{"name": s.name, "start": s.start, "end": s.end} for s in t.segments],
    }


def _trajectory_from_dict(d: Mapping) -> Trajectory:
    return Trajectory(
        times=np.array(d["times"], dtype=float),
        q=np.array(d["q"], dtype=float),
        gripper_widths=np.array(d["gripper_widths"], dtype=float),
        segments=[
            Segment(s["name"], int(s["start"]), int(s["end"])) for s in d.get("segments", [])
        ],
        attached=None if d.get("attached") is None else np.array(d["attached"], dtype=bool),
    )


def _jsonable(x: Any, where: str) -> Any:
    """Builtins only: numpy arrays → nested lists, numpy scalars → Python, enums → values."""
    if isinstance(x, Mapping):
        return {str(k): _jsonable(v, f"{where}.{k}") for k, v in x.items()}
    if isinstance(x, enum.Enum):
        return x.value
    if isinstance(x, np.ndarray):
        if x.dtype.kind in "biu" or (x.dtype.kind == "f" and np.isfinite(x).all()):
            return x.tolist()  # builtins already; the slow path names a non-finite element
        return _jsonable(x.tolist(), where)
    if isinstance(x, (list, tuple)):
        return [_jsonable(v, f"{where}[{i}]") for i, v in enumerate(x)]
    if isinstance(x, (bool, np.bool_)):
        return bool(x)
    if isinstance(x, (int, np.integer)):
        return int(x)
    if isinstance(x, (float, np.floating)):
        v = float(x)
        if not math.isfinite(v):
            raise InputError(f"{where} is {v}: plan.json holds finite numbers only")
        return v
    if x is None or isinstance(x, str):
        return x
    if isinstance(x, PathLike):
        return str(x)
    raise InputError(f"{where} has a {type(x).__name__}, which plan.json cannot hold")


def _fmt_float(v: float) -> str:
    r = round(v, _DECIMALS)
    return "0.0" if r == 0 else repr(r)


def _scalar(x: Any) -> str:
    if isinstance(x, bool):
        return "true" if x else "false"
    if isinstance(x, int):
        return str(x)
    if isinstance(x, float):
        return _fmt_float(x)
    return json.dumps(x, ensure_ascii=False)


def _is_scalar(x: Any) -> bool:
    return x is None or isinstance(x, (bool, int, float, str))


def _emit(x: Any, level: int) -> str:
    """Deterministic JSON: dicts with sorted keys one per line, lists of scalars on one line
    (a matrix or trajectory block: one row per line)."""
    pad, inner = " " * level, " " * (level + 1)
    if isinstance(x, dict):
        if not x:
            return "{}"
        items = [f"{inner}{json.dumps(k)}: {_emit(x[k], level + 1)}" for k in sorted(x)]
        return "{\n" + ",\n".join(items) + "\n" + pad + "}"
    if isinstance(x, list):
        if not x:
            return "[]"
        if all(type(v) is float for v in x):  # a matrix row or trajectory sample
            return "[" + ", ".join(map(_fmt_float, x)) + "]"
        if all(_is_scalar(v) for v in x):
            return "[" + ", ".join(_scalar(v) for v in x) + "]"
        return "[\n" + ",\n".join(inner + _emit(v, level + 1) for v in x) + "\n" + pad + "]"
    return _scalar(x)
