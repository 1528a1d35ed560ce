"""Replay 3D views: the scene rebuilt from a recording equals the live scene of the same instant
(pose, joints, thrust, forces), at the recorded values of any timeline position, 3 vehicles in
compare mode, read by windows (never the whole session); the pool's limit and idle close (a
fake clock); the REST routes' errors and roles; Host and Origin checks on a view's websocket."""

from __future__ import annotations

import math
import socket
import time

import numpy as np
import pytest
from fastapi.testclient import TestClient
from scipy.spatial.transform import Rotation
from waiting import assert_viser_guarded, wait_for

from backend.app import create_app
from backend.auth import VIEWER_ACTION_BURST, VIEWER_ACTION_RATE_HZ
from backend.recording.scene import WINDOW_AFTER_S, WINDOW_BEFORE_S, RecordedScene, plant_from_row
from backend.recording.schema import SIGNALS
from backend.recording.store import RecordingError, Store
from backend.recording.synthetic import COMPARE_LABELS, row_values, write_segment
from backend.recording.writer import Recorder
from backend.replayviews import ReplayViews
from backend.session import CommandError
from backend.settings import Settings
from backend.view import plant_view
from backend.viewer import TRAIL_SECONDS, quat_xyzw_to_wxyz
from tests.test_api_errors import is_error_body

COL = {c: i for i, c in enumerate(SIGNALS)}
VIEWER, PILOT, ADMIN = "viewer-token-rv", "pilot-token-rv", "admin-token-rv"


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def root(tmp_path_factory):
    """Session 'single': 1 s single plant, then 0.5 s compare (a reset); session 'long': 60 s
    single plant stored in 0.5 s chunks."""
    root = tmp_path_factory.mktemp("replay-views")
    rec = Recorder(root)
    rec.start_session(name="single")
    write_segment(rec, 1.0, nonfinite=False)
    write_segment(rec, 0.5, compare=True, reason="reset", nonfinite=False)
    rec.close()
    rec = Recorder(root)
    rec.start_session(name="long")
    write_segment(rec, 60.0, nonfinite=False, sync_every=50)
    rec.close()
    return root


def session_id(root, name: str) -> str:
    with Store(root) as st:
        return next(s["id"] for s in st.sessions() if s["name"] == name)


def expected(t: float, slot: int) -> dict[str, float]:
    return dict(zip(SIGNALS, row_values(t, slot), strict=True))


def check_plant(p, v: dict[str, float]) -> None:
    """A drawn PlantView against the recorded values of its row."""
    assert p.position_ned == pytest.approx((v["north_m"], v["east_m"], v["depth_m"]))
    assert p.joint_angles == pytest.approx([math.radians(v[f"joint_{i}_deg"]) for i in range(1, 5)])
    assert p.thrust == pytest.approx([v[f"thrust_{i}_N"] for i in range(1, 5)])
    dist = [v[f"dist_{a}_N"] + v[f"current_drag_{a}_N"] for a in "XYZ"]
    assert p.disturbance_force_body == pytest.approx(dist)
    assert p.estimate_force_body == pytest.approx((0.0, 0.0, v["k_hat_depth_N"]))
    assert p.depth_setpoint == pytest.approx(v["depth_setpoint_m"])
    assert p.heading_setpoint_deg == pytest.approx(v["heading_setpoint_deg"])
    # the attitude: the recorded roll, pitch and heading back from the quaternion (ZYX)
    yaw, pitch, roll = Rotation.from_quat(p.quaternion_xyzw).as_euler("ZYX")
    want = [math.radians(v[c]) for c in ("roll_deg", "pitch_deg", "heading_deg")]
    got = [roll, pitch, yaw]
    if abs(want[1]) < math.pi / 2:  # the synthetic angles are not wrapped: compare rotations
        for a, b in zip(got, want, strict=True):
            assert math.remainder(a - b, 2 * math.pi) == pytest.approx(0.0, abs=1e-9)


# ------------------------------------------------------------------------- the scene itself


