"""Antipodal contact pairs sampled on the surface: the grasp planner's second contact source.

The facet method (:mod:`.facets`, the paper's) needs two near-planar facets wide enough to
keep a contact ``border_margin`` inside each. Curved and finely tessellated surfaces (a pin
of 96 sides, a capsule, an organic mesh) have no such facets, so contacts there come from
here, the classic antipodal sampler:

1. points ``p`` sampled on the given faces, area-weighted, in the order of a seeded
   generator (:data:`DENSITY` per ``(spacing / 2)^2`` of their area, at most ``n_samples``);
   points within ``edge_margin`` of a sharp edge (dihedral angle beyond the facet
   threshold) or of an open border are dropped, the rest thinned to ``PRE_THIN * spacing``;
2. a closing line ``y``: the outward face normal ``n_p`` tilted by up to ``TILT`` of the
   friction cone's half-angle in a random direction; a ray from ``p`` into the part along
   ``-y``: its first exit ``q`` is the other contact;
3. the pair is kept when ``q``'s normal lies in the friction cone of the closing line
   (``n_q . y <= -1 / sqrt(1 + friction^2)``), the distance fits the jaw and ``q`` keeps off
   sharp edges too. There is no thinning here: the planner thins the grasps of both
   contact sources in pose space (:func:`dualasm.grasps.planner.thin_poses`).

No BVH is needed: rays are tested against all exit-facing triangles in array blocks,
pruned by each triangle's bounding sphere before the exact (Moller-Trumbore) test.
"""

from __future__ import annotations

import numpy as np

from .facets import segment_distance, thin_points

#: Points sampled per ``(spacing / 2)^2`` of the sampled faces' area (before thinning).
DENSITY = 4.0

#: The closing line of a sampled point is its normal tilted by up to this fraction of the
#: friction cone's half-angle, in a random direction: every pinch direction a surface
#: allows is sampled, whatever its tessellation (a 16-sided pin's faces give closing lines
#: at every azimuth, like a round pin's), and the sampled side keeps half the cone as margin.
TILT = 0.5

#: Sampled points are thinned to this fraction of ``spacing`` before their rays are cast:
#: dense enough that the planner's pose-space thinning (at ``spacing``), not the sampling,
#: sets how many grasps a surface gets.
PRE_THIN = 0.25

#: Closing lines per sampled point (stratified over the tilt disc, see :func:`tilted`).
LINES = 3

#: Keys of the contact dict (see :func:`antipodal_contacts`); vectors are (C, 3).
KEYS = ("p", "q", "y", "width", "n_p", "n_q", "face_p", "face_q")


def cone_cos(friction: float) -> float:
    """The cosine of the friction cone's half-angle ``atan(friction)``."""
    return 1.0 / float(np.sqrt(1.0 + friction * friction))


def sharp_edges(mesh, cos_threshold: float) -> np.ndarray:
    """Segments (S, 2, 3) m: the edges whose two faces' normals differ by more than
    ``acos(cos_threshold)`` (convex or concave), and the open-border edges of ``mesh``."""
    verts = np.asarray(mesh.vertices, dtype=np.float64)
    angles = np.asarray(mesh.face_adjacency_angles, dtype=np.float64)
    sharp = np.asarray(mesh.face_adjacency_edges, dtype=np.int64)[
        angles > np.arccos(np.clip(cos_threshold, -1.0, 1.0)) + 1e-9
    ]
    e = np.sort(np.asarray(mesh.edges, dtype=np.int64), axis=1)
    uniq, cnt = np.unique(e, axis=0, return_counts=True)
    border = uniq[cnt == 1]
    segs = np.concatenate([sharp, border]) if len(border) else sharp
    return verts[segs].reshape(-1, 2, 3)


