"""What is drawn: the robot (each link's URDF visual shapes and meshes where it has them, its
collision geometry otherwise), both hands at their jaw widths, the parts and the table, as
:class:`dualasm.TriangleMesh` items with a pose function."""

from __future__ import annotations

import functools
from collections.abc import Mapping
from dataclasses import dataclass
from os import PathLike
from pathlib import Path

import numpy as np

from .. import _core
from .._core import InputError, TriangleMesh
from .._paths import data_dir

ARMS = ("right", "left")
HAND_OPEN = 0.085  # m, 2F-85 stroke

# Colours: RGB floats in 0..1 (pyrender reads integer lists as 0..255).
COLOR_BODY = (0.72, 0.73, 0.76)
COLOR_ARM = (0.86, 0.86, 0.85)
COLOR_JOINT = (0.42, 0.44, 0.48)
COLOR_HEAD = (0.80, 0.82, 0.85)
COLOR_HAND = (0.22, 0.23, 0.25)
COLOR_FINGER = (0.12, 0.12, 0.13)
COLOR_TABLE = (0.76, 0.69, 0.60)
COLOR_FLOOR = (0.86, 0.87, 0.89)
COLOR_BACKGROUND = (0.97, 0.98, 1.0)
PART_COLORS = ((0.95, 0.50, 0.08), (0.12, 0.45, 0.92), (0.20, 0.70, 0.30), (0.80, 0.20, 0.60))


@dataclass
class _Item:
    mesh: TriangleMesh  # in its own frame, m
    color: tuple[float, float, float]


def _convex_mesh(vertices: np.ndarray, faces) -> TriangleMesh:
    """A TriangleMesh of a convex solid around the origin, every face wound outwards (the
    pyrender backend culls back faces and lights by the winding)."""
    f = np.asarray(faces, np.int64)
    a, b, c = (vertices[f[:, k]] for k in range(3))
    inward = np.einsum("ij,ij->i", np.cross(b - a, c - a), a + b + c) < 0
    f[inward] = f[inward][:, ::-1]
    return TriangleMesh(vertices, f)


def box_mesh(extents) -> TriangleMesh:
    """A box of side lengths ``extents`` (3,) m centred at the origin, 12 triangles."""
    half = np.asarray(extents, float) / 2
    corners = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)]) * half
    faces = []
    for axis in range(3):
        b, c = (axis + 1) % 3, (axis + 2) % 3
        for side in (0, 1):  # corner index bit of axis k is 4 >> k
            quad = [
                (side << (2 - axis)) | (u << (2 - b)) | (v << (2 - c))
                for u, v in ((0, 0), (1, 0), (1, 1), (0, 1))
            ]
            faces += [quad[:3], [quad[0], quad[2], quad[3]]]
    return _convex_mesh(corners, faces)


def cylinder_mesh(radius: float, height: float, sections: int = 32) -> TriangleMesh:
    """A cylinder along z centred at the origin (radius, height m), ``sections`` sides."""
    a = 2 * np.pi * np.arange(sections) / sections
    ring = np.column_stack([radius * np.cos(a), radius * np.sin(a)])
    h = height / 2
    v = np.vstack(
        [
            [0, 0, -h],
            [0, 0, h],
            np.c_[ring, -np.full(sections, h)],
            np.c_[ring, np.full(sections, h)],
        ]
    )
    k = np.arange(sections)
    k1 = (k + 1) % sections
    lo, hi = 2 + k, 2 + sections + k
    lo1, hi1 = 2 + k1, 2 + sections + k1
    faces = np.vstack(
        [
            np.c_[np.zeros(sections, int), lo1, lo],
            np.c_[np.ones(sections, int), hi, hi1],
            np.c_[lo, lo1, hi1],
            np.c_[lo, hi1, hi],
        ]
    )
    return _convex_mesh(v, faces)


