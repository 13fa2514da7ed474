"""The parallel-jaw hand (a Robotiq 2F-85 by default): one class for every stage.

The grasp planner, the grasp database, :class:`dualasm.Scene`, the assembly search and the
motion planner all take this :class:`Hand`. It is read from a ``hand.json``
(``meshes/robotiq_2f85/hand.json``) by the C++ reader (``dualasm/io/hand_json.h``)::

    {"name": str, "unit": "m", "max_width": m, "min_width": m (optional, 0),
     "pad": {"length": m, "width": m},
     "pieces": [{"name": str, "mesh": path relative to the file, "moves": -1 | 0 | 1,
                 "rotate_z_180": bool (optional, false)}, ...]}

Pieces are meshes in the TCP frame with the jaw closed (origin between the fingertip pads at
the pad centre, +z approach palm -> fingertips, fingers closing along +-y, x = y x z). For a
jaw width ``w`` (m) a piece sits at ``T_tcp_piece = Trans(0, moves * w / 2, 0) * RotZ(pi if
rotate_z_180)``. Other fields of the file are kept in :attr:`Hand.info`.

Reading a hand loads its meshes with assimp (``_core.load_mesh``), never trimesh, so a
grasp-database hit stays light; the C++ collision model (:attr:`Hand.model`) is built on
first use.
"""

from __future__ import annotations

import hashlib
import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from functools import cached_property
from os import PathLike
from typing import Any

import numpy as np

from . import _core
from .mesh import as_mesh, warn_if_unclean

InputError = _core.InputError

_ROT_Z_PI = np.diag([-1.0, -1.0, 1.0])


@dataclass(frozen=True, eq=False)
class HandPiece:
    """One rigid piece of the hand: ``vertices`` (V, 3) m and ``faces`` (F, 3) in the TCP
    frame with the jaw closed (before ``rotate_z_180``), ``moves`` in {-1, 0, +1}.
    The arrays are read-only: the hand's identity (:attr:`Hand.params_sha256`) hashes them.
    """

    name: str
    vertices: np.ndarray
    faces: np.ndarray
    moves: int
    rotate_z_180: bool
    mesh_path: str = ""

    def __post_init__(self):
        for attr, dtype in (("vertices", np.float64), ("faces", np.int64)):
            array = np.array(getattr(self, attr), dtype=dtype)  # a private copy
            array.setflags(write=False)
            object.__setattr__(self, attr, array)

    def transform(self, width: float) -> np.ndarray:
        """``T_tcp_piece`` (4, 4) for a jaw width ``width`` (m)."""
        return self.transform_of(self.moves, self.rotate_z_180, width)

    @staticmethod
    def transform_of(moves: int, rotate_z_180: bool, width: float) -> np.ndarray:
        """``T_tcp_piece = Trans(0, moves * width / 2, 0) @ (RotZ(pi) if rotate_z_180)``: how
        a jaw width (m) poses a piece (the C++ ``HandModel::piece_pose`` computes the same)."""
        T = np.eye(4)
        if rotate_z_180:
            T[:3, :3] = _ROT_Z_PI
        T[1, 3] = moves * width / 2.0
        return T

    def vertices_at(self, width: float) -> np.ndarray:
        """Vertices (V, 3) in the TCP frame for a jaw width ``width`` (m)."""
        T = self.transform(width)
        return self.vertices @ T[:3, :3].T + T[:3, 3]


