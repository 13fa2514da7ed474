"""The browser viewer: poses follow the trajectory, and a real headless Chromium draws it."""

from __future__ import annotations

import argparse
import shutil
import socket
import time

import numpy as np
import pytest

from dualasm import viewer

CHROME_FLAGS = (
    "--headless=new --no-sandbox --disable-dev-shm-usage --disable-gpu --use-gl=angle "
    "--use-angle=swiftshader --enable-unsafe-swiftshader --window-size=1100,750"
).split()


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture()
def view(plan, robot):
    v = viewer.PlanViewer(plan, robot, port=_free_port())
    yield v
    v.close()


def _T(handle) -> np.ndarray:
    w, x, y, z = handle.wxyz
    T = np.eye(4)
    T[:3, :3] = [
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ]
    T[:3, 3] = handle.position
    return T


def test_quaternion_conversion_round_trips():
    rng = np.random.default_rng(0)
    for _ in range(200):
        q = rng.normal(size=4)
        q /= np.linalg.norm(q)
        h = type("H", (), {"wxyz": q, "position": np.zeros(3)})
        R = _T(h)[:3, :3]
        q2 = viewer.wxyz_from_matrix(R)
        assert min(np.linalg.norm(q2 - q), np.linalg.norm(q2 + q)) < 1e-9


def test_scene_follows_the_trajectory(view, plan, robot):
    traj = plan.trajectory
    poses = plan.part_poses(robot)
    for i in (0, len(traj.times) // 2, len(traj.times) - 1):
        view.set_time(traj.times[i])
        assert view.time == pytest.approx(traj.times[i])
        for k, arm in enumerate(("right", "left")):
            tcp = robot.link_pose(robot.tip_link(arm), traj.q[i])
            np.testing.assert_allclose(_T(view._hands[k][0]), tcp, atol=1e-6)
        for name, frame in view._parts.items():
            np.testing.assert_allclose(_T(frame), poses[name][i], atol=1e-6)
        # the chosen grasps are drawn on the parts until the hands take them
        for k, arm in enumerate(("right", "left")):
            assert view._grasp_nodes[arm][0].visible == (not traj.attached[i, k])
    view.set_time(1e9)  # clamped to the end
    assert view.time == pytest.approx(traj.duration)
    assert view.segment_text.value == traj.segments[-1].name


def test_playback_advances_and_pauses(view):
    view.set_time(0.0)
    view.start(play=True)
    time.sleep(0.5)
    assert view.time > 0.1
    view.playing = False
    time.sleep(0.1)
    t = view.time
    time.sleep(0.3)
    assert view.time == t


def test_view_command_is_registered():
    from dualasm import cli

    p = argparse.ArgumentParser()
    cli.add_view_command(p.add_subparsers(dest="command"))
    args = p.parse_args(["view", "OUT/plan.json", "--port", "9000"])
    assert args.plan == "OUT/plan.json" and args.port == 9000 and args.func is cli._cmd_view
    assert p.parse_args(["view", "OUT"]).port is None  # the viewer's DEFAULT_PORT then


def _chrome():
    binary = shutil.which("chromium") or shutil.which("chromium-browser")
    driver = shutil.which("chromedriver")
    if binary is None or driver is None:
        pytest.skip(
            "Chromium is not installed (Debian: apt-get install chromium chromium-driver; "
            "scripts/setup.sh does this)"
        )
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    opts = webdriver.ChromeOptions()
    opts.binary_location = binary
    for flag in CHROME_FLAGS:
        opts.add_argument(flag)
    return webdriver.Chrome(service=Service(driver), options=opts)


def _screenshot(driver) -> np.ndarray:
    import io

    import matplotlib.image

    png = driver.get_screenshot_as_png()
    return (matplotlib.image.imread(io.BytesIO(png), format="png")[:, :, :3] * 255).astype(int)


def _scene_stats(img: np.ndarray) -> dict:
    """Pixel counts in the 3D view (the GUI panel on the right is left out)."""
    from matplotlib.colors import rgb_to_hsv

    view = img[:, : int(img.shape[1] * 0.7)]
    hsv = rgb_to_hsv(view / 255.0)
    grey = (hsv[:, :, 1] < 0.08) & (hsv[:, :, 2] > 0.15) & (hsv[:, :, 2] < 0.8)
    orange = (np.abs(hsv[:, :, 0] * 360 - 27) < 14) & (hsv[:, :, 1] > 0.55)
    return {"robot": int(grey.sum()), "part": int(orange.sum())}


def test_viewer_draws_the_robot_in_headless_chromium(view):
    driver = _chrome()
    try:
        t0 = time.perf_counter()
        driver.get(view.url)
        stats = {}
        while time.perf_counter() - t0 < 60:
            time.sleep(0.5)
            first = _screenshot(driver)
            stats = _scene_stats(first)
            if stats["robot"] > 20000 and stats["part"] > 30:
                break
        first_frame = time.perf_counter() - t0
        print(f"viewer first frame after {first_frame:.1f} s: {stats}")
        assert stats["robot"] > 20000, f"robot not drawn (blank canvas?): {stats}"
        assert stats["part"] > 30, f"parts not drawn: {stats}"

        # a pose set from Python shows up in a later screenshot
        view.set_time(view.duration)
        changed = 0.0
        t1 = time.perf_counter()
        while time.perf_counter() - t1 < 10:
            time.sleep(0.3)
            diff = np.abs(_screenshot(driver) - first).max(axis=2) > 30
            changed = diff[:, : int(diff.shape[1] * 0.7)].mean()
            if changed > 0.01:
                break
        assert changed > 0.01, "the scene did not change after set_time()"
    finally:
        driver.quit()
