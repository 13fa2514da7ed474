"""The browser viewer: ``dualasm view OUT/plan.json`` replays a plan with viser.

It serves, on localhost, the robot (each link's URDF visual meshes and shapes where it has
them, its collision geometry otherwise: :func:`dualasm.render.link_shapes`), a Robotiq
2F-85 on each wrist opened to the trajectory's jaw widths, the parts (each following its
hand while held), the table and the chosen grasps (a translucent hand and TCP axes fixed to
each part), with a timeline: play, pause, scrub, speed, loop. The web client ships inside
viser's wheel: no Node, no network. Environment map and shadows are off (the first frame in
a software WebGL browser takes seconds, not tens of seconds) and the initial camera is set
on the server before any browser connects.

Frames: world = robot base (WAIST, x forward, y left, z up); metres, radians, seconds.
"""

from __future__ import annotations

import threading
import time
from os import PathLike

import numpy as np

from .render.scene_model import (
    ARMS,
    COLOR_BACKGROUND,
    COLOR_FINGER,
    COLOR_HAND,
    COLOR_TABLE,
    HAND_OPEN,
    hand_file_model,
    hand_piece_poses,
    link_shapes,
    load_part_meshes,
)

DEFAULT_PORT = 8080
FPS = 30.0


def _rgb255(color) -> tuple[int, int, int]:
    return tuple(int(round(255 * float(c))) for c in color[:3])


