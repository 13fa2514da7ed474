"""Running the ``dualasm`` command line in a child process, as a user would."""

from __future__ import annotations

import os
import subprocess
import sys


def run_cli(*args, cwd, db, timeout: float = 300):
    """``python -m dualasm ARGS`` in ``cwd`` with the grasp DB ``db`` and the raster pictures."""
    env = {**os.environ, "DUALASM_GRASP_DB": str(db), "DUALASM_RENDER_BACKEND": "raster"}
    return subprocess.run(
        [sys.executable, "-m", "dualasm", *args], cwd=cwd, env=env, capture_output=True,
        text=True, timeout=timeout,
    )  # fmt: skip
