"""The 3D scene of a recorded session: `backend.view.ViewState`s rebuilt from the stored rows,
for a replay view (`backend.replayviews`) drawn by the same `backend.viewer.Viewer` as live.

Timeline: the session's segments laid end to end, as the replay stream and the page's replay
bar lay them (`Timeline`): segment k spans `[t_first, t_last]` of its stored rows (sim time, s)
and starts where the one before ended. A position (timeline s) is clamped to `[0, length]`.

What is drawn at a position: each plant's stored row at or before that sim time (the recorded
values, not interpolated), mapped onto `PlantView` (columns of `RECORD_COLUMNS`, SI, angles in
degrees in the store):

    position_ned            north_m, east_m, depth_m
    quaternion_xyzw         from roll_deg, pitch_deg, heading_deg (ZYX: R = Rz(ψ) Ry(θ) Rx(φ),
                            the plant's convention; exact, the Euler angles come from R)
    joint_angles            joint_{1..4}_deg, in rad
    thrust                  thrust_{1..4}_N (the applied thrust)
    disturbance_force_body  dist_{X,Y,Z}_N + current_drag_{X,Y,Z}_N (NaN, so no arrow, in a
                            session recorded before the drag was: not recorded, not guessed)
    estimate_force_body     (0, 0, k_hat_depth_N)
    depth_setpoint          depth_setpoint_m
    heading_setpoint_deg    heading_setpoint_deg

Labels: in compare mode the segment's slot names (the controllers: 3 vehicles); otherwise the
row's modes, `depth` or `depth/heading` when they differ (as the live session labels it). The
trail is the recorded path: positions of the last `TRAIL_SECONDS` of the segment, one every
`TRAIL_SAMPLE_DT`.

Reading: never the whole session. A window of `[t - WINDOW_BEFORE_S, t + WINDOW_AFTER_S]` of
one segment is read through `Store.batches` (only the chunks that overlap it), and only the
columns above are kept (~25 of ~100, float64): ~2 MB for 3 plants, whatever the session's
length. A position outside the window reads the window around it. For a session still being
recorded, `refresh()` re-reads the segment list (the timeline grows).
"""

from __future__ import annotations

import math
import threading
from dataclasses import dataclass

import numpy as np

from backend.recording.schema import MODE_BY_CODE
from backend.recording.store import RecordingError, Segment, Store
from backend.view import PlantView, ViewState
from backend.viewer import TRAIL_SAMPLE_DT, TRAIL_SECONDS

WINDOW_BEFORE_S = TRAIL_SECONDS + 1.0
WINDOW_AFTER_S = 10.0
"""The window read around a position, s of sim time (the trail behind it, playing ahead)."""

_POS = ("north_m", "east_m", "depth_m")
_RPY = ("roll_deg", "pitch_deg", "heading_deg")
_JOINTS = tuple(f"joint_{i}_deg" for i in range(1, 5))
_THRUST = tuple(f"thrust_{i}_N" for i in range(1, 5))
_DIST = ("dist_X_N", "dist_Y_N", "dist_Z_N")
_DRAG = ("current_drag_X_N", "current_drag_Y_N", "current_drag_Z_N")
COLUMNS: tuple[str, ...] = (
    "t_s", *_POS, *_RPY, *_JOINTS, *_THRUST, *_DIST, *_DRAG,
    "k_hat_depth_N", "depth_setpoint_m", "heading_setpoint_deg",
)  # fmt: skip
"""The stored columns a scene is made of."""
_COL = {c: i for i, c in enumerate(COLUMNS)}


def quat_xyzw_from_rpy(roll: float, pitch: float, yaw: float) -> tuple[float, float, float, float]:
    """Body-to-NED quaternion (x, y, z, w) of ZYX Euler angles in rad (R = Rz(ψ) Ry(θ) Rx(φ),
    SciPy's intrinsic "ZYX"). SciPy is imported at the first call, not with the server."""
    from scipy.spatial.transform import Rotation

    x, y, z, w = Rotation.from_euler("ZYX", (yaw, pitch, roll)).as_quat()
    return (float(x), float(y), float(z), float(w))


@dataclass(frozen=True, slots=True)
class Part:
    """One segment on the timeline: first stored sim time, span and offset (s)."""

    segment: Segment
    t0: float
    span: float
    offset: float


class Timeline:
    """A session's segments with rows, laid end to end (as `frontend/src/recordings.ts`)."""

    def __init__(self, segments: list[Segment]) -> None:
        self.parts: list[Part] = []
        offset = 0.0
        for seg in sorted(segments, key=lambda s: s.idx):
            if seg.t_first is None or seg.t_last is None or not seg.rows:
                continue
            span = max(0.0, seg.t_last - seg.t_first)
            self.parts.append(Part(seg, seg.t_first, span, offset))
            offset += span
        self.length = offset

    def place(self, position: float) -> tuple[Part, float]:
        """The segment and its sim time at a timeline position (clamped to the timeline)."""
        if not self.parts:
            raise RecordingError(409, "session: nothing recorded yet (no rows)")
        x = min(self.length, max(0.0, float(position)))
        part = self.parts[0]
        for p in self.parts:  # the last part starting at or before x
            if p.offset <= x:
                part = p
        return part, part.t0 + (x - part.offset)


@dataclass
class _Window:
    segment: int
    lo: float  # requested from (sim s)
    t_last: float  # last stored time read
    slots: list[tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]]  # t, values, dm, hm


