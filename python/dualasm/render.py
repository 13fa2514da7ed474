"""Pictures of plans: the robot, its hands, the parts and the table, drawn headless.

The scene is the robot's collision primitives (boxes / cylinders / spheres / meshes of
``robot.model.link_collision``), a Robotiq 2F-85 (``meshes/robotiq_2f85/hand.json``) at
each TCP opened to a jaw width, the part meshes and the table top. Two backends draw it
into an RGB image (H, W, 3) uint8:

- ``"raster"`` (the default, ``"auto"``): the C++ z-buffer rasterizer
  (:class:`dualasm._core.Rasterizer`), flat shading, 2x2 supersampled; no GL, no display,
  ~10 ms an 800x600 frame and nothing heavy to import;
- ``"pyrender"``: OpenGL through EGL (``PYOPENGL_PLATFORM=egl``), ~50-100 ms a frame plus
  ~1.5 s of imports and start-up; optional, for a cross-check.

``backend=`` or ``$DUALASM_RENDER_BACKEND`` picks one (``auto``, ``raster``, ``pyrender``).
The scene's meshes are :class:`dualasm.TriangleMesh` (boxes, cylinders and spheres built with
numpy, files read by the C++ loader): drawing a plan imports neither trimesh nor scipy.

On top of that, :func:`save_plan_pictures` writes the four pictures of a plan:
``assembly.png``, ``keyframes.png`` and ``funnel.png`` are laid out with Pillow
(:mod:`dualasm._canvas`), ``joints.png`` is a matplotlib plot drawn by a
:class:`PlotWorker` process beside them. Heavy imports (pyrender, matplotlib) happen inside
the functions, so ``import dualasm`` stays fast.
Frames: world = robot base (WAIST, x forward, y left, z up); metres, radians.
"""

from __future__ import annotations

import functools
import os
import weakref
from dataclasses import dataclass
from os import PathLike
from pathlib import Path

import numpy as np

from ._core import InputError, Rasterizer, TriangleMesh, load_mesh
from ._paths import data_dir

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


# ------------------------------------------------------------------------ camera
@dataclass
class Camera:
    """A pinhole camera at ``eye`` (3,) m looking at ``target`` (3,) m, world frame, with
    ``up`` (3,) and a vertical field of view ``yfov`` (rad)."""

    eye: tuple[float, float, float]
    target: tuple[float, float, float]
    up: tuple[float, float, float] = (0.0, 0.0, 1.0)
    yfov: float = np.deg2rad(38.0)

    def T_world_camera(self) -> np.ndarray:
        """(4, 4) OpenGL camera pose: camera looks along its -z, +y up."""
        eye, target = np.asarray(self.eye, float), np.asarray(self.target, float)
        z = eye - target
        z /= np.linalg.norm(z)
        x = np.cross(np.asarray(self.up, float), z)
        x /= np.linalg.norm(x)
        y = np.cross(z, x)
        T = np.eye(4)
        T[:3, :3] = np.column_stack([x, y, z])
        T[:3, 3] = eye
        return T


def front_left_camera(target=(0.25, 0.0, 0.15), distance: float = 1.9) -> Camera:
    """The default view: from the robot's front-left and above, looking at ``target`` (m,
    world) from ``distance`` (m). The default sees the whole robot and the table."""
    d = np.array([0.8, 0.5, 0.7])
    d /= np.linalg.norm(d)
    t = np.asarray(target, float)
    return Camera(tuple(t + distance * d), tuple(t))


# ------------------------------------------------------------------------ geometry
@dataclass
class _Item:
    mesh: TriangleMesh  # in its own frame, m
    color: tuple[float, float, float]


def _unit(v) -> np.ndarray:
    v = np.asarray(v, float)
    return v / np.linalg.norm(v)


def _rot(axis: int, a: float) -> np.ndarray:
    T = np.eye(4)
    i, j = [(1, 2), (2, 0), (0, 1)][axis]
    c, s = np.cos(a), np.sin(a)
    T[i, i], T[i, j], T[j, i], T[j, j] = c, -s, s, c
    return T


