"""One termination condition (issue 12): dualasm.Termination bounds a whole plan and each of
its stages; when it fires the plan ends as timeout or cancelled, whatever stage it is in."""

from __future__ import annotations

import threading
import time

import pytest

import dualasm
from dualasm import Status, Termination
from dualasm.task import bundled_tasks, load_task

PEG_HOLE = bundled_tasks()["peg_hole"]


def test_the_python_object():
    t = Termination(10.0)
    assert t.reason == Status.success and not t.should_stop() and 0 < t.remaining <= 10
    child = t.within(0.0)
    assert child.reason == Status.timeout and t.reason == Status.success
    t.cancel()
    assert t.cancelled and child.should_stop() and t.reason == Status.cancelled
    assert Termination().remaining == float("inf")
    with pytest.raises(dualasm.InputError, match="time_budget"):
        Termination(-1.0)
    assert str(Status.cancelled) == Status.cancelled.value == Status.cancelled.label == "cancelled"
    assert Status.parse("invalid_goal") == Status.invalid_goal


@pytest.fixture(scope="module")
def warm_db(tmp_path_factory):
    db = tmp_path_factory.mktemp("db") / "g.sqlite"
    assert dualasm.plan(load_task(PEG_HOLE), grasp_db=db).ok
    return db


def test_a_cancelled_termination_cancels_the_plan_at_its_first_stage(tmp_path):
    t = Termination()
    t.cancel()
    result = dualasm.plan(load_task(PEG_HOLE), grasp_db=tmp_path / "g.sqlite", termination=t)
    assert result.status is Status.cancelled, result.message
    assert '"status": "cancelled"' in result.to_json()


def test_cancel_from_another_thread_ends_the_search_or_motion(warm_db):
    t = Termination()
    threading.Timer(0.3, t.cancel).start()
    t0 = time.perf_counter()
    result = dualasm.plan(load_task(PEG_HOLE), grasp_db=warm_db, termination=t)
    assert result.status is Status.cancelled, result.message
    assert time.perf_counter() - t0 < 30


def test_a_whole_plan_budget_ends_it_as_a_timeout(warm_db):
    result = dualasm.plan(load_task(PEG_HOLE), grasp_db=warm_db, termination=Termination(0.05))
    assert result.status is Status.timeout, result.message


def test_without_a_termination_the_plan_is_unchanged(warm_db):
    a = dualasm.plan(load_task(PEG_HOLE), grasp_db=warm_db)
    b = dualasm.plan(load_task(PEG_HOLE), grasp_db=warm_db, termination=Termination(3600))
    assert a.to_json(include_timings=False) == b.to_json(include_timings=False)
