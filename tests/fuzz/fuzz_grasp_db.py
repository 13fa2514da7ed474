"""Fuzz the grasp-DB reader: dualasm.grasps.GraspDB on the input bytes as a DB file, then
every read: list, load of each set, find_part, the integrity check.

The seeds are small good DB files (tests/fuzz/make_grasp_db.py), so the fuzzer's mutations
are corrupted copies of them.
"""

from pathlib import Path

from _common import fuzz

from dualasm.grasps import GraspDB


def one_input(data: bytes, folder: Path) -> None:
    path = folder / "grasps.sqlite"
    path.write_bytes(data)
    with GraspDB(path, timeout=1.0) as db:
        for info in db.list():
            db.load(info.set_id)
            db.find_part(info.part_name)
        db.check()


if __name__ == "__main__":
    fuzz(one_input)
