"""Task files (TOML): the user's input, validated field by field.

A task names the robot, the hand, the table, the two parts (mesh, unit, pose on the table),
how they fit together and the search / planner settings. Everything but the parts and the
assembly has a default. See ``docs/task-file.md`` for the field reference.
"""

from __future__ import annotations

import dataclasses
import difflib
import errno
import math
import os
import stat
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ._core import InputError
from .mesh import UNITS
from .world import Table

if TYPE_CHECKING:  # the Hand reads meshes; importing it here would slow ``import dualasm``
    from .hand import Hand

try:  # Python 3.11+
    import tomllib
except ModuleNotFoundError:  # pragma: no cover - older Pythons
    import tomli as tomllib


class TaskError(InputError):
    """A task file that cannot be used: names the file and the field."""


@dataclass
class PartSpec:
    name: str
    mesh: Path
    unit: float
    T_world_part: np.ndarray  # (4, 4) initial pose on the table (placement "given")
    placement: str = "given"  # "given": pose as written; "auto": stable placements, tried
    resting: bool = True  # False: the part sits on a fixture, not the table top

    @property
    def spot(self) -> tuple[float, float]:
        """(x, y) m: where an automatic placement puts the part's centre of mass."""
        return float(self.T_world_part[0, 3]), float(self.T_world_part[1, 3])


@dataclass
class RobotSpec:
    name: str = "nextage"  # "nextage" or "urdf"
    urdf: Path | None = None
    package_dirs: list[Path] = field(default_factory=list)
    base_link: str = "WAIST"
    tip_links: tuple[str, str] = ("RARM_TCP", "LARM_TCP")
    chest: float = 0.0
    #: The home pose every plan starts from: 12 angles (rad) [RARM_JOINT0..5, LARM_JOINT0..5],
    #: the name of a group state of the SRDF, or None (the SRDF's "initial", else zeros).
    home: tuple[float, ...] | str | None = None
    srdf: Path | None = None  # disabled collision pairs and group states (absolute)
    #: T_tip_tcp (2, 4, 4) [right, left], m: the TCP relative to each tip link, or None.
    tcp: np.ndarray | None = None


BUNDLED_HAND = "robotiq_2f85"


@dataclass
class HandSpec:
    """The gripper on both wrists: the bundled one by ``name``, or a ``hand.json`` of one's
    own (``file``, absolute, resolved against the task file)."""

    name: str | None = BUNDLED_HAND  # None when ``file`` is given: its hand.json names it
    file: Path | None = None

    def make(self) -> Hand:
        """The :class:`dualasm.Hand` this spec names (reads the hand.json and its meshes)."""
        from .hand import Hand

        return Hand.robotiq_2f85() if self.file is None else Hand.from_json(self.file)


@dataclass
class AssemblySpec:
    base: str
    other: str
    T_base_other: np.ndarray  # (4, 4)
    direction: np.ndarray  # (3,) unit axis in the base frame along which `other` leaves
    retreat: float = 0.07  # m


@dataclass
class GraspsSpec:
    """``[grasps]``: the grasp planner's settings a user may set (the rest keep
    :class:`dualasm.GraspPlannerSettings`' defaults); all part of the grasp-DB key."""

    depth_steps: int = 3  # contact depths along the pad (1 = the pad centre only)
    friction: float = 0.5  # mu of the friction cone both contact normals must lie in
    border_margin: float = 0.002  # m, contacts keep this far inside facets / off sharp edges
    spacing: float = 0.010  # m, no two contacts closer
    penetration_tol: float = 0.001  # m, how far the fingers may sink into the part
    tip_margin: float = 0.0015  # m, the deepest contact this far short of the fingertips
    pose_angle: float = 0.3927  # rad, grasps closer than this (and spacing) are one grasp
    max_grasps: int = 0  # keep the best N per part (0 = all)
    time_budget: float = 60.0  # s per part, when it is planned (not read from the DB)

    def settings(self, seed: int):
        """The :class:`dualasm.GraspPlannerSettings` (with the task's ``seed``)."""
        from .grasps.planner import GraspPlannerSettings

        fields = {k: v for k, v in dataclasses.asdict(self).items() if k != "time_budget"}
        return GraspPlannerSettings(seed=seed, **fields)


@dataclass
class SearchSpec:
    method: str = "exhaustive"  # method1 | method2 | exhaustive
    level: int = 1  # icosphere subdivision level (12, 42, 162, 642 directions)
    spins: int = 8  # rotations about each direction
    time_budget: float = 10.0  # s, the search's termination budget (old key: budget)
    max_solutions: int = 0  # 0 = all
    position: tuple[float, float, float] | None = None  # assembly point, m (None: default)
    workers: int = 2


@dataclass
class PlannerSpec:
    name: str = "rrtconnect"
    goal_bias: float = 0.3
    range: float = 0.0  # rad; 0 = OMPL's default
    shortcut_attempts: int = 500
    time_budget: float = 5.0  # s per 12-D segment (old key: time_limit)


