"""Task-file validation against bad input (issue 14, items 15 and 7, and the property test):
every bad value is a TaskError naming the file and the dotted field, never another exception,
a silent change of meaning or a plan of an impossible scene."""

from __future__ import annotations

import datetime
import math
import os
import shutil
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import pytest

import dualasm
from dualasm.pipeline import make_robot
from dualasm.task import (
    TaskError,
    bundled_tasks,
    load_task,
    quat_xyzw_to_matrix,
    task_from_dict,
    tomllib,
)
from dualasm.world import World

REPO = Path(__file__).resolve().parents[2]
PEG_HOLE = bundled_tasks()["peg_hole"]
NEXTAGE_URDF = REPO / "urdf" / "nextage_open_2f85.urdf"
MAX_DEPTH = 16  # dualasm.task.MAX_DEPTH: arrays and tables nest at most this deep


def write_task(folder: Path, old: str = "", new: str = "", text: str | None = None) -> Path:
    """The peg-and-hole task in ``folder`` (with its meshes), ``old`` replaced by ``new``."""
    text = PEG_HOLE.read_text() if text is None else text
    if old:
        assert old in text, old
        text = text.replace(old, new, 1)
    for stl in ("block.stl", "peg.stl"):
        if not (folder / stl).exists():
            shutil.copy(PEG_HOLE.parent / stl, folder / stl)
    path = folder / "task.toml"
    path.write_text(text)
    return path


def rejected(path: Path, field: str, message: str = "") -> TaskError:
    """load_task(path) raises a TaskError naming the file and ``field`` (then ``message``)."""
    with pytest.raises(TaskError) as info:
        load_task(path)
    text = str(info.value)
    assert text.startswith(f"{path}: {field}: "), text
    assert message in text, text
    return info.value


def peg_dict() -> dict:
    return tomllib.loads(PEG_HOLE.read_text())


# ------------------------------------------------------------------ item 15: untyped errors
@pytest.mark.parametrize(
    ("old", "new", "field"),
    [
        ("seed = 0", "seed = {deep}", "seed"),
        ("[search]\n", "[search]\nposition = {deep}\n", "search.position"),
        ("xyz = [0.40, 0.18, -0.19]", "xyz = {deep}", "parts.peg.pose.xyz"),
        # Inside inline tables, the keys down to the depth where the limit is passed.
        ("[planner]\n", "[planner]\nrange = {deep_table}\n", "planner.range" + ".a" * MAX_DEPTH),
    ],
)
def test_arrays_nested_2000_deep_are_a_task_error(tmp_path, old, new, field):
    deep = "[" * 2000 + "]" * 2000
    deep_table = "{a = " * 2000 + "1" + "}" * 2000
    path = write_task(tmp_path, old, new.format(deep=deep, deep_table=deep_table))
    rejected(path, field, f"nested more than {MAX_DEPTH} levels deep")


@pytest.mark.parametrize("depth", [MAX_DEPTH + 1, 300, 2000])
def test_deep_values_given_as_a_dict_are_a_task_error(depth):
    value: list = []
    for _ in range(depth):
        value = [value]
    with pytest.raises(TaskError, match=r"seed: arrays or tables nested more than 16"):
        task_from_dict({**peg_dict(), "seed": value}, PEG_HOLE)
    deep_table: dict = {}
    for _ in range(depth):
        deep_table = {"a": deep_table}
    with pytest.raises(TaskError, match=r"search(\.a)*: arrays or tables nested more than 16"):
        task_from_dict({**peg_dict(), "search": deep_table}, PEG_HOLE)


def test_an_integer_too_long_to_read_names_its_field(tmp_path):
    path = write_task(tmp_path, "spins = 8", "spins = " + "9" * 5000)
    rejected(path, "search.spins", "not a usable number")
    with pytest.raises(TaskError, match=r"search\.budget: .*too large a number"):
        task_from_dict({**peg_dict(), "search": {"budget": 10**400}}, PEG_HOLE)
    with pytest.raises(TaskError, match=r"search\.spins: at most 10,000 spins, got <an integer"):
        task_from_dict({**peg_dict(), "search": {"spins": 10**5000}}, PEG_HOLE)


