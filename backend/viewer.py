"""3D view of the console: a viser server in the web process, fed with `backend.view.ViewState`s.

The physics process snapshots a :class:`~backend.view.ViewState` (one
:class:`~backend.view.PlantView` per plant: 1, or 3 in compare mode); :class:`Viewer` polls
``get_frame()`` (the engine's newest snapshot) from its own daemon thread at ``rate_hz`` and
moves the scene. Nothing here runs in the physics process; viser is imported when the viewer
starts.

Scene structure (viser's world is z-up; ours is NED, z down)::

    /ned                      fixed frame, 180° about x: (n, e, d) -> viewer (n, -e, -d)
      /surface                translucent water surface at d = 0 (box, 0.02 m thick)
      /seabed                 grid at max(20 m, 5 m below the deepest setpoint/vehicle)
      /depth_setpoint         translucent plane at the depth setpoint, follows the vehicles
      /plant{i}               per-plant group; offset in east by (i - (n-1)/2) * 1.5 m
        /track                vehicle position (NED), no rotation
          /body               vehicle attitude (body-to-NED quaternion)
            /visual/...       the URDF (viser.extras.ViserUrdf on yourdfpy); tinted with the
                              controller colour in compare mode; joint angles: see PlantNodes
            /thrust           4 arrows, one per thruster, from its position along its
                              direction (negative thrust points backwards), THRUST_SCALE m/N,
                              dark (THRUST_COLOR) so that they read on the light hull
            /forces           2 arrows from above the hull: true disturbance force (red) and
                              the observer's estimate (magenta), body frame, FORCE_SCALE m/N
          /heading            0.2 m above the vehicle, yawed to the heading setpoint
            /arrow            arrow along the setpoint heading (vehicle colour)
            /tag              label: controller name and depth
        /trail                line segments of the last TRAIL_SECONDS of positions (sampled
                              every TRAIL_SAMPLE_DT of sim time), colour fading with age

Camera: ``/ned`` is moved so that the vehicles' centre (north, east *and* depth) stays at the
viewer's origin, where the camera looks: a vehicle at 10 m is as much in view as one at 1 m.
Each client's own "follow vehicle" checkbox (on by default) freezes its view at that offset for
a free orbit, without changing anyone else's (``backend.viewer_follow``).
viser's control panel starts minimised (the page embeds the view in a frame) and viser's
software-WebGL notification is hidden on each client's connect; the legend (the arrows' colours
and scales) is in the panel and, as one line (`legend_text`, GET /api/state's viewer_legend),
in the page under the view. The vehicle is the URDF: an open-frame ROV whose thruster ducts sit
where the allocator's layout puts them (sim/uvms/robot.py hull_visuals), the arm's links on it.
:meth:`Viewer.scene_state` reports where the vehicles are drawn and where each connected
client's camera is (GET /api/viewer/scene).

Everything under ``/ned`` is in NED coordinates. Scene nodes are created once per plant slot
and then only moved (``.position``/``.wxyz``/``.points``/``.visible``); values are quantised
(0.1 mm, 1e-4 rad, 1 mm for arrows) and compared with the last one sent, so that unchanged
values cost no message, and one frame's messages go out as one viser ``atomic()`` group.
Switching between 1 and 3 plants (or a change of label) removes or creates whole
``/ned/plant{i}`` subtrees. Sim time and a colour legend are a markdown panel in the GUI.

In compare mode the three vehicles are drawn side by side, 1.5 m apart in east (the
``PlantView`` positions are not changed; the offset is only where they are drawn).
"""

from __future__ import annotations

import logging
import math
import threading
import time
from collections import deque
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from backend.display import MODE_COLORS, rgb
from backend.view import PlantView, ViewState
from backend.viewer_follow import ClientFollow

if TYPE_CHECKING:  # viser is imported lazily, when the viewer starts
    import viser

log = logging.getLogger(__name__)

NED_ROOT_WXYZ = (0.0, 1.0, 0.0, 0.0)
"""Orientation of the NED root frame in viser's z-up world: 180° about x."""

COMPARE_SPACING_E = 1.5
"""Compare mode: drawn east offset between neighbouring vehicles, m."""

TRAIL_SECONDS = 20.0
"""Trail length, s of sim time."""

TRAIL_SAMPLE_DT = 0.1
"""Trail sampling interval, s of sim time."""

THRUST_SCALE = 0.025
"""Thrust arrow length per newton, m/N (36 N full forward thrust -> 0.9 m, about the hull's
length: readable from the default camera distance)."""

FORCE_SCALE = 0.05
"""Disturbance/estimate arrow length per newton, m/N (the paper's k(t), ~11 N peak -> 0.55 m)."""

