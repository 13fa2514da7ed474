"""The parallel-jaw hand the grasp planner plans for (a Robotiq 2F-85 by default).

A hand is read from a ``hand.json`` (``meshes/robotiq_2f85/hand.json``): pieces given as
meshes in the TCP frame (origin between the fingertip pads at the pad centre, +z approach,
fingers closing along +-y, x = y x z), each with ``moves`` 0 / +1 / -1: for a jaw width
``w`` (m) the piece is placed at ``T_tcp_piece = Trans(0, moves * w / 2, 0) * RotZ(pi if
rotate_z_180)``.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass, field
from functools import cached_property
from os import PathLike
from pathlib import Path

import numpy as np

from .._core import InputError

_ROT_Z_PI = np.diag([-1.0, -1.0, 1.0])


@dataclass(frozen=True)
class HandPiece:
    """One rigid piece of the hand: ``vertices`` (V, 3) m and ``faces`` (F, 3) in the TCP
    frame (before ``rotate_z_180``), ``moves`` in {-1, 0, +1}."""

    name: str
    vertices: np.ndarray
    faces: np.ndarray
    moves: int
    rotate_z_180: bool
    mesh_path: str = ""

    def vertices_at(self, width: float) -> np.ndarray:
        """Vertices (V, 3) in the TCP frame for a jaw width ``width`` (m)."""
        v = self.vertices @ _ROT_Z_PI.T if self.rotate_z_180 else self.vertices
        return v + np.array([0.0, self.moves * width / 2.0, 0.0])

    def transform(self, width: float) -> np.ndarray:
        """``T_tcp_piece`` (4, 4) for a jaw width ``width`` (m)."""
        T = np.eye(4)
        if self.rotate_z_180:
            T[:3, :3] = _ROT_Z_PI
        T[1, 3] = self.moves * width / 2.0
        return T


@dataclass(frozen=True)
class Hand:
    """A parallel-jaw hand: its pieces, jaw range (m) and pad size (m).

    ``pad_length`` is along the TCP z axis, ``pad_width`` along x; the pad centre is the TCP.
    ``source`` is the ``hand.json`` it came from (informational, not part of the identity).
    """

    name: str
    max_width: float
    min_width: float
    pad_length: float
    pad_width: float
    pieces: tuple[HandPiece, ...]
    source: str = field(default="", compare=False)

    # ------------------------------------------------------------------ construction
    @classmethod
    def robotiq_2f85(cls) -> Hand:
        """The bundled Robotiq 2F-85 (``meshes/robotiq_2f85/hand.json``)."""
        from .._paths import data_dir

        return cls.from_json(data_dir() / "meshes" / "robotiq_2f85" / "hand.json")

    @classmethod
    def from_json(cls, path: str | PathLike) -> Hand:
        """Read a ``hand.json`` and the piece meshes it names (relative to its folder)."""
        from .. import _core  # assimp: no trimesh import on the grasp-DB hit path

        path = Path(path)
        if not path.is_file():
            raise InputError(f"hand description not found: {path}")
        try:
            desc = json.loads(path.read_text())
        except (OSError, json.JSONDecodeError) as e:
            raise InputError(f"{path}: not a readable hand.json ({e})") from None
        for key in ("name", "max_width", "pieces", "pad"):
            if key not in desc:
                raise InputError(f"{path}: missing field {key!r}")
        unit = desc.get("unit", "m")
        if unit != "m":
            raise InputError(f'{path}: "unit" must be "m", got {unit!r}')
        pieces = []
        for i, p in enumerate(desc["pieces"]):
            mesh_path = path.parent / p["mesh"]
            if not mesh_path.is_file():
                raise InputError(f"{path}: pieces[{i}].mesh not found: {mesh_path}")
            m = _core.load_mesh(str(mesh_path), 1.0)
            moves = int(p.get("moves", 0))
            if moves not in (-1, 0, 1):
                raise InputError(f"{path}: pieces[{i}].moves must be -1, 0 or 1, got {moves}")
            pieces.append(
                HandPiece(
                    name=str(p.get("name", f"piece{i}")),
                    vertices=np.ascontiguousarray(m.vertices, dtype=np.float64),
                    faces=np.ascontiguousarray(m.faces, dtype=np.int64),
                    moves=moves,
                    rotate_z_180=bool(p.get("rotate_z_180", False)),
                    mesh_path=str(mesh_path),
                )
            )
        hand = cls(
            name=str(desc["name"]),
            max_width=float(desc["max_width"]),
            min_width=float(desc.get("min_width", 0.0)),
            pad_length=float(desc["pad"]["length"]),
            pad_width=float(desc["pad"]["width"]),
            pieces=tuple(pieces),
            source=str(path),
        )
        if not (0.0 <= hand.min_width < hand.max_width) or not np.isfinite(hand.max_width):
            raise InputError(
                f"{path}: need 0 <= min_width < max_width, got {hand.min_width}, {hand.max_width}"
            )
        return hand

    # ------------------------------------------------------------------ identity
    def params(self) -> dict:
        """The parameters that identify the hand for the grasp DB (JSON-able): jaw range,
        pad size and, per piece, its ``moves``, ``rotate_z_180`` and a sha256 of its mesh."""
        return {
            "name": self.name,
            "max_width": self.max_width,
            "min_width": self.min_width,
            "pad_length": self.pad_length,
            "pad_width": self.pad_width,
            "pieces": [
                {
                    "name": p.name,
                    "moves": p.moves,
                    "rotate_z_180": p.rotate_z_180,
                    "mesh_sha256": _array_sha256(p.vertices, p.faces),
                }
                for p in self.pieces
            ],
        }

    @property
    def params_sha256(self) -> str:
        """sha256 (hex) of :meth:`params` as canonical JSON."""
        blob = json.dumps(self.params(), sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(blob.encode()).hexdigest()

    # ------------------------------------------------------------------ geometry
    def is_symmetric_z180(self, tol: float = 1e-6) -> bool:
        """True if turning the hand 180 deg about its z axis maps it onto itself at every jaw
        width: each piece turned about z equals a piece with the opposite ``moves`` (same
        vertex set within ``tol`` m). Then a grasp and the grasp with its fingers swapped are
        the same hand pose, and the planner does not emit both."""
        for p in self.pieces:
            turned = p.vertices_at(0.0) @ _ROT_Z_PI.T
            if not any(
                q.moves == -p.moves and _same_points(turned, q.vertices_at(0.0), tol)
                for q in self.pieces
            ):
                return False
        return True

    @cached_property
    def scene_hand(self):
        """The same hand as a :class:`dualasm.Hand` (the C++ collision model)."""
        from ..scene import Hand as SceneHand

        pieces = [(p.name, (p.vertices, p.faces), p.moves, p.rotate_z_180) for p in self.pieces]
        return SceneHand.from_pieces(self.name, pieces, self.max_width)

    def piece_meshes(self, width: float) -> list[tuple[str, np.ndarray, np.ndarray]]:
        """``[(name, vertices (V, 3) in the TCP frame, faces (F, 3)), ...]`` at width ``w``."""
        return [(p.name, p.vertices_at(width), p.faces) for p in self.pieces]


def as_grasp_hand(hand) -> Hand:
    """``hand`` as a :class:`Hand`: itself, or the same hand built from a
    :class:`dualasm.Hand` (the collision model; read from a ``hand.json`` so that it knows
    its pad size). Raises :class:`dualasm.InputError` otherwise."""
    if isinstance(hand, Hand):
        return hand
    model = getattr(hand, "model", None)
    info = getattr(hand, "info", None) or {}
    if model is None or not hasattr(model, "piece_poses"):
        raise InputError(
            "hand must be a dualasm.grasps.Hand or a dualasm.Hand, got " + type(hand).__name__
        )
    if "pad" not in info:
        raise InputError(
            f"hand {hand.name!r} has no pad size (hand.json field 'pad': length, width in m); "
            "the grasp planner needs it: use dualasm.Hand.from_json or dualasm.grasps.Hand"
        )
    w = float(model.max_width)
    T0, T1 = model.piece_poses(0.0), model.piece_poses(w)
    pieces = []
    for i, name in enumerate(model.piece_names):
        mesh = model.piece_mesh(i)
        rot = bool(T0[i][0, 0] < 0)
        V = np.asarray(mesh.vertices, dtype=np.float64)
        pieces.append(
            HandPiece(
                name=name,
                vertices=V,  # as given: the turn is applied when the piece is placed
                faces=np.asarray(mesh.faces, dtype=np.int64),
                moves=int(round(2 * (T1[i][1, 3] - T0[i][1, 3]) / w)),
                rotate_z_180=rot,
            )
        )
    return Hand(
        name=hand.name,
        max_width=w,
        min_width=float(info.get("min_width", 0.0)),
        pad_length=float(info["pad"]["length"]),
        pad_width=float(info["pad"]["width"]),
        pieces=tuple(pieces),
    )


def _same_points(a: np.ndarray, b: np.ndarray, tol: float) -> bool:
    if a.shape != b.shape:
        return False
    ka = np.lexsort(np.round(a / tol).T)
    kb = np.lexsort(np.round(b / tol).T)
    return bool(np.allclose(a[ka], b[kb], atol=10 * tol))


def _array_sha256(vertices: np.ndarray, faces: np.ndarray) -> str:
    h = hashlib.sha256()
    h.update(np.ascontiguousarray(vertices, dtype="<f8").tobytes())
    h.update(np.ascontiguousarray(faces, dtype="<i8").tobytes())
    return h.hexdigest()