def test_a_billion_spins_are_refused_naming_the_cap(tmp_path):
    path = write_task(tmp_path, "spins = 8", "spins = 1000000000")
    rejected(path, "search.spins", "at most 10,000 spins, got 1000000000")
    # Under the cap but more orientations than a search takes: also named, with the most.
    path = write_task(tmp_path, "spins = 8", "spins = 9000")
    rejected(path, "search.spins", "378,000 orientations, over the 100,000")


def test_a_mesh_path_that_is_a_symlink_loop(tmp_path):
    os.symlink(tmp_path / "loop.stl", tmp_path / "loop.stl")
    path = write_task(tmp_path, 'mesh = "peg.stl"', 'mesh = "loop.stl"')
    rejected(path, "parts.peg.mesh", "is a symbolic link loop")
    os.symlink(tmp_path / "b.stl", tmp_path / "a.stl")
    os.symlink(tmp_path / "a.stl", tmp_path / "b.stl")
    path = write_task(tmp_path, 'mesh = "peg.stl"', 'mesh = "a.stl"')
    rejected(path, "parts.peg.mesh", "is a symbolic link loop")


def test_mesh_paths_too_long_for_the_file_system(tmp_path):
    path = write_task(tmp_path, 'mesh = "peg.stl"', f'mesh = "{"p" * 256}.stl"')
    rejected(path, "parts.peg.mesh", "a path component is 260 bytes long, over the 255-byte")
    path = write_task(tmp_path, 'mesh = "peg.stl"', f'mesh = "{"é" * 128}.stl"')  # 2 bytes each
    rejected(path, "parts.peg.mesh", "a path component is 260 bytes long")
    long = "/".join(["d" * 200] * 25)
    path = write_task(tmp_path, 'mesh = "peg.stl"', f'mesh = "{long}/peg.stl"')
    rejected(path, "parts.peg.mesh", "over the 4095-byte limit of a path")


@pytest.mark.parametrize(
    ("old", "new", "field"),
    [
        ('mesh = "peg.stl"', 'mesh = "peg.stl\\u0000.obj"', "parts.peg.mesh"),
        ("seed = 0", 'seed = 0\noutput = "out\\u0000put"', "output"),
        ("seed = 0", 'seed = 0\n[hand]\nfile = "hand\\u0000.json"', "hand.file"),
        ("seed = 0", 'seed = 0\n[robot]\nurdf = "r\\u0000.urdf"', "robot.urdf"),
        ("seed = 0", 'seed = 0\n[robot]\npackage_dirs = [".\\u0000"]', "robot.package_dirs[0]"),
    ],
)
def test_a_nul_byte_in_a_path_string(tmp_path, old, new, field):
    rejected(write_task(tmp_path, old, new), field, "the path contains a NUL byte")


def test_a_path_to_a_folder_or_fifo_says_what_it_is(tmp_path):
    (tmp_path / "sub").mkdir()
    path = write_task(tmp_path, 'mesh = "peg.stl"', 'mesh = "sub"')
    rejected(path, "parts.peg.mesh", "is a directory, not a file")
    os.mkfifo(tmp_path / "fifo.stl")
    path = write_task(tmp_path, 'mesh = "peg.stl"', 'mesh = "fifo.stl"')
    rejected(path, "parts.peg.mesh", "is not a regular file")


def test_a_huge_direction_names_the_field(tmp_path):
    path = write_task(tmp_path, "direction = [0.0, 0.0, 1.0]", "direction = [0, 0, 1e300]")
    rejected(path, "assembly.direction", "has length 1e+300")
    path = write_task(tmp_path, "direction = [0.0, 0.0, 1.0]", "direction = [0, 0, 1e-300]")
    rejected(path, "assembly.direction", "has length 1e-300")
    # An unnormalised but reasonable axis is still normalised.
    path = write_task(tmp_path, "direction = [0.0, 0.0, 1.0]", "direction = [0, 0, 20]")
    np.testing.assert_allclose(load_task(path).assembly.direction, [0, 0, 1])