@dataclass
class CycleSpec:
    """``[cycle]``: what follows the insertion. ``release``: the inserting hand opens and
    backs off; ``place``: the other hand puts the assembled product down on the table (false:
    the plan ends holding it); ``home``: both arms go home; ``place_xy`` (m, world): where
    the product's centre of mass goes (None: where the base part started)."""

    release: bool = True
    place: bool = True
    home: bool = True
    place_xy: tuple[float, float] | None = None


@dataclass
class Task:
    path: Path | None
    parts: dict[str, PartSpec]
    assembly: AssemblySpec
    arm_for_base: str = "right"  # right | left | auto
    robot: RobotSpec = field(default_factory=RobotSpec)
    hand: HandSpec = field(default_factory=HandSpec)
    table: Table = field(default_factory=Table)
    search: SearchSpec = field(default_factory=SearchSpec)
    planner: PlannerSpec = field(default_factory=PlannerSpec)
    grasps: GraspsSpec = field(default_factory=GraspsSpec)
    cycle: CycleSpec = field(default_factory=CycleSpec)
    seed: int = 0
    output: Path | None = None
    raw: dict = field(default_factory=dict)  # the file as read, echoed into plan.json

    def make_hand(self) -> Hand:
        """The task's :class:`dualasm.Hand`. A hand.json that cannot be used raises a
        :class:`TaskError` naming the task file, ``hand.file`` and the hand file's own error."""
        try:
            return self.hand.make()
        except InputError as e:
            raise TaskError(f"{self.path or '<task>'}: hand.file: {e}") from None


#: Largest ``seed`` (TOML integers are signed 64-bit; the C++ core takes unsigned ones).
MAX_SEED = 2**63 - 1
#: Largest ``search.spins``, and most orientations (icosphere directions x spins) a search takes.
MAX_SPINS = 10_000
MAX_ORIENTATIONS = 100_000
#: Largest ``search.workers`` (threads).
MAX_WORKERS = 256
#: Largest value of a field the C++ core takes as a 32-bit ``int``.
MAX_INT32 = 2**31 - 1
#: Largest ``planner.time_budget`` (s per segment): a day.
MAX_TIME_LIMIT = 86_400.0
#: Largest magnitude of a length (m): positions, sizes and distances beyond 1 km are mistakes.
MAX_LENGTH = 1_000.0
#: Range of a quaternion's norm: far outside it, the numbers are a mistake, not a rotation.
QUAT_NORM_RANGE = (1e-6, 1e6)
#: Deepest nesting of arrays and tables in a task file (a task needs 4: parts.NAME.pose.xyz).
MAX_DEPTH = 16
#: Longest path component (bytes) and whole path (bytes) the file system takes (Linux).
NAME_MAX = 255
PATH_MAX = 4096

# Field schema: section -> {key: kind}. Kinds are checked by _Reader.
_SCHEMA: dict[str, dict[str, str]] = {
    "": {"seed": "int", "output": "outpath"},
    "robot": {
        "name": "str",
        "urdf": "path",
        "package_dirs": "paths",
        "base_link": "str",
        "tip_links": "str2",
        "chest": "float",
        "home": "home",
        "srdf": "path",
        "tcp": "tcp",
    },
    "hand": {"name": "str", "file": "path"},
    "table": {"height": "length", "size": "lvec2", "center": "lvec2", "thickness": "length"},
    "part": {"mesh": "path", "unit": "unit", "pose": "pose", "placement": "str", "resting": "bool"},
    "assembly": {
        "base": "str",
        "other": "str",
        "pose": "pose",
        "direction": "vec3",
        "retreat": "length",
        "arm_for_base": "str",
    },
    "search": {
        "method": "str",
        "level": "int",
        "spins": "int",
        "time_budget": "float",
        "budget": "float",
        "max_solutions": "int",
        "position": "lvec3",
        "workers": "int",
    },
    "grasps": {
        "depth_steps": "int",
        "friction": "float",
        "border_margin": "length",
        "spacing": "length",
        "penetration_tol": "length",
        "tip_margin": "length",
        "pose_angle": "float",
        "max_grasps": "int",
        "time_budget": "float",
    },
    "planner": {
        "name": "str",
        "goal_bias": "float",
        "range": "float",
        "shortcut_attempts": "int",
        "time_budget": "float",
        "time_limit": "float",
    },
    "cycle": {"release": "bool", "place": "bool", "home": "bool", "place_xy": "lvec2"},
}
_SECTIONS = ["robot", "hand", "table", "parts", "assembly", "grasps", "search", "planner",
             "cycle"]  # fmt: skip
#: Old key → today's name, per section: every time budget is called time_budget now.
_OLD_KEYS = {"search": {"budget": "time_budget"}, "planner": {"time_limit": "time_budget"}}
_CHOICES = {
    "robot.name": ("nextage", "urdf"),
    "hand.name": (BUNDLED_HAND,),
    "assembly.arm_for_base": ("right", "left", "auto"),
    "search.method": ("method1", "method2", "exhaustive"),
    "planner.name": ("rrt", "rrtconnect", "bitrrt", "rrtstar", "prm"),
}


