"""Pictures: the scene is drawn (robot, hands, parts, table) by the C++ rasterizer and, where
EGL works, by pyrender, the two agree on what covers which pixel, and the four plan pictures
are written."""

from __future__ import annotations

import os
import subprocess
import sys
import time

import numpy as np
import pytest

import dualasm
from dualasm import render
from dualasm.plan import FunnelStage, Plan, Status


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


def _pyrender_or_skip():
    try:
        render.backend_name("pyrender")
    except RuntimeError as e:
        pytest.skip(f"pyrender cannot draw here: {e}")


def _foreground(img, bg, tol=60):
    """Pixels mostly covered by something other than the background colour ``bg`` (0..1)."""
    return np.abs(img.astype(float) - np.round(np.asarray(bg) * 255)).max(axis=2) > tol


def _iou(a, b) -> float:
    return float((a & b).sum() / max((a | b).sum(), 1))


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


@pytest.mark.parametrize("backend", ["raster", "pyrender"])
def test_scene_shows_robot_parts_and_table(plan, robot, backend):
    if backend == "pyrender":
        _pyrender_or_skip()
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
    assert dt < 3.0


@pytest.mark.parametrize("view", ["wide", "close"])
def test_raster_and_pyrender_cover_the_same_pixels(plan, robot, view, monkeypatch):
    """Independent cross-check of the projection: same scene and camera, both backends; the
    silhouettes (everything but the background; no floor) must agree, shading may differ.
    The background is magenta, a colour no surface has, not even lit to white."""
    _pyrender_or_skip()
    magenta = (1.0, 0.0, 1.0)
    monkeypatch.setattr(render.backends, "COLOR_BACKGROUND", magenta)
    r = render.PlanRenderer(plan, robot)
    model = render.SceneModel(robot, r.parts, plan.table, floor=False)
    poses = model.poses(*r.state(None))
    cam = render.front_left_camera() if view == "wide" else r.closeup_camera()
    raster = render.render_model(model, poses, cam, (400, 300), backend="raster")
    gl = render.render_model(model, poses, cam, (400, 300), backend="pyrender")
    assert _iou(_foreground(raster, magenta), _foreground(gl, magenta)) >= 0.95
    for k in (0, 1):  # the parts land on the same pixels too (where they are big enough)
        a, b = _near(raster, render.PART_COLORS[k]), _near(gl, render.PART_COLORS[k])
        if a.sum() > 50:
            assert _iou(a, b) > 0.85, f"part {k}"


def test_raster_frames_are_deterministic(plan, robot):
    a = render.PlanRenderer(plan, robot).image(3, size=(320, 240))
    b = render.PlanRenderer(plan, robot).image(3, size=(320, 240))
    np.testing.assert_array_equal(a, b)


def test_raster_frame_is_fast(plan, robot):
    r = render.PlanRenderer(plan, robot)
    r.image(None)
    times = []
    for _ in range(5):
        t0 = time.perf_counter()
        r.image(None, size=(800, 600))
        times.append(time.perf_counter() - t0)
    assert min(times) < 0.1  # ~10 ms here; generous for a loaded machine


def test_drawing_a_plan_imports_no_gl_trimesh_or_scipy(plan, robot, tmp_path):
    plan.save(tmp_path, robot=robot, pictures=False)
    code = (
        "import sys\n"
        "from dualasm.plan import Plan\n"
        "from dualasm.render import PlanRenderer\n"
        f"img = PlanRenderer(Plan.load({str(tmp_path)!r})).image(None, size=(200, 150))\n"
        "assert img.shape == (150, 200, 3) and img.std() > 5\n"
        "print([m for m in ('trimesh', 'pyrender', 'scipy', 'OpenGL') if m in sys.modules])\n"
    )
    env = {k: v for k, v in os.environ.items() if k != "DUALASM_RENDER_BACKEND"}
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=120
    )
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "[]"


@pytest.mark.parametrize(
    ("mesh", "volume"),
    [
        (render.box_mesh((0.1, 0.2, 0.3)), 0.006),
        (render.cylinder_mesh(0.05, 0.2), 0.2 * 16 * 0.05**2 * np.sin(2 * np.pi / 32)),
        (render.sphere_mesh(0.1), None),
    ],
    ids=["box", "cylinder", "sphere"],
)
def test_primitive_meshes_are_closed_and_wound_outwards(mesh, volume):
    assert mesh.diagnostics().clean
    v, f = mesh.vertices, mesh.faces
    signed = np.einsum("ij,ij->i", v[f[:, 0]], np.cross(v[f[:, 1]], v[f[:, 2]])).sum() / 6
    if volume is None:
        assert 0.9 * 4 / 3 * np.pi * 0.1**3 < signed < 4 / 3 * np.pi * 0.1**3
    else:
        assert signed == pytest.approx(volume, rel=1e-9)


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
        assert img.shape[0] > (150 if name == "funnel.png" else 300) and img.shape[1] > 600, name
        assert img[:, :, :3].std() > 0.05, f"{name} looks blank"
    assembly = (matplotlib.image.imread(written["assembly.png"])[:, :, :3] * 255).astype(np.uint8)
    assert _part_pixels(assembly, 0) > 200 and _part_pixels(assembly, 1) > 50
    assert dt < 20.0


