"""The plots of a plan: joints.png (matplotlib, in a forked :class:`PlotWorker`) and
funnel.png (Pillow)."""

from __future__ import annotations

from os import PathLike
from pathlib import Path

import numpy as np

from .._core import InputError
from .scene_model import ARMS, HAND_OPEN


def _figure(w_in: float, h_in: float, dpi: int = 100):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(w_in, h_in), dpi=dpi, facecolor="white")
    FigureCanvasAgg(fig)
    return fig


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
    each with its count and its most common rejection reasons with their share of the
    rejections ("89 % fingers below the table top at grasp"). The bar length is
    logarithmic when the counts span more than 50×. A :class:`dualasm._canvas.Page`."""
    from .._canvas import Page

    stages = plan.funnel
    counts = [max(int(s.count), 0) for s in stages]
    row, top, label_w, bar_w = 26, 62, 290, 470
    page = Page(1500, top + row * max(len(stages), 1) + 56)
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
        rejected = sum(int(v) for v in stage.reasons.values() if v > 0)
        best = stage.top_reasons(2)
        why = "; ".join(f"{p:.0f} % {k}" for k, _, p in best if k != "rejected")
        if rejected:
            why = f"{rejected:,} rejected" + (f": {why}" if why else "")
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
