#!/usr/bin/env python3
"""Generate the sample assemblies in meshes/parts/ (metres, watertight STL + JSON).

- peg_hole/: a 60 x 60 x 40 mm block with a through bore of diameter 20 mm (1 mm
  entry chamfer) and a peg of diameter 19.6 mm x 60 mm (1 mm / 0.5 mm chamfers),
  inserted 25 mm; the peg leaves along +z of the block.
- bracket_block/: a 60 x 40 x 40 mm block with a 12 mm wide, 6 mm deep groove across
  its top and two blind holes (diameter 5 mm) in its +x face, and an 8 mm thick, 30 mm
  wide L-bracket that sits on the block: a rib in the groove, the plate running 45 mm
  past the block's +x face to a 45 mm leg standing up; it leaves along +z.

Issue 13's bundled tasks (each folder also holds a hand-written task.toml):

- hex_nut/: a part under 20 mm tall: a 16 mm hex nut onto a pin on a collar of a block.
- key_slot/: a thin plate: a 3 mm key into a 3.6 mm slot across a block's top.
- fine_pin/: a 12.0 mm pin of 128 sides in a 12.2 mm hole (0.2 mm clearance).
- cap_post/: a cap (20.6 mm cavity) pushed over a 20 mm post.
- gear_shaft/: a 12-tooth spur gear (bore 8.4 mm) onto an 8 mm shaft with a collar.
- flat_block/: a 14 mm block with a bore and a peg: plans only with placement = "auto".
- wide_cap/: cap_post with a 60 mm cap; its task plans only with two place-and-regrasps.

An STL is rewritten only when its solid changed (another manifold3d orders triangles
differently), so the committed meshes, the grasp DB's keys, stay byte-identical.

Part frames (see meshes/parts/README.md): block and peg origin at the bottom-face
centre, z up; bracket origin at the centre of its seating face (underside of the top
plate, above the rib), z up (away from the block), x towards the leg.

Initial poses are in the robot (WAIST) frame, resting on a table whose top surface is
at z = TABLE_Z; the base part is placed for the right arm (y < 0), the other for the
left arm (y > 0).  Top-down grasps at these places are reachable by both arms (checked
with pinocchio IK on urdf/nextage_open_2f85.urdf, see meshes/parts/README.md).

Run:  python tools/make_parts.py [NAME ...]   (default: every assembly)
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import trimesh
from manifold3d import Manifold

REPO = Path(__file__).resolve().parents[1]
OUT = REPO / "meshes" / "parts"
SEGMENTS = 48  # facets of every round feature (bore and peg share the phase)

S45 = 0.7071067811865476  # sin(45 deg)
TABLE_Z = -0.19  # table top in the WAIST frame (the floor is at z = -0.97); low enough that
# the 2F-85 fingertips clear it at the Nextage initial pose (they reach z = -0.163 there)
TABLE = {
    "height": TABLE_Z,
    "size": [0.8, 1.4],
    "center_xy": [0.55, 0.0],
    "frame": "WAIST",
    "note": "height: z of the table top surface in the WAIST frame (m); size: x, y extent "
    "(m) of the top, centred at center_xy; the floor is at z = -0.97",
}
RIGHT_XY = (0.40, -0.18)  # base part, right arm
LEFT_XY = (0.40, 0.18)  # other part, left arm


def box(x0, x1, y0, y1, z0, z1) -> Manifold:
    return Manifold.cube([x1 - x0, y1 - y0, z1 - z0]).translate([x0, y0, z0])


def cyl_z(r0: float, r1: float, z0: float, z1: float, segments: int = SEGMENTS) -> Manifold:
    """Frustum along z from radius r0 at z0 to r1 at z1 (vertices on the radius)."""
    return Manifold.cylinder(z1 - z0, r0, r1, segments).translate([0, 0, z0])


def cyl_x(r: float, x0: float, x1: float, y: float, z: float) -> Manifold:
    c = Manifold.cylinder(x1 - x0, r, r, 32)  # along z, then turned onto +x
    return c.rotate([0, 90, 0]).translate([x0, y, z])


def to_trimesh(m: Manifold) -> trimesh.Trimesh:
    mesh = m.to_mesh()
    t = trimesh.Trimesh(
        np.asarray(mesh.vert_properties)[:, :3], np.asarray(mesh.tri_verts), process=True
    )
    assert t.is_watertight and t.is_winding_consistent and t.volume > 0
    return t


def peg_hole() -> tuple[dict[str, Manifold], dict]:
    r_bore, r_peg = 0.010, 0.0098
    block = box(-0.03, 0.03, -0.03, 0.03, 0.0, 0.04)
    bore = cyl_z(r_bore, r_bore, -0.001, 0.039) + cyl_z(r_bore, r_bore + 0.0015, 0.039, 0.0405)
    block = block - bore
    peg = (
        cyl_z(r_peg - 0.001, r_peg, 0.0, 0.001)
        + cyl_z(r_peg, r_peg, 0.001, 0.0595)
        + cyl_z(r_peg, r_peg - 0.0005, 0.0595, 0.060)
    )
    spec = {
        "base": "block",
        "other": "peg",
        "parts": {"block": "block.stl", "peg": "peg.stl"},
        "T_base_other": {"xyz": [0.0, 0.0, 0.015], "quat_xyzw": [0.0, 0.0, 0.0, 1.0]},
        "direction": [0.0, 0.0, 1.0],
        "retreat": 0.07,
        "initial_poses": {
            "block": {"xyz": [*RIGHT_XY, TABLE_Z], "quat_xyzw": [0.0, 0.0, 0.0, 1.0]},
            "peg": {"xyz": [*LEFT_XY, TABLE_Z], "quat_xyzw": [0.0, 0.0, 0.0, 1.0]},
        },
    }
    return {"block": block, "peg": peg}, spec


def bracket_block() -> tuple[dict[str, Manifold], dict]:
    block = box(-0.03, 0.03, -0.02, 0.02, 0.0, 0.04)
    block = block - box(-0.006, 0.006, -0.021, 0.021, 0.034, 0.041)  # groove along y
    for y in (-0.01, 0.01):
        block = block - cyl_x(0.0025, 0.018, 0.031, y, 0.02)  # blind holes, 12 mm deep
    # bracket frame: origin at the seating face centre (block top, z = 0.04 in block), x
    # towards the leg. An L: a 30 mm wide (y) plate on the block, 10 mm narrower than it so
    # fingers on the block's +-y faces clear it, with a rib in the groove; the plate runs
    # 45 mm past the block's +x face to a 45 mm leg standing up, where the other hand holds
    # it clear of the block.
    w = 0.015
    plate = box(-0.030, 0.075, -w, w, 0.0, 0.008)
    leg = box(0.067, 0.075, -w, w, 0.008, 0.053)
    rib = box(-0.0055, 0.0055, -w, w, -0.0055, 0.0)
    bracket = plate + leg + rib
    for y in (-0.007, 0.007):
        bracket = bracket - cyl_x(0.003, 0.066, 0.076, y, 0.040)  # two 6 mm holes in the leg
    spec = {
        "base": "block",
        "other": "bracket",
        "parts": {"block": "block.stl", "bracket": "bracket.stl"},
        "T_base_other": {"xyz": [0.0, 0.0, 0.04], "quat_xyzw": [0.0, 0.0, 0.0, 1.0]},
        "direction": [0.0, 0.0, 1.0],
        "retreat": 0.07,
        "initial_poses": {
            # turned 90 deg about z: its 40 mm faces then face world +-x, so a top-down grasp
            # closes along world x (closing along world y from above needs a JOINT5 angle
            # beyond Nextage's limit)
            "block": {"xyz": [*RIGHT_XY, TABLE_Z], "quat_xyzw": [0.0, 0.0, S45, S45]},
            # standing on its rib, turned -90 deg about z (leg towards the robot's centre):
            # a top-down grasp across the leg then closes along world x
            "bracket": {"xyz": [*LEFT_XY, TABLE_Z + 0.0055], "quat_xyzw": [0.0, 0.0, -S45, S45]},
        },
    }
    return {"block": block, "bracket": bracket}, spec


def pose(xyz, quat_xyzw=(0.0, 0.0, 0.0, 1.0)) -> dict:
    return {"xyz": [float(v) for v in xyz], "quat_xyzw": [float(v) for v in quat_xyzw]}


def on_top(base: str, other: str, files: dict, z: float) -> dict:
    """The spec of an assembly whose other part goes onto / into the base along +z of the
    base, its frame at z above the base's bottom; both parts upright on the table."""
    return {
        "base": base,
        "other": other,
        "parts": files,
        "T_base_other": pose([0.0, 0.0, z]),
        "direction": [0.0, 0.0, 1.0],
        "retreat": 0.07,
        "initial_poses": {
            base: pose([*RIGHT_XY, TABLE_Z]),
            other: pose([*LEFT_XY, TABLE_Z]),
        },
    }


