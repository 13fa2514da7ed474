"""Fuzz the task-file loader: dualasm.task.load_task on the input bytes as task.toml.

The bundled parts' meshes sit beside the file (symlinks), so valid seeds get past the
mesh-path checks into the rest of the validator.
"""

from pathlib import Path

from _common import fuzz

from dualasm.task import load_task

PARTS = Path(__file__).resolve().parents[2] / "meshes" / "parts"
MESHES = {p.name: p for p in PARTS.glob("*/*.stl")}


def one_input(data: bytes, folder: Path) -> None:
    for name, target in MESHES.items():
        (folder / name).symlink_to(target)
    path = folder / "task.toml"
    path.write_bytes(data)
    load_task(path)


if __name__ == "__main__":
    fuzz(one_input)
