"""Task files (TOML): the user's input, validated field by field.

A task names the robot, the hand, the table, the two parts (mesh, unit, pose on the table),
how they fit together and the search / planner settings. Everything but the parts and the
assembly has a default. See ``docs/task-file.md`` for the field reference.
"""

from __future__ import annotations

import difflib
import math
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
    T_world_part: np.ndarray  # (4, 4) initial pose on the table


@dataclass
class RobotSpec:
    name: str = "nextage"  # "nextage" or "urdf"
    urdf: Path | None = None
    package_dirs: list[Path] = field(default_factory=list)
    base_link: str = "WAIST"
    tip_links: tuple[str, str] = ("RARM_TCP", "LARM_TCP")
    chest: float = 0.0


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
class SearchSpec:
    method: str = "exhaustive"  # method1 | method2 | exhaustive
    level: int = 1  # icosphere subdivision level (12, 42, 162, 642 directions)
    spins: int = 8  # rotations about each direction
    budget: float = 10.0  # s
    max_solutions: int = 0  # 0 = all
    position: tuple[float, float, float] | None = None  # assembly point, m (None: default)
    workers: int = 2


@dataclass
class PlannerSpec:
    name: str = "rrtconnect"
    goal_bias: float = 0.3
    range: float = 0.0  # rad; 0 = OMPL's default
    shortcut_attempts: int = 500
    time_limit: float = 5.0  # s per 12-D segment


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

# Field schema: section -> {key: kind}. Kinds are checked by _Reader.
_SCHEMA: dict[str, dict[str, str]] = {
    "": {"seed": "int", "output": "str"},
    "robot": {
        "name": "str",
        "urdf": "path",
        "package_dirs": "paths",
        "base_link": "str",
        "tip_links": "str2",
        "chest": "float",
    },
    "hand": {"name": "str", "file": "path"},
    "table": {"height": "float", "size": "vec2", "center": "vec2", "thickness": "float"},
    "part": {"mesh": "path", "unit": "unit", "pose": "pose"},
    "assembly": {
        "base": "str",
        "other": "str",
        "pose": "pose",
        "direction": "vec3",
        "retreat": "float",
        "arm_for_base": "str",
    },
    "search": {
        "method": "str",
        "level": "int",
        "spins": "int",
        "budget": "float",
        "max_solutions": "int",
        "position": "vec3",
        "workers": "int",
    },
    "planner": {
        "name": "str",
        "goal_bias": "float",
        "range": "float",
        "shortcut_attempts": "int",
        "time_limit": "float",
    },
}
_SECTIONS = ["robot", "hand", "table", "parts", "assembly", "search", "planner"]
_CHOICES = {
    "robot.name": ("nextage", "urdf"),
    "hand.name": (BUNDLED_HAND,),
    "assembly.arm_for_base": ("right", "left", "auto"),
    "search.method": ("method1", "method2", "exhaustive"),
    "planner.name": ("rrt", "rrtconnect", "bitrrt", "rrtstar", "prm"),
}


def _did_you_mean(key: str, known) -> str:
    close = difflib.get_close_matches(key, list(known), n=1, cutoff=0.6)
    return f" (did you mean {close[0]!r}?)" if close else f" (known: {', '.join(sorted(known))})"


