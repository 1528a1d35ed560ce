"""`/api/policy` and `/api/tunings` as a hostile client (or a bad file on the server) would use
them: every case a 4xx with one line, never a 500, the loop and the process alive.

Who may call them (a viewer's token 403, no lease 409) is tests/test_route_access.py's table;
a policy that hangs is tests/test_policy_hang.py's."""

from __future__ import annotations

import json
import zipfile

import pytest

from backend.session import CommandError, Session
from backend.tunings import TuningService
from sim.envs import pilot
from sim.envs.pilot import PolicyError, PolicySpec, check_model

NDO = "sim.envs.policies:NdoAsmc"


def _one_line_4xx(r, status: int | tuple[int, ...]) -> str:
    statuses = (status,) if isinstance(status, int) else status
    assert r.status_code in statuses, (r.status_code, r.text)
    message = r.json()["message"]
    assert message and "\n" not in message
    return message


def _model_zip(path, data: bytes, extra: dict[str, bytes] | None = None) -> None:
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("data", data)
        for name, blob in (extra or {}).items():
            z.writestr(name, blob)


# a tuning run as `uvms tune` writes it (the fields backend/tunings.py reads)
SUMMARY = {
    "controllers": {
        "pid": {
            "objectives": ["depth_error_rms_m", "thrust_variation_N"], "knee": {"trial": 0},
            "front": [{"trial": 0, "depth_error_rms_m": 0.02, "thrust_variation_N": 0.5}],
            "scenario": "pool-depth", "channel": "depth", "trials": 4, "failed": 0,
            "feasible": 4, "seeds": [1, 2],
        }
    }
}  # fmt: skip
GAINS = {
    "scenario": "pool-depth", "kind": "uvms", "controller": "pid", "channel": "depth",
    "trial": 0, "role": "knee", "objectives": {"depth_error_rms_m": 0.02},
    "gains": {"pid_omega": 1.2},
}  # fmt: skip


def _tuning(root, name: str, summary: object = SUMMARY, gains: object = GAINS) -> None:
    run = root / name
    (run / "gains").mkdir(parents=True)
    (run / "summary.json").write_text(
        summary if isinstance(summary, str) else json.dumps(summary), "utf-8"
    )
    (run / "pid.json").write_text("{}", "utf-8")
    (run / "gains" / "pid-t0.json").write_text(
        gains if isinstance(gains, str) else json.dumps(gains), "utf-8"
    )


@pytest.fixture(scope="module")
def hostile(tmp_path_factory):
    """A paused console whose policy directory and tunings directory hold hostile files."""
    from fastapi.testclient import TestClient

    from backend.app import create_app
    from backend.campaigns import CampaignService, CampaignSettings
    from backend.settings import PolicySettings, Settings

    base = tmp_path_factory.mktemp("hostile")
    models, outside, tunings = base / "policies", base / "outside", base / "tunings"
    for d in (models, outside, tunings):
        d.mkdir()
    (models / "junk.zip").write_bytes(b"not a zip")
    (outside / "secret.zip").write_bytes(b"outside the policy directory")
    (models / "out.zip").symlink_to(outside / "secret.zip")
    big = zipfile.ZipFile(models / "big-data.zip", "w", zipfile.ZIP_DEFLATED)
    with big, big.open("data", "w") as f:  # a 100 MB JSON document: spaces around {}
        f.write(b"{")
        block = b" " * 1_000_000
        for _ in range(100):
            f.write(block)
        f.write(b"}")
    _tuning(tunings, "good")
    _tuning(tunings, "no-objectives", {"controllers": {"pid": {"front": []}}})
    _tuning(tunings, "list-summary", "[1, 2, 3]")
    _tuning(tunings, "not-json", "{ this is not json")
    _tuning(tunings, "odd-names", {"controllers": {"../../etc/passwd": {}, "a\u0000b": {}}})
    _tuning(tunings, "bad-gains", gains={"gains": "not a mapping"})
    _tuning(tunings, "gains-not-json", gains="{{{")
    _tuning(outside, "elsewhere")
    (tunings / "linked").symlink_to(outside / "elsewhere")
    (outside / "secret.png").write_bytes(b"\x89PNG secret")
    (tunings / "good" / "fronts.png").symlink_to(outside / "secret.png")

    app = create_app(Settings(viewer_port=0, start_paused=True))
    app.state.policy_settings = PolicySettings(
        dir=models, modules=("sim.envs.policies", "policy_fixtures", "policy_broken")
    )
    app.state.campaigns = CampaignService(CampaignSettings(dir=base / "campaigns", tunings=tunings))
    with TestClient(app) as c:
        yield c, base


