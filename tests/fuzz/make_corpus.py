"""Writes the seed corpora in tests/fuzz/corpus/<harness>/ (run once; the output is committed).

    python tests/fuzz/make_corpus.py

Small valid files (a cube in each mesh format, the bundled task files and Nextage URDF, a
minimal dual-arm URDF, a sample plan.json, small grasp DBs) and a few invalid ones beside
them, so the fuzzer starts both inside and at the edges of each format.
"""

from __future__ import annotations

import json
import shutil
import sys
from pathlib import Path

import trimesh

REPO = Path(__file__).resolve().parents[2]
OUT = Path(__file__).resolve().parent / "corpus"
sys.path.insert(0, str(REPO / "tests" / "python"))


def write(harness: str, name: str, data: bytes | str) -> None:
    folder = OUT / harness
    folder.mkdir(parents=True, exist_ok=True)
    (folder / name).write_bytes(data.encode() if isinstance(data, str) else data)


def meshes() -> None:
    cube = trimesh.creation.box((0.04, 0.04, 0.04))
    # No binary PLY: assimp aborts on it (tests/fuzz/findings/README.md).
    for letter, name, kw in (
        ("s", "cube_stl_ascii", {"file_type": "stl_ascii"}),
        ("s", "cube_stl", {"file_type": "stl"}),
        ("o", "cube_obj", {"file_type": "obj"}),
        ("f", "cube_off", {"file_type": "off"}),
        ("p", "cube_ply_ascii", {"file_type": "ply", "encoding": "ascii"}),
        ("d", "cube_dae", {"file_type": "dae"}),
    ):
        data = cube.export(**kw)
        data = data.encode() if isinstance(data, str) else data
        write("mesh", name, letter.encode() + data)
    write("mesh", "tetra_obj", "o" + "v 0 0 0\nv 0.03 0 0\nv 0 0.03 0\nv 0 0 0.03\n"
          "f 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n")  # fmt: skip
    write("mesh", "bad_index_off", "fOFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 7\n")
    write("mesh", "nan_vertex_obj", "ov 0 0 0\nv nan 0 0\nv 0 1 0\nf 1 2 3\n")
    write("mesh", "no_geometry_dae", "d" + (
        '<?xml version="1.0"?><COLLADA xmlns="http://www.collada.org/2005/11/COLLADASchema" '
        'version="1.4.1"><library_visual_scenes><visual_scene id="s"><node id="n"><node id="m"/>'
        '</node></visual_scene></library_visual_scenes><scene><instance_visual_scene url="#s"/>'
        "</scene></COLLADA>"))  # fmt: skip
    write("mesh", "empty_stl", "s")
    finger = REPO / "meshes" / "robotiq_2f85" / "finger.stl"
    write("mesh", "finger_stl", b"s" + finger.read_bytes())


def tasks() -> None:
    for p in sorted((REPO / "meshes" / "parts").glob("*/task.toml")):
        write("task", f"{p.parent.name}.toml", p.read_bytes())
    good = (REPO / "meshes" / "parts" / "peg_hole" / "task.toml").read_text()
    write("task", "unknown_key.toml", good.replace("retreat", "retreet"))
    write("task", "missing_parts.toml", "seed = 1\n[assembly]\nbase = 'a'\n")
    write("task", "urdf_robot.toml", good.replace("seed = 0", "seed = 0\n[robot]\nurdf = 'x.urdf'"))
    write("task", "nested.toml", "seed = " + "[" * 50 + "]" * 50 + "\n")
    write("task", "not_toml.toml", "[parts\nmesh = \n")


def arm_urdf(side: str, y: float) -> str:
    out, parent = [], "WAIST"
    axes = ("0 0 1", "0 1 0", "0 1 0", "0 0 1", "0 1 0", "1 0 0")
    for i, axis in enumerate(axes):
        link = f"{side}ARM_LINK{i}"
        origin = f"0 {y} 0.1" if i == 0 else "0.1 0 0"
        out.append(
            f'<link name="{link}"><collision><geometry><box size="0.05 0.05 0.05"/></geometry>'
            f"</collision></link>"
            f'<joint name="{side}ARM_JOINT{i}" type="revolute"><parent link="{parent}"/>'
            f'<child link="{link}"/><origin xyz="{origin}"/><axis xyz="{axis}"/>'
            f'<limit lower="-2.5" upper="2.5" effort="10" velocity="1"/></joint>'
        )
        parent = link
    out.append(
        f'<link name="{side}ARM_TCP"/><joint name="{side}ARM_TCP_JOINT" type="fixed">'
        f'<parent link="{parent}"/><child link="{side}ARM_TCP"/><origin xyz="0.05 0 0"/></joint>'
    )
    return "\n".join(out)