class _Reader:
    """Checks one table of the file against the schema, naming the file and dotted field."""

    def __init__(self, path: Path | None):
        self.path = path
        self.base = path.parent if path else Path.cwd()

    def fail(self, where: str, message: str):
        raise TaskError(f"{self.path or '<task>'}: {where}: {message}")

    def table(self, data: Any, where: str, schema: dict[str, str]) -> dict[str, Any]:
        if not isinstance(data, dict):
            self.fail(where, f"expected a table, got {type(data).__name__}")
        out = {}
        for key, value in data.items():
            name = f"{where}.{key}" if where else key
            if key not in schema:
                self.fail(name, "unknown key" + _did_you_mean(key, schema))
            out[key] = self.value(value, name, schema[key])
            if name in _CHOICES and out[key] not in _CHOICES[name]:
                choices = ", ".join(repr(c) for c in _CHOICES[name])
                self.fail(name, f"{out[key]!r} is not one of {choices}")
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
        if kind in ("vec2", "vec3"):
            return tuple(self.numbers(v, where, int(kind[-1])))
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
        if kind == "unit":
            return self.unit(v, where)
        if kind == "pose":
            return self.pose(v, where)
        raise AssertionError(kind)

    @staticmethod
    def _want(what: str, v: Any) -> str:
        return f"expected {what}, got {type(v).__name__} {v!r}"

    def number(self, v: Any, where: str) -> float:
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            self.fail(where, self._want("a number", v))
        if not math.isfinite(v):
            self.fail(where, f"{v} is not a finite number")
        return float(v)

    def numbers(self, v: Any, where: str, n: int) -> list[float]:
        if not isinstance(v, list) or len(v) != n:
            self.fail(where, self._want(f"a list of {n} numbers", v))
        return [self.number(x, f"{where}[{i}]") for i, x in enumerate(v)]

    def file(self, v: Any, where: str) -> Path:
        if not isinstance(v, str):
            self.fail(where, self._want("a file path", v))
        p = (self.base / v).resolve()
        if not p.is_file():
            self.fail(where, f"file {v!r} does not exist (looked for {p})")
        return p

    def folder(self, v: Any, where: str) -> Path:
        if not isinstance(v, str):
            self.fail(where, self._want("a folder path", v))
        p = (self.base / v).resolve()
        if not p.is_dir():
            self.fail(where, f"folder {v!r} does not exist (looked for {p})")
        return p

    def unit(self, v: Any, where: str) -> float:
        if isinstance(v, str):
            if v not in UNITS:
                self.fail(where, f"unknown unit {v!r}" + _did_you_mean(v, UNITS))
            return UNITS[v]
        scale = self.number(v, where)
        if scale <= 0:
            self.fail(where, f"a unit scale must be > 0, got {scale}")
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
        T[:3, 3] = self.numbers(v.get("xyz", [0.0, 0.0, 0.0]), f"{where}.xyz", 3)
        if "quat_xyzw" in v:
            T[:3, :3] = quat_xyzw_to_matrix(
                self.numbers(v["quat_xyzw"], f"{where}.quat_xyzw", 4),
                lambda m: self.fail(f"{where}.quat_xyzw", m),
            )
        else:
            T[:3, :3] = rpy_to_matrix(
                self.numbers(v.get("rpy", [0.0, 0.0, 0.0]), f"{where}.rpy", 3)
            )
        return T


def quat_xyzw_to_matrix(q, fail=None) -> np.ndarray:
    """Rotation matrix of a quaternion given as (qx, qy, qz, qw); normalised, must be non-zero."""
    x, y, z, w = (float(c) for c in q)
    n = math.sqrt(x * x + y * y + z * z + w * w)
    if n < 1e-9:
        msg = f"zero quaternion {list(q)}: give (qx, qy, qz, qw) with a non-zero norm"
        if fail:
            fail(msg)
        raise TaskError(msg)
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
    path = Path(path)
    if not path.is_file():
        raise TaskError(f"task file {str(path)!r} does not exist")
    try:
        data = tomllib.loads(path.read_text())
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as e:
        raise TaskError(f"{path}: not valid TOML: {e}") from None
    return task_from_dict(data, path)


