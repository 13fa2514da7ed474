"""Fuzz the hand.json reader: dualasm.Hand.from_json on the input bytes as hand.json.

The bundled Robotiq 2F-85's meshes are linked beside it, so the bundled hand.json (a seed) and
its mutations load real pieces; the C++ reader (nlohmann-json) is not instrumented.
"""

from pathlib import Path

from _common import fuzz

import dualasm

HAND = Path(__file__).resolve().parents[2] / "meshes" / "robotiq_2f85"


def one_input(data: bytes, folder: Path) -> None:
    for mesh in HAND.glob("*.stl"):
        (folder / mesh.name).symlink_to(mesh)
    path = folder / "hand.json"
    path.write_bytes(data)
    dualasm.Hand.from_json(path)


if __name__ == "__main__":
    fuzz(one_input)