def test_task_file_path_errors_are_task_errors(tmp_path):
    os.symlink(tmp_path / "t.toml", tmp_path / "t.toml")
    for bad, message in [
        (tmp_path / "t.toml", "symbolic link loop"),
        (tmp_path, "is a directory"),
        (str(tmp_path / "a\x00.toml"), "NUL byte"),
        (tmp_path / ("x" * 300), "too long"),
    ]:
        with pytest.raises(TaskError, match=message):
            load_task(bad)


# ------------------------------------------------------------------ item 7: silent wrong results
def test_a_huge_quaternion_is_not_the_identity(tmp_path):
    # Scaled by its largest component first: [1e200, 0, 0, 1e200] is 90 degrees about x.
    R = quat_xyzw_to_matrix([1e200, 0, 0, 1e200])
    np.testing.assert_allclose(R, [[1, 0, 0], [0, 0, -1], [0, 1, 0]], atol=1e-12)
    np.testing.assert_allclose(quat_xyzw_to_matrix([1e-200, 0, 0, 1e-200]), R, atol=1e-12)
    # In a task file such a norm is a mistake: named, not silently normalised.
    block = "quat_xyzw = [0.0, 0.0, 0.0, 1.0] }\n\n[parts.peg]"
    path = write_task(tmp_path, block, block.replace("0.0, 0.0, 0.0, 1.0", "1e200, 0, 0, 1e200"))
    rejected(path, "parts.block.pose.quat_xyzw", "has norm 1.41e+200, outside [1e-06, 1e+06]")
    path = write_task(tmp_path, block, block.replace("0.0, 0.0, 0.0, 1.0", "1e-9, 0, 0, 1e-9"))
    rejected(path, "parts.block.pose.quat_xyzw", "outside [1e-06, 1e+06]")
    path = write_task(tmp_path, block, block.replace("0.0, 0.0, 0.0, 1.0", "1, 0, 0, 1"))
    np.testing.assert_allclose(load_task(path).parts["block"].T_world_part[:3, :3], R, atol=1e-12)


@pytest.mark.parametrize(
    ("line", "field", "message"),
    [
        ("range = -1", "planner.range", "must be >= 0 rad"),
        ("range = -1e-9", "planner.range", "must be >= 0 rad"),
        ("shortcut_attempts = -1", "planner.shortcut_attempts", "must be a whole number in 0.."),
        ("shortcut_attempts = 2147483648", "planner.shortcut_attempts", "0..2147483647"),
        ("goal_bias = 1.5", "planner.goal_bias", "within [0, 1]"),
        ("time_budget = 1e300", "planner.time_budget", "at most 86400 s"),
        ("time_limit = 1e300", "planner.time_limit", "at most 86400 s"),  # the old key
    ],
)
def test_planner_settings_have_the_bounds_of_plan_motion(tmp_path, line, field, message):
    path = write_task(tmp_path, "time_budget = 5.0", line)
    rejected(path, field, message)


def test_old_time_budget_keys_are_read_and_not_both(tmp_path):
    path = write_task(tmp_path, "time_budget = 5.0", "time_limit = 7.5")
    assert load_task(path).planner.time_budget == 7.5
    path = write_task(tmp_path, "spins = 8", "spins = 8\nbudget = 3.0")
    assert load_task(path).search.time_budget == 3.0
    path = write_task(tmp_path, "time_budget = 5.0", "time_budget = 5.0\ntime_limit = 5.0")
    rejected(path, "planner.time_limit", "not both")


