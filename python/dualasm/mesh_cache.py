"""A disk cache of facts computed from a mesh: its mass properties and stable placements.

Both need trimesh (and with it scipy), whose import alone costs about 0.7 s of every warm
plan that places a part automatically or puts the product down. The facts depend on the
mesh's arrays and a few parameters only, so they are cached by a hash of exactly those:
``$DUALASM_CACHE_DIR``, else ``$XDG_CACHE_HOME/dualasm/mesh-facts``, else
``~/.cache/dualasm/mesh-facts``, one small JSON file per entry. Floats round-trip exactly
through JSON, so a cached fact equals the computed one bit for bit.

An entry is written whole (a temporary file, then a rename) or not at all; an unreadable,
truncated or foreign entry is recomputed and rewritten, and a cache folder that cannot be
written only costs the time (the fact is still returned). ``DUALASM_CACHE_DIR=off`` turns
the cache off.
"""

from __future__ import annotations

import hashlib
import json
import os
import tempfile
from collections.abc import Callable
from pathlib import Path

import numpy as np

#: Bumped when a cached fact's computation changes, so old entries are not reused.
VERSION = 1
ENV_VAR = "DUALASM_CACHE_DIR"


def cache_dir() -> Path | None:
    """The cache folder, or None when ``$DUALASM_CACHE_DIR`` is ``off``."""
    env = os.environ.get(ENV_VAR)
    if env:
        return None if env.strip().lower() == "off" else Path(env).expanduser()
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base).expanduser() / "dualasm" / "mesh-facts"


def key_of(kind: str, arrays: tuple[np.ndarray, ...], params: dict) -> str:
    """The hex key of fact ``kind`` of ``arrays`` (hashed with their dtype and shape) and
    ``params`` (JSON-able)."""
    h = hashlib.sha256(f"{kind}/{VERSION}/{json.dumps(params, sort_keys=True)}".encode())
    for a in arrays:
        a = np.ascontiguousarray(a)
        h.update(f"{a.dtype.str}{a.shape}".encode())
        h.update(a.tobytes())
    return h.hexdigest()


def cached(kind: str, arrays: tuple[np.ndarray, ...], params: dict, compute: Callable[[], dict]):
    """``compute()`` (a JSON-able dict), or the stored result of an earlier call with the
    same ``kind``, ``arrays`` and ``params``."""
    folder = cache_dir()
    if folder is None:
        return compute()
    key = key_of(kind, arrays, params)
    path = folder / f"{kind}-{key}.json"
    stored = _read(path, key)
    if stored is not None:
        return stored
    value = compute()
    _write(path, key, value)
    return value


def _read(path: Path, key: str):
    try:
        entry = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    if not isinstance(entry, dict) or entry.get("key") != key or "value" not in entry:
        return None
    return entry["value"]


def _write(path: Path, key: str, value) -> None:
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=".tmp-", suffix=".json")
    except OSError:
        return
    try:
        with os.fdopen(fd, "w") as f:
            json.dump({"key": key, "value": value}, f)
        os.replace(tmp, path)
    except (OSError, TypeError, ValueError):
        try:
            os.unlink(tmp)
        except OSError:
            pass
