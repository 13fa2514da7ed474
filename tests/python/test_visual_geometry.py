"""A URDF's <visual> shapes: parsed, placed (FK × origin, against numpy from the URDF values),
package:// resolved, bad input rejected or (an unreadable mesh) drawn with the collision
geometry and a warning; pictures and the viewer draw them headless."""

from __future__ import annotations

import os
import subprocess
import sys
import warnings

import numpy as np
import pytest

import dualasm
from dualasm import render
from dualasm.robot import VisualMeshWarning

AXES = ("0 0 1", "0 1 0", "0 1 0", "1 0 0", "0 1 0", "1 0 0")
GREEN = (0.1, 0.8, 0.2)
# A 6 cm cube as OBJ text (vertices, then 1-based quads split into triangles).
CUBE_V = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)]) * 0.03
CUBE_QUADS = ((0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3))


def write_obj(path):
    lines = [f"v {x} {y} {z}" for x, y, z in CUBE_V]
    for a, b, c, d in CUBE_QUADS:
        lines += [f"f {a + 1} {b + 1} {c + 1}", f"f {a + 1} {c + 1} {d + 1}"]
    path.write_text("\n".join(lines) + "\n")


def write_stl(path):
    """A tetrahedron, ASCII STL."""
    v = np.array([[0, 0, 0], [0.02, 0, 0], [0, 0.02, 0], [0, 0, 0.02]], float)
    tris = ((0, 2, 1), (0, 1, 3), (0, 3, 2), (1, 2, 3))
    out = ["solid tet"]
    for t in tris:
        out += ["facet normal 0 0 0", "outer loop"]
        out += [f"vertex {v[i][0]} {v[i][1]} {v[i][2]}" for i in t]
        out += ["endloop", "endfacet"]
    path.write_text("\n".join(out + ["endsolid tet"]) + "\n")


def toy_urdf(visuals: dict[str, str], materials: str = "") -> str:
    """Two 6-joint arms from ``base`` (axes z y y x y x) ending in RTCP / LTCP; every arm link
    has a 1 cm collision sphere, the links named in ``visuals`` that raw <visual> XML."""
    xml = f'<robot name="toy">{materials}<link name="base"/>'
    for side, y in (("R", -0.3), ("L", 0.3)):
        parent = "base"
        for j in range(6):
            link, joint = f"{side}{j}", f"{side}J{j}"
            xyz = f"0 {y} 0.2" if j == 0 else "0.12 0 0.02"
            xml += (
                f'<link name="{link}"><collision><geometry><sphere radius="0.01"/></geometry>'
                f"</collision>{visuals.get(link, '')}</link>"
                f'<joint name="{joint}" type="revolute"><parent link="{parent}"/>'
                f'<child link="{link}"/><origin xyz="{xyz}" rpy="0.1 -0.2 0.3"/>'
                f'<axis xyz="{AXES[j]}"/><limit lower="-3" upper="3" velocity="1" effort="1"/>'
                "</joint>"
            )
            parent = link
        xml += (
            f'<link name="{side}TCP"/><joint name="{side}T" type="fixed"><parent '
            f'link="{parent}"/><child link="{side}TCP"/><origin xyz="0.1 0 0"/></joint>'
        )
    return xml + "</robot>"


def load_toy(tmp_path, visuals, materials="", **kw) -> dualasm.Robot:
    path = tmp_path / "toy.urdf"
    path.write_text(toy_urdf(visuals, materials))
    return dualasm.Robot.from_urdf(path, base_link="base", tip_links=("RTCP", "LTCP"), **kw)


@pytest.fixture()
def toy(tmp_path):
    """R3: the OBJ cube (relative path), green, at an origin; L4: the STL (package://),
    scaled; R5: a box in the robot-level material "blue"; L1: nothing visual."""
    pkg = tmp_path / "share" / "toy_meshes"
    (pkg / "meshes").mkdir(parents=True)
    (pkg / "package.xml").write_text("<package><name>toy_meshes</name></package>")
    write_obj(tmp_path / "cube.obj")
    write_stl(pkg / "meshes" / "tet.stl")
    visuals = {
        "R3": '<visual name="shell"><origin xyz="0.01 -0.02 0.03" rpy="0.4 0.5 -0.6"/>'
        '<geometry><mesh filename="cube.obj"/></geometry>'
        f'<material name="green"><color rgba="{GREEN[0]} {GREEN[1]} {GREEN[2]} 1"/>'
        "</material></visual>",
        "L4": '<visual><origin xyz="0 0 0.05"/><geometry>'
        '<mesh filename="package://toy_meshes/meshes/tet.stl" scale="2 1 3"/></geometry></visual>',
        "R5": '<visual><geometry><box size="0.02 0.04 0.06"/></geometry>'
        '<material name="blue"/></visual>',
    }
    blue = '<material name="blue"><color rgba="0 0 1 1"/></material>'
    return load_toy(tmp_path, visuals, blue, package_dirs=[tmp_path / "share"])