FORCE_ARROW_MAX = 3.0
"""Force arrows are clipped to this length, m."""

MIN_ARROW_FORCE = 0.2
"""Arrows of smaller forces (N) are hidden (viser draws a zero-length arrow's head)."""

SEABED_MIN_DEPTH = 20.0
"""The seabed grid is at least this deep, m; lower when a setpoint or vehicle goes deeper."""

HEADING_ARROW_LENGTH = 1.2
"""Length of the heading-setpoint arrow, m."""

PLANT_COLORS: dict[str, tuple[int, int, int]] = {m: rgb(c) for m, c in MODE_COLORS.items()}
"""Colour per controller label (RGB 0-255), the page's (backend/display.py); other labels
("main") use DEFAULT_COLOR."""

DEFAULT_COLOR = (240, 165, 25)
THRUST_COLOR = (20, 24, 32)
"""Near-black: contrasts with the light hull, the tinted hulls and the light background."""
DISTURBANCE_COLOR = (220, 40, 40)
ESTIMATE_COLOR = (200, 60, 220)
TRAIL_FADE_TO = np.array([235.0, 238.0, 242.0])
"""Trail colours fade towards this (about viser's light background)."""

CAMERA_POSITION = (-1.4, 1.4, 0.7)
CAMERA_LOOK_AT = (0.0, 0.0, 0.0)
"""Initial camera of a new client, viewer coordinates: the followed vehicles are at the origin."""

FOLLOW_RESOLUTION = 0.01
"""The follow offset moves in steps of this, m."""

_DIST_START = (0.0, -0.06, -0.3)
_EST_START = (0.0, 0.06, -0.3)
"""Body-frame start points of the force arrows: just above the hull, side by side."""

_SURFACE_SIZE = 80.0
_SEABED_SIZE = 120.0
_SETPOINT_PLANE_SIZE = 6.0


def _sheet(
    scene: Any,
    name: str,
    color: tuple[int, int, int],
    size: float,
    thickness: float,
    opacity: float,
    **kw: Any,
) -> Any:
    """A translucent horizontal sheet of `size` × `size` m (the surface, the depth setpoint):
    seen from both sides, no shadows."""
    return scene.add_box(
        name, color=color, dimensions=(size, size, thickness), opacity=opacity, side="double",
        cast_shadow=False, receive_shadow=False, **kw,
    )  # fmt: skip


_SNAP = 10.0  # the surface and seabed follow the vehicles in steps of this, m


# --------------------------------------------------------------------------- plain math


def ned_to_viewer(p: tuple[float, float, float]) -> tuple[float, float, float]:
    """Viewer (z-up world) coordinates of an NED point: (n, e, d) -> (n, -e, -d)."""
    return (float(p[0]), -float(p[1]), -float(p[2]))


def quat_xyzw_to_wxyz(q: tuple[float, float, float, float]) -> tuple[float, float, float, float]:
    """Normalised wxyz from xyzw; identity if the input is zero or not finite."""
    x, y, z, w = (float(c) for c in q)
    n = math.sqrt(x * x + y * y + z * z + w * w)
    if not (n > 1e-12 and math.isfinite(n)):
        return (1.0, 0.0, 0.0, 0.0)
    return (w / n, x / n, y / n, z / n)


def yaw_wxyz(heading_deg: float) -> tuple[float, float, float, float]:
    """Rotation about NED z (down) by the heading: 0 = north, positive clockwise from above."""
    h = 0.5 * math.radians(float(heading_deg))
    return (math.cos(h), 0.0, 0.0, math.sin(h))


def plant_color(label: str) -> tuple[int, int, int]:
    """Display colour of a plant label."""
    return PLANT_COLORS.get(label, DEFAULT_COLOR)


def _finite(values) -> bool:
    return all(math.isfinite(v) for v in values)


def _thruster_geometry() -> tuple[np.ndarray, np.ndarray]:
    """(4, 3) positions and unit directions of the thrusters, body frame: the allocator's
    layout (`sim.uvms.thrusters.ThrusterLayout` from uvms.toml), where the URDF's ducts are."""
    from sim.uvms.params import load_params

    layout = load_params().thrusters.layout
    return layout.positions.copy(), layout.directions.copy()


SOFTWARE_WEBGL_NOTICE = "webgl-software-rendering"
"""The id of the notification viser's client shows, never closing by itself, when the browser
renders WebGL in software (its BrowserWarning.tsx); in the page's frame it covers a third of
the view, so each client is told to hide it when it connects (a test checks the id against
the installed viser's client source)."""