def _did_you_mean(key: str, known) -> str:
    close = difflib.get_close_matches(str(key), [str(k) for k in known], n=1, cutoff=0.6)
    return f" (did you mean {close[0]!r}?)" if close else f" (known: {', '.join(sorted(known))})"


class _Reader:
    """Checks one table of the file against the schema, naming the file and dotted field."""

    def __init__(self, path: Path | None):
        self.path = path
        self.base = path.parent if path else Path.cwd()
        self.written: dict[str, str] = {}  # field → the (old) key the file used for it

    def renamed(self, fields: dict[str, Any], section: str) -> dict[str, Any]:
        """Old key names (:data:`_OLD_KEYS`) mapped to today's; both at once is an error."""
        for old, new in _OLD_KEYS.get(section, {}).items():
            if old in fields:
                if new in fields:
                    self.fail(f"{section}.{old}", f"give {section}.{new} or its old name, not both")
                fields[new] = fields.pop(old)
                self.written[f"{section}.{new}"] = f"{section}.{old}"
        return fields

    def key(self, name: str) -> str:
        """The key as the file wrote it (an old name, if it used one)."""
        return self.written.get(name, name)

    def fail(self, where: str, message: str):
        raise TaskError(f"{self.path or '<task>'}: {where}: {message}")

    def table(self, data: Any, where: str, schema: dict[str, str]) -> dict[str, Any]:
        if not isinstance(data, dict):
            self.fail(where, f"expected a table, got {type(data).__name__}")
        out = {}
        for key, value in data.items():
            name = f"{where}.{key}" if where else str(key)
            if key not in schema:
                self.fail(name, "unknown key" + _did_you_mean(key, schema))
            out[key] = self.value(value, name, schema[key])
            if name in _CHOICES and out[key] not in _CHOICES[name]:
                choices = ", ".join(repr(c) for c in _CHOICES[name])
                self.fail(name, f"{_show(out[key])} is not one of {choices}")
        return out

    def value(self, v: Any, where: str, kind: str):
        if kind == "str":
            return v if isinstance(v, str) else self.fail(where, self._want("a string", v))
        if kind == "int":
            if isinstance(v, bool) or not isinstance(v, int):
                self.fail(where, self._want("an integer", v))
            return v
        if kind == "float":
            return self.number(v, where)
        if kind == "length":
            return self.length(v, where)
        if kind in ("vec2", "vec3"):
            return tuple(self.numbers(v, where, int(kind[-1])))
        if kind in ("lvec2", "lvec3"):
            return tuple(self.lengths(v, where, int(kind[-1])))
        if kind == "str2":
            if not (isinstance(v, list) and len(v) == 2 and all(isinstance(s, str) for s in v)):
                self.fail(where, self._want("two strings [right, left]", v))
            return tuple(v)
        if kind == "path":
            return self.file(v, where)
        if kind == "paths":
            if not isinstance(v, list):
                self.fail(where, self._want("a list of folders", v))
            return [self.folder(p, f"{where}[{i}]") for i, p in enumerate(v)]
        if kind == "outpath":
            if not isinstance(v, str):
                self.fail(where, self._want("a folder path", v))
            self.path_text(v, where)
            return v
        if kind == "unit":
            return self.unit(v, where)
        if kind == "bool":
            return v if isinstance(v, bool) else self.fail(where, self._want("true or false", v))
        if kind == "pose":
            return self.pose(v, where)
        if kind == "home":
            return self.home(v, where)
        if kind == "tcp":
            return self.tcp(v, where)
        raise AssertionError(kind)

    def home(self, v: Any, where: str) -> tuple[float, ...] | str:
        """12 finite angles (rad), or a group-state name (checked when the robot is built)."""
        if isinstance(v, str):
            if not v:
                self.fail(where, "an empty group state name")
            return v
        if not isinstance(v, list) or len(v) != 12:
            self.fail(
                where,
                self._want("12 angles (rad) [RARM_JOINT0..5, LARM_JOINT0..5] or the name of "
                           "an SRDF group state", v)
                + (f" (a list of {len(v)})" if isinstance(v, list) else ""),
            )  # fmt: skip
        return tuple(self.number(x, f"{where}[{i}]") for i, x in enumerate(v))

    def tcp(self, v: Any, where: str) -> np.ndarray:
        """T_tip_tcp (2, 4, 4) [right, left]: one pose for both arms, or {right, left}."""
        if isinstance(v, dict) and ("right" in v or "left" in v):
            for key in v:
                if key not in ("right", "left"):
                    self.fail(
                        f"{where}.{key}", "unknown key" + _did_you_mean(key, ("right", "left"))
                    )
            for arm in ("right", "left"):
                if arm not in v:
                    self.fail(f"{where}.{arm}", "missing: give both right and left, or one pose "
                              "{ xyz, rpy } for both arms")  # fmt: skip
            return np.stack([self.pose(v[arm], f"{where}.{arm}") for arm in ("right", "left")])
        T = self.pose(v, where)
        return np.stack([T, T.copy()])

    @staticmethod
    def _want(what: str, v: Any) -> str:
        return f"expected {what}, got {type(v).__name__} {_show(v)}"

    def number(self, v: Any, where: str) -> float:
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            self.fail(where, self._want("a number", v))
        try:
            x = float(v)
        except OverflowError:  # an integer beyond the float range
            self.fail(where, f"{_show(v)} is too large a number")
        if not math.isfinite(x):
            self.fail(where, f"{x} is not a finite number")
        return x

    def length(self, v: Any, where: str) -> float:
        x = self.number(v, where)
        if abs(x) > MAX_LENGTH:
            self.fail(where, f"{x} m is beyond the {MAX_LENGTH:g} m any length of a task can be")
        return x

    def numbers(self, v: Any, where: str, n: int) -> list[float]:
        if not isinstance(v, list) or len(v) != n:
            self.fail(where, self._want(f"a list of {n} numbers", v))
        return [self.number(x, f"{where}[{i}]") for i, x in enumerate(v)]

    def lengths(self, v: Any, where: str, n: int) -> list[float]:
        self.numbers(v, where, n)
        return [self.length(x, f"{where}[{i}]") for i, x in enumerate(v)]

    def path_text(self, v: str, where: str) -> Path:
        """``v`` joined to the task's folder, checked for what no file system takes: a NUL
        byte (C would read the path only up to it), a name no file system can encode, a
        component over NAME_MAX bytes or a path over PATH_MAX bytes."""
        if "\x00" in v:
            self.fail(where, f"{_show(v)}: the path contains a NUL byte")
        joined = self.base / v
        try:
            raw = os.fsencode(joined)
        except UnicodeError:
            self.fail(where, f"{_show(v)}: not a valid file name (cannot be encoded)")
        long = max(raw.split(b"/"), key=len)
        if len(long) > NAME_MAX:
            self.fail(
                where,
                f"{_show(v)}: a path component is {len(long)} bytes long, over the "
                f"{NAME_MAX}-byte limit of a file name",
            )
        if len(raw) >= PATH_MAX:
            self.fail(
                where, f"{_show(v)}: the path is {len(raw)} bytes long, over the {PATH_MAX - 1}"
                "-byte limit of a path"
            )  # fmt: skip
        return joined

    def existing(self, v: Any, where: str, kind: str) -> Path:
        """The resolved path of an existing file (``kind`` "file") or folder ("folder")."""
        if not isinstance(v, str):
            self.fail(where, self._want(f"a {kind} path", v))
        joined = self.path_text(v, where)
        try:
            st = os.stat(joined)
            p = joined.resolve()
        except (OSError, RuntimeError) as e:  # RuntimeError: a symlink loop (Python < 3.13)
            code = getattr(e, "errno", None)
            if code == errno.ELOOP or isinstance(e, RuntimeError):
                self.fail(where, f"{kind} {_show(v)} is a symbolic link loop ({joined})")
            if code in (errno.ENOENT, errno.ENOTDIR, None):
                self.fail(where, f"{kind} {_show(v)} does not exist (looked for {joined})")
            if code == errno.ENAMETOOLONG:
                self.fail(where, f"{kind} {_show(v)}: the path is too long ({joined})")
            self.fail(where, f"{kind} {_show(v)} cannot be accessed: {e.strerror or e}")
        if kind == "file" and stat.S_ISDIR(st.st_mode):
            self.fail(where, f"file {_show(v)} is a directory, not a file ({p})")
        if kind == "file" and not stat.S_ISREG(st.st_mode):
            self.fail(where, f"file {_show(v)} is not a regular file ({p})")
        if kind == "folder" and not stat.S_ISDIR(st.st_mode):
            self.fail(where, f"folder {_show(v)} is not a folder ({p})")
        return p

    def file(self, v: Any, where: str) -> Path:
        return self.existing(v, where, "file")

    def folder(self, v: Any, where: str) -> Path:
        return self.existing(v, where, "folder")

    def unit(self, v: Any, where: str) -> float:
        if isinstance(v, str):
            if v not in UNITS:
                self.fail(where, f"unknown unit {_show(v)}" + _did_you_mean(v, UNITS))
            return UNITS[v]
        scale = self.number(v, where)
        if not 1e-6 <= scale <= 1e3:
            self.fail(
                where, f"a unit scale (m per file unit) must be within [1e-6, 1e3], got {scale}"
            )
        return scale

    def pose(self, v: Any, where: str) -> np.ndarray:
        if not isinstance(v, dict):
            self.fail(where, self._want("a table {xyz = [...], rpy = [...] or quat_xyzw}", v))
        for key in v:
            if key not in ("xyz", "rpy", "quat_xyzw"):
                self.fail(
                    f"{where}.{key}",
                    "unknown key" + _did_you_mean(key, ("xyz", "rpy", "quat_xyzw")),
                )
        if "rpy" in v and "quat_xyzw" in v:
            self.fail(where, "give either rpy or quat_xyzw, not both")
        T = np.eye(4)
        T[:3, 3] = self.lengths(v.get("xyz", [0.0, 0.0, 0.0]), f"{where}.xyz", 3)
        if "quat_xyzw" in v:
            q = self.numbers(v["quat_xyzw"], f"{where}.quat_xyzw", 4)
            n = math.hypot(*q)
            lo, hi = QUAT_NORM_RANGE
            if n != 0 and not lo <= n <= hi:
                self.fail(
                    f"{where}.quat_xyzw",
                    f"quaternion {q} has norm {n:.3g}, outside [{lo:g}, {hi:g}]: give "
                    "(qx, qy, qz, qw) of about unit norm",
                )
            T[:3, :3] = quat_xyzw_to_matrix(q, lambda m: self.fail(f"{where}.quat_xyzw", m))
        else:
            T[:3, :3] = rpy_to_matrix(
                self.numbers(v.get("rpy", [0.0, 0.0, 0.0]), f"{where}.rpy", 3)
            )
        return T