# /api/policy ------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("source", "status"),
    [
        ("../x.zip", 422),  # no "/" in a source
        ("/etc/passwd.zip", 422),
        ("..zip", 404),  # a name in the directory that is not there
        ("..", 422),  # neither module:callable nor a model file
        ("\u00e9t\u00e9.zip", 422),
        ("x" * 10_000 + ".zip", 422),
        ("a\u0000b.zip", 422),
        ("policy_fixtures:..", 422),  # not a callable
        ("os.path:join", 422),  # not an allowed module
        ("policy_fixturesx:RaisesLater", 422),  # a prefix of one is not one
    ],
)
def test_hostile_policy_names_are_4xx_with_one_line(hostile, source, status):
    c, _ = hostile
    _one_line_4xx(c.put("/api/policy", json={"source": source}), status)
    assert c.get("/api/state").json()["policy"] is None


def test_a_link_out_of_the_policy_directory_is_refused(hostile):
    c, _ = hostile
    message = _one_line_4xx(c.put("/api/policy", json={"source": "out.zip"}), 422)
    assert "links out of UVMS_POLICY_DIR" in message


@pytest.mark.parametrize(
    ("source", "says"),
    [("junk.zip", "not a Stable-Baselines3 model"), ("big-data.zip", "more than the 8 MB")],
)
def test_a_bad_model_file_is_a_422(hostile, source, says):
    c, _ = hostile
    assert says in _one_line_4xx(c.put("/api/policy", json={"source": source}), 422)


def test_a_policy_module_that_raises_on_import_is_a_422_with_one_line(hostile):
    c, _ = hostile
    r = c.put("/api/policy", json={"source": "policy_broken:anything"})
    message = _one_line_4xx(r, 422)
    assert "RuntimeError" in message and "broken" in message
    assert c.post("/api/step", json={"steps": 10}).status_code == 200


def test_a_zip_bomb_is_refused_before_it_is_unpacked(tmp_path, monkeypatch):
    """A 4 MB member that deflates to 4 kB: refused from the sizes the archive declares
    (zipfile never unpacks beyond them); the limit is lowered so the bomb stays small."""
    monkeypatch.setattr(pilot, "MODEL_MAX_UNPACKED", 1_000_000)
    bomb = tmp_path / "bomb.zip"
    _model_zip(bomb, b"{}", {"policy.pth": bytes(4_000_000)})
    assert bomb.stat().st_size < 20_000
    with pytest.raises(PolicyError, match="unpacks to 4 MB, more than the 1 MB"):
        check_model(PolicySpec(str(bomb)))


def test_a_deeply_nested_data_json_is_a_policy_error(tmp_path):
    deep = tmp_path / "deep.zip"
    _model_zip(deep, b"[" * 200_000 + b"]" * 200_000)
    with pytest.raises(PolicyError, match="not a Stable-Baselines3 model"):
        check_model(PolicySpec(str(deep)))


def test_loading_during_compare_is_a_409(hostile):
    c, _ = hostile
    assert c.put("/api/compare", json={"enabled": True}).status_code == 200
    try:
        _one_line_4xx(c.put("/api/policy", json={"source": NDO}), 409)
        _one_line_4xx(c.delete("/api/policy"), 409)
    finally:
        assert c.put("/api/compare", json={"enabled": False}).status_code == 200


def test_fifty_loads_and_unloads_while_stepping_leave_a_working_session(hostile):
    c, _ = hostile
    t0 = c.get("/api/state").json()["sim_time"]
    seen = set()
    for _ in range(50):
        seen.add(c.put("/api/policy", json={"source": NDO}).status_code)
        seen.add(c.post("/api/step", json={"steps": 20}).status_code)
        seen.add(c.delete("/api/policy").status_code)
    assert seen <= {200, 429}, seen  # the command budget may refuse some; nothing else
    state = c.get("/api/state").json()
    assert state["sim_time"] > t0 and state["policy"] is None
    assert c.put("/api/policy", json={"source": NDO}).status_code in (200, 429)
    c.delete("/api/policy")


