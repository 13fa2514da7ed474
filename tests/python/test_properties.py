"""Property tests (issue 14), drawn by hypothesis: IK round trips on any reachable pose, and
the grasp DB keeping every committed set whatever the order of writes, reads and kills."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from test_grasp_db import MAKE, assert_same, make_hand, make_part, make_set

from dualasm.grasps import GraspDB, GraspPlannerSettings


@pytest.mark.parametrize("arm", ["right", "left"])
@settings(
    max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(draw=st.integers(0, 2**32 - 1), seed=st.integers(0, 2**32 - 1), margin=st.floats(0.02, 0.1))
def test_ik_of_fk_reaches_the_pose_within_the_limits(robot, arm, draw, seed, margin):
    """FK∘IK on a batch of 40 poses made by FK from joint values drawn inside the limits
    (``margin``, 2-10 % of the range, in from each end): every answer lies inside the limits and
    reaches its pose within 1e-5 m / 1e-4 rad; the same seed gives the same answers; at
    most two poses of the 40 are missed (random restarts do miss poses near the limits of
    several joints at once: 1 in 2,000 drawn 5 % in from the limits, more right at them)."""
    lo, hi = robot.joint_limits(arm)
    u = np.random.default_rng(draw).random((40, 6))
    Q = lo + (hi - lo) * (margin + (1 - 2 * margin) * u)
    T = np.array([robot.fk(arm, q) for q in Q])
    S, ok = robot.ik_batch(arm, T, seed=seed)
    assert (~ok).sum() <= 2, Q[~ok]
    for sol, target in zip(S[ok], T[ok]):
        assert np.all(sol >= lo - 1e-12) and np.all(sol <= hi + 1e-12)
        F = robot.fk(arm, sol)
        assert np.linalg.norm(F[:3, 3] - target[:3, 3]) < 1e-5
        cos = np.clip((np.trace(F[:3, :3].T @ target[:3, :3]) - 1) / 2, -1, 1)
        assert np.arccos(cos) < 1e-4
    again, ok_again = robot.ik_batch(arm, T, seed=seed)
    np.testing.assert_array_equal(ok_again, ok)
    np.testing.assert_array_equal(again[ok], S[ok])


# ------------------------------------------------------------------------ grasp DB
WRITE_ONE = textwrap.dedent(
    """
    import sys
    exec(open(sys.argv[1]).read())
    from pathlib import Path
    from dualasm.grasps import GraspDB, GraspPlannerSettings
    path, hand_dir = sys.argv[2], sys.argv[3]
    size, n, seed = float(sys.argv[4]), int(sys.argv[5]), int(sys.argv[6])
    hand = Hand.from_json(Path(hand_dir) / "hand.json")
    part = make_part((size, 0.03, 0.02), f"p{size:g}")
    print("START", flush=True)
    GraspDB(path, timeout=60).put(make_set(part, hand, n, seed=seed), part=part, hand=hand)
    print("DONE", flush=True)
    """
)

#: One step: (part size index, grasps, seed, kill after s or None to let it finish).
step = st.tuples(
    st.integers(0, 2),
    st.integers(0, 30000),
    st.integers(0, 3),
    st.one_of(st.none(), st.floats(min_value=0.0, max_value=0.3)),
)
SIZES = (0.04, 0.05, 0.06)


@settings(
    max_examples=8, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(steps=st.lists(step, min_size=1, max_size=4))
def test_any_interleaving_of_writes_and_kills_loses_nothing(tmp_path_factory, steps):
    """Writers run one after another, some SIGKILLed at a random moment: afterwards the DB
    passes its check and holds, for each (part, seed), exactly the last set a writer
    committed (a killed writer's set is there whole or not at all), bit for bit."""
    tmp = tmp_path_factory.mktemp("interleave")
    hand = make_hand(tmp / "hand")
    (tmp / "make.py").write_text(MAKE)
    (tmp / "write_one.py").write_text(WRITE_ONE)
    path = tmp / "g.sqlite"
    expected: dict[tuple[int, int], set[int]] = {}  # (size, seed) -> grasp counts it may hold
    for size_i, n, seed, kill_after in steps:
        proc = subprocess.Popen(
            [sys.executable, str(tmp / "write_one.py"), str(tmp / "make.py"), str(path),
             str(tmp / "hand"), str(SIZES[size_i]), str(n), str(seed)],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        )  # fmt: skip
        try:
            assert proc.stdout.readline().strip() == "START", proc.stderr.read()
            if kill_after is not None:
                time.sleep(kill_after)
                proc.send_signal(signal.SIGKILL)
            out, err = proc.communicate(timeout=120)
        finally:
            if proc.poll() is None:
                proc.kill()
                proc.communicate()
        key = (size_i, seed)
        before = expected.get(key, {None})
        if proc.returncode == 0:
            expected[key] = {n}
        else:
            assert proc.returncode == -signal.SIGKILL, err
            committed = "DONE" in out
            expected[key] = {n} if committed else before | {n}
    with GraspDB(path) as db:
        db.check()
        for (size_i, seed), counts in expected.items():
            part = make_part((SIZES[size_i], 0.03, 0.02), f"p{SIZES[size_i]:g}")
            got = db.get(part, hand=hand, settings=GraspPlannerSettings(seed=seed))
            have = None if got is None else len(got)
            assert have in counts, (size_i, seed, have, counts)
            if got is not None:
                assert_same(got, make_set(part, hand, have, seed=seed))


# ------------------------------------------------------------------------ load
HOG = "import time\nend = time.monotonic() + 600\nwhile time.monotonic() < end:\n    pass\n"


def test_a_plan_beside_a_cpu_hog_is_the_plan_of_an_idle_machine(tmp_path):
    """Budgets are counted in attempts and iterations, wall time only caps them: the same
    task and seed give the same plan.json (timings aside) with every core kept busy."""
    import dualasm
    from dualasm.task import bundled_tasks, load_task

    task = load_task(bundled_tasks()["peg_hole"])
    db = tmp_path / "g.sqlite"
    idle = dualasm.plan(task, grasp_db=db).to_json(include_timings=False)
    hogs = [subprocess.Popen([sys.executable, "-c", HOG]) for _ in range(2 * (os.cpu_count() or 1))]
    try:
        busy = dualasm.plan(task, grasp_db=db).to_json(include_timings=False)
    finally:
        for h in hogs:
            h.kill()
            h.wait()
    assert '"status": "success"' in idle
    assert busy == idle
