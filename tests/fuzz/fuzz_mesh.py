"""Fuzz the mesh loaders: dualasm.load_mesh and dualasm.grasps.load_part on STL, OBJ, OFF,
PLY and COLLADA bytes.

The first input byte picks the format (the file's extension, which is how assimp chooses
its importer): "s" STL, "o" OBJ, "f" OFF, "p" PLY, "d" DAE, any other byte b the
``b % 5``-th of those. The rest of the input is the file.
"""

from pathlib import Path

from _common import fuzz

import dualasm
from dualasm.grasps import load_part

FORMATS = ("stl", "obj", "off", "ply", "dae")
BY_LETTER = {"s": "stl", "o": "obj", "f": "off", "p": "ply", "d": "dae"}


def one_input(data: bytes, folder: Path) -> None:
    if not data:
        return
    ext = BY_LETTER.get(chr(data[0]), FORMATS[data[0] % len(FORMATS)])
    path = folder / f"part.{ext}"
    path.write_bytes(data[1:])
    try:
        dualasm.load_mesh(path)
    finally:  # load_part checks more (face indices, scale): run it whatever load_mesh said
        load_part(path)


if __name__ == "__main__":
    fuzz(one_input)
