"""Near-planar facets of a triangle mesh and the geometric queries the grasp planner needs.

All arrays are in the part frame, in metres. Nothing here loops over triangles in Python:
facet growing walks the face adjacency graph one breadth-first level at a time with array
operations, and ray casts against a facet are vectorised (with a uniform 2-D grid when the
facet has many triangles).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True, eq=False)
class Facets:
    """A partition of a mesh's faces into near-planar facets.

    ``labels`` (F,) facet index of each face; per facet k (K facets): ``normals`` (K, 3) the
    area-weighted mean outward normal (unit), ``areas`` (K,) m^2, ``centroids`` (K, 3) m,
    ``seed_faces`` (K,) the face each facet grew from. ``face_ptr`` (K+1,) / ``face_idx``
    (F,) list the faces of facet k as ``face_idx[face_ptr[k]:face_ptr[k+1]]``;
    ``border_ptr`` (K+1,) / ``border`` (B, 2, 3) m its border edges (edges used by one face
    of the facet) likewise.
    """

    labels: np.ndarray
    normals: np.ndarray
    areas: np.ndarray
    centroids: np.ndarray
    seed_faces: np.ndarray
    face_ptr: np.ndarray
    face_idx: np.ndarray
    border_ptr: np.ndarray
    border: np.ndarray

    def __len__(self) -> int:
        return len(self.areas)

    def faces_of(self, k: int) -> np.ndarray:
        """Face indices (n,) of facet ``k``."""
        return self.face_idx[self.face_ptr[k] : self.face_ptr[k + 1]]

    def border_of(self, k: int) -> np.ndarray:
        """Border segments (b, 2, 3) m of facet ``k``."""
        return self.border[self.border_ptr[k] : self.border_ptr[k + 1]]


def segment_facets(mesh, cos_threshold: float, rng: np.random.Generator) -> Facets:
    """Group the faces of ``mesh`` (a welded :class:`trimesh.Trimesh`) into facets.

    Seeds are drawn in the order of ``rng.permutation(F)`` skipping assigned faces; each
    facet grows breadth-first over edge-adjacent faces whose normal n satisfies
    ``n . n_seed >= cos_threshold``. Deterministic for a given generator state.
    """
    normals = np.asarray(mesh.face_normals, dtype=np.float64)
    n_faces = len(normals)
    nbr = _neighbour_table(np.asarray(mesh.face_adjacency, dtype=np.int64), n_faces)
    labels = np.full(n_faces, -1, dtype=np.int64)
    seeds = []
    k = 0
    for seed in rng.permutation(n_faces):
        if labels[seed] >= 0:
            continue
        n0 = normals[seed]
        labels[seed] = k
        frontier = np.array([seed])
        while frontier.size:
            cand = nbr[frontier].ravel()
            cand = cand[cand >= 0]
            cand = cand[labels[cand] < 0]
            if cand.size == 0:
                break
            cand = np.unique(cand[normals[cand] @ n0 >= cos_threshold])
            labels[cand] = k
            frontier = cand
        seeds.append(seed)
        k += 1
    return _facet_data(mesh, labels, np.asarray(seeds, dtype=np.int64))


def _neighbour_table(adjacency: np.ndarray, n_faces: int) -> np.ndarray:
    """(F, D) edge-neighbours of each face, padded with -1 (D = the largest degree)."""
    if adjacency.size == 0:
        return np.full((n_faces, 1), -1, dtype=np.int64)
    a = np.concatenate([adjacency, adjacency[:, ::-1]])
    a = a[np.lexsort((a[:, 1], a[:, 0]))]
    deg = np.bincount(a[:, 0], minlength=n_faces)
    start = np.concatenate([[0], np.cumsum(deg)[:-1]])
    col = np.arange(len(a)) - start[a[:, 0]]
    table = np.full((n_faces, max(int(deg.max()), 1)), -1, dtype=np.int64)
    table[a[:, 0], col] = a[:, 1]
    return table


def _facet_data(mesh, labels: np.ndarray, seeds: np.ndarray) -> Facets:
    n_facets = len(seeds)
    area = np.asarray(mesh.area_faces, dtype=np.float64)
    fn = np.asarray(mesh.face_normals, dtype=np.float64)
    centers = np.asarray(mesh.triangles_center, dtype=np.float64)
    areas = np.bincount(labels, weights=area, minlength=n_facets)
    nsum = np.stack(
        [np.bincount(labels, weights=area * fn[:, i], minlength=n_facets) for i in range(3)], 1
    )
    normals = nsum / np.maximum(np.linalg.norm(nsum, axis=1, keepdims=True), 1e-300)
    csum = np.stack(
        [np.bincount(labels, weights=area * centers[:, i], minlength=n_facets) for i in range(3)],
        1,
    )
    centroids = csum / np.maximum(areas, 1e-300)[:, None]
    face_idx = np.argsort(labels, kind="stable")
    face_ptr = np.concatenate([[0], np.cumsum(np.bincount(labels, minlength=n_facets))])

    # Border edges: an edge (sorted vertex pair) used by exactly one face of its facet.
    faces = np.asarray(mesh.faces, dtype=np.int64)
    e = np.sort(faces[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2), axis=1)
    lab = np.repeat(labels, 3)
    key = np.column_stack([lab, e])
    uniq, inv, cnt = np.unique(key, axis=0, return_inverse=True, return_counts=True)
    single = cnt[inv.ravel()] == 1
    b_lab, b_e = lab[single], e[single]
    order = np.argsort(b_lab, kind="stable")
    b_lab, b_e = b_lab[order], b_e[order]
    verts = np.asarray(mesh.vertices, dtype=np.float64)
    border = verts[b_e]
    border_ptr = np.concatenate([[0], np.cumsum(np.bincount(b_lab, minlength=n_facets))])
    return Facets(
        labels=labels,
        normals=normals,
        areas=areas,
        centroids=centroids,
        seed_faces=seeds,
        face_ptr=face_ptr,
        face_idx=face_idx,
        border_ptr=border_ptr,
        border=border,
    )


def segment_distance(
    points: np.ndarray, segments: np.ndarray, within: float | None = None
) -> np.ndarray:
    """Distance (M,) m from each point (M, 3) to the nearest of the segments (S, 2, 3).

    ``within`` (m): only distances below it are needed; a point farther than ``within``
    from every segment gets inf (so ``segment_distance(p, s, r) >= r`` is
    ``segment_distance(p, s) >= r``). Only the (point, segment) pairs a k-d tree finds
    within ``within`` plus the half-length of the segment of their midpoints are computed."""
    out = np.full(len(points), np.inf)
    if len(segments) == 0 or len(points) == 0:
        return out
    if within is None or len(points) * len(segments) <= 20_000:
        return _segment_distance_all(points, segments)
    from scipy.spatial import cKDTree

    mid = segments.mean(axis=1)
    half = np.linalg.norm(segments[:, 1] - segments[:, 0], axis=1) / 2
    # |p - seg| >= |p - mid| - half: pairs beyond within + half cannot be nearer than within.
    r = within + half + 1e-9 * (1.0 + float(np.abs(segments).max()))
    near = cKDTree(points).query_ball_point(mid, r, return_sorted=False)
    cnt = np.fromiter((len(n) for n in near), dtype=np.int64, count=len(near))
    if cnt.sum() == 0:
        return out
    si = np.repeat(np.arange(len(segments)), cnt)
    pi = np.fromiter((i for n in near for i in n), dtype=np.int64, count=int(cnt.sum()))
    a = segments[si, 0]
    ab = segments[si, 1] - a
    ab2 = np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-300)
    ap = points[pi] - a
    t = np.clip(np.einsum("ij,ij->i", ap, ab) / ab2, 0.0, 1.0)
    d = ap - t[:, None] * ab
    np.minimum.at(out, pi, np.sqrt(np.einsum("ij,ij->i", d, d)))
    out[out >= within] = np.inf
    return out


def _segment_distance_all(points: np.ndarray, segments: np.ndarray) -> np.ndarray:
    out = np.full(len(points), np.inf)
    a = segments[:, 0]
    ab = segments[:, 1] - a
    ab2 = np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-300)
    chunk = max(1, 2_000_000 // len(segments))
    for s in range(0, len(points), chunk):
        p = points[s : s + chunk, None, :]  # (m, 1, 3)
        ap = p - a[None]
        t = np.clip(np.einsum("mij,ij->mi", ap, ab) / ab2, 0.0, 1.0)
        d = ap - t[..., None] * ab[None]
        out[s : s + chunk] = np.sqrt(np.einsum("mij,mij->mi", d, d).min(axis=1))
    return out


def thin_points(points: np.ndarray, spacing: float) -> np.ndarray:
    """Indices (n,) of a subset of ``points`` (M, 3) in which no two are closer than
    ``spacing`` m: greedy in the given order (so a random input order gives a random
    thinning)."""
    m = len(points)
    if m == 0 or spacing <= 0:
        return np.arange(m)
    # A point is kept when no point kept before it lies closer than ``spacing``; the kept
    # points are bucketed in cubes of side ``spacing``, so only 27 buckets are looked at.
    pts = np.asarray(points, dtype=np.float64)
    cells = np.floor((pts - pts.min(axis=0)) / spacing).astype(np.int64).tolist()
    xyz = pts.tolist()
    s2 = spacing * spacing
    buckets: dict[tuple[int, int, int], list[int]] = {}
    keep = []
    near = [(a, b, c) for a in (-1, 0, 1) for b in (-1, 0, 1) for c in (-1, 0, 1)]
    for j in range(m):
        cx, cy, cz = cells[j]
        px, py, pz = xyz[j]
        free = True
        for a, b, c in near:
            for i in buckets.get((cx + a, cy + b, cz + c), ()):
                qx, qy, qz = xyz[i]
                if (px - qx) ** 2 + (py - qy) ** 2 + (pz - qz) ** 2 < s2:
                    free = False
                    break
            if not free:
                break
        if free:
            keep.append(j)
            buckets.setdefault((cx, cy, cz), []).append(j)
    return np.asarray(keep, dtype=np.int64)


def plane_basis(direction: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two unit vectors (3,), (3,) completing the unit ``direction`` to a right-handed
    frame ``(u, v, direction)``. ``u`` lies along the coordinate axis least aligned with
    ``direction`` (projected), so axis-aligned inputs give axis-aligned bases."""
    d = direction / np.linalg.norm(direction)
    e = np.zeros(3)
    e[int(np.argmin(np.abs(d)))] = 1.0
    u = e - (e @ d) * d
    u /= np.linalg.norm(u)
    return u, np.cross(d, u)