# Key light: from the camera, turned 30 deg to the left and 35 deg up (OpenGL camera axes).
_KEY_FROM_CAMERA = _rot(1, np.deg2rad(-30)) @ _rot(0, np.deg2rad(35))


def _rot_z_pi() -> np.ndarray:
    return np.diag([-1.0, -1.0, 1.0, 1.0])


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
    from .hand import Hand

    hand = Hand.from_json(file) if file else Hand.robotiq_2f85()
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
    spec, pieces = hand_file_model(_str_or_none(hand_file))
    w = float(np.clip(width, spec.get("min_width", 0.0), spec.get("max_width", HAND_OPEN)))
    out = []
    for _, _, moves, rot in pieces:
        T = np.eye(4)
        T[1, 3] = moves * w / 2
        if rot:
            T = T @ _rot_z_pi()
        out.append(T_world_tcp @ T)
    return out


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
        mesh = load_mesh(str(geom["mesh_path"]))
        return TriangleMesh(mesh.vertices * np.asarray(geom["mesh_scale"], float), mesh.faces)
    raise InputError(f"link geometry kind {kind!r} is not box, cylinder, sphere or mesh")


def _link_color(link: str, kind: str) -> tuple[float, float, float]:
    if kind == "cylinder":
        return COLOR_JOINT
    if link.startswith("HEAD"):
        return COLOR_HEAD
    if "ARM" in link:
        return COLOR_ARM
    return COLOR_BODY


class SceneModel:
    """Everything that is drawn, built once: robot primitives, two hands, parts, table.

    ``parts``: name → (mesh in the part frame, m: anything with ``.vertices`` (V, 3) and
    ``.faces`` (F, 3), e.g. a :class:`dualasm.TriangleMesh`; RGB colour) ; ``table``: a
    :class:`dualasm.plan.Table` or None; ``hand_file``: the hand.json drawn on both wrists
    (None: the bundled 2F-85). :meth:`poses` gives every item's T_world_item
    (N, 4, 4) for a state, so a backend can keep its scene and only move nodes.
    """

    def __init__(
        self, robot, parts: dict | None = None, table=None, *, floor: bool = True, hand_file=None
    ):
        self.robot = robot
        self.hand_file = _str_or_none(hand_file)
        self.items: list[_Item] = []
        self._link_items: list[tuple[int, np.ndarray]] = []  # (link index, T_link_geom)
        hand_dir = (data_dir() / "meshes" / "robotiq_2f85").resolve()
        names = robot.link_names()
        for li, link in enumerate(names):
            for geom in robot.model.link_collision(link):
                if geom["kind"] == "mesh" and Path(geom["mesh_path"]).resolve().parent == hand_dir:
                    continue  # the hands are drawn from hand.json at the jaw width
                self.items.append(_Item(_primitive_mesh(geom), _link_color(link, geom["kind"])))
                self._link_items.append((li, np.asarray(geom["T_link_geom"], float)))
        self._tcp_index = [names.index(robot.tip_link(arm)) for arm in ARMS]
        _, pieces = hand_file_model(self.hand_file)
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
            out += hand_piece_poses(L[self._tcp_index[k]], float(widths[k]), self.hand_file)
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


def load_part_meshes(plan) -> dict:
    """name → (TriangleMesh in the part frame (m), colour) for the parts of a plan."""
    out = {}
    for i, (name, part) in enumerate(plan.parts.items()):
        if not Path(part.mesh).is_file():
            raise InputError(f"part {name!r}: mesh file not found: {part.mesh}")
        out[name] = (
            load_mesh(str(part.mesh), float(part.scale)),
            PART_COLORS[i % len(PART_COLORS)],
        )
    return out


# ------------------------------------------------------------------------ backends
# Lighting of both backends: pyrender's numbers are physical intensities (its shading divides
# by pi and adds a specular term); the rasterizer's Lambert terms give about the same look.
_AMBIENT = 0.28
_PYRENDER_KEY, _PYRENDER_FILL = 2.3, 1.2
_RASTER_KEY, _RASTER_FILL = 0.75, 0.4
_SUPERSAMPLING = 2  # samples per pixel side: clean edges at 800x600 in ~10 ms


