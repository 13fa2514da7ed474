"""The ``dualasm`` command line."""

from __future__ import annotations

import argparse
import contextlib
import json
import sys
import warnings

# 2 is argparse's code for a malformed command line.
EXIT_OK, EXIT_BAD_INPUT, EXIT_INFEASIBLE, EXIT_INTERRUPTED = 0, 3, 4, 130


def unit_arg(text: str) -> float:
    """``--unit``: a unit name (m, cm, mm, inch) or metres per file unit."""
    from .mesh import unit_scale

    try:
        return unit_scale(text)
    except ValueError as e:
        raise argparse.ArgumentTypeError(str(e)) from None


def positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value <= 0:
        raise argparse.ArgumentTypeError(f"expected a positive whole number, got {text!r}")
    return value


@contextlib.contextmanager
def _warnings_as_lines(json_lines: bool):
    """Python warnings as one line each on stderr: ``dualasm: warning: ...`` or, with
    ``--json``, a ``{"event": "warning", ...}`` record, so every line stays JSON."""

    def show(message, category, filename, lineno, file=None, line=None):
        text = " ".join(str(message).split())
        if json_lines:
            record = {"event": "warning", "category": category.__name__, "message": text}
            print(json.dumps(record, sort_keys=True), file=sys.stderr, flush=True)
        else:
            print(f"dualasm: warning: {text}", file=sys.stderr, flush=True)

    with warnings.catch_warnings():
        warnings.showwarning = show
        yield


def _cmd_info(args: argparse.Namespace) -> int:
    import numpy as np

    from .robot import Robot

    if args.urdf is None:
        if args.package_dir:
            from ._core import InputError

            raise InputError("--package-dir needs --urdf (the bundled Nextage has no packages)")
        robot = Robot.nextage()
    else:
        robot = Robot.from_urdf(args.urdf, package_dirs=args.package_dir or ())
    print(f"robot {robot.name}: {len(robot.link_names())} links, base {robot.model.base_link}")
    for arm in ("right", "left"):
        lo, hi = robot.joint_limits(arm)
        print(f"  {arm} arm -> {robot.tcp_link(arm)}")
        for name, a, b in zip(robot.joint_names(arm), lo, hi):
            print(f"    {name:14s} [{np.rad2deg(a):8.2f}, {np.rad2deg(b):8.2f}] deg")
    print(f"reachability (IK for {args.samples} random top-down TCP poses in front of each arm):")
    for arm, ratio in _reachability(robot, args.samples).items():
        print(f"  {arm}: {100 * ratio:.1f} % of the samples reached")
    return EXIT_OK


def _reachability(robot, samples: int) -> dict[str, float]:
    """Fraction of random TCP poses (downward-ish, 0.3-0.5 m in front) each arm reaches."""
    import numpy as np

    rng = np.random.default_rng(0)
    out = {}
    for arm in ("right", "left"):
        side = -1.0 if arm == "right" else 1.0
        T = np.tile(np.eye(4), (samples, 1, 1))
        T[:, :3, 3] = np.column_stack(
            [
                rng.uniform(0.3, 0.5, samples),
                side * rng.uniform(0.0, 0.3, samples),
                rng.uniform(-0.05, 0.25, samples),
            ]
        )
        T[:, :3, :3] = np.diag([1.0, -1.0, -1.0])  # approach straight down
        _, ok = robot.ik_batch(arm, T)
        out[arm] = float(ok.mean())
    return out