def test_the_recorded_scene_of_a_real_run_is_the_live_scene_of_that_instant():
    """A `sea` run (waves, current: drag on the hull, a tilted vehicle, a moving arm): the
    PlantView rebuilt from its recorded row equals the one the live view draws."""
    from sim.scenario import load_scenario
    from sim.uvms.simulation import UVMSSimulation

    sim = UVMSSimulation(load_scenario("sea"))
    sim.run_for(3.0)
    live = plant_view("ndo-asmc", sim)
    row = dict(zip(SIGNALS, sim.record_row(), strict=True))
    from backend.recording.scene import COLUMNS

    replay = plant_from_row("ndo-asmc", np.array([row[c] for c in COLUMNS]))
    assert replay.position_ned == pytest.approx(live.position_ned, abs=1e-12)
    assert abs(live.quaternion_xyzw[0]) + abs(live.quaternion_xyzw[1]) > 1e-4  # tilted
    # the same rotation (q and -q are one)
    qa, qb = (
        np.array(quat_xyzw_to_wxyz(replay.quaternion_xyzw)),
        np.array(quat_xyzw_to_wxyz(live.quaternion_xyzw)),
    )
    assert min(np.abs(qa - qb).max(), np.abs(qa + qb).max()) < 1e-9
    assert replay.joint_angles == pytest.approx(live.joint_angles, abs=1e-12)
    assert replay.thrust == pytest.approx(live.thrust, abs=1e-12)
    assert np.linalg.norm(sim.current_drag_body()) > 0.05  # the current drags the hull
    assert replay.disturbance_force_body == pytest.approx(live.disturbance_force_body, abs=1e-9)
    assert replay.estimate_force_body == pytest.approx(live.estimate_force_body, abs=1e-12)
    assert replay.depth_setpoint == pytest.approx(live.depth_setpoint)
    assert replay.heading_setpoint_deg == pytest.approx(live.heading_setpoint_deg)


def test_view_at_a_position_draws_the_recorded_rows_single_then_three_plants(root):
    sid = session_id(root, "single")
    scene = RecordedScene(Store(root), sid)
    try:
        assert scene.length == pytest.approx(0.99 + 0.49)
        state = scene.view_at(0.5)
        assert state.sim_time == pytest.approx(0.5)
        assert [p.label for p in state.plants] == ["ndo-asmc"]
        check_plant(state.plants[0], expected(0.5, 0))
        # between two rows: the row at or before (the recorded values, not interpolated)
        check_plant(scene.view_at(0.505).plants[0], expected(0.5, 0))
        # the second segment (compare mode) starts at 0.99 on the timeline: 3 vehicles
        state = scene.view_at(0.99 + 0.25)
        assert scene.place(0.99 + 0.25) == (1, pytest.approx(0.25))
        assert [p.label for p in state.plants] == list(COMPARE_LABELS)
        for slot, p in enumerate(state.plants):
            check_plant(p, expected(0.25, slot))
        assert len(state.trails) == 3 and all(len(tr) >= 3 for tr in state.trails)
        # beyond the end: the last row; before the start: the first
        check_plant(scene.view_at(1e9).plants[2], expected(0.49, 2))
        check_plant(scene.view_at(-5).plants[0], expected(0.0, 0))
    finally:
        scene.close()


def test_a_long_session_is_read_by_windows_and_the_trail_is_the_recorded_path(root):
    scene = RecordedScene(Store(root), session_id(root, "long"))
    try:
        assert scene.length == pytest.approx(59.99)
        state = scene.view_at(30.0)
        check_plant(state.plants[0], expected(30.0, 0))
        win = scene._window
        ts = win.slots[0][0]
        # only the window around 30 s is in memory, not the 6000 rows of the session
        assert ts[0] >= 30.0 - WINDOW_BEFORE_S - 1e-9 and ts[-1] <= 30.0 + WINDOW_AFTER_S + 1e-9
        assert len(ts) <= (WINDOW_BEFORE_S + WINDOW_AFTER_S) * 100 + 2
        # the trail: the last TRAIL_SECONDS, one sample per 0.1 s, at the recorded positions
        trail = state.trails[0]
        assert trail[0][0] == pytest.approx(30.0 - TRAIL_SECONDS) and trail[-1][0] == 30.0
        assert len(trail) == pytest.approx(TRAIL_SECONDS / 0.1 + 1, abs=1)
        for t, n, e, d in trail[::37]:
            v = expected(t, 0)
            assert (n, e, d) == pytest.approx((v["north_m"], v["east_m"], v["depth_m"]))
        # playing on: no new read within the window; a seek far away reads once more
        reads = scene.reads
        for k in range(50):
            scene.view_at(30.0 + 0.1 * k)
        assert scene.reads == reads
        check_plant(scene.view_at(5.0).plants[0], expected(5.0, 0))
        assert scene.reads == reads + 1
        assert scene.view_at(5.0).trails[0][0][0] == 0.0  # the trail starts with the segment
    finally:
        scene.close()