class _RasterBackend:
    """The C++ rasterizer: one :class:`dualasm._core.Rasterizer` per SceneModel."""

    def __init__(self):
        self._scenes = weakref.WeakKeyDictionary()

    def _rasterizer(self, model: SceneModel) -> Rasterizer:
        if model not in self._scenes:
            r = Rasterizer(
                background=COLOR_BACKGROUND,
                ambient=_AMBIENT,
                key_direction_camera=_KEY_FROM_CAMERA[:3, 2],
                key_intensity=_RASTER_KEY,
                fill_direction_world=(0.0, 0.0, 1.0),
                fill_intensity=_RASTER_FILL,
            )
            for it in model.items:
                r.add_mesh(it.mesh, it.color)
            self._scenes[model] = r
        return self._scenes[model]

    def render(self, model: SceneModel, poses, camera: Camera, size) -> np.ndarray:
        w, h = size
        return self._rasterizer(model).render(
            poses, camera.T_world_camera(), camera.yfov, w, h, _SUPERSAMPLING
        )


class _PyrenderBackend:
    """Keeps one pyrender scene per SceneModel and one offscreen renderer per size."""

    def __init__(self):
        os.environ.setdefault("PYOPENGL_PLATFORM", "egl")
        import pyrender

        self.pyrender = pyrender
        self._renderer = None  # one GL context: meshes bind to the context they first met
        self._scenes = weakref.WeakKeyDictionary()

    def renderer(self, w: int, h: int):
        if self._renderer is None:
            self._renderer = self.pyrender.OffscreenRenderer(w, h)
        self._renderer.viewport_width, self._renderer.viewport_height = w, h
        return self._renderer

    def _scene(self, model: SceneModel):
        if model not in self._scenes:
            import trimesh

            pr = self.pyrender
            a = _AMBIENT
            scene = pr.Scene(bg_color=[*COLOR_BACKGROUND, 1.0], ambient_light=[a, a, a + 0.02])
            nodes = []
            for it in model.items:
                mat = pr.MetallicRoughnessMaterial(
                    baseColorFactor=[*map(float, it.color), 1.0],
                    metallicFactor=0.0,
                    roughnessFactor=0.7,
                )
                tm = trimesh.Trimesh(it.mesh.vertices, it.mesh.faces, process=False)
                nodes.append(scene.add(pr.Mesh.from_trimesh(tm, material=mat, smooth=False)))
            cam = scene.add(pr.PerspectiveCamera(yfov=0.66, aspectRatio=4 / 3, znear=0.05, zfar=20))
            key = scene.add(pr.DirectionalLight(color=[1.0, 1.0, 1.0], intensity=_PYRENDER_KEY))
            # fill light straight down (a directional light shines along its pose's -z)
            fill = pr.DirectionalLight(color=[1.0, 1.0, 1.0], intensity=_PYRENDER_FILL)
            scene.add(fill, pose=np.eye(4))
            self._scenes[model] = (scene, nodes, cam, key)
        return self._scenes[model]

    def render(self, model: SceneModel, poses, camera: Camera, size) -> np.ndarray:
        scene, nodes, cam, key = self._scene(model)
        for node, T in zip(nodes, poses):
            scene.set_pose(node, T)
        w, h = size
        cam.camera.yfov = camera.yfov
        cam.camera.aspectRatio = w / h
        Tc = camera.T_world_camera()
        scene.set_pose(cam, Tc)
        scene.set_pose(key, Tc @ _KEY_FROM_CAMERA)
        r = self.renderer(w, h)
        color, _ = r.render(scene)
        return np.ascontiguousarray(color[:, :, :3])


_BACKEND: dict = {}
BACKENDS = ("auto", "raster", "pyrender")


