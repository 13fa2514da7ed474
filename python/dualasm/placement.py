"""Stable placements: the poses in which a part comes to rest on the table, most probable
first (``[parts.X] placement = "auto"`` in a task file).

A placement is computed by trimesh (:func:`trimesh.poses.compute_stable_poses`: the faces of
the part's convex hull it can rest on, each with the probability that a part dropped in a
random orientation ends up on it; the hull needs scipy), once per mesh: the result is kept
in the mesh-facts cache (:mod:`dualasm.mesh_cache`). ``T_table_part`` puts the part's
lowest point at z = 0 and its centre of mass above the origin; :meth:`Placement.at` moves
it to a point of the table top. Frames: world = robot base (WAIST, z up); metres.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ._core import InputError

#: Placements tried per part, most probable first.
MAX_PLACEMENTS = 4


@dataclass(frozen=True)
class Placement:
    """One stable resting pose: ``index`` (0 = most probable), ``probability`` (0..1) and
    ``T_table_part`` (4, 4): the part on a plane z = 0, its centre of mass above the
    origin."""

    index: int
    probability: float
    T_table_part: np.ndarray

    def at(self, x: float, y: float, z: float) -> np.ndarray:
        """T_world_part (4, 4) with the centre of mass above (x, y) of a table top at z (m)."""
        T = np.array(self.T_table_part, dtype=float)
        T[:3, 3] += (x, y, z)
        return T


def stable_placements(mesh, *, center_mass=None, limit: int = MAX_PLACEMENTS) -> list[Placement]:
    """The ``limit`` most probable stable placements of ``mesh`` (anything with
    ``vertices`` (V, 3) and ``faces`` (F, 3) in metres, e.g. a :class:`dualasm.TriangleMesh`,
    or such a pair), most probable first; ``center_mass`` (3,) m defaults to the mesh's (a
    closed mesh's volume centroid, else its hull's). Raises :class:`dualasm.InputError` when
    the mesh has no volume to rest on."""
    from .mesh_cache import cached

    if limit < 1:
        raise InputError(f"limit must be >= 1 placements, got {limit}")
    vertices, faces = mesh if isinstance(mesh, tuple) else (mesh.vertices, mesh.faces)
    vertices, faces = np.asarray(vertices, float), np.asarray(faces)
    com = None if center_mass is None else [float(c) for c in np.asarray(center_mass, float)]
    found = cached(
        "stable-placements",
        (vertices, faces),
        {"center_mass": com, "limit": int(limit)},
        lambda: _compute(vertices, faces, com, limit),
    )
    return [
        Placement(k, float(p), np.asarray(T, float))
        for k, (p, T) in enumerate(zip(found["probabilities"], found["transforms"]))
    ]


def _compute(vertices: np.ndarray, faces: np.ndarray, center_mass, limit: int) -> dict:
    """trimesh's most probable ``limit`` stable poses, JSON-able (see the module doc)."""
    import trimesh

    tm = trimesh.Trimesh(vertices, faces, process=True)
    try:
        if center_mass is None:
            center_mass = tm.center_mass if tm.is_volume else tm.convex_hull.center_mass
        transforms, probabilities = trimesh.poses.compute_stable_poses(
            tm, center_mass=np.asarray(center_mass, float)
        )
    except Exception as e:  # a flat or degenerate hull: Qhull's own errors
        raise InputError(f"no stable placement: the mesh has no volume to rest on ({e})") from None
    order = np.lexsort((np.arange(len(probabilities)), -np.asarray(probabilities)))[:limit]
    return {
        "probabilities": [float(probabilities[i]) for i in order],
        "transforms": [np.asarray(transforms[i], float).tolist() for i in order],
    }
