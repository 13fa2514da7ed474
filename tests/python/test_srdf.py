"""The SRDF reader (C++, dualasm/io/srdf.h) against an independent parse with xml.etree, and its
errors."""

from __future__ import annotations

from pathlib import Path
from xml.etree import ElementTree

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
    assert srdf.group_state("nothing") is None


def test_robot_uses_the_srdf(robot):
    assert robot.srdf is not None and robot.srdf.source == str(SRDF)
    assert robot.disabled_collisions == [(d.link1, d.link2) for d in robot.srdf.disabled_collisions]
    assert len(robot.disabled_collisions) == 2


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
