"""A gains file from `uvms tune` applied on a real console (`uvms serve` in a child process):
one gains command like any other (the pilot's lease, the event log, the recording), and the
controller runs on the file's gains."""

from __future__ import annotations

import json
import time

import pandas as pd
import pytest
from test_client import start_server, stop_server

from sim.tune.report import write_report
from sim.tune.study import StudySpec, run_study


@pytest.fixture(scope="module")
def knee_file(tmp_path_factory):
    out = tmp_path_factory.mktemp("tune-pool")
    short = {"simulation.duration": 1.5, "simulation.settle_time": 0.5}
    spec = StudySpec("pool-depth", "ndo-asmc", trials=2, seeds=1, batch=2, overrides=short)
    run_study(spec, out, workers=0, progress=None)
    write_report(out, fresh=0, workers=0)
    return out / "gains" / "ndo-asmc-knee.json"


def test_applied_gains_reach_the_controller_and_the_recording(knee_file, tmp_path):
    doc = json.loads(knee_file.read_text())
    assert doc["channel"] == "depth" and doc["kind"] == "uvms" and "f2" in doc["gains"]
    proc, c, _ = start_server(tmp_path)
    try:
        before = c.controllers()["channels"]["depth"]["gains"]
        assert before["k1"] != doc["gains"]["k1"]
        c.start()
        ack = c.set_gains(doc["channel"], **doc["gains"])
        assert ack["ok"]
        now = c.controllers()["channels"]["depth"]["gains"]
        for k, v in doc["gains"].items():
            assert now[k] == pytest.approx(v, rel=1e-12), k
        assert now["tau_max"] == before["tau_max"]  # what the file does not name is kept
        logged = [e for e in c.events()["events"] if e.get("command") == "gains"]
        assert logged and logged[-1]["ok"] and logged[-1]["params"]["channel"] == "depth"
        assert logged[-1]["params"]["k1"] == pytest.approx(doc["gains"]["k1"])
        for _ in range(50):  # rows and events reach disk within a flush
            ev = pd.read_csv(c.export("latest", "events", tmp_path / "live.events.csv"))
            events = " ".join(ev["kind"] + ": " + ev["summary"])
            if "gains" in events:
                break
            time.sleep(0.2)
        assert f'"k1":{doc["gains"]["k1"]}' in events.replace(" ", "")
    finally:
        stop_server(proc)


def test_the_campaigns_view_routes_show_the_fronts_and_a_point_applies(knee_file, tmp_path):
    """GET /api/tunings... gives each front from the run's files; a point's gains file sent as
    the gains command reaches the controller and the event log (issue 21)."""
    from fastapi.testclient import TestClient

    from backend.app import create_app
    from backend.campaigns import CampaignService, CampaignSettings
    from backend.settings import Settings

    out = knee_file.parent.parent
    summary = json.loads((out / "summary.json").read_text())
    app = create_app(Settings(viewer_port=0, start_paused=True))
    app.state.campaigns = CampaignService(CampaignSettings(dir=tmp_path, tunings=out.parent))
    with TestClient(app) as c:
        listed = c.get("/api/tunings").json()["tunings"]
        assert {"id": out.name, "controllers": ["ndo-asmc"]} in listed
        d = c.get(f"/api/tunings/{out.name}").json()
        (front,) = d["fronts"]
        e, f = summary["controllers"]["ndo-asmc"]["objectives"]
        assert front["objectives"] == [e, f] and front["channel"] == "depth"
        want = summary["controllers"]["ndo-asmc"]["front"]
        assert [(p["trial"], p["error"], p["effort"]) for p in front["front"]] == [
            (p["trial"], p[e], p[f]) for p in want
        ]
        knee = [p for p in front["front"] if p["knee"]]
        assert (
            len(knee) == 1
            and knee[0]["trial"] == summary["controllers"]["ndo-asmc"]["knee"]["trial"]
        )
        point = front["front"][0]
        doc = c.get(f"/api/tunings/{out.name}/gains/{point['gains_file']}").json()
        on_disk = json.loads((out / "gains" / point["gains_file"]).read_text())
        assert doc == on_disk
        assert c.get(f"/api/tunings/{out.name}/gains/..%2Fsummary.json").status_code in (404, 422)
        assert c.get("/api/tunings/none-such").status_code == 404
        # apply: the gains command, as the page sends it
        r = c.put(f"/api/controllers/{doc['channel']}/gains", json=doc["gains"])
        assert r.status_code == 200, r.text
        now = c.get("/api/controllers").json()["channels"]["depth"]["gains"]
        for k, v in doc["gains"].items():
            assert now[k] == pytest.approx(v, rel=1e-12), k
        last = [e for e in c.get("/api/events").json()["events"] if e["command"] == "gains"][-1]
        assert last["ok"] and last["params"]["k1"] == pytest.approx(doc["gains"]["k1"])
