"""Robot model: loading, FK against pinocchio and the reference URDF, bad input."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import dualasm

REPO = Path(__file__).resolve().parents[2]


def random_q12(robot, n, seed):
    rng = np.random.default_rng(seed)
    lo = np.concatenate([robot.joint_limits("right")[0], robot.joint_limits("left")[0]])
    hi = np.concatenate([robot.joint_limits("right")[1], robot.joint_limits("left")[1]])
    return rng.uniform(lo, hi, size=(n, 12))


def test_nextage_names_and_limits(robot):
    assert robot.joint_names("right") == [f"RARM_JOINT{i}" for i in range(6)]
    assert robot.joint_names("left") == [f"LARM_JOINT{i}" for i in range(6)]
    lo, hi = robot.joint_limits("right")
    assert np.all(lo < hi)
    assert robot.tip_link("right") == "RARM_TCP"
    lo12 = np.concatenate([lo, robot.joint_limits("left")[0]])
    assert np.all(robot.initial_pose >= lo12)


def test_fk_matches_pinocchio(robot):
    pin = pytest.importorskip("pinocchio")
    model = pin.buildModelFromUrdf(str(REPO / "urdf" / "nextage_open_2f85.urdf"))
    data = model.createData()
    frames = {name: model.getFrameId(name) for name in ("RARM_TCP", "LARM_TCP", "LARM_JOINT3_Link")}
    for q12 in random_q12(robot, 200, 1):
        q = pin.neutral(model)
        for name, value in zip(robot.joint_names("right") + robot.joint_names("left"), q12):
            q[model.joints[model.getJointId(name)].idx_q] = value
        pin.framesForwardKinematics(model, data, q)
        for name, fid in frames.items():
            expected = data.oMf[fid].homogeneous
            assert np.abs(robot.link_pose(name, q12) - expected).max() < 1e-9, name
        assert (
            np.abs(robot.fk("right", q12[:6]) - data.oMf[frames["RARM_TCP"]].homogeneous).max()
            < 1e-9
        )


def test_link_poses_agree_with_link_pose(robot):
    q12 = random_q12(robot, 1, 2)[0]
    poses = robot.link_poses(q12)
    for name, T in zip(robot.link_names(), poses):
        np.testing.assert_allclose(T, robot.link_pose(name, q12), atol=1e-12)


def test_reference_urdf_flanges_match(robot, reference_dir):
    ref = dualasm.Robot.from_urdf(
        reference_dir / "urdf" / "NextageOpen.urdf",
        package_dirs=[reference_dir],
        tip_links=("RARM_JOINT5_Link", "LARM_JOINT5_Link"),
    )
    for q12 in random_q12(robot, 1000, 3):
        for link in ("RARM_JOINT5_Link", "LARM_JOINT5_Link"):
            assert np.abs(robot.link_pose(link, q12) - ref.link_pose(link, q12)).max() <= 1e-9


def test_reference_meshes_resolve_through_package_dirs(reference_dir):
    ref = dualasm.Robot.from_urdf(
        reference_dir / "urdf" / "NextageOpen.urdf",
        package_dirs=[reference_dir],
        tip_links=("RARM_JOINT5_Link", "LARM_JOINT5_Link"),
    )
    (geom,) = ref.model.link_collision("WAIST")
    assert geom["kind"] == "mesh" and Path(geom["mesh_path"]).is_file()
    with pytest.raises(dualasm.UrdfError, match="package_dirs"):
        dualasm.Robot.from_urdf(
            reference_dir / "urdf" / "NextageOpen.urdf",
            tip_links=("RARM_JOINT5_Link", "LARM_JOINT5_Link"),
        )


def test_chest_is_held_at_its_value():
    turned = dualasm.Robot.nextage(chest=0.3)
    straight = dualasm.Robot.nextage()
    q = straight.arm_q("right", straight.initial_pose)
    p0, p1 = straight.fk("right", q)[:3, 3], turned.fk("right", q)[:3, 3]
    c, s = np.cos(0.3), np.sin(0.3)
    np.testing.assert_allclose(p1, np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]]) @ p0, atol=1e-12)


# ---------------------------------------------------------------- bad input
def write(tmp_path, text, name="bad.urdf"):
    p = tmp_path / name
    p.write_text(text)
    return p


def test_missing_urdf(tmp_path):
    with pytest.raises(dualasm.UrdfError, match="cannot be opened"):
        dualasm.Robot.from_urdf(tmp_path / "nope.urdf")


def test_malformed_urdf_names_the_file(tmp_path):
    p = write(tmp_path, "<robot name='x'><link name='a'>")
    with pytest.raises(dualasm.UrdfError, match="bad.urdf"):
        dualasm.Robot.from_urdf(p)


def test_inverted_limits(tmp_path):
    text = (REPO / "urdf" / "nextage_open_2f85.urdf").read_text()
    text = text.replace('lower="-2.44346" upper="1.0472"', 'lower="1.0472" upper="-2.44346"', 1)
    assert '1.0472" upper="-2.44346' in text
    p = write(tmp_path, text)
    with pytest.raises(dualasm.UrdfError, match="inverted"):
        dualasm.Robot.from_urdf(p)


def test_unknown_tip_link_suggests():
    with pytest.raises(dualasm.UrdfError, match="RARM_TCP"):
        dualasm.Robot.from_urdf(
            REPO / "urdf" / "nextage_open_2f85.urdf", tip_links=("rarm_tcp", "LARM_TCP")
        )


def test_unknown_link_query(robot):
    with pytest.raises(dualasm.InputError, match="unknown link"):
        robot.link_pose("RARM_JOINT9_Link", robot.initial_pose)


def test_wrong_sizes_and_values(robot):
    with pytest.raises(ValueError, match=r"has shape \(5,\), expected \(6,\).*RARM_JOINT0"):
        robot.fk("right", np.zeros(5))
    with pytest.raises(dualasm.InputError, match="not finite"):
        robot.fk("left", [0, 0, np.nan, 0, 0, 0])
    with pytest.raises(dualasm.InputError, match=r"expected \(12,\)"):
        robot.link_pose("WAIST", np.zeros(6))
    with pytest.raises(dualasm.InputError, match='"right" or "left"'):
        robot.fk("middle", np.zeros(6))
    with pytest.raises(dualasm.InputError, match="array of numbers"):
        robot.fk("right", "abc")
