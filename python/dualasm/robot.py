"""The robot: model, forward kinematics and inverse kinematics for both arms."""

from __future__ import annotations

import functools
import os
import warnings
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from os import PathLike

import numpy as np

from . import _checks, _core
from ._paths import data_dir

ARMS = ("right", "left")


def read_srdf(path: str | PathLike, model: _core.RobotModel) -> _core.Srdf:
    """The SRDF at ``path`` read by the C++ reader (:func:`_core.read_srdf_file`) and checked
    against ``model``: its disabled link pairs and group states. Raises
    :class:`dualasm.SrdfError` (a :class:`dualasm.UrdfError`) naming the file and element on
    malformed XML or a link or joint the URDF lacks."""
    try:
        return _core.read_srdf_file(os.fsdecode(os.fspath(path)), model)
    except UnicodeDecodeError as e:  # the message quotes text that is not UTF-8 (see from_urdf)
        raise _core.SrdfError(e.object.decode("utf-8", "backslashreplace")) from None


def tcp_offsets(tcp, what: str = "tcp") -> np.ndarray | None:
    """``tcp`` as T_tip_tcp (2, 4, 4) [right, left], or None: one (4, 4) offset for both arms,
    a pair / (2, 4, 4) array, or a mapping {"right": T, "left": T}. The C++ model checks that
    each is a finite rigid transform (:class:`dualasm.InputError` naming ``tcp``)."""
    if tcp is None:
        return None
    if isinstance(tcp, Mapping):
        if set(tcp) != set(ARMS):
            raise _core.InputError(
                f"{what} as a mapping needs exactly the keys 'right' and 'left', got "
                f"{sorted(map(str, tcp))}"
            )
        tcp = [tcp["right"], tcp["left"]]
    try:
        T = np.asarray(tcp, dtype=float)
    except (TypeError, ValueError):
        raise _core.InputError(
            f"{what}: expected a (4, 4) transform or a (right, left) pair of them"
        ) from None
    if T.shape == (4, 4):
        T = np.stack([T, T])
    if T.shape != (2, 4, 4):
        raise _core.InputError(
            f"{what} has shape {T.shape}, expected (4, 4) for both arms or (2, 4, 4) "
            "[right, left]: T_tip_tcp, m"
        )
    return T


class VisualMeshWarning(UserWarning):
    """A link's URDF visual mesh could not be drawn (file not found, unreadable, no
    triangles): pictures and the viewer draw that link's collision geometry instead."""


@dataclass(frozen=True)
class VisualGeometry:
    """One drawn shape of a link, from its URDF ``<visual>`` (never collision-checked).

    ``mesh`` is in the geometry frame, m: the mesh file scaled by its ``scale``, or the box,
    cylinder or sphere tessellated. The shape is at ``T_world_link @ T_link_geom`` (4, 4).
    ``rgba``: the ``<material>`` colour (4 floats in 0..1), or None when the URDF gives none.
    """

    link: str
    T_link_geom: np.ndarray
    kind: str  # "box", "cylinder", "sphere" or "mesh"
    mesh: _core.TriangleMesh
    rgba: tuple[float, float, float, float] | None = None
    name: str = ""
    material: str = ""
    mesh_path: str = ""  # resolved file (kind "mesh"), "" otherwise


@functools.lru_cache(maxsize=256)
def _visual_file_mesh(path: str, mtime_ns: int, scale: tuple[float, float, float]):
    """The mesh file at ``path`` (assimp) × ``scale`` (3,), cached per file version: a picture
    set and the viewer read each visual mesh once per process."""
    mesh = _core.load_mesh(path)
    faces = mesh.faces
    if np.prod(scale) < 0:  # a mirroring scale turns the triangles inside out
        faces = faces[:, ::-1]
    return _core.TriangleMesh(mesh.vertices * np.asarray(scale, float), faces)