def _hide_software_webgl_notice(client: Any) -> None:
    from viser._messages import RemoveNotificationMessage

    client._websock_connection.queue_message(RemoveNotificationMessage(SOFTWARE_WEBGL_NOTICE))


def _default_urdf_path() -> Path:
    from sim.uvms.robot import URDF_PATH

    return URDF_PATH


# --------------------------------------------------------------------------- scene pieces


class _Arrows:
    """One arrows node (several arrows) whose points are only sent when they change.

    ``set(rows)`` takes one ``(start, end)`` per arrow, or None for an arrow to hide: viser has
    no per-arrow visibility and draws a zero-length arrow's head, so a hidden arrow collapses
    onto ``hide_at`` (the body origin, inside the opaque hull). Coordinates are rounded to
    ``ARROW_RESOLUTION`` so that imperceptible changes send nothing.
    """

    def __init__(self, scene: Any, name: str, colors, n: int, radius: float) -> None:
        self._n = n
        self._last: tuple | None = None
        colors = np.asarray(colors, dtype=np.uint8)
        if colors.ndim == 2:
            assert colors.shape == (n, 3)
        self.handle = scene.add_arrows(
            name,
            np.zeros((n, 2, 3), dtype=np.float32),
            colors,
            shaft_radius=radius,
            head_radius=2.5 * radius,
            head_length=min(0.1, 5 * radius),
        )

    def set(self, rows) -> None:
        r = ARROW_RESOLUTION
        key = tuple(
            _HIDDEN
            if row is None
            else tuple(round(c / r) for c in row[0]) + tuple(round(c / r) for c in row[1])
            for row in rows
        )
        if key == self._last:
            return
        self._last = key
        self.handle.points = np.array(key, dtype=np.float32).reshape(self._n, 2, 3) * r

    @property
    def points(self) -> np.ndarray:
        """The (n, 2, 3) points last sent."""
        return np.asarray(self.handle.points)


_HIDDEN = (0, 0, 0, 0, 0, 0)
ARROW_RESOLUTION = 0.001
"""Arrow end points are sent in steps of this, m."""
POSE_RESOLUTION = 1e-4
"""Positions are sent in steps of this (m), quaternions and joint angles of this (rad-ish)."""


def _q(values, res: float = POSE_RESOLUTION) -> tuple[float, ...]:
    return tuple(round(float(v) / res) * res for v in values)


def _force_row(start, force, scale: float, max_len: float):
    fx, fy, fz = (float(c) for c in force)
    mag = math.sqrt(fx * fx + fy * fy + fz * fz)
    if not (mag >= MIN_ARROW_FORCE and math.isfinite(mag)):
        return None
    k = min(scale, max_len / mag)
    return (start, (start[0] + k * fx, start[1] + k * fy, start[2] + k * fz))


class _FastJoint:
    """A revolute joint's frame handle, moved with plain quaternion math (no yourdfpy FK)."""

    __slots__ = ("axis", "handle", "r0")

    def __init__(self, handle: Any, origin: np.ndarray, axis) -> None:
        from scipy.spatial.transform import Rotation

        self.handle = handle
        self.r0 = Rotation.from_matrix(origin[:3, :3])  # the joint's frame at angle 0
        a = np.asarray(axis if axis is not None else (1.0, 0.0, 0.0), dtype=float)
        self.axis = a / np.linalg.norm(a)

    def set(self, angle: float) -> None:
        """The frame turned by `angle` (rad) about the joint's axis: R₀ · exp(angle · axis)."""
        from scipy.spatial.transform import Rotation

        r = self.r0 * Rotation.from_rotvec(angle * self.axis)
        self.handle.wxyz = tuple(float(c) for c in r.as_quat(scalar_first=True))


