"""Binary PLY, read by the loader itself (Debian's assimp 5.2 misreads binary face lists):
checked against trimesh's own PLY reader on both byte orders, polygons and extra properties,
and typed errors for what cannot be read."""

from __future__ import annotations

import struct

import numpy as np
import pytest
import trimesh

import dualasm


def ply_bytes(vertices, faces, *, order="<", extra_vertex=(), extra_face=(), count="B", index="i"):
    """A binary PLY: vertices (V, 3) float32 (+ extra float properties), faces as lists."""
    fmt = {"<": "binary_little_endian", ">": "binary_big_endian"}[order]
    names = {"B": "uchar", "H": "ushort", "i": "int", "I": "uint"}
    head = ["ply", f"format {fmt} 1.0", f"element vertex {len(vertices)}"]
    head += [f"property float {n}" for n in ("x", "y", "z", *extra_vertex)]
    head += [
        f"element face {len(faces)}",
        f"property list {names[count]} {names[index]} vertex_indices",
    ]
    head += [f"property float {n}" for n in extra_face] + ["end_header"]
    body = b""
    for v in vertices:
        body += struct.pack(f"{order}{3 + len(extra_vertex)}f", *v, *([0.5] * len(extra_vertex)))
    for f in faces:
        body += struct.pack(f"{order}{count}{len(f)}{index}", len(f), *f)
        body += struct.pack(f"{order}{len(extra_face)}f", *([1.0] * len(extra_face)))
    return ("\n".join(head) + "\n").encode() + body


CUBE = trimesh.creation.box((0.04, 0.03, 0.02))
QUADS = [[0, 1, 3, 2], [4, 6, 7, 5], [0, 4, 5, 1], [2, 3, 7, 6], [0, 2, 6, 4], [1, 5, 7, 3]]
QUAD_V = np.array([[x, y, z] for x in (0, 0.04) for y in (0, 0.03) for z in (0, 0.02)])


def same_surface(a, b):
    assert len(a.faces) == len(b.faces)
    np.testing.assert_allclose(np.sort(np.asarray(a.vertices), 0), np.sort(b.vertices, 0),
                               atol=1e-7)  # fmt: skip
    assert abs(trimesh.Trimesh(a.vertices, a.faces).area - b.area) < 1e-9


@pytest.mark.parametrize("order", ["<", ">"])
def test_triangles_both_byte_orders_match_trimesh(tmp_path, order):
    p = tmp_path / "cube.ply"
    p.write_bytes(ply_bytes(np.asarray(CUBE.vertices), np.asarray(CUBE.faces), order=order))
    same_surface(dualasm.load_mesh(p), trimesh.load(p, process=False))


def test_quads_with_extra_properties_are_fanned(tmp_path):
    p = tmp_path / "quads.ply"
    p.write_bytes(ply_bytes(QUAD_V, QUADS, extra_vertex=("nx", "ny", "nz"), extra_face=("q",),
                            count="H", index="I"))  # fmt: skip
    mesh = dualasm.load_mesh(p)
    assert len(mesh.faces) == 12
    ref = trimesh.load(p, process=False)
    assert abs(trimesh.Trimesh(mesh.vertices, mesh.faces).volume - ref.volume) < 1e-12
    assert trimesh.Trimesh(mesh.vertices, mesh.faces).volume == pytest.approx(0.04 * 0.03 * 0.02)


def test_trimesh_export_loads_like_its_stl(tmp_path):
    ico = trimesh.creation.icosphere(3, 0.02)
    ico.export(tmp_path / "ico.ply")  # trimesh writes binary little endian
    ico.export(tmp_path / "ico.stl")
    a, b = dualasm.load_mesh(tmp_path / "ico.ply"), dualasm.load_mesh(tmp_path / "ico.stl")
    np.testing.assert_array_equal(np.asarray(a.faces), np.asarray(b.faces))
    np.testing.assert_array_equal(np.asarray(a.vertices), np.asarray(b.vertices))


def test_an_index_out_of_range_names_the_face(tmp_path):
    p = tmp_path / "bad.ply"
    p.write_bytes(ply_bytes(QUAD_V, [[0, 1, 2], [0, 1, 99]]))
    with pytest.raises(dualasm.MeshError, match=r"bad\.ply.*PLY face 1 indexes vertex 99"):
        dualasm.load_mesh(p)


def test_a_truncated_body_is_a_mesh_error(tmp_path):
    data = ply_bytes(QUAD_V, QUADS)
    p = tmp_path / "short.ply"
    p.write_bytes(data[:-5])
    with pytest.raises(dualasm.MeshError, match=r"short\.ply.*(truncated|needing at least)"):
        dualasm.load_mesh(p)


def test_no_xyz_is_a_mesh_error(tmp_path):
    p = tmp_path / "noxyz.ply"
    p.write_bytes(
        b"ply\nformat binary_little_endian 1.0\nelement vertex 1\nproperty float u\n"
        b"element face 0\nproperty list uchar int vertex_indices\nend_header\n" + b"\0" * 4
    )
    with pytest.raises(dualasm.MeshError, match="no x, y and z"):
        dualasm.load_mesh(p)