def _show(v: Any, limit: int = 80) -> str:
    """``repr(v)`` cut to ``limit`` characters (a value from a file can be any size; an int
    of more than 4300 digits has no repr at all)."""
    if isinstance(v, int) and not isinstance(v, bool) and v.bit_length() > 256:
        return f"<an integer of {v.bit_length()} bits>"
    if isinstance(v, (list, dict)) and len(v) > 8:
        return f"<a {'list' if isinstance(v, list) else 'table'} of {len(v)} items>"
    try:
        text = repr(v)
    except (ValueError, RecursionError):
        return f"<a {type(v).__name__}>"
    return text if len(text) <= limit else text[: limit - 3] + "..."


def quat_xyzw_to_matrix(q, fail=None) -> np.ndarray:
    """Rotation matrix of a quaternion given as (qx, qy, qz, qw); normalised, must be non-zero.
    Scaled by its largest component first, so no norm overflows or underflows."""
    x, y, z, w = (float(c) for c in q)
    big = max(abs(x), abs(y), abs(z), abs(w))
    if not math.isfinite(big) or big == 0.0:
        msg = (
            f"zero quaternion {list(q)}: give (qx, qy, qz, qw) with a non-zero norm"
            if big == 0.0
            else f"quaternion {list(q)} is not finite"
        )
        if fail:
            fail(msg)
        raise TaskError(msg)
    x, y, z, w = x / big, y / big, z / big, w / big
    n = math.sqrt(x * x + y * y + z * z + w * w)  # within [1, 2]
    x, y, z, w = x / n, y / n, z / n, w / n
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def rpy_to_matrix(rpy) -> np.ndarray:
    """URDF convention: R = Rz(yaw) Ry(pitch) Rx(roll), angles in rad."""
    r, p, y = rpy
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def load_task(path) -> Task:
    """Read and validate a task file. Raises :class:`TaskError` naming the file and field."""
    try:
        text_path = os.fsdecode(os.fspath(path))
    except (TypeError, UnicodeError):
        raise TaskError(f"task file {path!r}: not a file path") from None
    if "\x00" in text_path:
        raise TaskError(f"task file {text_path!r}: the path contains a NUL byte")
    path = Path(text_path)
    try:
        st = os.stat(path)
    except (OSError, ValueError) as e:
        code = getattr(e, "errno", None)
        why = {
            errno.ELOOP: "is a symbolic link loop",
            errno.ENAMETOOLONG: "has too long a path",
            errno.EACCES: "cannot be accessed (permission denied)",
        }.get(code, "does not exist")
        raise TaskError(f"task file {str(path)!r} {why}") from None
    if stat.S_ISDIR(st.st_mode):
        raise TaskError(f"task file {str(path)!r} is a directory, not a file")
    if not stat.S_ISREG(st.st_mode):
        raise TaskError(f"task file {str(path)!r} is not a regular file")
    try:
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError as e:
        raise TaskError(f"{path}: not valid TOML: {e}") from None
    except OSError as e:
        raise TaskError(f"{path}: cannot be read: {e.strerror or e}") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise TaskError(f"{path}: not valid TOML: {e}") from None
    except RecursionError:  # arrays or inline tables nested ~300 deep: tomllib recurses
        where = _statement_where(text, deeper_than=MAX_DEPTH) or "<unknown field>"
        raise TaskError(
            f"{path}: {where}: arrays or inline tables nested more than {MAX_DEPTH} levels deep"
        ) from None
    except ValueError as e:  # an integer of more than 4300 digits
        where = _statement_where(text)
        raise TaskError(f"{path}: {where or '<unknown field>'}: not a usable number: {e}") from None
    return task_from_dict(data, path)