def rpy(r, p, y) -> np.ndarray:
    def rot(axis, a):
        c, s = np.cos(a), np.sin(a)
        i, j = [(1, 2), (2, 0), (0, 1)][axis]
        R = np.eye(3)
        R[i, i], R[i, j], R[j, i], R[j, j] = c, -s, s, c
        return R

    return rot(2, y) @ rot(1, p) @ rot(0, r)


def origin(xyz, rpy_=(0, 0, 0)) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = rpy(*rpy_)
    T[:3, 3] = xyz
    return T


def numpy_link_pose(side: str, j: int, q6) -> np.ndarray:
    """T_base_link of toy link <side><j> from the URDF values (Rodrigues about each axis)."""
    T = np.eye(4)
    y = -0.3 if side == "R" else 0.3
    for k in range(j + 1):
        xyz = (0, y, 0.2) if k == 0 else (0.12, 0, 0.02)
        a = np.array([float(v) for v in AXES[k].split()])
        K = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
        M = np.eye(4)
        M[:3, :3] = np.eye(3) + np.sin(q6[k]) * K + (1 - np.cos(q6[k])) * K @ K
        T = T @ origin(xyz, (0.1, -0.2, 0.3)) @ M
    return T


def test_visuals_are_parsed_with_colours_scale_and_package_paths(toy, tmp_path):
    shapes = {v.link: v for v in toy.visual_geometry()}
    assert sorted(shapes) == ["L4", "R3", "R5"]
    cube, tet, box = shapes["R3"], shapes["L4"], shapes["R5"]
    assert cube.kind == "mesh" and cube.name == "shell" and cube.material == "green"
    assert cube.rgba == pytest.approx((*GREEN, 1.0))
    assert cube.mesh_path == str((tmp_path / "cube.obj").resolve())
    np.testing.assert_allclose(np.sort(cube.mesh.vertices, 0), np.sort(CUBE_V, 0), atol=1e-9)
    assert len(cube.mesh.faces) == 12
    # package://toy_meshes/... resolved through package_dirs (package.xml names it)
    assert tet.mesh_path == str(tmp_path / "share" / "toy_meshes" / "meshes" / "tet.stl")
    assert tet.rgba is None
    np.testing.assert_allclose(tet.mesh.vertices.max(0), [0.04, 0.02, 0.06], atol=1e-9)
    assert box.kind == "box" and box.rgba == (0.0, 0.0, 1.0, 1.0)  # robot-level material
    np.testing.assert_allclose(np.ptp(box.mesh.vertices, 0), [0.02, 0.04, 0.06], atol=1e-12)
    assert toy.visual_geometry("L1") == []
    # the collision geometry stays what it was: one sphere a link
    assert [g["kind"] for g in toy.model.link_collision("R3")] == ["sphere"]


def test_visuals_are_placed_by_fk_times_their_origin(toy):
    rng = np.random.default_rng(3)
    shapes = {v.link: v for v in toy.visual_geometry()}
    for _ in range(20):
        q12 = rng.uniform(-2.5, 2.5, 12)
        for link, T_origin in (("R3", origin((0.01, -0.02, 0.03), (0.4, 0.5, -0.6))),
                               ("L4", origin((0, 0, 0.05)))):  # fmt: skip
            side, j = link[0], int(link[1])
            q6 = q12[:6] if side == "R" else q12[6:]
            expected = numpy_link_pose(side, j, q6) @ T_origin
            v = shapes[link]
            got = toy.link_pose(link, q12) @ v.T_link_geom
            np.testing.assert_allclose(got, expected, atol=1e-12)
            # the scene model draws that shape at that pose
            model = render.SceneModel(toy, floor=False)
            k = next(i for i, (li, _) in enumerate(model._link_items)
                     if toy.link_names()[li] == link)  # fmt: skip
            np.testing.assert_allclose(model.poses(q12)[k], expected, atol=1e-12)
            np.testing.assert_array_equal(model.items[k].mesh.vertices, v.mesh.vertices)


@pytest.mark.parametrize(
    ("visual", "field"),
    [
        ('<visual><geometry><box size="0.1 nan 0.1"/></geometry></visual>', "size"),
        ('<visual><geometry><sphere radius="-0.1"/></geometry></visual>', "negative"),
        ('<visual><origin rpy="0 inf 0"/><geometry><sphere radius="1"/></geometry></visual>',
         "rpy"),
        ('<visual><geometry><mesh filename="x.stl" scale="0 1 1"/></geometry></visual>',
         "zero component"),
        ("<visual><geometry/></visual>", "empty <geometry>"),
        ('<visual><geometry><sphere radius="0.1"/></geometry><material name="m">'
         '<color rgba="0.5 0.5 1.5 1"/></material></visual>', "outside [0, 1]"),
        ('<visual><geometry><sphere radius="0.1"/></geometry><material name="m">'
         '<color rgba="red"/></material></visual>', "rgba"),
        ('<visual><geometry><sphere radius="0.1"/></geometry><material/></visual>',
         "<material> has no name"),
    ],
)  # fmt: skip
def test_malformed_visual_is_a_urdf_error_naming_file_link_and_field(tmp_path, visual, field):
    with pytest.raises(dualasm.UrdfError) as e:
        load_toy(tmp_path, {"R2": visual})
    msg = str(e.value)
    for text in ("toy.urdf", '"R2"', "<visual> 1 of 1", field):
        assert text in msg, msg