class PlantNodes:
    """The scene nodes of one drawn vehicle (slot ``index``); created once, then moved.

    Attributes: the viser handles ``group`` (east offset), ``track`` (vehicle position),
    ``body`` (vehicle attitude, under ``track``), ``urdf``
    (the ViserUrdf under ``body``), ``thrust`` and ``forces`` (``_Arrows``: 4 thrusters; true
    disturbance then estimate), ``heading`` and ``heading_arrow``, ``trail``, ``tag`` (under
    ``heading``); ``trail_points``: the trail samples (t, n, e, d).

    Joint angles: ViserUrdf's ``update_cfg`` runs yourdfpy's forward kinematics and re-sends
    every joint frame (~1 ms here); instead the four revolute joints' frames (found by name,
    as ViserUrdf names them) get ``wxyz = q_origin ⊗ q(axis, angle)`` (their position is the
    joint origin, set once). If those frames cannot be found (another viser naming scheme),
    ``update_cfg`` is used.
    """

    def __init__(
        self,
        server: viser.ViserServer,
        index: int,
        label: str,
        tinted: bool,
        urdf_path: Path,
        thrusters: tuple[np.ndarray, np.ndarray],
    ) -> None:
        import yourdfpy
        from viser.extras import ViserUrdf

        scene = server.scene
        self.index = index
        self.label = label
        self.tinted = tinted
        self.color = plant_color(label)
        self.name = f"/ned/plant{index}"
        root = self.name
        self.group = scene.add_frame(root, show_axes=False)
        self.track = scene.add_frame(f"{root}/track", show_axes=False)
        self.body = scene.add_frame(f"{root}/track/body", show_axes=False)
        model = yourdfpy.URDF.load(str(urdf_path), build_scene_graph=True, load_meshes=True)
        self.urdf = ViserUrdf(
            server,
            model,
            root_node_name=f"{root}/track/body",
            mesh_color_override=self.color if tinted else None,
        )
        self.joint_names = tuple(self.urdf.get_actuated_joint_names())
        self.urdf.update_cfg(np.zeros(len(self.joint_names)))  # places every joint frame
        self._fast_joints = self._find_joint_frames(scene, model, f"{root}/track/body/visual")
        self._positions = [tuple(float(c) for c in r) for r in thrusters[0]]
        self._directions = [tuple(float(c) for c in d) for d in thrusters[1]]
        self.thrust = _Arrows(
            scene, f"{root}/track/body/thrust", THRUST_COLOR, len(self._positions), radius=0.015
        )
        self.forces = _Arrows(
            scene, f"{root}/track/body/forces", [DISTURBANCE_COLOR, ESTIMATE_COLOR], 2, radius=0.02
        )
        self.heading = scene.add_frame(
            f"{root}/track/heading", show_axes=False, position=(0.0, 0.0, -0.2)
        )
        self.heading_arrow = scene.add_arrows(
            f"{root}/track/heading/arrow",
            np.array([[[0.0, 0.0, 0.0], [HEADING_ARROW_LENGTH, 0.0, 0.0]]], dtype=np.float32),
            self.color,
            shaft_radius=0.01,
            head_radius=0.03,
            head_length=0.08,
        )
        self.tag = scene.add_label(
            f"{root}/track/heading/tag",
            label,
            anchor="bottom-center",
            font_screen_scale=0.8,
            position=(0.0, 0.0, -0.3),
        )
        self.trail = scene.add_line_segments(
            f"{root}/trail",
            np.zeros((1, 2, 3), dtype=np.float32),
            self.color,
            thickness=0.02,
            visible=False,
        )
        self.trail_points: deque[tuple[float, float, float, float]] = deque()
        self._trail_visible = False
        # last values sent: viser's setters compare with np.allclose (~30 µs a call), a tuple
        # comparison of quantised values is ~100x cheaper and skips the message too
        self.pos: tuple[float, float, float] | None = None
        self._offset: tuple[float, float, float] | None = None
        self._wxyz: tuple[float, ...] | None = None
        self._joints: tuple[float, ...] | None = None
        self._heading_wxyz: tuple[float, ...] | None = None
        self._tag_text = label

    def _find_joint_frames(self, scene: Any, model: Any, visual_root: str):
        parents = {j.child: j.parent for j in model.robot.joints}
        base = model.base_link
        fast = []
        for name in self.joint_names:
            joint = model.joint_map[name]
            if joint.type not in ("revolute", "continuous") or joint.mimic is not None:
                return None
            chain = []
            link = joint.child
            while link != base:
                chain.append(link)
                link = parents[link]
            handle = scene.get_handle_by_name(f"{visual_root}/" + "/".join(reversed(chain)))
            if handle is None:
                return None
            fast.append(_FastJoint(handle, joint.origin, joint.axis))
        return fast

    @property
    def key(self) -> tuple[int, str, bool]:
        return (self.index, self.label, self.tinted)

    def remove(self) -> None:
        """Remove the whole subtree (the URDF's nodes are children of ``body``)."""
        self.group.remove()

    def clear_trail(self) -> None:
        self.trail_points.clear()
        if self._trail_visible:
            self._trail_visible = False
            self.trail.visible = False

    def update(self, p: PlantView, offset_e: float, t: float, trail=None) -> None:
        """Move the nodes to ``p``; ``trail``: the samples (t, n, e, d) to draw as the trail
        (a replay's recorded path), or None to sample this frame's position into it."""
        offset = (0.0, float(offset_e), 0.0)
        if offset != self._offset:
            self._offset = offset
            self.group.position = offset
        raw = tuple(float(c) for c in p.position_ned)
        if not _finite(raw):
            return  # keep the last pose rather than sending NaNs
        pos = _q(raw)
        if pos != self.pos:
            self.pos = pos  # type: ignore[assignment]
            self.track.position = pos
        wxyz = _q(quat_xyzw_to_wxyz(p.quaternion_xyzw), 1e-5)
        if wxyz != self._wxyz:
            self._wxyz = wxyz
            self.body.wxyz = wxyz
        raw = tuple(float(c) for c in p.joint_angles)
        joints = _q(raw) if _finite(raw) else self._joints
        if joints != self._joints and joints is not None:
            if self._fast_joints is None:
                self.urdf.update_cfg(np.array(joints))
            else:
                old = self._joints
                for k, joint in enumerate(self._fast_joints):
                    if old is None or joints[k] != old[k]:
                        joint.set(joints[k])
            self._joints = joints
        hdg = float(p.heading_setpoint_deg)
        if math.isfinite(hdg):
            heading_wxyz = yaw_wxyz(round(hdg, 3))
            if heading_wxyz != self._heading_wxyz:
                self._heading_wxyz = heading_wxyz
                self.heading.wxyz = heading_wxyz
        rows = []
        for k, (r, d) in enumerate(zip(self._positions, self._directions, strict=True)):
            thrust = float(p.thrust[k]) if k < len(p.thrust) else 0.0
            if abs(thrust) >= MIN_ARROW_FORCE and math.isfinite(thrust):
                L = THRUST_SCALE * thrust  # negative thrust: the arrow points along -d
                rows.append((r, (r[0] + L * d[0], r[1] + L * d[1], r[2] + L * d[2])))
            else:
                rows.append(None)
        self.thrust.set(rows)
        self.forces.set(
            (
                _force_row(_DIST_START, p.disturbance_force_body, FORCE_SCALE, FORCE_ARROW_MAX),
                _force_row(_EST_START, p.estimate_force_body, FORCE_SCALE, FORCE_ARROW_MAX),
            )
        )
        if trail is None:
            self._update_trail(t, pos)
        else:
            self._set_trail(trail)
        text = f"{self.label}  {pos[2]:.2f} m"
        if text != self._tag_text:
            self._tag_text = text
            self.tag.text = text

    def _update_trail(self, t: float, pos: tuple[float, ...]) -> None:
        pts = self.trail_points
        if pts and t - pts[-1][0] < TRAIL_SAMPLE_DT - 1e-9:
            return
        pts.append((t, pos[0], pos[1], pos[2]))
        while pts and t - pts[0][0] > TRAIL_SECONDS:
            pts.popleft()
        self._draw_trail(t)

    def _set_trail(self, samples) -> None:
        pts = deque((float(s[0]), *_q(s[1:])) for s in samples)
        if pts == self.trail_points:
            return
        self.trail_points = pts
        if len(pts) < 2 and self._trail_visible:
            self._trail_visible = False
            self.trail.visible = False
        self._draw_trail(pts[-1][0])

    def _draw_trail(self, t: float) -> None:
        pts = self.trail_points
        if len(pts) < 2:
            return
        arr = np.array(pts, dtype=np.float64)
        xyz = arr[:, 1:].astype(np.float32)
        fade = np.clip(1.0 - (t - arr[:, 0]) / TRAIL_SECONDS, 0.0, 1.0)[:, None]
        rgb = TRAIL_FADE_TO + (np.array(self.color, dtype=np.float64) - TRAIL_FADE_TO) * fade
        rgb = rgb.astype(np.uint8)
        self.trail.points = np.stack([xyz[:-1], xyz[1:]], axis=1)
        self.trail.colors = np.stack([rgb[:-1], rgb[1:]], axis=1)
        if not self._trail_visible:
            self._trail_visible = True
            self.trail.visible = True