def stepped_pin(r_collar: float, collar: float, r_pin: float, length: float, z0: float):
    """A collar (radius r_collar, collar tall) from z0 and a pin (r_pin) length above it,
    0.5 mm chamfer at the pin's top; the parts that slide on rest on the collar."""
    top = z0 + collar + length
    return (
        cyl_z(r_collar, r_collar, z0 - 0.001, z0 + collar)
        + cyl_z(r_pin, r_pin, z0 + collar - 0.0005, top - 0.0005)
        + cyl_z(r_pin, r_pin - 0.0005, top - 0.0005, top)
    )


def hex_nut() -> tuple[dict[str, Manifold], dict]:
    """A part under 20 mm tall: a 16 mm tall hex nut (24 mm across flats, bore 10.6 mm)
    onto a 10 mm pin that stands on a 5 mm collar on a 50 x 50 x 40 block."""
    block = box(-0.025, 0.025, -0.025, 0.025, 0.0, 0.04) + stepped_pin(0.007, 0.005, 0.005,
                                                                       0.025, 0.04)  # fmt: skip
    flats = 0.012 / np.cos(np.pi / 6)  # circumradius of the hexagon
    nut = Manifold.cylinder(0.016, flats, flats, 6).rotate([0, 0, 30])  # flats facing +-x
    nut = nut - cyl_z(0.0053, 0.0053, -0.001, 0.017)
    nut = nut - cyl_z(0.0068, 0.0053, -0.001, 0.0005)  # entry chamfer
    spec = on_top("block", "nut", {"block": "block.stl", "nut": "nut.stl"}, 0.0455)
    return {"block": block, "nut": nut}, spec


