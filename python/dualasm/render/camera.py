"""Cameras of the pictures: look-at poses in the world frame (WAIST: x forward, y left, z up; m)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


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
