"""The web process's Prometheus metrics (`GET /metrics`), in a per-app registry (several apps
can live in one process), and how a physics process's `messages.Report` advances them.

Threads: `observe` runs on the engine's output-receiver thread (one per physics process, every
~25 ms); the websocket gauges and the dropped-frame counter change on the asyncio loop thread
(`backend.fanout`); `/metrics` reads them on the loop. prometheus_client's metrics are
thread-safe. The physics process reports cumulative counts; each is advanced by what it grew
since the last report, and `new_process` starts the counts again for a restarted process (the
Prometheus counters themselves go on).
"""

from __future__ import annotations

from prometheus_client import CollectorRegistry, Counter, Gauge, Histogram

from backend.messages import Report
from backend.timing import LATE_STEP_S, MAX_BEHIND_S

_COUNTED = ("overruns", "late_ticks", "resyncs", "late_frames", "ipc_dropped")


class Metrics:
    """Prometheus metrics in a per-app registry (several apps can live in one process)."""

    def __init__(self) -> None:
        self.registry = r = CollectorRegistry()
        buckets = (2e-5, 4e-5, 6e-5, 8e-5, 1e-4, 1.5e-4, 2e-4, 3e-4, 5e-4, 1e-3, 2e-3, 5e-3, 1e-2)
        self.tick = Histogram(
            "uvms_tick_duration_seconds",
            "work per physics step (a multi-step call's mean)",
            buckets=buckets,
            registry=r,
        )
        self.overruns = Counter("uvms_overruns", "ticks longer than their period", registry=r)
        self.late = Counter(
            "uvms_late_ticks",
            f"physics steps started > {LATE_STEP_S * 1e3:g} ms of wall time after they fell due "
            "(at a time scale; not counted at max speed)",
            registry=r,
        )
        self.resyncs = Counter(
            "uvms_resyncs", f"clock re-anchored (> {MAX_BEHIND_S:g} s behind)", registry=r
        )
        self.clients = Gauge("uvms_clients", "telemetry websocket clients", registry=r)
        self.dropped = Counter("uvms_dropped_frames", "frames dropped for slow clients", registry=r)
        self.sim_time = Gauge("uvms_sim_time_seconds", "session sim time", registry=r)
        self.frames = Counter("uvms_telemetry_frames", "telemetry frames built", registry=r)
        self.ipc_dropped = Counter(
            "uvms_ipc_dropped_messages",
            "frames or views the physics process dropped (the parent fell behind)",
            registry=r,
        )
        self.frame_interval = Histogram(
            "uvms_frame_interval_seconds",
            "wall time between two sim-paced telemetry frames",
            buckets=(0.005, 0.01, 0.015, 0.018, 0.019, 0.02, 0.021, 0.022, 0.025, 0.03, 0.04,
                     0.05, 0.1),
            registry=r,
        )  # fmt: skip
        self.late_frames = Counter(
            "uvms_late_frames", "frames built > 1 frame period after due", registry=r
        )
        self.drift = Gauge(
            "uvms_sim_drift_seconds", "sim time minus scaled wall time since the clock's anchor",
            registry=r,
        )  # fmt: skip
        self.cpu = Gauge("uvms_cpu_percent", "CPU use, % of one core", ["process"], registry=r)
        self.up = Gauge(
            "uvms_physics_up", "1 while the physics process runs and reports, else 0", registry=r
        )
        self.restarts = Counter(
            "uvms_physics_restarts", "physics process restarts by the supervisor", registry=r
        )
        self._counted = dict.fromkeys(_COUNTED, 0)  # the physics process's counts so far

    def new_process(self) -> None:
        """A new physics process counts from 0."""
        self._counted = dict.fromkeys(_COUNTED, 0)

    def observe(self, msg: Report, cpu_web_pct: float) -> None:
        """A report's tick durations and frame intervals into the histograms, its gauges,
        and the counters advanced by what the physics process's counts grew."""
        health = msg.health
        for d in msg.tick_durations:
            self.tick.observe(d)
        for d in msg.frame_intervals:
            self.frame_interval.observe(d)
        self.drift.set(health.drift_ms * 1e-3)
        self.cpu.labels("physics").set(health.cpu_physics_pct)
        self.cpu.labels("web").set(cpu_web_pct)
        c = self._counted
        for key, counter, value in (
            ("overruns", self.overruns, health.overruns),
            ("late_ticks", self.late, health.late_ticks),
            ("resyncs", self.resyncs, health.resyncs),
            ("late_frames", self.late_frames, health.late_frames),
            ("ipc_dropped", self.ipc_dropped, msg.ipc_dropped),
        ):
            if value > c[key]:
                counter.inc(value - c[key])
                c[key] = value
