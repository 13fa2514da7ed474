"""Issue 14's bad-input sweep as a test: every variant of tests/python/_sweep.py's catalogue
(mesh files, URDFs, task files, grasp DBs, Python API arguments, the CLI, the viewer,
plan.json, hand files, SRDF files), each in its own forked process, must end in a typed
error or a result its check finds right: no crash, hang, silently wrong result or untyped
exception.

The sweep runs in a fresh interpreter per class (a process with no other threads to fork
from); bench/bad_input.py prints the same outcomes as a table.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

HERE = Path(__file__).resolve().parent
CLASSES = ["mesh files", "URDFs", "task files", "grasp DBs", "Python API", "CLI", "viewer",
           "plan.json", "hand files", "SRDF files"]  # fmt: skip
#: Fewest variants per class: the sweep must not shrink unnoticed.
MIN_VARIANTS = {"mesh files": 150, "URDFs": 80, "task files": 400, "grasp DBs": 60,
                "Python API": 40, "CLI": 30, "viewer": 6, "plan.json": 60,
                "hand files": 150, "SRDF files": 30}  # fmt: skip


def run_sweep(cls: str, out: Path) -> list[dict]:
    proc = subprocess.run(
        [sys.executable, str(HERE / "_sweep.py"), "--class", cls, "--json", str(out)],
        capture_output=True,
        text=True,
        timeout=900,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    return [json.loads(line) for line in out.read_text().splitlines()]


@pytest.mark.parametrize("cls", CLASSES)
def test_every_bad_input_of_the_class_gets_a_typed_error_or_a_right_result(cls, tmp_path):
    rows = run_sweep(cls, tmp_path / "outcomes.jsonl")
    assert len(rows) >= MIN_VARIANTS[cls]
    failures = [r for r in rows if r["kind"] not in ("typed", "result")]
    assert not failures, "\n".join(
        f"{r['kind']}: {r['name']}: {r['detail'][:400]}" for r in failures
    )
    assert sum(r["kind"] == "typed" for r in rows) > len(rows) // 2  # bad input, mostly refused


def test_the_runner_counts_a_crash_a_hang_and_a_wrong_result(tmp_path):
    """The sweep's own runner, on variants whose outcome is known: it must see each."""
    code = f"""
import os, signal, sys, time
sys.path.insert(0, {str(HERE)!r})
from pathlib import Path
import dualasm, _sweep
V = _sweep.Variant
vs = [
    V("t", "crash", lambda f: os.kill(os.getpid(), signal.SIGSEGV)),
    V("t", "hang", lambda f: time.sleep(60), timeout=1.0),
    V("t", "wrong", lambda f: 42),
    V("t", "untyped", lambda f: {{}}["x"]),
    V("t", "typed", lambda f: dualasm.load_mesh(f / "nope.stl")),
    V("t", "result", lambda f: 1, expect="either", check=lambda r: None),
    V("t", "bad result", lambda f: 2, expect="either", check=lambda r: "two"),
]
out = _sweep.run_all(vs, Path({str(tmp_path)!r}), jobs=2)
print(",".join(o.kind for o in out))
"""
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    kinds = proc.stdout.strip().split(",")
    assert kinds == ["crash", "hang", "wrong", "untyped", "typed", "result", "wrong"]