@pytest.mark.parametrize(
    ("line", "field", "message"),
    [
        ("max_solutions = -1", "search.max_solutions", "0..2147483647"),
        ("max_solutions = 4294967296", "search.max_solutions", "0..2147483647"),
        ("workers = 1000000", "search.workers", "at most 256 threads"),
        ("budget = -3", "search.budget", "must be > 0 s"),
        ("time_budget = -3", "search.time_budget", "must be > 0 s"),
        ("position = [1e300, 0, 0]", "search.position[0]", "beyond the 1000 m"),
    ],
)
def test_search_settings_are_bounded(tmp_path, line, field, message):
    path = write_task(tmp_path, "spins = 8", f"spins = 8\n{line}")
    rejected(path, field, message)


@pytest.mark.parametrize(
    ("old", "new", "field", "message"),
    [
        ("center = [0.55, 0.0]", "center = [1e300, 0.0]", "table.center[0]", "beyond the 1000 m"),
        ("retreat = 0.07", "retreat = 1e9", "assembly.retreat", "beyond the 1000 m"),
        ("xyz = [0.40, 0.18, -0.19]", "xyz = [4e3, 0, 0]", "parts.peg.pose.xyz[0]", "1000 m"),
        ('unit = "m"', "unit = 1e300", "parts.block.unit", "within [1e-6, 1e3]"),
    ],
)
def test_lengths_and_scales_are_bounded(tmp_path, old, new, field, message):
    rejected(write_task(tmp_path, old, new), field, message)


def test_search_weights_are_not_a_task_field(tmp_path):
    # The task file has no search weights (the score's weights are an API argument of
    # search_assembly): a NaN given as one is an unknown key, never a NaN score.
    path = write_task(tmp_path, "spins = 8", "spins = 8\nweights = [nan, 1, 1, 0.5]")
    rejected(path, "search.weights", "unknown key")


@pytest.mark.parametrize(
    ("robot", "field", "message"),
    [
        ('base_link = "NOPE"', "robot.base_link", "'NOPE' is not a link of nextage_open_2f85"),
        ('base_link = "NOPE"', "robot.base_link", "its links: WAIST, CHEST_JOINT0_Link"),
        ('base_link = "CHEST_JOINT0_Link"', "robot.base_link", "world frame is always 'WAIST'"),
        ('tip_links = ["RARM_TCP", "LHAND"]', "robot.tip_links", "TCP links are always"),
        ("chest = 3.0", "robot.chest", "outside its limits"),
        (f'urdf = "{NEXTAGE_URDF}"\nbase_link = "WAISTT"', "robot.base_link", "did you mean WAIST"),
        (f'urdf = "{NEXTAGE_URDF}"\nbase_link = "NOPE"', "robot.base_link", "not in the URDF"),
        (
            f'urdf = "{NEXTAGE_URDF}"\ntip_links = ["RARM_TCPP", "LARM_TCP"]',
            "robot.tip_links",
            "RARM_TCP",
        ),
    ],
)
def test_robot_links_that_are_not_the_robots_are_task_errors(tmp_path, robot, field, message):
    path = write_task(tmp_path, "seed = 0", f"seed = 0\n[robot]\n{robot}")
    task = load_task(path)  # links are known once the robot is built
    with pytest.raises(TaskError) as info:
        make_robot(task)
    assert str(info.value).startswith(f"{path}: {field}: "), str(info.value)
    assert message in str(info.value)
    with pytest.raises(TaskError, match=field.replace(".", r"\.")):
        World.from_task(task)


def test_the_default_robot_and_a_urdf_robot_still_build(tmp_path):
    assert make_robot(load_task(PEG_HOLE)).tip_link("left") == "LARM_TCP"
    path = write_task(tmp_path, "seed = 0", f'seed = 0\n[robot]\nurdf = "{NEXTAGE_URDF}"')
    assert make_robot(load_task(path)).model.base_link == "WAIST"


# ------------------------------------------------------------------ item 7: the scene on the table
@pytest.fixture(scope="module")
def peg_task():
    return load_task(PEG_HOLE)


