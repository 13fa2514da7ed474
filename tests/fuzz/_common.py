"""Shared by the atheris harnesses in tests/fuzz (run them with scripts/fuzz.sh).

Each harness writes the fuzzer's bytes to a file in a fresh temporary folder and hands that
file to one dualasm loader. A :class:`dualasm.InputError` (MeshError, UrdfError, TaskError,
GraspDBError are subclasses) is the promised answer to bad input and is accepted; any other
exception propagates, and atheris reports it as a finding, as it does a crash, a hang (more
than -timeout seconds on one input) or running out of memory (-rss_limit_mb).

Coverage feedback comes from the Python code of dualasm, tomllib and json (instrumented
below); the C++ core (assimp, urdfdom, TinyXML) is not, so there the search is blind mutation.
"""

from __future__ import annotations

import gc
import shutil
import sys
import tempfile
import types
import warnings
from pathlib import Path

import atheris

import dualasm
import dualasm.grasps.db  # noqa: F401  (the lazily imported submodules the harnesses reach,
import dualasm.grasps.part  # noqa: F401  imported before the instrumentation below)
import dualasm.grasps.planner  # noqa: F401
import dualasm.hand  # noqa: F401

INSTRUMENTED = ("dualasm", "tomllib", "json")


def _instrument() -> int:
    """Coverage instrumentation for the Python code the loaders run. instrument_imports()
    does not reach dualasm through the editable install's import hook (its code objects come
    out uninstrumented) and instrument_all() takes minutes, so: every loaded function of
    these packages, in place, as instrument_all() does."""
    n = 0
    for obj in gc.get_objects():
        if not (isinstance(obj, types.FunctionType) and isinstance(obj.__module__, str)):
            continue
        if obj.__module__.split(".")[0] in INSTRUMENTED:
            atheris.instrument_func(obj)
            n += 1
    return n


_instrument()

# Warnings (dualasm.MeshWarning on an open mesh, numpy on odd values) are answers, not findings.
warnings.simplefilter("ignore")


def fuzz(one_input) -> None:
    """Run ``one_input(data: bytes, folder: Path)`` under atheris; InputError is accepted."""
    tmp_root = Path(tempfile.mkdtemp(prefix="dualasm-fuzz-"))

    def test_one(data: bytes) -> None:
        folder = Path(tempfile.mkdtemp(dir=tmp_root))
        try:
            one_input(data, folder)
        except dualasm.InputError:
            pass
        finally:
            shutil.rmtree(folder, ignore_errors=True)

    atheris.Setup(sys.argv, test_one)
    atheris.Fuzz()  # does not return (libFuzzer exits): scripts/fuzz.sh empties TMPDIR
