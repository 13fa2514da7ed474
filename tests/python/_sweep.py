"""Issue 14's bad-input sweep: a catalogue of variants per input class and a runner that runs
each in its own forked process, so a crash (a signal) or a hang is counted, not a lost run.

Used by tests/python/test_bad_input_sweep.py (every variant, each class must have no crash,
hang, wrong result or untyped error) and bench/bad_input.py (prints the table per class).

Outcomes of one variant:
- ``typed``: the entry point raised a :class:`dualasm.InputError` (MeshError, UrdfError,
  TaskError, GraspDBError ...), or the CLI exited 2/3 with a one-line message;
- ``result``: it returned, and the variant's own check of the result passed (variants whose
  input may still be valid after a random mutation);
- ``wrong``: it returned where only an error is right, or its result failed the check;
- ``untyped``: any other exception (TypeError, KeyError, RecursionError, MemoryError ...) or a
  CLI exit 1 / traceback;
- ``crash``: the process died of a signal; ``hang``: it outlived its time limit.
"""

from __future__ import annotations

import json
import os
import random
import select
import signal
import sqlite3
import tempfile
import time
import traceback
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

import dualasm

ROOT = Path(__file__).resolve().parents[2]
URDF = ROOT / "urdf" / "nextage_open_2f85.urdf"
PEG_HOLE = ROOT / "meshes" / "parts" / "peg_hole"
FAILURES = ("wrong", "untyped", "crash", "hang")
OUTCOMES = ("typed", "result", *FAILURES)


@dataclass(frozen=True)
class Variant:
    """One bad input. ``run(folder)`` feeds it to one entry point (folder: a fresh empty
    directory of its own). ``expect = "error"``: only a typed error is right; ``"either"``:
    a typed error, or a result that ``check`` (None: any result) finds right — ``check``
    returns None when it is, else what is wrong."""

    cls: str
    name: str
    run: Callable[[Path], Any]
    expect: str = "error"
    check: Callable[[Any], str | None] | None = None
    timeout: float = 60.0  # s


@dataclass(frozen=True)
class Outcome:
    variant: Variant
    kind: str  # one of OUTCOMES
    detail: str
    seconds: float


# --- the runner ---------------------------------------------------------------------------


def _classify(v: Variant, folder: Path) -> tuple[str, str]:
    try:
        result = v.run(folder)
    except dualasm.InputError as e:
        return "typed", f"{type(e).__name__}: {str(e)[:300]}"
    except BaseException as e:  # noqa: BLE001 (this is what the sweep counts)
        tail = "".join(traceback.format_exception(e)[-3:])[-600:]
        return "untyped", f"{type(e).__name__}: {str(e)[:200]}\n{tail}"
    if v.expect == "error":
        return "wrong", f"accepted: {repr(result)[:200]}"
    wrong = v.check(result) if v.check else None
    return ("wrong", wrong) if wrong else ("result", repr(result)[:120])


def _child(v: Variant, folder: Path, wfd: int) -> None:
    log = os.open(folder / ".log", os.O_WRONLY | os.O_CREAT, 0o600)
    os.dup2(log, 1)
    os.dup2(log, 2)
    signal.signal(signal.SIGINT, signal.default_int_handler)
    kind, detail = _classify(v, folder)
    os.write(wfd, json.dumps([kind, detail]).encode())
    os._exit(0)


@dataclass
class _Running:
    variant: Variant
    pid: int
    fd: int
    folder: Path
    started: float
    data: bytes = b""


def _start(v: Variant, root: Path) -> _Running:
    folder = Path(tempfile.mkdtemp(dir=root))
    r, w = os.pipe()
    pid = os.fork()
    if pid == 0:  # pragma: no cover (the child)
        os.close(r)
        try:
            _child(v, folder, w)
        finally:
            os._exit(70)
    os.close(w)
    return _Running(v, pid, r, folder, time.monotonic())


def _finish(job: _Running) -> Outcome:
    os.close(job.fd)
    _, status = os.waitpid(job.pid, 0)
    seconds = time.monotonic() - job.started
    if os.WIFSIGNALED(status):
        sig = signal.Signals(os.WTERMSIG(status)).name
        log = (job.folder / ".log").read_text(errors="replace")[-1500:]
        return Outcome(job.variant, "crash", f"{sig}\n{log}", seconds)
    if not job.data:
        return Outcome(
            job.variant, "crash", f"exit {os.WEXITSTATUS(status)} before reporting", seconds
        )
    kind, detail = json.loads(job.data)
    return Outcome(job.variant, kind, detail, seconds)


def _kill(job: _Running) -> Outcome:
    os.kill(job.pid, signal.SIGKILL)
    os.waitpid(job.pid, 0)
    os.close(job.fd)
    t = job.variant.timeout
    return Outcome(job.variant, "hang", f"still running after {t} s", t)


def run_all(variants: list[Variant], root: Path, jobs: int = 1, progress=None) -> list[Outcome]:
    """Every variant in its own forked child, ``jobs`` at a time; outcomes in input order.
    Fork from a process with no other threads (a fresh interpreter: see main())."""
    results: dict[int, Outcome] = {}
    pending = list(enumerate(variants))[::-1]
    running: dict[int, tuple[int, _Running]] = {}  # fd -> (index, job)
    while pending or running:
        while pending and len(running) < jobs:
            k, v = pending.pop()
            job = _start(v, root)
            running[job.fd] = (k, job)
        now = time.monotonic()
        wait = min(j.started + j.variant.timeout for _, j in running.values()) - now
        ready = select.select(list(running), [], [], max(wait, 0))[0]
        for fd in ready:
            k, job = running[fd]
            chunk = os.read(fd, 65536)
            if chunk:
                job.data += chunk
                continue
            del running[fd]
            results[k] = _finish(job)
            if progress:
                progress(len(results), len(variants), results[k])
        for fd, (k, job) in list(running.items()):
            if time.monotonic() > job.started + job.variant.timeout:
                del running[fd]
                results[k] = _kill(job)
                if progress:
                    progress(len(results), len(variants), results[k])
    return [results[k] for k in range(len(variants))]


def table(outcomes: list[Outcome]) -> list[dict]:
    """Per class: variants and the count of each outcome, in catalogue order."""
    rows: dict[str, dict] = {}
    for o in outcomes:
        row = rows.setdefault(o.variant.cls, {"class": o.variant.cls, "variants": 0})
        row["variants"] += 1
        row[o.kind] = row.get(o.kind, 0) + 1
    return [{k: r.get(k, 0) for k in ("class", "variants", *OUTCOMES)} for r in rows.values()]


# --- shared inputs ------------------------------------------------------------------------


def _mutations(data: bytes, seed: int, flips: int, cuts: int) -> list[tuple[str, bytes]]:
    """Seeded random byte flips and truncations of a valid file."""
    rng = random.Random(seed)
    out = []
    for k in range(cuts):
        n = int(len(data) * (k + 0.5) / cuts)
        out.append((f"cut at {n} of {len(data)} bytes", data[:n]))
    for k in range(flips):
        b = bytearray(data)
        for _ in range(1 + k % 4):
            i = rng.randrange(len(b))
            b[i] = rng.randrange(256)
        out.append((f"random bytes changed ({k})", bytes(b)))
    return out