def task_from_dict(data: dict, path: Path | None = None) -> Task:
    """Validate a task given as a dict (the parsed TOML); ``path`` resolves relative files."""
    r = _Reader(path)
    for key in data:
        if key not in _SECTIONS and key not in _SCHEMA[""]:
            r.fail(key, "unknown key" + _did_you_mean(key, _SECTIONS + list(_SCHEMA[""])))
    top = r.table({k: v for k, v in data.items() if k in _SCHEMA[""]}, "", _SCHEMA[""])
    if not 0 <= top.get("seed", 0) <= MAX_SEED:
        r.fail("seed", f"must be a whole number in 0..{MAX_SEED} (2**63 - 1), got {top['seed']}")
    robot = RobotSpec(**r.table(data.get("robot", {}), "robot", _SCHEMA["robot"]))
    if robot.name == "urdf" and robot.urdf is None:
        r.fail("robot.urdf", 'robot.name = "urdf" needs robot.urdf = "path/to/robot.urdf"')
    if robot.urdf is not None:
        robot.name = "urdf"
    hand = _hand(r, data.get("hand", {}))
    table_fields = r.table(data.get("table", {}), "table", _SCHEMA["table"])
    if min(table_fields.get("size", (1, 1))) <= 0:
        r.fail("table.size", f"extent must be > 0, got {list(table_fields['size'])}")
    if table_fields.get("thickness", 1) <= 0:
        r.fail("table.thickness", f"must be > 0 m, got {table_fields['thickness']}")
    table = Table(**table_fields)
    parts = _parts(r, data.get("parts"))
    assembly, arm = _assembly(r, data.get("assembly"), parts)
    search = SearchSpec(**r.table(data.get("search", {}), "search", _SCHEMA["search"]))
    if not 0 <= search.level <= 3:
        r.fail("search.level", f"icosphere level must be 0..3, got {search.level}")
    for key in ("spins", "workers"):
        if getattr(search, key) < 1:
            r.fail(f"search.{key}", f"must be >= 1, got {getattr(search, key)}")
    if search.spins >= 1 and 0 <= search.level <= 3:
        from .assembly import check_candidate_count

        try:
            check_candidate_count(search.level, search.spins)
        except InputError as e:
            r.fail("search.spins", str(e))
    if search.budget <= 0:
        r.fail("search.budget", f"must be > 0 s, got {search.budget}")
    planner = PlannerSpec(**r.table(data.get("planner", {}), "planner", _SCHEMA["planner"]))
    if not 0.0 <= planner.goal_bias <= 1.0:
        r.fail("planner.goal_bias", f"must be within [0, 1], got {planner.goal_bias}")
    if planner.time_limit <= 0:
        r.fail("planner.time_limit", f"must be > 0 s, got {planner.time_limit}")
    output = Path(top["output"]) if "output" in top else None
    return Task(
        path=path, parts=parts, assembly=assembly, arm_for_base=arm, robot=robot, hand=hand,
        table=table, search=search, planner=planner, seed=top.get("seed", 0), output=output,
        raw=data,
    )  # fmt: skip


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
            f"expected exactly two parts, got {len(data) if isinstance(data, dict) else data!r}",
        )
    parts = {}
    for name, spec in data.items():
        fields = r.table(spec, f"parts.{name}", _SCHEMA["part"])
        if "mesh" not in fields:
            r.fail(f"parts.{name}.mesh", "missing: the part's mesh file")
        parts[name] = PartSpec(
            name=name,
            mesh=fields["mesh"],
            unit=fields.get("unit", 1.0),
            T_world_part=fields.get("pose", np.eye(4)),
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
            r.fail(f"assembly.{key}", f"{f[key]!r} is not a part" + _did_you_mean(f[key], parts))
    if f["base"] == f["other"]:
        r.fail("assembly.other", "must differ from assembly.base")
    d = np.asarray(f["direction"])
    if np.linalg.norm(d) < 1e-9:
        r.fail("assembly.direction", "must be a non-zero vector")
    retreat = f.get("retreat", 0.07)
    if retreat <= 0:
        r.fail("assembly.retreat", f"must be > 0 m, got {retreat}")
    spec = AssemblySpec(f["base"], f["other"], f["pose"], d / np.linalg.norm(d), retreat)
    return spec, f.get("arm_for_base", "right")


def bundled_tasks() -> dict[str, Path]:
    """The sample tasks shipped with dualasm: name -> task file."""
    from ._paths import data_dir

    root = data_dir() / "meshes" / "parts"
    return {p.parent.name: p for p in sorted(root.glob("*/task.toml"))}