def key_slot() -> tuple[dict[str, Manifold], dict]:
    """A thin plate: a 3 mm key (44 x 36 mm) into a 3.6 mm slot, 16 mm deep, running along
    y across the top of a 60 x 50 x 40 block. Key frame: bottom-edge centre, x through its
    thickness, y along it, z up; it stands on that edge."""
    block = box(-0.03, 0.03, -0.025, 0.025, 0.0, 0.04)
    block = block - box(-0.0018, 0.0018, -0.026, 0.026, 0.024, 0.041)
    # a 45 deg lead-in along the slot's mouth: a square prism along y, on its edge
    block = block - Manifold.cylinder(0.052, 0.0028, 0.0028, 4).rotate([90, 0, 0]).translate(
        [0, 0.026, 0.040]
    )
    key = box(-0.0015, 0.0015, -0.022, 0.022, 0.0005, 0.036)
    key = key + box(-0.001, 0.001, -0.0215, 0.0215, 0.0, 0.0005)  # a 2 mm wide leading edge
    spec = on_top("block", "key", {"block": "block.stl", "key": "key.stl"}, 0.025)
    return {"block": block, "key": key}, spec


FINE_SIDES = 128  # the fine pin and its hole: 128 sides, same phase
FINE_R_PIN, FINE_R_HOLE = 0.006, 0.0061  # 12.0 mm pin in a 12.2 mm hole: 0.2 mm clearance


