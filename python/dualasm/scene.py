"""The collision scene: table, parts, the robot posed by FK, both hands and held parts.

Frames: the world is the robot base (``WAIST``), x forward, y left, z up; poses are (4, 4)
float64 transforms named ``T_<to>_<from>``; lengths in m, angles in rad. The hand frame
(TCP) has its origin between the fingertip pads, +z the approach direction (palm ->
fingertips) and the fingers closing along ±y.

Collision semantics: two bodies collide when their solids overlap, touching included.
FCL compares mesh surfaces only, so the scene also tests whether a body lies fully inside a
closed mesh (one vertex of each mesh, the centre of each primitive, by ray parity) when the
surfaces do not meet: a hand inside a part is reported. Open meshes have no inside (a
:class:`~dualasm.mesh.MeshWarning` says so when they are added). ``containment=False``
gives FCL's surface-only answer.
"""

from __future__ import annotations

import warnings
from collections.abc import Iterable, Mapping

import numpy as np

from . import _core
from .hand import Hand, as_hand
from .mesh import MeshLike, MeshWarning, as_mesh, warn_if_unclean

ARMS = ("right", "left")


def _check_arm(arm: str) -> str:
    if arm not in ARMS:
        raise _core.InputError(f'arm must be "right" or "left", got {arm!r}')
    return arm


