"""The 3D view (backend/viewer.py): server lifecycle, scene nodes, NED mapping, URDF joints,
update thread. No browser: the tests inspect the viser scene handles on the server side."""

from __future__ import annotations

import math
import socket
import time
import urllib.request

import numpy as np
import pytest

from backend.view import PlantView, ViewState
from backend.viewer import (
    COMPARE_SPACING_E,
    FORCE_SCALE,
    THRUST_SCALE,
    TRAIL_SAMPLE_DT,
    Viewer,
    ned_to_viewer,
    quat_xyzw_to_wxyz,
    yaw_wxyz,
)


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def plant(label="main", pos=(0.0, 0.0, 1.0), quat=(0.0, 0.0, 0.0, 1.0), joints=(0, 0, 0, 0),
          thrust=(0.0, 0.0, 0.0, 0.0), dist=(0.0, 0.0, 0.0), est=(0.0, 0.0, 0.0),
          depth_sp=1.0, heading_deg=0.0) -> PlantView:  # fmt: skip
    return PlantView(
        label=label,
        position_ned=tuple(float(c) for c in pos),
        quaternion_xyzw=tuple(float(c) for c in quat),
        joint_angles=tuple(float(c) for c in joints),
        thrust=tuple(float(c) for c in thrust),
        disturbance_force_body=tuple(float(c) for c in dist),
        estimate_force_body=tuple(float(c) for c in est),
        depth_setpoint=float(depth_sp),
        heading_setpoint_deg=float(heading_deg),
    )


COMPARE = ("pid", "asmc", "ndo-asmc")


@pytest.fixture
def viewer():
    v = Viewer("127.0.0.1", _free_port(), lambda: None, rate_hz=30.0)
    v.start()
    yield v
    v.stop()


def _rot(wxyz) -> np.ndarray:
    w, x, y, z = wxyz
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def world_pose(server, name: str) -> tuple[np.ndarray, np.ndarray]:
    """(R, t) of a scene node in viser's world, composed from every ancestor's handle."""
    parts = name.strip("/").split("/")
    R, t = np.eye(3), np.zeros(3)
    for k in range(1, len(parts) + 1):
        h = server.scene.get_handle_by_name("/" + "/".join(parts[:k]))
        assert h is not None, "/" + "/".join(parts[:k])
        t = t + R @ np.asarray(h.position, dtype=float)
        R = R @ _rot(np.asarray(h.wxyz, dtype=float))
    return R, t


# ------------------------------------------------------------------------------- plain math


def test_plain_math_helpers():
    assert ned_to_viewer((1.0, 2.0, 5.0)) == (1.0, -2.0, -5.0)
    assert quat_xyzw_to_wxyz((0.0, 0.0, 0.0, 2.0)) == (1.0, 0.0, 0.0, 0.0)
    assert quat_xyzw_to_wxyz((0.0, 0.0, 0.0, 0.0)) == (1.0, 0.0, 0.0, 0.0)
    assert quat_xyzw_to_wxyz((0.0, 0.0, float("nan"), 1.0)) == (1.0, 0.0, 0.0, 0.0)
    # heading 90 deg (east) turns NED x onto NED y
    R = _rot(yaw_wxyz(90.0))
    np.testing.assert_allclose(R @ [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], atol=1e-12)


# ------------------------------------------------------------------------------- lifecycle


def test_starts_on_a_free_port_serves_http_and_stops():
    port = _free_port()
    v = Viewer("127.0.0.1", port, lambda: None)
    assert v.url == f"http://127.0.0.1:{port}"
    v.start()
    try:
        assert v.server is not None
        assert v.url == f"http://127.0.0.1:{port}"
        with urllib.request.urlopen(v.url + "/", timeout=5) as resp:
            assert resp.status == 200
        thread = v._thread
        assert thread is not None and thread.is_alive() and thread.daemon
    finally:
        v.stop()
    assert v.server is None
    assert not thread.is_alive()
    v.stop()  # idempotent
    with pytest.raises(RuntimeError, match="start"):
        v.render_once(ViewState(0.0, (plant(),)))


