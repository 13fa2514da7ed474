"""The parts of the grasp-planner regression reference (tests/python/data/grasps_reference.npz).

    python tests/python/_grasp_reference.py OUT.npz

writes each part's default grasp set (poses, widths, scores). The stored file was written
by the planner before its speed-ups (commit 90c9f46, main): the faster planner must give the
same grasps (test_grasps_reference.py).
"""

from __future__ import annotations

import os
import sys

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
REFERENCE = os.path.join(HERE, "data", "grasps_reference.npz")


def parts() -> dict:
    """name -> (vertices (V, 3) m, faces (F, 3)): generated solids and bundled parts that
    exercise both contact sources, edge margins and the score's ray casts."""
    import trimesh

    out = {
        "box 40x30x20": trimesh.creation.box([0.04, 0.03, 0.02]),
        "cylinder d20 n256": trimesh.creation.cylinder(0.01, 0.04, sections=256),
        "capsule d30": trimesh.creation.capsule(0.04, 0.015, count=[32, 32]),
    }
    for rel in ("gear_shaft/gear.stl", "hex_nut/nut.stl", "fine_pin/pin.stl"):
        path = os.path.join(ROOT, "meshes", "parts", rel)
        if os.path.isfile(path):
            out[rel] = trimesh.load(path, force="mesh")
    return {k: (np.asarray(m.vertices), np.asarray(m.faces)) for k, m in out.items()}


def grasp_sets() -> dict:
    from dualasm.grasps import Hand, plan_grasps

    hand = Hand.robotiq_2f85()
    out = {}
    for name, raw in parts().items():
        gs = plan_grasps(raw, hand=hand, workers=1, name="part")
        out[name] = (np.asarray(gs.poses), np.asarray(gs.widths), np.asarray(gs.scores))
    return out


if __name__ == "__main__":
    sets = grasp_sets()
    arrays = {}
    for name, (poses, widths, scores) in sets.items():
        arrays[f"{name}|poses"], arrays[f"{name}|widths"] = poses, widths
        arrays[f"{name}|scores"] = scores
        print(name, len(widths))
    np.savez_compressed(sys.argv[1], **arrays)
