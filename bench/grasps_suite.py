"""Grasp planning over a suite of generated objects (issue 13, "Benchmarks").

    python bench/grasps_suite.py [--quick] [--json out.json]

Objects (metres, made here with trimesh / manifold3d): boxes with edges 5-80 mm, cylinders
of 5-80 mm diameter at 16, 64 and 256 sides, spheres, plates 2-12 mm thick, rings,
L-brackets, a cone, a hex prism and a capsule; plus the ``pybullet_data`` meshes (duck,
teddy, bunny, lego, mug, soccer ball, five ``random_urdfs``) scaled to 70 mm over their
largest extent, when the ``pybullet`` package is installed (the script says so when not).

Per object: triangles, grasps (default :class:`GraspPlannerSettings`, one worker, the
process pinned to one core), planning time, and per stable placement (at most 4, most
probable first, :func:`dualasm.placement.stable_placements`) the grasps whose hand clears
the table: every vertex of every hand piece (at the grasp's jaw width) at or above the
table top. Then the issue's targets, each PASS or MISS:

- every object that fits the 85 mm jaw in some direction (its smallest extent below the
  hand's max width) gets >= 20 grasps;
- every object >= 5 mm tall in its most probable placement has >= 1 table-clear grasp there;
- a cylinder's grasp count at 16, 64 and 256 sides is the same within 10 % (max - min over
  max), per diameter, for the mean count over seeds 0, 1, 2 (one seed's count varies by up
  to 15 % between seeds, as much as the target: tests/python/test_grasps_real_parts.py
  compares seed means too); the seed-0 spread is printed beside it;
- <= 1 s per object up to 20k triangles (one core; judged on the process's CPU time, which
  a loaded machine inflates less than the wall time, both printed).

``--quick``: a handful of objects (a few seconds), a smoke test whose figures mean little.
"""

from __future__ import annotations

import os

for _v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_v, "1")

import argparse  # noqa: E402
import json  # noqa: E402
import time  # noqa: E402
from dataclasses import dataclass  # noqa: E402

import numpy as np  # noqa: E402

MM = 1e-3
MIN_GRASPS = 20  # target: grasps of an object that fits the jaw
MIN_TALL = 5 * MM  # target: objects at least this tall have a table-clear grasp
CYL_SPREAD = 0.10  # target: grasp counts of a cylinder over its tessellations
CYL_SEEDS = (0, 1, 2)  # the cylinder target compares the mean count over these seeds
MAX_SECONDS = 1.0  # target: planning time per object up to MAX_TRIANGLES
MAX_TRIANGLES = 20_000
PYBULLET_SIZE = 70 * MM  # pybullet_data meshes are scaled to this largest extent


@dataclass
class Obj:
    name: str
    mesh: object  # trimesh.Trimesh, metres
    kind: str  # box | cylinder | sphere | plate | ring | bracket | other | pybullet
    group: str = ""  # cylinders: the diameter they share


def _manifold_mesh(m):
    import trimesh

    out = m.to_mesh()
    return trimesh.Trimesh(np.asarray(out.vert_properties)[:, :3], np.asarray(out.tri_verts))


def _cylinder(d_mm: float, h_mm: float, sides: int):
    from manifold3d import Manifold

    return _manifold_mesh(Manifold.cylinder(h_mm * MM, d_mm * MM / 2, d_mm * MM / 2, sides))


def _ring(od_mm: float, id_mm: float, h_mm: float, sides: int = 64):
    from manifold3d import Manifold

    outer = Manifold.cylinder(h_mm * MM, od_mm * MM / 2, od_mm * MM / 2, sides)
    inner = Manifold.cylinder(h_mm * MM + 2 * MM, id_mm * MM / 2, id_mm * MM / 2, sides)
    return _manifold_mesh(outer - inner.translate([0, 0, -MM]))


def _bracket(leg_mm: float, width_mm: float, t_mm: float):
    from manifold3d import Manifold

    a = Manifold.cube([leg_mm * MM, width_mm * MM, t_mm * MM])
    b = Manifold.cube([t_mm * MM, width_mm * MM, leg_mm * MM])
    return _manifold_mesh(a + b)