def _projected(origins: np.ndarray, direction: np.ndarray, triangles: np.ndarray):
    """The lines and triangles projected on the plane across ``direction``: (unit d,
    triangles (K, 3, 2), origins (M, 2), the edges e1, e2 (K, 2) from the first corner, each
    triangle's extent (K,), whether it is seen face-on (K,), and 1 / det of its edges (0 for a
    triangle seen edge-on))."""
    d = direction / np.linalg.norm(direction)
    u, v = plane_basis(d)
    B = np.stack([u, v], axis=1)  # (3, 2)
    T2 = triangles @ B  # (K, 3, 2)
    P2 = origins @ B  # (M, 2)
    e1 = T2[:, 1] - T2[:, 0]
    e2 = T2[:, 2] - T2[:, 0]
    det = e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]
    scale = np.maximum(np.abs(e1).max(axis=1), np.abs(e2).max(axis=1))
    ok_tri = np.abs(det) > 1e-12 * np.maximum(scale * scale, 1e-300)
    inv_det = np.where(ok_tri, 1.0 / np.where(ok_tri, det, 1.0), 0.0)
    return d, T2, P2, e1, e2, scale, ok_tri, inv_det


def cast_along(
    origins: np.ndarray, direction: np.ndarray, triangles: np.ndarray, *, forward: bool = True
) -> tuple[np.ndarray, np.ndarray]:
    """Cast the lines ``origins + t * direction`` against ``triangles``.

    ``origins`` (M, 3) m, ``direction`` (3,) unit, ``triangles`` (K, 3, 3) m. Returns
    ``(tri, t)``: tri (M,) the index of the triangle hit (-1 for none) and t (M,) m the
    signed distance to it. With ``forward`` only hits with t >= -1e-9 count and the nearest
    one is returned; otherwise any hit counts and the one with the smallest |t| is returned.
    Triangles seen edge-on from ``direction`` never count.
    """
    m = len(origins)
    tri_out = np.full(m, -1, dtype=np.int64)
    t_out = np.full(m, np.nan)
    if m == 0 or len(triangles) == 0:
        return tri_out, t_out
    d, T2, P2, e1, e2, scale, ok_tri, inv_det = _projected(origins, direction, triangles)
    H = triangles @ d  # (K, 3)
    h0 = origins @ d  # (M,)

    def test(pi: np.ndarray, ti: np.ndarray) -> None:
        r = P2[pi] - T2[ti, 0]
        b1 = (r[:, 0] * e2[ti, 1] - r[:, 1] * e2[ti, 0]) * inv_det[ti]
        b2 = (e1[ti, 0] * r[:, 1] - e1[ti, 1] * r[:, 0]) * inv_det[ti]
        b0 = 1.0 - b1 - b2
        eps = -1e-9
        inside = ok_tri[ti] & (b0 >= eps) & (b1 >= eps) & (b2 >= eps)
        hd = b0 * H[ti, 0] + b1 * H[ti, 1] + b2 * H[ti, 2]
        t = hd - h0[pi]
        if forward:
            inside &= t >= -1e-9
            key = t
        else:
            key = np.abs(t)
        pi, ti, t, key = pi[inside], ti[inside], t[inside], key[inside]
        if pi.size == 0:
            return
        order = np.lexsort((ti, key, pi))
        pi, ti, t, key = pi[order], ti[order], t[order], key[order]
        first = np.concatenate([[True], pi[1:] != pi[:-1]])
        pi, ti, t, key = pi[first], ti[first], t[first], key[first]
        cur = t_out[pi]
        better = np.isnan(cur) | (key < (cur if forward else np.abs(cur)))
        tri_out[pi[better]] = ti[better]
        t_out[pi[better]] = t[better]

    k = len(triangles)
    if m * k <= 50_000 or k <= 16:
        chunk = max(1, 1_000_000 // k)
        for s in range(0, m, chunk):
            pi = np.repeat(np.arange(s, min(m, s + chunk)), k)
            ti = np.tile(np.arange(k), min(m, s + chunk) - s)
            test(pi, ti)
        return tri_out, t_out

    # A uniform grid over the projected triangles: candidates are the triangles whose 2-D
    # bounding box covers the point's cell.
    lo2 = T2.min(axis=1)
    hi2 = T2.max(axis=1)
    glo = lo2.min(axis=0)
    ghi = hi2.max(axis=0)
    n = int(np.clip(np.ceil(np.sqrt(k)), 1, 512))
    cell = np.maximum((ghi - glo) / n, 1e-12)
    i0 = np.clip(((lo2 - glo) / cell).astype(np.int64), 0, n - 1)
    i1 = np.clip(((hi2 - glo) / cell).astype(np.int64), 0, n - 1)
    w = i1 - i0 + 1
    cnt = w[:, 0] * w[:, 1]
    rep = np.repeat(np.arange(k), cnt)
    local = np.arange(len(rep)) - np.repeat(np.cumsum(cnt) - cnt, cnt)
    cx = i0[rep, 0] + local % w[rep, 0]
    cy = i0[rep, 1] + local // w[rep, 0]
    cid = cy * n + cx
    order = np.argsort(cid, kind="stable")
    sorted_tri = rep[order]
    starts = np.searchsorted(cid[order], np.arange(n * n + 1))
    tol = 1e-9 * max(float(np.abs(T2).max()), 1e-300)
    inside_grid = ((P2 >= glo - tol) & (P2 <= ghi + tol)).all(axis=1)
    pc = np.clip(np.floor((P2 - glo) / cell).astype(np.int64), 0, n - 1)
    pts = np.flatnonzero(inside_grid)
    pcid = pc[pts, 1] * n + pc[pts, 0]
    ncand = starts[pcid + 1] - starts[pcid]
    budget = 2_000_000
    s = 0
    csum = np.cumsum(ncand)
    while s < len(pts):
        base = csum[s - 1] if s > 0 else 0
        e = int(np.searchsorted(csum, base + budget, side="right"))
        e = max(e, s + 1)
        p_sel, c_sel = pts[s:e], ncand[s:e]
        pi = np.repeat(p_sel, c_sel)
        off = np.arange(len(pi)) - np.repeat(np.cumsum(c_sel) - c_sel, c_sel)
        ti = sorted_tri[np.repeat(starts[pcid[s:e]], c_sel) + off]
        test(pi, ti)
        s = e
    return tri_out, t_out


def lines_hit(origins: np.ndarray, direction: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    """Mask (M,): the lines ``origins`` (M, 3) m ``+ t direction`` (3,) that cross one of
    ``triangles`` (K, 3, 3) m, in either direction: ``cast_along(..., forward=False)[0] >=
    0`` with the same inside test (barycentric, 1e-9 tolerance) on the (line, triangle)
    pairs whose projected 2-D bounding boxes meet, no nearest hit sorted out."""
    m = len(origins)
    out = np.zeros(m, dtype=bool)
    if m == 0 or len(triangles) == 0:
        return out
    _, T2, P2, e1, e2, scale, ok_tri, inv_det = _projected(origins, direction, triangles)
    # A point inside a triangle (to 1e-9 in barycentric terms) lies in its bounding box
    # grown by 1e-9 of twice its edge extent: only those pairs are tested.
    grow = 4e-9 * np.maximum(scale, 1e-300)[:, None] + 1e-15
    lo, hi = T2.min(axis=1) - grow, T2.max(axis=1) + grow
    chunk = max(1, 2_000_000 // len(T2))
    for s in range(0, m, chunk):
        p = P2[s : s + chunk]
        near = (
            ok_tri[None]
            & (p[:, None, 0] >= lo[None, :, 0]) & (p[:, None, 0] <= hi[None, :, 0])
            & (p[:, None, 1] >= lo[None, :, 1]) & (p[:, None, 1] <= hi[None, :, 1])
        )  # fmt: skip
        pi, ti = np.nonzero(near)
        if pi.size == 0:
            continue
        r = p[pi] - T2[ti, 0]
        b1 = (r[:, 0] * e2[ti, 1] - r[:, 1] * e2[ti, 0]) * inv_det[ti]
        b2 = (e1[ti, 0] * r[:, 1] - e1[ti, 1] * r[:, 0]) * inv_det[ti]
        b0 = 1.0 - b1 - b2
        eps = -1e-9
        inside = (b0 >= eps) & (b1 >= eps) & (b2 >= eps)
        out[s + pi[inside]] = True
    return out


def small_convex_hull(points: np.ndarray, tol: float = 1e-9) -> tuple[np.ndarray, np.ndarray]:
    """The convex hull of a few points (P, 3) (brute force over all point triples, for P up
    to a few dozen): ``(vertices (V, 3), faces (F, 3))``, outward-wound, each planar hull
    face fanned once (no overlapping triangles). ``tol`` (relative to the points' extent)
    decides coplanarity."""
    pts = np.unique(np.asarray(points, dtype=np.float64), axis=0)
    n = len(pts)
    if n < 4:
        raise ValueError("a convex hull needs at least 4 points")
    eps = tol * max(float(np.ptp(pts, axis=0).max()), 1e-300)
    i, j, k = (a.ravel() for a in np.meshgrid(*(np.arange(n),) * 3, indexing="ij"))
    t = (i < j) & (j < k)
    i, j, k = i[t], j[t], k[t]
    nrm = np.cross(pts[j] - pts[i], pts[k] - pts[i])
    length = np.linalg.norm(nrm, axis=1)
    ok = length > eps * eps
    i, nrm, length = i[ok], nrm[ok] / length[ok, None], length[ok]
    dist = pts @ nrm.T - np.einsum("ij,ij->i", pts[i], nrm)[None]  # (n, T)
    above, below = (dist > eps).any(axis=0), (dist < -eps).any(axis=0)
    face = above ^ below
    nrm = np.where(above[:, None], -nrm, nrm)[face]  # outward: every point below the plane
    # One plane per group of (nearly) equal normals; each is fanned over its points.
    _, first = np.unique(np.round(nrm, 6), axis=0, return_index=True)
    faces = []
    for nv in nrm[np.sort(first)]:
        h = pts @ nv
        on = np.flatnonzero(h >= h.max() - 2 * eps)
        if len(on) < 3:
            continue
        u, v = plane_basis(nv)
        ring = on[_hull_2d(np.column_stack([pts[on] @ u, pts[on] @ v]), eps * eps)]
        faces += [(ring[0], ring[m], ring[m + 1]) for m in range(1, len(ring) - 1)]
    faces = np.unique(np.asarray(faces, dtype=np.int64), axis=0)
    used, faces = np.unique(faces, return_inverse=True)
    return pts[used], faces.reshape(-1, 3)


def _hull_2d(xy: np.ndarray, eps: float = 0.0) -> np.ndarray:
    """Indices of the 2-D convex hull of ``xy`` (n, 2), counter-clockwise (monotone chain);
    points within a turn of ``eps`` (a cross product, m^2) of collinear are dropped."""
    order = np.lexsort((xy[:, 1], xy[:, 0]))

    def half(seq):
        out: list[int] = []
        for p in seq:
            while len(out) >= 2:
                a, b = xy[out[-2]], xy[out[-1]]
                c = xy[p]
                if (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]) > eps:
                    break
                out.pop()
            out.append(int(p))
        return out

    lower, upper = half(order), half(order[::-1])
    return np.asarray(lower[:-1] + upper[:-1], dtype=np.int64)
