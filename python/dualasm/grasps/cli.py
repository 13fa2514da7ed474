"""``dualasm grasps ...``: build, list, show, delete and export stored grasp sets."""

from __future__ import annotations

import argparse
import dataclasses
import sys
import time

from ..cli import EXIT_INFEASIBLE, EXIT_OK, unit_arg

#: Largest planner seed (numpy's and the C++ core's generators take unsigned 64-bit ones).
MAX_SEED = 2**63 - 1


class ProgressBar:
    """A one-line progress bar on a stream (stderr by default); silent when the stream is
    not a terminal or ``quiet``. ``update(done, total, label)`` redraws it."""

    def __init__(self, *, stream=None, quiet: bool = False, width: int = 28):
        self.stream = sys.stderr if stream is None else stream
        self.enabled = not quiet and bool(getattr(self.stream, "isatty", lambda: False)())
        self.width = width
        self.t0 = time.perf_counter()
        self._last = 0

    def update(self, done: float, total: float, label: str) -> None:
        if not self.enabled:
            return
        frac = 0.0 if total <= 0 else min(max(done / total, 0.0), 1.0)
        full = int(round(frac * self.width))
        line = (
            f"[{'#' * full}{'.' * (self.width - full)}] {100 * frac:5.1f}% "
            f"{time.perf_counter() - self.t0:6.1f}s  {label}"
        )[:120]
        self.stream.write("\r" + line + " " * max(0, self._last - len(line)))
        self.stream.flush()
        self._last = len(line)

    def close(self) -> None:
        if self.enabled and self._last:
            self.stream.write("\r" + " " * self._last + "\r")
            self.stream.flush()
            self._last = 0


def _settings(args: argparse.Namespace):
    from .._core import InputError
    from .planner import GraspPlannerSettings

    values = {}
    fields = {f.name: f for f in dataclasses.fields(GraspPlannerSettings)}
    for item in args.set or []:
        key, sep, raw = item.partition("=")
        if not sep or key not in fields:
            raise InputError(
                f"--set expects NAME=VALUE with NAME one of {sorted(fields)}, got {item!r}"
            )
        kind = type(fields[key].default)
        try:
            values[key] = kind(raw)
        except ValueError:
            raise InputError(f"--set {key}: expected a {kind.__name__}, got {raw!r}") from None
    if args.seed is not None:
        values["seed"] = args.seed
    seed = values.get("seed", 0)
    if not 0 <= seed <= MAX_SEED:
        option = "--seed" if args.seed is not None else "--set seed"
        raise InputError(f"{option} {seed}: expected a whole number in 0..{MAX_SEED}")
    return GraspPlannerSettings(**values)


def _hand(args: argparse.Namespace):
    from ..hand import Hand

    return Hand.robotiq_2f85() if args.hand is None else Hand.from_json(args.hand)


def _cmd_build(args: argparse.Namespace) -> int:
    from ..mesh import check_file_path
    from .db import GraspDB
    from .planner import STAGES

    settings, hand = _settings(args), _hand(args)
    for path in args.parts:  # a folder or FIFO is not "not found", and is found now
        check_file_path(path, "PART")
    steps = len(STAGES) + 1  # + store
    bar = ProgressBar(quiet=args.quiet)
    infeasible = 0
    with GraspDB(args.db) as db:
        for i, path in enumerate(args.parts):
            label = str(path)

            def progress(stage: str, frac: float, i=i, label=label) -> None:
                k = STAGES.index(stage) + 1  # the stage that runs next
                running = STAGES[k] if k < len(STAGES) else "store"
                total = len(args.parts) * steps
                bar.update(i * steps + frac * len(STAGES), total, f"{label}: {running}")

            bar.update(i * steps, len(args.parts) * steps, f"{label}: load")
            t0 = time.perf_counter()
            gs = db.get_or_plan(
                path,
                hand=hand,
                settings=settings,
                unit=args.unit,
                force=args.force,
                workers=args.workers,
                progress=progress,
            )
            bar.update((i + 1) * steps, len(args.parts) * steps, f"{label}: stored")
            dt = time.perf_counter() - t0
            bar.close()
            how = "from the DB" if gs.cached else "planned"
            print(
                f"{gs.part_name}: {len(gs)} grasps, {gs.status.value} ({how}, set "
                f"{gs.set_id}, {dt:.2f} s)"
            )
            if len(gs) == 0:
                infeasible += 1
                print(f"  {gs.message}")
    bar.close()
    return EXIT_INFEASIBLE if infeasible else EXIT_OK


def _cmd_list(args: argparse.Namespace) -> int:
    from .db import GraspDB

    with GraspDB(args.db) as db:
        rows = db.list()
        print(f"{db.path}: {len(rows)} grasp sets")
    if rows:
        print(
            f"{'id':>4}  {'part':16s} {'grasps':>6}  {'status':12s} {'hand':14s} "
            f"{'mesh':10s} {'settings':10s} created"
        )
    for r in rows:
        when = time.strftime("%Y-%m-%d %H:%M:%S", time.localtime(r.created_at))
        print(
            f"{r.set_id:>4}  {r.part_name[:16]:16s} {r.n_grasps:>6}  {r.status:12s} "
            f"{r.hand_name[:14]:14s} {r.mesh_sha256[:10]} {r.settings_sha256[:10]} {when}"
        )
    return EXIT_OK


