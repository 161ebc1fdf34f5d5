"""Meshcat view of a machine: live in the browser, or a self-contained HTML animation.

One :class:`Visualizer` draws every machine by asking it (its part ``viewer``,
:mod:`motionbase.machines.rph3.viewer`): the scene is the machine's Pinocchio tree (the paper's
machine: :mod:`motionbase.urdf`) drawn by ``pinocchio.visualize.MeshcatVisualizer`` from the URDF's
own visual geometry (base, legs' links, platform, joints as spheres). The tree configuration comes
from the closed-form inverse kinematics, so the loops are closed in every frame: each leg's tip sits
on its platform sphere. ``MotionBaseVisualizer`` and ``StewartVisualizer`` are its old names.

Leg forces are drawn as arrows beside each leg, parallel to its axis ``e_i``: the
actuator force ``f_i e_i`` the leg exerts on the platform, red and pointing away
from the base when the leg pushes (``f_i > 0``), blue and pointing to the base
when it pulls; ``force_scale`` metres per newton (per unit of the machine's actuator force: a
crank machine's motor torque in N m, along the line its viewer part gives as the leg's). The
arrows' size is the machine's viewer part's ``SIZE`` times the default (so is the workspace
drawing's offset beside the machine and its camera).

Example (from a notebook or a script)::

    from motionbase import Parameters, manoeuvre, noc
    from motionbase.viz import MotionBaseVisualizer

    params, traj = Parameters(), manoeuvre("rph")
    with MotionBaseVisualizer(params) as vis:          # starts a local meshcat server
        print(vis.url)
        vis.display(traj.x[0])                          # one pose
        vis.play(traj.t, traj.x, noc.leg_forces(params, traj))   # real time
"""

from __future__ import annotations

import contextlib
import math
import signal
import subprocess
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import meshcat
import meshcat.geometry as mg
import numpy as np
import pinocchio as pin
from meshcat.animation import Animation, AnimationFrameVisualizer
from pinocchio.visualize import MeshcatVisualizer

from .params import Parameters

__all__ = ["Visualizer", "MotionBaseVisualizer", "StewartVisualizer", "TranslationBox",
           "constant_orientation_workspace", "kind_colours", "stewart_colours", "visualizer_for",
           "workspace_drawing", "WorkspaceDrawingError", "arrow_pose", "default_force_scale",
           "write_html", "WorkspaceBox", "check_host", "DEFAULT_HOST"]

PUSH_COLOUR = 0xD62728
PULL_COLOUR = 0x1F77B4
_SHAFT_RADIUS = 0.03
_HEAD = (0.14, 0.07)  # cone height, radius
_ARROW_OFFSET = 0.15  # arrows run beside their leg, this far off its axis [m]
#: how long the largest force of a motion is drawn by default [m], times the machine's ``SIZE``
ARROW_LENGTH = 0.6
_TINY = 1e-6  # a zero scale would make three.js matrices singular


def default_force_scale(forces: np.ndarray | None, length: float = 0.6) -> float:
    """Metres per newton so that the largest ``|f_i|`` is drawn ``length`` metres long."""
    if forces is None:
        return 0.0
    peak = float(np.max(np.abs(forces))) if np.size(forces) else 0.0
    return length / peak if peak > 0 else 0.0


def _cross(a, b) -> tuple[float, float, float]:
    """``a x b`` of two 3-vectors written out (``np.cross`` costs tens of microseconds a call: the
    arrows of a long flight's animation call it hundreds of thousands of times)."""
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def arrow_pose(origin: np.ndarray, direction: np.ndarray) -> np.ndarray:
    """Homogeneous 4x4 placing an arrow's ``+y`` axis (meshcat's cylinder axis) along ``direction``."""
    y = np.asarray(direction, float)
    y = y / math.sqrt(float(y @ y))
    helper = (0.0, 0.0, 1.0) if abs(y[2]) < 0.9 else (1.0, 0.0, 0.0)
    x = np.array(_cross(y, helper))
    x /= math.sqrt(float(x @ x))
    T = np.eye(4)
    T[:3, 0], T[:3, 1], T[:3, 2], T[:3, 3] = x, y, _cross(x, y), origin
    return T


def _translation(v) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = v
    return T


def _box_edges(lo, hi) -> np.ndarray:
    """The 12 edges of the axis-aligned box ``lo .. hi`` (3 coordinates each) as 24 points (pairs)."""
    c = np.array([[a, b, z] for a in (lo[0], hi[0]) for b in (lo[1], hi[1]) for z in (lo[2], hi[2])])
    edges = [(i, j) for i in range(8) for j in range(i + 1, 8) if bin(i ^ j).count("1") == 1]
    return c[np.array(edges).ravel()]