def moved(task, part: str, dx=0.0, dy=0.0, dz=0.0, *, at=None):
    parts = dict(task.parts)
    T = parts[part].T_world_part.copy()
    if at is not None:
        T[:2, 3] = at
    T[:3, 3] += (dx, dy, dz)
    parts[part] = replace(parts[part], T_world_part=T)
    return replace(task, parts=parts)


@pytest.fixture(scope="module")
def hand():
    return dualasm.Hand.robotiq_2f85()


@pytest.fixture()
def place(robot, hand):
    """World.from_task(task, **kw) with the module's robot and hand."""
    return lambda task, **kw: World.from_task(task, robot=robot, hand=hand, **kw)


def placement_error(place, task) -> str:
    with pytest.raises(TaskError) as info:
        place(task)
    assert str(info.value).startswith(f"{task.path}: ")
    return str(info.value)


def test_the_bundled_tasks_rest_on_the_table():
    for name, path in bundled_tasks().items():
        task = load_task(path)
        world = World.from_task(task)  # checks the placement
        for part in task.parts:
            low = world._world_vertices(part)[:, 2].min()
            assert low == pytest.approx(task.table.height, abs=1e-6), (name, part)


def test_a_floating_part_names_the_part_and_the_gap(peg_task, place):
    msg = placement_error(place, moved(peg_task, "peg", dz=0.065))
    assert "parts.peg.pose: part 'peg' floats 65.0 mm above the table" in msg


def test_a_sunk_part_names_the_part_and_the_depth(peg_task, place):
    msg = placement_error(place, moved(peg_task, "block", dz=-0.012))
    assert "parts.block.pose: part 'block' sinks 12.0 mm into the table" in msg


def test_within_the_tolerance_a_part_still_rests(peg_task, place):
    place(moved(peg_task, "peg", dz=0.0015))
    place(moved(peg_task, "peg", dz=-0.0015))
    with pytest.raises(TaskError, match="floats 1.5 mm"):
        place(moved(peg_task, "peg", dz=0.0015), tolerance=0.001)


def test_a_part_off_the_table(peg_task, place):
    msg = placement_error(place, moved(peg_task, "peg", at=(1.2, 0.18)))
    assert "parts.peg.pose: part 'peg' lies off the table" in msg and "259.8 mm beyond" in msg
    # On the table's edge (within the tolerance) is still on it.
    place(moved(peg_task, "peg", at=(0.95 - 0.0098, 0.18)))


def test_overlapping_parts(peg_task, place):
    # The block spans y -0.21..-0.15, the peg (radius 9.8 mm) pushed 10 mm into it.
    msg = placement_error(place, moved(peg_task, "peg", at=(0.40, -0.15 + 0.0098 - 0.010)))
    assert "parts.block.pose: part 'block' overlaps part peg" in msg and "10.0 mm" in msg
    # Touching, or overlapping by less than the tolerance, is allowed.
    for gap in (0.0, -0.001):
        place(moved(peg_task, "peg", at=(0.40, -0.15 + 0.0098 + gap)))


@pytest.mark.parametrize(
    ("height", "message"),
    [
        (2.0, "the table top at z = 2.000 m is not below the right arm's shoulder"),
        (0.5, "the table top at z = 0.500 m is not below the right arm's shoulder (RARM_JOINT0"),
        (-1.5, "the table top at z = -1.500 m is out of the right arm's reach"),
    ],
)
def test_a_table_the_arms_cannot_work_on(peg_task, place, height, message):
    task = replace(peg_task, table=replace(peg_task.table, height=height))
    for part in task.parts:  # the parts on the moved table: only the height is wrong
        task = moved(task, part, dz=height - peg_task.table.height)
    msg = placement_error(place, task)
    assert f"{task.path}: table.height: {message}" in msg