def test_port_zero_binds_an_ephemeral_port():
    v = Viewer("0.0.0.0", 0, lambda: None)
    v.start()
    try:
        port = v.server.get_port()
        assert port > 0
        assert v.url == f"http://localhost:{port}"
    finally:
        v.stop()


def test_rejects_bad_rate():
    with pytest.raises(ValueError):
        Viewer("127.0.0.1", 0, lambda: None, rate_hz=0.0)


# ------------------------------------------------------------------------------- scene nodes


def test_one_three_one_plants_add_and_remove_vehicles(viewer):
    scene = viewer.server.scene
    viewer.render_once(ViewState(0.0, (plant("ndo-asmc"),)))
    (single,) = viewer.plant_nodes
    assert single.name == "/ned/plant0" and single.label == "ndo-asmc" and not single.tinted
    assert scene.get_handle_by_name("/ned/plant0/track/body/visual/buoyancy") is not None
    assert scene.get_handle_by_name("/ned/plant1") is None

    viewer.render_once(ViewState(0.1, tuple(plant(lb) for lb in COMPARE)))
    nodes = viewer.plant_nodes
    assert [n.label for n in nodes] == list(COMPARE)
    assert [n.name for n in nodes] == ["/ned/plant0", "/ned/plant1", "/ned/plant2"]
    assert all(n.tinted for n in nodes)
    for n in nodes:
        subs = ("track/body", "track/body/visual", "track/body/thrust", "track/body/forces")
        for sub in (*subs, "track/heading/arrow", "trail"):
            assert scene.get_handle_by_name(f"{n.name}/{sub}") is not None, sub
    # the untinted single vehicle was replaced (its handles are dead)
    with pytest.raises(RuntimeError):
        single.track.position = (1.0, 0.0, 0.0)
    # side by side, 1.5 m apart in east
    east = [float(n.group.position[1]) for n in nodes]
    assert east == pytest.approx([-COMPARE_SPACING_E, 0.0, COMPARE_SPACING_E])
    assert "compare" in viewer.legend.content

    # the same plant set again creates nothing
    viewer.render_once(ViewState(0.2, tuple(plant(lb) for lb in COMPARE)))
    assert all(a is b for a, b in zip(viewer.plant_nodes, nodes, strict=True))

    viewer.render_once(ViewState(0.3, (plant("main"),)))
    (back,) = viewer.plant_nodes
    assert back.label == "main" and not back.tinted
    for name in ("/ned/plant1", "/ned/plant2", "/ned/plant1/track/body/visual/buoyancy"):
        assert scene.get_handle_by_name(name) is None, name
    for n in nodes:
        with pytest.raises(RuntimeError):
            n.track.position = (1.0, 0.0, 0.0)
    assert float(back.group.position[1]) == 0.0
    assert "compare" not in viewer.legend.content


def test_ned_mapping_vehicle_5m_below_the_surface(viewer):
    viewer.render_once(ViewState(0.0, (plant(pos=(2.0, 3.0, 5.0), depth_sp=5.0),)))
    server = viewer.server
    _, body = world_pose(server, "/ned/plant0/track/body")
    # viser world is z-up; the view follows the vehicle in all three axes, keeping it at the
    # origin where the camera looks
    np.testing.assert_allclose(body, [0.0, 0.0, 0.0], atol=1e-6)
    _, root = world_pose(server, "/ned")
    np.testing.assert_allclose(root, [-2.0, 3.0, 5.0], atol=1e-6)  # NED (2, 3, 5) → (2, −3, −5)
    _, surface = world_pose(server, "/ned/surface")
    assert surface[2] - body[2] == pytest.approx(5.0)
    _, sp = world_pose(server, "/ned/depth_setpoint")
    assert sp[2] == pytest.approx(body[2])
    _, seabed = world_pose(server, "/ned/seabed")
    assert seabed[2] - body[2] <= -15.0
    # body z (down) points down in the viewer at zero attitude
    R, _ = world_pose(server, "/ned/plant0/track/body")
    np.testing.assert_allclose(R @ [0.0, 0.0, 1.0], [0.0, 0.0, -1.0], atol=1e-9)