def sphere_mesh(radius: float, rings: int = 12, segments: int = 24) -> TriangleMesh:
    """A latitude-longitude sphere of ``radius`` m centred at the origin."""
    theta = np.pi * np.arange(1, rings) / rings
    phi = 2 * np.pi * np.arange(segments) / segments
    st, ct = np.sin(theta)[:, None], np.cos(theta)[:, None]
    body = np.stack([st * np.cos(phi), st * np.sin(phi), ct * np.ones_like(phi)], -1)
    v = radius * np.vstack([[0, 0, 1], [0, 0, -1], body.reshape(-1, 3)])
    idx = 2 + np.arange((rings - 1) * segments).reshape(rings - 1, segments)
    nxt = np.roll(idx, -1, axis=1)
    faces = [
        np.c_[np.zeros(segments, int), idx[0], nxt[0]],
        np.c_[np.ones(segments, int), nxt[-1], idx[-1]],
        np.c_[idx[:-1].ravel(), idx[1:].ravel(), nxt[1:].ravel()],
        np.c_[idx[:-1].ravel(), nxt[1:].ravel(), nxt[:-1].ravel()],
    ]
    return _convex_mesh(v, np.vstack(faces))


def hand_model(folder: str | None = None) -> tuple[dict, tuple]:
    """(hand fields the drawing needs: name, min_width, max_width; pieces) of the hand in
    ``folder`` (default the Robotiq 2F-85); see :func:`hand_file_model`."""
    root = Path(folder) if folder else data_dir() / "meshes" / "robotiq_2f85"
    return hand_file_model(str(root / "hand.json"))


@functools.lru_cache(maxsize=4)
def hand_file_model(file: str | None = None) -> tuple[dict, tuple]:
    """(hand fields the drawing needs: name, min_width, max_width; pieces) of the hand.json
    ``file`` (default the Robotiq 2F-85's), read by :class:`dualasm.Hand` so that hand.json
    has one reader; each piece is (name, TriangleMesh in the TCP frame, moves in {-1, 0, +1},
    rotate_z_180)."""
    from ..hand import Hand

    return hand_pieces(Hand.from_json(file) if file else Hand.robotiq_2f85())


def hand_pieces(hand) -> tuple[dict, tuple]:
    """(name, min_width, max_width; pieces) of a :class:`dualasm.Hand` already loaded, in the
    form of :func:`hand_file_model`."""
    spec = {"name": hand.name, "min_width": hand.min_width, "max_width": hand.max_width}
    pieces = tuple(
        (p.name, TriangleMesh(p.vertices, p.faces), p.moves, p.rotate_z_180) for p in hand.pieces
    )
    return spec, pieces


def hand_piece_poses(
    T_world_tcp: np.ndarray, width: float, hand_file: str | PathLike | None = None
) -> list[np.ndarray]:
    """T_world_piece (4, 4) of each piece of the hand in ``hand_file`` (default the bundled
    one) for the jaw ``width`` (m, clipped to the hand's stroke):
    ``T_tcp_piece = Trans(0, moves * w / 2, 0) @ (RotZ(pi) if rotated)``."""
    return _piece_poses(hand_file_model(_str_or_none(hand_file)), T_world_tcp, width)


def _piece_poses(model: tuple[dict, tuple], T_world_tcp: np.ndarray, width: float):
    """T_world_piece of each piece, through :meth:`dualasm.hand.HandPiece.transform`, the one
    place (in Python) the jaw width poses a piece."""
    from ..hand import HandPiece

    spec, pieces = model
    w = float(np.clip(width, spec.get("min_width", 0.0), spec.get("max_width", HAND_OPEN)))
    return [T_world_tcp @ HandPiece.transform_of(moves, rot, w) for _, _, moves, rot in pieces]


def _str_or_none(path) -> str | None:
    """A hand.json path as the (hashable) key of :func:`hand_file_model`'s cache."""
    return None if path is None else str(path)


