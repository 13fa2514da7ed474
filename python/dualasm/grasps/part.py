"""A part to grasp: its mesh in metres, checked, hashed and with its mass properties."""

from __future__ import annotations

import hashlib
import math
from dataclasses import dataclass
from functools import cached_property
from os import PathLike
from pathlib import Path

import numpy as np

from .. import _core
from .._core import MeshError

#: A part whose bounding box is longer than this (m) is taken as a unit mistake.
MAX_PART_EXTENT = 2.0
#: A part whose bounding box is shorter than this (m) is taken as a unit mistake.
MIN_PART_EXTENT = 1e-3


@dataclass(frozen=True, eq=False)
class Part:
    """A checked triangle mesh in the part frame, in metres.

    ``vertices`` (V, 3) float64 m and ``faces`` (F, 3) int64 as given (before welding);
    a file is read by the core's assimp loader, which only merges bit-identical corners.
    ``mesh_sha256`` hashes the vertices (m, float64 little-endian) and faces (int64), so
    the same geometry has the same hash whatever file it came from. Computed on first use
    (a grasp-DB lookup needs none of them): ``mesh``, a welded :class:`trimesh.Trimesh` of
    the same surface used for planning; ``center_mass`` (3,) m, that of a uniform solid
    when the mesh is a closed volume, else the area-weighted surface centroid
    (``center_mass_source`` says which); ``volume`` m^3 (0 for an open mesh).
    """

    name: str
    vertices: np.ndarray
    faces: np.ndarray
    unit: float
    mesh_sha256: str
    source_path: str

    @property
    def bounds(self) -> np.ndarray:
        """Axis-aligned bounding box (2, 3) m in the part frame: [min, max]."""
        used = self.vertices[self.faces.ravel()]
        return np.array([used.min(axis=0), used.max(axis=0)])

    @cached_property
    def mesh(self):
        """The welded :class:`trimesh.Trimesh` (duplicate vertices merged, degenerate
        triangles dropped). Raises :class:`dualasm.MeshError` if no triangle is left."""
        import trimesh

        welded = trimesh.Trimesh(self.vertices, self.faces, process=True, validate=False)
        keep = welded.nondegenerate_faces()
        if not keep.all():
            welded.update_faces(keep)
            welded.remove_unreferenced_vertices()
        if len(welded.faces) == 0:
            raise MeshError(f"{self.source_path or self.name}: every triangle is degenerate")
        return welded

    @cached_property
    def _mass(self) -> tuple[np.ndarray, str, float]:
        from ..mesh_cache import cached

        found = cached("part-mass", (self.vertices, self.faces), {}, self._compute_mass)
        return np.asarray(found["center_mass"], float), found["source"], float(found["volume"])

    def _compute_mass(self) -> dict:
        """The mass properties from the welded mesh (trimesh), JSON-able for the cache."""
        m = self.mesh
        volume = float(m.volume) if m.is_watertight else 0.0
        if volume > 0:
            com, source = np.asarray(m.center_mass, dtype=float), "solid"
        else:
            com, source = np.asarray(m.triangles_center.T @ m.area_faces) / m.area, "surface"
        return {"center_mass": [float(c) for c in com], "source": source, "volume": volume}

    @property
    def center_mass(self) -> np.ndarray:
        """Centre of mass (3,) m in the part frame (see the class doc)."""
        return self._mass[0]

    @property
    def center_mass_source(self) -> str:
        """``"solid"`` (uniform density, closed mesh) or ``"surface"`` (area centroid)."""
        return self._mass[1]

    @property
    def volume(self) -> float:
        """Enclosed volume, m^3 (0 for an open mesh)."""
        return self._mass[2]