class RecordedScene:
    """View states of one recorded session at timeline positions. Owns its `Store`
    connection (closed by `close()`); calls are serialised by a lock (the replay viewer's
    thread reads, the route refreshes)."""

    def __init__(self, store: Store, session: str) -> None:
        self._store = store
        self.session = store.resolve(session)
        self._lock = threading.Lock()
        self._window: _Window | None = None
        self.reads = 0
        """Windows read so far (each: the chunks overlapping one window of one segment)."""
        self.timeline = Timeline(store.segments(self.session))
        if not self.timeline.parts:
            raise RecordingError(409, f"session: {self.session} has no recorded rows yet")

    @property
    def length(self) -> float:
        return self.timeline.length

    def refresh(self) -> None:
        """Re-read the segment list (a session being recorded grows)."""
        with self._lock:
            self.timeline = Timeline(self._store.segments(self.session))

    def exists(self) -> bool:
        """Whether the session is still in the store (not deleted meanwhile)."""
        with self._lock:
            row = self._store.db.execute("SELECT 1 FROM sessions WHERE id = ?", (self.session,))
            return row.fetchone() is not None

    def close(self) -> None:
        with self._lock:
            self._window = None
            self._store.close()

    def place(self, position: float) -> tuple[int, float]:
        """(segment index, sim time) at a timeline position."""
        part, t = self.timeline.place(position)
        return part.segment.idx, t

    def view_at(self, position: float) -> ViewState:
        """The scene at a timeline position: every plant's row at or before it, and its trail."""
        with self._lock:
            part, t = self.timeline.place(position)
            seg = part.segment
            win = self._window_for(seg, part.t0, t)
            plants, trails = [], []
            for slot, (ts, vals, dms, hms) in enumerate(win.slots):
                k = int(np.searchsorted(ts, t + 1e-9, "right")) - 1
                if k < 0:
                    k = 0  # t before the first row of this slot: its first row
                dm, hm = MODE_BY_CODE[int(dms[k])], MODE_BY_CODE[int(hms[k])]
                label = seg.plants[slot] if seg.compare else (dm if dm == hm else f"{dm}/{hm}")
                plants.append(plant_from_row(label, vals[k]))
                trails.append(_trail(ts, vals, k))
            return ViewState(float(_tick_at(win, t)), tuple(plants), tuple(trails))

    def _window_for(self, seg: Segment, t0: float, t: float) -> _Window:
        w = self._window
        lo = max(t0, t - WINDOW_BEFORE_S)
        if w is not None and w.segment == seg.idx and w.lo <= lo + 1e-9 and t <= w.t_last + 1e-9:
            return w
        hi = t + WINDOW_AFTER_S
        self.reads += 1
        parts: list[tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]] = []
        for _, batch in self._store.batches(self.session, seg.idx, lo, hi):
            vals = np.column_stack([batch.column(c).to_numpy() for c in COLUMNS])
            codes = [batch.column(c).to_numpy() for c in ("plant", "depth_mode", "heading_mode")]
            parts.append((vals, *codes))
        if not parts:
            raise RecordingError(409, f"session: segment {seg.idx} has no rows near t = {t:.3f}")
        vals = np.concatenate([p[0] for p in parts])
        slot, dm, hm = (np.concatenate([p[i] for p in parts]) for i in (1, 2, 3))
        slots = []
        for k in range(len(seg.plants)):
            m = slot == k
            slots.append((vals[m, 0], vals[m], dm[m], hm[m]))
        t_last = float(vals[:, 0].max())
        self._window = _Window(seg.idx, lo, t_last, slots)
        return self._window


def _tick_at(win: _Window, t: float) -> float:
    """The stored tick time at or before t (the first plant's), the time the scene shows."""
    ts = win.slots[0][0]
    k = max(0, int(np.searchsorted(ts, t + 1e-9, "right")) - 1)
    return float(ts[k])


def plant_from_row(label: str, row: np.ndarray) -> PlantView:
    """One plant's `PlantView` from its stored values (in `COLUMNS` order)."""

    def get(names: tuple[str, ...]) -> list[float]:
        return [float(row[_COL[c]]) for c in names]

    roll, pitch, yaw = (math.radians(a) for a in get(_RPY))
    dist = np.array(get(_DIST)) + np.array(get(_DRAG))
    return PlantView(
        label=label,
        position_ned=tuple(get(_POS)),  # type: ignore[arg-type]
        quaternion_xyzw=quat_xyzw_from_rpy(roll, pitch, yaw),
        joint_angles=tuple(math.radians(a) for a in get(_JOINTS)),  # type: ignore[arg-type]
        thrust=tuple(get(_THRUST)),  # type: ignore[arg-type]
        disturbance_force_body=tuple(dist.tolist()),  # type: ignore[arg-type]
        estimate_force_body=(0.0, 0.0, float(row[_COL["k_hat_depth_N"]])),
        depth_setpoint=float(row[_COL["depth_setpoint_m"]]),
        heading_setpoint_deg=float(row[_COL["heading_setpoint_deg"]]),
    )


def _trail(ts: np.ndarray, vals: np.ndarray, k: int) -> tuple[tuple[float, ...], ...]:
    """(t, n, e, d) of the recorded path up to row k: its last TRAIL_SECONDS, one sample per
    TRAIL_SAMPLE_DT (the first row of each interval), and row k itself."""
    t = ts[k]
    lo = int(np.searchsorted(ts, t - TRAIL_SECONDS - 1e-9, "left"))
    seg_t = ts[lo : k + 1]
    bins = np.floor((seg_t - seg_t[0]) / TRAIL_SAMPLE_DT + 1e-6)
    keep = np.flatnonzero(np.r_[True, np.diff(bins) > 0])
    idx = lo + keep
    if idx[-1] != k:
        idx = np.r_[idx, k]
    pos = vals[idx][:, [_COL["t_s"], _COL["north_m"], _COL["east_m"], _COL["depth_m"]]]
    pos = pos[np.isfinite(pos).all(axis=1)]
    return tuple(tuple(r) for r in pos.tolist())