def _primitive_mesh(geom: dict) -> TriangleMesh:
    """The TriangleMesh (geometry frame, m) of one ``link_collision`` entry."""
    kind = geom["kind"]
    if kind == "box":
        return box_mesh(geom["box_size"])
    if kind == "cylinder":
        return cylinder_mesh(geom["radius"], geom["length"], sections=32)
    if kind == "sphere":
        return sphere_mesh(geom["radius"])
    if kind == "mesh":
        mesh = _core.load_mesh(str(geom["mesh_path"]))
        return TriangleMesh(mesh.vertices * np.asarray(geom["mesh_scale"], float), mesh.faces)
    raise InputError(f"link geometry kind {kind!r} is not box, cylinder, sphere or mesh")


GEOMETRIES = ("visual", "collision")


@dataclass
class LinkShape:
    """One drawn shape of a robot link: ``mesh`` (geometry frame, m) at
    ``T_world_link @ T_link_geom``; ``geom`` is the ``link_visual`` / ``link_collision``
    entry it came from (kind, sizes)."""

    link_index: int
    link: str
    T_link_geom: np.ndarray
    mesh: TriangleMesh
    color: tuple[float, float, float]
    geom: dict


def link_shapes(robot, geometry: str = "visual") -> list[LinkShape]:
    """The robot's drawn shapes, links in :meth:`dualasm.Robot.link_names` order.

    ``geometry="visual"``: a link with URDF ``<visual>`` elements is drawn with them (meshes
    through assimp, boxes / cylinders / spheres tessellated), coloured by their
    ``<material><color rgba>`` (alpha ignored) or, without one, by the link's default colour;
    a link without visuals, or whose visual mesh cannot be read (a
    :class:`dualasm.robot.VisualMeshWarning`), is drawn with its collision geometry.
    ``geometry="collision"``: every link's collision geometry (what the planner checks).
    Shapes from the bundled 2F-85's mesh folder are left out: the hands are drawn from
    hand.json at their jaw widths."""
    if geometry not in GEOMETRIES:
        raise InputError(f"geometry {geometry!r}: expected 'visual' or 'collision'")
    hand_dir = (data_dir() / "meshes" / "robotiq_2f85").resolve()

    def is_hand(geom: dict) -> bool:
        return geom["kind"] == "mesh" and Path(geom["mesh_path"]).resolve().parent == hand_dir

    drawn = {}
    if geometry == "visual":
        for v in robot.visual_geometry():
            drawn.setdefault(v.link, []).append(v)
    out = []
    for li, link in enumerate(robot.link_names()):
        visuals = robot.model.link_visual(link) if link in drawn else []
        if visuals:
            for v, geom in zip(drawn[link], visuals):
                if is_hand(geom):
                    continue
                rgb = _link_color(link, v.kind) if v.rgba is None else tuple(v.rgba[:3])
                out.append(LinkShape(li, link, v.T_link_geom, v.mesh, rgb, geom))
            continue
        for geom in robot.model.link_collision(link):
            if is_hand(geom):
                continue
            T = np.asarray(geom["T_link_geom"], float)
            color = _link_color(link, geom["kind"])
            out.append(LinkShape(li, link, T, _primitive_mesh(geom), color, geom))
    return out


def _link_color(link: str, kind: str) -> tuple[float, float, float]:
    if kind == "cylinder":
        return COLOR_JOINT
    if link.startswith("HEAD"):
        return COLOR_HEAD
    if "ARM" in link:
        return COLOR_ARM
    return COLOR_BODY