def test_attitude_heading_and_setpoints_follow(viewer):
    yaw = math.radians(90.0)  # body x points east
    quat = (0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2))
    viewer.render_once(ViewState(0.0, (plant(quat=quat, depth_sp=8.0, heading_deg=180.0),)))
    server = viewer.server
    R, _ = world_pose(server, "/ned/plant0/track/body")
    np.testing.assert_allclose(R @ [1.0, 0.0, 0.0], ned_to_viewer((0.0, 1.0, 0.0)), atol=1e-4)
    R, t = world_pose(server, "/ned/plant0/track/heading")
    np.testing.assert_allclose(R @ [1.0, 0.0, 0.0], ned_to_viewer((-1.0, 0.0, 0.0)), atol=1e-4)
    assert t[2] > -1.0  # just above the vehicle
    _, sp = world_pose(server, "/ned/depth_setpoint")
    _, body = world_pose(server, "/ned/plant0/track/body")
    assert sp[2] - body[2] == pytest.approx(-7.0)  # vehicle at 1 m, setpoint at 8 m
    # a deep setpoint moves the seabed below it
    viewer.render_once(ViewState(0.1, (plant(depth_sp=60.0),)))
    _, seabed = world_pose(server, "/ned/seabed")
    _, body = world_pose(server, "/ned/plant0/track/body")
    assert seabed[2] - body[2] <= -64.0


def test_joint_angles_move_the_urdf_links(viewer):
    import yourdfpy

    server = viewer.server
    link4 = "/ned/plant0/track/body/visual/arm_base/link1/link2/link3/link4"
    viewer.render_once(ViewState(0.0, (plant(pos=(0, 0, 0), joints=(0, 0, 0, 0)),)))
    assert viewer.plant_nodes[0]._fast_joints is not None
    _, p0 = world_pose(server, link4)
    # zero pose: arm straight forward, link4 starts at x = 0.30 + 0.151 + 0.15 under the body
    np.testing.assert_allclose(p0, ned_to_viewer((0.601, 0.0, 0.25)), atol=1e-6)

    q = (0.4, -0.6, 1.2, 0.7)
    viewer.render_once(ViewState(0.1, (plant(pos=(0, 0, 0), joints=q),)))
    R1, p1 = world_pose(server, link4)
    assert np.linalg.norm(p1 - p0) > 0.05
    # same as yourdfpy's forward kinematics (what ViserUrdf.update_cfg would draw)
    model = yourdfpy.URDF.load(str(viewer._urdf_path))
    model.update_cfg(np.array(q))
    T = model.get_transform("link4", "base_link")
    R_root, _ = world_pose(server, "/ned")
    np.testing.assert_allclose(p1, R_root @ T[:3, 3], atol=1e-3)
    np.testing.assert_allclose(R1, R_root @ T[:3, :3], atol=1e-3)

    # the fallback (ViserUrdf.update_cfg) draws the same pose
    viewer.plant_nodes[0]._fast_joints = None
    viewer.render_once(ViewState(0.2, (plant(pos=(0, 0, 0), joints=(0, 0, 0, 0)),)))
    viewer.render_once(ViewState(0.3, (plant(pos=(0, 0, 0), joints=q),)))
    R2, p2 = world_pose(server, link4)
    np.testing.assert_allclose(p2, p1, atol=1e-3)
    np.testing.assert_allclose(R2, R1, atol=1e-3)


def test_thrust_and_force_arrows(viewer):
    frame = ViewState(
        0.0,
        (plant(thrust=(20.0, -10.0, 0.0, 5.0), dist=(0.0, 0.0, 50.0), est=(0.0, 0.0, 0.0)),),
    )
    viewer.render_once(frame)
    nodes = viewer.plant_nodes[0]
    pts = nodes.thrust.points
    positions = np.array(nodes._positions)
    directions = np.array(nodes._directions)
    for k, thrust in enumerate((20.0, -10.0, 0.0, 5.0)):
        if thrust == 0.0:  # hidden: collapsed to the body origin, inside the hull
            np.testing.assert_allclose(pts[k], 0.0)
            continue
        np.testing.assert_allclose(pts[k, 0], positions[k], atol=1e-3)
        np.testing.assert_allclose(
            pts[k, 1] - pts[k, 0], THRUST_SCALE * thrust * directions[k], atol=2e-3
        )
    forces = nodes.forces.points
    assert forces[0, 1, 2] - forces[0, 0, 2] == pytest.approx(FORCE_SCALE * 50, abs=2e-3)  # 50 N
    np.testing.assert_allclose(forces[1], 0.0)  # zero estimate: hidden


