"""The robot: model, forward kinematics and inverse kinematics for both arms."""

from __future__ import annotations

import os
from collections.abc import Iterable, Mapping
from os import PathLike

import numpy as np

from . import _core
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
    def nextage(cls, *, chest: float = 0.0, head: tuple[float, float] = (0.0, 0.0)) -> Robot:
        """The bundled Nextage Open with a Robotiq 2F-85 on each wrist.

        ``chest`` (rad) holds CHEST_JOINT0, ``head`` (rad) holds HEAD_JOINT0/1.
        ``initial_pose`` is the factory initial pose (12,), rad: the group state "initial"
        of ``urdf/nextage_open_2f85.srdf``.
        """
        path = data_dir() / "urdf" / "nextage_open_2f85.urdf"
        model = _core.RobotModel.from_urdf_file(
            str(path),
            held_joints={"CHEST_JOINT0": chest, "HEAD_JOINT0": head[0], "HEAD_JOINT1": head[1]},
        )
        srdf = read_srdf(path.with_suffix(".srdf"), model)
        return cls._with_srdf(model, srdf, None)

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
    ) -> Robot:
        """Load any dual-arm URDF.

        ``tip_links`` = (right, left) TCP links; ``package_dirs`` resolve ``package://``
        mesh URIs; ``held_joints`` fixes non-arm joints (rad or m). Raises
        :class:`dualasm.UrdfError` naming the file and element on malformed input.
        ``srdf``: an SRDF whose ``<disable_collisions link1= link2=/>`` pairs the collision
        scene skips; ``initial_pose`` (12,) rad defaults to its group state "initial", else to
        the URDF's zero configuration (``_core.initial_pose``). A URDF path that is a directory
        or not a regular file, or a path holding a NUL byte, is a :class:`dualasm.UrdfError`
        too.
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
        the C++ default (the SRDF's "initial" group state, else zeros)."""
        q0 = _core.initial_pose(model, srdf) if initial_pose is None else initial_pose
        disabled = [] if srdf is None else [(d.link1, d.link2) for d in srdf.disabled_collisions]
        return cls(model, initial_pose=q0, disabled_collisions=disabled, srdf=srdf)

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
        return self.model.tip_link(_check_arm(arm))

    def link_names(self) -> list[str]:
        return self.model.link_names()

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
            seed=seed,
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
            seed=seed,
            workers=workers,
        )
        return Q, ok

    # ----------------------------------------------------------------- helpers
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
        return f"Robot({self.name!r}, tips={self.tip_link('right')}/{self.tip_link('left')})"