def backend_name(prefer: str | None = None) -> str:
    """The backend that will draw: ``prefer``, else ``$DUALASM_RENDER_BACKEND``, else
    ``"auto"``, which is ``"raster"``. ``"pyrender"`` raises RuntimeError when EGL or
    pyrender cannot start."""
    choice = prefer or os.environ.get("DUALASM_RENDER_BACKEND", "auto")
    if choice not in BACKENDS:
        raise InputError(f"render backend {choice!r}: expected auto, raster or pyrender")
    if choice in ("auto", "raster"):
        if "raster" not in _BACKEND:
            _BACKEND["raster"] = _RasterBackend()
        return "raster"
    if "pyrender" not in _BACKEND:
        try:
            backend = _PyrenderBackend()
            backend.renderer(8, 8)  # starts EGL: fails here when there is none
            _BACKEND["pyrender"] = backend
        except Exception as e:  # remembered: EGL is not retried on every frame
            _BACKEND["pyrender"] = e
    if isinstance(_BACKEND["pyrender"], Exception):
        raise RuntimeError(f"pyrender backend unavailable: {_BACKEND['pyrender']}")
    return "pyrender"


def render_model(model: SceneModel, poses, camera: Camera, size=(800, 600), *, backend=None):
    """Draw a :class:`SceneModel` at item poses (N, 4, 4) → RGB (H, W, 3) uint8."""
    size = (int(size[0]), int(size[1]))
    return _BACKEND[backend_name(backend)].render(model, poses, camera, size)


def render_scene(
    robot,
    q12,
    *,
    widths=(HAND_OPEN, HAND_OPEN),
    parts: dict | None = None,
    part_poses: dict | None = None,
    table=None,
    camera: Camera | None = None,
    size=(800, 600),
    backend: str | None = None,
) -> np.ndarray:
    """One picture of the robot at q12 (12,) rad with its hands at ``widths`` (2,) m, the
    ``parts`` (name → (mesh, RGB), see :class:`SceneModel`) at ``part_poses`` (name →
    T_world_part (4, 4)) and the ``table``, seen by ``camera`` (default
    :func:`front_left_camera`). Returns (H, W, 3) uint8."""
    model = SceneModel(robot, parts, table)
    cam = camera or front_left_camera()
    return render_model(model, model.poses(q12, widths, part_poses), cam, size, backend=backend)


def save_png(image: np.ndarray, path: str | PathLike) -> Path:
    """Write an RGB(A) uint8 image (H, W, 3|4) as PNG."""
    import matplotlib.image

    p = Path(path)
    matplotlib.image.imsave(p, np.asarray(image))
    return p


# ------------------------------------------------------------------------ plan pictures
def _figure(w_in: float, h_in: float, dpi: int = 100):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(w_in, h_in), dpi=dpi, facecolor="white")
    FigureCanvasAgg(fig)
    return fig


