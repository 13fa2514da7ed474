"""The plan pictures drawn from the scene: assembly.png and keyframes.png, and
:func:`save_plan_pictures`, which writes all four."""

from __future__ import annotations

from os import PathLike
from pathlib import Path

import numpy as np

from .._core import InputError
from .backends import render_model
from .camera import Camera, _unit, front_left_camera
from .plots import PlotWorker, funnel_figure, joint_limits, joints_figure, save_figure
from .scene_model import ARMS, COLOR_TABLE, HAND_OPEN, SceneModel, part_meshes


class PlanRenderer:
    """Draws one plan: builds the scene once, then renders states of it."""

    def __init__(self, plan, robot=None, *, backend: str | None = None, world=None,
                 geometry: str = "visual"):  # fmt: skip
        """``world``: the :class:`dualasm.World` the plan was made in (robot, hand and part
        meshes already loaded); without it they are read from what the plan records.
        ``geometry``: the robot's ``"visual"`` shapes where the URDF has them (default) or its
        ``"collision"`` geometry (see :func:`dualasm.render.link_shapes`)."""
        self.plan = plan
        self.robot = robot or (world.robot if world is not None else plan.make_robot())
        self.parts = part_meshes(plan, None if world is None else world.meshes)
        self.model = SceneModel(self.robot, self.parts, plan.table, hand_file=plan.hand_file,
                                hand=None if world is None else world.hand,
                                geometry=geometry)  # fmt: skip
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
        from .._canvas import Page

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
        from .._canvas import Page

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


def save_plan_pictures(plan, out_dir: str | PathLike, *, robot=None, backend=None,
                       plots: PlotWorker | None = None, parallel: bool = True,
                       world=None, geometry: str = "visual") -> dict[str, Path]:  # fmt: skip
    """Write assembly.png, keyframes.png and joints.png (those two only with a
    trajectory) and funnel.png into ``out_dir``. Returns picture name → path.
    ``world``: the :class:`dualasm.World` planning loaded (robot, hand, part meshes), so no
    file is read again; without it (and ``robot``) they are rebuilt from the plan.
    ``geometry``: draw the robot's URDF ``"visual"`` shapes where it has them (default) or its
    ``"collision"`` geometry (:func:`dualasm.render.link_shapes`).

    The two matplotlib plots are drawn by ``plots`` (a :class:`PlotWorker` started before
    planning, as the CLI does) or, with ``parallel``, by one started now, while this
    process renders the scene pictures; ``parallel=False`` draws everything here."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    robot = robot or (world.robot if world is not None else plan.make_robot())
    worker = plots or PlotWorker(enabled=parallel)
    worker.submit(plan, joint_limits(robot), out)
    r = PlanRenderer(plan, robot, backend=backend, world=world, geometry=geometry)
    written = {"assembly.png": save_figure(r.assembly_figure(), out / "assembly.png")}
    written["funnel.png"] = save_figure(funnel_figure(plan), out / "funnel.png")
    if plan.trajectory is not None and plan.trajectory.segments:
        written["keyframes.png"] = save_figure(r.keyframes_figure(), out / "keyframes.png")
    written.update(worker.result())
    return written