def generated(quick: bool) -> list[Obj]:
    import trimesh

    box = trimesh.creation.box
    if quick:
        return [
            Obj("box 20", box([0.02] * 3), "box"),
            *[
                Obj(f"cyl d20 h40 n{n}", _cylinder(20, 40, n), "cylinder", "d20")
                for n in (16, 64, 256)
            ],  # fmt: skip
            Obj("plate 4 mm", box([0.06, 0.04, 0.004]), "plate"),
            Obj("ring 40/30 h10", _ring(40, 30, 10), "ring"),
        ]
    out = [Obj(f"box {e}", box([e * MM] * 3), "box") for e in (5, 10, 20, 40, 60, 80)]
    out += [
        Obj("box 80x30x20", box([0.08, 0.03, 0.02]), "box"),
        Obj("box 30x30x60", box([0.03, 0.03, 0.06]), "box"),
    ]
    for d, h in ((5, 30), (12, 40), (20, 40), (40, 40), (80, 30)):
        out += [Obj(f"cyl d{d} h{h} n{n}", _cylinder(d, h, n), "cylinder", f"d{d}")
                for n in (16, 64, 256)]  # fmt: skip
    out += [Obj(f"sphere d{d}", trimesh.creation.icosphere(3, d * MM / 2), "sphere")
            for d in (10, 40, 70)]  # fmt: skip
    out += [Obj(f"plate {t} mm", box([0.06, 0.04, t * MM]), "plate") for t in (2, 4, 8, 12)]
    out += [
        Obj("ring 40/30 h10", _ring(40, 30, 10), "ring"),
        Obj("ring 60/40 h20", _ring(60, 40, 20), "ring"),
        Obj("L-bracket 40x20x4", _bracket(40, 20, 4), "bracket"),
        Obj("L-bracket 60x30x8", _bracket(60, 30, 8), "bracket"),
        Obj("cone d40 h40", trimesh.creation.cone(0.02, 0.04, sections=64), "other"),
        Obj("hex prism 30 AF h40", _cylinder(30 / np.cos(np.pi / 6), 40, 6), "other"),
        Obj("capsule d30 h40", trimesh.creation.capsule(0.04, 0.015, count=[32, 32]), "other"),
    ]
    return out


PYBULLET_FILES = [
    "duck.obj", "teddy2_VHACD_CHs.obj", "bunny.obj", "lego/lego.obj", "objects/mug.obj",
    "soccerball.obj", *[f"random_urdfs/{i:03d}/{i:03d}.obj" for i in range(5)],
]  # fmt: skip


def pybullet_objects() -> tuple[list[Obj], str]:
    """The pybullet_data meshes, scaled to PYBULLET_SIZE; and a note on what was skipped."""
    try:
        import pybullet_data
    except ImportError:
        return [], "pybullet_data meshes skipped: the pybullet package is not installed"
    import trimesh

    root = pybullet_data.getDataPath()
    out, missing = [], []
    for rel in PYBULLET_FILES:
        path = os.path.join(root, rel)
        if not os.path.isfile(path):
            missing.append(rel)
            continue
        m = trimesh.load(path, force="mesh")
        m.apply_scale(PYBULLET_SIZE / float(m.extents.max()))
        m.apply_translation(-m.bounds.mean(axis=0))
        out.append(Obj(os.path.splitext(os.path.basename(rel))[0], m, "pybullet"))
    note = f"pybullet_data meshes: {len(out)}" + (f" (missing: {missing})" if missing else "")
    return out, note


def table_clear(gs, hand, T_table_part: np.ndarray) -> int:
    """How many grasps of ``gs`` keep every hand vertex (each piece at the grasp's jaw
    width) at or above the table top z = 0 with the part at ``T_table_part``."""
    if len(gs.widths) == 0:
        return 0
    M = T_table_part @ np.asarray(gs.poses)  # (N, 4, 4) T_table_tcp
    r = M[:, 2, :]  # the z row
    widths = np.asarray(gs.widths)
    low = np.full(len(widths), np.inf)
    for piece in hand.pieces:
        T0 = piece.transform(0.0)
        v = piece.vertices @ T0[:3, :3].T  # rotation only; the jaw moves the piece along y
        z = v @ r[:, :3].T + (r[:, 1] * piece.moves * widths / 2 + r[:, 3])[None, :]
        low = np.minimum(low, z.min(axis=0))
    return int(np.count_nonzero(low >= -1e-6))


def run(objs: list[Obj]):
    from dualasm.grasps import GraspPlannerSettings, Hand, plan_grasps
    from dualasm.placement import stable_placements

    hand = Hand.robotiq_2f85()
    plan_grasps(objs[0].mesh, hand=hand)  # warm-up: imports and caches
    rows = []
    for o in objs:
        raw = (np.asarray(o.mesh.vertices), np.asarray(o.mesh.faces))
        t0, c0 = time.perf_counter(), time.process_time()
        gs = plan_grasps(raw, hand=hand, workers=1, name=o.name)
        dt, cpu = time.perf_counter() - t0, time.process_time() - c0
        try:
            places = stable_placements(raw)
        except Exception as e:  # a degenerate hull: no placement
            places, why = [], str(e)
        else:
            why = ""
        seed_counts = [len(gs.widths)]
        if o.kind == "cylinder":
            for seed in CYL_SEEDS[1:]:
                more = plan_grasps(
                    raw, hand=hand, workers=1, name=o.name,
                    settings=GraspPlannerSettings(seed=seed),
                )  # fmt: skip
                seed_counts.append(len(more.widths))
        clear = [table_clear(gs, hand, p.T_table_part) for p in places]
        heights = [
            float((p.T_table_part[:3, :3] @ raw[0].T + p.T_table_part[:3, 3:4])[2].max())
            for p in places
        ]
        rows.append(
            {
                "name": o.name,
                "kind": o.kind,
                "group": o.group,
                "triangles": len(raw[1]),
                "min_extent": float(min(o.mesh.extents)),
                "grasps": len(gs.widths),
                "seed_grasps": seed_counts,
                "seconds": dt,
                "cpu_seconds": cpu,
                "placements": [
                    {"probability": p.probability, "height": h, "clear": c}
                    for p, h, c in zip(places, heights, clear)
                ],
                "note": why or (gs.message if len(gs.widths) == 0 else ""),
            }
        )
    return rows, hand