class PlanRenderer:
    """Draws one plan: builds the scene once, then renders states of it."""

    def __init__(self, plan, robot=None, *, backend: str | None = None):
        self.plan = plan
        self.robot = robot or plan.make_robot()
        self.parts = load_part_meshes(plan)
        self.model = SceneModel(self.robot, self.parts, plan.table, hand_file=plan.hand_file)
        self.backend = backend
        self._part_poses = plan.part_poses(self.robot) if plan.trajectory is not None else None

    def _target(self) -> np.ndarray:
        if self.plan.assembly is not None:
            return self.plan.assembly.T_world_A[:3, 3]
        return np.array([0.3, 0.0, -0.05])

    def closeup_camera(self, distance: float = 0.5) -> Camera:
        """Front-left view of the assembly point (between A and B at the assembly pose)."""
        target = self._target()
        if self.plan.assembly is not None:
            a = self.plan.assembly
            target = 0.5 * (a.T_world_A[:3, 3] + a.T_world_B[:3, 3])
        return Camera(tuple(target + distance * _unit((0.85, 0.55, 0.75))), tuple(target))

    def state(self, index: int | None):
        """(q12, widths, part_poses) at trajectory sample ``index``; None → the assembly
        pose (key configuration 'assembly' or the last sample, parts at T_world_A/B)."""
        plan = self.plan
        traj = plan.trajectory
        if index is not None and traj is not None:
            poses = {n: P[index] for n, P in self._part_poses.items()}
            return traj.q[index], traj.gripper_widths[index], poses
        if "assembly" in plan.key_configurations:
            q = plan.key_configurations["assembly"]
        elif traj is not None:
            q = traj.q[-1]
        else:
            q = self.robot.initial_pose
        widths = [plan.grasps[a].width if a in plan.grasps else HAND_OPEN for a in ARMS]
        poses = {n: p.T_world_part for n, p in plan.parts.items()}
        if plan.assembly is not None and traj is not None or "assembly" in plan.key_configurations:
            if plan.assembly is not None:
                poses[plan.assembly.base] = plan.assembly.T_world_A
                poses[plan.assembly.other] = plan.assembly.T_world_B
        else:
            widths = [HAND_OPEN, HAND_OPEN]
        return q, widths, poses

    def image(self, index: int | None = None, *, camera: Camera | None = None, size=(800, 600)):
        """RGB (H, W, 3) uint8 of the state at ``index`` (see :meth:`state`)."""
        q, w, poses = self.state(index)
        cam = camera or front_left_camera()
        return render_model(
            self.model, self.model.poses(q, w, poses), cam, size, backend=self.backend
        )

    # ------------------------------------------------------------------ the pictures
    def assembly_figure(self):
        """assembly.png: the robot holding both parts at the chosen assembly pose — a view
        of the whole robot and a close-up of the parts. A :class:`dualasm._canvas.Page`."""
        from ._canvas import Page

        plan = self.plan
        wide = front_left_camera((0.22, 0.0, 0.2), distance=2.0)
        close = self.closeup_camera()
        pw, ph, margin, top = 680, 510, 13, 104
        page = Page(2 * pw + 3 * margin, top + ph + 44)
        for k, (cam, label) in enumerate([(wide, "robot"), (close, "close-up of the parts")]):
            img = self.image(None, camera=cam, size=(pw, ph))
            page.panel(img, margin + k * (pw + margin), top, label, title_color=(0.3, 0.3, 0.3))
        if plan.assembly is not None:
            p = plan.assembly.T_world_A[:3, 3]
            sub = (
                f"{plan.assembly.base} at ({p[0]:.3f}, {p[1]:.3f}, {p[2]:.3f}) m in WAIST, "
                f"{plan.assembly.other} assembled into it"
            )
        else:
            sub = plan.message or "no assembly pose"
        cx = page.image.width / 2
        page.text(cx, 12, f"Assembly pose [{plan.status.value}]", size=22)
        page.text(cx, 48, sub, size=14, color=(0.3, 0.3, 0.3))
        page.legend(self._legend_entries(), cx, top + ph + 24)
        return page

    def _legend_entries(self) -> list[tuple[str, tuple]]:
        out = []
        for name, (_, color) in self.parts.items():
            holder = [a for a, g in self.plan.grasps.items() if g.part == name]
            out.append((f"{name} ({holder[0]} hand)" if holder else name, color))
        return out + [("table", COLOR_TABLE)]

    def keyframes_figure(self):
        """keyframes.png: one panel per segment end (robot, hands, parts at that sample).
        A :class:`dualasm._canvas.Page`."""
        from ._canvas import Page

        traj = self.plan.trajectory
        if traj is None or not traj.segments:
            raise InputError("plan has no trajectory segments to draw keyframes of")
        panels = [(0, "start")] + [(s.end, s.name) for s in traj.segments]
        cols = min(4, len(panels))
        rows = -(-len(panels) // cols)
        pw, ph, gap, head, title_h = 432, 324, 10, 52, 28
        page = Page(cols * pw + (cols + 1) * gap, head + rows * (title_h + ph) + gap)
        cam = front_left_camera((0.27, 0.0, 0.12), distance=1.8)
        for k, (idx, name) in enumerate(panels):
            r, c = divmod(k, cols)
            held = [a for k2, a in enumerate(ARMS) if traj.attached[idx, k2]]
            note = f", holding ({' + '.join(held)})" if held else ""
            img = self.image(idx, camera=cam, size=(pw, ph))
            page.panel(img, gap + c * (pw + gap), head + r * (title_h + ph) + title_h,
                       f"{k}. {name}  t = {traj.times[idx]:.2f} s{note}")  # fmt: skip
        page.text(page.image.width / 2, 12,
                  f"Keyframes: the end of each segment  ({traj.duration:.2f} s in total)",
                  size=19)  # fmt: skip
        return page

    def joints_figure(self):
        """joints.png (see :func:`joints_figure`)."""
        return joints_figure(self.plan, self.robot)

    def funnel_figure(self):
        """funnel.png: candidates surviving each stage (bars), with the main reasons."""
        return funnel_figure(self.plan)


def joint_limits(robot) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """arm → (lower (6,), upper (6,)) rad: what :func:`joints_figure` needs of a robot."""
    return {arm: tuple(np.asarray(x, float) for x in robot.joint_limits(arm)) for arm in ARMS}


def joints_figure(plan, robot):
    """joints.png: the 12 joint angles (deg) and the two jaw widths (mm) over time,
    with joint limits dashed and segment boundaries dotted. The y ticks are the limits
    themselves, and only the bottom row labels time: matplotlib's cost is mostly text.
    ``robot``: a :class:`dualasm.Robot` or its :func:`joint_limits`."""
    from matplotlib.ticker import NullLocator

    limits = robot if isinstance(robot, dict) else joint_limits(robot)

    traj = plan.trajectory
    if traj is None:
        raise InputError("plan has no trajectory to plot")
    fig = _figure(12, 13)
    gs = fig.add_gridspec(
        7, 2, hspace=0.3, wspace=0.18, left=0.07, right=0.98, top=0.9, bottom=0.05
    )
    t = traj.times
    for k, arm in enumerate(ARMS):
        lo, hi = np.rad2deg(limits[arm])
        for j in range(7):
            ax = fig.add_subplot(gs[j, k])
            ax.set_xlim(t[0], t[-1])
            ax.xaxis.set_minor_locator(NullLocator())
            ax.tick_params(labelsize=7, labelbottom=(j == 6))
            _segment_lines(ax, traj, label=(j == 0))
            if j == 6:
                _jaw_axes(ax, traj, k, arm)
                continue
            ax.plot(t, np.rad2deg(traj.q[:, 6 * k + j]), color=f"C{k}", lw=1.6)
            for limit in (lo[j], hi[j]):
                ax.axhline(limit, color="C3", ls="--", lw=1)
            span = hi[j] - lo[j]
            ax.set_ylim(lo[j] - 0.08 * span, hi[j] + 0.08 * span)
            ax.set_yticks([lo[j], hi[j]], [f"{lo[j]:.0f}", f"{hi[j]:.0f}"])
            ax.set_ylabel(f"{plan.joint_names[6 * k + j]}\n[deg]", fontsize=8)
            if j == 0:
                ax.set_title(f"{arm} arm (limits dashed)", fontsize=11, pad=30)
    fig.suptitle("Joint angles over time against their limits", fontsize=14)
    return fig


def _jaw_axes(ax, traj, k: int, arm: str) -> None:
    t = traj.times
    ax.plot(t, 1000 * traj.gripper_widths[:, k], color="0.2", lw=1.6)
    held = traj.attached[:, k]
    if held.any():
        ax.fill_between(t, 0, HAND_OPEN * 1000, where=held, color="C2", alpha=0.15,
                        step="post", label="holding its part")  # fmt: skip
        ax.legend(fontsize=7, loc="upper right", frameon=False)
    ax.set_ylim(-3, HAND_OPEN * 1000 + 5)
    ax.set_yticks([0, HAND_OPEN * 1000], ["0", f"{HAND_OPEN * 1000:.0f}"])
    ax.set_ylabel(f"{arm} jaw\n[mm]", fontsize=8)
    ax.set_xlabel("time [s]", fontsize=9)


def _segment_lines(ax, traj, *, label: bool) -> None:
    for s in traj.segments:
        ax.axvline(traj.times[s.end], color="0.6", ls=":", lw=0.9)
        if label:
            ax.text(
                traj.times[s.start],
                1.03,
                s.name,
                transform=ax.get_xaxis_transform(),
                ha="left",
                va="bottom",
                rotation=35,
                rotation_mode="anchor",
                fontsize=7,
                color="0.35",
            )


def funnel_figure(plan):
    """funnel.png: candidates surviving each stage as horizontal bars, first stage on top,
    each with its count and the three most common rejection reasons. The bar length is
    logarithmic when the counts span more than 50×. A :class:`dualasm._canvas.Page`."""
    from ._canvas import Page

    stages = plan.funnel
    counts = [max(int(s.count), 0) for s in stages]
    row, top, label_w, bar_w = 26, 62, 290, 470
    page = Page(1100, top + row * max(len(stages), 1) + 56)
    cx = page.image.width / 2
    page.text(cx, 14, f"Funnel: candidates left after each stage  [{plan.status.value}]", size=19)
    if not stages:
        page.text(cx, top + 10, "no funnel statistics", size=14, color=(0.4, 0.4, 0.4))
        return page
    length, caption, ticks = _bar_axis(counts, bar_w)
    x0 = label_w + 10
    for x, label in ticks:
        page.line([(x0 + x, top - 6), (x0 + x, top + row * len(stages))], (0.88, 0.88, 0.88))
        page.text(x0 + x, top + row * len(stages) + 6, label, size=11, color=(0.4, 0.4, 0.4))
    for i, (stage, c) in enumerate(zip(stages, counts)):
        y = top + i * row + row / 2
        page.text(label_w, y, stage.stage, size=13, anchor="rm")
        w = max(length(c), 3.0)
        page.rectangle(
            (x0, y - 8, x0 + w, y + 8), (0.84, 0.15, 0.16) if c == 0 else (0.12, 0.47, 0.71)
        )
        reasons = sorted(((k, v) for k, v in stage.reasons.items() if v > 0),
                         key=lambda kv: (-kv[1], kv[0]))[:3]  # fmt: skip
        why = "; ".join(f"{k} {v}" if k == "rejected" else f"{k}: {v}" for k, v in reasons)
        page.text(x0 + w + 8, y, f"{c}" + (f"    {why}" if why else ""), size=12, anchor="lm",
                  color=(0.15, 0.15, 0.15))  # fmt: skip
    page.text(x0 + bar_w / 2, top + row * len(stages) + 28, caption, size=12)
    return page


def _bar_axis(counts: list[int], width: float):
    """(count → bar length px, caption, ticks [(x px, label)]): log10 (decade ticks) when
    the counts span more than 50×, else linear."""
    positive = [c for c in counts if c > 0] or [1]
    hi = max(positive)
    if hi > 50 * min(positive):
        top = np.log10(hi) + 0.3

        def length(c):
            return width * (np.log10(c) + 0.3) / top if c > 0 else 0.0

        ticks = [(length(10**k), f"{10**k:,}") for k in range(int(np.log10(hi)) + 1)]
        return length, "candidates surviving (log scale)", ticks
    step = 10 ** np.floor(np.log10(hi))
    step = step / 2 if hi / step < 3 else step
    ticks = [(width * v / hi, f"{v:,.0f}") for v in np.arange(0, hi + 1e-9, step)]
    return (lambda c: width * c / hi), "candidates surviving", ticks


def save_figure(fig, path: str | PathLike) -> Path:
    """Write a picture as PNG: a :class:`dualasm._canvas.Page` or a matplotlib figure
    (100 dpi)."""
    if not hasattr(fig, "savefig"):
        return fig.save(path)
    p = Path(path)
    fig.savefig(p, dpi=100, facecolor=fig.get_facecolor())
    return p


def save_plan_pictures(plan, out_dir: str | PathLike, *, robot=None, backend=None,
                       plots: PlotWorker | None = None,
                       parallel: bool = True) -> dict[str, Path]:  # fmt: skip
    """Write assembly.png, keyframes.png and joints.png (those two only with a
    trajectory) and funnel.png into ``out_dir``. Returns picture name → path.

    The two matplotlib plots are drawn by ``plots`` (a :class:`PlotWorker` started before
    planning, as the CLI does) or, with ``parallel``, by one started now, while this
    process renders the scene pictures; ``parallel=False`` draws everything here."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    robot = robot or plan.make_robot()
    worker = plots or PlotWorker(enabled=parallel)
    worker.submit(plan, joint_limits(robot), out)
    r = PlanRenderer(plan, robot, backend=backend)
    written = {"assembly.png": save_figure(r.assembly_figure(), out / "assembly.png")}
    written["funnel.png"] = save_figure(funnel_figure(plan), out / "funnel.png")
    if plan.trajectory is not None and plan.trajectory.segments:
        written["keyframes.png"] = save_figure(r.keyframes_figure(), out / "keyframes.png")
    written.update(worker.result())
    return written


def _draw_plots(plan, limits, out: Path) -> dict[str, Path]:
    if plan.trajectory is None:
        return {}
    return {"joints.png": save_figure(joints_figure(plan, limits), out / "joints.png")}


class PlotWorker:
    """A forked process that draws a plan's matplotlib plot (joints.png).

    Started before planning, it imports matplotlib and warms its font cache meanwhile, so
    on two cores the finished plan's plot costs little more than its drawing, beside the
    scene pictures drawn here. One plan per worker: :meth:`submit`, then :meth:`result`.
    Without ``fork`` (or ``enabled=False``, or if the child dies or takes longer than
    :attr:`timeout`) the plots are drawn in this process. A context manager: leaving it
    ends the child."""

    #: s to wait for the child's plots before drawing them here instead.
    timeout = 120.0

    def __init__(self, *, enabled: bool = True):
        import multiprocessing as mp

        self._proc = self._conn = self._job = None
        self._sent = False
        if enabled and "fork" in mp.get_all_start_methods():
            ctx = mp.get_context("fork")
            self._conn, child = ctx.Pipe()
            self._proc = ctx.Process(target=_plot_worker_main, args=(child,), daemon=True)
            self._proc.start()
            child.close()

    def submit(self, plan, limits: dict, out: str | PathLike) -> None:
        """Hand over the plan, its robot's :func:`joint_limits` and the output folder."""
        self._job, self._sent = (plan, limits, Path(out)), False
        if self._proc is not None:
            try:
                self._conn.send(self._job)
                self._sent = True
            except (OSError, ValueError):  # the child is gone: draw here
                self.close()

    def result(self) -> dict[str, Path]:
        """Picture name → path once the plots are written; raises the child's error."""
        answer = self._answer() if self._sent else None
        job, self._job, self._sent = self._job, None, False
        if answer is None:
            return _draw_plots(*job)
        value, error = answer
        if error is not None:
            raise RuntimeError(f"drawing the plots failed in the worker process: {error}")
        return value

    def _answer(self):
        """The child's (value, error), or None if it died or hung (then it is ended)."""
        try:
            if not self._conn.poll(self.timeout):
                self._proc.terminate()
                return None
            return self._conn.recv()
        except (EOFError, OSError):  # killed, out of memory
            return None
        finally:
            self.close()

    def close(self) -> None:
        if self._proc is not None:
            self._conn.close()  # the child sees the pipe close and exits
            self._proc.join(timeout=5)
            if self._proc.is_alive():
                self._proc.terminate()
            self._proc = None

    def __enter__(self) -> PlotWorker:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def _plot_worker_main(conn) -> None:
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the parent's to handle
    _warm_matplotlib()
    try:
        plan, limits, out = conn.recv()
    except EOFError:
        return
    try:
        conn.send((_draw_plots(plan, limits, out), None))
    except Exception as e:  # reported to the parent, which raises it
        conn.send((None, f"{type(e).__name__}: {e}"))
    finally:
        conn.close()


def _warm_matplotlib() -> None:
    """Import what the plots use and lay out some text, which loads the font cache."""
    import matplotlib.ticker  # noqa: F401

    fig = _figure(1, 1)
    fig.text(0.5, 0.5, "warm-up", fontsize=9)
    fig.canvas.draw()