def test_a_session_refuses_a_policy_raising_on_import_with_a_422():
    s = Session("pool-depth")
    with pytest.raises(CommandError) as err:
        s.load_policy("policy_broken:anything", "PPO", False, "channels")
    assert err.value.status == 422 and "\n" not in err.value.message


# /api/tunings -----------------------------------------------------------------------------


def test_the_tunings_list_skips_corrupt_and_linked_runs(hostile):
    c, _ = hostile
    r = c.get("/api/tunings")
    assert r.status_code == 200, r.text
    ids = {t["id"] for t in r.json()["tunings"]}
    assert {"good", "no-objectives", "bad-gains", "gains-not-json"} <= ids
    assert not ids & {"list-summary", "not-json", "odd-names", "linked"}


@pytest.mark.parametrize(
    ("path", "status"),
    [
        ("/api/tunings/no-objectives", 422),
        ("/api/tunings/list-summary", 404),
        ("/api/tunings/not-json", 404),
        ("/api/tunings/odd-names", 404),
        ("/api/tunings/linked", 404),  # a link out of the tunings directory
        ("/api/tunings/%2E%2E", 422),
        ("/api/tunings/..%2F..%2Fetc", (404, 422)),
        ("/api/tunings/\u00e9t\u00e9", 422),
        ("/api/tunings/" + "x" * 10_000, 422),
        ("/api/tunings/good/gains/..%2Fsummary.json", (404, 422)),
        ("/api/tunings/good/gains/pid-t0.json%00", 422),
        ("/api/tunings/bad-gains/gains/pid-t0.json", 422),
        ("/api/tunings/gains-not-json/gains/pid-t0.json", 404),
        ("/api/tunings/good/figure", 404),  # fronts.png links out of the run
    ],
)
def test_hostile_tuning_requests_are_4xx_with_one_line(hostile, path, status):
    c, _ = hostile
    _one_line_4xx(c.get(path), status)


def test_a_good_tuning_run_still_reads(hostile):
    c, _ = hostile
    d = c.get("/api/tunings/good").json()
    assert d["fronts"][0]["front"][0]["gains_file"] == "pid-t0.json" and d["figure"] is False
    assert c.get("/api/tunings/good/gains/pid-t0.json").json()["gains"] == {"pid_omega": 1.2}


def test_the_tuning_service_never_raises_but_command_errors(hostile):
    _, base = hostile
    service = TuningService(base / "tunings")
    service.list()
    for tid in ("no-objectives", "odd-names", "linked", "bad-gains", "../outside/elsewhere"):
        for call, args in (
            (service.detail, (tid,)),
            (service.gains, (tid, "pid-t0.json")),
            (service.figure, (tid,)),
        ):
            try:
                call(*args)
            except CommandError as exc:
                assert 400 <= exc.status < 500 and "\n" not in exc.message


@pytest.mark.parametrize("installed", [True, False])
def test_a_model_file_is_checked_whether_or_not_the_extra_is_installed(
    tmp_path, monkeypatch, installed
):
    """The archive's checks need only zipfile and json: a bad file says what is wrong with it
    on a machine without the optional extra too (a fresh clone's), and a good one then says
    the extra is missing."""
    real = pilot.importlib.util.find_spec
    if not installed:
        monkeypatch.setattr(
            pilot.importlib.util,
            "find_spec",
            lambda name, *a: None if name == pilot.SB3 else real(name, *a),
        )
    junk = tmp_path / "junk.zip"
    junk.write_bytes(b"not a zip at all")
    with pytest.raises(PolicyError, match="not a Stable-Baselines3 model"):
        check_model(PolicySpec(str(junk)))
    spec = PolicySpec(str(tmp_path / "good.zip"))
    obs, act = spec.shapes
    shape = {"_shape": json.dumps(list(obs))}
    _model_zip(
        tmp_path / "good.zip",
        json.dumps(
            {"observation_space": shape, "action_space": {"_shape": json.dumps(list(act))}}
        ).encode(),
    )
    if installed and real(pilot.SB3) is not None:
        check_model(spec)  # nothing to refuse
    elif not installed:
        with pytest.raises(PolicyError, match="needs the optional extra"):
            check_model(spec)
