"""Triangle meshes: loading through assimp, conversion from trimesh / arrays, warnings.

Meshes are in metres. Files in other units are scaled by an explicit ``unit`` (0.001 for mm);
nothing is guessed. Bad meshes raise :class:`dualasm.MeshError`; suspicious but usable ones
(degenerate triangles, open or non-manifold edges) load with a :class:`MeshWarning`.
"""

from __future__ import annotations

import os
import stat
import warnings
from os import PathLike
from typing import Any, Union

import numpy as np

from . import _core

TriangleMesh = _core.TriangleMesh
MeshLike = Union["_core.TriangleMesh", tuple, str, PathLike, Any]


# Mesh file units by name: metres per file unit (task files, ``--unit`` on the command line).
UNITS = {"m": 1.0, "cm": 0.01, "mm": 0.001, "inch": 0.0254}


def unit_scale(value: str | float) -> float:
    """Metres per mesh-file unit for a unit name in :data:`UNITS` or a positive number
    (given as a number or a string); :class:`dualasm.InputError` otherwise."""
    if isinstance(value, str) and value.strip() in UNITS:
        return UNITS[value.strip()]
    try:
        scale = float(value)
    except (TypeError, ValueError):
        scale = float("nan")
    if not (scale > 0 and scale < float("inf")):
        raise _core.InputError(
            f"unit {value!r}: expected one of {', '.join(UNITS)} or a positive number "
            "(metres per file unit, e.g. 0.001)"
        )
    return scale


class MeshWarning(UserWarning):
    """A mesh has degenerate triangles or is open / non-manifold (it is used as it is)."""


def warn_if_unclean(mesh: _core.TriangleMesh, what: str, stacklevel: int = 3) -> None:
    """Issue a :class:`MeshWarning` naming ``what`` when ``mesh`` is open or degenerate."""
    d = mesh.diagnostics()
    if not d.clean:
        detail = d.summary()
        if not d.closed:
            detail += " (no inside: only its surface collides)"
        warnings.warn(f"{what}: {detail}", MeshWarning, stacklevel=stacklevel)


_NOT_REGULAR = (
    (stat.S_ISFIFO, "a FIFO"),
    (stat.S_ISCHR, "a character device"),
    (stat.S_ISBLK, "a block device"),
    (stat.S_ISSOCK, "a socket"),
)


def check_file_path(path: str | PathLike, what: str, error=None) -> str:
    """``path`` as a string, checked before a C++ loader sees it: ``error`` (default
    :class:`dualasm.MeshError`) naming ``what`` if it holds a NUL byte (C would read the
    path only up to it, and load another file), is a directory or is not a regular file
    (a FIFO would block the reader). A missing file is left to the loader to report."""
    error = _core.MeshError if error is None else error
    if not isinstance(path, (str, bytes, PathLike)):
        raise error(f"{what} must be a path (str or os.PathLike), got {type(path).__name__}")
    text = os.fsdecode(os.fspath(path))
    if "\x00" in text:
        raise error(f"{what} {text!r}: the path contains a NUL byte")
    try:
        text.encode("utf-8")
    except UnicodeEncodeError:
        raise error(
            f"{what} {text!r}: the path is not valid UTF-8, which the loaders need; rename it"
        ) from None
    try:
        st = os.stat(text)
    except OSError:
        return text
    if stat.S_ISDIR(st.st_mode):
        raise error(f'{what} "{text}" is a directory, not a file')
    if not stat.S_ISREG(st.st_mode):
        kind = next((k for test, k in _NOT_REGULAR if test(st.st_mode)), "not a regular file")
        raise error(f'{what} "{text}" is {kind}, not a regular file')
    return text


def load_mesh(path: str | PathLike, unit: float = 1.0) -> _core.TriangleMesh:
    """Load STL/OBJ/PLY/DAE/OFF/GLB (assimp) as a :class:`TriangleMesh` in m.

    ``unit`` multiplies the file's coordinates (0.001 for a file in mm). The result has
    ``vertices`` (V, 3) float64 m and ``faces`` (F, 3) int64, and ``to_trimesh(mesh)``
    converts it. Raises :class:`dualasm.MeshError` on a missing or unreadable file, no
    triangles or non-finite vertices; warns with :class:`MeshWarning` on degenerate
    triangles and open meshes. A directory, a FIFO or device, or a path with a NUL byte
    is a :class:`dualasm.MeshError` too.
    """
    mesh = _core.load_mesh(check_file_path(path, "mesh file"), float(unit))
    warn_if_unclean(mesh, f'mesh file "{path}"')
    return mesh


def as_mesh(mesh: MeshLike, unit: float = 1.0, what: str = "mesh") -> _core.TriangleMesh:
    """A :class:`TriangleMesh` from a TriangleMesh, a trimesh-like object (``.vertices``,
    ``.faces``), a ``(vertices (V, 3), faces (F, 3))`` pair or a file path; vertices are
    multiplied by ``unit``. Warns (:class:`MeshWarning`) on degenerate or open meshes."""
    if isinstance(mesh, (str, PathLike)):
        out = _core.load_mesh(check_file_path(mesh, f"{what} file"), float(unit))
        warn_if_unclean(out, f'{what} (file "{mesh}")', stacklevel=4)
        return out
    unit = float(unit)
    if not (np.isfinite(unit) and unit > 0):
        raise _core.InputError(f"{what}: unit must be a positive finite scale, got {unit}")
    if isinstance(mesh, _core.TriangleMesh):
        if unit == 1.0:
            out = mesh
        else:
            out = _core.TriangleMesh(mesh.vertices * unit, mesh.faces)
    elif hasattr(mesh, "vertices") and hasattr(mesh, "faces"):
        out = _core.TriangleMesh(np.asarray(mesh.vertices, dtype=float) * unit, mesh.faces)
    elif isinstance(mesh, (tuple, list)) and len(mesh) == 2:
        vertices = np.asarray(mesh[0], dtype=float)
        out = _core.TriangleMesh(vertices * unit, np.asarray(mesh[1]))
    else:
        raise _core.MeshError(
            f"{what}: expected a TriangleMesh, a trimesh.Trimesh, (vertices, faces) or a path, "
            f"got {type(mesh).__name__}"
        )
    warn_if_unclean(out, what, stacklevel=4)
    return out


def to_trimesh(mesh: _core.TriangleMesh):
    """The mesh as a ``trimesh.Trimesh`` (no processing: vertices and faces kept as they are)."""
    import trimesh

    return trimesh.Trimesh(mesh.vertices, mesh.faces, process=False)