def test_plan_and_the_cli_refuse_a_floating_part(tmp_path, capsys):
    from dualasm.cli import EXIT_BAD_INPUT, main

    path = write_task(tmp_path, "xyz = [0.40, 0.18, -0.19]", "xyz = [0.40, 0.18, -0.125]")
    with pytest.raises(TaskError, match=r"parts\.peg\.pose: part 'peg' floats 65\.0 mm"):
        dualasm.plan(path, grasp_db=tmp_path / "g.sqlite")
    rc = main(["plan", str(path), "-o", str(tmp_path / "out"), "--no-pictures", "--quiet",
               "--grasp-db", str(tmp_path / "g.sqlite")])  # fmt: skip
    assert rc == EXIT_BAD_INPUT
    assert "floats 65.0 mm above the table" in capsys.readouterr().err


# ------------------------------------------------------------------ property: any value anywhere
hypothesis = pytest.importorskip("hypothesis")
st = hypothesis.strategies

#: Every field of a task (the schema's, present in the peg-and-hole file or not), whole
#: sections, whole parts and poses, and single list elements.
FIELDS = [
    ("seed",), ("output",), ("robot",), ("robot", "name"), ("robot", "urdf"),
    ("robot", "package_dirs"), ("robot", "base_link"), ("robot", "tip_links"), ("robot", "chest"),
    ("hand",), ("hand", "name"), ("hand", "file"), ("table",), ("table", "height"),
    ("table", "size"), ("table", "center"), ("table", "thickness"), ("table", "size", 1),
    ("parts",), ("parts", "peg"), ("parts", "peg", "mesh"), ("parts", "peg", "unit"),
    ("parts", "peg", "pose"), ("parts", "block", "pose", "xyz"),
    ("parts", "block", "pose", "quat_xyzw"), ("parts", "block", "pose", "rpy"),
    ("parts", "block", "pose", "xyz", 2), ("parts", "block", "pose", "quat_xyzw", 0),
    ("assembly",), ("assembly", "base"), ("assembly", "other"), ("assembly", "pose"),
    ("assembly", "pose", "xyz"), ("assembly", "direction"), ("assembly", "direction", 2),
    ("assembly", "retreat"), ("assembly", "arm_for_base"), ("search",), ("search", "method"),
    ("search", "level"), ("search", "spins"), ("search", "budget"), ("search", "max_solutions"),
    ("search", "position"), ("search", "workers"), ("planner",), ("planner", "name"),
    ("planner", "goal_bias"), ("planner", "range"), ("planner", "shortcut_attempts"),
    ("planner", "time_limit"), ("planner", "time_budget"), ("search", "time_budget"), ("extra",),
    ("search", "extra"),
]  # fmt: skip


@dataclass(frozen=True)
class Deep:
    """Arrays (or inline tables ``{a = ...}``) nested ``n`` deep around 1: built and written
    without recursion, so the test itself never overflows the stack."""

    n: int
    table: bool = False

    def toml(self) -> str:
        return (
            ("{a = " * self.n + "1" + "}" * self.n) if self.table else "[" * self.n + "]" * self.n
        )

    def value(self):
        v = 1 if self.table else []
        for _ in range(self.n):
            v = {"a": v} if self.table else [v]
        return v


NASTY = [
    "", ".", "/", "/dev/null", "/dev/zero", "a" * 300, "/".join(["d" * 200] * 25), "x\x00y",
    "block.stl\x00.obj", "peg.stl", "task.toml", "é" * 200, "nan", "WAIST", "NOPE",
    0, -1, 1, 3, 4, 10_000, 10_001, 10**9, 2**31, 2**63, -(2**63), 2**64, 10**300,
    0.0, -0.0, 1e-300, 1e300, -1e300, 1e200, 5e-324, float("nan"), float("inf"), -float("inf"),
    [0, 0, 1e300], [1e200, 0, 0, 1e200], [1e-200, 0, 0, 1e-200], [0.0, 0.0, 0.0, 0.0],
    [float("nan")] * 4, [1e308, 1e308, 1e308], ["x\x00"], [], {}, True,
]  # fmt: skip
_scalars = st.one_of(
    st.text(max_size=12),
    st.integers(),
    st.integers(min_value=-(10**40), max_value=10**40),
    st.floats(allow_nan=True, allow_infinity=True),
    st.booleans(),
    st.dates(),
)
toml_values = st.one_of(
    st.sampled_from(NASTY),
    st.builds(Deep, st.integers(min_value=MAX_DEPTH - 2, max_value=2500), st.booleans()),
    st.recursive(
        _scalars,
        lambda inner: st.lists(inner, max_size=5) | st.dictionaries(st.text(max_size=8), inner,
                                                                     max_size=4),
        max_leaves=12,
    ),
)  # fmt: skip


