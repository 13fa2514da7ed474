"""Contacts on sharp convex edges and vertices: the grasp planner's third contact source.

A face contact holds when the closing line lies in the face normal's friction cone. At a
sharp convex edge the surface has no single normal: its normal cone spans the arc between
its two faces' normals, and a pad pressing on the edge transmits any force in that cone
widened by the friction cone. So a contact on an edge is accepted when the closing
direction lies within ``atan(friction)`` of that arc (:func:`arc_angle`); on a convex
vertex, within ``atan(friction)`` of the cone spanned by its faces' normals (the closing
line is their area-weighted mean: inside that cone by construction). A cone
(the solid) has none of the face pairs a parallel jaw needs at mu 0.5 -- its side leans
26.54 deg off the closing line, the friction cone is 26.57 deg -- but a 2F-85 pinches it
across its base rim (both contacts on the rim edge, the closing line horizontal, well
inside the rim's normal cone), from the rim to the opposite side, and apex to base.

Where face contacts exist they are the better grasp (a pad on a face, not a line or a
point), so this source only samples edges whose two faces and vertices whose faces all lie
on facets the face sources left without a contact (the planner's call): a box or a
bundled CAD part whose faces are pinched gets no edge grasps; a cone's rim and apex do.

Contacts, in the part frame (m):

1. *edge-face*: points on the edges every ``PRE_THIN * spacing``, each with ``LINES``
   closing lines on the edge's normal arc, where the line enters the solid (both face
   normals at least ``ENTER`` (cosine) with it); the ray's first exit is the other contact,
   kept when its face normal is in the friction cone and it keeps ``edge_margin`` off
   sharp edges, as for the surface source;
2. *edge-edge*: two edge points within the jaw's range whose chord lies within the
   widened normal cone of both edges, and within half the friction cone of one of them
   (the margin the surface source keeps on its sampled side), and runs inside the part
   from end to end (a ray from one end leaves it at the other): the rim of a cone pinched
   across;
3. *vertex-face*: from a convex vertex whose normals spread wider than the sharp-edge
   angle, along the mean of its normals (inside its cone), to the ray's exit as above.
"""

from __future__ import annotations

import numpy as np

from .antipodal import PRE_THIN, TILT, cone_cos, first_exit
from .facets import segment_distance, thin_points

#: Closing lines per edge point, spread over the edge's normal arc.
LINES = 3

#: A closing line enters the solid at an edge contact when both faces' normals make at
#: least this cosine with it (about 1 deg): the ray from the contact runs inside the part.
ENTER = 0.0175

#: At most this many edge points and vertices (drawn with the planner's generator): the
#: source stays cheap on a rough mesh with many sharp edges.
MAX_POINTS = 2000
MAX_VERTICES = 256

#: Edge-face closing lines cast (a seeded draw of them when there are more):
#: ``max(MIN_LINES, LINE_RAYS // faces)``; rays x triangles bound the source's cost.
LINE_RAYS = 250_000
MIN_LINES = 150

#: Edge-edge chords checked with a ray (a seeded draw of them when there are more):
#: ``max(MIN_PAIRS, PAIR_RAYS // faces)``.
PAIR_RAYS = 250_000
MIN_PAIRS = 100


def arc_angle(y: np.ndarray, n1: np.ndarray, n2: np.ndarray) -> np.ndarray:
    """Angle (M,) rad from unit vectors ``y`` (M, 3) to the shorter great-circle arc from
    ``n1`` to ``n2`` (M, 3, unit): an edge's normal cone."""
    k = np.cross(n1, n2)
    kn = np.linalg.norm(k, axis=1)
    end = np.minimum(_angle(y, n1), _angle(y, n2))
    ok = kn > 1e-12
    k = np.where(ok[:, None], k / np.where(ok, kn, 1.0)[:, None], 0.0)
    yk = np.einsum("ij,ij->i", y, k)
    yp = y - yk[:, None] * k
    inside = (
        ok
        & (np.einsum("ij,ij->i", np.cross(n1, yp), k) >= 0)
        & (np.einsum("ij,ij->i", np.cross(yp, n2), k) >= 0)
        & (np.einsum("ij,ij->i", yp, n1 + n2) > 0)
    )
    mid = np.arctan2(np.abs(yk), np.linalg.norm(yp, axis=1))
    return np.where(inside, np.minimum(mid, end), end)