def _run_plan(task_path, out_dir, args: argparse.Namespace) -> int:
    """Plan a task file into out_dir; print where the results are, or the funnel."""
    from pathlib import Path

    from .pipeline import Progress, plan
    from .plan import Status
    from .task import load_task

    mode = "json" if args.json else "quiet" if args.quiet else "human"
    progress = Progress(mode)
    task = load_task(task_path)
    out = Path(out_dir or task.output or "dualasm-out")
    # Checked before planning, which can take minutes: fail now, not after it.
    if out_dir:
        what = "-o/--output"
    elif task.output:
        what = f"{task_path}: output"
    else:
        what = "the default output folder"
    _check_output_dir(out, what)
    _check_grasp_db_path(args.grasp_db)
    with contextlib.ExitStack() as stack:
        plots = None
        if not args.no_pictures:  # matplotlib warms up in a child while planning runs
            from .render import PlotWorker

            plots = stack.enter_context(PlotWorker())
        result = plan(task, grasp_db=args.grasp_db, progress=progress)
        written = result.save(out, pictures=plots or False)  # drawn from result.world
    ok = result.status == Status.success
    if mode == "json":
        files = {k: str(v) for k, v in written.items()}
        record = {"event": "result", "status": result.status.label, "message": result.message}
        progress.record({**record, "files": files})
    elif mode == "human":
        if ok:
            traj = result.trajectory
            print(f"planned: trajectory {traj.times[-1]:.2f} s, {len(traj.segments)} segments")
        else:
            print(f"{result.status.label}: {result.message}")
            print(_funnel_text(result))
        for name, path in sorted(written.items()):
            print(f"  {name:<16} {path}")
    return EXIT_OK if ok else EXIT_INFEASIBLE


def _check_output_dir(out, what: str) -> None:
    """Raise :class:`InputError` naming ``what`` (e.g. ``-o/--output``) unless ``out`` is a
    folder this process can write into, or can create: not a file or device, not under a
    file, no name component longer than the file system allows, in a writable place."""
    import errno
    import os
    import stat
    from pathlib import Path

    from ._core import InputError

    def fail(why: str):
        raise InputError(
            f"{what} {str(out)!r}: {why}; expected a folder for plan.json, trajectory.csv "
            "and the pictures"
        )

    text = os.fspath(out)
    if "\x00" in text:
        fail("the path contains a NUL byte")
    target = Path(text).absolute()
    probe = target  # the nearest path that exists: out itself or an ancestor
    while True:
        try:
            st = os.stat(probe)
            break
        except (FileNotFoundError, NotADirectoryError):
            probe = probe.parent
        except OSError as e:
            if e.errno != errno.ENAMETOOLONG:  # that one is reported below, by name
                fail(f"cannot examine {probe} ({e.strerror})")
            probe = probe.parent
    folder = probe if stat.S_ISDIR(st.st_mode) else probe.parent
    try:
        name_max = os.pathconf(folder, "PC_NAME_MAX")
    except (OSError, ValueError):
        name_max = 255
    for part in target.parts:
        size = len(os.fsencode(part))
        if size > name_max:
            fail(
                f"the name {part[:24]!r}... is {size} bytes long; names on this file system "
                f"have at most {name_max}"
            )
    kinds = ((stat.S_ISREG, "a file"), (stat.S_ISCHR, "a character device"),
             (stat.S_ISBLK, "a block device"), (stat.S_ISFIFO, "a FIFO"),
             (stat.S_ISSOCK, "a socket"))  # fmt: skip
    if not stat.S_ISDIR(st.st_mode):
        kind = next((k for test, k in kinds if test(st.st_mode)), "not a folder")
        if probe == target:
            fail(f"it is {kind}, not a folder")
        fail(f"{probe} is {kind}, not a folder, so nothing can be created under it")
    if not os.access(probe, os.W_OK | os.X_OK):
        if probe == target:
            fail("the folder is not writable")
        fail(f"it cannot be created: the folder {probe} is not writable")


def _check_grasp_db_path(path) -> None:
    """The grasp DB (``--grasp-db`` or the default) must be usable before any work: a file
    that is regular or absent (a FIFO or device would hang or fail only after the task's
    meshes are loaded), or a PostgreSQL URL that connects to a dualasm (or empty) DB."""
    from .grasps.db import GraspDBError, check_location

    try:
        check_location(path)
    except GraspDBError as e:
        if path is None:
            raise
        raise GraspDBError(f"--grasp-db: {e}") from None


def _funnel_text(result) -> str:
    lines = ["funnel (candidates surviving each stage, and why the others did not):"]
    for stage in result.funnel:
        top = stage.top_reasons(3)
        rejected = sum(int(v) for v in stage.reasons.values())
        why = ", ".join(f"{p:.0f} % {k}" for k, _, p in top)
        if len(stage.reasons) > len(top):
            why += ", ..."
        line = f"  {stage.stage:<28} {stage.count:>8}"
        lines.append(line + (f"   {rejected:,} rejected — {why}" if why else ""))
    return "\n".join(lines)