def test_a_session_without_rows_and_an_unknown_one_are_refused(tmp_path):
    rec = Recorder(tmp_path)
    rec.start_session(name="empty")
    rec.close()
    with Store(tmp_path) as st:
        sid = st.sessions()[0]["id"]
    with pytest.raises(RecordingError) as exc:
        RecordedScene(Store(tmp_path), sid)
    assert exc.value.status == 409
    with pytest.raises(RecordingError) as exc:
        RecordedScene(Store(tmp_path), "nope")
    assert exc.value.status == 404


# ------------------------------------------------------------------------- the pool


class FakeViewer:
    """Stands in for `Viewer` in the pool's bookkeeping tests (no viser server)."""

    def __init__(self, host, port, get_frame, banner=""):
        self.get_frame, self.banner = get_frame, banner
        self.started = self.stopped = False

    def start(self):
        self.started = True

    def stop(self):
        self.stopped = True

    @property
    def url(self):
        return "http://127.0.0.1:1"


def test_the_pool_is_bounded_and_closes_idle_views(root):
    now = [1000.0]
    pool = ReplayViews("127.0.0.1", lambda: Store(root, recover=False), max_views=2,
                       idle_s=45.0, clock=lambda: now[0], viewer_factory=FakeViewer)  # fmt: skip
    sid = session_id(root, "single")
    a = pool.open(sid, client="one")
    with pytest.raises(CommandError) as exc:  # half the pool is one client's at most
        pool.open(sid, client="one")
    assert exc.value.status == 429 and "this client has 1 open" in exc.value.message
    b = pool.open("latest", client="two")
    assert a.viewer.started and a.id != b.id and len(a.id) >= 16
    assert "REPLAY" in a.viewer.banner and sid in a.viewer.banner
    with pytest.raises(CommandError) as exc:
        pool.open(sid, client="three")
    assert exc.value.status == 503 and "all 2" in exc.value.message
    # the page moves `a` (it keeps it); `b` is left alone and closes after 45 s
    now[0] += 30.0
    pool.move(a.id, 0.5, 2.0, True)
    now[0] += 20.0
    assert pool.reap() == [b.id]
    assert b.viewer.stopped and not a.viewer.stopped
    with pytest.raises(CommandError) as exc:
        pool.get(b.id)
    assert exc.value.status == 404
    c = pool.open(sid, client="two")  # a place is free again
    # the viewer thread's frame: the position given, once (unchanged: nothing to draw)
    assert a.frame().plants[0].position_ned == pytest.approx(
        tuple(expected(0.5, 0)[k] for k in ("north_m", "east_m", "depth_m"))
    )
    assert a.frame() is None
    pool.move(a.id, 0.99 + 0.1, 1.0, True)
    assert len(a.frame().plants) == 3
    pool.close(a.id)
    assert a.viewer.stopped
    with pytest.raises(CommandError):
        pool.close(a.id)
    pool.close_all()
    assert c.viewer.stopped and len(pool) == 0


def test_a_real_replay_view_draws_the_position_and_guards_host_and_origin(root):
    """A real viser server per view: the scene shows the recorded vehicles where the position
    says, and its websocket refuses another Host (421) and another Origin (403)."""
    from backend import viewer_guard

    viewer_guard.install(Settings().host_names(), ())
    pool = ReplayViews("127.0.0.1", lambda: Store(root, recover=False), max_views=2)
    try:
        view = pool.open(session_id(root, "single"), position=0.99 + 0.3)
        state = wait_for(lambda: (s := view.viewer.scene_state())["vehicles"] and s, timeout=30.0)
        assert [v["label"] for v in state["vehicles"]] == list(COMPARE_LABELS)
        assert state["sim_time"] == pytest.approx(0.3)
        for slot, v in enumerate(state["vehicles"]):
            want = expected(0.3, slot)
            assert v["ned"][0] == pytest.approx(want["north_m"], abs=1e-3)
            assert v["ned"][2] == pytest.approx(want["depth_m"], abs=1e-3)
        pool.move(view.id, 0.5, 1.0, False)  # a seek back: one vehicle again
        wait_for(lambda: len(view.viewer.scene_state()["vehicles"]) == 1)
        assert view.viewer.scene_state()["sim_time"] == pytest.approx(0.5)
        assert_viser_guarded(view.viewer.server.get_port())
    finally:
        pool.close_all()


# ------------------------------------------------------------------------- REST


