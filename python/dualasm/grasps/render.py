"""A PNG of a part with its best grasps drawn as hand outlines (matplotlib Agg, headless)."""

from __future__ import annotations

import textwrap
from os import PathLike
from pathlib import Path

import numpy as np

from ..hand import Hand
from .part import Part
from .planner import GraspSet


def render_grasps(
    part: Part,
    grasps: GraspSet,
    path: str | PathLike,
    *,
    hand: Hand | None = None,
    n: int = 6,
    dpi: int = 110,
) -> Path:
    """Write a PNG (one panel per grasp, the ``n`` best) of ``part`` with the hand drawn as
    the outline (sharp edges) of its pieces at the grasp width, in the part frame.

    All panels share one isometric view of the part frame (axes drawn at its origin: x
    red, y green, z blue, 10 mm); the part is translucent so fingers behind it show.
    Contact points are red dots, the approach (z) axis an orange line ending at the TCP.
    Returns the path written.
    """
    path = Path(path)
    fig = grasp_figure(part, grasps, hand=hand, n=n)
    import matplotlib.pyplot as plt  # after grasp_figure chose the Agg backend

    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return path


def grasp_figure(part: Part, grasps: GraspSet, *, hand: Hand | None = None, n: int = 6):
    """The matplotlib figure :func:`render_grasps` saves (the caller closes it)."""
    try:
        import matplotlib
    except ImportError:
        raise ImportError(
            "drawing grasps needs matplotlib (a dualasm dependency): pip install matplotlib"
        ) from None

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt
    from mpl_toolkits.mplot3d.art3d import Line3DCollection, Poly3DCollection

    hand = Hand.robotiq_2f85() if hand is None else hand
    best = grasps.best(n)
    k = max(len(best), 1)
    cols = min(k, 3)
    rows = (k + cols - 1) // cols
    fig = plt.figure(figsize=(4.2 * cols, 4.2 * rows + 0.5))
    tris = np.asarray(part.mesh.triangles)
    fn = np.asarray(part.mesh.face_normals)
    light = np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8])
    shade = 0.75 + 0.25 * np.clip(fn @ light, -1, 1)[:, None]
    face_rgb = np.clip(shade * np.array([0.78, 0.82, 0.9]), 0, 1)
    edges = [_sharp_edges(p.vertices, p.faces) for p in hand.pieces]
    colors = plt.get_cmap("tab10")(np.arange(len(hand.pieces)) % 10)

    for i in range(k):
        ax = fig.add_subplot(rows, cols, i + 1, projection="3d")
        ax.add_collection3d(
            Poly3DCollection(
                tris,
                facecolors=face_rgb,
                edgecolors=(0.3, 0.3, 0.35, 0.3),
                linewidths=0.3,
                alpha=0.55,
            )
        )
        for axis, col in zip(np.eye(3), ("red", "green", "blue")):
            ax.plot(*np.stack([np.zeros(3), 0.01 * axis]).T, color=col, lw=1.5)
        pts = [tris.reshape(-1, 3)]
        if len(best):
            T, w = best.poses[i], float(best.widths[i])
            for (piece, seg), col in zip(zip(hand.pieces, edges), colors):
                Tp = T @ piece.transform(w)
                s = seg @ Tp[:3, :3].T + Tp[:3, 3]
                ax.add_collection3d(Line3DCollection(s, colors=[col], linewidths=1.2))
                pts.append(s.reshape(-1, 3))
            c = best.contacts[i]
            ax.scatter(c[:, 0], c[:, 1], c[:, 2], color="red", s=18, depthshade=False)
            o, z = T[:3, 3], T[:3, 2]
            ax.plot(*np.stack([o - 0.06 * z, o]).T, color="orange", lw=1.5)  # approach
            ax.set_title(
                f"#{i + 1}  width {w * 1000:.1f} mm  score {best.scores[i]:.2f}\n"
                f"area {best.score_terms[i, 0]:.2f}  com {best.score_terms[i, 1]:.2f}  "
                f"margin {best.score_terms[i, 2]:.2f}",
                fontsize=8,
            )
        else:
            ax.set_title("no grasps", fontsize=9)
        ax.view_init(elev=28, azim=-58)
        allp = np.concatenate(pts)
        lo, hi = allp.min(axis=0), allp.max(axis=0)
        mid, half = (lo + hi) / 2, (hi - lo).max() / 2
        for setter, m in zip((ax.set_xlim, ax.set_ylim, ax.set_zlim), mid):
            setter(m - half, m + half)
        ax.set_box_aspect((1, 1, 1))
        ax.set_axis_off()
    title = (
        f"{grasps.part_name}: {len(grasps)} grasps ({grasps.status.value}), hand "
        f"{grasps.hand_name}; best {len(best)} shown in the part frame"
    )
    # Wrapped to the figure's width: a one-panel figure (no grasps) is narrower than the title.
    chars_per_line = int(fig.get_figwidth() * 11)
    fig.suptitle(textwrap.fill(title, chars_per_line), fontsize=10)
    fig.tight_layout()
    return fig


def _sharp_edges(vertices: np.ndarray, faces: np.ndarray, angle_deg: float = 20.0) -> np.ndarray:
    """Segments (S, 2, 3) of the edges where the faces meet at more than ``angle_deg``."""
    import trimesh

    m = trimesh.Trimesh(vertices, faces, process=True)
    sharp = m.face_adjacency_angles > np.radians(angle_deg)
    e = m.face_adjacency_edges[sharp]
    return np.asarray(m.vertices)[e]
