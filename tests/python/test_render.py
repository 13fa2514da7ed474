"""Pictures: the scene is drawn (robot, hands, parts, table), by both backends, and the four
plan pictures are written."""

from __future__ import annotations

import time

import numpy as np
import pytest
from _sample_plan import sample_plan

import dualasm
from dualasm import render
from dualasm.plan import FunnelStage, Plan, PlanStatus


@pytest.fixture(scope="module")
def robot():
    return dualasm.Robot.nextage()


@pytest.fixture(scope="module")
def plan(robot):
    return sample_plan(robot)


def _near(img, rgb, *, hue_tol=12.0, min_sat=0.55):
    """Mask of pixels of the colour ``rgb`` (0..1) at any brightness: hue within
    ``hue_tol`` degrees, saturation >= ``min_sat`` (robot, table and floor are greyish)."""
    from matplotlib.colors import rgb_to_hsv

    hsv = rgb_to_hsv(img[:, :, :3].astype(float) / 255.0)
    h0 = rgb_to_hsv(np.asarray(rgb, float))[0]
    dh = np.abs((hsv[:, :, 0] - h0 + 0.5) % 1.0 - 0.5) * 360
    return (dh < hue_tol) & (hsv[:, :, 1] >= min_sat) & (hsv[:, :, 2] > 0.2)


def _part_pixels(img, k):
    return int(_near(img, render.PART_COLORS[k]).sum())


def test_hand_fingers_open_to_the_jaw_width():
    T = np.eye(4)
    T[:3, 3] = [0.3, -0.1, 0.2]
    spec, pieces = render.hand_model()
    for w in (0.0, 0.02, 0.085):
        poses = render.hand_piece_poses(T, w)
        inner = {}
        for (_, mesh, moves, _), P in zip(pieces, poses):
            if moves:
                y = (mesh.vertices @ P[:3, :3].T + P[:3, 3])[:, 1] - T[1, 3]
                inner[moves] = y.min() if moves > 0 else y.max()
        assert inner[1] == pytest.approx(w / 2, abs=1e-9)
        assert inner[-1] == pytest.approx(-w / 2, abs=1e-9)


@pytest.mark.parametrize("backend", ["pyrender", "matplotlib"])
def test_scene_shows_robot_parts_and_table(plan, robot, backend):
    if backend == "pyrender" and render.backend_name() != "pyrender":
        pytest.skip("EGL is not available here: only the matplotlib backend can draw")
    r = render.PlanRenderer(plan, robot, backend=backend)
    t0 = time.perf_counter()
    img = r.image(None, camera=r.closeup_camera(0.8), size=(400, 300))
    dt = time.perf_counter() - t0
    assert img.shape == (300, 400, 3) and img.dtype == np.uint8
    bg = (np.asarray(render.COLOR_BACKGROUND) * 255).round()
    assert (np.abs(img.astype(int) - bg).max(axis=2) > 12).mean() > 0.3, "mostly background"
    for k in (0, 1):  # block (orange) and peg (blue) in view
        assert _part_pixels(img, k) > 15, f"part {k} not visible"
    wide = r.image(None, size=(400, 300))
    dark = np.asarray(render.COLOR_HAND) * 255
    assert (np.abs(wide.astype(float) - dark).max(axis=2) < 40).sum() > 50, "no hands"
    rgb = wide.astype(int)
    warm = (rgb[:, :, 0] - rgb[:, :, 2] > 8) & (rgb[:, :, 0] - rgb[:, :, 2] < 60)
    assert warm.mean() > 0.05, "no table (the only warm, pale surface)"
    assert dt < (3.0 if backend == "pyrender" else 20.0)


def test_parts_move_between_frames(plan, robot):
    """The part held by the right hand is lifted: its pixels move up between samples."""
    r = render.PlanRenderer(plan, robot)
    seg = {s.name: s for s in plan.trajectory.segments}
    cam = render.front_left_camera()
    rows = []
    for idx in (seg["close"].end, seg["lift"].end):
        mask = _near(r.image(idx, camera=cam, size=(400, 300)), render.PART_COLORS[0])
        assert mask.sum() > 10
        rows.append(np.nonzero(mask)[0].mean())
    assert rows[1] < rows[0] - 3  # image rows grow downwards


def test_render_scene_without_a_plan(robot):
    img = render.render_scene(robot, robot.initial_pose, size=(320, 240))
    assert img.shape == (240, 320, 3)
    assert (img.astype(int).std(axis=(0, 1)) > 5).all()


def test_save_plan_pictures(plan, robot, tmp_path):
    import matplotlib.image

    t0 = time.perf_counter()
    written = render.save_plan_pictures(plan, tmp_path, robot=robot)
    dt = time.perf_counter() - t0
    assert set(written) == {"assembly.png", "keyframes.png", "joints.png", "funnel.png"}
    for name, path in written.items():
        img = matplotlib.image.imread(path)
        assert img.shape[0] > 300 and img.shape[1] > 600, name
        assert img[:, :, :3].std() > 0.05, f"{name} looks blank"
    assembly = (matplotlib.image.imread(written["assembly.png"])[:, :, :3] * 255).astype(np.uint8)
    assert _part_pixels(assembly, 0) > 200 and _part_pixels(assembly, 1) > 50
    assert dt < 20.0


def test_infeasible_plan_pictures(robot, tmp_path):
    p = Plan(
        PlanStatus.INFEASIBLE,
        funnel=[FunnelStage("assembly orientations", 642), FunnelStage("IK", 0, {"reach": 642})],
    )
    written = render.save_plan_pictures(p, tmp_path, robot=robot)
    assert set(written) == {"assembly.png", "funnel.png"}


def test_unknown_backend_is_an_input_error():
    with pytest.raises(dualasm.InputError, match="render backend 'vulkan'"):
        render.backend_name("vulkan")


def test_parallel_and_serial_pictures_are_identical(plan, robot, tmp_path):
    serial = render.save_plan_pictures(plan, tmp_path / "serial", robot=robot, parallel=False)
    forked = render.save_plan_pictures(plan, tmp_path / "forked", robot=robot, parallel=True)
    assert set(serial) == set(forked)
    for name, path in serial.items():
        assert path.read_bytes() == forked[name].read_bytes(), name


def test_forked_call_returns_the_value_or_raises_the_childs_error():
    assert render._ForkedCall(lambda: {"x": 42}).result() == {"x": 42}

    def fails():
        raise ValueError("out of ink")

    with pytest.raises(RuntimeError, match="ValueError: out of ink"):
        render._ForkedCall(fails).result()