def urdfs() -> None:
    write("urdf", "nextage_open_2f85.urdf", (REPO / "urdf" / "nextage_open_2f85.urdf").read_bytes())
    small = (
        '<?xml version="1.0"?>\n<robot name="two_arms">\n<link name="WAIST"><collision>'
        '<geometry><cylinder radius="0.1" length="0.2"/></geometry></collision></link>\n'
        + arm_urdf("R", -0.2) + "\n" + arm_urdf("L", 0.2) + "\n</robot>\n"
    )  # fmt: skip
    write("urdf", "two_arms.urdf", small)
    write(
        "urdf",
        "mesh_collision.urdf",
        small.replace(
            '<box size="0.05 0.05 0.05"/>',
            '<mesh filename="../meshes/robotiq_2f85/finger.stl"/>',
            1,
        ),
    )
    write("urdf", "one_link.urdf", '<robot name="r"><link name="WAIST"/></robot>')
    write("urdf", "two_parents.urdf", small.replace(
        '<parent link="RARM_LINK0"/>', '<parent link="LARM_LINK0"/>'))  # fmt: skip
    write("urdf", "nan_limit.urdf", small.replace('upper="2.5"', 'upper="nan"', 1))
    write("urdf", "not_xml.urdf", "<robot><link name=")


def plans() -> None:
    from _sample_plan import sample_plan

    plan = sample_plan(samples_per_segment=2)
    text = plan.to_json()
    write("plan", "sample_plan.json", text)
    d = json.loads(text)
    d.pop("trajectory", None)
    write("plan", "no_trajectory.json", json.dumps(d))
    d["schema_version"] = 999
    write("plan", "future_version.json", json.dumps(d))
    write("plan", "not_json.json", '{"schema": ')
    write("plan", "list.json", "[1, 2, 3]")


def hands() -> None:
    bundled = (REPO / "meshes" / "robotiq_2f85" / "hand.json").read_text()
    write("hand", "robotiq_2f85.json", bundled)
    desc = json.loads(bundled)
    minimal = {k: desc[k] for k in ("name", "max_width", "pad")}
    minimal["pieces"] = [{"name": "palm", "mesh": "palm.stl", "moves": 0}]
    write("hand", "minimal.json", json.dumps(minimal))
    write(
        "hand",
        "bad_moves.json",
        json.dumps({**minimal, "pieces": [{**minimal["pieces"][0], "moves": 2}]}),
    )
    write("hand", "not_json.json", "{not json")


def srdfs() -> None:
    write("srdf", "nextage_open_2f85.srdf", (REPO / "urdf" / "nextage_open_2f85.srdf").read_text())
    write("srdf", "empty_robot.srdf", '<robot name="x"/>')
    write(
        "srdf", "unknown_link.srdf", '<robot><disable_collisions link1="WAIST" link2="X"/></robot>'
    )
    write("srdf", "partial_initial.srdf",
          '<robot><group_state name="initial" group="arms">'
          '<joint name="RARM_JOINT0" value="0.1"/></group_state></robot>')  # fmt: skip


def grasp_dbs() -> None:
    import tempfile

    from dualasm.grasps import GraspDB

    sys.path.insert(0, str(REPO / "tests" / "python"))
    from test_grasp_db import make_hand, make_part, make_set  # the DB tests' own builders

    with tempfile.TemporaryDirectory() as tmp:
        hand = make_hand(Path(tmp) / "hand")
        for name, n_sets, n in (("one_set", 1, 3), ("two_sets", 2, 2), ("empty_set", 1, 0)):
            path = Path(tmp) / f"{name}.sqlite"
            with GraspDB(path) as db:
                for k in range(n_sets):
                    part = make_part((0.03 + 0.01 * k, 0.04, 0.05), f"box{k}")
                    db.put(make_set(part, hand, n, seed=k), part=part, hand=hand)
            # One file, no -wal beside it: checkpoint into the main file.
            import sqlite3

            conn = sqlite3.connect(path)
            conn.execute("PRAGMA journal_mode = DELETE")
            conn.close()
            write("grasp_db", f"{name}.sqlite", path.read_bytes())
    write("grasp_db", "not_sqlite.sqlite", "SQLite format 3\x00" + "\x00" * 84)
    write("grasp_db", "empty.sqlite", b"")


if __name__ == "__main__":
    shutil.rmtree(OUT, ignore_errors=True)
    meshes()
    tasks()
    urdfs()
    plans()
    grasp_dbs()
    hands()
    srdfs()
    for d in sorted(OUT.iterdir()):
        files = list(d.iterdir())
        print(f"{d.name}: {len(files)} files, {sum(f.stat().st_size for f in files)} bytes")
