"""Issue 14's bad-input sweep, one subprocess per variant, so a crash (SIGSEGV in assimp or
TinyXML) or a hang is a test failure, not a lost run.

Each variant is a Python snippet run with ``python -c``; it prints ``OK`` when the bad input
gave the expected typed error. Items: 1 (COLLADA nested 20,000 deep), 3 (URDF nested 60,000
deep), 5 (COLLADA with no geometry), 6 (a link with two parents), 8 (absurd motion
resolutions, time limit), 11 (search budget while candidates are generated, absurd spins).
"""

from __future__ import annotations

import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest
from _sweep import collada

ROOT = Path(__file__).resolve().parents[2]
NEXTAGE = ROOT / "urdf" / "nextage_open_2f85.urdf"


def run_variant(code: str, timeout: float = 120.0) -> str:
    """Runs the snippet in a fresh interpreter; fails on a signal, a non-zero exit or a hang."""
    try:
        proc = subprocess.run(
            [sys.executable, "-c", textwrap.dedent(code)],
            capture_output=True,
            text=True,
            timeout=timeout,
            cwd=ROOT,
        )
    except subprocess.TimeoutExpired:
        pytest.fail(f"hang: still running after {timeout} s")
    if proc.returncode < 0:
        pytest.fail(f"crashed with signal {-proc.returncode}\n{proc.stderr[-2000:]}")
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-4000:]
    assert proc.stdout.strip().endswith("OK"), proc.stdout
    return proc.stdout


EXPECT_ERROR = """
import dualasm, sys
def expect(error, *needles):
    def run(f):
        try:
            f()
        except error as e:
            msg = str(e)
            missing = [n for n in needles if n not in msg]
            assert not missing, f"{missing} not in: {msg}"
            print(type(e).__name__, msg)
            return
        raise AssertionError(f"no {error.__name__}")
    return run
"""


def _mesh_variants(path: Path) -> dict[str, str]:
    p = repr(str(path))
    return {
        "load_mesh": f"dualasm.load_mesh({p})",
        "plan_grasps": f"dualasm.plan_grasps({p})",
        "Scene.add_object": f"dualasm.Scene(dualasm.Robot.nextage()).add_object('part', {p})",
    }


@pytest.mark.parametrize("via", ["load_mesh", "plan_grasps", "Scene.add_object"])
def test_collada_nested_20000_deep_is_a_mesh_error_not_a_crash(tmp_path, via):
    """Item 1: SIGSEGV inside assimp."""
    path = tmp_path / "deep.dae"
    path.write_text(collada(20000))
    run_variant(
        EXPECT_ERROR
        + f"""
@expect(dualasm.MeshError, {str(path)!r}, "nested 20004 deep")
def _():
    {_mesh_variants(path)[via]}
print("OK")
"""
    )


def _urdf_with_collision_mesh(tmp_path: Path, mesh: Path) -> Path:
    text = NEXTAGE.read_text()
    link = '<link name="RARM_JOINT3_Link">'
    assert link in text
    extra = f'<collision><geometry><mesh filename="{mesh}"/></geometry></collision>'
    urdf = tmp_path / "robot_with_mesh.urdf"
    urdf.write_text(text.replace(link, link + extra, 1))
    return urdf


def test_collada_nested_20000_deep_as_a_urdf_collision_mesh(tmp_path):
    path = tmp_path / "deep.dae"
    path.write_text(collada(20000))
    urdf = _urdf_with_collision_mesh(tmp_path, path)
    run_variant(
        EXPECT_ERROR
        + f"""
@expect(dualasm.InputError, {str(path)!r}, "nested 20004 deep")
def _():
    robot = dualasm.Robot.from_urdf({str(urdf)!r})
    dualasm.Scene(robot)  # the collision meshes are loaded here
print("OK")
"""
    )


@pytest.mark.parametrize("via", ["load_mesh", "plan_grasps"])
@pytest.mark.parametrize("children", [0, 3])
def test_collada_with_no_geometry_has_no_triangles(tmp_path, via, children):
    """Item 5: it became a 21-vertex part built from its node tree, with 22 grasps."""
    path = tmp_path / "nogeom.dae"
    path.write_text(collada(10, geometry=False, children=children))
    run_variant(
        EXPECT_ERROR
        + f"""
@expect(dualasm.MeshError, {str(path)!r}, "has no triangles")
def _():
    {_mesh_variants(path)[via]}
print("OK")
"""
    )


def test_urdf_nested_60000_deep_is_a_urdf_error_not_a_crash(tmp_path):
    """Item 3: SIGSEGV in TinyXML."""
    text = NEXTAGE.read_text()
    head = text.index(">", text.index("<robot")) + 1
    urdf = tmp_path / "deep.urdf"
    urdf.write_text(text[:head] + "<x>" * 60000 + "</x>" * 60000 + text[head:])
    run_variant(
        EXPECT_ERROR
        + f"""
@expect(dualasm.UrdfError, {str(urdf)!r}, "nested 60001 deep")
def _():
    dualasm.Robot.from_urdf({str(urdf)!r})
print("OK")
"""
    )


def test_urdf_link_with_two_parents_is_a_urdf_error(tmp_path):
    """Item 6: links were duplicated and every state was invalid."""
    text = NEXTAGE.read_text()
    extra = (
        '<joint name="SECOND_PARENT" type="fixed"><parent link="LARM_JOINT1_Link"/>'
        '<child link="RARM_JOINT3_Link"/></joint>'
    )
    urdf = tmp_path / "two_parents.urdf"
    urdf.write_text(text.replace("</robot>", extra + "</robot>"))
    run_variant(
        EXPECT_ERROR
        + f"""
@expect(dualasm.UrdfError, {str(urdf)!r}, '"RARM_JOINT3_Link" has two parents',
        '"RARM_JOINT3"', '"SECOND_PARENT"')
def _():
    dualasm.Robot.from_urdf({str(urdf)!r})
print("OK")
"""
    )


