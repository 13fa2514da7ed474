"""The SRDF reader (C++, dualasm/io/srdf.h) against an independent parse with xml.etree, and its
errors; the initial pose it gives."""

from __future__ import annotations

from pathlib import Path
from xml.etree import ElementTree

import numpy as np
import pytest

import dualasm
from dualasm import Robot, _core

REPO = Path(__file__).resolve().parents[2]
URDF = REPO / "urdf" / "nextage_open_2f85.urdf"
SRDF = URDF.with_suffix(".srdf")


@pytest.fixture(scope="module")
def robot() -> Robot:
    return Robot.nextage()


def test_bundled_srdf_matches_an_independent_parse(robot):
    srdf = _core.read_srdf_file(str(SRDF), robot.model)
    root = ElementTree.parse(SRDF).getroot()
    assert srdf.robot_name == root.get("name")
    expected = [
        (e.get("link1"), e.get("link2"), e.get("reason")) for e in root.iter("disable_collisions")
    ]
    assert [(d.link1, d.link2, d.reason) for d in srdf.disabled_collisions] == expected
    states = {
        e.get("name"): (
            e.get("group"),
            {j.get("name"): float(j.get("value")) for j in e.iter("joint")},
        )
        for e in root.iter("group_state")
    }
    assert {s.name: (s.group, s.joints) for s in srdf.group_states} == states
    assert srdf.group_state("initial").joints == states["initial"][1]
    assert srdf.group_state("nothing") is None


def test_robot_uses_the_srdf(robot):
    assert robot.srdf is not None
    # The bundled SRDF: the repo's in an editable install, the package's copy in a wheel.
    assert Path(robot.srdf.source).read_bytes() == SRDF.read_bytes()
    assert robot.disabled_collisions == [(d.link1, d.link2) for d in robot.srdf.disabled_collisions]
    assert len(robot.disabled_collisions) == 2


def test_initial_pose_is_the_factory_pose(robot):
    # Nextage's controller starts from these (degrees), [right JOINT0..5, left JOINT0..5].
    deg = [-0.6, 0, -100, 15.2, 9.4, 3.2, 0.6, 0, -100, -15.2, 9.4, -3.2]
    np.testing.assert_array_equal(robot.initial_pose, np.deg2rad(deg))
    np.testing.assert_array_equal(_core.initial_pose(robot.model, robot.srdf), robot.initial_pose)
    np.testing.assert_array_equal(_core.initial_pose(robot.model), np.zeros(12))


def test_from_urdf_takes_the_initial_pose_from_its_srdf(robot):
    with_srdf = Robot.from_urdf(URDF, srdf=SRDF)
    np.testing.assert_array_equal(with_srdf.initial_pose, robot.initial_pose)
    assert with_srdf.disabled_collisions == robot.disabled_collisions
    bare = Robot.from_urdf(URDF)
    assert bare.srdf is None and bare.disabled_collisions == []
    np.testing.assert_array_equal(bare.initial_pose, np.zeros(12))
    given = robot.initial_pose / 2  # another pose within the limits (they hold 0 and initial)
    np.testing.assert_array_equal(
        Robot.from_urdf(URDF, srdf=SRDF, initial_pose=given).initial_pose, given
    )


def _write(tmp_path, body: str) -> Path:
    path = tmp_path / "bad.srdf"
    path.write_text(f'<?xml version="1.0"?>\n<robot name="x">\n{body}\n</robot>\n')
    return path


@pytest.mark.parametrize(
    "body, message",
    [
        ('<disable_collisions link1="WAIST"', "malformed XML"),
        ('<disable_collisions link1="WAIST"/>', "needs link1 and link2"),
        ('<disable_collisions link1="WAIST" link2="NOPE"/>', 'link2: unknown link "NOPE"'),
        (
            '<group_state name="s" group="g"><joint name="NOPE" value="0"/></group_state>',
            'the URDF has no joint "NOPE"',
        ),
        (
            '<group_state name="s" group="g"><joint name="RARM_JOINT0" value="x"/></group_state>',
            "value must be one finite number",
        ),
        (
            '<group_state name="initial" group="g"><joint name="RARM_JOINT0" value="0"/>'
            "</group_state>",
            'gives no value for arm joint "RARM_JOINT1"',
        ),
    ],
)
def test_bad_srdf_names_the_file_and_element(tmp_path, body, message):
    path = _write(tmp_path, body)
    with pytest.raises(dualasm.SrdfError, match=message) as err:
        Robot.from_urdf(URDF, srdf=path)
    assert str(path) in str(err.value)
    assert isinstance(err.value, dualasm.UrdfError)


def test_srdf_nested_too_deep_is_an_error(tmp_path):
    path = _write(tmp_path, "<a>" * 5000 + "</a>" * 5000)
    with pytest.raises(dualasm.SrdfError, match="nested 5001 deep"):
        Robot.from_urdf(URDF, srdf=path)


def test_srdf_error_quoting_bytes_that_are_not_utf8(tmp_path):
    path = tmp_path / "latin1.srdf"
    path.write_bytes(b'<robot name="x"><disable_collisions link1="WAIST" link2="N\xffO"/></robot>')
    with pytest.raises(dualasm.SrdfError, match=r'unknown link "N\\xffO"'):
        Robot.from_urdf(URDF, srdf=path)