def _special_paths(suffix: str) -> dict[str, Any]:
    """Paths that are not readable files: made in the child's folder when the variant runs."""
    return {
        "a folder": lambda f: (f / f"dir{suffix}").mkdir() or f / f"dir{suffix}",
        "a FIFO": lambda f: os.mkfifo(f / f"fifo{suffix}") or f / f"fifo{suffix}",
        "a symlink loop": lambda f: (
            (f / f"loop{suffix}").symlink_to(f / f"loop{suffix}") or f / f"loop{suffix}"
        ),
        "missing": lambda f: f / f"missing{suffix}",
        "a NUL byte": lambda f: str(f / f"a\0b{suffix}"),
        "a name of 300 characters": lambda f: f / ("n" * 300 + suffix),
        "a non-UTF-8 name": lambda f: os.fsdecode(bytes(f / "x") + b"\xff\xfe" + suffix.encode()),
        "/dev/zero": lambda f: "/dev/zero",
        "/dev/null": lambda f: "/dev/null",
        "None": lambda f: None,
        "an int": lambda f: 42,
    }


def _write(folder: Path, name: str, data: bytes | str) -> Path:
    p = folder / name
    p.write_bytes(data.encode() if isinstance(data, str) else data)
    return p


# --- mesh files ---------------------------------------------------------------------------

TRIANGLE = (
    '<library_geometries><geometry id="g"><mesh>'
    '<source id="p"><float_array id="pa" count="9">0 0 0 1 0 0 0 1 0</float_array>'
    '<technique_common><accessor source="#pa" count="3" stride="3">'
    '<param name="X" type="float"/><param name="Y" type="float"/><param name="Z" type="float"/>'
    "</accessor></technique_common></source>"
    '<vertices id="v"><input semantic="POSITION" source="#p"/></vertices>'
    '<triangles count="1"><input semantic="VERTEX" source="#v" offset="0"/><p>0 1 2</p>'
    "</triangles></mesh></geometry></library_geometries>"
)


def collada(nodes: int, geometry: bool = True, children: int = 0) -> str:
    """A COLLADA document with `nodes` nested <node> elements (each with `children` leaves)."""
    parts = [
        '<?xml version="1.0" encoding="utf-8"?>\n'
        '<COLLADA xmlns="http://www.collada.org/2005/11/COLLADASchema" version="1.4.1">'
        '<asset><unit meter="1"/><up_axis>Z_UP</up_axis></asset>',
        TRIANGLE if geometry else "",
        '<library_visual_scenes><visual_scene id="s">',
    ]
    for i in range(nodes):
        parts.append(f'<node id="n{i}" name="n{i}"><translate>0 0 0.01</translate>')
        parts += [
            f'<node id="c{i}_{k}"><translate>0.1 0 0</translate></node>' for k in range(children)
        ]
    if geometry:
        parts.append('<instance_geometry url="#g"/>')
    parts.append("</node>" * nodes)
    parts.append(
        '</visual_scene></library_visual_scenes><scene><instance_visual_scene url="#s"/></scene>'
        "</COLLADA>\n"
    )
    return "".join(parts)


def _cube_files() -> dict[str, bytes]:
    import trimesh

    tm = trimesh.creation.box((0.03, 0.03, 0.03))  # a valid 30 mm cube to mutate
    files = {
        ".stl": trimesh.exchange.stl.export_stl(tm),
        ".stl-ascii": trimesh.exchange.stl.export_stl_ascii(tm).encode(),
        ".obj": trimesh.exchange.obj.export_obj(tm).encode(),
        ".off": trimesh.exchange.off.export_off(tm).encode(),
        ".ply": trimesh.exchange.ply.export_ply(tm, encoding="binary"),
        ".ply-ascii": trimesh.exchange.ply.export_ply(tm, encoding="ascii"),
    }
    files[".dae"] = collada(1).encode()
    return files


def _mesh_ok(m) -> str | None:
    """An independent check of a loaded mesh: finite vertices, faces indexing them."""
    v, f = np.asarray(m.vertices), np.asarray(m.faces)
    if v.ndim != 2 or v.shape[1] != 3 or not np.isfinite(v).all():
        return f"vertices not finite (3) columns: shape {v.shape}"
    if len(f) == 0:
        return "a mesh with no faces was returned"
    if f.min() < 0 or f.max() >= len(v):
        return f"a face index outside 0..{len(v) - 1}"
    return None


def _load(path_of) -> Callable[[Path], Any]:
    return lambda f: dualasm.load_mesh(path_of(f))