class WorkspaceBox:
    """Where the workspace is drawn beside the machine: task space ``(h, phi, psi)`` mapped to
    world points ``origin + (s (phi - phi_c), s (psi - psi_c), (h - h_min) height / heave range)``.

    Roll runs along world ``x``, pitch along ``y``, heave up. The box spans the heave range
    and ``roll``, ``pitch`` (intervals in rad, default +-90 deg); ``width`` is its size in
    metres along the wider of the two angles (``s = width / span``).
    """

    def __init__(self, params: Parameters, roll=(-0.5 * np.pi, 0.5 * np.pi),
                 pitch=(-0.5 * np.pi, 0.5 * np.pi), origin=(2.4, 0.0, 0.1), width: float = 1.5,
                 height: float = 1.2) -> None:
        self.roll, self.pitch = tuple(map(float, roll)), tuple(map(float, pitch))
        self.origin = np.asarray(origin, float)
        self.angle_scale = float(width) / max(self.roll[1] - self.roll[0], self.pitch[1] - self.pitch[0])
        self.centre = (0.5 * sum(self.roll), 0.5 * sum(self.pitch))
        self.h0, self.h1 = map(float, params.heave_range)
        self.heave_scale = float(height) / (self.h1 - self.h0)

    def place(self, x: np.ndarray) -> np.ndarray:
        """World points (N, 3) of task poses ``x`` (N, 3)."""
        x = np.atleast_2d(x)
        return self.origin + np.stack([self.angle_scale * (x[:, 1] - self.centre[0]),
                                       self.angle_scale * (x[:, 2] - self.centre[1]),
                                       self.heave_scale * (x[:, 0] - self.h0)], -1)

    def corners(self) -> np.ndarray:
        """The 12 edges of the box as 24 points (pairs) in world coordinates."""
        lo, hi = (self.h0, self.roll[0], self.pitch[0]), (self.h1, self.roll[1], self.pitch[1])
        return self.place(_box_edges(lo, hi))


#: how long a command waits for the meshcat server's answer before it is an error, not a hang (the
#: default of ``MotionBaseVisualizer(server_timeout=...)``, in s)
SERVER_TIMEOUT_MS = 10_000


class ViewerServerError(OSError):
    """The meshcat server stopped answering (``server_timeout``, by default :data:`SERVER_TIMEOUT_MS`)."""


def _zmq_again() -> type[Exception]:
    import zmq

    return zmq.Again


#: where the viewer's web server listens unless told otherwise: this computer only
DEFAULT_HOST = "127.0.0.1"

#: The meshcat server we start: meshcat 0.3.2's own bridge (``meshcat.servers.zmqserver``), with its web
#: server (the page and its websocket) listening on ``argv[1]`` only: meshcat's ``main`` takes no host
#: and its ``app.listen(port)`` listens on every interface, ``0.0.0.0`` and ``::``. Its command socket
#: (zmq REP, which draws whatever it is sent) is bound to 127.0.0.1 whatever the host. ``argv[2]`` is
#: the host as the printed URL shows it.
_SERVER = """\
import sys

from meshcat.servers import zmqserver

host, shown = sys.argv[1], sys.argv[2]


class Bridge(zmqserver.ZMQWebSocketBridge):
    def make_app(self):
        app = super().make_app()
        listen = app.listen
        app.listen = lambda port, **kwargs: listen(port, address=host, **kwargs)
        return app


bridge = Bridge(host="127.0.0.1")
bridge.web_url = "http://%s:%d/static/" % (shown, bridge.fileserver_port)
print("zmq_url=" + bridge.zmq_url)
print("web_url=" + bridge.web_url, flush=True)
try:
    bridge.run()
except KeyboardInterrupt:
    pass
"""


def check_host(host: str) -> str:
    """``host`` if the viewer's web server can listen there: an address of this computer (``127.0.0.1``,
    ``::1``, a network interface's, or ``0.0.0.0`` / ``::`` for every interface) or a name of one; else
    ``ValueError`` saying why."""
    import socket

    if not host or not host.strip():
        raise ValueError("viewer host: give an address (127.0.0.1 for this computer only, 0.0.0.0 for every "
                         "interface)")
    try:
        infos = socket.getaddrinfo(host, 0, type=socket.SOCK_STREAM, flags=socket.AI_PASSIVE)
    except socket.gaierror as exc:
        raise ValueError(f"viewer host {host!r}: not an address or a known name ({exc.strerror})") from None
    for family, kind, proto, _, address in infos:
        with socket.socket(family, kind, proto) as probe:
            try:
                probe.bind(address)                  # port 0: any free one, only to ask
            except OSError as exc:
                raise ValueError(f"viewer host {host!r}: cannot listen on {address[0]} "
                                 f"({exc.strerror})") from None
    return host


