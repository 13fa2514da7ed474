"""Fuzz the mesh loaders: dualasm.load_mesh and dualasm.grasps.load_part on STL, OBJ, OFF,
PLY and COLLADA bytes.

The first input byte picks the format (the file's extension, which is how assimp chooses
its importer): "s" STL, "o" OBJ, "f" OFF, "p" PLY, "d" DAE, any other byte b the
``b % 5``-th of those. The rest of the input is the file.
"""

import re
from pathlib import Path

from _common import fuzz

import dualasm
from dualasm.grasps import load_part

FORMATS = ("stl", "obj", "off", "ply", "dae")
BY_LETTER = {"s": "stl", "o": "obj", "f": "off", "p": "ply", "d": "dae"}
PLY_ELEMENT = re.compile(rb"^element\s+\S+\s+(\d+)", re.MULTILINE)


def known_finding(ext: str, content: bytes) -> bool:
    """Inputs of a known, unfixed class (see tests/fuzz/findings/README.md), skipped so the
    harness looks for new ones: a PLY header declaring more elements than the file has
    bytes makes assimp allocate for all of them (10**11 vertices: > 2 GB, out of memory),
    in C++ before any check of ours (issue 14; reproducer: findings/mesh-oom-ply-vertex-count).
    (Binary PLY and short OFF files, which aborted the process in assimp's triangulation, are
    rejected by its validation step now and fuzzed like the rest.)"""
    # assimp falls back to content sniffing when the extension's importer refuses a file.
    if ext == "ply" or b"ply" in content[:64]:
        header = content.split(b"end_header", 1)[0]
        return any(int(n) > len(content) for n in PLY_ELEMENT.findall(header))
    return False


def one_input(data: bytes, folder: Path) -> None:
    if not data:
        return
    ext = BY_LETTER.get(chr(data[0]), FORMATS[data[0] % len(FORMATS)])
    if known_finding(ext, data[1:]):
        return
    path = folder / f"part.{ext}"
    path.write_bytes(data[1:])
    try:
        dualasm.load_mesh(path)
    finally:  # load_part checks more (face indices, scale): run it whatever load_mesh said
        load_part(path)


if __name__ == "__main__":
    fuzz(one_input)
