"""The bad-input sweep's table (issue 14): per input class, the variants tried and how each
ended — a typed error, a result its independent check finds right, or a failure (a silently
wrong result, an untyped exception, a crash, a hang) — with the median time per variant.

The variants are tests/python/_sweep.py's catalogue, each run in its own forked process
(tests/python/test_bad_input_sweep.py asserts the failure columns are 0). Prints a
Markdown table.

Usage: python bench/bad_input.py [--class NAME ...] [--quick]
(``--quick``: the viewer and Python API classes only: a smoke test.)
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

SWEEP = Path(__file__).resolve().parents[1] / "tests" / "python" / "_sweep.py"
CLASSES = ["mesh files", "URDFs", "task files", "grasp DBs", "Python API", "CLI", "viewer",
           "plan.json", "hand files", "SRDF files"]  # fmt: skip
COLUMNS = ("typed", "result", "wrong", "untyped", "crash", "hang")


def run(cls: str, folder: Path) -> tuple[list[dict], float]:
    out = folder / f"{cls.replace(' ', '_')}.jsonl"
    t0 = time.monotonic()
    subprocess.run([sys.executable, str(SWEEP), "--class", cls, "--json", str(out)], check=True)
    return [json.loads(line) for line in out.read_text().splitlines()], time.monotonic() - t0


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--class", dest="classes", action="append", choices=CLASSES)
    p.add_argument("--quick", action="store_true")
    args = p.parse_args()
    classes = args.classes or (["viewer", "Python API"] if args.quick else CLASSES)
    print("| class | variants | " + " | ".join(COLUMNS) + " | median ms / variant | wall s |")
    print("|---|---:|" + "---:|" * (len(COLUMNS) + 2))
    total = dict.fromkeys(("variants", *COLUMNS), 0)
    failures = []
    with tempfile.TemporaryDirectory() as tmp:
        for cls in classes:
            rows, wall = run(cls, Path(tmp))
            counts = {k: sum(r["kind"] == k for r in rows) for k in COLUMNS}
            ms = 1000 * statistics.median(r["seconds"] for r in rows)
            cells = " | ".join(str(counts[k]) for k in COLUMNS)
            print(f"| {cls} | {len(rows)} | {cells} | {ms:.0f} | {wall:.1f} |", flush=True)
            total["variants"] += len(rows)
            for k in COLUMNS:
                total[k] += counts[k]
            failures += [r for r in rows if r["kind"] not in ("typed", "result")]
    cells = " | ".join(str(total[k]) for k in COLUMNS)
    print(f"| **all** | {total['variants']} | {cells} | | |")
    for r in failures:
        print(f"FAILURE {r['kind']}: {r['class']}: {r['name']}: {r['detail'][:300]}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