def fine_pin() -> tuple[dict[str, Manifold], dict]:
    """A 12 mm pin of 128 sides, 60 mm long, in a 12.2 mm through hole (same tessellation,
    1 mm entry chamfer) of a 50 x 50 x 40 block, inserted 25 mm."""
    n, rp, rh = FINE_SIDES, FINE_R_PIN, FINE_R_HOLE
    block = box(-0.025, 0.025, -0.025, 0.025, 0.0, 0.04)
    block = block - cyl_z(rh, rh, -0.001, 0.039, n) - cyl_z(rh, rh + 0.001, 0.039, 0.0401, n)
    pin = (
        cyl_z(rp - 0.0005, rp, 0.0, 0.0005, n)
        + cyl_z(rp, rp, 0.0005, 0.0595, n)
        + cyl_z(rp, rp - 0.0005, 0.0595, 0.060, n)
    )
    spec = on_top("block", "pin", {"block": "block.stl", "pin": "pin.stl"}, 0.015)
    return {"block": block, "pin": pin}, spec


def cap_post() -> tuple[dict[str, Manifold], dict]:
    """A cap (28 mm across, 22 mm tall, a 20.6 mm cavity 18 mm deep, 64 sides) onto a
    20 mm post, 20 mm tall on a 50 x 50 x 40 block; the cap stands on its rim. Its rim
    stops 2 mm above the block."""
    block = box(-0.025, 0.025, -0.025, 0.025, 0.0, 0.04)
    block = block + cyl_z(0.010, 0.010, 0.039, 0.0595, 64) + cyl_z(0.010, 0.0095, 0.0595,
                                                                    0.060, 64)  # fmt: skip
    cap = cyl_z(0.014, 0.014, 0.0, 0.0215, 64) + cyl_z(0.014, 0.0135, 0.0215, 0.022, 64)
    cap = cap - cyl_z(0.0103, 0.0103, -0.001, 0.018, 64) - cyl_z(0.0113, 0.0103, -0.001,
                                                                  0.0, 64)  # fmt: skip
    spec = on_top("block", "cap", {"block": "block.stl", "cap": "cap.stl"}, 0.0425)
    return {"block": block, "cap": cap}, spec


def gear_profile(teeth: int, r_root: float, r_tip: float, tip_frac: float) -> list:
    """A spur gear outline: ``teeth`` trapezoid teeth, tip lands (arcs of 4 segments)
    ``tip_frac`` of the pitch angle wide, root arcs between them."""
    pitch = 2 * np.pi / teeth
    pts = []
    for i in range(teeth):
        c = i * pitch
        root = np.linspace(c - pitch / 2, c - pitch * (tip_frac / 2 + 0.12), 3)
        tip = np.linspace(c - pitch * tip_frac / 2, c + pitch * tip_frac / 2, 5)
        pts += [(r_root * np.cos(a), r_root * np.sin(a)) for a in root]
        pts += [(r_tip * np.cos(a), r_tip * np.sin(a)) for a in tip]
        pts += [(r_root * np.cos(c + pitch * (tip_frac / 2 + 0.12)),
                 r_root * np.sin(c + pitch * (tip_frac / 2 + 0.12)))]  # fmt: skip
    return pts


def gear_shaft() -> tuple[dict[str, Manifold], dict]:
    """A 12-tooth spur gear (48 mm over the tips, 12 mm thick, bore 8.4 mm) onto an 8 mm
    shaft that stands on a 6 mm collar on a 50 x 50 x 40 block."""
    from manifold3d import CrossSection

    block = box(-0.025, 0.025, -0.025, 0.025, 0.0, 0.04) + stepped_pin(0.008, 0.006, 0.004,
                                                                       0.022, 0.04)  # fmt: skip
    gear = CrossSection([gear_profile(12, 0.020, 0.024, 0.5)]).extrude(0.012)
    gear = gear - cyl_z(0.0042, 0.0042, -0.001, 0.013, 32)
    spec = on_top("block", "gear", {"block": "block.stl", "gear": "gear.stl"}, 0.0465)
    return {"block": block, "gear": gear}, spec