def _cmd_plan(args: argparse.Namespace) -> int:
    return _run_plan(args.task, args.output, args)


def _cmd_demo(args: argparse.Namespace) -> int:
    from .task import bundled_tasks

    tasks = bundled_tasks()
    if args.task not in tasks:
        from ._core import InputError

        raise InputError(f"no bundled task {args.task!r}; known: {', '.join(tasks)}")
    default = "dualasm-demo" if args.task == "peg_hole" else f"dualasm-demo/{args.task}"
    out = args.output or default
    if not args.quiet and not args.json:
        print(f"dualasm demo: bundled task '{args.task}' ({tasks[args.task]}) -> {out}/")
    return _run_plan(tasks[args.task], out, args)


def _add_plan_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("-o", "--output", help="output folder (plan.json, trajectory.csv, pictures)")
    p.add_argument("--quiet", action="store_true", help="no progress display")
    p.add_argument("--json", action="store_true", help="machine-readable JSON lines on stderr")
    p.add_argument("--grasp-db", help="grasp database: a file or a postgresql:// URL (default: "
                   "$DUALASM_GRASP_DB or the user cache)")  # fmt: skip
    p.add_argument("--no-pictures", action="store_true", help="skip the PNG pictures")


def _cmd_batch(args: argparse.Namespace) -> int:
    from .batch import collect_tasks, print_progress, run_batch, summary_text

    _check_grasp_db_path(args.grasp_db)
    tasks = collect_tasks(args.inputs)  # every task validated before any work starts
    print(f"batch: {len(tasks)} tasks -> {args.output}/", file=sys.stderr)

    def report(record: dict) -> None:
        if args.json:
            print(json.dumps(record, sort_keys=True), file=sys.stderr, flush=True)
        else:
            print_progress(record)

    rows = run_batch(args.inputs, args.output, workers=args.workers, pictures=args.pictures,
                     grasp_db=args.grasp_db, progress=report, ray=args.ray,
                     results=args.results)  # fmt: skip
    print(summary_text(rows))
    return EXIT_OK if all(r["status"] == "success" for r in rows) else EXIT_INFEASIBLE


def _cmd_export(args: argparse.Namespace) -> int:
    from pathlib import Path

    from .export import export_plan
    from .plan import Plan

    plan = Plan.load(args.plan)
    folder = Path(args.plan) if Path(args.plan).is_dir() else Path(args.plan).parent
    out = Path(args.output) if args.output else folder / args.format
    for name, path in export_plan(plan, out, args.format).items():
        print(f"  {name:<16} {path}")
    return EXIT_OK