def test_trail_grows_fades_and_resets(viewer):
    for k in range(31):
        t = k * TRAIL_SAMPLE_DT
        viewer.render_once(ViewState(t, (plant(pos=(0.1 * k, 0.0, 1.0)),)))
    nodes = viewer.plant_nodes[0]
    assert nodes.trail.visible
    pts = np.asarray(nodes.trail.points)
    assert pts.shape[1:] == (2, 3) and pts.shape[0] >= 25
    colors = np.asarray(nodes.trail.colors).astype(int)
    assert not np.array_equal(colors[0, 0], colors[-1, 1])  # old end faded
    # time going backwards (reset) clears the trail
    viewer.render_once(ViewState(0.0, (plant(),)))
    assert len(nodes.trail_points) == 1 and not nodes.trail.visible


def test_a_frame_with_its_trail_draws_that_path_seek_or_not(viewer):
    """A replay gives the recorded path: drawn as given (a jump forward or back shows the path
    that led there, no straight line across the jump); without one the viewer samples again."""
    path = tuple((0.1 * k, 0.05 * k, 0.0, 1.0) for k in range(50))
    viewer.render_once(ViewState(4.9, (plant(pos=(2.45, 0.0, 1.0)),), (path,)))
    nodes = viewer.plant_nodes[0]
    assert nodes.trail.visible and len(nodes.trail_points) == 50
    pts = np.asarray(nodes.trail.points)
    assert pts.shape == (49, 2, 3)
    np.testing.assert_allclose(pts[:, 0, 0], [0.05 * k for k in range(49)], atol=1e-4)
    # a seek back within the segment: the shorter path, not a cleared trail plus one sample
    viewer.render_once(ViewState(1.0, (plant(pos=(0.5, 0.0, 1.0)),), (path[:11],)))
    assert len(nodes.trail_points) == 11 and nodes.trail.visible
    assert np.asarray(nodes.trail.points).shape == (10, 2, 3)
    # a path of one sample hides the trail
    viewer.render_once(ViewState(0.0, (plant(pos=(0.0, 0.0, 1.0)),), (path[:1],)))
    assert not nodes.trail.visible


def test_bad_values_keep_the_last_pose(viewer):
    nan, inf = float("nan"), float("inf")
    viewer.render_once(ViewState(0.0, (plant(pos=(1.0, 0.0, 2.0), joints=(0.1, 0, 0, 0)),)))
    nodes = viewer.plant_nodes[0]
    wxyz = np.array(nodes._fast_joints[0].handle.wxyz)
    viewer.render_once(ViewState(0.1, (plant(pos=(nan, 0.0, 2.0)),)))
    viewer.render_once(
        ViewState(0.2, (plant(pos=(1, 0, 2), joints=(nan, 0, 0, 0), thrust=(inf, nan, 0, 0)),))
    )
    viewer.render_once(ViewState(nan, (plant(pos=(5.0, 0.0, 2.0)),)))
    np.testing.assert_allclose(nodes.track.position, [1.0, 0.0, 2.0])
    np.testing.assert_allclose(nodes._fast_joints[0].handle.wxyz, wxyz)
    np.testing.assert_allclose(nodes.thrust.points, 0.0)


# ------------------------------------------------------------------------------- thread