def flat_block() -> tuple[dict[str, Manifold], dict]:
    """A 40 x 40 x 14 mm block with a 12.6 mm through bore across its 14 mm (chamfered at
    the +z mouth), and a 12 mm peg (48 sides, 50 mm long) into it from +z, inserted 10 mm.
    Its task places the block with placement = "auto": +z up, every table grasp's palm is
    over the mouth; flipped, the assembly plans."""
    block = box(-0.02, 0.02, -0.02, 0.02, 0.0, 0.014)
    block = block - cyl_z(0.0063, 0.0063, -0.001, 0.015) - cyl_z(0.0073, 0.0063, 0.0134,
                                                                  0.0141)  # fmt: skip
    peg = (
        cyl_z(0.0055, 0.006, 0.0, 0.0005)
        + cyl_z(0.006, 0.006, 0.0005, 0.0495)
        + cyl_z(0.006, 0.0055, 0.0495, 0.050)
    )
    spec = on_top("block", "peg", {"block": "block.stl", "peg": "peg.stl"}, 0.004)
    return {"block": block, "peg": peg}, spec


def wide_cap() -> tuple[dict[str, Manifold], dict]:
    """cap_post's block and post with a wide cap: 60 mm across, 45 mm tall (64 sides), the
    same 20.6 mm cavity 18 mm deep, its rim 2.5 mm above the block. Its task lays the cap
    upside down beside the block, on the right arm's side: it plans only with two
    place-and-regrasps (turned onto its side where it lies, then moved to the table's
    middle); the task file's comments say why, from the funnel."""
    block = box(-0.025, 0.025, -0.025, 0.025, 0.0, 0.04)
    block = block + cyl_z(0.010, 0.010, 0.039, 0.0595, 64) + cyl_z(0.010, 0.0095, 0.0595,
                                                                    0.060, 64)  # fmt: skip
    cap = cyl_z(0.030, 0.030, 0.0, 0.0445, 64) + cyl_z(0.030, 0.0295, 0.0445, 0.045, 64)
    cap = cap - cyl_z(0.0103, 0.0103, -0.001, 0.018, 64) - cyl_z(0.0113, 0.0103, -0.001,
                                                                  0.0, 64)  # fmt: skip
    spec = on_top("block", "cap", {"block": "block.stl", "cap": "cap.stl"}, 0.0425)
    return {"block": block, "cap": cap}, spec


#: Every generated assembly: folder -> maker. The first two are the original samples.
ASSEMBLIES = {
    "peg_hole": peg_hole,
    "bracket_block": bracket_block,
    "hex_nut": hex_nut,
    "key_slot": key_slot,
    "fine_pin": fine_pin,
    "cap_post": cap_post,
    "gear_shaft": gear_shaft,
    "flat_block": flat_block,
    "wide_cap": wide_cap,
}


def same_geometry(path: Path, t: trimesh.Trimesh) -> bool:
    """Whether the STL at path holds the mesh t up to the order of its triangles (another
    manifold3d version orders and splits them differently from the same solid)."""
    if not path.is_file():
        return False
    old = trimesh.load(path, force="mesh")

    def key(m):
        return np.unique(np.round(np.asarray(m.vertices), 9), axis=0)

    ka, kb = key(old), key(t)
    return (
        len(old.faces) == len(t.faces)
        and ka.shape == kb.shape
        and bool(np.all(ka == kb))
        and abs(old.volume - t.volume) <= 1e-12
    )


def main(names=None) -> None:
    """Write the assemblies ``names`` (default: all). An STL is rewritten only when its
    solid changed, so the committed meshes (the grasp DB's keys) stay byte-identical."""
    for name in names or ASSEMBLIES:
        make = ASSEMBLIES[name]
        d = OUT / name
        d.mkdir(parents=True, exist_ok=True)
        parts, spec = make()
        for part, m in parts.items():
            t = to_trimesh(m)
            kept = same_geometry(d / f"{part}.stl", t)
            if not kept:
                t.export(d / f"{part}.stl")
            same = " (unchanged)" if kept else ""
            print(f"{name}/{part}.stl: {len(t.faces)} triangles, volume {t.volume * 1e6:.2f} cm3, "
                  f"bounds {np.round(t.bounds, 4).tolist()}{same}")  # fmt: skip
        out = {"unit": "m", **spec, "table": TABLE}
        (d / "assembly.json").write_text(json.dumps(out, indent=2) + "\n")


if __name__ == "__main__":
    import sys

    main(sys.argv[1:])
