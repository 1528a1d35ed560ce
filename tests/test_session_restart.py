"""Session restarts (compare on/off, reset) never replay an ended disturbance; loss-of-control
alerts per plant and their thresholds through the session and REST."""

from __future__ import annotations

import pytest

from backend.commands import AlertsBody
from backend.session import Session
from sim.uvms.disturbance_specs import PulseSpec


def _pulse(**kw) -> PulseSpec:
    return PulseSpec(kind="pulse", axis="Z", magnitude=40.0, duration=1.0, **kw)


def _run(s: Session, seconds: float) -> None:
    for _ in range(round(seconds * 1000)):
        s.step()


def _ids(s: Session, sim) -> set[str]:
    return {d.id for d in sim.disturbances} - {d.id for d in s.scenario.disturbances}


def _window(sim, id_: str) -> tuple[float, float]:
    d = next(d for d in sim.disturbances if d.id == id_)
    return d.t_on, d.t_off


def test_compare_and_back_do_not_replay_an_ended_disturbance():
    """Compare goes on from the current state (issue 23.5): sim time continues, so a
    disturbance that has ended stays behind its window and a pending one keeps its start."""
    s = Session("kick")
    s.add_disturbance(_pulse(id="short"))
    s.add_disturbance(_pulse(id="later", t_on=5.0))
    _run(s, 1.5)  # "short" has ended, "later" is pending (3.5 s to go)
    s.set_compare(True)
    assert s.t == pytest.approx(1.5)
    for _, sim in s.plants:
        assert sim.t == pytest.approx(1.5)
        assert _window(sim, "short")[1] <= sim.t  # ended: it cannot act again
        assert _window(sim, "later") == pytest.approx((5.0, 6.0))
    s.set_compare(False)
    assert s.t == pytest.approx(1.5)
    assert _window(s.sim, "short")[1] <= s.t and _window(s.sim, "later")[0] == 5.0


def test_an_active_disturbance_goes_on_for_its_remaining_time_only():
    s = Session("kick")
    s.add_disturbance(PulseSpec(kind="pulse", axis="Z", magnitude=40.0, duration=2.0, id="p"))
    _run(s, 1.5)
    s.set_compare(True)
    for _, sim in s.plants:  # the same window in every plant: 0.5 s of it left
        assert _window(sim, "p") == pytest.approx((0.0, 2.0))
    _run(s, 0.6)
    s.set_compare(False)  # ended in the compare run: behind us
    assert s.t == pytest.approx(2.1) and _window(s.sim, "p")[1] <= s.t


def test_reset_replays_nothing_the_operator_added():
    s = Session("kick")
    s.add_disturbance(_pulse(id="short"))
    _run(s, 1.2)
    s.reset()
    assert _ids(s, s.sim) == set() and s.t == 0.0


def test_alert_thresholds_per_plant_and_kept_across_compare():
    s = Session("kick")
    assert s.alerts()["thresholds"]["depth_error_m"] == 0.5  # scenario default
    out = s.set_alerts(AlertsBody(depth_error_m=0.02, raise_after_s=0.0))
    assert out["thresholds"]["depth_error_m"] == 0.02 and out["thresholds"]["pitch_deg"] == 30
    s.set_compare(True)
    assert all(sim.monitor.thresholds.depth_error_m == 0.02 for _, sim in s.plants)
    s.add_disturbance(PulseSpec(kind="pulse", axis="Z", magnitude=80.0, duration=1.0, id="k"))
    _run(s, 1.5)
    active = s.alerts()["active"]
    assert set(active) == {"pid", "asmc", "ndo-asmc"}
    assert all("depth" in a for a in active.values())
    assert s.state()["alerts"] == active


@pytest.mark.parametrize(
    "body", [{"depth_error_m": -1}, {"clear_fraction": 1.5}, {"nope": 1}, {"pitch_deg": "x"}]
)
def test_bad_alert_thresholds_are_refused(body):
    with pytest.raises(ValueError):
        AlertsBody.model_validate(body)


def test_alerts_over_rest():
    from fastapi.testclient import TestClient

    from backend.app import create_app
    from backend.settings import Settings

    with TestClient(create_app(Settings(viewer_port=0, start_paused=True))) as c:
        got = c.get("/api/alerts").json()
        assert got["thresholds"]["heading_error_deg"] == 15.0 and "active" in got
        r = c.put("/api/alerts", json={"heading_error_deg": 5.0})
        assert r.status_code == 200, r.text
        assert c.get("/api/alerts").json()["thresholds"]["heading_error_deg"] == 5.0
        bad = c.put("/api/alerts", json={"heading_error_deg": 0})
        assert bad.status_code == 422 and "heading_error_deg" in bad.text
        assert "alerts" in c.get("/api/state").json()