def tilted(n: np.ndarray, max_angle: float, rng: np.random.Generator, lines: int = 1):
    """Unit vectors (M, 3): each of ``n`` (M, 3, unit; M a multiple of ``lines``, each
    normal repeated ``lines`` times in a row) turned by up to ``max_angle`` rad towards a
    perpendicular direction, stratified per group of ``lines``: the k-th of a group by an
    angle in the k-th of ``lines`` equal slices of the disc's area, towards azimuth
    ``phase + 2 pi k / lines`` (a random phase per group, jittered within its slice)."""
    m = len(n)
    if m == 0 or max_angle <= 0:
        return np.array(n, dtype=np.float64)
    if m % lines:
        raise ValueError(f"tilted: {m} normals are not groups of lines = {lines}")
    e = np.zeros((m, 3))
    e[np.arange(m), np.argmin(np.abs(n), axis=1)] = 1.0
    u = np.cross(n, e)
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    v = np.cross(n, u)
    k = np.tile(np.arange(lines), m // lines)
    phase = np.repeat(rng.uniform(0.0, 2 * np.pi, m // lines), lines)
    phi = phase + 2 * np.pi * (k + rng.uniform(-0.25, 0.25, m)) / lines
    th = max_angle * (k + rng.random(m)) / lines
    side = np.cos(phi)[:, None] * u + np.sin(phi)[:, None] * v
    out = np.cos(th)[:, None] * n + np.sin(th)[:, None] * side
    return out / np.linalg.norm(out, axis=1, keepdims=True)


def sample_surface(mesh, faces: np.ndarray, n: int, rng: np.random.Generator):
    """``n`` points (n, 3) area-weighted on ``faces`` (k,) of ``mesh``, and their faces (n,)."""
    tris = np.asarray(mesh.triangles, dtype=np.float64)
    area = np.asarray(mesh.area_faces, dtype=np.float64)[faces]
    if n <= 0 or len(faces) == 0 or area.sum() <= 0:
        return np.zeros((0, 3)), np.zeros(0, dtype=np.int64)
    pick = faces[rng.choice(len(faces), size=n, p=area / area.sum())]
    r1, r2 = rng.random((2, n))
    sq = np.sqrt(r1)
    bary = np.column_stack([1 - sq, sq * (1 - r2), sq * r2])
    return np.einsum("ni,nij->nj", bary, tris[pick]), pick


#: m: a surface point is on the part's outside when the point this far out along its normal
#: lies in no other shell of the mesh (see :func:`interior_faces`).
OUTSIDE_PROBE = 1e-4


def shells(mesh) -> list[np.ndarray]:
    """The face indices of each connected shell of ``mesh`` (one array for a single body)."""
    import trimesh

    n = len(mesh.faces)
    if n == 0:
        return []
    parts = trimesh.graph.connected_components(mesh.face_adjacency, nodes=np.arange(n))
    return [np.sort(np.asarray(p, dtype=np.int64)) for p in parts]


def inside_other_shell(mesh, points: np.ndarray, faces: np.ndarray, normals: np.ndarray):
    """Mask (M,): points (M, 3) on ``faces`` (M,) of ``mesh`` whose probe, OUTSIDE_PROBE out
    along ``normals`` (M, 3), lies inside a closed shell other than their own: a point on a
    face inside the solid, where shells overlap (convex decompositions such as pybullet's
    VHACD meshes, parts exported as touching bodies). All False for a single shell."""
    groups = shells(mesh)
    out = np.zeros(len(points), dtype=bool)
    if len(groups) < 2 or len(points) == 0:
        return out
    owner = np.empty(len(mesh.faces), dtype=np.int64)
    for k, g in enumerate(groups):
        owner[g] = k
    probe = points + OUTSIDE_PROBE * normals
    verts = np.asarray(mesh.vertices, dtype=np.float64)
    tri = np.asarray(mesh.faces, dtype=np.int64)
    for k, g in enumerate(groups):
        box = verts[tri[g].ravel()]
        lo, hi = box.min(axis=0), box.max(axis=0)
        # Only probes of other shells within this shell's bounding box can be inside it.
        near = np.flatnonzero(
            (owner[faces] != k) & (probe >= lo).all(axis=1) & (probe <= hi).all(axis=1)
        )
        if near.size == 0:
            continue
        body = mesh.submesh([g], append=True)
        if body.is_watertight:
            out[near] |= np.asarray(body.contains(probe[near]), dtype=bool)
    return out


def interior_faces(mesh) -> np.ndarray:
    """Mask (F,): the faces of ``mesh`` whose centre lies inside another shell (see
    :func:`inside_other_shell`): contacts there would sit inside the part."""
    fn = np.asarray(mesh.face_normals, dtype=np.float64)
    centres = np.asarray(mesh.triangles_center, dtype=np.float64)
    return inside_other_shell(mesh, centres, np.arange(len(mesh.faces)), fn)


def first_exit(mesh, origins: np.ndarray, directions: np.ndarray, skip=None):
    """For rays ``origins`` (M, 3) + t ``directions`` (M, 3, unit) starting on the surface
    of ``mesh``: the nearest triangle (M,) (-1 for none) with t > 0 whose normal faces along
    the ray (where the ray leaves the solid), and that t (M,) m (NaN for none). ``skip``
    (F,) bool: faces never taken (those inside the solid, :func:`interior_faces`)."""
    tris = np.asarray(mesh.triangles, dtype=np.float64)
    fn = np.asarray(mesh.face_normals, dtype=np.float64)
    if skip is not None and np.any(skip):
        fn = fn.copy()
        fn[np.asarray(skip, dtype=bool)] = 0.0  # no face "faces along the ray"
    m = len(origins)
    out_f = np.full(m, -1, dtype=np.int64)
    out_t = np.full(m, np.nan)
    if m == 0 or len(tris) == 0:
        return out_f, out_t
    cen = tris.mean(axis=1)
    rad = np.sqrt(((tris - cen[:, None]) ** 2).sum(-1).max(axis=1)) * (1 + 1e-9) + 1e-12
    rad2 = rad * rad
    c2 = np.einsum("ij,ij->i", cen, cen)
    scale = float(np.abs(tris).max()) or 1.0
    t_min = 1e-9 * scale
    chunk = max(1, 1_000_000 // len(tris))
    for s in range(0, m, chunk):
        p, d = origins[s : s + chunk], directions[s : s + chunk]
        facing = d @ fn.T > 1e-9
        tc = d @ cen.T - np.einsum("ij,ij->i", d, p)[:, None]
        dist2 = c2[None] - 2.0 * (p @ cen.T) + np.einsum("ij,ij->i", p, p)[:, None]
        cand = facing & (dist2 - tc * tc <= rad2[None]) & (tc >= -rad[None])
        ri, fi = np.nonzero(cand)
        if ri.size == 0:
            continue
        hit, t = _ray_triangle(p[ri], d[ri], tris[fi])
        ok = hit & (t > t_min)
        ri, fi, t = ri[ok], fi[ok], t[ok]
        if ri.size == 0:
            continue
        order = np.lexsort((fi, t, ri))
        ri, fi, t = ri[order], fi[order], t[order]
        first = np.concatenate([[True], ri[1:] != ri[:-1]])
        out_f[s + ri[first]] = fi[first]
        out_t[s + ri[first]] = t[first]
    return out_f, out_t


def _ray_triangle(o: np.ndarray, d: np.ndarray, tri: np.ndarray):
    """Moller-Trumbore for K (ray, triangle) pairs: hit (K,) bool and t (K,)."""
    e1 = tri[:, 1] - tri[:, 0]
    e2 = tri[:, 2] - tri[:, 0]
    h = np.cross(d, e2)
    a = np.einsum("ij,ij->i", e1, h)
    ok = np.abs(a) > 1e-300
    f = np.where(ok, 1.0 / np.where(ok, a, 1.0), 0.0)
    sv = o - tri[:, 0]
    u = f * np.einsum("ij,ij->i", sv, h)
    qv = np.cross(sv, e1)
    v = f * np.einsum("ij,ij->i", d, qv)
    t = f * np.einsum("ij,ij->i", e2, qv)
    eps = -1e-9
    hit = ok & (u >= eps) & (v >= eps) & (u + v <= 1 - eps)
    return hit, t


def antipodal_contacts(
    mesh,
    faces: np.ndarray,
    n_samples: int,
    rng: np.random.Generator,
    *,
    friction: float,
    spacing: float,
    edge_margin: float,
    edges: np.ndarray,
    min_width: float,
    max_width: float,
    stats: dict,
    interior: np.ndarray | None = None,
) -> dict:
    """Antipodal contact pairs with ``p`` sampled on ``faces`` (see the module doc): at
    most ``n_samples`` points, :data:`DENSITY` per ``(spacing / 2)^2`` of their area.

    ``edges`` (S, 2, 3): the segments (:func:`sharp_edges`) both contacts keep
    ``edge_margin`` m from. ``interior`` (F,) bool (:func:`interior_faces`): faces inside
    the solid, where no contact is sampled and no ray exits. Returns a dict of arrays
    (C, ...): ``p`` on the sampled side (the +y finger), ``q`` the ray's exit, ``y`` =
    ``n_p`` the closing line (from q to p),
    ``width`` = |p - q|, ``n_p`` / ``n_q`` the outward face normals, ``face_p`` / ``face_q``
    the faces. ``stats`` gets the counts ``antipodal_samples``, ``antipodal_near_edge``,
    ``antipodal_thinned``, ``antipodal_no_exit``, ``antipodal_friction`` (exit normal
    outside the friction cone), ``antipodal_too_wide`` / ``antipodal_too_narrow`` (outside
    [min_width, max_width]) and ``antipodal_contacts``; ``antipodal_narrowest`` (m) is the
    smallest width of a pair in the friction cone (inf for none).
    """
    fn = np.asarray(mesh.face_normals, dtype=np.float64)
    faces = np.asarray(faces, dtype=np.int64)
    if interior is not None:
        faces = faces[~np.asarray(interior, dtype=bool)[faces]]
    area = float(np.asarray(mesh.area_faces, dtype=np.float64)[faces].sum())
    if spacing > 0:
        n_samples = min(n_samples, int(np.ceil(DENSITY * area / (PRE_THIN * spacing) ** 2)))
    pts, fp = sample_surface(mesh, faces, n_samples, rng)
    stats["antipodal_samples"] = len(pts)
    far = (
        segment_distance(pts, edges, edge_margin) >= edge_margin
        if len(edges)
        else np.ones(len(pts), bool)
    )
    stats["antipodal_near_edge"] = int((~far).sum())
    pts, fp = pts[far], fp[far]
    keep = thin_points(pts, spacing * PRE_THIN)
    pts, fp = pts[keep], fp[keep]
    stats["antipodal_thinned"] = len(pts)

    pts, fp = np.repeat(pts, LINES, axis=0), np.repeat(fp, LINES)
    stats["antipodal_lines"] = len(pts)
    n_p = fn[fp]
    y = tilted(n_p, TILT * np.arctan(friction), rng, LINES)
    fq, t = first_exit(mesh, pts, -y, skip=interior)
    exit_ = fq >= 0
    stats["antipodal_no_exit"] = int((~exit_).sum())
    pts, fp, n_p, fq, t, y = pts[exit_], fp[exit_], n_p[exit_], fq[exit_], t[exit_], y[exit_]
    n_q = fn[fq]
    in_cone = np.einsum("ij,ij->i", n_q, y) <= -cone_cos(friction)
    stats["antipodal_friction"] = int((~in_cone).sum())
    pts, fp, n_p, fq, t, n_q, y = (a[in_cone] for a in (pts, fp, n_p, fq, t, n_q, y))
    stats["antipodal_narrowest"] = float(t.min()) if len(t) else float("inf")
    wide, narrow = t > max_width, t < min_width
    stats["antipodal_too_wide"] = int(wide.sum())
    stats["antipodal_too_narrow"] = int(narrow.sum())
    fit = ~(wide | narrow)
    pts, fp, n_p, fq, t, n_q, y = (a[fit] for a in (pts, fp, n_p, fq, t, n_q, y))
    q = pts - t[:, None] * y
    if len(edges):
        off = segment_distance(q, edges, edge_margin) >= edge_margin
        stats["antipodal_near_edge"] += int((~off).sum())
        pts, fp, n_p, fq, t, n_q, q, y = (a[off] for a in (pts, fp, n_p, fq, t, n_q, q, y))
    keep = np.arange(len(pts))
    out = {
        "p": pts[keep],
        "q": q[keep],
        "y": y[keep],
        "width": t[keep],
        "n_p": n_p[keep],
        "n_q": n_q[keep],
        "face_p": fp[keep],
        "face_q": fq[keep],
    }
    stats["antipodal_contacts"] = len(keep)
    return out
