"""
dualasm C++ core: robot model, IK, collision, assembly search, motion planning, rasterizer.
"""
from __future__ import annotations
import collections.abc
import numpy
import numpy.typing
import typing
__all__: list[str] = ['AssemblyMotionResult', 'AssemblyMotionSegment', 'AssemblySearch', 'AssemblySolution', 'CallbackValidator', 'ClampedCubicSpline', 'Clearance', 'CollisionMesh', 'CollisionScene', 'ControllerExport', 'DisabledCollision', 'FunnelStage', 'GripperEvent', 'GroupState', 'HandDescription', 'HandError', 'HandModel', 'HandPiece', 'HandoverResult', 'HandoverSearch', 'HandoverSolution', 'HeldParts', 'IkSolver', 'InputError', 'JointTrajectory', 'JointTrajectoryPoint', 'MeshDiagnostics', 'MeshError', 'MotionPlanResult', 'MotionPlanner', 'Rasterizer', 'RobotModel', 'SceneValidator', 'SearchResult', 'Srdf', 'SrdfError', 'StateValidator', 'Status', 'StraightLinePlanner', 'StraightLineResult', 'Termination', 'TimedPath', 'TriangleMesh', 'UrdfError', 'assembly_ik_seed', 'build_controller_export', 'chord_length_parameters', 'densify_path', 'group_state_q12', 'ik_seed_tables_built', 'initial_pose', 'kdl_ik_batch', 'load_mesh', 'mesh_cache_size', 'path_length', 'plan_assembly_motion', 'read_hand_json', 'read_srdf_file', 'read_srdf_string', 'ros_duration', 'ros_export_files', 'side_ok', 'symmetry_ok', 'time_optimal_trajectory', 'time_parameterize', 'write_ros_export', 'yaml_double']
class InputError(ValueError):
    pass
class UrdfError(InputError):
    pass
class SrdfError(UrdfError):
    pass
class MeshError(InputError):
    pass
class HandError(InputError):
    pass