def _statement_where(text: str, *, deeper_than: int | None = None) -> str | None:
    """Where in a TOML text tomllib's field-less error lies: the dotted key (with the keys of
    inline tables inside the value) at which arrays and inline tables first nest more than
    ``deeper_than`` deep, or else (``deeper_than`` None) the key whose value holds a number
    too long to read. A small scanner: strings, comments, headers, keys and brackets."""
    table, i, n = "", 0, len(text)

    def skip_string(i: int) -> int:  # i at a quote; returns the index after the string
        q = text[i]
        if text.startswith(q * 3, i):
            end = i + 3
            while end < n:
                if q == '"' and text[end] == "\\":
                    end += 2
                    continue
                if text.startswith(q * 3, end):
                    return end + 3
                end += 1
            return n
        end = i + 1
        while end < n and text[end] not in (q, "\n"):
            end += 2 if q == '"' and text[end] == "\\" else 1
        return end + 1

    def read_key(i: int, stop: str) -> tuple[str, int]:  # the dotted key up to ``=``
        start = i
        while i < n and text[i] not in stop:
            i = skip_string(i) if text[i] in "\"'" else i + 1
        return ".".join(k.strip() for k in text[start:i].split(".")), i + 1

    def skip_comment(i: int) -> int:
        i = text.find("\n", i)
        return n if i < 0 else i

    while i < n:
        c = text[i]
        if c in " \t\r\n":
            i += 1
        elif c == "#":
            i = skip_comment(i)
        elif c == "[":  # a table header
            end = skip_comment(i)
            header = text[i:end].split("#")[0].strip().strip("[]").strip()
            table = ".".join(k.strip() for k in header.split("."))
            i = end
        else:  # key = value
            key, i = read_key(i, "=\n")
            where = f"{table}.{key}" if table else key
            stack: list[list] = []  # open brackets: [bracket, key of the inline-table entry]
            expect_key, run = False, 0
            while i < n:
                c = text[i]
                if expect_key and c not in " \t\r\n,}":
                    stack[-1][1], i = read_key(i, "=}\n")
                    expect_key = False
                    continue
                if c in "\"'":
                    i = skip_string(i)
                    continue
                if c == "#":
                    i = skip_comment(i)
                    continue
                run = run + 1 if c.isalnum() or c == "_" else 0
                if deeper_than is None and run > 4000:
                    return where
                if c in "[{":
                    stack.append([c, None])
                    expect_key = c == "{"
                    if deeper_than is not None and len(stack) > deeper_than:
                        return ".".join([where] + [k for b, k in stack if b == "{" and k])
                elif c in "]}":
                    if stack:
                        stack.pop()
                elif c == "," and stack and stack[-1][0] == "{":
                    expect_key = True
                elif c == "\n" and not stack:
                    break
                i += 1
    return None


