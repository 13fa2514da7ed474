"""Fuzz plan.json loading: dualasm.Plan.load on the input bytes as plan.json, and
dualasm.Plan.from_dict on whatever JSON the bytes hold."""

import json
from pathlib import Path

from _common import fuzz

import dualasm


def one_input(data: bytes, folder: Path) -> None:
    path = folder / "plan.json"
    path.write_bytes(data)
    try:
        dualasm.Plan.load(path)
    finally:  # from_dict also for a dict that load() turned away before from_dict
        try:
            d = json.loads(data)
        except (ValueError, RecursionError):  # not JSON: load() must have said so
            d = None
        if isinstance(d, dict):
            dualasm.Plan.from_dict(d, base_dir=folder)


if __name__ == "__main__":
    fuzz(one_input)