# --------------------------------------------------------------------------- the viewer


class Viewer:
    """The console's 3D view: a viser server plus a daemon thread that polls ``get_frame()``.

    ``start()`` starts the server (``port`` 0 binds a free port; viser moves to the next port
    if the requested one is taken, see :attr:`url`) and the update thread; ``stop()`` ends
    both. ``render_once(frame)`` is one update of the scene (what the thread does each tick);
    it needs a started viewer. ``get_frame()`` may return None (nothing to draw) or raise (the
    error is logged and counted in ``stats``; the thread keeps going). ``banner``: markdown
    put before the sim time in the GUI panel (a replay view says so there).
    """

    def __init__(
        self,
        host: str,
        port: int,
        get_frame: Callable[[], ViewState | None],
        rate_hz: float = 30.0,
        urdf_path: Path | None = None,
        banner: str = "",
    ) -> None:
        if not (rate_hz > 0 and math.isfinite(rate_hz)):
            raise ValueError(f"rate_hz must be finite and > 0, got {rate_hz!r}")
        self._host = host
        self._port = int(port)
        self._get_frame = get_frame
        self._rate_hz = float(rate_hz)
        self._urdf_path = Path(urdf_path) if urdf_path is not None else _default_urdf_path()
        self._server: viser.ViserServer | None = None
        self._thread: threading.Thread | None = None
        self._stop_event = threading.Event()
        self._lock = threading.RLock()
        self._thrusters = _thruster_geometry()
        self._slots: list[PlantNodes] = []
        self._last_time: float | None = None
        self._seabed_depth = SEABED_MIN_DEPTH
        self._surface_center: tuple[float, float] | None = None
        self._setpoint_pos: tuple[float, float, float] | None = None
        self._time_text = ""
        self._banner = banner
        self._legend_key: tuple[str, ...] | None = None
        self.legend_text = ""
        """The legend as one plain line (GET /api/state's ``viewer_legend``: the page shows it
        under the view, where the folded viser panel would hide it)."""
        self._follow: tuple[float, float, float] | None = None
        self.follow_enabled = True
        """Move the shared /ned to keep the vehicles at the origin (each client may freeze its
        own view: its "follow vehicle" checkbox, `self.follow`)."""
        self.follow: ClientFollow | None = None
        self.stats = {"polls": 0, "frames": 0, "errors": 0, "last_render_us": 0.0}
        """Update-thread counters: polls of get_frame, frames rendered, errors (get_frame or
        render raised), duration of the last render_once in µs."""

    # ----------------------------------------------------------------- lifecycle

    def start(self) -> None:
        """Start the viser server, build the static scene and start the update thread."""
        if self._server is not None:
            return
        # the URDF loaders (~0.8 s of imports) are imported here, so that the first frame
        # does not stall the process while a run is going
        import viser
        import viser.extras
        import yourdfpy  # noqa: F401

        server = viser.ViserServer(host=self._host, port=self._port, verbose=False)
        self._server = server
        try:
            self._build_static_scene(server)
        except BaseException:
            server.stop()
            self._server = None
            raise
        self._stop_event.clear()
        self._thread = threading.Thread(target=self._run, name="uvms-viewer", daemon=True)
        self._thread.start()
        log.info("3D view on %s", self.url)

    def stop(self) -> None:
        """Stop the update thread and the server (idempotent)."""
        self._stop_event.set()
        thread, self._thread = self._thread, None
        if thread is not None:
            thread.join(timeout=5.0)
        with self._lock:
            server, self._server = self._server, None
            self._slots = []
            self._last_time = None
        if server is not None:
            server.stop()

    @property
    def url(self) -> str:
        """http URL of the 3D view (the bound port once started)."""
        port = self._server.get_port() if self._server is not None else self._port
        host = self._host
        if host in ("", "0.0.0.0", "::"):
            host = "localhost"
        elif ":" in host:
            host = f"[{host}]"
        return f"http://{host}:{port}"

    @property
    def server(self) -> viser.ViserServer | None:
        """The viser server (None before start / after stop)."""
        return self._server

    @property
    def plant_nodes(self) -> tuple[PlantNodes, ...]:
        """The drawn vehicles' scene nodes, one per plant of the last rendered frame."""
        return tuple(self._slots)

    # ----------------------------------------------------------------- scene

    def _build_static_scene(self, server: viser.ViserServer) -> None:
        scene = server.scene
        scene.set_up_direction("+z")
        # the default lights without their shadows and no environment map (image-based
        # lighting from an HDR photo of a city, which viser's client shows unless told not to):
        # in a browser without a GPU (software WebGL, as in the browser tests) preparing that
        # map took most of a viser client's first seconds at 1.5 cores and starved the page
        # beside it (its frames 3.4 s late); without it replay.e2e alone took 35 s, not 70 s,
        # and view.e2e 12 s, not 34 s. Underwater, the photo's reflections were wrong anyway;
        # the surfaces are lit by the default lights alone, a little darker
        scene.configure_default_lights(enabled=True, cast_shadow=False)
        scene.configure_environment_map(hdri=None)
        self.ned = scene.add_frame("/ned", show_axes=False, wxyz=NED_ROOT_WXYZ)
        self.surface = _sheet(scene, "/ned/surface", (60, 150, 220), _SURFACE_SIZE, 0.02, 0.25)
        self.seabed = scene.add_grid(
            "/ned/seabed",
            width=_SEABED_SIZE,
            height=_SEABED_SIZE,
            cell_size=1.0,
            section_size=10.0,
            cell_color=(150, 140, 110),
            section_color=(110, 100, 70),
            plane_color=(194, 178, 128),
            plane_opacity=0.6,
            position=(0.0, 0.0, self._seabed_depth),
        )
        self.depth_setpoint = _sheet(
            scene, "/ned/depth_setpoint", (80, 220, 200), _SETPOINT_PLANE_SIZE, 0.005, 0.2,
            visible=False,
        )  # fmt: skip
        server.gui.configure_theme(show_logo=False, show_share_button=False)
        self.time_panel = server.gui.add_markdown(f"{self._banner}**sim time** –")
        # camera and legend in a folder closed by default: in a small embedded frame viser may
        # lay its panel out as a bottom sheet, which minimize() alone does not keep small
        with server.gui.add_folder("camera and legend", expand_by_default=False) as folder:
            recenter = server.gui.add_button("reset camera")

            @recenter.on_click
            def _(event: Any) -> None:
                if event.client is not None:
                    event.client.camera.position = CAMERA_POSITION
                    event.client.camera.look_at = CAMERA_LOOK_AT

            self.legend = server.gui.add_markdown("")
        # each client's "follow vehicle" checkbox, first in the folder
        self.follow = ClientFollow(server, folder, recenter.order - 0.5,
                                   lambda: tuple(self.ned.position), NED_ROOT_WXYZ)  # fmt: skip
        server.initial_camera.position = CAMERA_POSITION
        server.initial_camera.look_at = CAMERA_LOOK_AT
        # the page embeds the view in a frame: the panel starts minimised (one click opens it;
        # the legend is also in the page, under the frame) and the software-WebGL notice goes
        server.gui.main_panel.minimize()
        server.on_client_connect(_hide_software_webgl_notice)
        self._update_legend(())

    def render_once(self, frame: ViewState) -> None:
        """Update the scene to ``frame`` (adds/removes vehicles when the plant set changes)."""
        t0 = time.perf_counter()
        with self._lock:
            server = self._server
            if server is None:
                raise RuntimeError("Viewer.render_once needs a started viewer (call start())")
            with server.atomic():
                self._render(server, frame)
        self.stats["frames"] += 1
        self.stats["last_render_us"] = (time.perf_counter() - t0) * 1e6

    def _render(self, server: viser.ViserServer, frame: ViewState) -> None:
        t = float(frame.sim_time)
        if not math.isfinite(t):
            return
        plants = frame.plants
        self._sync_slots(server, plants)
        if self._last_time is not None and t < self._last_time - 1e-9:
            for slot in self._slots:  # reset or compare restart: old trails are void
                slot.clear_trail()
        self._last_time = t
        n = len(plants)
        drawn: list[tuple[float, float, float]] = []
        trails = frame.trails
        for i, (slot, p) in enumerate(zip(self._slots, plants, strict=True)):
            offset_e = (i - (n - 1) / 2.0) * COMPARE_SPACING_E
            slot.update(p, offset_e, t, trails[i] if trails is not None else None)
            if slot.pos is not None:
                drawn.append((slot.pos[0], slot.pos[1] + offset_e, slot.pos[2]))
        self._update_environment(plants, drawn)
        text = f"{self._banner}**sim time** {t:.1f} s"
        if text != self._time_text:
            self._time_text = text
            self.time_panel.content = text

    def _sync_slots(self, server: viser.ViserServer, plants: tuple[PlantView, ...]) -> None:
        tinted = len(plants) > 1
        wanted = [(i, p.label, tinted) for i, p in enumerate(plants)]
        if [s.key for s in self._slots] == wanted:
            return
        slots: list[PlantNodes] = []
        for i, key in enumerate(wanted):
            old = self._slots[i] if i < len(self._slots) else None
            if old is not None and old.key == key:
                slots.append(old)
                continue
            if old is not None:
                old.remove()
            slots.append(PlantNodes(server, i, key[1], tinted, self._urdf_path, self._thrusters))
        for old in self._slots[len(wanted) :]:
            old.remove()
        self._slots = slots
        self._update_legend(plants)

    def _update_legend(self, plants: tuple[PlantView, ...]) -> None:
        key = tuple(p.label for p in plants)
        if key == self._legend_key:
            return
        self._legend_key = key
        lines = []
        if len(plants) > 1:
            names = {"pid": "green", "asmc": "orange", "ndo-asmc": "blue"}
            lines.append(
                "compare: "
                + ", ".join(f"{p.label} {names.get(p.label, '')}".strip() for p in plants)
                + f" ({COMPARE_SPACING_E:g} m apart in east)"
            )
        lines.append(
            f"**arrows**: black thrust, 1 m = {1 / THRUST_SCALE:g} N; "
            f"red disturbance and magenta estimate, 1 m = {1 / FORCE_SCALE:g} N "
            f"(clipped at {FORCE_ARROW_MAX:g} m); vehicle colour: heading setpoint"
        )
        lines.append("grid: 1 m cells, 10 m sections; blue plane: the surface")
        self.legend.content = "  \n".join(lines)
        self.legend_text = " · ".join(line.replace("**", "") for line in lines)

    def _update_environment(
        self, plants: tuple[PlantView, ...], drawn: list[tuple[float, float, float]]
    ) -> None:
        if not plants or not drawn:
            return
        cn = sum(d[0] for d in drawn) / len(drawn)
        ce = sum(d[1] for d in drawn) / len(drawn)
        sp = float(plants[0].depth_setpoint)
        if math.isfinite(sp):
            sp_pos = (round(cn * 2.0) / 2.0, round(ce * 2.0) / 2.0, round(sp, 3))
            if sp_pos != self._setpoint_pos:
                self._setpoint_pos = sp_pos
                self.depth_setpoint.position = sp_pos
                self.depth_setpoint.visible = True
        deepest = max(d[2] for d in drawn)
        setpoints = [float(p.depth_setpoint) for p in plants if math.isfinite(p.depth_setpoint)]
        deepest = max([deepest, *setpoints])
        seabed = max(SEABED_MIN_DEPTH, math.ceil((deepest + 5.0) / 5.0) * 5.0)
        center = (round(cn / _SNAP) * _SNAP, round(ce / _SNAP) * _SNAP)
        if seabed != self._seabed_depth or center != self._surface_center:
            self._seabed_depth = seabed
            self._surface_center = center
            self.seabed.position = (center[0], center[1], seabed)
            self.surface.position = (center[0], center[1], 0.0)
        # follow: keep the vehicles' centre (north, east and depth) at the viewer's origin, where
        # the camera looks; the trails stay in NED and slide away behind. Off: a free orbit.
        if self.follow_enabled:
            cd = sum(d[2] for d in drawn) / len(drawn)
            r = FOLLOW_RESOLUTION
            follow = (round(-cn / r) * r, round(ce / r) * r, round(cd / r) * r)
            if follow != self._follow:
                self._follow = follow
                self.ned.position = follow

    def scene_state(self) -> dict[str, Any]:
        """Where things are drawn, viewer (z-up) coordinates: the sim time of the last frame
        drawn, the follow offset, each vehicle (and its trail's sample count), the initial
        camera and every connected client's camera (what a test checks to know a vehicle is in
        view)."""
        with self._lock:
            server = self._server
            off = self._follow or (0.0, 0.0, 0.0)
            vehicles = []
            for slot in self._slots:
                if slot.pos is None or slot._offset is None:
                    continue
                n, e, d = slot.pos[0], slot.pos[1] + slot._offset[1], slot.pos[2]
                vehicles.append(
                    {
                        "label": slot.label,
                        "ned": [n, e, d],
                        "viewer": [off[0] + n, off[1] - e, off[2] - d],
                        "trail_points": len(slot.trail_points),
                    }
                )
            clients = []
            if server is not None:
                for c in server.get_clients().values():
                    cam = c.camera
                    try:
                        entry = {
                            "id": int(c.client_id),
                            "position": [float(v) for v in cam.position],
                            "look_at": [float(v) for v in cam.look_at],
                            "fov_rad": float(cam.fov),
                        }
                    except AssertionError:  # viser: the client has not reported its camera yet
                        continue
                    clients.append(entry)
            return {
                "sim_time": self._last_time,
                "follow": self.follow_enabled,
                "offset": list(off),
                "vehicles": vehicles,
                "initial_camera": {
                    "position": list(CAMERA_POSITION),
                    "look_at": list(CAMERA_LOOK_AT),
                },
                "clients": clients,
                "arrow_scale_m_per_N": {"thrust": THRUST_SCALE, "force": FORCE_SCALE},
            }

    # ----------------------------------------------------------------- thread

    def _run(self) -> None:
        period = 1.0 / self._rate_hz
        next_t = time.monotonic()
        failures = 0
        while not self._stop_event.is_set():
            self.stats["polls"] += 1
            try:
                frame = self._get_frame()
                if frame is not None:
                    self.render_once(frame)
                failures = 0
            except Exception:
                self.stats["errors"] += 1
                failures += 1
                if failures == 1 or failures % 300 == 0:  # don't flood the log at 30 Hz
                    log.exception("3D view update failed (%d in a row)", failures)
            next_t += period
            delay = next_t - time.monotonic()
            if delay < 0.0:
                next_t = time.monotonic()
                delay = 0.0
            self._stop_event.wait(delay)