def _cmd_show(args: argparse.Namespace) -> int:
    from pathlib import Path

    from .._core import InputError
    from ..mesh import check_file_path
    from .db import GraspDB
    from .part import load_part
    from .render import render_grasps

    settings, hand = _settings(args), _hand(args)
    with GraspDB(args.db) as db:
        source = Path(args.part)
        if source.exists():
            check_file_path(source, "PART")
        else:
            found = db.find_part(args.part)
            if found is None:
                known = sorted({r.part_name for r in db.list()})
                raise InputError(
                    f"{args.part}: neither a mesh file nor a part name in {db.path} "
                    f"(parts: {known})"
                )
            path, args.unit = found
            if not path or not Path(path).is_file():
                raise InputError(
                    f"part {args.part!r}: its mesh file {path!r} is gone; pass the mesh path"
                )
            source = Path(path)
        part = load_part(source, unit=args.unit)
        output = _show_output(args.output, part.name)
        gs = db.get_or_plan(part, hand=hand, settings=settings, force=args.force)
    out = render_grasps(part, gs, output, hand=hand, n=args.n)
    print(f"{gs.part_name}: {len(gs)} grasps; best {min(args.n, len(gs))} drawn in {out}")
    if len(gs) == 0:
        print(f"  {gs.message}")
        return EXIT_INFEASIBLE
    return EXIT_OK


def _show_output(output: str, part_name: str):
    """Where ``grasps show -o OUTPUT`` writes: OUTPUT/<part>.png for an existing folder,
    OUTPUT.png for a name without a suffix (what matplotlib would write), else OUTPUT,
    which must end in .png. Checked before planning."""
    from pathlib import Path

    from .._core import InputError

    path = Path(output)
    if path.is_dir():
        return path / f"{part_name}.png"
    if path.exists() and not path.is_file():
        raise InputError(f"-o {output!r}: exists and is not a file or a folder")
    if path.suffix == "":
        return path.with_name(path.name + ".png")
    if path.suffix.lower() != ".png":
        raise InputError(
            f"-o {output!r}: expected a .png file or an existing folder, got a {path.suffix!r} file"
        )
    return path


def _cmd_delete(args: argparse.Namespace) -> int:
    from .db import GraspDB

    with GraspDB(args.db) as db:
        n = db.delete(set_id=args.id, part=args.part, mesh_sha256=args.mesh)
    print(f"deleted {n} grasp set{'s' if n != 1 else ''}")
    return EXIT_OK


def _cmd_export(args: argparse.Namespace) -> int:
    from .db import GraspDB

    with GraspDB(args.db) as db:
        out = db.export(args.output, set_ids=args.id)
    print(f"wrote {out}")
    return EXIT_OK


def add_grasps_commands(subparsers) -> None:
    """Register ``grasps build|list|show|delete|export`` on the main CLI's subparsers."""
    g = subparsers.add_parser("grasps", help="plan grasps into the grasp DB, list and show them")
    gsub = g.add_subparsers(dest="grasps_command", required=True)

    def common(p, *, planning: bool) -> None:
        p.add_argument("--db", help="grasp DB: a file or a postgresql:// URL (default "
                       "$DUALASM_GRASP_DB or the user cache)")  # fmt: skip
        if planning:
            p.add_argument(
                "--unit",
                type=unit_arg,
                default=1.0,
                help="mesh file unit: m, cm, mm, inch or metres per unit (default m)",
            )
            p.add_argument("--hand", help="a hand.json instead of the bundled Robotiq 2F-85")
            p.add_argument("--seed", type=int, help="planner seed (default 0)")
            p.add_argument(
                "--set",
                action="append",
                metavar="NAME=VALUE",
                help="a GraspPlannerSettings field, e.g. spacing=0.005 (repeatable)",
            )
            p.add_argument("--force", action="store_true", help="replan even if stored")

    b = gsub.add_parser("build", help="plan (or find stored) grasp sets for mesh files")
    b.add_argument("parts", nargs="+", metavar="PART", help="part mesh files (STL, OBJ, PLY)")
    common(b, planning=True)
    b.add_argument("--workers", type=int, default=1, help="collision-check threads (default 1)")
    b.add_argument("-q", "--quiet", action="store_true", help="no progress bar")
    b.set_defaults(func=_cmd_build)

    ls = gsub.add_parser("list", help="list the stored grasp sets")
    common(ls, planning=False)
    ls.set_defaults(func=_cmd_list)

    sh = gsub.add_parser("show", help="write a PNG of a part with its best grasps")
    sh.add_argument("part", metavar="PART", help="a mesh file, or the name of a stored part")
    sh.add_argument(
        "-o",
        "--output",
        default="grasps.png",
        help="PNG to write, or a folder to write <part>.png into (default grasps.png)",
    )
    sh.add_argument("-n", type=int, default=6, help="how many of the best grasps (default 6)")
    common(sh, planning=True)
    sh.set_defaults(func=_cmd_show)

    d = gsub.add_parser("delete", help="delete stored grasp sets")
    d.add_argument("--id", type=int, help="grasp set id (see `grasps list`)")
    d.add_argument("--part", help="every set of the part with this name")
    d.add_argument("--mesh", help="every set of the mesh with this sha256 (prefix >= 8 hex)")
    common(d, planning=False)
    d.set_defaults(func=_cmd_delete)

    e = gsub.add_parser("export", help="export stored grasp sets to JSON or NPZ")
    e.add_argument("output", help="file to write: .json or .npz")
    e.add_argument("--id", type=int, action="append", help="set id (repeatable; default all)")
    common(e, planning=False)
    e.set_defaults(func=_cmd_export)