def _toml_str(s: str) -> str:
    out = []
    for c in s:
        if c in '"\\':
            out.append("\\" + c)
        elif ord(c) < 0x20 or ord(c) == 0x7F:
            out.append(f"\\u{ord(c):04x}")
        else:
            out.append(c)
    return '"' + "".join(out) + '"'


def to_toml(v) -> str:
    """``v`` as an inline TOML value."""
    if isinstance(v, Deep):
        return v.toml()
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, str):
        return _toml_str(v)
    if isinstance(v, datetime.date):
        return v.isoformat()
    if isinstance(v, list):
        return "[" + ", ".join(to_toml(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{_toml_str(k)} = {to_toml(x)}" for k, x in v.items()) + "}"
    raise AssertionError(type(v))


def with_value(data: dict, where: tuple, value) -> dict:
    """``data`` with ``value`` at ``where``: the tables and lists on the way copied (missing
    tables created), the rest shared."""
    top = dict(data)
    node = top
    for key in where[:-1]:
        child = node.get(key, {}) if isinstance(node, dict) else node[key]
        child = dict(child) if isinstance(child, dict) else list(child)
        node[key] = child
        node = child
    node[where[-1]] = value
    return top


@pytest.fixture(scope="module")
def workdir(tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("property")
    write_task(folder)
    return folder


@hypothesis.settings(
    max_examples=200,
    deadline=None,
    database=None,
    suppress_health_check=[hypothesis.HealthCheck.too_slow],
)
@hypothesis.given(where=st.sampled_from(FIELDS), value=toml_values)
# The defects of issue 14 that a property test should always try, whatever it draws.
@hypothesis.example(where=("parts", "peg", "mesh"), value="x\x00y")
@hypothesis.example(where=("parts", "peg", "mesh"), value="a" * 300)
@hypothesis.example(where=("seed",), value=Deep(2000))
@hypothesis.example(where=("assembly", "direction"), value=[0, 0, 1e300])
@hypothesis.example(where=("search", "budget"), value=10**400)
def test_any_toml_value_in_any_field_gives_a_task_or_a_task_error(workdir, where, value):
    text_value = to_toml(value) if not isinstance(value, int) or value < 10**4000 else "1" * 5000
    value = value.value() if isinstance(value, Deep) else value
    data = peg_dict()
    # Through a file (tomllib, then the validator) ...
    path = workdir / "task.toml"
    lines = [f"{_toml_str(k)} = {to_toml(v)}" for k, v in data.items() if k != where[0]]
    if len(where) == 1:
        lines.append(f"{_toml_str(where[0])} = {text_value}")
    else:
        section = with_value(data, where, "@@VALUE@@")[where[0]]
        lines.append(
            f"{_toml_str(where[0])} = " + to_toml(section).replace('"@@VALUE@@"', text_value)
        )
    path.write_text("\n".join(lines) + "\n")
    try:
        task = load_task(path)
    except TaskError as e:
        assert str(e).startswith(str(path)), e
    else:
        assert isinstance(task, dualasm.task.Task)
    # ... and as a dict, as the API takes it.
    try:
        task_from_dict(with_value(data, where, value), path)
    except TaskError:
        pass