def mesh_variants() -> list[Variant]:
    cls = "mesh files"
    out: list[Variant] = []
    for ext, data in _cube_files().items():
        suffix = ext.split("-")[0]
        for name, bad in _mutations(data, seed=len(ext), flips=12, cuts=8):
            out.append(
                Variant(
                    cls,
                    f"{ext[1:]}: {name}",
                    _load(lambda f, b=bad, s=suffix: _write(f, "m" + s, b)),
                    expect="either",
                    check=_mesh_ok,
                )  # fmt: skip
            )
        out.append(
            Variant(cls, f"{ext[1:]}: empty", _load(lambda f, s=suffix: _write(f, "m" + s, b"")))
        )
    handmade = {
        "obj with NaN coordinates": (".obj", "v nan 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"),
        "obj with inf coordinates": (".obj", "v inf 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"),
        "obj with 1e300 coordinates": (".obj", "v 1e300 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"),
        "obj face index out of range": (".obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n"),
        "obj with no faces": (".obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\n"),
        "off face index out of range": (".off", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 7\n"),
        "off negative face index": (".off", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 -2\n"),
        "off counting 10^12 vertices": (".off", "OFF\n1000000000000 1 0\n0 0 0\n"),
        "off counting -5 vertices": (".off", "OFF\n-5 1 0\n0 0 0\n"),
        "ply counting 10^12 vertices": (
            ".ply",
            "ply\nformat ascii 1.0\nelement vertex 1000000000000\nproperty float x\n"
            "property float y\nproperty float z\nend_header\n0 0 0\n",
        ),
        "stl ascii with NaN": (
            ".stl",
            "solid s\nfacet normal 0 0 1\nouter loop\nvertex nan 0 0\nvertex 1 0 0\n"
            "vertex 0 1 0\nendloop\nendfacet\nendsolid s\n",
        ),
        "binary stl claiming 10^9 triangles": (
            ".stl",
            b"\0" * 80 + (10**9).to_bytes(4, "little") + b"\0" * 50,
        ),
        "dae nested 20,000 deep": (".dae", None),
        "dae with no geometry": (".dae", "nogeom"),
        "only degenerate triangles": (".obj", "v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\nf 1 1 2\n"),
        "random bytes as .stl": (
            ".stl",
            bytes(random.Random(1).randrange(256) for _ in range(3000)),
        ),
        "random bytes as .dae": (
            ".dae",
            bytes(random.Random(2).randrange(256) for _ in range(3000)),
        ),
        "unknown extension": (".xyz", "0 0 0\n1 0 0\n0 1 0\n"),
    }
    for name, (suffix, text) in handmade.items():
        if text is None:
            text = collada(20000)
        elif text == "nogeom":
            text = collada(3, geometry=False)
        out.append(Variant(cls, name, _load(lambda f, s=suffix, t=text: _write(f, "m" + s, t))))
    obj = "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"
    out.append(  # assimp knows the format by its content: a valid mesh
        Variant(
            cls,
            "an OBJ without an extension",
            _load(lambda f: _write(f, "m", obj)),
            expect="either",
            check=_mesh_ok,
        )  # fmt: skip
    )
    for name, make in _special_paths(".stl").items():
        out.append(Variant(cls, f"path: {name}", _load(make)))
    for via, call in {
        "plan_grasps": lambda p: dualasm.plan_grasps(p),
        "Scene.add_object": lambda p: dualasm.Scene(dualasm.Robot.nextage()).add_object("x", p),
    }.items():
        for name, (suffix, text) in list(handmade.items())[:6]:
            out.append(
                Variant(
                    cls,
                    f"{via}: {name}",
                    lambda f, s=suffix, t=text, c=call: c(_write(f, "m" + s, t)),
                )  # fmt: skip
            )
    return out


# --- URDFs --------------------------------------------------------------------------------

_LIMIT = '<limit effort="100" lower="-1.53588974175501" upper="1.53588974175501" velocity="1"/>'


def _urdf_variant(text_of: Callable[[str], str]) -> Callable[[Path], Any]:
    def run(f: Path):
        (f / "meshes").symlink_to(ROOT / "meshes")
        (f / "urdf").mkdir()
        path = f / "urdf" / "robot.urdf"
        text = text_of(URDF.read_text())
        path.write_bytes(text.encode("utf-8", "surrogateescape"))
        robot = dualasm.Robot.from_urdf(path)
        dualasm.Scene(robot)  # the collision meshes are read here, not by from_urdf
        return robot

    return run


def _robot_ok(robot) -> str | None:
    """A robot that loaded must be usable: FK finite, and IK reaches the FK of a pose."""
    q = robot.initial_pose
    T = robot.fk("right", q[:6])
    if not np.isfinite(T).all():
        return "FK of the initial pose is not finite"
    q_ik = robot.ik("right", T)
    if q_ik is None or not np.allclose(robot.fk("right", q_ik), T, atol=1e-5):
        return "IK does not reach the FK of the initial pose"
    return None


def _replace_first(old: str, new: str) -> Callable[[str], str]:
    def edit(text: str) -> str:
        assert old in text, old
        return text.replace(old, new, 1)

    return edit


_ARM_JOINT = "RARM_JOINT2"


def _in_arm_joint(pattern: str, replacement: str) -> Callable[[str], str]:
    """Replaces ``pattern`` (a regex) inside the right arm's third joint element."""
    import re

    def edit(text: str) -> str:
        m = re.search(rf'<joint name="{_ARM_JOINT}".*?</joint>', text, re.S)
        block = re.sub(pattern, replacement, m.group(0), count=1)
        assert block != m.group(0), pattern
        return text[: m.start()] + block + text[m.end() :]

    return edit


def _with_limit(lower: str, upper: str) -> Callable[[str], str]:
    return _in_arm_joint(r'lower="[^"]*" upper="[^"]*"', f'lower="{lower}" upper="{upper}"')


def _first_collision(text: str) -> tuple[int, int]:
    i = text.index("<collision>")
    return i, text.index("</collision>", i) + len("</collision>")


def _with_collision(xml: str) -> Callable[[str], str]:
    """Puts a collision element of ``xml`` before the first collision of the first link."""

    def edit(text: str) -> str:
        i, _ = _first_collision(text)
        return text[:i] + xml + text[i:]

    return edit


def urdf_variants() -> list[Variant]:
    cls = "URDFs"
    out: list[Variant] = []
    for lo, hi in [("-1e308", "1e308"), ("nan", "1"), ("-1", "inf"), ("1", "-1"), ("x", "1"),
                   ("", "1")]:  # fmt: skip
        out.append(
            Variant(cls, f"arm joint limits [{lo}, {hi}]", _urdf_variant(_with_limit(lo, hi)))
        )
    prismatic = _in_arm_joint('type="revolute"', 'type="prismatic"')
    valid = {
        f"a prismatic arm joint of limits [{lo}, {hi}] m": (
            lambda t, lo=lo, hi=hi: _with_limit(lo, hi)(prismatic(t))
        )
        for lo, hi in [("-30", "30"), ("-1e3", "1e3")]
    }
    for name, edit in {
        **valid,
        "an arm joint made continuous": _in_arm_joint('type="revolute"', 'type="continuous"'),
        # URDFs in the wild write 0 for "not given": the model's default velocity then applies
        "an arm joint velocity of 0": _in_arm_joint(r'velocity="[^"]*"', 'velocity="0"'),
        "revolute arm joint limits [-1e3, 1e3] rad": _with_limit("-1e3", "1e3"),
        "an arm joint made prismatic": prismatic,
        "a % in a name": _replace_first('name="RARM_JOINT0"', 'name="RARM%s%n%JOINT0"'),
        "non-UTF-8 bytes in a comment": lambda t: t.replace(
            "<robot", "<!-- \udcff\udcfe --><robot", 1
        ),
    }.items():  # inputs that are valid: a robot, or a typed error if the planner cannot use it
        out.append(Variant(cls, name, _urdf_variant(edit), expect="either", check=_robot_ok))
    shapes = {
        "box of NaN size": '<box size="nan 0.1 0.1"/>',
        "box of negative size": '<box size="-0.1 0.1 0.1"/>',
        "box of two sizes": '<box size="0.1 0.1"/>',
        "cylinder of negative radius": '<cylinder radius="-0.1" length="0.1"/>',
        "cylinder of inf length": '<cylinder radius="0.1" length="inf"/>',
        "sphere of NaN radius": '<sphere radius="nan"/>',
        "mesh of NaN scale": '<mesh filename="../meshes/parts/peg_hole/peg.stl" scale="nan 1 1"/>',
        "mesh of zero scale": '<mesh filename="../meshes/parts/peg_hole/peg.stl" scale="0 1 1"/>',
        "mesh that is missing": '<mesh filename="../meshes/nope.stl"/>',
        "mesh with no file name": "<mesh/>",
        "mesh nested 20,000 deep": '<mesh filename="../deep.dae"/>',
        "empty geometry": "",
        "unknown shape": '<torus radius="1"/>',
    }
    for name, geom in shapes.items():
        xml = f"<collision><geometry>{geom}</geometry></collision>"
        run = _urdf_variant(_with_collision(xml))
        if "deep.dae" in geom:
            inner = run

            def run(f, inner=inner):
                (f / "deep.dae").write_text(collada(20000))
                return inner(f)

        out.append(Variant(cls, f"collision: {name}", run))
    for name, origin in {"NaN origin": 'xyz="nan 0 0"', "inf rpy": 'rpy="0 inf 0"',
                         "short xyz": 'xyz="0 0"'}.items():  # fmt: skip
        box = '<geometry><box size="0.1 0.1 0.1"/></geometry>'
        xml = f"<collision><origin {origin}/>{box}</collision>"
        out.append(Variant(cls, f"collision: {name}", _urdf_variant(_with_collision(xml))))
    structural = {
        "a link with two parents": lambda t: t.replace(
            "</robot>",
            '<joint name="extra" type="fixed"><parent link="WAIST"/>'
            '<child link="RARM_JOINT5_Link"/></joint></robot>',
        ),
        "a joint to an unknown link": lambda t: t.replace(
            "</robot>",
            '<link name="z"/><joint name="extra" type="fixed"><parent link="NOPE"/>'
            '<child link="z"/></joint></robot>',
        ),
        "a duplicate link": lambda t: t.replace("</robot>", '<link name="WAIST"/></robot>'),
        "no robot element": lambda t: t.replace("<robot", "<robut").replace("</robot>", "</robut>"),
        "60,000 nested unknown elements": lambda t: t.replace(
            "</robot>", "<a>" * 60000 + "</a>" * 60000 + "</robot>"
        ),
        "billion laughs": lambda t: (
            '<?xml version="1.0"?><!DOCTYPE r [<!ENTITY a "aaaaaaaaaa">'
            + "".join(
                f'<!ENTITY {c} "{("&" + p + ";") * 10}">' for p, c in zip("abcdefgh", "bcdefghi")
            )
            + "]>"
            + t.split("?>", 1)[-1].replace('name="', 'name="&i;', 1)
        ),
        "an external entity": lambda t: (
            '<?xml version="1.0"?><!DOCTYPE r [<!ENTITY x SYSTEM '
            '"file:///etc/passwd">]>' + t.split("?>", 1)[-1].replace('name="', 'name="&x;', 1)
        ),
        "an arm joint made fixed": _in_arm_joint('type="revolute"', 'type="fixed"'),
        "an arm joint axis of zeros": _in_arm_joint(r'<axis xyz="[^"]*"/>', '<axis xyz="0 0 0"/>'),
        "an arm joint axis of NaN": _in_arm_joint(r'<axis xyz="[^"]*"/>', '<axis xyz="nan 1 0"/>'),
        "an arm joint origin of inf": _in_arm_joint(r'<origin xyz="', '<origin xyz="inf '),
        "an arm joint with no limits": _in_arm_joint(r"<limit [^>]*/>", ""),
        "an arm joint velocity of NaN": _in_arm_joint(r'velocity="[^"]*"', 'velocity="nan"'),
        "empty file": lambda t: "",
        "only whitespace": lambda t: "   \n",
    }
    for name, edit in structural.items():
        out.append(Variant(cls, name, _urdf_variant(edit)))
    text = URDF.read_bytes()
    for name, bad in _mutations(text, seed=7, flips=30, cuts=15):
        out.append(
            Variant(
                cls,
                name,
                _urdf_variant(lambda t, b=bad: b.decode("utf-8", "surrogateescape")),
                expect="either",
                check=_robot_ok,
            )  # fmt: skip
        )
    for name, make in _special_paths(".urdf").items():
        out.append(Variant(cls, f"path: {name}", lambda f, m=make: dualasm.Robot.from_urdf(m(f))))
    return out


# --- task files ---------------------------------------------------------------------------

_BAD_VALUES = {
    "a string": '"x"',
    "an empty string": '""',
    "-1": "-1",
    "0": "0",
    "nan": "nan",
    "inf": "inf",
    "-inf": "-inf",
    "1e300": "1e300",
    "10^18": "1000000000000000000",
    "true": "true",
    "an empty array": "[]",
    "an array of strings": '["a", "b", "c"]',
    "an inline table": "{ a = 1 }",
    "an array nested 2,000 deep": "[" * 2000 + "]" * 2000,
}


def _task_fields() -> list[tuple[str, str]]:
    """Every leaf of the bundled peg-and-hole task file as (section path, key), plus the
    optional keys a user may add."""
    import tomllib

    data = tomllib.loads((PEG_HOLE / "task.toml").read_text())
    out = []

    def walk(prefix: tuple[str, ...], d: dict):
        for k, v in d.items():
            if isinstance(v, dict):
                walk((*prefix, k), v)
            else:
                out.append((".".join(prefix), k))

    walk((), data)
    extra = [("search", "budget"), ("search", "weights"), ("planner", "range"),
             ("planner", "shortcut_attempts"), ("planner", "resolution"), ("robot", "urdf"),
             ("robot", "base_link"), ("robot", "home"), ("robot", "tcp"),
             ("grasps", "spacing"), ("cycle", "place"), ("cycle", "place_xy"),
             ("cycle", "release"), ("cycle", "home")]  # fmt: skip
    return out + [e for e in extra if e not in out]


def _task_with(section: str, key: str, value: str) -> str:
    """The peg-and-hole task file with ``section.key = value`` (value as TOML text)."""
    import tomllib

    tree = _as_toml_leaves(tomllib.loads((PEG_HOLE / "task.toml").read_text()))
    d = tree
    for part in section.split(".") if section else []:
        d = d.setdefault(part, {})
    d[key] = value
    return "\n".join(_emit(tree, "")) + "\n"


def _as_toml_leaves(d: dict) -> dict:
    return {k: _as_toml_leaves(v) if isinstance(v, dict) else _toml(v) for k, v in d.items()}


def _emit(d: dict, prefix: str) -> list[str]:
    """TOML text of a tree of TOML-text leaves: a table's own keys, then its sub-tables."""
    lines = [f"{k} = {v}" for k, v in d.items() if not isinstance(v, dict)]
    for k, v in d.items():
        if isinstance(v, dict):
            name = f"{prefix}.{k}" if prefix else k
            lines += [f"[{name}]", *_emit(v, name)]
    return lines


def _toml(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, list):
        return "[" + ", ".join(_toml(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{k} = {_toml(x)}" for k, x in v.items()) + " }"
    return repr(v)


def _task_variant(text: str) -> Callable[[Path], Any]:
    """Reads the task file and builds its world (robot, meshes, table, part poses): what a
    plan does first, and where the poses are checked against the table and each other."""

    def run(f: Path):
        from dualasm.world import World

        for m in ("block.stl", "peg.stl"):
            (f / m).symlink_to(PEG_HOLE / m)
        task = dualasm.load_task(_write(f, "task.toml", text))
        World.from_task(task)
        return task

    return run


def _task_ok(task) -> str | None:
    if not isinstance(task, dualasm.Task):
        return f"load_task returned {type(task).__name__}"
    return None


def task_variants() -> list[Variant]:
    cls = "task files"
    out: list[Variant] = []
    fields = _task_fields()
    for section, key in fields:
        for name, value in _BAD_VALUES.items():
            text = _task_with(section, key, value)
            out.append(
                Variant(
                    cls,
                    f"{section}.{key} = {name}".lstrip("."),
                    _task_variant(text),
                    expect="either",
                    check=_task_ok,
                )  # fmt: skip
            )
    base = (PEG_HOLE / "task.toml").read_text()
    handmade = {
        "a part floating 65 mm above the table": base.replace(
            "[0.40, -0.18, -0.19]", "[0.40, -0.18, -0.125]"
        ),
        "a part sunk 10 mm into the table": base.replace(
            "[0.40, -0.18, -0.19]", "[0.40, -0.18, -0.2]"
        ),
        "two parts overlapping": base.replace("[0.40, 0.18, -0.19]", "[0.40, -0.175, -0.19]"),
        "a table 2 m high": base.replace("height = -0.19", "height = 2.0"),
        "a quaternion of 1e200": base.replace(
            "quat_xyzw = [0.0, 0.0, 0.0, 1.0] }\n\n[parts.peg]",
            "quat_xyzw = [1e200, 0.0, 0.0, 1e200] }\n\n[parts.peg]",
        ),
        "a quaternion of zeros": base.replace(
            "quat_xyzw = [0.0, 0.0, 0.0, 1.0] }\n\n[parts.peg]",
            "quat_xyzw = [0.0, 0.0, 0.0, 0.0] }\n\n[parts.peg]",
        ),
        "planner.range = -1": base + "range = -1.0\n",
        "planner.shortcut_attempts = -1": base + "shortcut_attempts = -1\n",
        "an unknown planner": base.replace('name = "rrtconnect"', 'name = "nope"'),
        "robot.base_link = NOPE": base + '[robot]\nbase_link = "NOPE"\n',
        "seed = -1": base.replace("seed = 0", "seed = -1"),
        "seed = 2^64": base.replace("seed = 0", "seed = 18446744073709551616"),
        "spins = 10^9": base.replace("spins = 8", "spins = 1000000000"),
        "direction of 1e300": base.replace(
            "direction = [0.0, 0.0, 1.0]", "direction = [0, 0, 1e300]"
        ),
        "direction of zeros": base.replace("direction = [0.0, 0.0, 1.0]", "direction = [0, 0, 0]"),
        "base = other": base.replace('other = "peg"', 'other = "block"'),
        "an unknown part as base": base.replace('base = "block"', 'base = "nope"'),
        "an unknown key": base + "[search]\nspinz = 3\n",
        "an unknown section": base + "[nope]\na = 1\n",
        "an unknown arm": base.replace('arm_for_base = "right"', 'arm_for_base = "middle"'),
        "an unknown unit": base.replace('unit = "m"', 'unit = "furlong"', 1),
        "a mesh that is missing": base.replace('"block.stl"', '"nope.stl"'),
        "a mesh path of 300 characters": base.replace('"block.stl"', '"' + "b" * 300 + '.stl"'),
        "a mesh path with a NUL": base.replace('"block.stl"', '"blo\\u0000ck.stl"'),
        "no parts": base.split("[parts.block]")[0],
        "not TOML": "seed = = 0\n[[",
        "a duplicated key": base.replace("seed = 0", "seed = 0\nseed = 1"),
        "a search level of 99": base.replace("level = 1", "level = 99"),
        "a negative retreat": base.replace("retreat = 0.07", "retreat = -0.07"),
        "a time budget of 0": base.replace("time_budget = 5.0", "time_budget = 0.0"),
        "a table of negative size": base.replace("size = [0.8, 1.4]", "size = [-0.8, 1.4]"),
    }
    for name, text in handmade.items():
        out.append(Variant(cls, name, _task_variant(text)))
    for name, make in _special_paths(".toml").items():
        out.append(Variant(cls, f"path: {name}", lambda f, m=make: dualasm.load_task(m(f))))
    return out


# --- grasp DBs ----------------------------------------------------------------------------


def _grasp_db_fixture(folder: Path) -> tuple[bytes, np.ndarray]:
    """A grasp DB holding the peg's planned grasps: (file bytes, the poses)."""
    path = folder / "grasps.sqlite"
    with dualasm.GraspDB(path) as db:
        gs = db.get_or_plan(PEG_HOLE / "peg.stl")
    c = sqlite3.connect(path)
    c.execute("PRAGMA wal_checkpoint(TRUNCATE)")
    c.execute("PRAGMA journal_mode=DELETE")
    c.close()
    return path.read_bytes(), np.asarray(gs.poses)


def _db_read(path):
    """What a user does with a DB: list it and load every set."""
    with dualasm.GraspDB(path) as db:
        return [db.load(info.set_id) for info in db.list()]


def grasp_db_variants(fixture: tuple[bytes, np.ndarray]) -> list[Variant]:
    cls = "grasp DBs"
    data, poses = fixture
    out: list[Variant] = []

    def intact(sets) -> str | None:
        """A read that succeeds must give back the stored grasps exactly, or none."""
        for gs in sets:
            p = np.asarray(gs.poses)
            if p.shape != poses.shape or p.tobytes() != poses.tobytes():
                return f"set {gs.set_id if hasattr(gs, 'set_id') else '?'} loaded other poses"
        return None

    def db_at(bad: bytes, then=None):
        def run(f: Path):
            p = _write(f, "grasps.sqlite", bad)
            if then:
                c = sqlite3.connect(p)
                with c:
                    c.execute(then)
                c.close()
            return _db_read(p)

        return run

    pages = [(f"page {k} of {len(data) // 4096} changed", k) for k in range(len(data) // 4096)]
    rng = random.Random(11)
    for name, k in pages:
        b = bytearray(data)
        for _ in range(8):
            i = k * 4096 + rng.randrange(4096)
            b[i] = rng.randrange(256)
        out.append(Variant(cls, name, db_at(bytes(b)), expect="either", check=intact))
    for name, bad in _mutations(data, seed=13, flips=0, cuts=10):
        out.append(Variant(cls, name, db_at(bad), expect="either", check=intact))
    rows = {
        "a short pose BLOB": "UPDATE grasps SET pose = X'0000803F' WHERE rank = 1",
        "text where a BLOB belongs": "UPDATE grasps SET contacts = 'not bytes' WHERE rank = 0",
        "text where a width belongs": "UPDATE grasps SET width = 'wide' WHERE rank = 2",
        "an unknown status": "UPDATE grasp_sets SET status = 'bogus'",
        "settings that are not JSON": "UPDATE grasp_sets SET settings_json = '{not json'",
        "unknown settings": "UPDATE grasp_sets SET settings_json = '{\"bogus\": 1}'",
        "stats that are a list": "UPDATE grasp_sets SET stats_json = '[1, 2]'",
        "a short bbox": "UPDATE parts SET bbox = X'00000000'",
        "a newer schema": "PRAGMA user_version = 999",
        "another application id": "PRAGMA application_id = 1234",
        "a dropped table": "DROP TABLE grasps",
        "a NaN pose": "UPDATE grasps SET pose = X'"
        + np.full(16, np.nan).tobytes().hex()
        + "' WHERE rank = 0",
    }
    for name, sql in rows.items():
        out.append(Variant(cls, name, db_at(data, then=sql)))
    out.append(Variant(cls, "not a database", db_at(b"hello, this is text\n" * 50)))
    out.append(Variant(cls, "another application's SQLite", lambda f: _db_read(_foreign_db(f))))
    for name, make in _special_paths(".sqlite").items():
        if name in ("missing", "None"):
            continue  # where a new DB is made, and the default DB: not bad input
        valid = name == "a non-UTF-8 name"  # a new DB of that name
        out.append(Variant(cls, f"path: {name}", lambda f, m=make: _db_read(m(f)),
                           expect="either" if valid else "error", check=intact))  # fmt: skip
    return out


def _foreign_db(f: Path) -> Path:
    p = f / "other.sqlite"
    c = sqlite3.connect(p)
    c.execute("CREATE TABLE notes (id INTEGER PRIMARY KEY, text TEXT)")
    c.commit()
    c.close()
    return p


# --- Python API arguments -----------------------------------------------------------------


def _robot():
    return dualasm.Robot.nextage()


def _plan_motion_calls(q0) -> dict[str, Callable[[], Any]]:
    def call(q_start=q0, q_goal=q0, **kw):
        robot = _robot()
        return lambda: dualasm.plan_motion(robot, dualasm.Scene(robot), q_start, q_goal, **kw)

    return {
        "plan_motion resolution 0": call(resolution=0.0),
        "plan_motion resolution -1": call(resolution=-1.0),
        "plan_motion resolution NaN": call(resolution=np.nan),
        "plan_motion resolution 1e-9": call(resolution=1e-9),
        "plan_motion q of 11": call(q_start=np.zeros(11)),
        "plan_motion q of NaN": call(q_start=np.full(12, np.nan)),
        "plan_motion seed -1": call(seed=-1),
        "plan_motion seed 1.5": call(seed=1.5),
        "plan_motion unknown planner": call(planner="x"),
        "plan_motion termination 'x'": call(termination="x"),
        "plan_motion range -1": call(range=-1.0),
        "plan_motion goal_bias 2": call(goal_bias=2.0),
    }


def api_variants() -> list[Variant]:
    cls = "Python API"
    T = np.eye(4)
    T[:3, 3] = (0.4, -0.2, 0.1)
    nan_T = T.copy()
    nan_T[0, 3] = np.nan
    q0 = np.zeros(12)
    calls = {
        "ik of a NaN pose": lambda: _robot().ik("right", nan_T),
        "ik of a (3, 3) pose": lambda: _robot().ik("right", np.eye(3)),
        "ik of strings": lambda: _robot().ik("right", [["a"] * 4] * 4),
        "ik of None": lambda: _robot().ik("right", None),
        "ik of an unknown arm": lambda: _robot().ik("middle", T),
        "ik with seed -1": lambda: _robot().ik("right", T, seed=-1),
        "ik with seed 2^70": lambda: _robot().ik("right", T, seed=2**70),
        "ik_batch of (5, 4)": lambda: _robot().ik_batch("right", np.zeros((5, 4))),
        "fk of 5 angles": lambda: _robot().fk("right", np.zeros(5)),
        "fk of NaN angles": lambda: _robot().fk("right", np.full(6, np.nan)),
        **_plan_motion_calls(q0),
        "search_assembly(None)": lambda: dualasm.search_assembly(None),
        "search_assembly(42)": lambda: dualasm.search_assembly(42),
        "load_mesh(None)": lambda: dualasm.load_mesh(None),
        "load_mesh(3.5)": lambda: dualasm.load_mesh(3.5),
        "load_mesh unit -1": lambda: dualasm.load_mesh(PEG_HOLE / "peg.stl", unit=-1.0),
        "load_mesh unit NaN": lambda: dualasm.load_mesh(PEG_HOLE / "peg.stl", unit=np.nan),
        "TriangleMesh of NaN vertices": lambda: dualasm.TriangleMesh(
            np.full((3, 3), np.nan), np.array([[0, 1, 2]])
        ),
        "TriangleMesh with a face out of range": lambda: dualasm.TriangleMesh(
            np.eye(3), np.array([[0, 1, 5]])
        ),
        "TriangleMesh of (3, 2) vertices": lambda: dualasm.TriangleMesh(
            np.eye(3)[:, :2], [[0, 1, 2]]
        ),
        "Robot.from_urdf(None)": lambda: dualasm.Robot.from_urdf(None),
        "Robot.from_urdf unknown base link": lambda: dualasm.Robot.from_urdf(
            URDF, base_link="NOPE"
        ),
        "Termination(-1)": lambda: dualasm.Termination(-1.0),
        "Termination(NaN)": lambda: dualasm.Termination(float("nan")),
        "Scene.add_object with a (3, 3) pose": lambda: dualasm.Scene(_robot()).add_object(
            "x", PEG_HOLE / "peg.stl", np.eye(3)
        ),
        "Scene.add_object with a NaN pose": lambda: dualasm.Scene(_robot()).add_object(
            "x", PEG_HOLE / "peg.stl", nan_T
        ),
        "plan_grasps of None": lambda: dualasm.plan_grasps(None),
        "GraspPlannerSettings seed -1": lambda: dualasm.GraspPlannerSettings(seed=-1),
        "GraspPlannerSettings friction NaN": lambda: dualasm.GraspPlannerSettings(friction=np.nan),
        "Plan.load(None)": lambda: dualasm.Plan.load(None),
        "load_task(None)": lambda: dualasm.load_task(None),
        "plan(None)": lambda: dualasm.plan(None),
        "Hand.from_json of a folder": lambda: dualasm.Hand.from_json(ROOT),
    }
    return [Variant(cls, name, lambda f, c=call: c()) for name, call in calls.items()]


# --- the CLI and the viewer ---------------------------------------------------------------


def _cli(argv_of: Callable[[Path], list]) -> Callable[[Path], Any]:
    """Runs ``dualasm <argv>`` in this process: exit 2 (usage) or 3 (bad input) with a
    message and no traceback is a typed answer; 0 is a result; anything else is untyped."""

    def run(f: Path):
        from dualasm import cli

        argv = [str(a) for a in argv_of(f)]
        os.environ["DUALASM_GRASP_DB"] = str(f / "grasps.sqlite")
        err = f / ".stderr"
        fd = os.open(err, os.O_WRONLY | os.O_CREAT, 0o600)
        saved = os.dup(2)
        os.dup2(fd, 2)
        try:
            import sys

            sys.stderr = open(2, "w", closefd=False)
            try:
                rc = cli.main(argv)
            except SystemExit as e:
                rc = e.code if isinstance(e.code, int) else 1
            sys.stderr.flush()
        finally:
            os.dup2(saved, 2)
        text = err.read_text(errors="replace")
        if rc in (2, 3) and "Traceback" not in text and text.strip():
            raise dualasm.InputError(f"exit {rc}: {text.strip().splitlines()[-1][:200]}")
        if rc == 0:
            return f"exit 0: {text[-200:]}"
        raise RuntimeError(f"exit {rc}: {text[-400:]}")

    return run


def cli_variants() -> list[Variant]:
    cls = "CLI"
    task = PEG_HOLE / "task.toml"
    out_file = lambda f: _write(f, "a_file", "x")  # noqa: E731
    cmds = {
        "plan: no such task": lambda f: ["plan", f / "nope.toml", "-o", f / "o"],
        "plan: a folder as the task": lambda f: ["plan", f, "-o", f / "o"],
        "plan: -o a file": lambda f: ["plan", task, "-o", out_file(f)],
        "plan: -o /dev/null": lambda f: ["plan", task, "-o", "/dev/null"],
        "plan: -o under a file": lambda f: ["plan", task, "-o", out_file(f) / "sub"],
        "plan: -o a name of 300 characters": lambda f: ["plan", task, "-o", f / ("o" * 300)],
        "plan: -o under /proc": lambda f: ["plan", task, "-o", "/proc/dualasm-out"],
        "plan: a FIFO grasp DB": lambda f: (
            os.mkfifo(f / "db") or ["plan", task, "-o", f / "o", "--grasp-db", f / "db"]
        ),
        "plan: a grasp DB URL that does not connect": lambda f: [
            "plan",
            task,
            "-o",
            f / "o",
            "--grasp-db",
            "postgresql://u@127.0.0.1:1/x",
        ],  # fmt: skip
        "plan: an unknown option": lambda f: ["plan", task, "--bogus"],
        "plan: --seed x": lambda f: ["plan", task, "-o", f / "o", "--seed", "x"],
        "plan: --seed -1": lambda f: ["plan", task, "-o", f / "o", "--seed", "-1"],
        "plan: --time-budget -5": lambda f: ["plan", task, "-o", f / "o", "--time-budget", "-5"],
        "plan: --time-budget nan": lambda f: ["plan", task, "-o", f / "o", "--time-budget", "nan"],
        "info --samples -5": lambda f: ["info", "--samples", "-5"],
        "info --samples x": lambda f: ["info", "--samples", "x"],
        "info --urdf missing": lambda f: ["info", "--urdf", f / "nope.urdf"],
        "demo --task NOPE": lambda f: ["demo", "--task", "NOPE", "-o", f / "o"],
        "grasps build --seed -1": lambda f: [
            "grasps",
            "build",
            PEG_HOLE / "peg.stl",
            "--seed",
            "-1",
        ],
        "grasps build a folder": lambda f: ["grasps", "build", f],
        "grasps build a missing mesh": lambda f: ["grasps", "build", f / "nope.stl"],
        "grasps list a FIFO DB": lambda f: (
            os.mkfifo(f / "db") or ["grasps", "list", "--db", f / "db"]
        ),
        "grasps list a text file as DB": lambda f: [
            "grasps",
            "list",
            "--db",
            _write(f, "t", "x" * 99),
        ],
        "grasps show a missing mesh": lambda f: ["grasps", "show", f / "nope.stl", "-o", f / "o"],
        "grasps delete an unknown id": lambda f: ["grasps", "delete", "999999"],
        "export a missing plan": lambda f: ["export", f / "plan.json", "--format", "ros"],
        "export an unknown format": lambda f: [
            "export",
            _write(f, "plan.json", "{}"),
            "--format",
            "x",
        ],
        "export a plan that is not JSON": lambda f: [
            "export",
            _write(f, "plan.json", "{"),
            "-o",
            f / "o",
        ],
        "batch a missing folder": lambda f: ["batch", f / "nope", "-o", f / "o"],
        "batch an empty folder": lambda f: ["batch", f, "-o", f / "o"],
        "batch --workers 0": lambda f: ["batch", f, "-o", f / "o", "--workers", "0"],
        "batch --results to a bad URL": lambda f: [
            "batch",
            PEG_HOLE,
            "-o",
            f / "o",
            "--results",
            "postgresql://u@127.0.0.1:1/x",
        ],  # fmt: skip
        "an unknown command": lambda f: ["nope"],
    }
    views = {
        "view --port 70000": lambda f: ["view", "--port", "70000"],
        "view --port -1": lambda f: ["view", "--port", "-1"],
        "view --port x": lambda f: ["view", "--port", "x"],
        "view --host that does not resolve": lambda f: ["view", "--host", "no.such.host.invalid"],
        "view --host 256.1.1.1": lambda f: ["view", "--host", "256.1.1.1"],
        "view a missing plan": lambda f: ["view", f / "nope"],
        "view a plan that is not JSON": lambda f: ["view", _write(f, "plan.json", "[")],
    }
    out = [Variant(cls, n, _cli(a), timeout=60) for n, a in cmds.items()]
    out += [Variant("viewer", n, _cli(a), timeout=30) for n, a in views.items()]
    return out


# --- plan.json ----------------------------------------------------------------------------


def _plan_fixture(folder: Path) -> bytes:
    from _sample_plan import sample_plan

    sample_plan().save(folder / "plan", pictures=False)
    return (folder / "plan" / "plan.json").read_bytes()


def plan_variants(data: bytes) -> list[Variant]:
    cls = "plan.json"
    out: list[Variant] = []

    def plan_ok(p) -> str | None:
        q = np.asarray(p.trajectory.q) if p.trajectory is not None else np.zeros((0, 12))
        if q.size and (q.ndim != 2 or q.shape[1] != 12 or not np.isfinite(q).all()):
            return f"trajectory q of shape {q.shape} or not finite"
        return None

    def at(bad: bytes):
        return lambda f: dualasm.Plan.load(_write(f, "plan.json", bad))

    for name, bad in _mutations(data, seed=17, flips=40, cuts=15):
        out.append(Variant(cls, name, at(bad), expect="either", check=plan_ok))
    edits = {
        "no status": lambda d: d.pop("status"),
        "an unknown status": lambda d: d.update(status="bogus"),
        "a newer schema version": lambda d: d.update(schema_version=999),
        "a schema version that is a string": lambda d: d.update(schema_version="1"),
        "a list": lambda d: d.clear(),
        "trajectory q of 11 columns": lambda d: d["trajectory"].update(
            q=[r[:11] for r in d["trajectory"]["q"]]
        ),
        "trajectory times decreasing": lambda d: d["trajectory"].update(
            t=d["trajectory"]["t"][::-1]
        ),
        "a NaN joint angle": lambda d: d["trajectory"]["q"][0].__setitem__(0, float("nan")),
        "a string joint angle": lambda d: d["trajectory"]["q"][0].__setitem__(0, "x"),
        "a pose of 3 rows": lambda d: _first_pose(d).pop(),
    }
    for name, edit in edits.items():
        dd = json.loads(data)
        try:
            edit(dd)
        except (KeyError, TypeError, IndexError, AttributeError):
            continue  # the sample plan has no such field
        text = json.dumps(dd if name != "a list" else [], allow_nan=True).encode()
        out.append(Variant(cls, name, at(text)))
    out.append(Variant(cls, "nested 100,000 deep", at(b"[" * 100000 + b"]" * 100000)))
    out.append(Variant(cls, "non-UTF-8", at(b'{"status": "\xff\xfe"}')))
    for name, make in _special_paths(".json").items():
        out.append(Variant(cls, f"path: {name}", lambda f, m=make: dualasm.Plan.load(m(f))))
    return out


def _first_pose(d):
    """The first 4×4 pose in a plan dict (a list of 4 lists of 4 numbers)."""
    stack = [d]
    while stack:
        x = stack.pop()
        if (
            isinstance(x, list)
            and len(x) == 4
            and all(isinstance(r, list) and len(r) == 4 for r in x)
        ):
            return x
        stack += list(x.values()) if isinstance(x, dict) else x if isinstance(x, list) else []
    raise KeyError("pose")


# --- hand files ---------------------------------------------------------------------------

HAND = ROOT / "meshes" / "robotiq_2f85"
_JSON_BAD = {"a string": "x", "-1": -1, "0": 0, "1e300": 1e300, "null": None, "true": True,
             "a list": [1, 2], "an object": {"a": 1}}  # fmt: skip


def _hand_variant(text: bytes | str) -> Callable[[Path], Any]:
    def run(f: Path):
        for mesh in HAND.glob("*.stl"):
            (f / mesh.name).symlink_to(mesh)
        return dualasm.Hand.from_json(_write(f, "hand.json", text))

    return run


def _hand_ok(hand) -> str | None:
    if not (0 <= hand.min_width < hand.max_width < 1.0):
        return f"jaw range {hand.min_width}..{hand.max_width} m"
    return None


def hand_variants() -> list[Variant]:
    cls = "hand files"
    base = json.loads((HAND / "hand.json").read_text())
    out: list[Variant] = []
    leaves = [(k,) for k, v in base.items() if not isinstance(v, (dict, list))]
    leaves += [("pad", k) for k in base["pad"]] + [("pieces", 2, k) for k in base["pieces"][2]]
    for path in leaves:
        for name, value in _JSON_BAD.items():
            d = json.loads(json.dumps(base))
            node = d
            for key in path[:-1]:
                node = node[key]
            node[path[-1]] = value
            label = ".".join(map(str, path))
            out.append(Variant(cls, f"{label} = {name}", _hand_variant(json.dumps(d)),
                               expect="either", check=_hand_ok))  # fmt: skip
    handmade = {
        "max_width below min_width": {**base, "max_width": 0.01, "min_width": 0.02},
        "no pieces": {**base, "pieces": []},
        "a piece mesh that is missing": {
            **base,
            "pieces": [{**base["pieces"][0], "mesh": "x.stl"}],
        },
        "a piece mesh that is a folder": {**base, "pieces": [{**base["pieces"][0], "mesh": "."}]},
        "a NaN max_width": {**base, "max_width": float("nan")},
        "a pad of negative length": {**base, "pad": {**base["pad"], "length": -0.01}},
        "moves = 2": {**base, "pieces": [{**base["pieces"][2], "moves": 2}]},
    }
    for name, d in handmade.items():
        out.append(Variant(cls, name, _hand_variant(json.dumps(d))))
    out.append(Variant(cls, "not JSON", _hand_variant("{")))
    out.append(Variant(cls, "non-UTF-8", _hand_variant(b'{"name": "\xff"}')))
    out.append(Variant(cls, "nested 100,000 deep", _hand_variant("[" * 100000 + "]" * 100000)))
    data = (HAND / "hand.json").read_bytes()
    for name, bad in _mutations(data, seed=19, flips=25, cuts=10):
        out.append(Variant(cls, name, _hand_variant(bad), expect="either", check=_hand_ok))
    for name, make in _special_paths(".json").items():
        out.append(Variant(cls, f"path: {name}", lambda f, m=make: dualasm.Hand.from_json(m(f))))
    return out


# --- SRDF files ---------------------------------------------------------------------------

SRDF = ROOT / "urdf" / "nextage_open_2f85.srdf"


def _srdf_variant(text: bytes | str) -> Callable[[Path], Any]:
    def run(f: Path):
        from dualasm.robot import read_srdf

        robot = _robot()
        srdf = read_srdf(_write(f, "robot.srdf", text), robot.model)
        return dualasm._core.initial_pose(robot.model, srdf)

    return run


def _pose_ok(q) -> str | None:
    q = np.asarray(q)
    return None if q.shape == (12,) and np.isfinite(q).all() else f"initial pose {q!r}"


def srdf_variants() -> list[Variant]:
    cls = "SRDF files"
    text = SRDF.read_text()
    first = '<joint name="RARM_JOINT0" value="-0.010471975511965976"/>'
    assert first in text

    def initial(value: str) -> str:
        return text.replace(first, f'<joint name="RARM_JOINT0" value="{value}"/>')

    out: list[Variant] = []
    handmade = {
        "an unknown link in a disabled pair": text.replace(
            "</robot>", '<disable_collisions link1="NOPE" link2="WAIST" reason="x"/></robot>'
        ),
        "an unknown joint in a group state": text.replace(
            "</robot>",
            '<group_state name="s" group="g"><joint name="NOPE" value="0"/></group_state></robot>',
        ),
        "a NaN joint value in the initial state": initial("nan"),
        "an initial joint value out of its limits": initial("99"),
        "an initial joint value that is text": initial("x"),
        "60,000 nested elements": text.replace(
            "</robot>", "<a>" * 60000 + "</a>" * 60000 + "</robot>"
        ),
        "no robot element": "<robut/>",
        "empty": "",
        "not XML": "<robot",
    }
    for name, t in handmade.items():
        out.append(Variant(cls, name, _srdf_variant(t)))
    for name, bad in _mutations(SRDF.read_bytes(), seed=23, flips=20, cuts=10):
        out.append(Variant(cls, name, _srdf_variant(bad), expect="either", check=_pose_ok))
    return out


# --- the whole catalogue ------------------------------------------------------------------


def catalogue(workdir: Path) -> list[Variant]:
    """Every variant, in class order; the fixtures (a grasp DB, a plan) are made in
    ``workdir``."""
    (workdir / "fixtures").mkdir(exist_ok=True)
    return [
        *mesh_variants(),
        *urdf_variants(),
        *task_variants(),
        *grasp_db_variants(_grasp_db_fixture(workdir / "fixtures")),
        *api_variants(),
        *cli_variants(),
        *plan_variants(_plan_fixture(workdir / "fixtures")),
        *hand_variants(),
        *srdf_variants(),
    ]


def main(argv: list[str] | None = None) -> int:
    """Runs the catalogue (or some classes of it) and writes the outcomes as JSON lines."""
    import argparse
    import shutil
    import sys

    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--class", dest="classes", action="append", help="only this class")
    p.add_argument("--jobs", type=int, default=os.cpu_count() or 1)
    p.add_argument("--json", type=Path, required=True, help="write the outcomes here")
    args = p.parse_args(argv)
    import warnings

    warnings.simplefilter("ignore")  # MeshWarnings on odd meshes are answers, not outcomes
    root = Path(tempfile.mkdtemp(prefix="dualasm-sweep-"))
    try:
        variants = [v for v in catalogue(root) if not args.classes or v.cls in args.classes]
        if not variants:
            print(f"no variants in {args.classes}", file=sys.stderr)
            return 2
        outcomes = run_all(variants, root, jobs=args.jobs)
    finally:
        shutil.rmtree(root, ignore_errors=True)
    with open(args.json, "w") as f:
        for o in outcomes:
            row = {"class": o.variant.cls, "name": o.variant.name, "kind": o.kind,
                   "detail": o.detail, "seconds": round(o.seconds, 3)}  # fmt: skip
            f.write(json.dumps(row) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