def _visual_mesh(link: str, geom: dict) -> _core.TriangleMesh:
    """The TriangleMesh (geometry frame, m) of one ``link_visual`` entry; raises MeshError
    (naming the link) when its file is unresolved or unreadable."""
    if geom["kind"] != "mesh":
        from .render.scene_model import _primitive_mesh

        return _primitive_mesh(geom)
    if geom["mesh_error"]:
        raise _core.MeshError(geom["mesh_error"])
    path = geom["mesh_path"]
    try:
        return _visual_file_mesh(path, os.stat(path).st_mtime_ns, tuple(geom["mesh_scale"]))
    except (OSError, _core.InputError) as e:
        raise _core.MeshError(f'link "{link}" <visual> mesh "{geom["mesh_uri"]}": {e}') from None


def _check_arm(arm: str) -> str:
    if arm not in ARMS:
        raise _core.InputError(f'arm must be "right" or "left", got {arm!r}')
    return arm


class Robot:
    """A dual-arm robot: an immutable :class:`_core.RobotModel` plus one IK solver per arm.

    Build it with :meth:`nextage` (the bundled Nextage Open with Robotiq 2F-85 hands) or
    :meth:`from_urdf`. The world frame is the base link (``WAIST`` for Nextage).
    """

    def __init__(
        self,
        model: _core.RobotModel,
        *,
        initial_pose=None,
        ik_table_size: int = 20000,
        disabled_collisions: Iterable[tuple[str, str]] = (),
        srdf: _core.Srdf | None = None,
    ):
        self.model = model
        #: The SRDF read with the robot (:func:`read_srdf`), or None.
        self.srdf = srdf
        #: Link pairs never checked against each other (from an SRDF), e.g. pairs whose
        #: collision primitives overlap in every configuration.
        self.disabled_collisions = [tuple(p) for p in disabled_collisions]
        self._ik_table_size = int(ik_table_size)
        self._ik: dict[str, _core.IkSolver] = {}
        q0 = np.zeros(12) if initial_pose is None else np.asarray(initial_pose, dtype=float)
        self.initial_pose = self._q12(q0, "initial_pose")

    # ----------------------------------------------------------------- construction
    @classmethod
    def nextage(
        cls,
        *,
        chest: float = 0.0,
        head: tuple[float, float] = (0.0, 0.0),
        initial_pose=None,
        tcp=None,
    ) -> Robot:
        """The bundled Nextage Open with a Robotiq 2F-85 on each wrist.

        ``chest`` (rad) holds CHEST_JOINT0, ``head`` (rad) holds HEAD_JOINT0/1.
        ``initial_pose`` (12,) rad or the name of a group state of
        ``urdf/nextage_open_2f85.srdf`` defaults to its factory pose, the group state
        "initial". ``tcp``: an extra offset T_tip_tcp (m) from RARM_TCP / LARM_TCP (see
        :meth:`from_urdf`), for a hand of another length.
        """
        path = data_dir() / "urdf" / "nextage_open_2f85.urdf"
        model = _core.RobotModel.from_urdf_file(
            str(path),
            held_joints={"CHEST_JOINT0": chest, "HEAD_JOINT0": head[0], "HEAD_JOINT1": head[1]},
            T_tip_tcp=tcp_offsets(tcp),
        )
        srdf = read_srdf(path.with_suffix(".srdf"), model)
        return cls._with_srdf(model, srdf, initial_pose)

    @classmethod
    def from_urdf(
        cls,
        path: str | PathLike,
        *,
        package_dirs: Iterable[str | PathLike] = (),
        base_link: str = "WAIST",
        tip_links: tuple[str, str] = ("RARM_TCP", "LARM_TCP"),
        held_joints: Mapping[str, float] | None = None,
        initial_pose=None,
        srdf: str | PathLike | None = None,
        tcp=None,
    ) -> Robot:
        """Load any dual-arm URDF.

        ``tip_links`` = (right, left) links the arms end at: the TCPs themselves, or links
        (e.g. the wrist flanges) the TCP is fixed to by ``tcp``; ``package_dirs`` resolve
        ``package://`` mesh URIs; ``held_joints`` fixes non-arm joints (rad or m). Raises
        :class:`dualasm.UrdfError` naming the file and element on malformed input.
        ``tcp``: T_tip_tcp, the fixed offset (m) from each tip link to its TCP (DESIGN's hand
        frame: origin between the pads, +z approach, ±y closing), in the tip's own frame: one
        (4, 4) for both arms, a (right, left) pair or {"right": T, "left": T}; None = the tips
        are the TCPs. The model then ends each arm at a TCP link ``<tip>_tcp``
        (:meth:`tcp_link`) that FK, IK, the collision scene's hands and the planners use. An
        offset that is not a finite rigid transform is a :class:`dualasm.InputError` naming
        ``tcp``.
        ``srdf``: an SRDF whose ``<disable_collisions link1= link2=/>`` pairs the collision
        scene skips (:class:`dualasm.SrdfError` naming the file and link when it names a link
        the URDF lacks); ``initial_pose`` (12,) rad, or the name of one of its group states,
        defaults to its group state "initial", else to the URDF's zero configuration
        (``_core.initial_pose``); see :meth:`resolve_q12`. A URDF path that is a directory or
        not a regular file, or a path holding a NUL byte, is a :class:`dualasm.UrdfError` too.
        """
        from .mesh import check_file_path

        path = check_file_path(path, "URDF file", _core.UrdfError)
        package_dirs = [os.fsdecode(os.fspath(p)) for p in package_dirs]
        for i, folder in enumerate(package_dirs):
            if "\x00" in folder:
                raise _core.UrdfError(f"package_dirs[{i}] {folder!r}: the path contains a NUL byte")
        if srdf is not None:
            srdf = check_file_path(srdf, "SRDF file", _core.UrdfError)
        try:
            model = _core.RobotModel.from_urdf_file(
                path,
                base_link=base_link,
                tip_links=tuple(tip_links),
                package_dirs=package_dirs,
                held_joints=dict(held_joints or {}),
                T_tip_tcp=tcp_offsets(tcp),
            )
        except UnicodeDecodeError as e:
            # The core's UrdfError quotes the offending text, which pybind11 cannot turn into
            # a str when the file is not UTF-8: the same error, the bytes escaped.
            raise _core.UrdfError(e.object.decode("utf-8", "backslashreplace")) from None
        return cls._with_srdf(
            model, read_srdf(srdf, model) if srdf is not None else None, initial_pose
        )

    @classmethod
    def _with_srdf(cls, model, srdf: _core.Srdf | None, initial_pose) -> Robot:
        """The robot of ``model`` with the SRDF's disabled pairs; ``initial_pose`` None means
        the C++ default (the SRDF's "initial" group state, else zeros); a name or 12 angles
        are checked by :meth:`resolve_q12`."""
        disabled = [] if srdf is None else [(d.link1, d.link2) for d in srdf.disabled_collisions]
        robot = cls(model, disabled_collisions=disabled, srdf=srdf)
        robot.initial_pose = (
            np.asarray(_core.initial_pose(model, srdf), dtype=float)
            if initial_pose is None
            else robot.resolve_q12(initial_pose, "initial_pose")
        )
        return robot

    # ----------------------------------------------------------------- description
    @property
    def name(self) -> str:
        return self.model.name

    def joint_names(self, arm: str) -> list[str]:
        """The arm's 6 joint names in chain order."""
        return self.model.joint_names(_check_arm(arm))

    def joint_limits(self, arm: str) -> tuple[np.ndarray, np.ndarray]:
        """(lower (6,), upper (6,)) in rad."""
        return self.model.joint_limits(_check_arm(arm))

    def velocity_limits(self, arm: str) -> np.ndarray:
        """(6,) rad/s."""
        return self.model.velocity_limits(_check_arm(arm))

    def tip_link(self, arm: str) -> str:
        """The link the arm ends at in the URDF: its TCP, or what :meth:`T_tip_tcp` starts
        from."""
        return self.model.tip_link(_check_arm(arm))

    def tcp_link(self, arm: str) -> str:
        """The link whose frame is the arm's TCP: :meth:`tip_link`, or the ``<tip>_tcp`` link
        the model added at the ``tcp`` offset below it."""
        return self.model.tcp_link(_check_arm(arm))

    def T_tip_tcp(self, arm: str) -> np.ndarray:
        """(4, 4), m: the fixed offset from :meth:`tip_link` to :meth:`tcp_link` (identity
        when the tip is the TCP)."""
        return self.model.T_tip_tcp(_check_arm(arm))

    def link_names(self) -> list[str]:
        return self.model.link_names()

    def visual_geometry(self, link: str | None = None) -> list[VisualGeometry]:
        """The URDF ``<visual>`` shapes of ``link`` (default: of every link, parents first),
        meshes loaded (assimp: COLLADA, STL, OBJ, ...) and scaled, m; see
        :class:`VisualGeometry`. A link is returned with all its visuals or none: when one of
        its visual meshes cannot be read (file not found, unreadable, no triangles), the link
        is left out with a :class:`VisualMeshWarning` naming the file, link and reason, and
        drawings show its collision geometry. Malformed ``<visual>`` XML never gets here: the
        URDF loader rejects it (:class:`dualasm.UrdfError`)."""
        links = self.link_names() if link is None else [link]
        out: list[VisualGeometry] = []
        for name in links:
            try:
                shapes = [
                    VisualGeometry(
                        link=name,
                        T_link_geom=np.asarray(g["T_link_geom"], float),
                        kind=g["kind"],
                        mesh=_visual_mesh(name, g),
                        rgba=None if g["rgba"] is None else tuple(map(float, g["rgba"])),
                        name=g["name"],
                        material=g["material"],
                        mesh_path=g["mesh_path"],
                    )
                    for g in self.model.link_visual(name)
                ]
            except _core.MeshError as e:
                warnings.warn(
                    f"{e}; link {name!r} is drawn with its collision geometry",
                    VisualMeshWarning,
                    stacklevel=2,
                )
                continue
            out += shapes
        return out

    # ----------------------------------------------------------------- kinematics
    def fk(self, arm: str, q) -> np.ndarray:
        """T_world_tcp (4, 4) for the arm's joint values q (6,), rad."""
        return self.model.fk(_check_arm(arm), q)

    def link_pose(self, link: str, q12) -> np.ndarray:
        """T_world_link (4, 4) for q12 = [RARM_JOINT0..5, LARM_JOINT0..5] (12,), rad."""
        return self.model.link_pose(link, q12)

    def link_poses(self, q12) -> np.ndarray:
        """T_world_link (L, 4, 4) of every link, in :meth:`link_names` order."""
        return self.model.link_poses(q12)

    def ik_solver(self, arm: str) -> _core.IkSolver:
        """The arm's IK solver (built on first use: a 20k-entry seed table, ~40 ms)."""
        arm = _check_arm(arm)
        if arm not in self._ik:
            self._ik[arm] = _core.IkSolver(self.model, arm, table_size=self._ik_table_size)
        return self._ik[arm]

    def ik(
        self,
        arm: str,
        T_world_tcp,
        q_seed=None,
        *,
        termination: _core.Termination | None = None,
        max_attempts: int = 64,
        seed: int = 0,
    ):
        """Joint values (6,) rad reaching T_world_tcp (4, 4), or None.

        ``q_seed`` (6,) is tried first (default: the arm's part of ``initial_pose``), so
        nearby solutions are preferred; then seed-table entries and random restarts, up to
        ``max_attempts`` starts in all. The budget is work, not time, so the answer depends on
        ``seed`` alone, on a busy machine too. ``termination`` (a time cap, a cancel flag)
        ends the search early with None.
        """
        if q_seed is None:
            q_seed = self.arm_q(arm, self.initial_pose)
        return self.ik_solver(arm).solve(
            T_world_tcp,
            q_seed=q_seed,
            termination=termination,
            max_attempts=max_attempts,
            seed=_checks.seed(seed),
        )

    def ik_batch(
        self,
        arm: str,
        T_world_tcp,
        q_seed=None,
        *,
        termination: _core.Termination | None = None,
        max_attempts: int = 64,
        seed: int = 0,
        workers: int = 1,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Solve (N, 4, 4) targets in one C++ call with the GIL released.

        Returns (Q (N, 6) rad with NaN rows where no solution was found, ok (N,) bool).
        Target i uses ``seed + i`` and at most ``max_attempts`` starts, so the answer depends
        neither on ``workers`` nor on the machine's load; ``termination`` ends it early (the
        targets not yet solved come back failed).
        """
        if q_seed is None:
            q_seed = self.arm_q(arm, self.initial_pose)
        Q, ok, _, _ = self.ik_solver(arm).solve_batch(
            T_world_tcp,
            q_seed=q_seed,
            termination=termination,
            max_attempts=max_attempts,
            seed=_checks.seed(seed),
            workers=workers,
        )
        return Q, ok

    # ----------------------------------------------------------------- helpers
    def resolve_q12(self, pose, what: str = "q12") -> np.ndarray:
        """q12 (12,) rad of ``pose``: 12 angles [RARM_JOINT0..5, LARM_JOINT0..5], or the name
        of a group state of the robot's SRDF. Raises :class:`dualasm.InputError` naming
        ``what`` on a wrong length, a non-finite value, an angle outside its joint limits or
        a name the SRDF lacks (listing the names it has)."""
        if isinstance(pose, str):
            states = [] if self.srdf is None else [g.name for g in self.srdf.group_states]
            state = None if self.srdf is None else self.srdf.group_state(pose)
            if state is None:
                where = "the robot has no SRDF" if self.srdf is None else (
                    f"its group states: {', '.join(states)}" if states
                    else f"{self.srdf.source} has no group states"
                )  # fmt: skip
                raise _core.InputError(
                    f"{what}: {pose!r} is not a group state of the robot's SRDF ({where})"
                )
            try:
                q = _core.group_state_q12(state, self.model, self.srdf.source)
            except _core.SrdfError as e:
                raise _core.InputError(f"{what}: {e}") from None
            return np.asarray(q, dtype=float)
        try:
            q = np.asarray(pose, dtype=float)
        except (TypeError, ValueError):
            raise _core.InputError(
                f"{what}: expected 12 angles (rad) or a group state name, got {pose!r}"
            ) from None
        q = self._q12(q, what)
        for arm, k0 in (("right", 0), ("left", 6)):
            lo, hi = self.joint_limits(arm)
            names = self.joint_names(arm)
            for i in range(6):
                if not lo[i] <= q[k0 + i] <= hi[i]:
                    raise _core.InputError(
                        f"{what}[{k0 + i}]: {names[i]} = {q[k0 + i]:.6g} rad is outside its "
                        f"joint limits [{lo[i]:.6g}, {hi[i]:.6g}]"
                    )
        return q

    def arm_q(self, arm: str, q12) -> np.ndarray:
        """The (6,) slice of q12 that belongs to ``arm``."""
        q12 = self._q12(q12)
        return q12[:6].copy() if _check_arm(arm) == "right" else q12[6:].copy()

    def _q12(self, q12, what: str = "q12") -> np.ndarray:
        q = np.asarray(q12, dtype=float)
        if q.shape != (12,):
            r, l_ = self.model.joint_names("right"), self.model.joint_names("left")
            raise _core.InputError(
                f"{what} has shape {q.shape}, expected (12,): "
                f"[{r[0]}..{r[-1]}, {l_[0]}..{l_[-1]}] in rad"
            )
        if not np.all(np.isfinite(q)):
            raise _core.InputError(f"{what} has non-finite values")
        return q

    def __repr__(self) -> str:
        return f"Robot({self.name!r}, tips={self.tcp_link('right')}/{self.tcp_link('left')})"