def _start_server(host: str, timeout: float) -> tuple[subprocess.Popen, str, str]:
    """Start :data:`_SERVER` (its web server on ``host``); the process and its zmq and web URLs."""
    import atexit
    import select
    import sys
    import tempfile

    check_host(host)
    shown = f"[{host}]" if ":" in host else host
    errors = tempfile.TemporaryFile()
    # a session of its own, as meshcat's: a Ctrl-C in the terminal reaches us, and close() ends it
    # unbuffered: what select() sees waiting is what readline() reads, nothing held in a buffer
    proc = subprocess.Popen([sys.executable, "-u", "-c", _SERVER, host, shown], stdout=subprocess.PIPE,
                            stderr=errors, stdin=subprocess.DEVNULL, start_new_session=True, bufsize=0)
    atexit.register(_end_server, proc)
    urls: dict[str, str] = {}
    deadline = time.monotonic() + max(30.0, timeout)      # Python, tornado, zmq and meshcat to import
    try:
        while len(urls) < 2:
            left = deadline - time.monotonic()
            ready = select.select([proc.stdout], [], [], max(0.0, left))[0] if left > 0 else []
            line = proc.stdout.readline().decode("utf-8", "replace").strip() if ready else ""
            if not ready or (not line and proc.poll() is not None):
                _end_server(proc)
                errors.seek(0)
                why = " ".join(errors.read().decode("utf-8", "replace").split()[-40:])
                raise ViewerServerError(f"the meshcat server did not start (exit status {proc.returncode}"
                                        f"{': ' + why if why else ''})")
            key, _, value = line.partition("=")
            if key in ("zmq_url", "web_url"):
                urls[key] = value
    except BaseException:
        _end_server(proc)
        raise
    finally:
        errors.close()
    proc.stdout.close()
    return proc, urls["zmq_url"], urls["web_url"]