@pytest.fixture(scope="module")
def client(root):
    app = create_app(Settings(viewer_port=_free_port(), start_paused=True, record=False,
                              recordings_dir=str(root), replay_views=2, viewer_token=VIEWER,
                              pilot_token=PILOT, admin_token=ADMIN))  # fmt: skip
    with TestClient(app) as c:
        c.headers.pop("X-Lease", None)
        c.headers["Authorization"] = f"Bearer {VIEWER}"  # a viewer: replaying is reading
        yield c


def test_rest_open_move_read_close_as_a_viewer(client, root):
    sid = session_id(root, "long")
    r = client.post("/api/replay/views", json={"session": sid, "position": 12.0, "playing": True})
    assert r.status_code == 200, r.text
    v = r.json()
    assert v["session"] == sid and v["position"] == 12.0 and v["length"] == pytest.approx(59.99)
    assert v["url"].startswith("http://127.0.0.1:") and v["playing"] is True
    vid = v["id"]
    r = client.put(
        f"/api/replay/views/{vid}", json={"position": 30.0, "speed": 10, "playing": True}
    )
    assert r.status_code == 200, r.text
    assert r.json()["sim_time"] == pytest.approx(30.0) and r.json()["speed"] == 10
    scene = wait_for(
        lambda: (s := client.get(f"/api/replay/views/{vid}/scene").json())["sim_time"] == 30.0 and s
    )
    want = expected(30.0, 0)
    assert scene["vehicles"][0]["ned"] == pytest.approx(
        [want["north_m"], want["east_m"], want["depth_m"]], abs=1e-3
    )
    # beyond the end clamps to the end (the page's length may lag a growing session)
    r = client.put(f"/api/replay/views/{vid}", json={"position": 1e6})
    assert r.status_code == 200 and r.json()["position"] == pytest.approx(59.99)
    assert client.get("/api/replay/views").json() == {"open": 1, "max": 2, "idle_close_s": 45.0}
    assert client.get(f"/api/replay/views/{vid}").json()["id"] == vid
    r = client.delete(f"/api/replay/views/{vid}")
    assert r.status_code == 200 and r.json() == {"closed": True, "id": vid}
    is_error_body(client.get(f"/api/replay/views/{vid}"), 404, "not_found")


def test_rest_bad_input_and_a_full_pool(client, root):
    is_error_body(client.post("/api/replay/views", json={"session": "nope"}), 404, "not_found")
    is_error_body(client.post("/api/replay/views", json={}), 422, "validation_error")
    is_error_body(client.put("/api/replay/views/nope", json={"position": 1}), 404, "not_found")
    is_error_body(client.delete("/api/replay/views/nope"), 404, "not_found")
    sid = session_id(root, "single")
    pilot = {"Authorization": f"Bearer {PILOT}"}  # another client (its role and address)
    ids = [
        client.post("/api/replay/views", json={"session": sid}).json()["id"],
        client.post("/api/replay/views", json={"session": sid}, headers=pilot).json()["id"],
    ]
    try:
        body = is_error_body(client.post("/api/replay/views", json={"session": sid}), 429,
                             "rate_limited")  # fmt: skip
        assert "this client has 1 open" in body["message"]
        admin = {"Authorization": f"Bearer {ADMIN}"}
        body = is_error_body(client.post("/api/replay/views", json={"session": sid},
                                         headers=admin), 503, "unavailable")  # fmt: skip
        assert "all 2" in body["message"]
        for bad in ({"position": -1}, {"position": "x"}, {"speed": 20}, {"speed": 0.01},
                    {"position": 1, "extra": 1}):  # fmt: skip
            r = client.put(f"/api/replay/views/{ids[0]}", json=bad)
            is_error_body(r, 422, "validation_error")
        r = client.put(f"/api/replay/views/{ids[0]}", content=b'{"position": NaN}',
                       headers={"Content-Type": "application/json"})  # fmt: skip
        assert r.status_code in (400, 422)
    finally:
        for i in ids:
            client.delete(f"/api/replay/views/{i}")


