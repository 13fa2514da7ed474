"""Pictures of plans: the robot, its hands, the parts and the table, drawn headless.

The scene is the robot's links — each drawn with its URDF ``<visual>`` shapes (meshes read
through assimp: COLLADA, STL, OBJ; boxes, cylinders, spheres; ``<material><color rgba>``)
where it has them, else with its collision geometry (``robot.model.link_collision``); see
:func:`link_shapes`, ``geometry="collision"`` to draw what the planner checks — a Robotiq
2F-85 (``meshes/robotiq_2f85/hand.json``) at each TCP opened to a jaw width, the part meshes
and the table top. Two backends draw it into an RGB image (H, W, 3) uint8:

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
One module per concern: :mod:`.camera`, :mod:`.scene_model` (what is drawn),
:mod:`.backends` (how), :mod:`.figures` (assembly / keyframes pictures, save_plan_pictures)
and :mod:`.plots` (joints / funnel, the plot worker); this package re-exports their names.
Frames: world = robot base (WAIST, x forward, y left, z up); metres, radians.
"""

from .backends import BACKENDS, backend_name, render_model, render_scene, save_png
from .camera import Camera, front_left_camera
from .figures import PlanRenderer, save_plan_pictures
from .plots import PlotWorker, funnel_figure, joint_limits, joints_figure, save_figure
from .scene_model import (
    ARMS,
    COLOR_ARM,
    COLOR_BACKGROUND,
    COLOR_BODY,
    COLOR_FINGER,
    COLOR_FLOOR,
    COLOR_HAND,
    COLOR_HEAD,
    COLOR_JOINT,
    COLOR_TABLE,
    GEOMETRIES,
    HAND_OPEN,
    PART_COLORS,
    LinkShape,
    SceneModel,
    box_mesh,
    cylinder_mesh,
    hand_file_model,
    hand_model,
    hand_piece_poses,
    hand_pieces,
    link_shapes,
    load_part_meshes,
    part_meshes,
    sphere_mesh,
)

__all__ = [
    "ARMS",
    "BACKENDS",
    "COLOR_ARM",
    "COLOR_BACKGROUND",
    "COLOR_BODY",
    "COLOR_FINGER",
    "COLOR_FLOOR",
    "COLOR_HAND",
    "COLOR_HEAD",
    "COLOR_JOINT",
    "COLOR_TABLE",
    "GEOMETRIES",
    "HAND_OPEN",
    "LinkShape",
    "PART_COLORS",
    "Camera",
    "PlanRenderer",
    "PlotWorker",
    "SceneModel",
    "backend_name",
    "box_mesh",
    "cylinder_mesh",
    "front_left_camera",
    "funnel_figure",
    "hand_file_model",
    "hand_model",
    "hand_piece_poses",
    "hand_pieces",
    "joint_limits",
    "joints_figure",
    "link_shapes",
    "load_part_meshes",
    "part_meshes",
    "render_model",
    "render_scene",
    "save_figure",
    "save_plan_pictures",
    "save_png",
    "sphere_mesh",
]
