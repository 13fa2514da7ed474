"""The two ways to draw a :class:`SceneModel`: the C++ rasterizer (default) and pyrender (EGL)."""

from __future__ import annotations

import os
import weakref
from os import PathLike
from pathlib import Path

import numpy as np

from .._core import InputError, Rasterizer
from .camera import _KEY_FROM_CAMERA, Camera, front_left_camera
from .scene_model import COLOR_BACKGROUND, HAND_OPEN, SceneModel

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
