"""``[robot] home / srdf / tcp`` (issue 15, item 2) and ``Robot.from_urdf(tcp=...)``: a URDF
whose arms end at the flanges gets its TCP from the task, planning starts at the task's home,
and every bad value is a TaskError naming the field."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest

import dualasm
from dualasm.pipeline import make_robot
from dualasm.task import TaskError, bundled_tasks, load_task
from dualasm.world import World

REPO = Path(__file__).resolve().parents[2]
PEG_HOLE = bundled_tasks()["peg_hole"]
URDF = REPO / "urdf" / "nextage_open_2f85.urdf"
SRDF = URDF.with_suffix(".srdf")  # disables the chest-shoulder pairs that always overlap
FLANGES = ("RARM_JOINT5_Link", "LARM_JOINT5_Link")
#: The bundled model's RARM_TCP_JOINT / LARM_TCP_JOINT origin, from its URDF text.
FLANGE_TCP = "{ xyz = [-0.20647, 0.0, 0.0], rpy = [0.0, -1.5707963267948966, 0.0] }"


@pytest.fixture(scope="module")
def nextage() -> dualasm.Robot:
    return dualasm.Robot.nextage()


def flange_offset(robot: dualasm.Robot, arm: str) -> np.ndarray:
    """T_flange_tcp of the bundled model by FK (its TCP links are fixed below the flanges)."""
    q = robot.initial_pose
    flange = FLANGES[0] if arm == "right" else FLANGES[1]
    return np.linalg.inv(robot.link_pose(flange, q)) @ robot.link_pose(robot.tcp_link(arm), q)


def write_task(folder: Path, robot: str, text: str | None = None) -> Path:
    """The peg-and-hole task in ``folder`` (with its meshes) with ``[robot]`` = ``robot``."""
    text = PEG_HOLE.read_text() if text is None else text
    for stl in ("block.stl", "peg.stl"):
        shutil.copy(PEG_HOLE.parent / stl, folder / stl)
    path = folder / "task.toml"
    path.write_text(text + "\n[robot]\n" + robot + "\n")
    return path


def flange_robot(extra: str = "") -> str:
    """``[robot]``: the bundled URDF with flange tips and the flange → TCP offset."""
    return (f'urdf = "{URDF}"\ntip_links = ["{FLANGES[0]}", "{FLANGES[1]}"]\n'
            f"tcp = {FLANGE_TCP}\n{extra}")  # fmt: skip


def rejected(call, path: Path, field: str, *needles: str) -> str:
    """``call()`` raises a TaskError that names the task file and ``field`` (then each of
    ``needles``)."""
    with pytest.raises(TaskError) as info:
        call()
    text = str(info.value)
    assert text.startswith(f"{path}: {field}"), text
    for n in needles:
        assert n in text, text
    return text


# ---------------------------------------------------------------------------- tcp
def test_tcp_below_the_flanges_is_the_bundled_tcp(nextage):
    T = {arm: flange_offset(nextage, arm) for arm in ("right", "left")}
    for tcp in (T["right"], (T["right"], T["left"]), {"right": T["right"], "left": T["left"]}):
        robot = dualasm.Robot.from_urdf(URDF, tip_links=FLANGES, tcp=tcp)
        assert robot.tip_link("left") == FLANGES[1]
        assert robot.tcp_link("left") == FLANGES[1] + "_tcp"
        np.testing.assert_allclose(robot.T_tip_tcp("right"), T["right"], atol=1e-12)
        rng = np.random.default_rng(1)
        for arm in ("right", "left"):
            lo, hi = robot.joint_limits(arm)
            for q in rng.uniform(lo, hi, (10, 6)):
                np.testing.assert_allclose(robot.fk(arm, q), nextage.fk(arm, q), atol=1e-12)
    # IK solves for the TCP, not the flange: a bundled TCP pose is reached by its answer.
    target = nextage.fk("left", nextage.arm_q("left", nextage.initial_pose))
    target[:3, 3] += [0.04, -0.03, -0.05]
    q = robot.ik("left", target)
    assert q is not None
    np.testing.assert_allclose(nextage.fk("left", q), target, atol=1e-5)


def test_tcp_moves_the_hands_of_the_collision_scene(nextage):
    """The scene mounts each hand at the TCP link: with the flange offset it matches the
    bundled robot body for body; with the flanges as TCP the hands sit 0.2 m back, in the
    wrists (the issue's 'every candidate fails')."""
    q = nextage.initial_pose
    T = flange_offset(nextage, "right")
    with_tcp = dualasm.Robot.from_urdf(URDF, tip_links=FLANGES, tcp=T, srdf=SRDF)
    flanges = dualasm.Robot.from_urdf(URDF, tip_links=FLANGES, srdf=SRDF)
    assert dualasm.Scene(with_tcp).colliding_pairs(q, {}) == dualasm.Scene(nextage).colliding_pairs(
        q, {}
    )
    d_tcp, _ = dualasm.Scene(with_tcp).min_distance(q, {})
    d_bundled, _ = dualasm.Scene(nextage).min_distance(q, {})
    assert d_tcp == pytest.approx(d_bundled, abs=1e-9)
    pairs = dualasm.Scene(flanges).colliding_pairs(q, {})
    assert ("right_hand", FLANGES[0]) not in pairs  # mounted: never checked
    assert any("right_hand" in p for p in pairs), pairs


@pytest.mark.parametrize(
    "tcp, needle",
    [
        (np.eye(3), "tcp has shape (3, 3)"),
        (np.zeros((3, 4, 4)), "tcp has shape (3, 4, 4)"),
        (np.diag([2.0, 2.0, 2.0, 1.0]), "not a rigid transform"),
        (np.full((4, 4), np.nan), "non-finite"),
        ({"right": np.eye(4)}, "'right' and 'left'"),
        ("flange", "tcp"),
    ],
)
def test_tcp_that_is_not_a_rigid_transform_is_an_input_error(tcp, needle):
    with pytest.raises(dualasm.InputError) as info:
        dualasm.Robot.from_urdf(URDF, tip_links=FLANGES, tcp=tcp)
    assert needle in str(info.value)
    assert "tcp" in str(info.value)


def test_task_tcp_is_read_as_one_pose_or_one_per_arm(tmp_path, nextage):
    path = write_task(tmp_path, flange_robot())
    spec = load_task(path).robot
    assert spec.tcp.shape == (2, 4, 4)
    np.testing.assert_allclose(spec.tcp[1], flange_offset(nextage, "left"), atol=1e-12)
    turned = "{ xyz = [0.0, 0.0, 0.01], rpy = [0.0, 0.0, 0.5] }"
    path = write_task(tmp_path, f"tcp = {{ right = {FLANGE_TCP}, left = {turned} }}")
    spec = load_task(path).robot
    np.testing.assert_allclose(spec.tcp[0], flange_offset(nextage, "right"), atol=1e-12)
    np.testing.assert_allclose(spec.tcp[1][:3, 3], [0, 0, 0.01])
    assert spec.tcp[1][0, 1] == pytest.approx(-np.sin(0.5))


@pytest.mark.parametrize(
    "tcp, field, needle",
    [
        ("{ xyz = [0.1, 0.0] }", "robot.tcp.xyz", "a list of 3 numbers"),
        ("{ rpy = [nan, 0.0, 0.0] }", "robot.tcp.rpy[0]", "not a finite number"),
        ("{ xyz = [0.0, inf, 0.0] }", "robot.tcp.xyz[1]", "not a finite number"),
        ("{ quat_xyzw = [0.0, 0.0, 0.0, 0.0] }", "robot.tcp.quat_xyzw", "zero quaternion"),
        ("{ xyz = [0.0, 0.0, 2e3] }", "robot.tcp.xyz[2]", "beyond the 1000 m"),
        ("{ right = { xyz = [0.0, 0.0, 0.1] } }", "robot.tcp.left", "missing"),
        ("{ right = {}, left = {}, middle = {} }", "robot.tcp.middle", "unknown key"),
        ("{ xzy = [0.0, 0.0, 0.1] }", "robot.tcp.xzy", "did you mean 'xyz'"),
        ("[0.0, 0.0, 0.1]", "robot.tcp", "expected a table"),
    ],
)
def test_task_tcp_that_is_not_a_rigid_transform_is_rejected(tmp_path, tcp, field, needle):
    path = write_task(tmp_path, f"tcp = {tcp}")
    rejected(lambda: load_task(path), path, f"{field}: ", needle)


# ---------------------------------------------------------------------------- home
def test_home_is_where_planning_starts(tmp_path, nextage):
    home = nextage.initial_pose.copy()
    home[[0, 6]] += [-0.1, 0.1]  # shoulders turned outwards a little
    path = write_task(tmp_path, f"home = [{', '.join(repr(float(x)) for x in home)}]")
    world = World.from_task(load_task(path))
    np.testing.assert_array_equal(world.robot.initial_pose, home)  # search and motion start
    from dualasm.pipeline import _base_plan, _robot_spec

    spec = _robot_spec(load_task(path), world.robot)  # plan.json's robot
    assert spec == {"name": "nextage", "initial_pose": list(home)}
    again = _base_plan(load_task(path), world, [], {}).make_robot()
    np.testing.assert_array_equal(again.initial_pose, home)


def test_home_by_group_state_name(tmp_path, nextage):
    path = write_task(tmp_path, 'home = "initial"')
    robot = make_robot(load_task(path))
    np.testing.assert_array_equal(robot.initial_pose, nextage.initial_pose)


def test_home_group_state_the_srdf_lacks_lists_its_names(tmp_path, nextage):
    path = write_task(tmp_path, 'home = "ready"')
    names = [g.name for g in nextage.srdf.group_states]
    text = rejected(lambda: make_robot(load_task(path)), path, "robot.home: ", "'ready'",
                    ", ".join(names))  # fmt: skip
    assert "initial" in text


def test_home_group_state_without_an_srdf(tmp_path):
    path = write_task(tmp_path, f'urdf = "{URDF}"\nhome = "initial"')
    rejected(lambda: make_robot(load_task(path)), path, "robot.home: ", "has no SRDF")


@pytest.mark.parametrize(
    "home, field, needle",
    [
        ("[0.0, 0.0, 0.0]", "robot.home", "12 angles"),
        ("[" + ", ".join(["0.0"] * 13) + "]", "robot.home", "a list of 13"),
        ("[" + ", ".join(["0.0"] * 11 + ["nan"]) + "]", "robot.home[11]", "not a finite"),
        ('""', "robot.home", "empty group state name"),
        ("true", "robot.home", "12 angles"),
    ],
)
def test_home_of_the_wrong_length_is_rejected(tmp_path, home, field, needle):
    path = write_task(tmp_path, f"home = {home}")
    rejected(lambda: load_task(path), path, f"{field}: ", needle)


def test_home_out_of_limits_names_the_joint(tmp_path, nextage):
    home = nextage.initial_pose.copy()
    lo, hi = nextage.joint_limits("left")
    home[8] = hi[2] + 0.01
    path = write_task(tmp_path, f"home = [{', '.join(repr(float(x)) for x in home)}]")
    rejected(lambda: make_robot(load_task(path)), path, "robot.home[8]: ",
             "LARM_JOINT2", "outside its joint limits")  # fmt: skip


def test_home_in_collision_names_the_bodies(tmp_path, nextage):
    # Zeros: the published URDF's default home (no SRDF), which collides.
    zeros = ", ".join(["0.0"] * 12)
    path = write_task(tmp_path, f'urdf = "{URDF}"\nsrdf = "{SRDF}"\nhome = [{zeros}]')
    pairs = dualasm.Scene(nextage).colliding_pairs(np.zeros(12), {})
    assert pairs
    text = rejected(lambda: World.from_task(load_task(path)), path, "robot.home: ", "collides")
    for a, b in pairs:
        assert f"{a} with {b}" in text


def test_home_in_the_table_names_the_table(tmp_path, nextage):
    # The table raised to just below the hands at the initial pose: the home now touches it.
    q = nextage.initial_pose
    low = min(float(nextage.fk(a, nextage.arm_q(a, q))[2, 3]) for a in ("right", "left"))
    text = PEG_HOLE.read_text().replace("height = -0.19", f"height = {low + 0.01!r}")
    text = text.replace("-0.19] }", f"{low + 0.01!r}] }}")
    path = write_task(tmp_path, 'home = "initial"', text=text)
    rejected(lambda: World.from_task(load_task(path)), path, "robot.home: ",
             "_hand with table")  # fmt: skip


# ---------------------------------------------------------------------------- srdf
def test_srdf_from_the_task_disables_its_pairs(tmp_path):
    srdf = tmp_path / "robot.srdf"
    srdf.write_text(
        '<robot name="nextage_open_2f85"><disable_collisions link1="WAIST" '
        'link2="RARM_JOINT0_Link" reason="Adjacent"/></robot>'
    )
    path = write_task(tmp_path, f'urdf = "{URDF}"\nsrdf = "robot.srdf"')
    spec = load_task(path).robot
    assert spec.srdf == srdf.resolve()  # relative to the task file
    robot = make_robot(load_task(path))
    assert robot.disabled_collisions == [("WAIST", "RARM_JOINT0_Link")]


def test_srdf_naming_an_unknown_link_names_the_file_and_link(tmp_path):
    srdf = tmp_path / "robot.srdf"
    srdf.write_text(
        '<robot name="x"><disable_collisions link1="WAIST" link2="RARM_WRIST" '
        'reason="Never"/></robot>'
    )
    path = write_task(tmp_path, f'urdf = "{URDF}"\nsrdf = "robot.srdf"')
    rejected(lambda: make_robot(load_task(path)), path, "robot.srdf: ", str(srdf), "RARM_WRIST")


def test_srdf_missing_or_with_the_bundled_robot(tmp_path):
    path = write_task(tmp_path, f'urdf = "{URDF}"\nsrdf = "none.srdf"')
    rejected(lambda: load_task(path), path, "robot.srdf: ", "does not exist")
    (tmp_path / "robot.srdf").write_text('<robot name="x"/>')
    path = write_task(tmp_path, 'srdf = "robot.srdf"')
    rejected(lambda: load_task(path), path, "robot.srdf: ", "bundled Nextage has its own SRDF")