MOTION = """
import time, numpy as np, dualasm
from dualasm.motion import Termination, plan_motion
robot = dualasm.Robot.nextage()
scene = dualasm.Scene(robot)
q0 = np.asarray(robot.initial_pose, dtype=float)
q1 = q0.copy()
q1[0] -= 1.0  # both arms outwards: a valid goal one straight 1 rad motion away
q1[6] += 1.0
"""


@pytest.mark.parametrize("resolution", [1e-9, 1e-7, 0.0, 2.0])
def test_plan_motion_rejects_an_absurd_resolution_at_once(resolution):
    """Item 8: resolution=1e-9 ran for hours and ignored the time limit and Ctrl-C."""
    run_variant(
        EXPECT_ERROR
        + MOTION
        + f"""
t0 = time.monotonic()
@expect(dualasm.InputError, "resolution must be in [1e-05, 1] rad")
def _():
    plan_motion(robot, scene, q0, q1, resolution={resolution!r}, termination=Termination(1))
assert time.monotonic() - t0 < 0.5
print("OK")
""",
        timeout=60,
    )


def test_plan_motion_at_the_finest_resolution_honours_the_time_limit():
    """Item 8: 1e-7 took 50 s with time_limit=1; 1e-5 (the finest accepted) must stop."""
    run_variant(
        MOTION
        + """
for limit in (0.3, 1.0):
    t0 = time.monotonic()
    r = plan_motion(robot, scene, q0, q1, resolution=1e-5, termination=Termination(limit))
    wall = time.monotonic() - t0
    print(r.status, round(wall, 3))
    assert r.status.name in ("success", "timeout"), r.message
    assert wall < limit + 0.5, wall
print("OK")
""",
        timeout=120,
    )


def test_ctrl_c_stops_plan_motion_at_the_finest_resolution():
    """Item 8: Ctrl-C was ignored for 26 minutes; it must end the plan within a second."""
    code = textwrap.dedent(
        MOTION
        + """
import signal, sys
# Ctrl-C as at a terminal: a shell starts background jobs (CI's, say) with SIGINT ignored,
# and Python then installs no KeyboardInterrupt handler of its own.
signal.signal(signal.SIGINT, signal.default_int_handler)
print("planning", flush=True)
try:
    plan_motion(
        robot, scene, q0, q1, resolution=1e-5, termination=Termination(120),
        shortcut_attempts=10**6,
    )
except KeyboardInterrupt:
    print("OK", flush=True)
    sys.exit(0)
print("no KeyboardInterrupt", flush=True)
"""
    )
    proc = subprocess.Popen(
        [sys.executable, "-c", code], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    try:
        assert proc.stdout.readline().strip() == "planning"
        # Soon: on an idle machine the whole motion (a straight 1 rad, checked every 1e-5
        # rad) takes about a second, and a plan that ends first never sees the Ctrl-C.
        time.sleep(0.2)
        proc.send_signal(signal.SIGINT)
        t0 = time.monotonic()
        out, err = proc.communicate(timeout=30)
        waited = time.monotonic() - t0
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, out + err
    assert out.strip().endswith("OK"), out + err
    assert waited < 1.5, waited


SEARCH = """
import time, dualasm
from dualasm import _core
from dualasm.assembly import AssemblyTask, CandidateSettings, search_assembly
def task(spins, level=1):
    settings = CandidateSettings(level=level, spins=spins)
    return AssemblyTask.from_sample("peg_hole", candidates=settings)
"""


@pytest.mark.parametrize(("level", "spins"), [(1, 20000), (1, 1000000), (3, 1000), (1, 0)])
def test_absurd_spins_are_an_input_error_at_once(level, spins):
    """Item 11: spins = 1,000,000 still ran at 120 s (and 10**9 was a numpy MemoryError)."""
    run_variant(
        EXPECT_ERROR
        + SEARCH
        + f"""
t = task({spins}, {level})
t0 = time.monotonic()
@expect(dualasm.InputError, "spins", "{spins}")
def _():
    search_assembly(t, termination=_core.Termination(10))
assert time.monotonic() - t0 < 1.0
print("OK")
""",
        timeout=120,
    )


def test_absurd_spins_in_a_task_file_are_a_task_error_naming_the_field():
    run_variant(
        EXPECT_ERROR
        + """
from dualasm.task import TaskError, bundled_tasks, task_from_dict, tomllib
path = bundled_tasks()["peg_hole"]
data = tomllib.loads(path.read_text())
for spins in (20000, 10**9):
    bad = {**data, "search": {**data.get("search", {}), "spins": spins}}
    @expect(TaskError, "search.spins", str(spins))
    def _():
        task_from_dict(bad, path)
print("OK")
""",
        timeout=60,
    )


@pytest.mark.parametrize("budget", [0.05, 1.0])
def test_search_budget_covers_candidate_generation(budget):
    """Item 11: spins = 20,000 took 25 s with budget = 10; generation ignored the budget."""
    run_variant(
        SEARCH
        + f"""
t = task(10000)  # 420,000 candidates, the most accepted
t0 = time.monotonic()
r = search_assembly(t, termination=_core.Termination({budget}))
wall = time.monotonic() - t0
print(r.status, r.candidates_examined, round(wall, 3), r.funnel[:2])
assert r.status == _core.Status.timeout, r.status
assert r.funnel and r.funnel[0].name == "candidates"
assert wall < {budget} + 1.0, wall
print("OK")
""",
        timeout=300,
    )
