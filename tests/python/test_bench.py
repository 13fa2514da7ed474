"""The benchmarks still run (issue 12): every ``bench/*.py`` with ``--quick`` (every table on
tiny sizes, a few seconds each) exits 0 and prints its figures. The figures themselves are
not checked: a loaded machine makes them noise, and they mean little at quick sizes.

Each script runs in a fresh process in a temporary folder, with ``$DUALASM_GRASP_DB`` there,
so that nothing is written to the user's cache."""

from __future__ import annotations

import importlib.util
import os
import re
import subprocess
import sys
import time
from pathlib import Path

import pytest

BENCH = Path(__file__).resolve().parents[2] / "bench"
NUM = r"-?\d+(\.\d+)?"


def has(module: str) -> bool:
    return importlib.util.find_spec(module) is not None


# Per script: lines (regular expressions, searched in stdout with re.MULTILINE) it must print.
# Baseline rows are expected when their package is installed here (the script skips them,
# saying so, when it is not).
EXPECTED = {
    "assembly.py": [
        rf"^\(i\)\s+method1\s+{NUM} /\s+{NUM}\s+\w+\s+{NUM} /\s+{NUM}\s+{NUM}x",
        rf"^\(ii\)\s+method2\s+{NUM} /\s+{NUM}\s+success\s+{NUM} /\s+{NUM}\s+{NUM}x",
        r"answers of the Python loop == the C\+\+ search",
        r"^\(iii\) Method 3 \(exhaustive\), .* \d+ triples",
        rf"^  2 workers\s+{NUM} /\s+{NUM} ms .*Python loop / this:\s+{NUM}x",
        rf"IK batch of \d+ targets {NUM}x faster on 2 workers",
        r"^candidates per stage, method2, scenario \(ii\):",
        r"^solutions\s+both\s+\d+\s+\d+",
        r"^distinct \(right, left\) grasp pairs per orientation",
        r"^Method 1's right choice per orientation",
    ],
    "collision.py": [
        rf"hand-only batch \(table \+ part\), dualasm\s+:\s+{NUM} us",
        rf"\.\.\. workers=2\s+:\s+{NUM} us",
        rf"hand-vs-hand pairs, dualasm\s+:\s+{NUM} us",
        rf"is_valid_batch, all states\s+:\s+{NUM} us",
        rf"is_valid, one Python call per state\s+:\s+{NUM} us",
        rf"^BVH .* 10,000 triangles: {NUM} ms",
    ]
    + (
        [
            rf"python-fcl, one call per query \(merged hand\):\s+{NUM} us",
            rf"ratio python-fcl / dualasm\s+:\s+{NUM} x wall.*answers equal on \d+ poses: True",
        ]
        if has("fcl")
        else [r"python-fcl unavailable"]
    ),
    "bad_input.py": [
        r"^\| class \| variants \| typed \| result \| wrong \| untyped \| crash \| hang \|",
        r"^\| viewer \| \d+ \| \d+ \| \d+ \| 0 \| 0 \| 0 \| 0 \| \d+ \|",
        r"^\| \*\*all\*\* \| \d+ \|",
    ],
    "batch.py": [
        rf"^pool, 1 worker\s+2 tasks\s+{NUM} s\s+{NUM} tasks/s",
        rf"^pool, 2 workers\s+2 tasks\s+{NUM} s\s+{NUM} tasks/s",
        rf"^2 workers / 1 worker: {NUM}x \(target >= 1.3x\); median task {NUM} s",
        rf"^grasp-set load \(\d+ grasps\), median of 3: sqlite {NUM} ms, postgres {NUM} ms",
        rf"^2 processes plan one new part at once \(postgres\): {NUM} s .* "
        r"1 planned it, 1 set stored",
    ],
    "scaling.py": [
        r"^search\.level=1, search\.spins=8, grasps\.max_grasps=0"
        rf"\s+{NUM}\s+{NUM}\s+1\.00  success",
        rf"^search\.level=0, .*\s+{NUM}\s+{NUM}\s+{NUM}  success",
        rf"^grasp-set loads \(\d+ grasps\) sqlite\s*: 1 readers\s+{NUM}/s",
    ],
    "cycle.py": [
        rf"^insert only\s+planned in {NUM} s median .* trajectory {NUM} s median, 6 segments",
        rf"^full cycle\s+planned in {NUM} s median .* trajectory {NUM} s median, 13 segments",
        rf"^  place_down\s+line\s+success\s+{NUM} ms",
        rf"^dualasm\.plan, full cycle, warm: {NUM} s median .*success, trajectory {NUM} s",
    ],
    "handover.py": [
        rf"^assembly baseline \(peg_hole task, exhaustive, \d+ candidates\): {NUM} ms median",
        rf"^flat_block/block \(\d+g\)\s+first 10\s+{NUM} ms\s+success .* {NUM}x assembly",
        rf"^flat_block/block \(\d+g top\)\s+from top\s+{NUM} ms",
        rf"^flat_block bore up: direct search {NUM} ms median, infeasible",
        rf"^flat_block left gives\s+issue case\s+{NUM} ms\s+success",
        r"^slowest handover row .* the 5 s target",
    ],
    "funnel_overhead.py": [
        rf"^reasons on / off: {NUM}x",
        rf"^straight lines on / off: {NUM}x",
    ],
    "demos.py": [
        rf"^baseline: import dualasm in a fresh process {NUM} s",
        rf"^\w+\s+{NUM}\s+{NUM}\s+(yes|NO)\s+{NUM}",
        r"^\d+ of \d+ tasks within 3 s",
    ],
    "e2e.py": [
        rf"^python -c pass \(baseline\)\s+{NUM}",
        rf"^import dualasm\s+{NUM}",
        rf"^dualasm --help\s+{NUM}",
        rf"^dualasm demo, cold \(empty grasp DB\)\s+{NUM}",
        rf"^dualasm demo, warm\s+{NUM}",
        rf"^dualasm demo, warm, --no-pictures\s+{NUM}",
        rf"^  robot {NUM}, grasps {NUM}, search {NUM}, motion {NUM}.*; wall {NUM} s",
    ],
    "grasps.py": [
        rf"^peg_hole/block\s+\d+ tri\s+\d+ grasps\s+plan\s+{NUM} ms .* load\s+{NUM} ms",
        rf"^capsule r20 h40 .* plan\s+{NUM} ms .* cached\s+{NUM} ms",
        rf"^    stages ms: .*collision {NUM}",
        r"^\(python .*, 1 repeats, one core\)",
    ],
    "grasps_speed.py": [
        r"^2 objects; baseline: python/dualasm/grasps at HEAD",
        rf"^box 20\s+\d+\s+\d+\s+{NUM}\s+{NUM}\s+{NUM}  yes",
        rf"^total\s+{NUM}\s+{NUM}\s+{NUM}",
    ],
    "grasps_suite.py": [
        rf"^box 20\s+\d+\s+\d+\s+{NUM}\s+{NUM}  \d+ \({NUM}, \d+\)",
        rf"^cyl d20 h40 n256\s+\d+\s+\d+\s+{NUM}\s+{NUM}",
        r"^\d+ objects; pybullet_data meshes skipped \(--quick\)",
        r"^  (PASS|MISS)  >= 20 grasps for every object that fits the jaw",
        r"^  (PASS|MISS)  >= 1 table-clear grasp in the most probable placement",
        r"^  (PASS|MISS)  cylinder grasp counts at 16/64/256 sides within 10 %",
        r"^  (PASS|MISS)  <= 1 s per object up to 20k triangles",
    ],
    "ik.py": [
        rf"^right\s+dualasm IkSolver\s+{NUM}%\s+{NUM}ms\s+{NUM}ms\s+{NUM}x",
        rf"^left\s+KDL NR_JL x1\s+{NUM}%",
        rf"^left\s+KDL LMA x1\s+{NUM}%\s+{NUM}ms\s+{NUM}ms\s+1\.00x",
        r"^right\s+unreachable \(beyond reach\): \d+ of \d+ 'solved'",
        r"^left\s+unreachable \(inside the body\): \d+ of \d+ 'solved'",
    ],
    "motion.py": [
        r"^reference problem: .* the straight joint-space line collides",
        r"^dualasm rrt, range 0\.2 \(issue\)\s+\d+/\d+ ",
        r"^dualasm rrt, default range 2\.77\s+\d+/\d+ ",
        rf"^dualasm rrtconnect\s+\d+/\d+\s+{NUM}ms",
        rf"total incl\. 500 shortcuts: median {NUM} ms",
        rf"^assembly motion \(peg-hole task, .*rrtconnect.*\): \w+, planning {NUM} ms",
        rf"^assembly motion \(peg-hole task, .*, rrt, .*\): \w+, planning {NUM} ms",
        rf"^  transfer\s+plan\s+\w+\s+{NUM} ms",
    ]
    + (
        [r"^validity: dualasm\.Scene \(C\+\+\) vs FclCheck", r"\d+/\d+ agree"]
        if has("fcl")
        else [r"fcl unavailable"]
    )
    + (
        [r"^  OMPL-Py \+ C\+\+ scene cb\s+\d+/\d+ "]
        + ([r"^  OMPL-Py \+ Python fcl\s+\d+/\d+ "] if has("fcl") else [])
        if has("ompl")
        else [r"ompl unavailable"]
    ),
    "regrasp.py": [
        r"^peg_hole_regrasp: success, 1 regrasp\(s\) \(place, moved peg\)",
        r"^flat_block_handover: success, 1 regrasp\(s\) \(handover, block right -> left\)",
        rf"^  regrasp searches\s+{NUM} s median",
        rf"^  direct search \(failed\)\s+{NUM} s median",
        rf"^  regrasp stage\s+{NUM} s median",
        rf"^  peg_hole\s+off\s+{NUM} s\s+on\s+{NUM} s\s+ratio\s+{NUM}x\s+direct, no regrasp",
        rf"^direct tasks with / without regrasp: median ratio {NUM}x",
    ],
    "pictures.py": [
        rf"^raster\s+{NUM} ms\s+{NUM} ms",
        r"^pyrender\s+(\d|unavailable)",  # EGL may not start on this machine
        rf"^four pictures, joints\.png in a new worker\s+median {NUM} s",
        rf"^four pictures, one process, matplotlib warm\s+median {NUM} s",
    ],
    "visuals.py": [
        rf"^bundled \(primitives, today\)\s+\d+\s+{NUM} ms\s+1\.00x\s+{NUM} s\s+{NUM} s\s+1\.00x",
        rf"^published, visual meshes\s+\d+\s+{NUM} ms\s+{NUM}x\s+{NUM} s\s+{NUM} s\s+{NUM}x"
        if (BENCH.parents[1] / "shared" / "reference" / "nextage").is_dir()
        else r"^published Nextage skipped",
    ],
    "timing.py": [
        rf"^  dualasm C\+\+ TOPP-RA\s+{NUM} ms per call",
        rf"^  import dualasm\.motion {NUM} s",
    ]
    + (
        [
            rf"^  toppra \(same setup\)\s+{NUM} ms per call",
            rf"^  speed-up\s+{NUM}x",
            rf"^  duration ours/toppra\s+{NUM} \.\. {NUM}",
        ]
        if has("toppra")
        else [r"toppra unavailable"]
    ),
}


def test_every_script_is_covered():
    assert sorted(EXPECTED) == sorted(p.name for p in BENCH.glob("*.py"))


@pytest.mark.parametrize("script", sorted(EXPECTED))
def test_quick(script, tmp_path):
    env = {**os.environ, "DUALASM_GRASP_DB": str(tmp_path / "grasps.sqlite")}
    t0 = time.perf_counter()
    r = subprocess.run(
        [sys.executable, str(BENCH / script), "--quick"],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
    )
    wall = time.perf_counter() - t0
    out = f"--- stdout:\n{r.stdout[-4000:]}\n--- stderr:\n{r.stderr[-4000:]}"
    assert r.returncode == 0, f"{script} --quick exited {r.returncode} after {wall:.1f} s\n{out}"
    missing = [p for p in EXPECTED[script] if not re.search(p, r.stdout, re.MULTILINE)]
    assert not missing, f"{script} --quick did not print lines matching {missing}\n{out}"