def test_update_thread_polls_and_survives_none_and_errors():
    calls = {"n": 0}

    def get_frame():
        calls["n"] += 1
        k = calls["n"]
        if k % 3 == 0:
            raise RuntimeError("engine hiccup")
        if k % 3 == 1:
            return None
        return ViewState(0.01 * k, (plant(pos=(0.0, 0.0, 1.0 + 0.01 * k)),))

    v = Viewer("127.0.0.1", _free_port(), get_frame, rate_hz=100.0)
    v.start()
    try:
        deadline = time.monotonic() + 10.0
        while time.monotonic() < deadline and v.stats["frames"] < 5:
            time.sleep(0.02)
        assert v.stats["frames"] >= 5
        assert v.stats["errors"] >= 2
        assert v._thread is not None and v._thread.is_alive()
        assert v.plant_nodes and v.plant_nodes[0].label == "main"
        assert v.stats["last_render_us"] > 0.0
    finally:
        v.stop()
    n = calls["n"]
    time.sleep(0.1)
    assert calls["n"] == n  # stopped polling


def test_a_stream_of_compare_frames_moves_every_vehicle(viewer):
    """60 frames of three moving plants (what the update thread feeds at 30 Hz); the cost per
    frame is a benchmark figure (bench_realtime runs the view), not a test."""
    plants = tuple(plant(lb) for lb in COMPARE)
    viewer.render_once(ViewState(0.0, plants))
    frames0 = viewer.stats["frames"]
    n = 60
    for k in range(1, n + 1):
        t = k / 30.0
        frame = ViewState(
            t,
            tuple(
                plant(
                    lb,
                    pos=(0.1 * t, 0.0, 1.0 + 0.01 * math.sin(t)),
                    joints=(0.1 * math.sin(t), -0.3, 2.3, 0.0),
                    thrust=(10 * math.sin(t), -5.0, 20.0, 20.0),
                    dist=(30.0 * math.sin(t), 0, 10),
                    est=(0.0, 0.0, 9.0),
                )
                for lb in COMPARE
            ),
        )
        viewer.render_once(frame)
    assert viewer.stats["frames"] == frames0 + n and viewer.stats["errors"] == 0
    t = n / 30.0
    for slot in viewer.plant_nodes:
        assert slot.pos[0] == pytest.approx(0.1 * t, abs=1e-3)
        assert slot.pos[2] == pytest.approx(1.0 + 0.01 * math.sin(t), abs=1e-3)


def test_camera_follows_a_vehicle_at_10_m_and_frees_on_demand(viewer):
    """The followed vehicle is drawn where new cameras look, at any depth; unticking "follow"
    freezes the view for a free orbit."""
    from backend.viewer import CAMERA_LOOK_AT, CAMERA_POSITION

    for depth in (1.0, 10.0, 42.0):
        viewer.render_once(ViewState(depth, (plant(pos=(3.0, -4.0, depth), depth_sp=depth),)))
        st = viewer.scene_state()
        (v,) = st["vehicles"]
        np.testing.assert_allclose(v["ned"], [3.0, -4.0, depth], atol=1e-3)
        np.testing.assert_allclose(v["viewer"], CAMERA_LOOK_AT, atol=0.02)
        _, body = world_pose(viewer.server, "/ned/plant0/track/body")
        np.testing.assert_allclose(body, v["viewer"], atol=0.02)
        dist = np.linalg.norm(np.subtract(CAMERA_POSITION, v["viewer"]))
        assert 2.0 < dist < 10.0
    viewer.follow_enabled = False
    viewer.render_once(ViewState(50.0, (plant(pos=(3.0, -4.0, 45.0), depth_sp=45.0),)))
    (v,) = viewer.scene_state()["vehicles"]
    assert v["viewer"][2] == pytest.approx(-3.0, abs=0.02)  # frozen: it sinks out of the centre
    viewer.follow_enabled = True
    viewer.render_once(ViewState(50.1, (plant(pos=(3.0, -4.0, 45.0), depth_sp=45.0),)))
    (v,) = viewer.scene_state()["vehicles"]
    np.testing.assert_allclose(v["viewer"], CAMERA_LOOK_AT, atol=0.02)