def test_unreadable_visual_mesh_falls_back_to_collision_with_a_warning(tmp_path):
    (tmp_path / "broken.stl").write_text("solid nothing\nendsolid nothing\n")
    robot = load_toy(
        tmp_path,
        {
            "R2": '<visual><geometry><mesh filename="package://gone/a.dae"/></geometry></visual>',
            "L2": '<visual><geometry><mesh filename="broken.stl"/></geometry></visual>',
            "R4": '<visual><geometry><box size="0.05 0.05 0.05"/></geometry></visual>',
        },
    )
    assert robot.model.link_visual("R2")[0]["mesh_error"]  # recorded, not thrown at load
    with pytest.warns(VisualMeshWarning) as record:
        shapes = robot.visual_geometry()
    assert [v.link for v in shapes] == ["R4"]
    messages = " | ".join(str(w.message) for w in record)
    for text in ('"R2"', "package://gone/a.dae", "package_dirs", '"L2"', "broken.stl"):
        assert text in messages, messages
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", VisualMeshWarning)
        drawn = render.link_shapes(robot)
    by_link = {}
    for s in drawn:
        by_link.setdefault(s.link, []).append(s.geom["kind"])
    assert by_link["R2"] == by_link["L2"] == ["sphere"]  # their collision spheres
    assert by_link["R4"] == ["box"]


def test_picture_with_visual_meshes_differs_from_the_primitives(toy):
    cam = render.Camera((1.2, -0.9, 0.8), (0.3, -0.3, 0.2))
    q12 = np.zeros(12)
    pics = {}
    for geometry in render.GEOMETRIES:
        model = render.SceneModel(toy, floor=False, geometry=geometry)
        pics[geometry] = render.render_model(model, model.poses(q12), cam, (320, 240))
    visual, collision = pics["visual"].astype(int), pics["collision"].astype(int)
    changed = np.abs(visual - collision).max(axis=2) > 30
    assert changed.sum() > 100
    # the changed pixels are the green cube's (lit: green channel dominant)
    g = visual[changed]
    assert (g[:, 1] > g[:, 0] + 40).mean() > 0.5
    assert not (collision[:, :, 1] > collision[:, :, 0] + 40).any()


def test_drawing_visual_meshes_is_headless(toy, tmp_path):
    code = (
        "import sys, numpy as np, dualasm\n"
        "from dualasm import render\n"
        f"r = dualasm.Robot.from_urdf({str(tmp_path / 'toy.urdf')!r}, base_link='base',\n"
        f"    tip_links=('RTCP', 'LTCP'), package_dirs=[{str(tmp_path / 'share')!r}])\n"
        "img = render.render_scene(r, np.zeros(12), size=(160, 120))\n"
        "assert img.shape == (120, 160, 3) and img.std() > 5\n"
        "print([m for m in ('trimesh', 'pyrender', 'scipy', 'OpenGL') if m in sys.modules])\n"
    )
    env = {k: v for k, v in os.environ.items() if k not in ("DUALASM_RENDER_BACKEND", "DISPLAY")}
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=120
    )
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "[]"


def test_published_nextage_draws_its_collada_visuals(reference_dir):
    urdf = reference_dir / "urdf" / "NextageOpen.urdf"
    robot = dualasm.Robot.from_urdf(
        urdf, package_dirs=[reference_dir], tip_links=("RARM_JOINT5_Link", "LARM_JOINT5_Link")
    )
    shapes = robot.visual_geometry()
    assert len(shapes) == 16 and {v.kind for v in shapes} == {"mesh"}
    meshes = reference_dir / "urdf" / "meshes"
    for v in shapes:
        stem = "WAIST_Link" if v.link == "WAIST" else v.link
        assert v.mesh_path == str(meshes / f"{stem}_mesh.dae")
        assert len(v.mesh.faces) > 100
    drawn = render.link_shapes(robot)
    assert [s.link for s in drawn] == [v.link for v in shapes]
    # Without package_dirs the package:// visuals cannot resolve, but the collision meshes
    # (the same files) fail the load first: collisions are needed to plan.
    with pytest.raises(dualasm.UrdfError, match="package_dirs"):
        dualasm.Robot.from_urdf(urdf, tip_links=("RARM_JOINT5_Link", "LARM_JOINT5_Link"))


def test_viewer_draws_the_visual_shapes(toy, tmp_path):
    pytest.importorskip("viser")
    import socket

    from _sample_plan import sample_plan

    from dualasm import viewer

    plan = sample_plan(dualasm.Robot.nextage())
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    v = viewer.PlanViewer(plan, toy, port=port)
    try:
        drawn = {toy.link_names()[li] for li, _ in v._links}
        assert {"R3", "L4", "R5"} <= drawn
        assert drawn == {s.link for s in render.link_shapes(toy)}
    finally:
        v.close()