def _end_server(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        proc.kill()
        proc.wait()


def _own_server(timeout: float, host: str = DEFAULT_HOST) -> meshcat.Visualizer:
    """A meshcat server of our own, its web server listening on ``host`` only (:data:`_SERVER`), its
    socket bounded: an answer that does not come within ``timeout`` s raises ``zmq.Again`` (a stalled
    server would otherwise block the player, and a Ctrl-C with it), and nothing unsent keeps the
    process from exiting."""
    import zmq
    from meshcat.visualizer import ViewerWindow

    proc, zmq_url, web_url = _start_server(host, timeout)
    window = ViewerWindow.__new__(ViewerWindow)     # meshcat's window, without its own server
    window.server_proc, window.zmq_url, window.web_url = proc, zmq_url, web_url
    window.connect_zmq()
    viewer = meshcat.Visualizer(window=window)
    timeout_ms = max(1, round(1000 * timeout))
    sock = viewer.window.zmq_socket
    bounded = ((zmq.LINGER, 0), (zmq.RCVTIMEO, timeout_ms), (zmq.SNDTIMEO, timeout_ms))
    for option, value in bounded:
        sock.setsockopt(option, value)
    return viewer


def _server_timeout(seconds: float) -> float:
    if not seconds > 0:
        raise ValueError(f"server_timeout must be > 0 s, got {seconds}")
    return float(seconds)


class Visualizer:
    """A machine in a meshcat viewer, any machine: what it draws it asks the machine (its part
    ``viewer``: the tree, its configuration of a pose, the workspace drawing).

    ``params``: the machine's parameters (default: the default machine's,
    :func:`motionbase.machines.load_machine_params`). ``viewer``: an existing ``meshcat.Visualizer``
    to draw into; by default a local meshcat server is started (it serves its own files; no
    internet), its web server listening on ``host`` only (default :data:`DEFAULT_HOST`,
    ``127.0.0.1``: this computer; ``0.0.0.0`` every interface), its command socket on
    ``127.0.0.1``, and stopped by :meth:`close` or at the end of a ``with`` block.
    ``force_scale``: metres per newton of the force arrows (default: the largest
    force of the first call with forces is drawn :data:`ARROW_LENGTH` (0.6 m) times the machine's
    ``SIZE`` long). ``root``: the scene's node (default the
    machine's). ``server_timeout``: how long a command waits for the own server's answer before
    :class:`ViewerServerError` [s].
    """

    def __init__(self, params: Any = None, viewer: meshcat.Visualizer | None = None,
                 force_scale: float | None = None, root: str | None = None,
                 server_timeout: float = SERVER_TIMEOUT_MS / 1000, *, host: str = DEFAULT_HOST) -> None:
        from .machines import load_machine_params, part

        self.server_timeout = _server_timeout(server_timeout)
        self.params = load_machine_params(None) if params is None else params
        self._part = part(self.params, "viewer")
        self.scene = self._part.scene(self.params)
        self._chain = self._mb = self.scene.chain
        self.n_legs = len(self.scene.base_points)
        self.pose_names = tuple(self.scene.dof_names)
        self.visual_model = pin.buildGeomFromUrdfString(self.scene.model, self.scene.urdf,
                                                        pin.GeometryType.VISUAL)
        self._base = self.scene.base_points
        self._owns_server = viewer is None
        if viewer is None:
            viewer = _own_server(self.server_timeout, host)
        self.viewer = viewer
        self.force_scale = force_scale
        #: the force arrows' size, a share of the default (the machine's viewer part's ``SIZE``)
        self.arrow_size = float(self._part.SIZE)
        self.root = self._part.ROOT if root is None else root
        self.workspace_box: Any = None
        try:
            self._viz = MeshcatVisualizer(self.scene.model, None, self.visual_model)
            self._viz.initViewer(viewer=viewer)
            self._viz.loadViewerModel(rootNodeName=self.root)
            target, offset = self._part.CAMERA
            self.set_camera(target=target, offset=offset)
            self._load_arrows()
        except BaseException:
            self.close()
            raise

    # -- lifetime -----------------------------------------------------------
    @property
    def url(self) -> str:
        """The address of the viewer page (``http://HOST:PORT/static/``, ``HOST`` the one listened on)."""
        return self.viewer.url()

    @property
    def server_process(self) -> subprocess.Popen | None:
        """The meshcat server subprocess this object started (``None`` if it was given a viewer)."""
        return self.viewer.window.server_proc if self._owns_server else None

    def close(self) -> None:
        """Stop the meshcat server this object started; waits until the process is gone."""
        proc = self.server_process
        if self._owns_server:
            self.viewer.window.zmq_socket.close(linger=0)
        if proc is not None and proc.poll() is None:
            proc.terminate()
            with contextlib.suppress(OSError):   # a stopped server acts on SIGTERM once continued
                proc.send_signal(signal.SIGCONT)
            try:
                proc.wait(timeout=5)
            except Exception:  # noqa: BLE001 - a server that ignores SIGTERM is killed
                proc.kill()
                proc.wait()

    def __enter__(self) -> Visualizer:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # -- drawing ------------------------------------------------------------
    def set_camera(self, target: tuple[float, float, float] = (0.0, 0.0, 0.7),
                   offset: tuple[float, float, float] = (1.7, -1.5, 0.8)) -> None:
        """Orbit the camera about ``target`` [m, world], placed at ``target + offset``."""
        self.viewer["/Cameras/default"].set_transform(_translation(target))
        ox, oy, oz = map(float, offset)  # meshcat's camera node is y-up: (x, z, -y)
        self.viewer["/Cameras/default/rotated/<object>"].set_property("position", [ox, oz, -oy])

    def _load_arrows(self) -> None:
        k = self.arrow_size
        shaft = mg.Cylinder(1.0, k * _SHAFT_RADIUS)
        head = mg.Cylinder(k * _HEAD[0], radiusTop=0.0, radiusBottom=k * _HEAD[1])
        for leg in range(1, self.n_legs + 1):
            for kind, colour in (("push", PUSH_COLOUR), ("pull", PULL_COLOUR)):
                node = self.viewer[f"{self.root}/forces/leg{leg}/{kind}"]
                material = mg.MeshLambertMaterial(color=colour)
                node["shaft/geometry"].set_object(shaft, material)
                node["shaft/geometry"].set_transform(_translation([0.0, 0.5, 0.0]))
                node["head/geometry"].set_object(head, material)
                node["head/geometry"].set_transform(_translation([0.0, k * _HEAD[0] / 2, 0.0]))

    def show_workspace(self, n: int = 41, box: Any = None, **options: Any) -> int:
        """Draw the workspace beside the machine, as the machine's viewer part says
        (``WORKSPACE_OUTLINE``):

        - ``"task space"`` (the paper's machine): the boundary cells of
          :func:`motionbase.workspace.workspace_grid` (``n`` per axis) become a point cloud coloured by
          their binding limit (the colours of the workspace figures), inside a grey box
          (:class:`WorkspaceBox`): the heave range x the reachable roll and pitch with a fifth more on
          each side (or ``box``);
        - ``"translations"`` (the Stewart platform): the constant-orientation workspace, to scale: the
          boundary of the set of platform-centre positions ``(surge, sway, heave)`` inside every pose
          limit with the orientation at neutral (:func:`constant_orientation_workspace` on an
          ``n``-cubed grid; ``grid=``: its result when the caller has it already), shifted along world
          ``x`` by ``box.offset`` (:class:`TranslationBox`); each boundary point coloured by the kind
          of limit its outside neighbour breaks (:func:`kind_colours`).

        A black sphere marks the neutral pose and a red one follows the current pose in
        :meth:`display`, :meth:`play` and :meth:`animate`. Returns the number of boundary points
        drawn."""
        out = _OUTLINES[self._part.WORKSPACE_OUTLINE](self.params, n, box, **options)
        self.workspace_box = out["box"]
        node = self.viewer[f"{self.root}_workspace"]
        pts, rgb = out["points"], out["colours"]
        node["boundary"].set_object(mg.Points(
            mg.PointsGeometry(pts.T.astype(np.float32), color=rgb.T.astype(np.float32)),
            mg.PointsMaterial(size=out["point_size"])))  # meshcat always uses the vertex colours
        node["box"].set_object(mg.LineSegments(mg.PointsGeometry(out["edges"].T.astype(np.float32)),
                                               mg.LineBasicMaterial(color=0x555555)))
        node["neutral"].set_object(mg.Sphere(out["neutral_radius"]), mg.MeshLambertMaterial(color=0x111111))
        node["neutral"].set_transform(_translation(out["neutral"]))
        node["pose"].set_object(mg.Sphere(out["pose_radius"]), mg.MeshLambertMaterial(color=PUSH_COLOUR))
        node["pose"].set_transform(_translation(out["neutral"]))
        target, offset = out["camera"]
        self.set_camera(target=target, offset=offset)
        return int(len(pts))

    def _tree_configuration(self, x: np.ndarray) -> np.ndarray:
        return self.scene.tree_configuration(np.atleast_2d(x))

    def _workspace_coordinates(self, q: np.ndarray) -> np.ndarray:
        """The coordinates the workspace drawing places (the paper's machine: the pose ``h, phi, psi``;
        the Stewart platform: the platform's centre) of a tree configuration."""
        return self.scene.workspace_coordinates(q)

    def _draw(self, target, q: np.ndarray, forces: np.ndarray | None, set_property: Callable) -> None:
        """Place the bodies and the force arrows for tree configuration ``q`` (the legs' angles
        and lengths are read from it)."""
        self._viz.viewer = target
        try:
            self._viz.display(q)
        finally:
            self._viz.viewer = self.viewer
        alpha, beta, length = self._leg_angles(q)
        if self.workspace_box is not None:
            where = self.workspace_box.place(self._workspace_coordinates(q))[0]
            target[f"{self.root}_workspace/pose"].set_transform(_translation(where))
        axes = self.scene.leg_axes(alpha, beta)
        scale = 0.0 if self.force_scale is None else self.force_scale
        for leg in range(self.n_legs):
            f = 0.0 if forces is None else float(forces[leg])
            e, a = axes[leg], alpha[leg]
            side = np.array([-np.sin(a), np.cos(a), 0.0])  # horizontal, normal to the leg's plane
            start = self._base[leg] + 0.35 * length[leg] * e + self.arrow_size * _ARROW_OFFSET * side
            for kind, sign in (("push", 1.0), ("pull", -1.0)):
                node = target[f"{self.root}/forces/leg{leg + 1}/{kind}"]
                drawn = max(sign * f, 0.0) * scale
                node.set_transform(arrow_pose(start, sign * e))
                shown = drawn > 0
                set_property(node["shaft"], "scale", [1.0, drawn if shown else _TINY, 1.0])
                node["head"].set_transform(_translation([0.0, drawn, 0.0]))
                set_property(node["head"], "scale", [1.0, 1.0, 1.0] if shown else [_TINY] * 3)

    def _leg_angles(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return self.scene.leg_angles(q)

    @staticmethod
    def _live_property(node, name, value) -> None:
        node.set_property(name, value)

    @staticmethod
    def _frame_property(node, name, value) -> None:
        node.set_property(name, "vector3", value)

    def _prepare(self, x: np.ndarray, forces: np.ndarray | None) -> tuple[np.ndarray, np.ndarray | None]:
        xs = np.atleast_2d(np.asarray(x, float))
        if xs.shape[-1] != len(self.pose_names):
            names = ", ".join(self.pose_names)
            raise ValueError(f"poses must have {len(self.pose_names)} columns ({names}), "
                             f"got shape {xs.shape}")
        fs = None
        if forces is not None:
            fs = np.atleast_2d(np.asarray(forces, float))
            if fs.shape != (xs.shape[0], self.n_legs):
                raise ValueError(f"forces must have the shape ({xs.shape[0]}, {self.n_legs}), one per leg "
                                 f"and pose, got shape {fs.shape}")
            if self.force_scale is None:
                self.force_scale = default_force_scale(fs, ARROW_LENGTH * self.arrow_size)
        return xs, fs

    def display(self, x: np.ndarray, forces: np.ndarray | None = None) -> None:
        """Show one pose ``x`` (the machine's pose coordinates) and, optionally, its leg forces [N]."""
        xs, fs = self._prepare(x, forces)
        q = self._tree_configuration(xs[:1])[0]
        self._draw(self.viewer, q, None if fs is None else fs[0], self._live_property)

    def play(self, t: np.ndarray, x: np.ndarray, forces: np.ndarray | None = None,
             speed: float = 1.0, loops: int = 1, clock: Callable[[], float] = time.monotonic,
             sleep: Callable[[float], None] = time.sleep) -> int:
        """Play poses ``x`` (N, n) at times ``t`` (N,) in real time (``speed`` x), ``loops`` times
        (0: until interrupted). Samples are skipped when drawing falls behind the clock;
        returns the number of frames drawn."""
        xs, fs = self._prepare(x, forces)
        t = np.asarray(t, float)
        if t.shape != (xs.shape[0],) or np.any(np.diff(t) <= 0):
            raise ValueError("times must be increasing and one per pose")
        if not speed > 0:
            raise ValueError(f"speed must be > 0, got {speed}")
        qs = self._tree_configuration(xs)
        try:
            return self._play(t, qs, fs, speed, loops, clock, sleep)
        except _zmq_again() as exc:
            raise ViewerServerError(f"the meshcat server did not answer within "
                                    f"{self.server_timeout:g} s; stopped playing") from exc

    def _play(self, t, qs, fs, speed, loops, clock, sleep) -> int:
        drawn, loop = 0, 0
        while loops == 0 or loop < loops:
            start = clock()
            i = 0
            while i < len(t):
                self._draw(self.viewer, qs[i], None if fs is None else fs[i], self._live_property)
                drawn += 1
                elapsed = (clock() - start) * speed + t[0]
                i = max(i + 1, int(np.searchsorted(t, elapsed)))  # catch up if behind
                if i < len(t):
                    sleep(max(0.0, (t[i] - t[0]) / speed - (clock() - start)))
            loop += 1
        return drawn

    def animate(self, t: np.ndarray, x: np.ndarray, forces: np.ndarray | None = None,
                play: bool = True, repetitions: int = 1_000_000) -> Animation:
        """Send the whole motion as a meshcat animation (key times = ``t`` in seconds), which the
        browser plays by itself and :meth:`static_html` embeds."""
        xs, fs = self._prepare(x, forces)
        t = np.asarray(t, float)
        if t.shape != (xs.shape[0],):
            raise ValueError("times must be one per pose")
        qs = self._tree_configuration(xs)
        anim = Animation(default_framerate=1)  # frame "numbers" are then seconds
        pending: dict = {}
        for i in range(len(t)):
            frame = _FrameRecorder(anim, self.viewer.path, float(t[i] - t[0]), pending)
            self._draw(frame, qs[i], None if fs is None else fs[i], self._frame_property)
        _keyframes(anim, pending)
        _send_animation(self.viewer, anim, play, repetitions)
        return anim

    def static_html(self) -> str:
        """The current scene (and animation) as one self-contained HTML page (no server, no internet)."""
        return self.viewer.static_html()


class _FrameRecorder(AnimationFrameVisualizer):
    """A frame of a meshcat animation that keeps each node's transform as a matrix; :func:`_keyframes`
    turns them into meshcat's position and quaternion keyframes for all frames at once (meshcat's own
    frame converts every matrix as it comes, an eigendecomposition per node and frame: most of the
    time of an animation of a long flight)."""

    __slots__ = ["pending"]

    def __init__(self, animation, path, frame, pending: dict) -> None:
        super().__init__(animation, path, frame)
        self.pending = pending

    def set_transform(self, matrix) -> None:
        frames, mats = self.pending.setdefault(self.path, ([], []))
        frames.append(self.current_frame)
        mats.append(np.array(matrix, float))

    def __getitem__(self, path):
        return _FrameRecorder(self.animation, self.path.append(path), self.current_frame, self.pending)


def _keyframes(anim: Animation, pending: dict) -> None:
    """The recorded transforms as ``position`` and ``quaternion`` tracks (meshcat's ``js_position``,
    ``js_quaternion``: x, y, z, w of the rotation nearest the matrix's 3 x 3 block, by Markley's method
    in SciPy instead of an eigendecomposition per matrix; the signs made continuous from frame to
    frame, which interpolation between keyframes wants)."""
    from meshcat.animation import AnimationClip, AnimationTrack
    from scipy.spatial.transform import Rotation

    for path, (frames, mats) in pending.items():
        M = np.asarray(mats)
        order = np.argsort(frames, kind="stable")
        M = M[order]
        times = [frames[k] for k in order]
        quat = Rotation.from_matrix(M[:, :3, :3]).as_quat()
        flip = np.cumprod(np.r_[1.0, np.where(np.einsum("ij,ij->i", quat[1:], quat[:-1]) < 0, -1.0, 1.0)])
        quat *= flip[:, None]
        clip = anim.clips.get(path)
        if clip is None:
            clip = anim.clips[path] = AnimationClip(fps=anim.default_framerate)
        clip.tracks["position"] = AnimationTrack("position", "vector3", times, M[:, :3, 3].tolist())
        clip.tracks["quaternion"] = AnimationTrack("quaternion", "quaternion", list(times), quat.tolist())


def _send_animation(viewer, anim: Animation, play: bool, repetitions: int) -> None:
    """``viewer.set_animation``, packed by msgpack's C extension (a dependency of Dask's distributed)
    when it is there: meshcat packs with the pure-Python u-msgpack, a minute for a long flight's
    keyframes. The same MessagePack bytes for these plain maps, lists and floats (a test compares)."""
    from meshcat.commands import SetAnimation

    cmd = SetAnimation(anim, play=play, repetitions=repetitions)
    window = getattr(viewer, "window", None)
    try:
        import msgpack
    except ImportError:
        msgpack = None
    if msgpack is None or not hasattr(window, "zmq_socket"):
        viewer.set_animation(anim, play=play, repetitions=repetitions)
        return
    data = cmd.lower()
    window.zmq_socket.send_multipart([data["type"].encode("utf-8"), data["path"].encode("utf-8"),
                                      msgpack.packb(data, use_bin_type=True)])
    window.zmq_socket.recv()


#: the old names of :class:`Visualizer` (the paper's machine's viewer, and the Stewart platform's)
MotionBaseVisualizer = Visualizer
StewartVisualizer = Visualizer


#: The names of :func:`kind_colours` (matplotlib's tab10, in order), for legends in words.
KIND_COLOUR_NAMES = ("blue", "orange", "green", "red", "purple", "brown", "pink")


def kind_colours() -> list[tuple[float, float, float]]:
    """The workspace drawing's colour per limit kind, by the index in
    :data:`motionbase.workspace.plots.LIMIT_KINDS` (those of ``workspace --plots``' figures of a
    six-axis machine)."""
    import matplotlib
    from matplotlib.colors import to_rgb

    from .workspace.plots import LIMIT_KINDS

    cmap = matplotlib.colormaps["tab10"]
    return [to_rgb(cmap(k)) for k in range(len(LIMIT_KINDS))]


#: the old names of :data:`KIND_COLOUR_NAMES` and :func:`kind_colours`
STEWART_COLOUR_NAMES = KIND_COLOUR_NAMES
stewart_colours = kind_colours


class TranslationBox:
    """Where a constant-orientation workspace is drawn: centre positions ``(surge, sway, heave)`` to
    scale, shifted along world ``x`` by ``offset`` metres, so that the red sphere and the platform's
    centre stand at the same height."""

    def __init__(self, offset: float = 2.2) -> None:
        self.offset = float(offset)

    def place(self, p: np.ndarray) -> np.ndarray:
        """World points (N, 3) of centre positions ``p`` (N, 3)."""
        return np.atleast_2d(np.asarray(p, float)) + np.array([self.offset, 0.0, 0.0])


def constant_orientation_workspace(sp, n: int = 41, grow: float = 1.5, tries: int = 5) -> dict:
    """A machine's constant-orientation workspace on an ``n``-cubed grid of centre positions (its first
    three pose coordinates, the translations; the others at neutral): ``points`` (K, 3), the inside
    grid points with an outside neighbour along an axis; ``kinds`` (K,), the limit kind
    (:func:`motionbase.workspace.plots.binding_kinds`) of the most violated limit at that outside
    neighbour; ``box`` the grid's ``(lo, hi)``; ``inside`` (n, n, n) and the axes (the Stewart
    platform's ``surge, sway, heave``). Each axis spans ``grow`` times its single-axis excursion
    (the machine's part ``workspace``) each way at first (heave at most the heave range and a
    twentieth more), and all grow until no inside point lies on the grid's faces."""
    from .machines import part
    from .workspace.plots import binding_kinds

    if n < 3:
        raise ValueError(f"the workspace grid needs n >= 3 points per axis, got {n}")
    ws = part(sp, "workspace")
    x0 = np.asarray(sp.neutral_pose, float)
    ex = ws.excursions(sp)
    reach = [grow * max(abs(v - x0[j]) for v in ex[name]["excursion"]) for j, name in
             enumerate(ws.AXES[:3])]
    lo_h, hi_h = sp.heave_range
    pad = 0.05 * (hi_h - lo_h)
    for _ in range(tries):
        axes = [np.linspace(x0[0] - reach[0], x0[0] + reach[0], n),
                np.linspace(x0[1] - reach[1], x0[1] + reach[1], n),
                np.linspace(max(lo_h - pad, x0[2] - reach[2]), min(hi_h + pad, x0[2] + reach[2]), n)]
        G = np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, 3)
        X = np.concatenate([G, np.broadcast_to(x0[3:], (G.shape[0], len(x0) - 3))], 1)
        kind_of = binding_kinds(sp, X).reshape(n, n, n)
        inside = kind_of < 0
        faces = inside[[0, -1]].any() or inside[:, [0, -1]].any() or inside[:, :, [0, -1]].any()
        if not faces:
            break
        reach = [grow * r for r in reach]
    else:
        raise ValueError("the constant-orientation workspace still touches the drawn box after "
                         f"{tries} enlargements (is a pose limit missing?)")
    kinds = np.full((n, n, n), -1)
    for ax in range(3):
        for step in (1, -1):
            nb = np.roll(inside, step, axis=ax)
            nk = np.roll(kind_of, step, axis=ax)
            edge = [slice(None)] * 3
            edge[ax] = 0 if step == 1 else -1       # np.roll wraps: that face has no neighbour this way
            nb[tuple(edge)] = True
            hit = inside & ~nb & (kinds < 0)
            kinds[hit] = nk[hit]
    boundary = kinds >= 0
    ix = np.argwhere(boundary)
    points = np.stack([axes[a][ix[:, a]] for a in range(3)], 1)
    return {"points": points, "kinds": kinds[boundary], "box": (np.array([a[0] for a in axes]),
            np.array([a[-1] for a in axes])), "inside": inside, "axes": axes}


# ---------------------------------------------------------------------------
# the workspace drawings a machine's viewer part names (its WORKSPACE_OUTLINE)
# ---------------------------------------------------------------------------
class WorkspaceDrawingError(ValueError):
    """The workspace cannot be drawn (its neutral pose is outside)."""


def _task_space_outline(params, n: int = 41, box: WorkspaceBox | None = None) -> dict:
    """The reachable set's boundary cells on the grid, in a :class:`WorkspaceBox`."""
    from matplotlib.colors import to_rgb

    from .workspace import build_workspace, workspace_grid
    from .workspace.plots import _limit_colours

    model = build_workspace(params)
    g = workspace_grid(model, n, capability=False)
    H, P, S = np.meshgrid(g.h, g.phi, g.psi, indexing="ij")
    if box is None:  # the reachable set's angles, a fifth wider on each side, within +-90 deg
        r = g.reachable
        half = 0.5 * np.pi
        spans = []
        for values in (P[r], S[r]):
            lo, hi = (values.min(), values.max()) if values.size else (-half, half)
            pad = 0.2 * (hi - lo) + 0.05
            spans.append((max(-half, lo - pad), min(half, hi + pad)))
        box = WorkspaceBox(params, roll=spans[0], pitch=spans[1])
    sel = g.boundary
    pts = box.place(np.stack([H[sel], P[sel], S[sel]], -1))
    names = np.array([g.limits[k] for k in g.binding[sel]])
    colours = _limit_colours(g.limits)
    rgb = np.array([to_rgb(colours[k]) for k in names]) if names.size else np.zeros((0, 3))
    return {"box": box, "points": pts, "colours": rgb, "edges": box.corners(), "point_size": 0.022,
            "neutral": box.place(model.neutral)[0], "neutral_radius": 0.03, "pose_radius": 0.07,
            "camera": ((1.3, 0.0, 0.6), (0.9, -3.7, 1.6))}


def _translation_outline(params, n: int = 41, box: TranslationBox | None = None, grid: dict | None = None
                         ) -> dict:
    """The constant-orientation workspace's boundary, in a :class:`TranslationBox` (by default 2.2 m along
    ``x`` times the machine's viewer ``SIZE``, as its camera)."""
    from .machines import part

    k = float(part(params, "viewer").SIZE)
    if box is None:
        box = TranslationBox(2.2 * k)
    g = constant_orientation_workspace(params, n) if grid is None else grid
    palette = np.array(kind_colours())
    rgb = palette[g["kinds"]] if len(g["kinds"]) else np.zeros((0, 3))
    x0 = np.asarray(params.neutral_pose, float)[:3]
    return {"box": box, "points": box.place(g["points"]), "colours": rgb,
            "edges": box.place(_box_edges(*g["box"])), "point_size": 0.012 * k,
            "neutral": box.place(x0)[0], "neutral_radius": 0.02 * k, "pose_radius": 0.045 * k,
            "camera": ((0.5 * box.offset, 0.0, 0.8 * k), (0.3 * k, -2.6 * k, 1.9 * k))}


def _task_space_drawing(params) -> tuple[dict, str]:
    from .workspace import build_workspace

    build_workspace(params)  # a neutral pose outside the workspace is refused before drawing
    return {}, ("workspace boundary beside the machine (roll along x, pitch along y, heave up; "
                "colours = binding limit, red sphere = current pose)")


def _translation_drawing(params) -> tuple[dict, str]:
    from .machines import part

    ws = part(params, "workspace")   # the machine's own kinds of limit, by the colours' index
    if not ws.is_inside(params, params.neutral_pose):
        raise WorkspaceDrawingError("the neutral pose (geometry.neutral) is outside the workspace")
    grid = constant_orientation_workspace(params)
    key = ", ".join(f"{ws.LIMIT_KINDS[k]} {KIND_COLOUR_NAMES[k]}" for k in np.unique(grid["kinds"]))
    offset = 2.2 * float(part(params, "viewer").SIZE)   # the TranslationBox of _translation_outline
    return {"grid": grid}, (f"beside the machine ({offset:g} m along x, to scale) the boundary of where the "
                            "platform's centre can go with roll, pitch and yaw at neutral, coloured by the "
                            f"limit beyond it ({key}); the red sphere follows the centre")


_OUTLINES = {"task space": _task_space_outline, "translations": _translation_outline}
_DRAWINGS = {"task space": _task_space_drawing, "translations": _translation_drawing}


def workspace_drawing(params) -> tuple[dict, str]:
    """What ``view --workspace`` draws of the machine ``params`` describes: the keyword arguments of
    :meth:`Visualizer.show_workspace` and the legend's words. A neutral pose outside the workspace
    raises (:class:`~motionbase.params.ParameterError` naming ``geometry.neutral`` for a machine with
    a compiled workspace model, else :class:`WorkspaceDrawingError`)."""
    from .machines import part

    return _DRAWINGS[part(params, "viewer").WORKSPACE_OUTLINE](params)


def visualizer_for(params, host: str = DEFAULT_HOST, **kwargs) -> Visualizer:
    """The viewer of the machine ``params`` describes (:class:`Visualizer`); its own server's web
    server listens on ``host`` only (default ``127.0.0.1``: this computer)."""
    return Visualizer(params, host=host, **kwargs)


def write_html(path: str | Path, params: Parameters, t: np.ndarray, x: np.ndarray,
               forces: np.ndarray | None = None, workspace: bool | dict = False) -> str:
    """Write the motion as a self-contained HTML animation to ``path``; returns the page.

    ``workspace``: also draw the workspace boundary beside the machine
    (:meth:`Visualizer.show_workspace`; a dict: its keyword arguments). A meshcat server
    runs only while the page is built and is stopped before returning.
    """
    from .tables import write_text_atomic

    with visualizer_for(params) as vis:
        if workspace:
            vis.show_workspace(**(workspace if isinstance(workspace, dict) else {}))
        vis.animate(t, x, forces)
        html = vis.static_html()
    write_text_atomic(path, html)
    return html