def _cmd_cmake_dir(args: argparse.Namespace) -> int:
    from ._paths import cmake_dir

    print(cmake_dir())
    return EXIT_OK


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="dualasm", description="Dual-arm assembly planner.")
    sub = p.add_subparsers(dest="command")
    info = sub.add_parser("info", help="print the robot, its arm chains and a reachability summary")
    info.add_argument("--urdf", help="a URDF instead of the bundled Nextage")
    info.add_argument(
        "--package-dir",
        action="append",
        metavar="DIR",
        help="a folder holding the ROS packages that package:// URIs name (repeatable); "
        "a folder named after the package or one containing it",
    )
    info.add_argument(
        "--samples", type=positive_int, default=500, help="poses per arm (default 500)"
    )
    info.set_defaults(func=_cmd_info)
    pl = sub.add_parser("plan", help="plan a task file end to end into an output folder")
    pl.add_argument("task", help="task file (TOML; see docs/task-file.md)")
    _add_plan_options(pl)
    pl.set_defaults(func=_cmd_plan)
    demo = sub.add_parser("demo", help="plan a bundled sample task (default: peg_hole)")
    demo.add_argument(
        "--task",
        default="peg_hole",
        help="peg_hole (default), bracket_block, hex_nut, key_slot, fine_pin, cap_post, "
        "gear_shaft or flat_block (the folders of meshes/parts/)",
    )
    _add_plan_options(demo)
    demo.set_defaults(func=_cmd_demo)
    ba = sub.add_parser(
        "batch", help="plan many tasks (files, folders, sweeps) on worker processes, resumable"
    )
    ba.add_argument("inputs", nargs="+", help="task files, folders of them, or sweep files")
    ba.add_argument("-o", "--output", required=True, help="the batch's folder (results, plans)")
    ba.add_argument("--workers", type=positive_int, default=None,
                    help="worker processes (default: the core count)")  # fmt: skip
    ba.add_argument("--pictures", action="store_true", help="draw each plan's PNGs too")
    ba.add_argument("--grasp-db", help="the grasp database shared by the workers: a file, or "
                    "postgresql://user@host:port/db (default: $DUALASM_GRASP_DB or the user "
                    "cache)")  # fmt: skip
    ba.add_argument("--results", metavar="LOCATION", help="the results table: OUT/results.sqlite "
                    "(default) or a postgresql:// URL")  # fmt: skip
    ba.add_argument(
        "--ray", metavar="ADDRESS", help="run on a Ray cluster (host:port); 'auto': a local Ray"
    )
    ba.add_argument("--json", action="store_true", help="progress as JSON lines")
    ba.set_defaults(func=_cmd_batch)
    ex = sub.add_parser(
        "export", help="write a plan's trajectories for a robot controller (ROS JointTrajectory)"
    )
    ex.add_argument("plan", help="plan.json, or the folder holding it")
    ex.add_argument("--format", default="ros", choices=["ros"], help="ros (default): ROS 2 YAML")
    ex.add_argument("-o", "--output", help="folder for the files (default: <plan folder>/ros)")
    ex.set_defaults(func=_cmd_export)
    cm = sub.add_parser("cmake-dir", help="print the folder of dualasmConfig.cmake")
    cm.set_defaults(func=_cmd_cmake_dir)
    from .grasps.cli import add_grasps_commands

    add_grasps_commands(sub)
    add_view_command(sub)
    return p


def _cmd_view(args: argparse.Namespace) -> int:
    from .viewer import DEFAULT_PORT, check_address, serve

    port = DEFAULT_PORT if args.port is None else args.port
    check_address(args.host, port, host_name="--host", port_name="--port")
    serve(args.plan, port=port, open_browser=args.open, host=args.host)
    return EXIT_OK


def add_view_command(subparsers) -> argparse.ArgumentParser:
    """Register ``dualasm view PLAN [--port N] [--host H] [--open]`` on an argparse
    subparsers object. The viewer (viser, numpy, the core) loads only when it runs, so that
    ``dualasm --help`` stays fast."""
    p = subparsers.add_parser(
        "view",
        help="replay a plan in the browser (viser, on localhost)",
        description="Serve a browser viewer of OUT/plan.json: robot, hands, parts, table and "
        "the chosen grasps, with a timeline (play, pause, scrub).",
    )
    p.add_argument("plan", help="plan.json written by `dualasm plan` (or its folder)")
    p.add_argument("--port", type=int, default=None, help="port (default 8080)")
    p.add_argument("--host", default="127.0.0.1", help="address to listen on (default 127.0.0.1)")
    p.add_argument("--open", action="store_true", help="open the page in the default browser")
    p.set_defaults(func=_cmd_view)
    return p


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        args = parser.parse_args(["info"])
    from ._core import InputError

    json_lines = bool(getattr(args, "json", False))
    with _warnings_as_lines(json_lines):
        try:
            return args.func(args)
        except InputError as e:
            _report(json_lines, "error", f"dualasm: error: {e}", message=str(e))
            return EXIT_BAD_INPUT
        except KeyboardInterrupt:
            _report(json_lines, "interrupted", "dualasm: interrupted")
            return EXIT_INTERRUPTED


def _report(json_lines: bool, event: str, text: str, **fields) -> None:
    if json_lines:
        print(json.dumps({"event": event, **fields}, sort_keys=True), file=sys.stderr, flush=True)
    else:
        print(text, file=sys.stderr)


if __name__ == "__main__":
    sys.exit(main())
