"""The console's campaigns (backend/campaigns.py, backend/routes/campaigns.py): a shipped
campaign started over REST runs in a process of its own on Dask and finishes with its summary
and figures while the live session keeps running; stop; the directory's campaigns listed with
their status; every refusal in the one error body; no path leaves the campaigns directory.

Tiny campaigns only: paper-claims with one seed (2 reduced-model runs) and pool with one seed,
stopped before it finishes. Waits poll with generous limits; nothing asserts wall-clock time.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import time

import pytest
from fastapi.testclient import TestClient

from backend.app import create_app
from backend.campaigns import CampaignService, CampaignSettings
from backend.session import CommandError
from backend.settings import Settings
from sim.campaign.progress import ProgressFile, read_progress
from sim.campaign.spec import CAMPAIGN_DIR

WAIT_S = 600.0  # a limit for a loaded 2-core machine, not a speed claim


@pytest.fixture(scope="module")
def camp_dir(tmp_path_factory):
    return tmp_path_factory.mktemp("campaigns")


@pytest.fixture(scope="module")
def live(camp_dir):
    """The console, running (the live session advances), campaigns in a temporary folder."""
    app = create_app(Settings(viewer_port=0))
    app.state.campaigns = CampaignService(CampaignSettings(dir=camp_dir, workers=1))
    with TestClient(app) as c:
        yield c
        app.state.campaigns.shutdown(timeout=30.0)


def wait_for(what, fn, limit=WAIT_S, every=0.5):
    end = time.monotonic() + limit
    while time.monotonic() < end:
        v = fn()
        if v:
            return v
        time.sleep(every)
    raise AssertionError(f"gave up waiting for {what}")


def error_of(r, status, code, *words):
    assert r.status_code == status, r.text
    body = r.json()
    assert body["ok"] is False and body["error"] == code, body
    for w in words:
        assert w in body["message"], body["message"]
    return body


def test_shipped_campaigns_are_the_packaged_files(live):
    body = live.get("/api/campaigns/shipped").json()
    assert [c["name"] for c in body["campaigns"]] == sorted(
        p.stem for p in CAMPAIGN_DIR.glob("*.toml")
    )
    pc = next(c for c in body["campaigns"] if c["name"] == "paper-claims")
    assert pc["seeds"] == 200 and pc["controllers"] == ["asmc", "ndo-asmc"]
    assert body["workers"] == 1


def test_a_campaign_runs_apart_and_the_live_session_keeps_running(live, camp_dir):
    engine = live.app.state.engine
    physics_pid = engine.pid
    r = live.post("/api/campaigns", json={"name": "paper-claims", "seeds": 1, "id": "quick"})
    assert r.status_code == 200, r.text
    started = r.json()
    assert started["status"] == "running" and started["planned"] == 2
    assert started["campaign"] == "paper-claims"

    listed = live.get("/api/campaigns").json()
    assert listed["dir"] == str(camp_dir.resolve())
    assert [c["id"] for c in listed["campaigns"]] == ["quick"]

    # while it runs: its own process, and the live session advances in sim time
    prog = wait_for("progress.json", lambda: read_progress(camp_dir / "quick"))
    assert prog["pid"] not in (os.getpid(), physics_pid)
    times = [live.get("/api/state").json()["sim_time"]]

    def finished():
        times.append(live.get("/api/state").json()["sim_time"])
        assert engine.alive and engine.pid == physics_pid
        info = live.get("/api/campaigns/quick").json()
        assert info["status"] in ("running", "finished"), info
        return info if info["status"] == "finished" else None

    info = wait_for("the campaign to finish", finished)
    assert times == sorted(times) and times[-1] > times[0]
    health = live.get("/healthz").json()
    assert health["status"] == "ok" and health["running"] is True
    assert engine.alive and engine.pid == physics_pid

    assert info["done"] == 2 and info["failed"] == 0 and info["planned"] == 2
    assert info["started"] and info["finished"] and info["reason"] is None
    summary = info["summary"]
    assert summary["campaign"] == "paper-claims" and summary["runs"]["ok"] == 2
    assert {g["controller"] for g in summary["groups"]} == {"asmc", "ndo-asmc"}
    window = summary["groups"][0]["metrics"]["max_abs_depth_error_window_m"]
    assert window["n"] == 1 and window["mean"] == window["median"] > 0
    claims = {c["claim"]: c for c in summary["claims"]}
    assert claims["ndo_window_error_at_most_third_of_asmc"]["n"] == 1
    assert 0.0 <= claims["ndo_window_error_at_most_third_of_asmc"]["fraction"] <= 1.0
    assert "paper-claims.png" in info["figures"]
    png = live.get("/api/campaigns/quick/figures/paper-claims.png")
    assert png.status_code == 200 and png.headers["content-type"] == "image/png"
    assert png.content[:8] == b"\x89PNG\r\n\x1a\n"
    assert png.content == (camp_dir / "quick" / "figures" / "paper-claims.png").read_bytes()
    # what the detail gives is what the campaign wrote
    on_disk = json.loads((camp_dir / "quick" / "summary.json").read_text())
    assert summary["claims"][0]["fraction"] == on_disk["claims"][0]["fraction"]


def test_start_refusals_use_the_one_error_body(live, camp_dir):
    post = lambda body: live.post("/api/campaigns", json=body)  # noqa: E731
    error_of(post({"name": "no-such"}), 422, "validation_error", "name", "paper-claims")
    error_of(post({"name": "pool", "seeds": 0}), 422, "validation_error", "seeds")
    error_of(post({"name": "pool", "seeds": 100_001}), 422, "validation_error", "seeds")
    error_of(post({"name": "pool", "id": "../escape"}), 422, "validation_error", "id")
    error_of(post({"name": "pool", "id": "a/b"}), 422, "validation_error", "id")
    error_of(post({"name": "pool", "id": "shipped"}), 422, "validation_error", "id", "reserved")
    error_of(post({"name": "pool", "workers": 8}), 422, "validation_error", "workers")
    error_of(post({}), 422, "validation_error", "name")
    r = live.post("/api/campaigns", content=b"{nope", headers={"content-type": "application/json"})
    error_of(r, 400, "malformed_json")
    # a directory holding another campaign is not mixed with this one
    other = camp_dir / "taken"
    other.mkdir()
    (other / "campaign.json").write_text(json.dumps({"campaign": "x", "campaign_id": "abc"}))
    error_of(post({"name": "pool", "seeds": 1, "id": "taken"}), 409, "conflict", "taken")
    assert not (camp_dir / "escape").exists() and not (camp_dir.parent / "escape").exists()


def test_a_campaign_too_large_for_the_role_is_refused_without_planning_it(
    live, camp_dir, monkeypatch
):
    """Issue 17.10: 100,000 seeds of `pool` are 600,000 runs; the web process counts them
    (it never builds the plan: that is the campaign process's) and refuses beyond the role's
    cap, at once."""
    import backend.campaigns as campaigns
    import sim.campaign.plan as plan

    def no_plan(*_a, **_k):
        raise AssertionError("the web process built a campaign's plan")

    monkeypatch.setattr(plan, "build_plan", no_plan)
    monkeypatch.setattr(campaigns, "build_plan", no_plan, raising=False)
    assert plan.plan_size(*campaigns.load_campaign("pool")[:1], seeds=100_000) == 600_000
    pilot = {"Authorization": f"Bearer {live.app.state.tokens.by_role['pilot']}"}
    body = {"name": "pool", "seeds": 100_000, "id": "too-big"}
    error_of(live.post("/api/campaigns", json=body, headers=pilot), 403, "forbidden",
             "600000 runs", "a pilot may start at most 20000")  # fmt: skip
    error_of(live.post("/api/campaigns", json=body), 403, "forbidden",
             "600000 runs", "an admin may start at most 200000")  # fmt: skip
    assert not (camp_dir / "too-big").exists()


def test_unknown_ids_and_figures_and_no_path_traversal(live, camp_dir):
    (camp_dir / "secret.png").write_bytes(b"\x89PNG not a figure")
    error_of(live.get("/api/campaigns/nope"), 404, "not_found", "nope")
    error_of(live.get("/api/campaigns/nope/figures/a.png"), 404, "not_found")
    error_of(live.post("/api/campaigns/nope/stop"), 404, "not_found")
    error_of(live.get("/api/campaigns/-bad"), 422, "validation_error", "id")
    error_of(live.get("/api/campaigns/quick/figures/missing.png"), 404, "not_found", "missing")
    error_of(live.get("/api/campaigns/quick/figures/summary.json"), 422, "validation_error", "name")
    error_of(live.get("/api/campaigns/quick/figures/..png"), 422, "validation_error", "name")
    for path in (
        "/api/campaigns/quick/figures/..%2F..%2Fsecret.png",
        "/api/campaigns/quick/figures/%2e%2e%2f%2e%2e%2fsecret.png",
        "/api/campaigns/..%2Fquick/figures/paper-claims.png",
        "/api/campaigns/quick/figures/..%5C..%5Csecret.png",
    ):
        r = live.get(path)
        assert r.status_code in (404, 422), (path, r.status_code)
        assert r.json()["ok"] is False and b"not a figure" not in r.content


def test_stop_a_running_campaign_and_the_cap(live, camp_dir):
    # 48 runs of 120 s on one worker, minutes of work: it cannot finish before the stop below
    # however fast the plant (a stop lost on its way, the bug execute.request_stop mends, let
    # a campaign of 6 finish in the 30 s before the force)
    r = live.post("/api/campaigns", json={"name": "pool", "seeds": 8, "id": "long"})
    assert r.status_code == 200, r.text
    assert r.json()["planned"] == 48
    wait_for(
        "it to run", lambda: (read_progress(camp_dir / "long") or {}).get("state") == "running"
    )
    error_of(live.post("/api/campaigns", json={"name": "pool", "seeds": 1, "id": "long"}),
             409, "conflict", "long", "already running")  # fmt: skip
    error_of(live.post("/api/campaigns", json={"name": "paper-claims", "id": "second"}),
             409, "conflict", "at most 1")  # fmt: skip
    assert not (camp_dir / "second").exists()
    r = live.post("/api/campaigns/long/stop")
    assert r.status_code == 200 and r.json()["stopping"] is True
    info = wait_for("it to stop", lambda: (i := live.get("/api/campaigns/long").json())["status"]
                    != "running" and i)  # fmt: skip
    assert info["status"] == "stopped" and info["planned"] == 48 and info["done"] < 48
    assert info["summary"] is None and info["finished"]
    assert (camp_dir / "long" / "runs.parquet").exists()  # what finished is kept
    error_of(live.post("/api/campaigns/long/stop"), 409, "conflict", "not running")
    statuses = {c["id"]: c["status"] for c in live.get("/api/campaigns").json()["campaigns"]}
    assert statuses == {"quick": "finished", "long": "stopped", "taken": "stopped"}


def test_status_of_a_directory_follows_its_process(tmp_path):
    service = CampaignService(CampaignSettings(dir=tmp_path))
    # a campaign whose process died without a word: failed, with its log's last line
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    d = tmp_path / "crashed"
    d.mkdir()
    ProgressFile(d, "pool", "abc", 6).update(done=1)
    doc = json.loads((d / "progress.json").read_text())
    (d / "progress.json").write_text(json.dumps({**doc, "pid": dead.pid}))
    (d / "campaign.log").write_text("[###...] 1/6\nMemoryError: out of memory\n")
    info = service.info("crashed")
    assert info.status == "failed" and "out of memory" in info.reason and info.done == 1
    # a finished campaign from the CLI before progress.json: finished, from its summary (a
    # metric no run computed is NaN in summary.json and null here)
    d2 = tmp_path / "old"
    (d2 / "figures").mkdir(parents=True)
    (d2 / "figures" / "a.png").write_bytes(b"\x89PNG")
    (d2 / "figures" / "notes.txt").write_text("not a figure")
    (d2 / "campaign.json").write_text(json.dumps({"campaign": "pool", "campaign_id": "abc"}))
    nan = {"n": 0, "missing": 2, "mean": float("nan"), "median": float("nan"), "p5": float("nan"),
           "p95": float("nan"), "ci95": [float("nan"), float("nan")]}  # fmt: skip
    group = {"scenario": "pool-depth", "grid": 0, "point": {}, "controller": "pid", "n": 0,
             "metrics": {"m": nan}}  # fmt: skip
    summary = {"campaign": "pool", "campaign_id": "abc", "description": "", "failures": [],
               "runs": {"planned": 2, "done": 2, "ok": 0, "failed": 2}, "comparisons": [],
               "claims": [], "groups": [group]}  # fmt: skip
    (d2 / "summary.json").write_text(json.dumps(summary))
    old = service.detail("old")
    assert old.status == "finished" and old.done == 2 and old.failed == 2
    assert old.summary.groups[0].metrics["m"].mean is None and old.figures == ["a.png"]
    assert json.loads(old.model_dump_json())["summary"]["groups"][0]["metrics"]["m"]["ci95"] == [
        None,
        None,
    ]
    # a figures folder linked to somewhere outside the campaigns folder is not served
    outside = tmp_path.parent / f"{tmp_path.name}-outside"
    outside.mkdir()
    (outside / "a.png").write_bytes(b"\x89PNG")
    d4 = tmp_path / "linked"
    d4.mkdir()
    (d4 / "campaign.json").write_text(json.dumps({"campaign": "pool", "campaign_id": "abc"}))
    (d4 / "figures").symlink_to(outside, target_is_directory=True)
    assert service.figure("old", "a.png") == (d2 / "figures" / "a.png").resolve()
    with pytest.raises(CommandError) as err:
        service.figure("linked", "a.png")
    assert err.value.status == 404
    (d4 / "figures").unlink()
    shutil.rmtree(d4)
    # the campaign's own record of a stop or a failure
    for state in ("stopped", "failed"):
        d3 = tmp_path / state
        d3.mkdir()
        ProgressFile(d3, "pool", "abc", 6).update(state=state, reason="boom")
        assert service.info(state).status == state
    assert service.info("failed").reason == "boom" and service.info("stopped").reason is None
    assert [c.id for c in service.list().campaigns] == ["crashed", "failed", "old", "stopped"]


def test_progress_file_rejects_unknown_fields_and_states(tmp_path):
    p = ProgressFile(tmp_path, "pool", "abc", 3)
    with pytest.raises(KeyError):
        p.update(dne=1)
    with pytest.raises(ValueError):
        p.update(state="paused")
    p.update(done=2)
    assert read_progress(tmp_path)["done"] == 2 and read_progress(tmp_path)["finished"] is None
    p.update(state="finished")
    assert read_progress(tmp_path)["finished"] is not None
    (tmp_path / "progress.json").write_text("{half")
    assert read_progress(tmp_path) is None


def test_campaign_settings_from_env():
    s = CampaignSettings.from_env({"UVMS_CAMPAIGNS_DIR": "/x", "UVMS_CAMPAIGN_WORKERS": "2"})
    assert str(s.dir) == "/x" and s.workers == 2 and s.nice == 10
    assert CampaignSettings.from_env({}).workers == 1
    with pytest.raises(ValueError, match="UVMS_CAMPAIGN_WORKERS"):
        CampaignSettings.from_env({"UVMS_CAMPAIGN_WORKERS": "0"})


def test_run_campaign_records_a_failure_and_a_stop_in_progress_json(tmp_path, monkeypatch):
    import sim.campaign.execute as execute
    from sim.campaign.plan import build_plan
    from sim.campaign.spec import load_campaign

    plan = build_plan(*load_campaign("paper-claims"), seeds=1)

    def boom(task, report=None):
        raise RuntimeError("worker exploded")

    monkeypatch.setattr(execute, "run_task", boom)
    with pytest.raises(RuntimeError):
        execute.run_campaign(plan, tmp_path / "f", serial=True, progress=None, figures=False)
    prog = read_progress(tmp_path / "f")
    assert prog["state"] == "failed" and "worker exploded" in prog["reason"]
    assert prog["planned"] == 2 and prog["done"] == 0 and prog["finished"]

    def interrupt(task, report=None):
        raise KeyboardInterrupt

    monkeypatch.setattr(execute, "run_task", interrupt)
    out = execute.run_campaign(plan, tmp_path / "s", serial=True, progress=None, figures=False)
    prog = read_progress(tmp_path / "s")
    assert out.interrupted and prog["state"] == "stopped" and prog["reason"] is None