def test_arrows_are_long_enough_to_read_and_the_legend_gives_the_scale(viewer):
    p = plant(thrust=(36.0, 0.0, 0.0, 0.0), dist=(0.0, 0.0, 10.0))
    viewer.render_once(ViewState(0.0, (p,)))
    slot = viewer.plant_nodes[0]
    pts = slot.thrust.points
    assert np.linalg.norm(pts[0, 1] - pts[0, 0]) > 0.5  # full thrust: most of a hull length
    assert np.linalg.norm(slot.forces.points[0, 1] - slot.forces.points[0, 0]) >= 0.4
    assert "1 m = 40 N" in viewer.legend.content and "1 m = 20 N" in viewer.legend.content


def test_the_vehicle_is_an_rov_with_its_thrusters_where_the_allocation_puts_them(viewer):
    """The drawn hull is not one box: frame, buoyancy, tube, dome, and a duct per thruster,
    each duct centred on the allocator's rᵢ with its axis along dᵢ (the URDF the view draws)."""
    import xml.etree.ElementTree as ET

    from scipy.spatial.transform import Rotation

    from sim.uvms.params import load_params
    from sim.uvms.thrusters import ThrusterLayout

    params = load_params()
    layout = ThrusterLayout.from_params(params.thrusters.model_dump())  # what the plant uses
    base = next(
        link for link in ET.parse(viewer._urdf_path).getroot().iter("link")
        if link.get("name") == "base_link"
    )  # fmt: skip
    visuals = {v.get("name"): v for v in base.iter("visual")}
    assert {"buoyancy", "electronics", "camera_dome", "frame_port", "skid_port"} <= set(visuals)
    for i in range(layout.n):
        origin = visuals[f"thruster{i + 1}"].find("origin")
        xyz = [float(c) for c in origin.get("xyz").split()]
        rpy = [float(c) for c in origin.get("rpy").split()]
        np.testing.assert_allclose(xyz, layout.positions[i], atol=1e-9)
        axis = Rotation.from_euler("xyz", rpy).apply([0.0, 0.0, 1.0])  # URDF: fixed-axis rpy
        np.testing.assert_allclose(axis, layout.directions[i], atol=1e-8)
    # the viewer's thrust arrows start at the same points, along the same directions
    viewer.render_once(ViewState(0.0, (plant(),)))
    nodes = viewer.plant_nodes[0]
    np.testing.assert_allclose(nodes._positions, layout.positions)
    np.testing.assert_allclose(nodes._directions, layout.directions)
    scene = viewer.server.scene
    for name in (*(f"thruster{i + 1}" for i in range(layout.n)), "camera_dome", "buoyancy"):
        assert scene.get_handle_by_name(f"/ned/plant0/track/body/visual/{name}") is not None


def test_the_software_webgl_notice_id_is_the_installed_viser_clients():
    """The viewer hides viser's never-closing software-WebGL notification by its id: the id
    must be the one the installed viser client shows (a viser upgrade that renames it fails
    here, not silently in the page)."""
    from pathlib import Path

    import viser

    from backend.viewer import SOFTWARE_WEBGL_NOTICE

    src = Path(viser.__file__).parent / "client" / "src" / "BrowserWarning.tsx"
    assert f'id: "{SOFTWARE_WEBGL_NOTICE}"' in src.read_text(encoding="utf-8")


def test_the_legend_line_for_the_page_gives_the_scales(viewer):
    assert "1 m = 40 N" in viewer.legend_text and "**" not in viewer.legend_text
    viewer.render_once(ViewState(0.0, tuple(plant(lb) for lb in COMPARE)))
    assert "compare" in viewer.legend_text


def test_the_scene_asks_for_no_environment_map_and_no_shadows(viewer):
    """What a client is sent once: the default lights without shadows and the environment map
    off (backend/viewer.py says why: in software WebGL viser's default map starved the page).
    A viser that renames either message fails here rather than silently bringing the cost
    back."""
    from viser import _messages

    sent = list(viewer._server._websock_server._broadcast_buffer.message_from_id.values())
    env = [m for m in sent if isinstance(m, _messages.EnvironmentMapMessage)]
    lights = [m for m in sent if isinstance(m, _messages.EnableLightsMessage)]
    assert len(env) == 1 and env[0].hdri_data is None
    assert len(lights) == 1 and lights[0].enabled and not lights[0].cast_shadow