class Status:
    """
    Outcome of every long call: a motion query, a straight line, the assembly
    search and a whole plan (cf. OMPL's PlannerStatus). str() is the name
    plan.json stores.
    
    Members:
    
      success : A solution (a valid path, a solved search, a plan).
    
      infeasible : No solution as posed; everything was examined.
    
      timeout : The termination's time budget ran out.
    
      cancelled : The termination's stop flag fired (Ctrl-C).
    
      invalid_start : A motion's start is invalid.
    
      invalid_goal : A motion's goal is invalid.
    """
    __members__: typing.ClassVar[dict[str, Status]]
    cancelled: typing.ClassVar[Status]
    infeasible: typing.ClassVar[Status]
    invalid_goal: typing.ClassVar[Status]
    invalid_start: typing.ClassVar[Status]
    success: typing.ClassVar[Status]
    timeout: typing.ClassVar[Status]
    @staticmethod
    def parse(label: str) -> Status:
        """
        The Status of a label ('success', ...); unknown labels raise InputError.
        """
    @typing.overload
    def __eq__(self, other: Status) -> bool:
        ...
    @typing.overload
    def __eq__(self, other: typing.Any) -> bool:
        ...
    def __getstate__(self) -> int:
        ...
    def __hash__(self) -> int:
        ...
    def __index__(self) -> int:
        ...
    def __init__(self, value: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    def __int__(self) -> int:
        ...
    @typing.overload
    def __ne__(self, other: Status) -> bool:
        ...
    @typing.overload
    def __ne__(self, other: typing.Any) -> bool:
        ...
    def __repr__(self) -> str:
        ...
    def __setstate__(self, state: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @typing.overload
    def __str__(self) -> str:
        ...
    @typing.overload
    def __str__(self) -> str:
        ...
    @property
    def label(self) -> str:
        """
        The name stored in plan.json: 'success', 'timeout', ...
        """
    @property
    def name(self) -> str:
        ...
    @property
    def value(self) -> str:
        """
        The label ('success', ...), as a str-enum's value; int(status) gives the number.
        """
class Termination:
    """
    When a long call must stop: a time budget (s) and a stop flag in one
    object (cf. OMPL's PlannerTerminationCondition). Pass it as
    termination= to any long call; copies share the flag, so cancel()
    from another thread ends the call with Status.cancelled.
    """
    def __init__(self, time_budget: typing.SupportsFloat | typing.SupportsIndex = ...) -> None:
        """
        Fires time_budget s from now (inf = never by itself).
        """
    def __repr__(self) -> str:
        ...
    def cancel(self) -> None:
        """
        Set the stop flag (thread safe).
        """
    def should_stop(self) -> bool:
        """
        True once out of time or cancelled.
        """
    def within(self, time_budget: typing.SupportsFloat | typing.SupportsIndex) -> Termination:
        """
        A child that also fires time_budget s from now; cancelling it leaves this one.
        """
    @property
    def cancelled(self) -> bool:
        """
        The stop flag is set.
        """
    @property
    def reason(self) -> Status:
        """
        Status.success while running, else timeout or cancelled.
        """
    @property
    def remaining(self) -> float:
        """
        s left of the budget (inf without one).
        """
class RobotModel:
    """
    Immutable robot model parsed from a URDF: links, joints, collision geometry and one
    KDL chain per arm from the base link to the arm's tip (TCP) link.
    """
    @staticmethod
    def from_urdf_file(path: str, *, base_link: str = 'WAIST', tip_links: typing.Annotated[collections.abc.Sequence[str], "FixedSize(2)"] = ['RARM_TCP', 'LARM_TCP'], package_dirs: collections.abc.Sequence[str] = [], held_joints: collections.abc.Mapping[str, typing.SupportsFloat | typing.SupportsIndex] = {}, T_tip_tcp: typing.Any = None) -> RobotModel:
        """
        Parse a URDF file. tip_links = (right, left); package_dirs resolve package:// mesh
        URIs; held_joints maps non-arm joints (e.g. CHEST_JOINT0) to fixed values (rad).
        T_tip_tcp: the fixed offset (m) from each tip link to its TCP, one (4, 4) for both
        arms or (2, 4, 4) [right, left]; None = the tips are the TCPs. Raises UrdfError
        naming the file and element on malformed input, InputError on a T_tip_tcp that is
        not a finite rigid transform.
        """
    def T_tip_tcp(self, arm: str) -> numpy.typing.NDArray[numpy.float64]:
        """
        The fixed offset (4, 4), m, from tip_link(arm) to tcp_link(arm).
        """
    def fk(self, arm: str, q: typing.Any) -> numpy.typing.NDArray[numpy.float64]:
        """
        T_world_tcp (4,4) of the arm's TCP link for its joint values q (6,) in rad.
        """
    def joint_limits(self, arm: str) -> tuple[typing.Annotated[numpy.typing.NDArray[numpy.float64], "[m, 1]"], typing.Annotated[numpy.typing.NDArray[numpy.float64], "[m, 1]"]]:
        """
        (lower (6,), upper (6,)) joint limits in rad.
        """
    def joint_names(self, arm: str) -> list[str]:
        """
        The arm's 6 joint names in chain order.
        """
    def link_arm(self, link: str) -> typing.Any:
        """
        'right'/'left' for links that move with an arm, None for the body.
        """
    def link_collision(self, link: str) -> list:
        """
        The link's collision shapes: dicts with kind, T_link_geom (4,4), sizes (m).
        """
    def link_names(self) -> list[str]:
        """
        Every link name, parents before children.
        """
    def link_parent(self, link: str) -> typing.Any:
        """
        Parent link name, or None for the root.
        """
    def link_pose(self, link: str, q12: typing.Any) -> numpy.typing.NDArray[numpy.float64]:
        """
        T_world_link (4,4) for q12 = [right 6, left 6] (rad).
        """
    def link_poses(self, q12: typing.Any) -> numpy.typing.NDArray[numpy.float64]:
        """
        T_world_link (L,4,4) of every link, in link_names() order.
        """
    def link_visual(self, link: str) -> list:
        """
        The link's <visual> shapes in file order (drawn, never collision-checked): dicts
        with the keys of link_collision (kind, T_link_geom (4,4), box_size, radius, length
        in m, mesh_path, mesh_scale) plus name, material, rgba (4 floats in 0..1, or None
        when the URDF gives no colour), mesh_uri (as written) and mesh_error: why the mesh
        file was not found ('' when it was; mesh_path is then '').
        """
    def tcp_link(self, arm: str) -> str:
        """
        The link whose frame is the arm's TCP: tip_link(arm), or the '<tip>_tcp' link the
        model added at T_tip_tcp(arm) below it.
        """
    def tip_link(self, arm: str) -> str:
        """
        Tip link of 'right' or 'left' (the TCP, or what T_tip_tcp starts from).
        """
    def velocity_limits(self, arm: str) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[m, 1]"]:
        """
        (6,) joint velocity limits in rad/s.
        """
    @property
    def base_link(self) -> str:
        """
        World frame link (WAIST).
        """
    @property
    def name(self) -> str:
        """
        Robot name from the URDF.
        """
    @property
    def source(self) -> str:
        """
        The URDF file it was read from.
        """
class DisabledCollision:
    """
    A link pair the collision scene skips (<disable_collisions>).
    """
    def __iter__(self) -> collections.abc.Iterator:
        ...
    def __repr__(self) -> str:
        ...
    @property
    def link1(self) -> str:
        """
        One link of the pair.
        """
    @property
    def link2(self) -> str:
        """
        The other link.
        """
    @property
    def reason(self) -> str:
        """
        As written ("Always", ...).
        """
class GroupState:
    """
    A named joint configuration (<group_state>).
    """
    def __repr__(self) -> str:
        ...
    @property
    def group(self) -> str:
        """
        The group it sets.
        """
    @property
    def joints(self) -> dict:
        """
        {joint name: value (rad or m)}, in file order.
        """
    @property
    def name(self) -> str:
        """
        The state's name ("initial", ...).
        """
class Srdf:
    """
    An SRDF checked against its robot: disabled link pairs and group states.
    """
    def group_state(self, name: str) -> typing.Any:
        """
        The group state called name, or None.
        """
    @property
    def disabled_collisions(self) -> list[DisabledCollision]:
        """
        Link pairs the collision scene skips, in file order.
        """
    @property
    def group_states(self) -> list[GroupState]:
        """
        Named joint configurations, in file order.
        """
    @property
    def robot_name(self) -> str:
        """
        The <robot name=...> attribute.
        """
    @property
    def source(self) -> str:
        """
        The file read.
        """
class IkSolver:
    """
    Inverse kinematics for one arm: damped least squares on KDL's FK and Jacobian, started
    from q_seed, then from the nearest entries of a seed table of random configurations,
    then from random restarts inside the limits (KDL LMA as a fallback): max_attempts starts
    per target, so answers depend on the seed, not on the machine's load.
    """
    def __init__(self, model: RobotModel, arm: str, *, table_size: typing.SupportsInt | typing.SupportsIndex = 20000, table_seed: typing.SupportsInt | typing.SupportsIndex = 1) -> None:
        """
        Build the solver for 'right' or 'left' with a seed table of table_size entries.
        """
    def solve(self, T_world_tcp: typing.Any, *, q_seed: typing.Any = None, termination: Termination | None = None, max_attempts: typing.SupportsInt | typing.SupportsIndex = 64, seed: typing.SupportsInt | typing.SupportsIndex = 0, position_tolerance: typing.SupportsFloat | typing.SupportsIndex = 1e-06, rotation_tolerance: typing.SupportsFloat | typing.SupportsIndex = 1e-05) -> typing.Any:
        """
        Joint values (6,) in rad reaching T_world_tcp (4,4), or None if none was found in
        max_attempts starts (or before `termination` fired: a cap on time, and cancel).
        Deterministic for a seed whenever the termination does not fire.
        """
    def solve_batch(self, T_world_tcp: typing.Any, *, q_seed: typing.Any = None, termination: Termination | None = None, max_attempts: typing.SupportsInt | typing.SupportsIndex = 64, seed: typing.SupportsInt | typing.SupportsIndex = 0, position_tolerance: typing.SupportsFloat | typing.SupportsIndex = 1e-06, rotation_tolerance: typing.SupportsFloat | typing.SupportsIndex = 1e-05, workers: typing.SupportsInt | typing.SupportsIndex = 1) -> tuple[numpy.typing.NDArray[numpy.float64], numpy.typing.NDArray[numpy.bool], numpy.typing.NDArray[numpy.float64], numpy.typing.NDArray[numpy.int32]]:
        """
        Solve (N,4,4) targets without the GIL, max_attempts starts each. Returns (Q (N,6)
        rad, NaN where failed, ok (N,), seconds per target (N,), attempts (N,)). Target i
        uses seed + i, so the answer does not depend on workers or load. When `termination`
        fires (time cap, cancel, Ctrl-C) the targets not yet solved come back failed.
        """
    def solve_from(self, T_world_tcp: typing.Any, q_start: typing.Any) -> typing.Any:
        """
        One damped least-squares attempt from q_start (6,) rad, no restarts: (6,) or None.
        """
    @property
    def arm(self) -> str:
        ...
    @property
    def reach_radius(self) -> float:
        """
        Distance (m) from the shoulder beyond which no pose is reachable.
        """
    @property
    def shoulder(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[3, 1]"]:
        """
        Position (3,) in the world frame of the arm's first joint (m).
        """
class MeshDiagnostics:
    """
    What is suspicious but usable about a mesh (reported, not fixed).
    """
    def __repr__(self) -> str:
        ...
    def summary(self) -> str:
        """
        One line for a warning message.
        """
    @property
    def boundary_edges(self) -> int:
        """
        Edges used by exactly one face (the mesh is open).
        """
    @property
    def clean(self) -> bool:
        """
        Closed and no degenerate faces.
        """
    @property
    def closed(self) -> bool:
        """
        Watertight and manifold: containment is tested for it.
        """
    @property
    def degenerate_triangles(self) -> int:
        """
        Zero-area faces (repeated or collinear vertices).
        """
    @property
    def non_manifold_edges(self) -> int:
        """
        Edges used by three or more faces.
        """
class TriangleMesh:
    """
    An indexed triangle mesh: vertices (V, 3) in m, faces (F, 3) indices.
    """
    def __init__(self, vertices: typing.Any, faces: typing.Any) -> None:
        """
        Build from vertices (V, 3) float m and faces (F, 3) integer indices. Raises
        MeshError on no triangles, non-finite vertices or out-of-range indices.
        """
    def __repr__(self) -> str:
        ...
    def diagnostics(self) -> MeshDiagnostics:
        """
        Degenerate triangles and open / non-manifold edges (MeshDiagnostics).
        """
    @property
    def faces(self) -> typing.Annotated[numpy.typing.NDArray[numpy.int64], "[m, 3]"]:
        """
        (F, 3) int64 vertex indices (a copy).
        """
    @property
    def hash(self) -> int:
        """
        64-bit content hash; equal meshes share one BVH in the cache.
        """
    @property
    def vertices(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[m, n]"]:
        """
        (V, 3) float64 vertex positions, m (a copy).
        """
class CollisionMesh:
    """
    A mesh prepared for collision: FCL OBBRSS BVH, bounds, inside test. Shared through the
    process-wide cache: equal content gives the same object.
    """
    def __init__(self, mesh: typing.Any) -> None:
        """
        Get or build the shared BVH for a mesh (TriangleMesh or (V, F)).
        """
    def contains(self, points: typing.Any) -> list[bool]:
        """
        For points (N, 3) in the mesh frame (m): inside the closed mesh (ray parity)? Always
        False for open meshes.
        """
    @property
    def aabb(self) -> tuple[typing.Annotated[numpy.typing.NDArray[numpy.float64], "[3, 1]"], typing.Annotated[numpy.typing.NDArray[numpy.float64], "[3, 1]"]]:
        """
        (min (3,), max (3,)) bounds in the mesh frame, m.
        """
    @property
    def build_seconds(self) -> float:
        """
        Seconds spent building the BVH and inside-test grid.
        """
    @property
    def diagnostics(self) -> MeshDiagnostics:
        ...
class HandPiece:
    """
    One rigid piece of a hand, in the TCP frame with the jaw closed.
    """
    def __repr__(self) -> str:
        ...
    @property
    def mesh(self) -> TriangleMesh:
        """
        TriangleMesh in the TCP frame, m.
        """
    @property
    def mesh_path(self) -> str:
        """
        The mesh file read ("" if none).
        """
    @property
    def moves(self) -> int:
        """
        0: fixed; +1 / -1: translated by +-width/2 along y with the jaw.
        """
    @property
    def name(self) -> str:
        """
        The piece's name (distinct within a hand).
        """
    @property
    def rotate_z_180(self) -> bool:
        """
        Turned 180 deg about z before the translation.
        """
class HandDescription:
    """
    What a hand.json describes, validated (read_hand_json): jaw range and pad size in m, the
    pieces with their meshes loaded (no collision model is built).
    """
    @property
    def info(self) -> typing.Any:
        """
        Every field of the file, as a dict (other fields than the ones read are informational).
        """
    @property
    def json(self) -> str:
        """
        The whole file as compact JSON text.
        """
    @property
    def max_width(self) -> float:
        """
        Largest jaw opening, m.
        """
    @property
    def min_width(self) -> float:
        """
        Smallest jaw opening, m.
        """
    @property
    def name(self) -> str:
        """
        The hand's name.
        """
    @property
    def pad_length(self) -> float:
        """
        Pad size along TCP z, m.
        """
    @property
    def pad_width(self) -> float:
        """
        Pad size along TCP x, m.
        """
    @property
    def pieces(self) -> list[HandPiece]:
        """
        The pieces (>= 1, distinct names).
        """
    @property
    def source(self) -> str:
        """
        The file read.
        """
class HandModel:
    """
    A parallel-jaw hand: rigid pieces in the TCP frame (origin between the fingertip pads,
    +z approach palm -> fingertips, fingers close along ±y), posed by the jaw width.
    """
    @typing.overload
    def __init__(self, name: str, pieces: list, max_width: typing.SupportsFloat | typing.SupportsIndex) -> None:
        """
        pieces: [(name, mesh, moves, rotate_z_180)], each mesh (TriangleMesh or (V, F)) in
        the TCP frame with the jaw closed; piece pose at jaw width w: Trans(0, moves*w/2, 0)
        * (RotZ(pi) if rotate_z_180). max_width: the jaw opening in m.
        """
    @typing.overload
    def __init__(self, description: HandDescription) -> None:
        """
        The collision model of a HandDescription (read_hand_json).
        """
    def piece_mesh(self, index: typing.SupportsInt | typing.SupportsIndex) -> TriangleMesh:
        """
        Mesh of piece `index` in the TCP frame, jaw closed.
        """
    def piece_poses(self, jaw_width: typing.SupportsFloat | typing.SupportsIndex) -> numpy.typing.NDArray[numpy.float64]:
        """
        T_tcp_piece (P, 4, 4) of every piece at jaw_width (m).
        """
    @property
    def max_width(self) -> float:
        """
        Largest jaw width, m.
        """
    @property
    def name(self) -> str:
        ...
    @property
    def piece_names(self) -> list[str]:
        """
        Names of the pieces, in construction order.
        """
class HeldParts:
    """
    Per-query state of both hands: the object each holds (at T_tcp_obj) and its jaw width.
    """
    def __init__(self) -> None:
        """
        Nothing held, both hands open (jaw width = the hand's max_width).
        """
    def held(self, arm: str) -> typing.Any:
        """
        (object, T_tcp_obj (4, 4)) held by the arm's hand, or None.
        """
    def hold(self, arm: str, object: str, T_tcp_obj: typing.Any) -> None:
        """
        The hand of 'right'/'left' holds scene object `object` at T_tcp_obj (4, 4).
        """
    def jaw_width(self, arm: str) -> float:
        """
        Jaw width of the arm's hand in m (NaN = fully open).
        """
    def release(self, arm: str) -> None:
        """
        The arm's hand holds nothing.
        """
    def set_jaw_width(self, arm: str, jaw_width: typing.SupportsFloat | typing.SupportsIndex) -> None:
        """
        Jaw width of the arm's hand in m; NaN = fully open (max_width).
        """
class Clearance:
    """
    The closest checked pair of a state.
    """
    def __repr__(self) -> str:
        ...
    @property
    def a(self) -> str:
        ...
    @property
    def b(self) -> str:
        ...
    @property
    def distance(self) -> float:
        """
        m; 0 when the pair collides.
        """
class CollisionScene:
    """
    Table, parts, the robot's links posed by FK, a hand on each TCP and held parts, with an
    allowed-collision matrix. Queries are thread-safe and release the GIL. A body fully
    inside a closed mesh collides (containment is tested where surfaces do not meet).
    """
    def __init__(self, robot: RobotModel, hand: HandModel, *, containment: bool = True) -> None:
        """
        robot: RobotModel or None (hand-only scene); hand: HandModel or None. containment:
        report bodies fully inside closed meshes (False = FCL's surface-only answer).
        """
    def add_object(self, name: str, mesh: typing.Any, T_world_obj: typing.Any) -> None:
        """
        Add part `name`: mesh (TriangleMesh or (V, F), object frame, m) at T_world_obj (4, 4).
        """
    def allow(self, a: str, b: str) -> None:
        """
        Never report collisions between bodies a and b (link, hand, table or object names).
        """
    def allowed(self, a: str, b: str) -> bool:
        """
        Whether the allowed-collision matrix excludes the pair (a, b).
        """
    def body_names(self) -> list[str]:
        """
        Every body: links with geometry, right_hand, left_hand, table, objects.
        """
    def check_hand(self, arm: str, jaw_width: typing.SupportsFloat | typing.SupportsIndex, T_world_tcp: typing.Any, against: collections.abc.Sequence[str], *, held: tuple[str, typing.Any] | None = None, workers: typing.SupportsInt | typing.SupportsIndex = 1) -> numpy.typing.NDArray[numpy.bool]:
        """
        For T_world_tcp (N, 4, 4): does the hand at jaw_width (m), with held = (object,
        T_tcp_obj) if given, collide with the static bodies `against`? bool (N,), True =
        collides. `arm` selects the hand's allowed-collision row. GIL released.
        """
    def check_hand_pairs(self, jaw_width_right: typing.SupportsFloat | typing.SupportsIndex, T_right: typing.Any, jaw_width_left: typing.SupportsFloat | typing.SupportsIndex, T_left: typing.Any, *, held: HeldParts | None = None, workers: typing.SupportsInt | typing.SupportsIndex = 1) -> numpy.typing.NDArray[numpy.bool]:
        """
        For each i: does the right hand at T_right[i] collide with the left hand at T_left[i]
        (world, (N, 4, 4) each), with the parts in `held` (HeldParts)? bool (N,).
        """
    def colliding_pairs(self, q12: typing.Any, held: HeldParts | None = None) -> list[tuple[str, str]]:
        """
        Every colliding body pair [(a, b)] of q12 (12,) rad; empty when valid.
        """
    def colliding_pairs_batch(self, Q: typing.Any, held: collections.abc.Sequence[HeldParts], *, workers: typing.SupportsInt | typing.SupportsIndex = 1) -> list[list[tuple[str, str]]]:
        """
        colliding_pairs for each row of Q (N, 12) rad, held[i] (HeldParts) its hands' state
        (N entries, or one for all rows): [[(a, b)]] per row. GIL released.
        """
    def hands_clear(self, q12: typing.Any, held: HeldParts | None = None, *, clearance: typing.SupportsFloat | typing.SupportsIndex) -> bool:
        """
        Whether every hand and held part keeps at least clearance m from every object it does
        not hold (pairs the matrix allows excepted).
        """
    def is_valid(self, q12: typing.Any, held: HeldParts | None = None) -> bool:
        """
        Is q12 (12,) rad collision-free, with the hands and parts of `held` (HeldParts)?
        """
    def is_valid_batch(self, Q: typing.Any, held: HeldParts | None = None, *, workers: typing.SupportsInt | typing.SupportsIndex = 1) -> numpy.typing.NDArray[numpy.bool]:
        """
        is_valid for each row of Q (N, 12) rad: bool (N,), True = valid. GIL released.
        """
    def mesh_warnings(self) -> list[tuple[str, str]]:
        """
        [(body, problem)] for robot and hand meshes that are open or degenerate.
        """
    def min_distance(self, q12: typing.Any, held: HeldParts | None = None) -> Clearance:
        """
        Clearance: the smallest distance (m) over the checked pairs of q12, and the pair.
        """
    def object_mesh(self, name: str) -> CollisionMesh:
        """
        The shared CollisionMesh of part `name`.
        """
    def object_pose(self, name: str) -> numpy.typing.NDArray[numpy.float64]:
        """
        T_world_obj (4, 4) of part `name`.
        """
    def remove_object(self, name: str) -> None:
        """
        Remove part `name`.
        """
    def remove_table(self) -> None:
        """
        Remove the table.
        """
    def set_object_pose(self, name: str, T_world_obj: typing.Any) -> None:
        """
        Move part `name` to T_world_obj (4, 4).
        """
    def set_table(self, top_height: typing.SupportsFloat | typing.SupportsIndex, size: typing.Any, center: typing.Any, thickness: typing.SupportsFloat | typing.SupportsIndex = 0.05) -> None:
        """
        Box table "table": top face at z = top_height (m, world), extent size = (sx, sy) m
        centred at center = (cx, cy) m, thickness m deep.
        """
    @property
    def containment(self) -> bool:
        """
        Whether bodies fully inside closed meshes are reported.
        """
    @containment.setter
    def containment(self, arg1: bool) -> None:
        ...
class StateValidator:
    """
    Validity of a configuration q12 = [RARM_JOINT0..5, LARM_JOINT0..5] (rad), e.g.
    collision-free with held parts attached. Thread safe by contract.
    """
    def check_path(self, path: typing.Any, resolution: typing.SupportsFloat | typing.SupportsIndex) -> dict:
        """
        Dense sweep of a path (N, 12) rad: every waypoint and the states at steps of at most
        `resolution` rad per joint between them. Returns {valid, segment, fraction, q, checks}.
        """
    def describe_collision(self, q: typing.Any) -> list:
        """
        The colliding pairs [(a, b), ...] at q (12,) rad; [] when none/unknown.
        """
    def is_valid(self, q: typing.Any) -> bool:
        """
        Whether q (12,) rad is valid.
        """
    def is_valid_batch(self, Q: typing.Any) -> numpy.typing.NDArray[numpy.bool]:
        """
        Validity (N,) bool of the configurations Q (N, 12) rad.
        """
class CallbackValidator(StateValidator):
    """
    A StateValidator calling Python: is_valid(q (12,)) -> bool and optionally
    describe(q) -> [(a, b), ...]. Takes the GIL per call (slow; tests and baselines).
    """
    def __init__(self, is_valid: collections.abc.Callable, *, describe: typing.Any = None) -> None:
        """
        Wrap Python callables; an exception they raise is re-raised by the planner call.
        """
class SceneValidator(StateValidator):
    """
    The collision scene's full-state check as a StateValidator: CollisionScene.is_valid(q,
    held), minus the `allowed` pairs (contacts intended during one motion).
    """
    def __init__(self, scene: CollisionScene, held: typing.Any = None, *, allowed: collections.abc.Sequence[tuple[str, str]] = []) -> None:
        """
        Validator over a CollisionScene (kept alive) with HeldParts `held` (None: nothing
        held, hands open) and `allowed` [(a, b), ...] body pairs ignored.
        """
    @property
    def allowed(self) -> list:
        """
        Body pairs ignored by this validator.
        """
class MotionPlanResult:
    """
    One 12-D motion query: status, paths (rad) and timings (s).
    """
    def __repr__(self) -> str:
        ...
    @property
    def colliding_pairs(self) -> list:
        """
        [(a, b), ...] for invalid_start / invalid_goal.
        """
    @property
    def length(self) -> float:
        """
        rad (12-D Euclidean), ≤ raw_length.
        """
    @property
    def message(self) -> str:
        """
        Why, for anything but success.
        """
    @property
    def path(self) -> numpy.typing.NDArray[numpy.float64]:
        """
        Simplified waypoints (M, 12) rad; empty unless solved. Linear in joint space between.
        """
    @property
    def planning_time(self) -> float:
        """
        s, to the first solution.
        """
    @property
    def raw_length(self) -> float:
        """
        rad (12-D Euclidean).
        """
    @property
    def raw_path(self) -> numpy.typing.NDArray[numpy.float64]:
        """
        The planner's waypoints (N, 12) rad.
        """
    @property
    def simplification_cut_short(self) -> bool:
        """
        Whether the termination ended simplification early.
        """
    @property
    def simplification_time(self) -> float:
        """
        s.
        """
    @property
    def solved(self) -> bool:
        """
        status == Status.success.
        """
    @property
    def status(self) -> Status:
        """
        dualasm.Status.
        """
    @property
    def total_time(self) -> float:
        """
        s, everything.
        """
    @property
    def validity_checks(self) -> int:
        """
        Calls to the validator.
        """
class MotionPlanner:
    """
    12-D dual-arm motion planner over OMPL (RealVectorStateSpace(12), bounds from the
    URDF limits): rrt (the paper: goal bias 0.3), rrtconnect, bitrrt,
    rrtstar, prm; 500 random shortcuts; dense re-check of the returned path.
    """
    @typing.overload
    def __init__(self, model: RobotModel, validator: StateValidator) -> None:
        """
        Planner with the model's joint limits as bounds; keeps the validator alive.
        """
    @typing.overload
    def __init__(self, lower: typing.Any, upper: typing.Any, validator: StateValidator) -> None:
        """
        Planner with explicit bounds lower, upper (12,) rad.
        """
    def plan(self, q_start: typing.Any, q_goal: typing.Any, *, planner: str = 'rrt', termination: Termination | None = None, seed: typing.SupportsInt | typing.SupportsIndex = 0, range: typing.SupportsFloat | typing.SupportsIndex = 0.0, goal_bias: typing.SupportsFloat | typing.SupportsIndex = 0.3, resolution: typing.SupportsFloat | typing.SupportsIndex = 0.02, shortcut_attempts: typing.SupportsInt | typing.SupportsIndex = 500, shortcut_range_ratio: typing.SupportsFloat | typing.SupportsIndex = 0.33, reduce_vertices: bool = False, smooth: bool = False, smooth_steps: typing.SupportsInt | typing.SupportsIndex = 5, max_iterations: typing.SupportsInt | typing.SupportsIndex = 0) -> MotionPlanResult:
        """
        Plan from q_start to q_goal (12,) rad before `termination` fires (planning,
        simplification and the final check; None: Termination(5.0)), GIL released. range (rad, 0 = OMPL's choice, 20 % of the space's
        extent); resolution = largest joint step (rad) between checked states;
        same seed -> the same path. Ctrl-C raises KeyboardInterrupt promptly.
        """
    def simplify(self, path: typing.Any, *, termination: Termination | None = None, seed: typing.SupportsInt | typing.SupportsIndex = 0, resolution: typing.SupportsFloat | typing.SupportsIndex = 0.02, shortcut_attempts: typing.SupportsInt | typing.SupportsIndex = 500, shortcut_range_ratio: typing.SupportsFloat | typing.SupportsIndex = 0.33, reduce_vertices: bool = False, smooth: bool = False) -> numpy.typing.NDArray[numpy.float64]:
        """
        Shortcut (and optionally reduce / smooth) a valid path (N, 12) rad until `termination`
        fires (None: Termination(1.0)); never longer.
        """
    @property
    def lower(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[m, 1]"]:
        """
        Lower bounds (12,) rad.
        """
    @property
    def upper(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[m, 1]"]:
        """
        Upper bounds (12,) rad.
        """
    @property
    def validator(self) -> StateValidator:
        """
        The validator.
        """
class StraightLineResult:
    """
    Straight TCP lines of both arms: status, IK waypoints (rad).
    """
    def __repr__(self) -> str:
        ...
    @property
    def colliding_pairs(self) -> list:
        """
        [(a, b), ...] at the first invalid state.
        """
    @property
    def max_line_error(self) -> float:
        """
        m, largest TCP distance from the line at checked states.
        """
    @property
    def message(self) -> str:
        """
        Why, for anything but success.
        """
    @property
    def path(self) -> numpy.typing.NDArray[numpy.float64]:
        """
        IK waypoints (N, 12) rad from q_start to the end of the line.
        """
    @property
    def solved(self) -> bool:
        """
        status == Status.success.
        """
    @property
    def status(self) -> Status:
        """
        dualasm.Status.
        """
    @property
    def time(self) -> float:
        """
        s.
        """
    @property
    def validity_checks(self) -> int:
        """
        Calls to the validator.
        """
class StraightLinePlanner:
    """
    Straight TCP lines for both arms at once by IK interpolation (each waypoint seeded
    with the previous solution), joint jumps rejected, collisions checked between.
    """
    def __init__(self, model: RobotModel, *, table_size: typing.SupportsInt | typing.SupportsIndex = 20000, ik_right: IkSolver | None = None, ik_left: IkSolver | None = None) -> None:
        """
        Shares the IkSolvers ik_right / ik_left of this model (no new seed tables), or builds
        one per arm with seed tables of table_size entries.
        """
    def plan(self, validator: StateValidator, q_start: typing.Any, T_world_tcp_goal: typing.Any, *, step: typing.SupportsFloat | typing.SupportsIndex = 0.005, rotation_step: typing.SupportsFloat | typing.SupportsIndex = 0.05, max_joint_step: typing.SupportsFloat | typing.SupportsIndex = 0.15, resolution: typing.SupportsFloat | typing.SupportsIndex = 0.02, line_tolerance: typing.SupportsFloat | typing.SupportsIndex = 0.001, termination: Termination | None = None) -> StraightLineResult:
        """
        Move both TCPs from their poses at q_start (12,) rad to T_world_tcp_goal (2, 4, 4)
        (right, left; world frame) along straight lines (orientation by slerp). step (m),
        rotation_step (rad) between IK waypoints; max_joint_step (rad) rejects jumps;
        resolution (rad) between collision checks; line_tolerance (m). Stops with timeout /
        cancelled once `termination` fires (None: no budget; Ctrl-C still stops it).
        """
class AssemblyMotionSegment:
    """
    One segment of an assembly motion: waypoints (rad), its timing from
    t = 0 (s) and the jaw widths (m) per sample.
    """
    @property
    def colliding_pairs(self) -> list:
        """
        [(a, b), ...] at the failing state, when named.
        """
    @property
    def gripper(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[m, n]"]:
        """
        Jaw widths (M, 2) m per sample.
        """
    @property
    def held(self) -> typing.Any:
        """
        (right, left) part names held (None: nothing).
        """
    @property
    def kind(self) -> str:
        """
        'plan' (12-D plan), 'line' (straight TCP lines) or 'gripper' (jaws only).
        """
    @property
    def length(self) -> float:
        """
        rad.
        """
    @property
    def message(self) -> str:
        """
        Why, for anything but success.
        """
    @property
    def name(self) -> str:
        """
        'to_pregrasp', 'approach', 'close', 'lift', 'transfer', 'insert', 'release',
        'retreat' (dualasm.plan.SegmentName values).
        """
    @property
    def path(self) -> numpy.typing.NDArray[numpy.float64]:
        """
        Waypoints (N, 12) rad.
        """
    @property
    def planning_time(self) -> float:
        """
        s.
        """
    @property
    def q(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[m, n]"]:
        """
        Positions (M, 12) rad.
        """
    @property
    def qd(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[m, n]"]:
        """
        Velocities (M, 12) rad/s.
        """
    @property
    def qdd(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[m, n]"]:
        """
        Accelerations (M, 12) rad/s².
        """
    @property
    def raw_length(self) -> float:
        """
        rad.
        """
    @property
    def status(self) -> Status:
        """
        dualasm.Status.
        """
    @property
    def t(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[m, 1]"]:
        """
        Sample times (M,) s from 0; empty unless success.
        """
    @property
    def width(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[m, 1]"]:
        """
        Jaw widths (2,) m during the segment (a gripper segment: at its end).
        """
class AssemblyMotionResult:
    """
    The assembly motion: segments in order and the timed ones joined into one trajectory.
    """
    @property
    def T_world_product_placed(self) -> typing.Any:
        """
        (4, 4) the product where place_down ended (FK, m), or None.
        """
    @property
    def attached(self) -> typing.Annotated[numpy.typing.NDArray[numpy.bool], "[m, 2]"]:
        """
        (M, 2) bool: whether the right / left hand holds its part.
        """
    @property
    def failed_segment(self) -> typing.Any:
        """
        Name of the first failed segment, or None.
        """
    @property
    def gripper(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[m, n]"]:
        """
        Jaw widths (M, 2) m.
        """
    @property
    def place_index(self) -> typing.Any:
        """
        Index of the place candidate used, or None (no place planned).
        """
    @property
    def planning_time(self) -> float:
        """
        s, the whole call.
        """
    @property
    def q(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[m, n]"]:
        """
        (M, 12) rad.
        """
    @property
    def qd(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[m, n]"]:
        """
        (M, 12) rad/s.
        """
    @property
    def qdd(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[m, n]"]:
        """
        (M, 12) rad/s².
        """
    @property
    def segments(self) -> list[AssemblyMotionSegment]:
        """
        [AssemblyMotionSegment].
        """
    @property
    def spans(self) -> list:
        """
        [(name, first, last)]: the samples of each timed segment (consecutive ones share
        their boundary sample).
        """
    @property
    def status(self) -> Status:
        """
        success when every segment is, else the first failed segment's.
        """
    @property
    def t(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[m, 1]"]:
        """
        Sample times (M,) s of the joined timed segments.
        """
class ClampedCubicSpline:
    """
    Interpolating cubic spline with zero first derivative at both ends (scipy's
    CubicSpline(bc_type='clamped')); the path TOPP-RA times.
    """
    def __call__(self, s: typing.Any, order: typing.SupportsInt | typing.SupportsIndex = 0) -> typing.Any:
        """
        Value (order 0) or derivative (1, 2) w.r.t. s at s (a number: (n,); (M,): (M, n));
        s is clamped to the knots.
        """
    def __init__(self, knots: typing.Any, values: typing.Any) -> None:
        """
        Spline through values (N, n) at strictly increasing knots (N,), N ≥ 2.
        """
    @property
    def dof(self) -> int:
        """
        n, values per knot.
        """
    @property
    def knots(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[m, 1]"]:
        """
        The knots (N,).
        """
class TimedPath:
    """
    A path timed from rest to rest, sampled every dt (times slowdown).
    """
    def __repr__(self) -> str:
        ...
    @property
    def duration(self) -> float:
        """
        s, the last sample time.
        """
    @property
    def exact(self) -> bool:
        """
        Timed along the waypoint polyline, stopping at each waypoint.
        """
    @property
    def grid_points(self) -> int:
        """
        TOPP-RA grid size used.
        """
    @property
    def message(self) -> str:
        """
        Why, when infeasible.
        """
    @property
    def q(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[m, n]"]:
        """
        Positions (M, n) rad.
        """
    @property
    def qd(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[m, n]"]:
        """
        Velocities (M, n) rad/s.
        """
    @property
    def qdd(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[m, n]"]:
        """
        Accelerations (M, n) rad/s².
        """
    @property
    def s(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[m, 1]"]:
        """
        Spline parameter (M,) at the samples, 0..1.
        """
    @property
    def slowdown(self) -> float:
        """
        ≥ 1: uniform slow-down applied so every sample is within the limits.
        """
    @property
    def solved(self) -> bool:
        """
        status == Status.success.
        """
    @property
    def status(self) -> Status:
        """
        dualasm.Status: success or infeasible.
        """
    @property
    def t(self) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[m, 1]"]:
        """
        Sample times (M,) s, from 0.
        """
class AssemblySolution:
    """
    One feasible assembly (see dualasm.assembly.Solution).
    """
    @property
    def T_world_A(self) -> numpy.typing.NDArray[numpy.float64]:
        """
        (4, 4) pose of A at assembly.
        """
    @property
    def T_world_B(self) -> numpy.typing.NDArray[numpy.float64]:
        """
        (4, 4) pose of B at assembly.
        """
    @property
    def arm_for_A(self) -> str:
        """
        The arm holding part A.
        """
    @property
    def candidate(self) -> int:
        """
        Index into the candidate poses.
        """
    @property
    def grasp(self) -> typing.Annotated[list[int], "FixedSize(2)"]:
        """
        (right, left): the grasp id each arm uses (index into its part's grasps).
        """
    @property
    def part(self) -> typing.Annotated[list[int], "FixedSize(2)"]:
        """
        (right, left): the part each arm holds, 0 = A, 1 = B.
        """
    @property
    def q_assembly(self) -> numpy.typing.NDArray[numpy.float64]:
        """
        (12,) rad at assembly.
        """
    @property
    def q_grasp(self) -> numpy.typing.NDArray[numpy.float64]:
        """
        (12,) rad at grasp.
        """
    @property
    def q_preassembly(self) -> numpy.typing.NDArray[numpy.float64]:
        """
        (12,) rad at pre-assembly.
        """
    @property
    def q_pregrasp(self) -> numpy.typing.NDArray[numpy.float64]:
        """
        (12,) rad at pre-grasp.
        """
    @property
    def score(self) -> float:
        """
        Weighted score, higher is better.
        """
    @property
    def score_terms(self) -> typing.Annotated[list[float], "FixedSize(4)"]:
        """
        (grasp, joint_margin, manipulability, separation), each in [0, 1].
        """
class FunnelStage:
    """
    Candidates one filter stage examined and passed.
    """
    @property
    def arm(self) -> str:
        """
        "right", "left" or "both".
        """
    @property
    def name(self) -> str:
        ...
    @property
    def passed(self) -> int:
        ...
    @property
    def reasons(self) -> list[tuple[str, int]]:
        """
        [(reason, count)] of the rejections, most frequent first (ties by name).
        """
    @property
    def tested(self) -> int:
        ...
class SearchResult:
    """
    Raw result of AssemblySearch.search.
    """
    @property
    def candidates_examined(self) -> int:
        ...
    @property
    def funnel(self) -> list[FunnelStage]:
        """
        Stages in the order applied.
        """
    @property
    def ik_calls(self) -> int:
        """
        IK solves run (cache misses)
        """
    @property
    def method(self) -> str:
        ...
    @property
    def pairs_per_candidate(self) -> list:
        """
        [(candidate, arm_for_A, feasible pairs)] per candidate examined.
        """
    @property
    def solutions(self) -> list[AssemblySolution]:
        """
        Best score first.
        """
    @property
    def status(self) -> Status:
        """
        Status.success, .infeasible, .timeout or .cancelled.
        """
    @property
    def time_hand(self) -> float:
        """
        s, thread time in hand-only checks
        """
    @property
    def time_ik(self) -> float:
        """
        s, thread time in IK
        """
    @property
    def time_state(self) -> float:
        """
        s, thread time in full-state checks
        """
    @property
    def wall_time(self) -> float:
        """
        s
        """
class AssemblySearch:
    """
    The assembly-pose search (C++ dualasm::AssemblySearch) with its own collision scenes
    and the given IK solvers (or its own). Build once per task; search() as often as needed.
    """
    def __init__(self, model: RobotModel, hand: HandModel, *, mesh_A: typing.Any, mesh_B: typing.Any, grasps_A: typing.Any, grasps_B: typing.Any, T_A_B: typing.Any, direction_A: typing.Any, retreat: typing.SupportsFloat | typing.SupportsIndex, T_world_A_table: typing.Any, T_world_B_table: typing.Any, center_A: typing.Any, center_B: typing.Any, candidates: typing.Any, arm_for_A: collections.abc.Sequence[str], approach_distance: typing.SupportsFloat | typing.SupportsIndex, open_width: typing.SupportsFloat | typing.SupportsIndex, side_margin: typing.SupportsFloat | typing.SupportsIndex, symmetry_margin: typing.SupportsFloat | typing.SupportsIndex, q_home: typing.Any, table: typing.Any, allowed: collections.abc.Sequence[tuple[str, str]] = [], ik_table_size: typing.SupportsInt | typing.SupportsIndex = 20000, ik_right: IkSolver | None = None, ik_left: IkSolver | None = None) -> None:
        """
        meshes: TriangleMesh or (V (n,3) m, F (m,3)); grasps_*: (poses (N,4,4) T_part_tcp,
        widths (N,) m, scores (N,)); T_A_B, T_world_*_table (4,4); direction_A (3,) unit,
        A's frame; retreat, approach_distance, open_width, margins in m; centers (3,) in
        the part frames; candidates (K,4,4) T_world_A; arm_for_A: ['right'] / ['left'] /
        ['right', 'left']; q_home (12,) rad; table: None or (top_height, (sx, sy),
        (cx, cy), thickness) m; allowed: [(body, body)] pairs never reported in full-state
        checks; ik_right / ik_left: IkSolvers of this model to share (their seed tables are
        not rebuilt), else new ones with seed tables of ik_table_size entries.
        """
    def check_hand(self, arm: str, T_world_tcp: typing.Any, width: typing.SupportsFloat | typing.SupportsIndex, *, table: bool = False, T_world_A: typing.Any = None, T_world_B: typing.Any = None) -> bool:
        """
        The search's own hand-only query: whether the hand at T_world_tcp (4,4), jaw width
        (m), touches the table and/or part A / B at the given (4,4) poses.
        """
    def hands_collide(self, T_world_right: typing.Any, width_right: typing.SupportsFloat | typing.SupportsIndex, T_world_left: typing.Any, width_left: typing.SupportsFloat | typing.SupportsIndex) -> bool:
        """
        The search's own hand-vs-hand query (poses (4,4), widths m).
        """
    def ik(self, arm: str, T_world_tcp: typing.Any, q_seed: typing.Any, *, seed: typing.SupportsInt | typing.SupportsIndex, max_attempts: typing.SupportsInt | typing.SupportsIndex = 7) -> typing.Any:
        """
        The search's own single IK query (same solver and budget): (6,) rad or None.
        """
    def parts_collide(self, T_A_B: typing.Any) -> bool:
        """
        The search's own part-vs-part query: whether A and B touch with B at T_A_B (4,4)
        in A's frame (asked once per search for assembly and pre-assembly).
        """
    def search(self, method: str, *, seed: typing.SupportsInt | typing.SupportsIndex = 0, workers: typing.SupportsInt | typing.SupportsIndex = 1, max_solutions: typing.SupportsInt | typing.SupportsIndex = 0, termination: Termination | None = None, candidate_order: collections.abc.Sequence[typing.SupportsInt | typing.SupportsIndex] = [], ik_max_attempts: typing.SupportsInt | typing.SupportsIndex = 7, side_constraint: bool = True, symmetry_filter: bool = True, workspace_test: bool = True, weights: typing.Annotated[collections.abc.Sequence[typing.SupportsFloat | typing.SupportsIndex], "FixedSize(4)"] = [1.0, 1.0, 1.0, 0.5], reasons: bool = True, straight_lines: bool = True, lift_height: typing.SupportsFloat | typing.SupportsIndex = 0.05, retreat_distance: typing.SupportsFloat | typing.SupportsIndex = 0.0, retreat_arms: str = 'both', release_opening: typing.SupportsFloat | typing.SupportsIndex = 0.0) -> SearchResult:
        """
        Run one search without the GIL (method 'method1' | 'method2' | 'exhaustive').
        Deterministic for a seed and the same for any number of workers. termination: a
        Termination (None = none) ending the search with Status.timeout / .cancelled and
        the solutions so far; max_solutions 0 = all (exhaustive); candidate_order:
        candidate indices to try, in order (empty = all); reasons: record why each stage
        rejects (FunnelStage.reasons); straight_lines: the last stage checks that each arm
        follows the approach, the lift (lift_height m up), the insertion and the retreat
        (retreat_distance m back, by both hands or retreat_arms 'insert': the one holding
        B; 0 = none) in one IK branch (1 mm samples, no joint
        jump over 0.1 rad). release_opening (m): the hands are checked at assembly with the
        hand holding B that much wider than its grasp (it must open to let go). Ctrl-C
        raises KeyboardInterrupt.
        """
    def state_valid(self, q12: typing.Any, held: typing.Any, *, held_on_table: bool = False) -> bool:
        """
        The search's own full-state query: q12 (12,) rad; held = ((part, T_tcp_part, width)
        right, (...) left) with part 0 = A, 1 = B, -1 = empty hand.
        """
    @property
    def num_candidates(self) -> int:
        """
        Number of candidate poses.
        """
class HandoverSolution:
    """
    One feasible handover (see dualasm.handover.HandoverSolution).
    """
    @property
    def T_world_part(self) -> numpy.typing.NDArray[numpy.float64]:
        """
        (4, 4) pose of the part at the handover.
        """
    @property
    def candidate(self) -> int:
        """
        Index into the candidates.
        """
    @property
    def giving_grasp(self) -> int:
        """
        Index into the giving grasps.
        """
    @property
    def q_handover(self) -> numpy.typing.NDArray[numpy.float64]:
        """
        (12,) rad, both hands on the part.
        """
    @property
    def q_pregrasp(self) -> numpy.typing.NDArray[numpy.float64]:
        """
        (12,) rad, the receiving arm at its pre-grasp, the giving arm holding.
        """
    @property
    def receiving_grasp(self) -> int:
        """
        Index into the receiving grasps.
        """
    @property
    def score(self) -> float:
        """
        Weighted score, higher is better.
        """
    @property
    def score_terms(self) -> typing.Annotated[list[float], "FixedSize(4)"]:
        """
        (grasp, joint_margin, manipulability, separation), each in [0, 1].
        """
class HandoverResult:
    """
    Raw result of HandoverSearch.search.
    """
    @property
    def candidates_examined(self) -> int:
        ...
    @property
    def funnel(self) -> list[FunnelStage]:
        """
        Stages in the order applied.
        """
    @property
    def ik_calls(self) -> int:
        """
        IK solves run
        """
    @property
    def solutions(self) -> list[HandoverSolution]:
        """
        Best score first.
        """
    @property
    def status(self) -> Status:
        """
        Status.success, .infeasible, .timeout or .cancelled.
        """
    @property
    def time_hand(self) -> float:
        """
        s in hand-only checks
        """
    @property
    def time_ik(self) -> float:
        """
        s in IK and the approach line
        """
    @property
    def time_state(self) -> float:
        """
        s in full-state checks
        """
    @property
    def wall_time(self) -> float:
        """
        s
        """
class HandoverSearch:
    """
    The handover-pose search (C++ dualasm::HandoverSearch) with its own collision scenes
    for one part. Build once per part; search() as often as needed.
    """
    def __init__(self, model: RobotModel, hand: HandModel, *, mesh: typing.Any, table: typing.Any, allowed: collections.abc.Sequence[tuple[str, str]] = [], ik_table_size: typing.SupportsInt | typing.SupportsIndex = 20000, ik_right: IkSolver | None = None, ik_left: IkSolver | None = None) -> None:
        """
        mesh: TriangleMesh or (V (n,3) m, F (m,3)) in the part frame; table: None or
        (top_height, (sx, sy), (cx, cy), thickness) m; allowed: [(body, body)] pairs never
        reported in full-state checks; ik_right / ik_left: IkSolvers of this model to share.
        """
    def hands_collide(self, T_right: typing.Any, width_right: typing.SupportsFloat | typing.SupportsIndex, T_left: typing.Any, width_left: typing.SupportsFloat | typing.SupportsIndex) -> bool:
        """
        The search's own hand-vs-hand query (poses (4,4) in one frame, widths m).
        """
    def search(self, *, giving_grasps: typing.Any, receiving_grasps: typing.Any, giving_ids: collections.abc.Sequence[typing.SupportsInt | typing.SupportsIndex], receiving_ids: collections.abc.Sequence[typing.SupportsInt | typing.SupportsIndex], giving_arm: str, candidates: typing.Any, approach_distance: typing.SupportsFloat | typing.SupportsIndex, open_width: typing.SupportsFloat | typing.SupportsIndex, symmetry_margin: typing.SupportsFloat | typing.SupportsIndex, q_home: typing.Any, seed: typing.SupportsInt | typing.SupportsIndex = 0, max_solutions: typing.SupportsInt | typing.SupportsIndex = 0, termination: Termination | None = None, time_budget: typing.SupportsFloat | typing.SupportsIndex = 0.0, ik_max_attempts: typing.SupportsInt | typing.SupportsIndex = 7, symmetry_filter: bool = True, workspace_test: bool = True, approach_line: bool = True, reasons: bool = True, release_opening: typing.SupportsFloat | typing.SupportsIndex = 0.0, retreat_distance: typing.SupportsFloat | typing.SupportsIndex = 0.05, weights: typing.Annotated[collections.abc.Sequence[typing.SupportsFloat | typing.SupportsIndex], "FixedSize(4)"] = [1.0, 1.0, 1.0, 0.5]) -> HandoverResult:
        """
        Run one search without the GIL. *_grasps: (poses (N,4,4) T_part_tcp, widths (N,) m,
        scores (N,)); *_ids: grasp indices to try, in order; giving_arm 'right' | 'left';
        candidates (K,4,4) T_world_part; approach_distance, open_width, symmetry_margin m;
        q_home (12,) rad; max_solutions 0 = all; termination: a Termination or None,
        time_budget s (0 = none): Status.timeout / .cancelled with the solutions so far;
        Ctrl-C raises KeyboardInterrupt. Deterministic for a seed.
        """
class Rasterizer:
    """
    A CPU z-buffer rasterizer: meshes are added once, then drawn at any poses and camera
    to an RGB image. Flat Lambert shading (ambient + a key light that moves with the
    camera + a fill light fixed in the world), both sides of every face drawn, darker
    silhouette and crease lines, antialiasing by supersampling. No GL, no display.
    """
    def __init__(self, *, background: typing.Any = ..., ambient: typing.SupportsFloat | typing.SupportsIndex = 0.28, key_direction_camera: typing.Any = ..., key_intensity: typing.SupportsFloat | typing.SupportsIndex = 0.75, fill_direction_world: typing.Any = ..., fill_intensity: typing.SupportsFloat | typing.SupportsIndex = 0.4, gamma: typing.SupportsFloat | typing.SupportsIndex = 2.2, edge_darkening: typing.SupportsFloat | typing.SupportsIndex = 0.4, crease_degrees: typing.SupportsFloat | typing.SupportsIndex = 40.0) -> None:
        """
        background: RGB 0..1 written as it is. A face of colour c with camera-facing normal
        n is lit c * (ambient + key_intensity * max(0, n.key) + fill_intensity *
        max(0, n.fill)), clipped to 1, then raised to 1/gamma. key_direction_camera points
        towards the key light in the camera frame (OpenGL: -z forward, +y up);
        fill_direction_world towards the fill light in the world. Silhouette and crease
        (> crease_degrees) samples are darkened by edge_darkening (0..1; 0 = no lines).
        """
    def __len__(self) -> int:
        """
        Number of meshes added.
        """
    def __repr__(self) -> str:
        ...
    def add_mesh(self, mesh: typing.Any, color: typing.Any) -> int:
        """
        Add a mesh (TriangleMesh, trimesh-like or (V, F)) in its own frame, m, drawn in
        color (RGB 0..1). Returns its index: render() takes one pose per mesh, in order.
        """
    def render(self, poses: typing.Any, T_world_camera: typing.Any, yfov: typing.SupportsFloat | typing.SupportsIndex, width: typing.SupportsInt | typing.SupportsIndex, height: typing.SupportsInt | typing.SupportsIndex, supersampling: typing.SupportsInt | typing.SupportsIndex = 2, znear: typing.SupportsFloat | typing.SupportsIndex = 0.05, zfar: typing.SupportsFloat | typing.SupportsIndex = 20.0) -> numpy.typing.NDArray[numpy.uint8]:
        """
        Draw every mesh at poses (N, 4, 4) T_world_mesh seen from T_world_camera (4, 4;
        OpenGL convention: the camera looks along its -z, +y up) with vertical field of
        view yfov (rad) into an RGB uint8 array (height, width, 3), row 0 at the top.
        supersampling (1..4) samples per pixel side are box-filtered (antialiasing).
        Geometry nearer than znear is clipped, farther than zfar (m) not drawn. Raises
        InputError on sizes outside 1..8192 or a pose count that is not len(self).
        """
class JointTrajectoryPoint:
    """
    One trajectory_msgs/JointTrajectoryPoint.
    """
    @property
    def positions(self) -> list[float]:
        """
        rad, in joint_names order.
        """
    @property
    def time_from_start(self) -> float:
        """
        s from the plan's first sample.
        """
    @property
    def velocities(self) -> list[float]:
        """
        rad/s.
        """
class JointTrajectory:
    """
    One trajectory_msgs/JointTrajectory (header stamp zero).
    """
    def __len__(self) -> int:
        ...
    @property
    def joint_names(self) -> list[str]:
        """
        The joints, in column order.
        """
    @property
    def points(self) -> list[JointTrajectoryPoint]:
        """
        One JointTrajectoryPoint per sample.
        """
class GripperEvent:
    """
    A control_msgs/GripperCommand at a time.
    """
    DEFAULT_MAX_EFFORT: typing.ClassVar[float] = 100.0
    def __repr__(self) -> str:
        ...
    @property
    def max_effort(self) -> float:
        """
        N.
        """
    @property
    def position(self) -> float:
        """
        m: the jaw width to reach.
        """
    @property
    def time_from_start(self) -> float:
        """
        s.
        """
class ControllerExport:
    """
    A plan for a controller: three JointTrajectory and the gripper events per arm.
    """
    @property
    def both_arms(self) -> JointTrajectory:
        """
        All twelve, [right 6, left 6].
        """
    @property
    def grippers(self) -> typing.Annotated[list[list[GripperEvent]], "FixedSize(2)"]:
        """
        [right events, left events], each in time order.
        """
    @property
    def left_arm(self) -> JointTrajectory:
        """
        The six LARM joints.
        """
    @property
    def right_arm(self) -> JointTrajectory:
        """
        The six RARM joints.
        """
def assembly_ik_seed(seed: typing.SupportsInt | typing.SupportsIndex, arm: typing.SupportsInt | typing.SupportsIndex, part: typing.SupportsInt | typing.SupportsIndex, grasp: typing.SupportsInt | typing.SupportsIndex, candidate: typing.SupportsInt | typing.SupportsIndex, pose: typing.SupportsInt | typing.SupportsIndex) -> int:
    """
    The IK seed the search gives one target (arm 0 right / 1 left, part 0 A / 1 B,
    candidate -1 for table poses, pose 0 pre-grasp, 1 grasp, 2 assembly, 3 pre-assembly).
    """
def build_controller_export(times: typing.Any, q: typing.Any, segments: collections.abc.Sequence[tuple[typing.SupportsInt | typing.SupportsIndex, typing.SupportsInt | typing.SupportsIndex]], gripper_widths: typing.Any, joint_names: collections.abc.Sequence[str]) -> ControllerExport:
    """
    The controller export of a trajectory: times (T,) s non-decreasing; q (T, 12) rad
    [right 6, left 6]; segments [(start, end)] sample index spans (empty: the whole
    trajectory); gripper_widths (T, 2) m [right, left]; joint_names the 12 names in q's order.
    Velocities (rad/s) are central differences within each segment, 0 at its ends; a gripper
    event at t = 0 and whenever a jaw starts moving, to the width it reaches, at
    GripperEvent.DEFAULT_MAX_EFFORT N. InputError names the argument on a wrong size or a non-finite value.
    """
def chord_length_parameters(waypoints: typing.Any) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[m, 1]"]:
    """
    Cumulative chord length of waypoints (N, n) divided by the total: (N,) from 0 to 1.
    Coinciding consecutive waypoints (≤ 1e-12 rad apart) raise InputError.
    """
def densify_path(path: typing.Any, resolution: typing.SupportsFloat | typing.SupportsIndex) -> numpy.typing.NDArray[numpy.float64]:
    """
    The path (N, 12) with states inserted so no joint moves more than resolution rad.
    """
def group_state_q12(state: GroupState, model: RobotModel, source: str = '<srdf>') -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[m, 1]"]:
    """
    q12 (12,) rad of a group state: its 12 arm joint values. SrdfError if one is missing
    or outside the URDF limits.
    """
def ik_seed_tables_built() -> int:
    """
    IK seed tables built in this process so far (diagnostic: planners built from a Robot
    share its solvers' tables instead of building their own).
    """
def initial_pose(model: RobotModel, srdf: Srdf = None) -> typing.Annotated[numpy.typing.NDArray[numpy.float64], "[m, 1]"]:
    """
    The robot's initial pose q12 (12,) rad: the SRDF's group state "initial" when it has
    one, else the URDF's zero configuration.
    """
def kdl_ik_batch(model: RobotModel, arm: str, T_world_tcp: typing.Any, q_seed: typing.Any, *, method: str = 'nr_jl', position_tolerance: typing.SupportsFloat | typing.SupportsIndex = 1e-05, rotation_tolerance: typing.SupportsFloat | typing.SupportsIndex = 0.0001) -> tuple[numpy.typing.NDArray[numpy.float64], numpy.typing.NDArray[numpy.bool], numpy.typing.NDArray[numpy.float64]]:
    """
    Baseline: KDL's NR_JL or LMA solver, one attempt per (N,4,4) target from q_seed (6,).
    Returns (Q (N,6), ok (N,) within tolerance and limits, seconds per target (N,)).
    """
def load_mesh(path: str, unit_scale: typing.SupportsFloat | typing.SupportsIndex = 1.0) -> TriangleMesh:
    """
    Load STL/OBJ/PLY/DAE/OFF/GLB through assimp as one TriangleMesh, node transforms
    applied, vertices × unit_scale (0.001 for a file in mm) so the result is in m.
    Raises MeshError (missing file, unreadable, no triangles, non-finite vertices) or
    InputError (bad unit_scale). Degenerate and open meshes load; check diagnostics().
    """
def mesh_cache_size() -> int:
    """
    Number of distinct meshes (BVHs) alive in the process-wide cache.
    """
def path_length(path: typing.Any) -> float:
    """
    Sum of the 12-D segment lengths (rad) of a path (N, 12).
    """
def plan_assembly_motion(model: RobotModel, ik_right: IkSolver | None, ik_left: IkSolver | None, validators: collections.abc.Mapping[str, StateValidator], *, q_home: typing.Any, q_pregrasp: typing.Any, q_grasp: typing.Any, q_preassembly: typing.Any, q_assembly: typing.Any, parts: tuple[str | None, str | None], gripper_open: typing.Any, gripper_closed: typing.Any, q_lift: typing.Any = None, termination: Termination | None = None, planner: str = 'rrt', seed: typing.SupportsInt | typing.SupportsIndex = 0, range: typing.SupportsFloat | typing.SupportsIndex = 0.0, goal_bias: typing.SupportsFloat | typing.SupportsIndex = 0.3, shortcut_attempts: typing.SupportsInt | typing.SupportsIndex = 500, segment_time_budget: typing.SupportsFloat | typing.SupportsIndex = 5.0, resolution: typing.SupportsFloat | typing.SupportsIndex = 0.02, velocity_scale: typing.SupportsFloat | typing.SupportsIndex = 1.0, acceleration_limits: typing.Any = ..., dt: typing.SupportsFloat | typing.SupportsIndex = 0.01, gripper_time: typing.SupportsFloat | typing.SupportsIndex = 0.5, line_step: typing.SupportsFloat | typing.SupportsIndex = 0.005, lift_height: typing.SupportsFloat | typing.SupportsIndex = 0.05, release: bool = False, retreat_distance: typing.SupportsFloat | typing.SupportsIndex = 0.05, cycle_release: bool = False, cycle_place: bool = False, cycle_home: bool = False, insert_arm: str = 'left', T_tcp_product: typing.Any = None, place_candidates: collections.abc.Sequence[tuple[typing.Any, StateValidator]] = [], preplace_height: typing.SupportsFloat | typing.SupportsIndex = 0.05, release_width: typing.SupportsFloat | typing.SupportsIndex | None = None, clearance: typing.SupportsFloat | typing.SupportsIndex = 0.0, workers: typing.SupportsInt | typing.SupportsIndex = 1) -> AssemblyMotionResult:
    """
    The assembly motion of a search solution, GIL released: to_pregrasp (12-D plan),
    approach (lines), close, lift (lines), transfer (12-D plan), insert (lines), and with
    release: release, retreat. validators {segment name: StateValidator} for every moving
    segment; planner / seed / range (rad, 0 = OMPL's) / goal_bias / shortcut_attempts: the
    12-D segments' planner (the k-th uses seed + k); keyframes q_* (12,) rad (q_lift None: straight up by lift_height m); parts
    (right, left) names (None: that hand takes nothing); jaw widths (2,) m. Each 12-D
    segment gets segment_time_budget s within `termination` (None: no budget; Ctrl-C
    still stops it). Every segment is timed from rest to rest within velocity_scale x the
    URDF velocity limits and acceleration_limits (12,) rad/s², sampled every dt s.
    The cycle (instead of release): cycle_release: release_insert, retreat_insert (the
    insert_arm hand opens and backs off retreat_distance m); cycle_place: to_preplace,
    place_down, place_release, place_retreat with the first of place_candidates
    [(T_world_product (4, 4), StateValidator once placed)] that plans, the product at
    T_tcp_product (4, 4) in the placing TCP's frame, preplace_height m above; release_width
    m: how far the inserting hand opens (None: gripper_open); cycle_home:
    to_home. Validators: retreat_insert, to_preplace, place_down (or to_home without
    place) in `validators`. clearance m: the 12-D segments keep the hands and held parts
    that far off the parts they do not hold where start and goal allow (0: none).
    workers: threads planning 12-D segments at once (the result is the same for any
    number; a Python validator is called under the GIL, one at a time).
    """
def read_hand_json(path: str) -> HandDescription:
    """
    Read a hand.json and the piece meshes it names (each distinct mesh once, in m).
    Raises HandError (an InputError) naming the file and the field on bad input, MeshError
    for a mesh that cannot be loaded.
    """
def read_srdf_file(path: str, model: RobotModel) -> Srdf:
    """
    Read an SRDF for `model`. Raises SrdfError (a UrdfError) naming the file and element on
    malformed XML, a root other than <robot>, a missing attribute, or a link or joint the
    URDF lacks.
    """
def read_srdf_string(xml: str, model: RobotModel, source: str = '<string>') -> Srdf:
    """
    read_srdf_file for SRDF text; source names it.
    """
def ros_duration(seconds: typing.SupportsFloat | typing.SupportsIndex) -> tuple[int, int]:
    """
    (sec, nanosec) of a time in s, rounded to the nearest ns.
    """
def ros_export_files(export: ControllerExport) -> dict:
    """
    {file name: YAML text}: right_arm.yaml, left_arm.yaml, both_arms.yaml, grippers.yaml.
    """
def side_ok(arm: str, p_world: typing.Any, margin: typing.SupportsFloat | typing.SupportsIndex) -> bool:
    """
    Side constraint: the point p_world (3,) m of the part held by arm lies on that arm's
    side of the centre plane y = 0 with margin m of slack (right: y <= margin, left:
    y >= -margin).
    """
def symmetry_ok(p_right_tcp: typing.Any, p_left_tcp: typing.Any, margin: typing.SupportsFloat | typing.SupportsIndex) -> bool:
    """
    Symmetry prefilter: y(right TCP) <= y(left TCP) + margin (world frame, m).
    """
def time_optimal_trajectory(waypoints: typing.Any, velocity_limits: typing.Any, acceleration_limits: typing.Any, *, dt: typing.SupportsFloat | typing.SupportsIndex = 0.01, grid_points: typing.SupportsInt | typing.SupportsIndex = 0, velocity_margin: typing.SupportsFloat | typing.SupportsIndex = 0.98, acceleration_margin: typing.SupportsFloat | typing.SupportsIndex = 0.95) -> TimedPath:
    """
    Time-optimal timing (TOPP-RA) of the clamped cubic spline through waypoints (N, n) rad
    (chord-length parameter), from rest to rest, within velocity_limits (n,) rad/s and
    acceleration_limits (n,) rad/s², sampled every dt s. grid_points: TOPP-RA grid on s
    (0: min(2000, max(100, 20 N))); TOPP-RA is given margin × the limits, and the samples
    never exceed the full limits (else the timing is slowed uniformly, see slowdown).
    Coinciding consecutive waypoints raise InputError. GIL released.
    """
def time_parameterize(waypoints: typing.Any, velocity_limits: typing.Any, acceleration_limits: typing.Any, *, dt: typing.SupportsFloat | typing.SupportsIndex = 0.01, validator: StateValidator = None, resolution: typing.SupportsFloat | typing.SupportsIndex = 0.02, max_deviation: typing.SupportsFloat | typing.SupportsIndex = ...) -> TimedPath:
    """
    The timing of a planned path (N, n) rad from rest to rest within the limits: the
    time-optimal spline timing when every sample (densified at resolution rad) is valid for
    `validator` (None: no check) and within max_deviation rad of the polyline, else the
    exact timing stopping at each waypoint (exact = True). Duplicate waypoints are dropped.
    GIL released.
    """
def write_ros_export(export: ControllerExport, folder: str) -> dict:
    """
    Write ros_export_files into folder (created), through a temporary folder inside it so no
    file is left half written. InputError if folder exists and is not a folder. Returns
    {file name: path}.
    """
def yaml_double(x: typing.SupportsFloat | typing.SupportsIndex) -> str:
    """
    The shortest text YAML reads back as the float x, bit for bit.
    """
__version__: str = '0.1.0'