@dataclass(frozen=True, eq=False)
class Hand:
    """A parallel-jaw hand: its pieces, jaw range (m) and fingertip pad size (m).

    ``pad_length`` is along the TCP z axis, ``pad_width`` along x; the pad centre is the
    TCP. ``source`` (the ``hand.json`` read, or "") and ``info`` (that file's fields) are
    informational. Two hands are equal when their :attr:`params_sha256` is, i.e. when the
    grasp database treats them as the same hand. Build one with :meth:`from_json`,
    :meth:`robotiq_2f85` or :meth:`from_pieces`; the constructor validates like they do.
    """

    name: str
    max_width: float
    min_width: float
    pad_length: float
    pad_width: float
    pieces: tuple[HandPiece, ...]
    source: str = ""
    info: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self):
        object.__setattr__(self, "pieces", tuple(self.pieces))
        _check_hand(self, self.source or f'hand "{self.name}"')

    # ------------------------------------------------------------------ construction
    @classmethod
    def robotiq_2f85(cls) -> Hand:
        """The bundled low-poly Robotiq 2F-85 (``meshes/robotiq_2f85/hand.json``)."""
        from ._paths import data_dir

        return cls.from_json(data_dir() / "meshes" / "robotiq_2f85" / "hand.json")

    @classmethod
    def from_json(cls, path: str | PathLike) -> Hand:
        """Read a ``hand.json`` (see the module doc) and the piece meshes it names, with the
        C++ reader (:func:`_core.read_hand_json`, the one reader of the format). Raises
        :class:`dualasm.HandError` (an :class:`dualasm.InputError`) naming the file and field
        on bad input (a :class:`dualasm.MeshError` for an unreadable mesh); warns with
        :class:`dualasm.MeshWarning` on open or degenerate piece meshes."""
        from .mesh import check_file_path

        path = check_file_path(path, "hand file", _core.HandError)
        try:
            desc = _core.read_hand_json(path)
        except UnicodeDecodeError as e:  # the message quotes bytes that are not UTF-8
            raise _core.HandError(e.object.decode("utf-8", "backslashreplace")) from None
        pieces, warned = [], set()
        for i, p in enumerate(desc.pieces):
            if p.mesh_path not in warned:  # a mesh named by two pieces is one file
                warned.add(p.mesh_path)
                where = f'hand file "{path}" pieces[{i}].mesh "{p.mesh_path}"'
                warn_if_unclean(p.mesh, where, 3)
            vertices, faces = p.mesh.vertices, p.mesh.faces
            pieces.append(HandPiece(p.name, vertices, faces, p.moves, p.rotate_z_180, p.mesh_path))
        return cls(
            name=desc.name,
            max_width=desc.max_width,
            min_width=desc.min_width,
            pad_length=desc.pad_length,
            pad_width=desc.pad_width,
            pieces=tuple(pieces),
            source=path,
            info=desc.info,
        )

    @classmethod
    def from_pieces(
        cls,
        name: str,
        pieces: Sequence[tuple],
        max_width: float,
        *,
        pad_length: float,
        pad_width: float,
        min_width: float = 0.0,
        unit: float = 1.0,
    ) -> Hand:
        """Build from ``[(name, mesh, moves, rotate_z_180)]``; each mesh (TriangleMesh,
        trimesh, (V, F) or a path; coordinates x ``unit`` -> m) in the TCP frame with the
        jaw closed. The pad size has no default: the grasp planner places contacts on the
        pads and the grasp database keys on it, so a guessed size would plan wrong grasps."""
        out = []
        for piece in pieces:
            if len(piece) != 4:
                raise InputError(
                    "hand pieces are (name, mesh, moves, rotate_z_180) tuples, got " + repr(piece)
                )
            pname, mesh, moves, rot = piece
            what = f'hand "{name}" piece "{pname}"'
            m = as_mesh(mesh, unit, what)
            out.append(HandPiece(str(pname), m.vertices, m.faces, _moves(moves, what), bool(rot)))
        widths = {"max_width": float(max_width), "min_width": float(min_width)}
        pad = {"pad_length": float(pad_length), "pad_width": float(pad_width)}
        return cls(name=str(name), pieces=tuple(out), **widths, **pad)

    # ------------------------------------------------------------------ collision model
    @cached_property
    def model(self) -> _core.HandModel:
        """The C++ collision model (:class:`_core.HandModel`) that Scene and the search use;
        built on first use, so that reading a hand for a grasp-DB lookup builds no BVH."""
        pieces = [(p.name, (p.vertices, p.faces), p.moves, p.rotate_z_180) for p in self.pieces]
        return _core.HandModel(self.name, pieces, self.max_width)

    def piece_poses(self, jaw_width: float) -> np.ndarray:
        """T_tcp_piece (P, 4, 4) of every piece at ``jaw_width`` (m, within [0, max_width])."""
        w = float(jaw_width)
        if not (0.0 <= w <= self.max_width + 1e-12):
            raise InputError(
                f'jaw_width = {w} m is outside [0, {self.max_width}] m of hand "{self.name}"'
            )
        return np.stack([p.transform(w) for p in self.pieces])

    # ------------------------------------------------------------------ identity
    def params(self) -> dict:
        """The parameters that identify the hand for the grasp DB (JSON-able): jaw range,
        pad size and, per piece, its ``moves``, ``rotate_z_180`` and a sha256 of its mesh.
        Changing this changes :attr:`params_sha256`, and stored grasp sets stop matching."""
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

    @cached_property
    def params_sha256(self) -> str:
        """sha256 (hex) of :meth:`params` as canonical JSON: the hand's grasp-DB key."""
        blob = json.dumps(self.params(), sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(blob.encode()).hexdigest()

    def __eq__(self, other) -> bool:
        return isinstance(other, Hand) and self.params_sha256 == other.params_sha256

    def __hash__(self) -> int:
        return hash(self.params_sha256)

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

    def __repr__(self) -> str:
        names = [p.name for p in self.pieces]
        return f"Hand({self.name!r}, pieces={names}, max_width={self.max_width})"


def as_hand(hand) -> Hand:
    """``hand`` itself if it is a :class:`Hand`; :class:`dualasm.InputError` otherwise."""
    if not isinstance(hand, Hand):
        raise InputError(
            "hand must be a dualasm.Hand (Hand.robotiq_2f85(), Hand.from_json(path) or "
            f"Hand.from_pieces(...)), got {type(hand).__name__}"
        )
    return hand


# ---------------------------------------------------------------------- validation
#: Largest jaw opening or pad size (m): past it, a unit mistake rather than a hand.
MAX_HAND_SIZE = 2.0


def _check_hand(hand: Hand, where: str) -> None:
    """The checks every hand passes, however it was built (the C++ model's among them)."""
    for attr in ("max_width", "min_width", "pad_length", "pad_width"):
        if not math.isfinite(getattr(hand, attr)):
            raise InputError(f"{where}: {attr} must be finite, got {getattr(hand, attr)}")
    if not (0.0 <= hand.min_width < hand.max_width):
        raise InputError(
            f"{where}: need 0 <= min_width < max_width (m), got {hand.min_width}, {hand.max_width}"
        )
    if hand.pad_length <= 0 or hand.pad_width <= 0:
        raise InputError(
            f"{where}: pad length and width must be positive (m), "
            f"got {hand.pad_length}, {hand.pad_width}"
        )
    for attr in ("max_width", "pad_length", "pad_width"):
        if getattr(hand, attr) > MAX_HAND_SIZE:
            raise InputError(
                f"{where}: {attr} is {getattr(hand, attr)} m, more than {MAX_HAND_SIZE} m: a "
                "size in mm? (hand sizes are in m)"
            )
    if not hand.pieces:
        raise InputError(f"{where}: a hand needs at least one piece")
    names = [p.name for p in hand.pieces]
    if len(set(names)) != len(names):
        raise InputError(f"{where}: piece names must be distinct, got {names}")


def _moves(value, what) -> int:
    if isinstance(value, bool) or value not in (-1, 0, 1):
        raise InputError(f"{what}: moves must be -1, 0 or 1, got {value!r}")
    return int(value)


# ---------------------------------------------------------------------- helpers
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


__all__ = ["Hand", "HandPiece", "as_hand"]
