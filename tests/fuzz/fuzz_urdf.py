"""Fuzz the URDF loader: dualasm.Robot.from_urdf on the input bytes as urdf/robot.urdf.

The folder mirrors the repository (meshes/ beside urdf/), so the bundled Nextage URDF and
its ``../meshes/...`` collision meshes load as a seed.
"""

from pathlib import Path

from _common import fuzz

import dualasm

MESHES = Path(__file__).resolve().parents[2] / "meshes"


def one_input(data: bytes, folder: Path) -> None:
    (folder / "meshes").symlink_to(MESHES)
    (folder / "urdf").mkdir()
    path = folder / "urdf" / "robot.urdf"
    path.write_bytes(data)
    dualasm.Robot.from_urdf(path)


if __name__ == "__main__":
    fuzz(one_input)