def load_part(mesh, *, unit: float = 1.0, name: str | None = None) -> Part:
    """A :class:`Part` from a mesh file path, a :class:`trimesh.Trimesh` or ``(V, F)``.

    ``unit`` is metres per mesh unit (0.001 for a mesh in millimetres). Raises
    :class:`dualasm.MeshError` for a missing or unreadable file, no triangles, non-finite
    vertices, face indices out of range, or a size that suggests a wrong ``unit``.
    """
    if not (isinstance(unit, (int, float)) and math.isfinite(unit) and unit > 0):
        raise MeshError(f"unit must be a positive number of metres per mesh unit, got {unit!r}")
    unit = float(unit)
    source = ""
    if isinstance(mesh, Part):
        return mesh
    if isinstance(mesh, (str, PathLike)):
        from ..mesh import check_file_path

        path = Path(check_file_path(mesh, "mesh file"))
        source = str(path.resolve())
        label, default_name = str(path), path.stem
        if not path.is_file():
            raise MeshError(f"mesh file not found: {path}")
        # assimp in the core: no trimesh/scipy import on a grasp-DB hit.
        loaded = _core.load_mesh(str(path), 1.0)
        V, F = np.asarray(loaded.vertices), np.asarray(loaded.faces)
    elif hasattr(mesh, "vertices") and hasattr(mesh, "faces"):  # trimesh.Trimesh and alike
        V, F = np.asarray(mesh.vertices), np.asarray(mesh.faces)
        label, default_name = "mesh", "part"
    else:
        try:
            V, F = mesh
        except (TypeError, ValueError):
            raise MeshError(
                "mesh must be a file path, a trimesh.Trimesh, a Part or a (vertices, faces) "
                f"pair, got {type(mesh).__name__}"
            ) from None
        V, F = np.asarray(V), np.asarray(F)
        label, default_name = "mesh", "part"
    V, F = _check_arrays(V, F, label)
    V = np.ascontiguousarray(V * unit, dtype=np.float64)
    F = np.ascontiguousarray(F, dtype=np.int64)
    _check_scale(V, F, unit, label)

    h = hashlib.sha256()
    h.update(V.astype("<f8").tobytes())
    h.update(F.astype("<i8").tobytes())

    return Part(
        name=name or default_name,
        vertices=V,
        faces=F,
        unit=unit,
        mesh_sha256=h.hexdigest(),
        source_path=source,
    )


def _check_arrays(V: np.ndarray, F: np.ndarray, label: str) -> tuple[np.ndarray, np.ndarray]:
    if V.ndim != 2 or V.shape[1] != 3:
        raise MeshError(f"{label}: vertices must have shape (V, 3), got {V.shape}")
    if F.size == 0:
        raise MeshError(f"{label}: the mesh has no triangles (0 faces, {len(V)} vertices)")
    if F.ndim != 2 or F.shape[1] != 3:
        raise MeshError(f"{label}: faces must have shape (F, 3) (triangles), got {F.shape}")
    if not np.issubdtype(F.dtype, np.integer):
        raise MeshError(f"{label}: faces must be integer vertex indices, got {F.dtype}")
    V = V.astype(np.float64, copy=False)
    bad = ~np.isfinite(V).all(axis=1)
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise MeshError(
            f"{label}: {int(bad.sum())} of {len(V)} vertices are not finite (NaN or inf), "
            f"e.g. vertex {i} = {V[i].tolist()}"
        )
    if F.min() < 0 or F.max() >= len(V):
        raise MeshError(
            f"{label}: face indices must be in [0, {len(V) - 1}], got [{F.min()}, {F.max()}]"
        )
    return V, F


def _check_scale(V: np.ndarray, F: np.ndarray, unit: float, label: str) -> None:
    used = V[np.unique(F)]
    extent = used.max(axis=0) - used.min(axis=0)
    size = " x ".join(f"{e:.4g}" for e in extent)
    longest = float(extent.max())
    if longest > MAX_PART_EXTENT:
        guess = unit * (0.001 if longest * 0.001 >= 0.005 else 0.01)
        raise MeshError(
            f"{label}: the part is {size} m at unit={unit:g} (metres per mesh unit), longer "
            f"than {MAX_PART_EXTENT:g} m and far too big for the hand; if the mesh is in "
            f"{_UNIT_NAMES.get(round(guess, 12), f'units of {guess:g} m')}, "
            f"did you mean unit={guess:g}?"
        )
    if longest < MIN_PART_EXTENT:
        guess = unit * 1000
        raise MeshError(
            f"{label}: the part is {size} m at unit={unit:g} (metres per mesh unit), shorter "
            f"than {MIN_PART_EXTENT * 1000:g} mm; if the mesh is in "
            f"{_UNIT_NAMES.get(round(guess, 12), f'units of {guess:g} m')}, "
            f"did you mean unit={guess:g}?"
        )


_UNIT_NAMES = {1.0: "metres", 0.01: "centimetres", 0.001: "millimetres", 0.0254: "inches"}
