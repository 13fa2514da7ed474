"""The public Nextage Open description as published (../shared/reference/nextage: arms that end
at the wrist flanges, package:// meshes, no SRDF) plans the bundled peg-and-hole with the task's
``[robot] tcp`` and ``home``, and the plan verifies. Skips where the reference is absent."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import dualasm
from dualasm.pipeline import verify
from dualasm.task import bundled_tasks, load_task

FLANGES = ("RARM_JOINT5_Link", "LARM_JOINT5_Link")


def quat_xyzw(R: np.ndarray) -> list[float]:
    """(qx, qy, qz, qw) of a rotation matrix (Shepperd: the largest of w, x, y, z first)."""
    t = np.trace(R)
    cands = [t, R[0, 0], R[1, 1], R[2, 2]]
    k = int(np.argmax(cands))
    if k == 0:
        w = np.sqrt(1 + t) / 2
        q = [(R[2, 1] - R[1, 2]) / (4 * w), (R[0, 2] - R[2, 0]) / (4 * w),
             (R[1, 0] - R[0, 1]) / (4 * w), w]  # fmt: skip
    else:
        i, j, m = k - 1, k % 3, (k + 1) % 3
        s = np.sqrt(1 + R[i, i] - R[j, j] - R[m, m]) * 2
        q = [0.0, 0.0, 0.0, (R[m, j] - R[j, m]) / s]
        q[i] = s / 4
        q[j] = (R[j, i] + R[i, j]) / s
        q[m] = (R[m, i] + R[i, m]) / s
    return [float(x) for x in q]


def flange_to_tcp(bundled: dualasm.Robot, published: dualasm.Robot, arm: str) -> np.ndarray:
    """T_flange_tcp: the bundled model's TCP (its RARM_TCP / LARM_TCP, FK) seen from the
    published model's flange (FK of the other model) at the bundled initial pose."""
    q = bundled.initial_pose
    flange = FLANGES[0] if arm == "right" else FLANGES[1]
    T_world_tcp = bundled.link_pose(bundled.tcp_link(arm), q)
    return np.linalg.inv(published.link_pose(flange, q)) @ T_world_tcp


def pose_toml(T: np.ndarray) -> str:
    xyz = ", ".join(f"{x:.17g}" for x in T[:3, 3])
    quat = ", ".join(f"{x:.17g}" for x in quat_xyzw(T[:3, :3]))
    return f"{{ xyz = [{xyz}], quat_xyzw = [{quat}] }}"


@pytest.fixture(scope="module")
def published_task(reference_dir: Path, tmp_path_factory) -> Path:
    """The bundled peg-and-hole task with ``[robot]`` = the published Nextage: its URDF and
    package folder, flange tips, the flange → finger-pad offset as ``tcp`` and the bundled
    initial pose as ``home``."""
    urdf = reference_dir / "urdf" / "NextageOpen.urdf"
    bundled = dualasm.Robot.nextage()
    bare = dualasm.Robot.from_urdf(urdf, package_dirs=[reference_dir], tip_links=FLANGES)
    T = {arm: flange_to_tcp(bundled, bare, arm) for arm in ("right", "left")}
    src = bundled_tasks()["peg_hole"]
    text = src.read_text()
    for name in ("block.stl", "peg.stl"):  # the task is copied elsewhere: absolute meshes
        text = text.replace(f'"{name}"', f'"{src.parent / name}"')
    home = ", ".join(f"{x:.17g}" for x in bundled.initial_pose)
    text += (
        "\n[robot]\n"
        f'urdf = "{urdf}"\n'
        f'package_dirs = ["{reference_dir}"]\n'
        f'tip_links = ["{FLANGES[0]}", "{FLANGES[1]}"]\n'
        f"tcp = {{ right = {pose_toml(T['right'])}, left = {pose_toml(T['left'])} }}\n"
        f"home = [{home}]\n"
    )
    path = tmp_path_factory.mktemp("published") / "task.toml"
    path.write_text(text)
    return path


def test_flange_offset_is_the_same_in_each_flange_frame(reference_dir):
    """DESIGN's TCP frame needs no mirroring on Nextage: both arms' offsets agree."""
    bundled = dualasm.Robot.nextage()
    bare = dualasm.Robot.from_urdf(
        reference_dir / "urdf" / "NextageOpen.urdf", package_dirs=[reference_dir],
        tip_links=FLANGES,
    )  # fmt: skip
    right, left = (flange_to_tcp(bundled, bare, arm) for arm in ("right", "left"))
    np.testing.assert_allclose(right, left, atol=1e-9)
    assert np.linalg.norm(right[:3, 3]) == pytest.approx(0.20647, abs=1e-6)  # flange → pads


@pytest.mark.filterwarnings("ignore::dualasm.MeshWarning")  # the .dae meshes are open
def test_published_nextage_plans_and_verifies(published_task, tmp_path):
    task = load_task(published_task)
    bundled = dualasm.Robot.nextage()
    world = dualasm.World.from_task(task)
    robot = world.robot
    assert robot.tip_link("right") == FLANGES[0]
    assert robot.tcp_link("right") != FLANGES[0]  # the TCP link the tcp offset added
    np.testing.assert_allclose(robot.initial_pose, bundled.initial_pose, atol=1e-12)
    # The TCP of the published model is the bundled model's, in FK and IK alike.
    rng = np.random.default_rng(0)
    for arm in ("right", "left"):
        lo, hi = robot.joint_limits(arm)
        for q in rng.uniform(lo, hi, (20, 6)):
            np.testing.assert_allclose(robot.fk(arm, q), bundled.fk(arm, q), atol=1e-9)
        target = bundled.fk(arm, bundled.arm_q(arm, bundled.initial_pose))
        target[:3, 3] += [0.05, 0.0, -0.05]
        q = robot.ik(arm, target)
        assert q is not None
        np.testing.assert_allclose(robot.fk(arm, q), target, atol=1e-5)

    plan = dualasm.plan(task, grasp_db=tmp_path / "g.sqlite", world=world)
    assert plan.status == dualasm.Status.success, plan.message
    # It starts at the task's home and re-verifies with the robot rebuilt from plan.json.
    np.testing.assert_allclose(plan.trajectory.q[0], bundled.initial_pose, atol=1e-9)
    assert verify(plan, robot, world=world) == []
    plan.save(tmp_path / "out", pictures=False)
    loaded = dualasm.Plan.load(tmp_path / "out" / "plan.json")
    again = loaded.make_robot()
    assert again.tcp_link("left") == robot.tcp_link("left")
    np.testing.assert_allclose(again.initial_pose, robot.initial_pose)
    assert verify(loaded, again, world=world) == []
