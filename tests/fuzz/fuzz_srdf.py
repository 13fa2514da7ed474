"""Fuzz the SRDF reader: dualasm.robot.read_srdf on the input bytes, against the bundled Nextage
model (loaded once), and the initial pose it gives (dualasm._core.initial_pose)."""

from pathlib import Path

from _common import fuzz

import dualasm
from dualasm.robot import read_srdf

MODEL = dualasm.Robot.nextage().model


def one_input(data: bytes, folder: Path) -> None:
    path = folder / "robot.srdf"
    path.write_bytes(data)
    dualasm._core.initial_pose(MODEL, read_srdf(path, MODEL))


if __name__ == "__main__":
    fuzz(one_input)
