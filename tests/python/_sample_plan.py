"""A real plan for the output tests: the bundled peg-and-hole parts, IK key poses, FK.

Not a planner: the key configurations come from the robot's own IK at hand-picked TCP
poses (side grasp of the block by the right hand, top grasp of the peg by the left, the
block's bore axis pointing at the left hand in front of the chest) and the trajectory is
joint-space linear interpolation between them, timed at half the velocity limits. No
collision checking; the assembly relation T_A_B is exact by construction.
"""

from __future__ import annotations

import json

import numpy as np

import dualasm
from dualasm._paths import data_dir
from dualasm.plan import (
    AssemblyPose,
    FunnelStage,
    Grasp,
    Part,
    Plan,
    Segment,
    Status,
    Table,
    Trajectory,
)

OPEN = 0.085  # m, 2F-85 fully open
ASSEMBLY_POINT = (0.40, -0.08, 0.05)  # m, world: where the block is held


def _pose(xyz, quat_xyzw) -> np.ndarray:
    x, y, z, w = quat_xyzw
    T = np.eye(4)
    T[:3, :3] = [
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ]
    T[:3, 3] = xyz
    return T


def _rot_x(a: float) -> np.ndarray:
    T = np.eye(4)
    c, s = np.cos(a), np.sin(a)
    T[1:3, 1:3] = [[c, -s], [s, c]]
    return T


def _trans(x, y, z) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = [x, y, z]
    return T


def sample_plan(robot: dualasm.Robot | None = None, *, samples_per_segment: int = 12) -> Plan:
    """A successful-looking :class:`Plan` for the peg_hole sample (see the module doc)."""
    robot = robot or dualasm.Robot.nextage()
    folder = data_dir() / "meshes" / "parts" / "peg_hole"
    spec = json.loads((folder / "assembly.json").read_text())
    parts = {
        name: Part(name, str(folder / f), _pose(**spec["initial_poses"][name]))
        for name, f in spec["parts"].items()
    }
    T_A_B = _pose(**spec["T_base_other"])
    tb = spec["table"]
    table = Table(tb["height"], tuple(tb["size"]), tuple(tb["center_xy"]))

    # The block lies on its side (bore axis along world +y); the peg stands as given.
    parts["block"].T_world_part = _trans(0.40, -0.18, table.height + 0.03) @ _rot_x(-np.pi / 2)

    # Grasps (TCP in the part frame), both from above on the table. Block: fingers on its
    # +-x faces, approach along its +y (world down), TCP 15 mm into it and 15 mm above its
    # bottom face (clear of the bore entry). Peg: approach down its axis, 15 mm below its top.
    T_block_tcp = np.eye(4)
    T_block_tcp[:3, :3] = np.column_stack([[0, 0, 1], [1, 0, 0], [0, 1, 0]])
    T_block_tcp[:3, 3] = [0.0, -0.015, 0.015]
    T_peg_tcp = np.eye(4)
    T_peg_tcp[:3, :3] = np.diag([-1.0, 1.0, -1.0])
    T_peg_tcp[:3, 3] = [0.0, 0.0, 0.045]
    grasps = {
        "right": Grasp("right", "block", T_block_tcp, 0.060),
        "left": Grasp("left", "peg", T_peg_tcp, 0.0196),
    }

    # Assembly pose: the block as on the table (bore axis pointing at the left hand, right
    # hand above it), raised in front of the chest; the peg comes in from the left.
    T_world_A = _trans(ASSEMBLY_POINT[0], ASSEMBLY_POINT[1], ASSEMBLY_POINT[2]) @ _rot_x(-np.pi / 2)
    T_world_B = T_world_A @ T_A_B
    retreat = spec["retreat"] * np.asarray(spec["direction"])
    T_world_B_pre = T_world_A @ _trans(*retreat) @ T_A_B
    up = _trans(0, 0, 0.08)

    def tcp(part_pose, g):
        return part_pose @ g.T_part_tcp

    targets = {
        "pregrasp": (
            up @ tcp(parts["block"].T_world_part, grasps["right"]),
            up @ tcp(parts["peg"].T_world_part, grasps["left"]),
        ),
        "grasp": (
            tcp(parts["block"].T_world_part, grasps["right"]),
            tcp(parts["peg"].T_world_part, grasps["left"]),
        ),
        "preassembly": (tcp(T_world_A, grasps["right"]), tcp(T_world_B_pre, grasps["left"])),
        "assembly": (tcp(T_world_A, grasps["right"]), tcp(T_world_B, grasps["left"])),
    }
    targets["lift"] = targets["pregrasp"]
    keys = {"start": robot.initial_pose.copy()}
    prev = robot.initial_pose
    for name in ("pregrasp", "grasp", "lift", "preassembly", "assembly"):
        q = []
        for k, arm in enumerate(("right", "left")):
            qa = robot.ik(arm, targets[name][k], robot.arm_q(arm, prev))
            assert qa is not None, f"sample plan: no IK for the {arm} arm at {name}"
            q.append(qa)
        keys[name] = np.concatenate(q)
        prev = keys[name]

    closed = np.array([grasps["right"].width, grasps["left"].width])
    plan_segments = [  # (name, from, to, widths at the end, attached during)
        ("approach", "start", "pregrasp", (OPEN, OPEN), False),
        ("approach", "pregrasp", "grasp", (OPEN, OPEN), False),
        ("close", "grasp", "grasp", tuple(closed), False),
        ("lift", "grasp", "lift", tuple(closed), True),
        ("transfer", "lift", "preassembly", tuple(closed), True),
        ("insert", "preassembly", "assembly", tuple(closed), True),
    ]
    vmax = 0.5 * np.concatenate([robot.velocity_limits("right"), robot.velocity_limits("left")])
    times, qs, ws, att, segs = [0.0], [keys["start"]], [np.array([OPEN, OPEN])], [[False] * 2], []
    for name, a, b, w_end, held in plan_segments:
        qa, qb = keys[a], keys[b]
        dur = max(float(np.max(np.abs(qb - qa) / vmax)), 0.5)
        start = len(times) - 1
        w0 = ws[-1]
        for s in np.linspace(0, 1, samples_per_segment + 1)[1:]:
            e = 3 * s**2 - 2 * s**3  # smoothstep: zero velocity at both ends
            times.append(times[start] + s * dur)
            qs.append((1 - e) * qa + e * qb)
            ws.append((1 - e) * w0 + e * np.asarray(w_end))
            att.append([held, held])
        segs.append(Segment(name, start, len(times) - 1))
    traj = Trajectory(np.array(times), np.array(qs), np.array(ws), segs, np.array(att))
    funnel = [
        FunnelStage("assembly orientations", 642),
        FunnelStage("hand-only collision", 188, {"hand vs table": 301, "hand vs other part": 153}),
        FunnelStage(
            "IK (both arms)", 41, {"right arm unreachable": 97, "left arm unreachable": 50}
        ),
        FunnelStage("motion plan", 1, {"not tried (first success taken)": 40}),
    ]
    return Plan(
        status=Status.success,
        seed=7,
        task={"name": "peg_hole sample", "parts": {n: p.mesh for n, p in parts.items()}},
        parts=parts,
        table=table,
        assembly=AssemblyPose("block", "peg", T_world_A, T_world_B),
        grasps=grasps,
        key_configurations=keys,
        trajectory=traj,
        funnel=funnel,
        timings={"grasps": 0.8, "assembly_search": 1.2, "motion": 0.6},
    )