def _check_depth(r: _Reader, data: dict) -> None:
    """No value nests arrays and tables more than MAX_DEPTH deep (the checks and plan.json's
    writer recurse into values); walked without recursion. The field named is the dotted key
    down to the first array (or to the depth where the limit is passed)."""
    stack = [(v, str(k), 1, False) for k, v in data.items()]
    while stack:
        v, where, depth, in_list = stack.pop()
        if depth > MAX_DEPTH:
            r.fail(where, f"arrays or tables nested more than {MAX_DEPTH} levels deep")
        if isinstance(v, dict):
            stack += [(x, where if in_list else f"{where}.{k}", depth + 1, in_list)
                      for k, x in v.items()]  # fmt: skip
        elif isinstance(v, list):
            stack += [(x, where, depth + 1, True) for x in v]


def task_from_dict(data: dict, path: Path | None = None) -> Task:
    """Validate a task given as a dict (the parsed TOML); ``path`` resolves relative files."""
    r = _Reader(path)
    if not isinstance(data, dict):
        r.fail("<task>", f"expected a table, got {type(data).__name__}")
    for key in data:
        if not isinstance(key, str):
            r.fail(_show(key), "a key must be a string")
        if key not in _SECTIONS and key not in _SCHEMA[""]:
            r.fail(key, "unknown key" + _did_you_mean(key, _SECTIONS + list(_SCHEMA[""])))
    _check_depth(r, data)
    top = r.table({k: v for k, v in data.items() if k in _SCHEMA[""]}, "", _SCHEMA[""])
    if not 0 <= top.get("seed", 0) <= MAX_SEED:
        r.fail("seed", f"must be a whole number in 0..{MAX_SEED} (2**63 - 1), got "
               f"{_show(top['seed'])}")  # fmt: skip
    robot = RobotSpec(**r.table(data.get("robot", {}), "robot", _SCHEMA["robot"]))
    if robot.name == "urdf" and robot.urdf is None:
        r.fail("robot.urdf", 'robot.name = "urdf" needs robot.urdf = "path/to/robot.urdf"')
    if robot.urdf is not None:
        robot.name = "urdf"
    if robot.srdf is not None and robot.name == "nextage":
        r.fail(
            "robot.srdf",
            "the bundled Nextage has its own SRDF (urdf/nextage_open_2f85.srdf); another SRDF "
            "goes with its own robot.urdf",
        )
    hand = _hand(r, data.get("hand", {}))
    table_fields = r.table(data.get("table", {}), "table", _SCHEMA["table"])
    if min(table_fields.get("size", (1, 1))) <= 0:
        r.fail("table.size", f"extent must be > 0, got {list(table_fields['size'])}")
    if table_fields.get("thickness", 1) <= 0:
        r.fail("table.thickness", f"must be > 0 m, got {table_fields['thickness']}")
    table = Table(**table_fields)
    parts = _parts(r, data.get("parts"))
    assembly, arm = _assembly(r, data.get("assembly"), parts)
    search = SearchSpec(
        **r.renamed(r.table(data.get("search", {}), "search", _SCHEMA["search"]), "search")
    )
    _check_search(r, search)
    planner = PlannerSpec(
        **r.renamed(r.table(data.get("planner", {}), "planner", _SCHEMA["planner"]), "planner")
    )
    _check_planner(r, planner)
    grasps = GraspsSpec(**r.table(data.get("grasps", {}), "grasps", _SCHEMA["grasps"]))
    _check_grasps(r, grasps, top.get("seed", 0))
    cycle = CycleSpec(**r.table(data.get("cycle", {}), "cycle", _SCHEMA["cycle"]))
    _check_cycle(r, cycle, table, data.get("cycle", {}))
    output = Path(top["output"]) if "output" in top else None
    return Task(
        path=path, parts=parts, assembly=assembly, arm_for_base=arm, robot=robot, hand=hand,
        table=table, search=search, planner=planner, grasps=grasps, cycle=cycle,
        seed=top.get("seed", 0), output=output, raw=data,
    )  # fmt: skip