def test_infeasible_plan_pictures(robot, tmp_path):
    p = Plan(
        Status.infeasible,
        funnel=[FunnelStage("assembly orientations", 642), FunnelStage("IK", 0, {"reach": 642})],
    )
    written = render.save_plan_pictures(p, tmp_path, robot=robot)
    assert set(written) == {"assembly.png", "funnel.png"}


def test_backend_choice(monkeypatch):
    monkeypatch.delenv("DUALASM_RENDER_BACKEND", raising=False)
    assert render.backend_name() == render.backend_name("auto") == "raster"
    monkeypatch.setenv("DUALASM_RENDER_BACKEND", "raster")
    assert render.backend_name() == "raster"
    for bad in ("vulkan", "matplotlib"):
        with pytest.raises(dualasm.InputError, match=f"render backend '{bad}'"):
            render.backend_name(bad)


def test_parallel_and_serial_pictures_are_identical(plan, robot, tmp_path):
    serial = render.save_plan_pictures(plan, tmp_path / "serial", robot=robot, parallel=False)
    forked = render.save_plan_pictures(plan, tmp_path / "forked", robot=robot, parallel=True)
    assert set(serial) == set(forked)
    for name, path in serial.items():
        assert path.read_bytes() == forked[name].read_bytes(), name


def test_plot_worker_started_early_draws_the_plots(plan, robot, tmp_path):
    with render.PlotWorker() as worker:
        worker.submit(plan, render.joint_limits(robot), tmp_path)
        written = worker.result()
    assert set(written) == {"joints.png"}
    (tmp_path / "here").mkdir()
    serial = render.PlotWorker(enabled=False)
    serial.submit(plan, render.joint_limits(robot), tmp_path / "here")
    for name, path in serial.result().items():
        assert path.read_bytes() == written[name].read_bytes(), name


def test_plot_worker_raises_the_childs_error(plan, tmp_path):
    with render.PlotWorker() as worker:
        worker.submit(plan, {}, tmp_path)  # no joint limits for the arms
        with pytest.raises(RuntimeError, match="in the worker process: KeyError"):
            worker.result()


def test_funnel_bars_follow_the_counts(tmp_path):
    stages = [FunnelStage("a", 4000), FunnelStage("b", 400, {"rejected": 3600}),
              FunnelStage("c", 40), FunnelStage("d", 0, {"rejected": 40})]  # fmt: skip
    page = render.funnel_figure(Plan(Status.infeasible, funnel=stages))
    img = np.asarray(page.image).astype(int)
    blue = (img[:, :, 2] - img[:, :, 0] > 80) & (img[:, :, 2] > 120)
    red = (img[:, :, 0] - img[:, :, 2] > 80) & (img[:, :, 0] > 150)
    rows = np.flatnonzero(blue.any(axis=1) | red.any(axis=1))
    bands = np.split(rows, np.flatnonzero(np.diff(rows) > 1) + 1)
    assert len(bands) == 4
    widths = [int(blue[b].sum(axis=1).max()) for b in bands[:3]]
    assert widths[0] > widths[1] > widths[2] > 0
    # log scale: equal ratios give equal steps
    assert abs((widths[0] - widths[1]) - (widths[1] - widths[2])) <= 2
    assert red[bands[3]].any() and not blue[bands[3]].any()


def test_plot_worker_that_hangs_is_replaced_by_drawing_here(plan, robot, tmp_path, monkeypatch):
    import os

    parent, draw = os.getpid(), render.plots._draw_plots

    def hangs_in_the_child(*args):
        if os.getpid() != parent:
            time.sleep(60)
        return draw(*args)

    monkeypatch.setattr(render.plots, "_draw_plots", hangs_in_the_child)
    worker = render.PlotWorker()
    worker.timeout = 1.0
    t0 = time.perf_counter()
    worker.submit(plan, render.joint_limits(robot), tmp_path)
    assert set(worker.result()) == {"joints.png"}
    assert time.perf_counter() - t0 < 30