def wxyz_from_matrix(R: np.ndarray) -> np.ndarray:
    """Unit quaternion (w, x, y, z) of a rotation matrix R (3, 3), w >= 0."""
    m = np.asarray(R, float)
    t = np.trace(m)
    if t > 0:
        s = 2.0 * np.sqrt(t + 1.0)
        q = [0.25 * s, (m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s]
    else:
        i = int(np.argmax(np.diag(m)))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = 2.0 * np.sqrt(max(1.0 + m[i, i] - m[j, j] - m[k, k], 1e-12))
        q = [0.0, 0.0, 0.0, 0.0]
        q[0] = (m[k, j] - m[j, k]) / s
        q[1 + i] = 0.25 * s
        q[1 + j] = (m[j, i] + m[i, j]) / s
        q[1 + k] = (m[k, i] + m[i, k]) / s
    q = np.asarray(q)
    q /= np.linalg.norm(q)
    return q if q[0] >= 0 else -q


def check_address(host: str, port, *, host_name: str = "host", port_name: str = "port") -> None:
    """Raise :class:`dualasm.InputError` naming ``port_name`` / ``host_name`` unless ``port``
    is a whole number in 1..65535 and ``host`` resolves to an address of this machine that
    can be listened on. viser starts its server in a background thread, where these
    mistakes would only print a traceback while the command kept running. A busy port is
    not an error: viser then takes the next free one."""
    import errno
    import socket

    from ._core import InputError

    if isinstance(port, bool) or not isinstance(port, (int, np.integer)) or not 1 <= port <= 65535:
        raise InputError(f"{port_name} {port!r}: expected a port number in 1..65535")
    if not isinstance(host, str) or not host or "\x00" in host:
        raise InputError(f"{host_name} {host!r}: expected a host name or an IP address")
    try:
        infos = socket.getaddrinfo(host, int(port), type=socket.SOCK_STREAM)
    except (socket.gaierror, UnicodeError) as e:
        why = e.strerror if isinstance(e, socket.gaierror) else str(e)
        raise InputError(f"{host_name} {host!r}: cannot resolve it ({why})") from None
    errors = []
    for family, kind, proto, _, address in infos:
        try:
            with socket.socket(family, kind, proto) as sock:
                sock.bind(address)
            return
        except OSError as e:
            if e.errno in (errno.EADDRINUSE, errno.EACCES):
                return  # taken (or privileged): viser moves on to the next port
            errors.append(f"{address[0]}: {e.strerror}")
    raise InputError(
        f"{host_name} {host!r}: cannot listen there ({'; '.join(errors) or 'no address'}); "
        "expected an address of this machine, e.g. 127.0.0.1 or 0.0.0.0"
    )


def _set_pose(handle, T: np.ndarray) -> None:
    handle.position = tuple(float(v) for v in T[:3, 3])
    handle.wxyz = tuple(float(v) for v in wxyz_from_matrix(T[:3, :3]))


class PlanViewer:
    """A viser server showing one plan; :meth:`set_time` poses the scene at t (s).

    ``robot`` defaults to ``plan.make_robot()``. The server listens on ``host:port``
    (viser takes the next free port when ``port`` is busy; see :attr:`port`). Playback runs
    in a background thread started by :meth:`start`; :meth:`close` stops both.
    ``geometry``: the robot's URDF ``"visual"`` shapes where it has them (default) or its
    ``"collision"`` geometry (:func:`dualasm.render.link_shapes`).
    """

    def __init__(self, plan, robot=None, *, host: str = "127.0.0.1", port: int = DEFAULT_PORT,
                 geometry: str = "visual"):  # fmt: skip
        import viser

        check_address(host, port)
        self.plan = plan
        self.robot = robot or plan.make_robot()
        traj = plan.trajectory
        self.duration = 0.0 if traj is None else traj.duration
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._t = 0.0
        self._from_timeline = False
        self.geometry = geometry

        self.server = viser.ViserServer(host=host, port=port, verbose=False)
        scene = self.server.scene
        scene.set_up_direction("+z")
        scene.configure_environment_map(hdri=None)
        scene.configure_default_lights(enabled=True, cast_shadow=False)
        scene.add_light_hemisphere(
            "/light/sky", sky_color=(255, 255, 255), ground_color=(150, 150, 160), intensity=1.3
        )
        self.server.initial_camera.position = (1.55, 1.05, 1.05)
        self.server.initial_camera.look_at = (0.25, 0.0, 0.12)
        self.server.initial_camera.up = (0.0, 0.0, 1.0)
        self.server.initial_camera.fov = np.deg2rad(45.0)
        self._build_scene()
        self._build_gui()
        self.set_time(0.0)

    # ------------------------------------------------------------------ scene
    def _build_scene(self) -> None:
        scene, plan, robot = self.server.scene, self.plan, self.robot
        quiet = {"cast_shadow": False, "receive_shadow": False}
        self._links: list[tuple[int, object]] = []
        frames: dict[int, object] = {}
        for k, shape in enumerate(link_shapes(robot, self.geometry)):
            link, g = shape.link, shape.geom
            if shape.link_index not in frames:
                frames[shape.link_index] = scene.add_frame(f"/robot/{link}", show_axes=False)
                self._links.append((shape.link_index, frames[shape.link_index]))
            T = shape.T_link_geom
            color = _rgb255(shape.color)
            pose = {"position": T[:3, 3], "wxyz": wxyz_from_matrix(T[:3, :3])}
            if g["kind"] == "box":
                scene.add_box(f"/robot/{link}/geom{k}", color, g["box_size"], **pose, **quiet)
            else:
                m = shape.mesh
                scene.add_mesh_simple(
                    f"/robot/{link}/geom{k}", m.vertices, m.faces, color=color,
                    flat_shading=g["kind"] == "mesh", **pose, **quiet,
                )  # fmt: skip
        names = robot.link_names()
        self._tcp_index = [names.index(robot.tcp_link(arm)) for arm in ARMS]

        self._hand_file = plan.hand_file  # None: the bundled hand
        _, pieces = hand_file_model(None if self._hand_file is None else str(self._hand_file))
        self._hands = []
        for arm in ARMS:
            frame = scene.add_frame(f"/hands/{arm}", show_axes=False)
            handles = []
            for name, mesh, _, _ in pieces:
                color = _rgb255(COLOR_FINGER if "finger" in name else COLOR_HAND)
                handles.append(
                    scene.add_mesh_simple(
                        f"/hands/{arm}/{name}", mesh.vertices, mesh.faces, color=color,
                        flat_shading=True, **quiet,
                    )
                )  # fmt: skip
            self._hands.append((frame, handles))

        self._parts = {}
        self._part_poses = plan.part_poses(robot)
        for name, (mesh, color) in load_part_meshes(plan).items():
            frame = scene.add_frame(f"/parts/{name}", show_axes=False)
            scene.add_mesh_simple(
                f"/parts/{name}/mesh", mesh.vertices, mesh.faces, color=_rgb255(color), **quiet
            )
            self._parts[name] = frame
        # the chosen grasps: TCP axes and a translucent open hand fixed to each part
        self._grasp_nodes: dict[str, list] = {}
        for arm, g in plan.grasps.items():
            if g.part not in self._parts:
                continue
            base = f"/parts/{g.part}/grasp_{arm}"
            T = g.T_part_tcp
            node = scene.add_frame(
                base, show_axes=True, axes_length=0.04, axes_radius=0.002,
                position=T[:3, 3], wxyz=wxyz_from_matrix(T[:3, :3]),
            )  # fmt: skip
            self._grasp_nodes[arm] = [node]
            at_width = hand_piece_poses(np.eye(4), g.width, self._hand_file)
            for (name, mesh, _, _), P in zip(pieces, at_width):
                self._grasp_nodes[arm].append(
                    scene.add_mesh_simple(
                        f"{base}/{name}", mesh.vertices, mesh.faces, color=(120, 200, 120),
                        opacity=0.35, position=P[:3, 3], wxyz=wxyz_from_matrix(P[:3, :3]),
                        **quiet,
                    )
                )  # fmt: skip

        if plan.table is not None:
            T, ext = plan.table.box()
            scene.add_box("/table", _rgb255(COLOR_TABLE), ext, position=T[:3, 3], **quiet)
        scene.add_grid(
            "/floor", width=3.0, height=3.0, cell_size=0.1, section_size=0.5,
            position=(0.3, 0.0, -0.97), plane_color=_rgb255(COLOR_BACKGROUND),
            plane_opacity=1.0, shadow_opacity=0.0,
        )  # fmt: skip

    # ------------------------------------------------------------------ GUI
    def _build_gui(self) -> None:
        gui, plan = self.server.gui, self.plan
        traj = plan.trajectory
        status = plan.status.value
        gui.add_markdown(
            f"**dualasm plan** — {status}, {self.duration:.2f} s"
            + (f"<br/>{plan.message}" if plan.message else "")
        )
        self.play_button = gui.add_button("Play")
        self.pause_button = gui.add_button("Pause")
        self.timeline = gui.add_slider(
            "time [s]", min=0.0, max=max(self.duration, 1e-3), step=0.01, initial_value=0.0
        )
        self.speed = gui.add_slider("speed", min=0.1, max=4.0, step=0.1, initial_value=1.0)
        self.loop = gui.add_checkbox("loop", initial_value=True)
        self.show_grasps = gui.add_checkbox("show grasps", initial_value=True)
        segs = [] if traj is None else [s.name for s in traj.segments]
        self.segment_text = gui.add_text("segment", initial_value=segs[0] if segs else "-",
                                         disabled=True)  # fmt: skip
        self.playing = False

        @self.play_button.on_click
        def _(_event) -> None:
            if self._t >= self.duration - 1e-9:
                self.set_time(0.0)
            self.playing = True

        @self.pause_button.on_click
        def _(_event) -> None:
            self.playing = False

        @self.timeline.on_update
        def _(_event) -> None:
            if not self._from_timeline:  # the user scrubbed
                self.set_time(float(self.timeline.value), update_timeline=False)

        @self.show_grasps.on_update
        def _(_event) -> None:
            self.set_time(self._t, update_timeline=False)

    # ------------------------------------------------------------------ state
    @property
    def port(self) -> int:
        """The port the server listens on."""
        return self.server.get_port()

    @property
    def url(self) -> str:
        host = self.server.get_host()
        host = "127.0.0.1" if host in ("0.0.0.0", "") else host
        return f"http://{host}:{self.port}"

    @property
    def time(self) -> float:
        """The time (s) shown now."""
        return self._t

    def set_time(self, t: float, *, update_timeline: bool = True) -> None:
        """Pose robot, hands and parts at trajectory time ``t`` (s, clamped), as one update."""
        plan, robot = self.plan, self.robot
        traj = plan.trajectory
        with self._lock:
            t = float(np.clip(t, 0.0, self.duration))
            self._t = t
            if traj is None:
                q, widths, held, i = robot.initial_pose, (HAND_OPEN, HAND_OPEN), (False, False), 0
            else:
                q, widths, held = traj.sample(traj.times[0] + t)
                i = traj.index_at(traj.times[0] + t)
            L = robot.link_poses(q)
            with self.server.atomic():
                for li, frame in self._links:
                    _set_pose(frame, L[li])
                for k, (frame, pieces) in enumerate(self._hands):
                    T_tcp = L[self._tcp_index[k]]
                    _set_pose(frame, T_tcp)
                    local = hand_piece_poses(np.eye(4), float(widths[k]), self._hand_file)
                    for h, P in zip(pieces, local):
                        _set_pose(h, P)
                for name, frame in self._parts.items():
                    T = self._part_poses[name][min(i, len(self._part_poses[name]) - 1)]
                    for k, arm in enumerate(ARMS):
                        g = plan.grasps.get(arm)
                        if g is not None and g.part == name and held[k]:
                            T = L[self._tcp_index[k]] @ np.linalg.inv(g.T_part_tcp)
                    _set_pose(frame, T)
                for k, arm in enumerate(ARMS):  # a grasp is drawn until its hand takes it
                    visible = bool(self.show_grasps.value) and not held[k]
                    for node in self._grasp_nodes.get(arm, []):
                        if node.visible != visible:
                            node.visible = visible
                if traj is not None:
                    seg = traj.segment_at(i)
                    self.segment_text.value = seg.name if seg else "-"
                if update_timeline:
                    self._from_timeline = True
                    try:
                        self.timeline.value = round(t, 2)
                    finally:
                        self._from_timeline = False

    def _run(self) -> None:
        last = time.perf_counter()
        while not self._stop.wait(1.0 / FPS):
            now = time.perf_counter()
            dt, last = now - last, now
            if not self.playing or self.duration <= 0:
                continue
            t = self._t + dt * float(self.speed.value)
            if t > self.duration:
                if self.loop.value:
                    t = 0.0
                else:
                    t, self.playing = self.duration, False
            self.set_time(t)

    def start(self, *, play: bool = True) -> PlanViewer:
        """Start the playback thread (playing at once with ``play``). Returns self."""
        self.playing = play
        if self._thread is None:
            self._thread = threading.Thread(target=self._run, name="dualasm-view", daemon=True)
            self._thread.start()
        return self

    def close(self) -> None:
        """Stop playback and the server."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=2.0)
        self.server.stop()


def serve(
    plan_path: str | PathLike,
    port: int = DEFAULT_PORT,
    open_browser: bool = False,
    *,
    host: str = "127.0.0.1",
    block: bool = True,
    play: bool = True,
) -> PlanViewer:
    """Serve the viewer of ``plan_path`` (plan.json or its folder) on ``host:port``.

    With ``block`` (the CLI) it runs until Ctrl-C and then closes; otherwise it returns the
    running :class:`PlanViewer` (call ``close()``). ``open_browser`` opens the page in the
    default browser. A bad ``port`` or ``host`` raises :class:`dualasm.InputError` before
    anything starts (see :func:`check_address`).
    """
    from .plan import Plan

    check_address(host, port)
    viewer = PlanViewer(Plan.load(plan_path), host=host, port=port).start(play=play)
    print(f"dualasm view: {viewer.url}  (Ctrl-C to stop)", flush=True)
    if open_browser:
        import webbrowser

        webbrowser.open(viewer.url)
    if not block:
        return viewer
    try:
        while True:
            time.sleep(0.5)
    except KeyboardInterrupt:
        pass
    finally:
        viewer.close()
    return viewer