def _check_grasps(r: _Reader, grasps: GraspsSpec, seed) -> None:
    """The bounds :class:`dualasm.GraspPlannerSettings` puts on the same settings, named as
    the task file's fields."""
    if not 0 < grasps.time_budget <= MAX_TIME_LIMIT:
        r.fail(
            "grasps.time_budget",
            f"must be > 0 s and at most {MAX_TIME_LIMIT:g} s (a day), got {grasps.time_budget}",
        )
    for key, hi in (("depth_steps", 100), ("max_grasps", MAX_INT32)):
        low = 1 if key == "depth_steps" else 0
        if not low <= getattr(grasps, key) <= hi:
            r.fail(f"grasps.{key}", f"must be a whole number in {low}..{hi}, got "
                   f"{_show(getattr(grasps, key))}")  # fmt: skip
    try:
        grasps.settings(seed if isinstance(seed, int) and 0 <= seed <= MAX_SEED else 0)
    except InputError as e:  # "GraspPlannerSettings.<field> must be ...": name the task's key
        message = str(e)
        field_name = message.split(" ", 1)[0].split(".", 1)[-1]
        r.fail(f"grasps.{field_name}", message.split(" ", 1)[1])


def _check_cycle(r: _Reader, cycle: CycleSpec, table: Table, given: dict) -> None:
    """Placing and going home need the inserting hand to let go first; a place position lies
    on the table top."""
    for key in ("place", "home"):
        if getattr(cycle, key) and not cycle.release and key in given:
            r.fail(f"cycle.{key}", f"{key} = true needs cycle.release = true (the inserting "
                   "hand lets go of its part first)")  # fmt: skip
    if not cycle.release:  # the defaults of place and home follow release = false
        cycle.place = cycle.home = False
    if cycle.place_xy is None:
        return
    if not cycle.place:
        r.fail("cycle.place_xy", "a place position needs cycle.place = true")
    (cx, cy), (sx, sy) = table.center, table.size
    x, y = cycle.place_xy
    if abs(x - cx) > sx / 2 or abs(y - cy) > sy / 2:
        r.fail("cycle.place_xy", f"[{x:g}, {y:g}] m is off the table top (x {cx - sx / 2:g}.."
               f"{cx + sx / 2:g}, y {cy - sy / 2:g}..{cy + sy / 2:g} m)")  # fmt: skip


def _check_search(r: _Reader, search: SearchSpec) -> None:
    if not 0 <= search.level <= 3:
        r.fail("search.level", f"icosphere level must be 0..3, got {_show(search.level)}")
    for key in ("spins", "workers"):
        if getattr(search, key) < 1:
            r.fail(f"search.{key}", f"must be >= 1, got {_show(getattr(search, key))}")
    if search.spins > MAX_SPINS:
        r.fail("search.spins", f"at most {MAX_SPINS:,} spins, got {_show(search.spins)}")
    directions = 10 * 4**search.level + 2
    if directions * search.spins > MAX_ORIENTATIONS:
        r.fail(
            "search.spins",
            f"level {search.level} ({directions} directions) x {search.spins} spins = "
            f"{directions * search.spins:,} orientations, over the {MAX_ORIENTATIONS:,} a "
            f"search takes: at most {MAX_ORIENTATIONS // directions} spins at this level",
        )
    if search.workers > MAX_WORKERS:
        r.fail("search.workers", f"at most {MAX_WORKERS} threads, got {_show(search.workers)}")
    if search.time_budget <= 0:
        r.fail(r.key("search.time_budget"), f"must be > 0 s, got {search.time_budget}")
    if not 0 <= search.max_solutions <= MAX_INT32:
        r.fail(
            "search.max_solutions",
            f"must be a whole number in 0..{MAX_INT32} (0 = all), got "
            f"{_show(search.max_solutions)}",
        )