def test_rest_viewer_actions_are_rate_limited_per_client(client, root):
    """Issue 17.7: 400 seeks in 27 s went through; beyond the burst a client's actions are
    429 with the rate, and another client's are not affected."""
    sid = session_id(root, "single")
    vid = client.post("/api/replay/views", json={"session": sid}).json()["id"]
    try:
        codes = [client.put(f"/api/replay/views/{vid}", json={"position": 0.01 * (k % 50)})
                 for k in range(60)]  # fmt: skip
        refused = [r for r in codes if r.status_code == 429]
        assert refused and len(refused) < 60, [r.status_code for r in codes]
        body = is_error_body(refused[0], 429, "rate_limited")
        assert "replay view actions: more than 10/s" in body["message"]
        pilot = {"Authorization": f"Bearer {PILOT}"}
        r = client.put(f"/api/replay/views/{vid}", json={"position": 0.2}, headers=pilot)
        assert r.status_code == 200, r.text
    finally:
        wait_for(lambda: client.delete(f"/api/replay/views/{vid}").status_code != 429, 10.0)
        time.sleep(VIEWER_ACTION_BURST / VIEWER_ACTION_RATE_HZ)  # the budget back, for the next


def test_rest_roles_no_token_is_401_and_a_pilot_needs_no_lease(client, root):
    sid = session_id(root, "single")
    bare = {"Authorization": ""}
    is_error_body(client.post("/api/replay/views", json={"session": sid}, headers=bare), 401,
                  "unauthorized")  # fmt: skip
    is_error_body(client.get("/api/replay/views", headers=bare), 401, "unauthorized")
    r = client.post("/api/replay/views", json={"session": sid},
                    headers={"Authorization": f"Bearer {PILOT}"})  # fmt: skip
    assert r.status_code == 200, r.text  # no X-Lease: a replay view does not drive the vehicle
    vid = r.json()["id"]
    is_error_body(client.put(f"/api/replay/views/{vid}", json={"position": 1}, headers=bare),
                  401, "unauthorized")  # fmt: skip
    is_error_body(client.delete(f"/api/replay/views/{vid}", headers=bare), 401, "unauthorized")
    assert client.delete(f"/api/replay/views/{vid}").status_code == 200


def test_a_view_whose_session_is_deleted_is_closed_at_its_next_move(tmp_path):
    rec = Recorder(tmp_path)
    sid = rec.start_session(name="doomed")
    write_segment(rec, 0.5, nonfinite=False)
    rec.close()
    pool = ReplayViews("127.0.0.1", lambda: Store(tmp_path, recover=False), max_views=2,
                       viewer_factory=FakeViewer)  # fmt: skip
    view = pool.open(sid)
    pool.move(view.id, 0.2, 1.0, True)
    with Store(tmp_path) as st:
        st.delete(sid)
    with pytest.raises(CommandError) as exc:
        pool.move(view.id, 0.3, 1.0, True)
    assert exc.value.status == 404 and "deleted" in exc.value.message
    assert view.viewer.stopped and len(pool) == 0


def test_without_the_3d_view_there_are_no_replay_views(paused_client):
    r = paused_client.post("/api/replay/views", json={"session": "latest"})
    assert "3D view is disabled" in is_error_body(r, 404, "not_found")["message"]


def test_views_take_the_ports_of_a_configured_range_and_no_more_views_than_ports(root):
    """For a container's port mapping (docker-compose.yml maps UVMS_REPLAY_VIEW_PORTS)."""
    from backend.settings import Settings

    assert Settings.from_env({"UVMS_REPLAY_VIEW_PORTS": "8081-8084"}).replay_view_ports == (
        8081,
        8084,
    )
    assert Settings.from_env({"UVMS_REPLAY_VIEW_PORTS": "9000"}).replay_view_ports == (9000, 9000)
    assert Settings.from_env({}).replay_view_ports is None
    for bad in ("8084-8081", "x-y", "0-3", "8081-70000"):
        with pytest.raises(ValueError, match="UVMS_REPLAY_VIEW_PORTS"):
            Settings.from_env({"UVMS_REPLAY_VIEW_PORTS": bad})

    ports: list[int] = []

    class PortViewer(FakeViewer):
        def __init__(self, host, port, get_frame, banner=""):
            super().__init__(host, port, get_frame, banner)
            ports.append(port)

    pool = ReplayViews("127.0.0.1", lambda: Store(root, recover=False), max_views=4,
                       viewer_factory=PortViewer, ports=(18081, 18082))  # fmt: skip
    assert pool.max_views == 2  # one port each
    a = pool.open("latest", client="a")
    pool.open("latest", client="b")
    with pytest.raises(CommandError) as exc:
        pool.open("latest", client="c")
    assert exc.value.status == 503
    pool.close(a.id)
    pool.open("latest", client="c")  # the freed port again
    assert ports == [18081, 18082, 18081]
    pool.close_all()