class SceneModel:
    """Everything that is drawn, built once: robot links, two hands, parts, table.

    ``geometry``: ``"visual"`` (default) draws each link's URDF visual shapes and meshes
    where it has them, its collision geometry otherwise; ``"collision"`` draws what the
    planner checks (see :func:`link_shapes`).

    ``parts``: name → (mesh in the part frame, m: anything with ``.vertices`` (V, 3) and
    ``.faces`` (F, 3), e.g. a :class:`dualasm.TriangleMesh`; RGB colour) ; ``table``: a
    :class:`dualasm.plan.Table` or None; ``hand_file``: the hand.json drawn on both wrists
    (None: the bundled 2F-85). :meth:`poses` gives every item's T_world_item
    (N, 4, 4) for a state, so a backend can keep its scene and only move nodes.
    """

    def __init__(
        self,
        robot,
        parts: dict | None = None,
        table=None,
        *,
        floor: bool = True,
        hand_file=None,
        hand=None,
        geometry: str = "visual",
    ):
        self.robot = robot
        self.hand_file = _str_or_none(hand_file)
        # A loaded dualasm.Hand (the world's) is drawn as it is; else hand_file is read.
        self._hand = hand_pieces(hand) if hand is not None else hand_file_model(self.hand_file)
        self.items: list[_Item] = []
        self.geometry = geometry
        self._link_items: list[tuple[int, np.ndarray]] = []  # (link index, T_link_geom)
        names = robot.link_names()
        for shape in link_shapes(robot, geometry):
            self.items.append(_Item(shape.mesh, shape.color))
            self._link_items.append((shape.link_index, shape.T_link_geom))
        self._tcp_index = [names.index(robot.tcp_link(arm)) for arm in ARMS]
        _, pieces = self._hand
        self._hand_start = len(self.items)
        for _ in ARMS:
            for name, mesh, _, _ in pieces:
                self.items.append(_Item(mesh, COLOR_FINGER if "finger" in name else COLOR_HAND))
        self._n_pieces = len(pieces)
        self.part_names = list(parts or {})
        for name in self.part_names:
            mesh, color = parts[name]
            self.items.append(_Item(_as_triangle_mesh(mesh), tuple(float(c) for c in color)))
        self._static: list[np.ndarray] = []
        if table is not None:
            T, ext = table.box()
            self.items.append(_Item(box_mesh(ext), COLOR_TABLE))
            self._static.append(T)
        if floor:
            T = np.eye(4)
            T[:3, 3] = [0.3, 0.0, -0.975]
            self.items.append(_Item(box_mesh((3.0, 3.0, 0.01)), COLOR_FLOOR))
            self._static.append(T)

    def poses(self, q12, widths=(HAND_OPEN, HAND_OPEN), part_poses: dict | None = None):
        """T_world_item (N, 4, 4) for joint values q12 (12,) rad, jaw widths (2,) m (right,
        left) and part poses name → T_world_part (4, 4) (parts left out are hidden far away)."""
        L = self.robot.link_poses(np.asarray(q12, float))
        out = [L[li] @ T for li, T in self._link_items]
        for k in range(2):
            out += _piece_poses(self._hand, L[self._tcp_index[k]], float(widths[k]))
        hidden = np.eye(4)
        hidden[:3, 3] = 1e4
        for name in self.part_names:
            out.append(
                np.asarray(part_poses[name], float) if part_poses and name in part_poses else hidden
            )
        out += self._static
        return np.stack(out)


def _as_triangle_mesh(mesh) -> TriangleMesh:
    if isinstance(mesh, TriangleMesh):
        return mesh
    return TriangleMesh(np.asarray(mesh.vertices, float), np.asarray(mesh.faces))


def part_meshes(plan, meshes: Mapping | None = None) -> dict:
    """name → (TriangleMesh in the part frame (m), colour) for the parts of a plan.

    ``meshes`` (name → mesh in m, e.g. :attr:`dualasm.World.meshes`): the meshes planning
    already loaded, so drawing reads no file again; parts it lacks are read from the paths
    plan.json records (a saved plan has no world)."""
    out = {}
    for i, (name, part) in enumerate(plan.parts.items()):
        color = PART_COLORS[i % len(PART_COLORS)]
        if meshes is not None and name in meshes:
            out[name] = (_as_triangle_mesh(meshes[name]), color)
            continue
        if not Path(part.mesh).is_file():
            raise InputError(f"part {name!r}: mesh file not found: {part.mesh}")
        out[name] = (_core.load_mesh(str(part.mesh), float(part.scale)), color)
    return out


def load_part_meshes(plan) -> dict:
    """name → (TriangleMesh in the part frame (m), colour), read from the plan's mesh paths."""
    return part_meshes(plan)