class Scene:
    """Table, parts, the robot's links, a hand on each TCP and held parts, for collision queries.

    ``robot``: a :class:`dualasm.Robot` (or ``_core.RobotModel``), or None for a scene used
    only for hand-only checks. ``hand``: a :class:`dualasm.Hand` (default: the bundled
    Robotiq 2F-85), the same class the grasp planner takes. Queries release the GIL and are
    thread-safe; set-up calls (``set_table``, ``add_object``, ``attach``, ``allow``) must not
    run concurrently with queries.
    """

    def __init__(self, robot=None, hand: Hand | None = None, *, containment: bool = True):
        self.robot = robot
        self.hand = Hand.robotiq_2f85() if hand is None else as_hand(hand)
        model = getattr(robot, "model", robot)
        self._scene = _core.CollisionScene(model, self.hand.model, containment=containment)
        for body, problem in self._scene.mesh_warnings():
            warnings.warn(f"{body}: {problem}", MeshWarning, stacklevel=2)
        for a, b in getattr(robot, "disabled_collisions", ()):
            self.allow(a, b)
        self._attached: dict[str, tuple[str, np.ndarray]] = {}
        self._jaw_width = {arm: self.hand.max_width for arm in ARMS}

    # ----------------------------------------------------------------- set-up
    @property
    def core(self) -> _core.CollisionScene:
        """The C++ scene (for C++-level consumers such as the motion planner)."""
        return self._scene

    @property
    def containment(self) -> bool:
        """Whether bodies fully inside closed meshes are reported (see the module doc)."""
        return self._scene.containment

    @containment.setter
    def containment(self, on: bool) -> None:
        self._scene.containment = bool(on)

    def set_table(
        self,
        height: float,
        size: tuple[float, float] = (0.8, 1.4),
        center: tuple[float, float] = (0.55, 0.0),
        *,
        thickness: float = 0.05,
    ) -> None:
        """A box table named ``"table"``: top face at z = ``height`` (m, world), extent
        ``size`` = (sx, sy) m centred at ``center`` = (cx, cy) m, ``thickness`` m deep."""
        self._scene.set_table(float(height), size, center, float(thickness))

    def add_object(self, name: str, mesh: MeshLike, T_world_obj=None, *, unit: float = 1.0):
        """Add part ``name``: ``mesh`` (TriangleMesh, trimesh, (vertices, faces) or a path; in
        its own frame, coordinates × ``unit`` → m) at ``T_world_obj`` (4, 4; default identity).
        One BVH per distinct mesh content is built and shared. Raises
        :class:`dualasm.MeshError` on a bad mesh; warns on open or degenerate ones."""
        m = as_mesh(mesh, unit, f'object "{name}"')
        T = np.eye(4) if T_world_obj is None else T_world_obj
        self._scene.add_object(name, m, T)

    def set_object_pose(self, name: str, T_world_obj) -> None:
        """Move part ``name`` to ``T_world_obj`` (4, 4)."""
        self._scene.set_object_pose(name, T_world_obj)

    def object_pose(self, name: str) -> np.ndarray:
        """T_world_obj (4, 4) of part ``name``."""
        return self._scene.object_pose(name)

    def remove_object(self, name: str) -> None:
        self._attached = {a: h for a, h in self._attached.items() if h[0] != name}
        self._scene.remove_object(name)

    def attach(self, arm: str, name: str, T_tcp_obj) -> None:
        """The hand of ``arm`` holds part ``name`` at ``T_tcp_obj`` (4, 4): queries with
        ``held=None`` use it; the hand and the part it holds never collide with each other."""
        _check_arm(arm)
        if name not in self._scene.body_names():
            raise _core.InputError(f'attach: "{name}" is not a scene object')
        T = np.array(T_tcp_obj, dtype=float)
        _core.HeldParts().hold(arm, name, T)  # validates the transform
        for other, (held, _) in self._attached.items():
            if held == name and other != arm:
                raise _core.InputError(f'"{name}" is already held by the {other} hand')
        self._attached[arm] = (name, T)

    def detach(self, arm: str) -> None:
        """The hand of ``arm`` holds nothing."""
        self._attached.pop(_check_arm(arm), None)

    def attached(self) -> dict[str, tuple[str, np.ndarray]]:
        """{arm: (part, T_tcp_obj)} of the parts attached with :meth:`attach`."""
        return {a: (n, T.copy()) for a, (n, T) in self._attached.items()}

    def set_jaw_width(self, arm: str, jaw_width: float) -> None:
        """Default jaw width (m) of the arm's hand in full-state queries (initially open)."""
        _check_arm(arm)
        w = float(jaw_width)
        if not (0.0 <= w <= self.hand.max_width):
            raise _core.InputError(
                f"jaw_width = {w} m is outside [0, {self.hand.max_width}] m of {self.hand.name}"
            )
        self._jaw_width[arm] = w

    def allow(self, a: str, b: str) -> None:
        """Never report collisions between bodies ``a`` and ``b`` (link names,
        ``"right_hand"``, ``"left_hand"``, ``"table"`` or part names)."""
        self._scene.allow(a, b)

    def allowed(self, a: str, b: str) -> bool:
        """Whether the allowed-collision matrix excludes the pair (adjacent links, a hand and
        its mount, user additions)."""
        return self._scene.allowed(a, b)

    def body_names(self) -> list[str]:
        """Links with collision geometry, ``right_hand``, ``left_hand``, ``table``, parts."""
        return self._scene.body_names()

    # ----------------------------------------------------------------- hand-only queries
    def check_hand(
        self,
        jaw_width: float,
        T_world_tcp,
        against: Iterable[str] = ("table",),
        *,
        arm: str = "right",
        held: tuple[str, np.ndarray] | None = None,
        workers: int = 1,
    ) -> np.ndarray:
        """Hand-only prefilter: for T_world_tcp (N, 4, 4), does the hand at ``jaw_width`` (m)
        collide with the bodies ``against`` (``"table"``, part names)? No robot, no IK.

        ``held`` = (part, T_tcp_obj (4, 4)) adds a part the hand carries. ``arm`` picks the
        hand's row of the allowed-collision matrix. Returns bool (N,), True = collides; the
        loop runs in C++ with the GIL released, on ``workers`` threads (same answer for any
        ``workers``).
        """
        against = [against] if isinstance(against, str) else list(against)
        return self._scene.check_hand(
            _check_arm(arm), float(jaw_width), T_world_tcp, against, held=held, workers=workers
        )

    def check_hand_pairs(
        self,
        jaw_width_right: float,
        T_right,
        jaw_width_left: float,
        T_left,
        *,
        held: Mapping[str, tuple[str, np.ndarray]] | None = None,
        workers: int = 1,
    ) -> np.ndarray:
        """For each i: does the right hand at T_right[i] collide with the left hand at
        T_left[i] (world, (N, 4, 4) each; jaw widths in m), together with the parts in
        ``held`` ({arm: (part, T_tcp_obj)}; None = the attached parts)? bool (N,)."""
        return self._scene.check_hand_pairs(
            float(jaw_width_right),
            T_right,
            float(jaw_width_left),
            T_left,
            held=self._held(held, None),
            workers=workers,
        )

    # ----------------------------------------------------------------- full-state queries
    def is_valid(self, q12, held=None, *, jaw_width=None) -> bool:
        """Is q12 = [RARM_JOINT0..5, LARM_JOINT0..5] (12,) rad collision-free?

        ``held``: {arm: (part, T_tcp_obj (4, 4))}; None = the parts attached with
        :meth:`attach`; {} = nothing held. ``jaw_width``: m, one value for both hands or
        (right, left); None = the widths of :meth:`set_jaw_width` (initially open).
        """
        self._require_robot()
        return self._scene.is_valid(q12, self._held(held, jaw_width))

    def is_valid_batch(self, Q, held=None, *, jaw_width=None, workers: int = 1) -> np.ndarray:
        """:meth:`is_valid` for each row of Q (N, 12) rad, in C++ with the GIL released:
        bool (N,), True = valid."""
        self._require_robot()
        return self._scene.is_valid_batch(Q, self._held(held, jaw_width), workers=workers)

    def colliding_pairs(self, q12, held=None, *, jaw_width=None) -> list[tuple[str, str]]:
        """Every colliding body pair of q12 (12,) rad, each once, e.g.
        ``[("right_hand", "CHEST_JOINT0_Link")]``; empty when the state is valid."""
        self._require_robot()
        return [tuple(p) for p in self._scene.colliding_pairs(q12, self._held(held, jaw_width))]

    def min_distance(self, q12, held=None, *, jaw_width=None) -> tuple[float, tuple[str, str]]:
        """(distance m, (a, b)): the closest checked pair of q12 (12,) rad; 0 if colliding."""
        self._require_robot()
        c = self._scene.min_distance(q12, self._held(held, jaw_width))
        return c.distance, (c.a, c.b)

    def hands_clear(self, q12, held=None, *, clearance: float, jaw_width=None) -> bool:
        """Whether at q12 (12,) rad every hand and held part keeps at least ``clearance`` m
        from every object it does not hold (the margin the motion planner keeps, see
        ``AssemblyMotionTask.clearance``). Not a validity check: :meth:`is_valid` is."""
        self._require_robot()
        return self._scene.hands_clear(q12, self._held(held, jaw_width), clearance=clearance)

    # ----------------------------------------------------------------- helpers
    def _require_robot(self) -> None:
        if self.robot is None:
            raise _core.InputError("this Scene has no robot: full-state queries need Scene(robot)")

    def _held(self, held, jaw_width) -> _core.HeldParts:
        if isinstance(held, _core.HeldParts):
            return held
        h = _core.HeldParts()
        parts = self._attached if held is None else held
        for arm, value in parts.items():
            _check_arm(arm)
            if value is None:
                continue
            name, T = value
            h.hold(arm, name, T)
        if jaw_width is None:
            widths = (self._jaw_width["right"], self._jaw_width["left"])
        elif np.ndim(jaw_width) == 0:
            widths = (float(jaw_width), float(jaw_width))
        else:
            widths = tuple(float(w) for w in jaw_width)
            if len(widths) != 2:
                raise _core.InputError(
                    f"jaw_width must be one value or (right, left), got {widths}"
                )
        for arm, w in zip(ARMS, widths):
            h.set_jaw_width(arm, w)
        return h

    def __repr__(self) -> str:
        return f"Scene({len(self.body_names())} bodies, hand={self.hand.name!r})"


__all__ = ["Hand", "Scene", "warn_if_unclean"]