def _check_planner(r: _Reader, planner: PlannerSpec) -> None:
    """The bounds :func:`dualasm.plan_motion` (its C++ options) puts on the same settings."""
    if not 0.0 <= planner.goal_bias <= 1.0:
        r.fail("planner.goal_bias", f"must be within [0, 1], got {planner.goal_bias}")
    if not 0 < planner.time_budget <= MAX_TIME_LIMIT:
        r.fail(
            r.key("planner.time_budget"),
            f"must be > 0 s and at most {MAX_TIME_LIMIT:g} s (a day), got {planner.time_budget}",
        )
    if planner.range < 0:
        r.fail(
            "planner.range", f"must be >= 0 rad (0 = the planner's default), got {planner.range}"
        )
    if not 0 <= planner.shortcut_attempts <= MAX_INT32:
        r.fail(
            "planner.shortcut_attempts",
            f"must be a whole number in 0..{MAX_INT32}, got {_show(planner.shortcut_attempts)}",
        )


def _hand(r: _Reader, data: Any) -> HandSpec:
    fields = r.table(data, "hand", _SCHEMA["hand"])
    if "name" in fields and "file" in fields:
        # A file's hand is named inside its hand.json: a second name here could only disagree.
        r.fail("hand", "give either name (the bundled hand) or file (a hand.json), not both")
    if "file" in fields:
        return HandSpec(name=None, file=fields["file"])
    return HandSpec(**fields)


def _parts(r: _Reader, data: Any) -> dict[str, PartSpec]:
    if data is None:
        r.fail("parts", "missing: a task needs two parts, e.g. [parts.block] mesh = 'block.stl'")
    if not isinstance(data, dict) or len(data) != 2:
        r.fail(
            "parts",
            "expected exactly two parts, got "
            + (str(len(data)) if isinstance(data, dict) else _show(data)),
        )
    parts = {}
    for name, spec in data.items():
        fields = r.table(spec, f"parts.{name}", _SCHEMA["part"])
        if "mesh" not in fields:
            r.fail(f"parts.{name}.mesh", "missing: the part's mesh file")
        placement = fields.get("placement", "given")
        if placement not in ("given", "auto"):
            r.fail(f"parts.{name}.placement", f"{_show(placement)} is not one of 'given', 'auto'")
        pose = fields.get("pose")
        if placement == "auto":
            if pose is None:
                r.fail(
                    f"parts.{name}.pose",
                    "missing: placement = 'auto' needs pose.xyz, the point of the table (x, y; "
                    "z is ignored) the part's centre of mass goes to",
                )
            if not np.allclose(pose[:3, :3], np.eye(3), atol=1e-12):
                r.fail(
                    f"parts.{name}.pose",
                    "with placement = 'auto' the rotation comes from the part's stable "
                    "placements: give pose.xyz only",
                )
        parts[name] = PartSpec(
            name=name,
            mesh=fields["mesh"],
            unit=fields.get("unit", 1.0),
            T_world_part=np.eye(4) if pose is None else pose,
            placement=placement,
            resting=fields.get("resting", True),
        )
    return parts


def _assembly(r: _Reader, data: Any, parts: dict[str, PartSpec]) -> tuple[AssemblySpec, str]:
    if data is None:
        r.fail("assembly", "missing: say which part is the base and where the other goes")
    f = r.table(data, "assembly", _SCHEMA["assembly"])
    for key in ("base", "other", "pose", "direction"):
        if key not in f:
            r.fail(f"assembly.{key}", "missing")
    for key in ("base", "other"):
        if f[key] not in parts:
            r.fail(
                f"assembly.{key}", f"{_show(f[key])} is not a part" + _did_you_mean(f[key], parts)
            )
    if f["base"] == f["other"]:
        r.fail("assembly.other", "must differ from assembly.base")
    d = np.asarray(f["direction"], dtype=float)
    norm = math.hypot(*d)  # no overflow: [0, 0, 1e300] has norm 1e300, not inf
    if norm == 0.0:
        r.fail("assembly.direction", "must be a non-zero vector")
    lo, hi = QUAT_NORM_RANGE
    if not lo <= norm <= hi:
        r.fail(
            "assembly.direction",
            f"{list(f['direction'])} has length {norm:.3g}, outside [{lo:g}, {hi:g}]: give an "
            "axis of about unit length",
        )
    retreat = f.get("retreat", 0.07)
    if retreat <= 0:
        r.fail("assembly.retreat", f"must be > 0 m, got {retreat}")
    spec = AssemblySpec(f["base"], f["other"], f["pose"], d / norm, retreat)
    return spec, f.get("arm_for_base", "right")


def bundled_tasks() -> dict[str, Path]:
    """The sample tasks shipped with dualasm: name -> task file."""
    from ._paths import data_dir

    root = data_dir() / "meshes" / "parts"
    return {p.parent.name: p for p in sorted(root.glob("*/task.toml"))}