def _angle(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.arccos(np.clip(np.einsum("ij,ij->i", a, b), -1.0, 1.0))


def convex_sharp_edges(mesh, sharp_cos: float, uncovered_face: np.ndarray) -> dict:
    """The convex edges of ``mesh`` whose faces' normals differ by more than
    ``acos(sharp_cos)`` and whose two faces are both ``uncovered_face`` (F,) bool: ``a``,
    ``b`` (E, 3) the end points, ``n1``, ``n2`` (E, 3) the faces' normals, ``f1`` (E,)."""
    adj = np.asarray(mesh.face_adjacency, dtype=np.int64).reshape(-1, 2)
    if len(adj) == 0:
        z = np.zeros((0, 3))
        return {"a": z, "b": z, "n1": z, "n2": z, "f1": np.zeros(0, np.int64)}
    angles = np.asarray(mesh.face_adjacency_angles, dtype=np.float64)
    convex = np.asarray(mesh.face_adjacency_convex, dtype=bool)
    sharp = angles > np.arccos(np.clip(sharp_cos, -1.0, 1.0)) + 1e-9
    fn = np.asarray(mesh.face_normals, dtype=np.float64)
    # A knife edge (faces back to back, normals opposite) has no arc between its normals.
    knife = np.einsum("ij,ij->i", fn[adj[:, 0]], fn[adj[:, 1]]) < -1.0 + 1e-9
    keep = sharp & convex & ~knife & uncovered_face[adj[:, 0]] & uncovered_face[adj[:, 1]]
    ev = np.asarray(mesh.face_adjacency_edges, dtype=np.int64)[keep]
    verts = np.asarray(mesh.vertices, dtype=np.float64)
    return {
        "a": verts[ev[:, 0]],
        "b": verts[ev[:, 1]],
        "n1": fn[adj[keep, 0]],
        "n2": fn[adj[keep, 1]],
        "f1": adj[keep, 0],
    }


def edge_points(edges: dict, step: float, rng: np.random.Generator):
    """Points along each edge every ``step`` m (centred on it, at least one), at most
    MAX_POINTS (a seeded draw): ``p`` (M, 3) and the edge index (M,)."""
    length = np.linalg.norm(edges["b"] - edges["a"], axis=1)
    if len(length) == 0:
        return np.zeros((0, 3)), np.zeros(0, np.int64)
    count = np.maximum(1, np.floor(length / max(step, 1e-12)).astype(np.int64))
    idx = np.repeat(np.arange(len(length)), count)
    start = np.concatenate([[0], np.cumsum(count)[:-1]])
    k = np.arange(len(idx)) - np.repeat(start, count)
    t = (k + 0.5) / np.repeat(count, count)
    if len(idx) > MAX_POINTS:
        pick = np.sort(rng.choice(len(idx), size=MAX_POINTS, replace=False))
        idx, t = idx[pick], t[pick]
    a, b = edges["a"][idx], edges["b"][idx]
    return a + t[:, None] * (b - a), idx


def _slerp(n1: np.ndarray, n2: np.ndarray, t: np.ndarray) -> np.ndarray:
    om = _angle(n1, n2)
    so = np.sin(om)
    small = so < 1e-9
    so = np.where(small, 1.0, so)
    w1 = np.where(small, 1 - t, np.sin((1 - t) * om) / so)
    w2 = np.where(small, t, np.sin(t * om) / so)
    out = w1[:, None] * n1 + w2[:, None] * n2
    return out / np.linalg.norm(out, axis=1, keepdims=True)


def convex_vertices(mesh, sharp_cos: float, uncovered_face: np.ndarray):
    """Convex vertices whose faces are all ``uncovered_face`` and whose face normals spread
    wider than ``acos(sharp_cos)``: vertex indices (W,), their mean normal directions
    (W, 3) and a list of their faces' normals ((k, 3) each)."""
    verts = np.asarray(mesh.vertices, dtype=np.float64)
    fn = np.asarray(mesh.face_normals, dtype=np.float64)
    area = np.asarray(mesh.area_faces, dtype=np.float64)
    vf = np.asarray(mesh.vertex_faces, dtype=np.int64)  # (V, k) padded with -1
    out_v, out_y, out_n = [], [], []
    if vf.size == 0:
        return np.zeros(0, np.int64), np.zeros((0, 3)), []
    cos_spread = np.clip(sharp_cos, -1.0, 1.0)
    # Necessary for normals spread wider than acos(sharp_cos): one of them is at least half
    # that angle off their mean. Array-wise, so the loop below sees few vertices.
    real = vf >= 0
    fv = np.where(real, vf, 0)
    n_pad = fn[fv] * real[..., None]
    mean = (area[fv][..., None] * n_pad).sum(axis=1)
    mean /= np.maximum(np.linalg.norm(mean, axis=1, keepdims=True), 1e-300)
    dots = np.where(real, np.einsum("vkj,vj->vk", n_pad, mean), 1.0)
    all_free = np.where(real, uncovered_face[fv], True).all(axis=1)
    cand = all_free & (real.sum(axis=1) >= 3) & (dots.min(axis=1) < np.sqrt((1 + cos_spread) / 2))
    nbrs = mesh.vertex_neighbors if cand.any() else None
    for v in np.flatnonzero(cand):
        f = vf[v][vf[v] >= 0]
        if len(f) < 3 or not uncovered_face[f].all():
            continue
        n = fn[f]
        if (n @ n.T).min() > cos_spread:
            continue  # a smooth vertex: face contacts cover it
        w = verts[np.asarray(nbrs[v], dtype=np.int64)] - verts[v]
        scale = float(np.abs(w).max()) or 1.0
        if (w @ n.T).max() > 1e-9 * scale:
            continue  # a neighbour in front of a face plane: not convex
        y = (area[f, None] * n).sum(axis=0)
        if np.linalg.norm(y) < 1e-12:
            continue
        out_v.append(v)
        out_y.append(y / np.linalg.norm(y))
        out_n.append(n)
    if not out_v:
        return np.zeros(0, np.int64), np.zeros((0, 3)), []
    return np.asarray(out_v, np.int64), np.asarray(out_y), out_n


def edge_contacts(
    mesh,
    uncovered_face: np.ndarray,
    rng: np.random.Generator,
    *,
    friction: float,
    spacing: float,
    sharp_cos: float,
    edge_margin: float,
    edges_to_avoid: np.ndarray,
    min_width: float,
    max_width: float,
    stats: dict,
    interior: np.ndarray | None = None,
) -> dict:
    """Edge and vertex contact pairs (see the module doc) on the convex sharp edges and
    vertices of ``mesh`` whose faces are all ``uncovered_face`` (F,) bool.

    Returns the contact dict of :func:`dualasm.grasps.antipodal.antipodal_contacts` (``p``
    the edge / vertex contact, the +y finger; ``q`` the other; ``n_p`` / ``n_q`` the
    normals the contacts press along: the face normal at a face, the direction of the
    widened normal cone closest to the closing line at an edge or vertex). ``edges_to_avoid``
    (S, 2, 3): the sharp edges a face contact keeps ``edge_margin`` from. ``stats`` gets
    ``edge_points``, ``edge_lines``, ``edge_face_pairs``, ``edge_edge_pairs``,
    ``vertex_face_pairs``.
    """
    fn = np.asarray(mesh.face_normals, dtype=np.float64)
    free = np.asarray(uncovered_face, dtype=bool).copy()
    if interior is not None:
        free &= ~np.asarray(interior, dtype=bool)
    half = np.arctan(friction)
    cc = cone_cos(friction)
    parts = []
    if not free.any():  # the face sources reached every facet
        for k_ in ("edge_points", "edge_lines", "edge_face_pairs", "edge_edge_pairs"):
            stats[k_] = 0
        stats["vertex_face_pairs"] = stats["edge_contacts"] = 0
        return _no_contacts()

    e = convex_sharp_edges(mesh, sharp_cos, free)
    pts, ei = edge_points(e, PRE_THIN * spacing, rng)
    stats["edge_points"] = len(pts)
    if len(pts):
        # Edge-face: closing lines on the arc, entering the solid, cast to their exit.
        L = LINES
        n1, n2 = np.repeat(e["n1"][ei], L, axis=0), np.repeat(e["n2"][ei], L, axis=0)
        k = np.tile(np.arange(L), len(pts))
        y = _slerp(n1, n2, (k + rng.random(len(k))) / L)
        p = np.repeat(pts, L, axis=0)
        f_p = np.repeat(e["f1"][ei], L)
        enter = (np.einsum("ij,ij->i", y, n1) >= ENTER) & (np.einsum("ij,ij->i", y, n2) >= ENTER)
        p, y, f_p = p[enter], y[enter], f_p[enter]
        cap = max(MIN_LINES, LINE_RAYS // max(len(fn), 1))
        if len(p) > cap:
            pick = np.sort(rng.choice(len(p), size=cap, replace=False))
            p, y, f_p = p[pick], y[pick], f_p[pick]
        stats["edge_lines"] = len(p)
        fq, t = first_exit(mesh, p, -y, skip=interior)
        ok = fq >= 0
        ok[ok] &= np.einsum("ij,ij->i", fn[fq[ok]], y[ok]) <= -cc
        ok &= (t >= min_width) & (t <= max_width)
        p, y, f_p, fq, t = p[ok], y[ok], f_p[ok], fq[ok], t[ok]
        q = p - t[:, None] * y
        if len(edges_to_avoid) and len(q):
            off = segment_distance(q, edges_to_avoid, edge_margin) >= edge_margin
            p, y, f_p, fq, t, q = p[off], y[off], f_p[off], fq[off], t[off], q[off]
        stats["edge_face_pairs"] = len(p)
        parts.append((p, q, y, t, y, fn[fq], f_p, fq))

        # Edge-edge: chords within the jaw's range inside both widened cones.
        from scipy.spatial import cKDTree

        # On points thinned to half the spacing: the planner merges contact pairs closer
        # than that anyway, and the pairs grow with the square of the points.
        sub = thin_points(pts, spacing / 2)
        pairs = cKDTree(pts[sub]).query_pairs(max_width, output_type="ndarray").reshape(-1, 2)
        i, j = sub[pairs[:, 0]], sub[pairs[:, 1]]
        d = pts[i] - pts[j]
        w = np.linalg.norm(d, axis=1)
        keep = w >= max(min_width, 1e-9)
        i, j, d, w = i[keep], j[keep], d[keep], w[keep]
        y = d / w[:, None]
        # The chord runs into the solid at both ends (within 1e-9: a rim pinched across
        # its base runs along the base face); the cheap test first.
        keep = np.ones(len(i), dtype=bool)
        for s_, idx in ((1.0, i), (-1.0, j)):
            for nk in ("n1", "n2"):
                keep &= s_ * np.einsum("ij,ij->i", y, e[nk][ei[idx]]) >= -1e-9
        i, j, y, w = i[keep], j[keep], y[keep], w[keep]
        a_i = arc_angle(y, e["n1"][ei[i]], e["n2"][ei[i]])
        a_j = arc_angle(-y, e["n1"][ei[j]], e["n2"][ei[j]])
        # As for surface pairs: one end keeps half the friction cone as margin.
        keep = (np.maximum(a_i, a_j) <= half) & (np.minimum(a_i, a_j) <= TILT * half)
        i, j, y, w = i[keep], j[keep], y[keep], w[keep]
        cap = max(MIN_PAIRS, PAIR_RAYS // max(len(fn), 1))
        if len(i) > cap:
            pick = np.sort(rng.choice(len(i), size=cap, replace=False))
            i, j, y, w = i[pick], j[pick], y[pick], w[pick]
        # The chord runs inside the part all the way: the ray from one end leaves the solid
        # at the other end, not before (stud to stud of a brick, across a mug's opening).
        f_x, t_x = first_exit(mesh, pts[i], -y, skip=interior)
        through = (f_x < 0) | (t_x >= w - 1e-6 * max(float(w.max(initial=0.0)), 1e-3))
        i, j, y, w = i[through], j[through], y[through], w[through]
        stats["edge_edge_pairs"] = len(i)
        n_i = _closest_on_arc(y, e["n1"][ei[i]], e["n2"][ei[i]])
        n_j = _closest_on_arc(-y, e["n1"][ei[j]], e["n2"][ei[j]])
        parts.append((pts[i], pts[j], y, w, n_i, n_j, e["f1"][ei[i]], e["f1"][ei[j]]))
    else:
        for k_ in ("edge_lines", "edge_face_pairs", "edge_edge_pairs"):
            stats[k_] = 0

    # Vertex-face: along the vertex's mean normal to the exit.
    vi, vy, vn = convex_vertices(mesh, sharp_cos, free)
    if len(vi) > MAX_VERTICES:
        pick = np.sort(rng.choice(len(vi), size=MAX_VERTICES, replace=False))
        vi, vy, vn = vi[pick], vy[pick], [vn[k_] for k_ in pick]
    stats["vertex_face_pairs"] = 0
    if len(vi):
        verts = np.asarray(mesh.vertices, dtype=np.float64)
        inside = np.array([(n @ y).min() >= ENTER for n, y in zip(vn, vy)])
        vi, vy = vi[inside], vy[inside]
        p = verts[vi]
        fq, t = first_exit(mesh, p, -vy, skip=interior)
        ok = fq >= 0
        ok[ok] &= np.einsum("ij,ij->i", fn[fq[ok]], vy[ok]) <= -cc
        ok &= (t >= min_width) & (t <= max_width)
        p, y, fq, t, vi = p[ok], vy[ok], fq[ok], t[ok], vi[ok]
        q = p - t[:, None] * y
        if len(edges_to_avoid) and len(q):
            off = segment_distance(q, edges_to_avoid, edge_margin) >= edge_margin
            p, y, fq, t, q, vi = p[off], y[off], fq[off], t[off], q[off], vi[off]
        stats["vertex_face_pairs"] = len(p)
        f_p = np.array([mesh.vertex_faces[v][0] for v in vi], dtype=np.int64)
        parts.append((p, q, y, t, y, fn[fq], f_p, fq))

    if not parts:
        stats["edge_contacts"] = 0
        return _no_contacts()
    out = {k: np.concatenate([np.asarray(pt[n]) for pt in parts]) for n, k in enumerate(KEYS)}
    out["face_p"] = out["face_p"].astype(np.int64)
    out["face_q"] = out["face_q"].astype(np.int64)
    stats["edge_contacts"] = len(out["p"])
    return out


KEYS = ("p", "q", "y", "width", "n_p", "n_q", "face_p", "face_q")


def _no_contacts() -> dict:
    z = np.zeros((0, 3))
    i0 = np.zeros(0, np.int64)
    return dict(zip(KEYS, (z, z, z, np.zeros(0), z, z, i0, i0)))


def _closest_on_arc(y: np.ndarray, n1: np.ndarray, n2: np.ndarray) -> np.ndarray:
    """The direction (M, 3) of the arc ``n1`` .. ``n2`` closest to ``y``: ``y`` projected
    on the arc's plane when that lands on the arc, else the nearer end."""
    k = np.cross(n1, n2)
    kn = np.linalg.norm(k, axis=1, keepdims=True)
    k = np.where(kn > 1e-12, k / np.maximum(kn, 1e-300), 0.0)
    yp = y - np.einsum("ij,ij->i", y, k)[:, None] * k
    norm = np.linalg.norm(yp, axis=1, keepdims=True)
    yp = np.where(norm > 1e-12, yp / np.maximum(norm, 1e-300), n1)
    on = (np.einsum("ij,ij->i", np.cross(n1, yp), k) >= 0) & (
        np.einsum("ij,ij->i", np.cross(yp, n2), k) >= 0
    )
    near1 = np.einsum("ij,ij->i", y, n1) >= np.einsum("ij,ij->i", y, n2)
    end = np.where(near1[:, None], n1, n2)
    return np.where(on[:, None], yp, end)