def targets(rows, hand) -> list[tuple[str, bool, str]]:
    fits = [r for r in rows if r["min_extent"] < hand.max_width]
    few = [f"{r['name']} ({r['grasps']})" for r in fits if r["grasps"] < MIN_GRASPS]
    tall = [r for r in rows if r["placements"] and r["placements"][0]["height"] >= MIN_TALL]
    unclear = [r["name"] for r in tall if r["placements"][0]["clear"] < 1]
    groups: dict[str, list[float]] = {}
    firsts: dict[str, list[int]] = {}
    for r in rows:
        if r["kind"] == "cylinder":
            groups.setdefault(r["group"], []).append(float(np.mean(r["seed_grasps"])))
            firsts.setdefault(r["group"], []).append(r["grasps"])

    def spread_of(gr):
        return {g: (max(c) - min(c)) / max(max(c), 1) for g, c in gr.items() if len(c) > 1}

    spread, spread0 = spread_of(groups), spread_of(firsts)
    wide = [f"{g} {s * 100:.1f} %" for g, s in spread.items() if s > CYL_SPREAD]
    timed = [r for r in rows if r["triangles"] <= MAX_TRIANGLES]
    slow = [f"{r['name']} ({r['cpu_seconds']:.2f} s)" for r in timed
            if r["cpu_seconds"] > MAX_SECONDS]  # fmt: skip
    worst = max((r["cpu_seconds"] for r in timed), default=0.0)
    spreads = ", ".join(
        f"{g} {s * 100:.1f} % (seed 0: {spread0[g] * 100:.1f} %)" for g, s in sorted(spread.items())
    )
    return [
        (f">= {MIN_GRASPS} grasps for every object that fits the jaw ({len(fits)} objects)",
         not few, "misses: " + ", ".join(few) if few else ""),
        (f">= 1 table-clear grasp in the most probable placement, objects >= 5 mm tall "
         f"({len(tall)})", not unclear, "misses: " + ", ".join(unclear) if unclear else ""),
        (f"cylinder grasp counts at 16/64/256 sides within {CYL_SPREAD * 100:.0f} % (mean of "
         f"seeds {', '.join(map(str, CYL_SEEDS))}: {spreads})",
         not wide, "misses: " + ", ".join(wide) if wide else ""),
        (f"<= {MAX_SECONDS:g} s per object up to {MAX_TRIANGLES // 1000}k triangles (CPU, "
         f"worst {worst:.2f} s)", not slow, "misses: " + ", ".join(slow) if slow else ""),
    ]  # fmt: skip


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="a handful of objects (smoke test)")
    ap.add_argument("--json", help="also write the rows and targets to this JSON file")
    args = ap.parse_args(argv)
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {sorted(os.sched_getaffinity(0))[0]})

    objs = generated(args.quick)
    if args.quick:
        note = "pybullet_data meshes skipped (--quick)"
    else:
        extra, note = pybullet_objects()
        objs += extra
    rows, hand = run(objs)

    print(f"{'object':<24} {'tri':>6} {'grasps':>6} {'plan ms':>8} {'cpu ms':>7}  table-clear "
          "per placement (probability, height mm)")  # fmt: skip
    for r in rows:
        places = "  ".join(
            f"{p['clear']} ({p['probability']:.2f}, {p['height'] * 1e3:.0f})"
            for p in r["placements"]
        )
        tag = f"  [{r['note'][:60]}]" if r["note"] else ""
        print(f"{r['name']:<24} {r['triangles']:>6} {r['grasps']:>6} {r['seconds'] * 1e3:>8.0f}"
              f" {r['cpu_seconds'] * 1e3:>7.0f}  {places or '-'}{tag}")  # fmt: skip
    print(f"{len(rows)} objects; {note}")
    checks = targets(rows, hand)
    print("targets (issue 13):")
    for text, ok, detail in checks:
        print(f"  {'PASS' if ok else 'MISS'}  {text}{'; ' + detail if detail else ''}")
    print("(python, one core, default GraspPlannerSettings, Robotiq 2F-85)")
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"rows": rows, "targets": [list(c) for c in checks]}, f, indent=1)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
