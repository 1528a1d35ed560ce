"""Campaigns for the console: the campaigns of an output directory (read from what each one
writes, sim/campaign/execute.py and progress.py), and starting or stopping a shipped one.

A campaign runs as `uvms campaign NAME --out DIR/ID --workers N` in a process of its own (its
own session and process group, at a lower CPU priority), which runs the runs on its own Dask
`LocalCluster`: never in the web process's event loop, never in the physics process. Its
workers default to one so that the live session, which needs a core to keep its timing,
keeps one on a 2-core machine (`UVMS_CAMPAIGN_WORKERS`). At most `MAX_RUNNING` campaigns run at
a time.

Status of a directory: `running` while its process lives (ours, or the `pid` of its
progress.json), otherwise the state progress.json recorded; a process that ended without
recording one is `stopped` if it was asked to stop and `failed` otherwise (the reason: its exit
code and the last line of DIR/ID/campaign.log).
"""

from __future__ import annotations

import atexit
import contextlib
import json
import math
import os
import re
import shutil
import signal
import subprocess
import sys
import threading
import weakref
from datetime import UTC, datetime
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator

from backend.session import CommandError
from backend.settings import CampaignSettings
from sim.campaign.plan import check_campaign, plan_size
from sim.campaign.progress import mark_forced, read_progress
from sim.campaign.spec import CAMPAIGN_DIR, CampaignError, load_campaign
from sim.schema import Strict

MAX_RUNNING = 1
ID_PATTERN = r"^[A-Za-z0-9][A-Za-z0-9_.-]{0,63}$"
FIGURE_PATTERN = r"^[A-Za-z0-9][A-Za-z0-9_.-]{0,200}\.png$"
RESERVED_IDS = frozenset({"shipped"})  # a path of the API: GET /api/campaigns/shipped
MAX_SEEDS = 100_000  # as a campaign file's `seeds` (sim/campaign/spec.py)
# runs one campaign may plan, per role (scenarios x grid points x seeds x controllers): the
# plan is made in the campaign's process, ~5 kB of memory a run (600,000 runs: 3 GB)
MAX_RUNS = {"pilot": 20_000, "admin": 200_000}
STOP_GRACE_S = 30.0  # after SIGINT, then SIGTERM to the process group, then SIGKILL
LOG = "campaign.log"

CampaignId = Annotated[str, Field(pattern=ID_PATTERN, description="a directory name")]
Status = Literal["running", "finished", "stopped", "failed"]


# the API's bodies -----------------------------------------------------------------------------
class StartCampaignBody(Strict):
    """Start a shipped campaign; into DIR/`id` (default: the campaign's name, so starting it
    again resumes it, and more seeds add runs)."""

    name: str = Field(
        description="a shipped campaign (GET /api/campaigns/shipped)",
        # the choices in the OpenAPI document too (schemathesis sent "" as schema-valid)
        json_schema_extra=lambda schema: schema.update(enum=shipped_names()),
    )
    seeds: Annotated[int, Field(ge=1, le=MAX_SEEDS)] | None = Field(
        None, description="run seeds 0..N-1 instead of the file's"
    )
    id: CampaignId | None = Field(None, description="output directory name (default: name)")

    @field_validator("name")
    @classmethod
    def _shipped(cls, v: str) -> str:
        names = shipped_names()
        if v not in names:
            raise ValueError(f"no shipped campaign {v!r}; choose one of {names}")
        return v

    @field_validator("id")
    @classmethod
    def _not_reserved(cls, v: str | None) -> str | None:
        if v in RESERVED_IDS:
            raise ValueError(f"{v!r} is reserved")
        return v


class ShippedCampaign(BaseModel):
    name: str
    description: str
    scenarios: list[str]
    controllers: list[str]
    seeds: int = Field(description="the file's number of seeds")


class ShippedCampaigns(BaseModel):
    campaigns: list[ShippedCampaign]
    workers: int = Field(description="Dask worker processes the console's campaigns use")


class CampaignInfo(BaseModel):
    """One campaign directory."""

    id: str = Field(description="the directory's name")
    campaign: str | None = Field(description="the campaign's name (null: not known yet)")
    campaign_id: str | None
    status: Status
    stopping: bool = Field(description="asked to stop, still running")
    planned: int | None = Field(description="runs of the plan (null: not known yet)")
    done: int = Field(description="runs finished (failed ones included)")
    in_progress: float = Field(
        description="the unfinished tasks' runs done so far, fractions of a batch included "
        "(a batch of 25 runs at 40 % counts 10); 0 unless running",
    )  # fmt: skip
    failed: int
    lost: int = Field(description="tasks Dask gave up on (running it again retries them)")
    started: str | None = Field(description="ISO 8601 UTC")
    finished: str | None = Field(description="ISO 8601 UTC")
    reason: str | None = Field(description="why it failed")


class Campaigns(BaseModel):
    dir: str = Field(description="the campaigns output directory")
    campaigns: list[CampaignInfo]


class MetricStats(BaseModel):
    model_config = ConfigDict(extra="allow")

    n: int
    mean: float | None = None
    median: float | None = None
    p5: float | None = None
    p95: float | None = None
    ci95: list[float | None] = Field(default_factory=list, description="bootstrap 95 % CI")
    holds: int | None = Field(None, description="a yes/no metric (0 or 1 per seed): seeds at 1")
    wilson95: list[float | None] | None = Field(
        None, description="a yes/no metric: Wilson 95 % interval of holds/n"
    )


class Group(BaseModel):
    """One scenario x grid point x controller."""

    model_config = ConfigDict(extra="allow")

    scenario: str
    grid: int
    point: dict[str, Any]
    controller: str
    n: int
    metrics: dict[str, MetricStats]


class Claim(BaseModel):
    """The fraction of seeds on which one of the paper's claims holds."""

    model_config = ConfigDict(extra="allow")

    scenario: str
    grid: int
    point: dict[str, Any]
    claim: str
    n: int
    holds: int
    fraction: float | None
    ci95: list[float | None]


class Comparison(BaseModel):
    """controller a against b on one metric, paired by seed (sim/campaign/stats.paired)."""

    model_config = ConfigDict(extra="allow")

    scenario: str
    grid: int
    a: str
    b: str
    metric: str
    n: int = Field(description="seeds both ran with a finite value (pairs)")
    median_diff: float | None = Field(description="median of a − b over the pairs")
    median_diff_ci95: list[float | None] | None = Field(
        None, description="bootstrap 95 % CI of that median (null: a summary from before)"
    )
    a_lower: int | None = Field(None, description="pairs on which a was lower (a win count)")
    b_lower: int | None = Field(None, description="pairs on which b was lower")
    a_lower_ci95: list[float | None] | None = Field(
        None, description="Wilson 95 % interval of a_lower / n"
    )
    fraction_a_lower: float | None = None
    p_value: float | None = Field(None, description="Wilcoxon signed-rank, two-sided")


class Design(BaseModel):
    """What the run planned, from its own runs (sim/campaign/summary.run_design)."""

    seeds: int
    seed_min: int | None
    seed_max: int | None
    scenarios: list[str]
    controllers: list[str]
    grid_points: int
    runs: int
    text: str


class Summary(BaseModel):
    """summary.json (sim/campaign/summary.py); non-finite numbers are null."""

    model_config = ConfigDict(extra="allow")

    campaign: str
    campaign_id: str
    description: str
    design: Design | None = Field(None, description="null: a summary from before designs")
    runs: dict[str, int]
    groups: list[Group]
    claims: list[Claim]
    comparisons: list[Comparison]
    failures: list[dict[str, Any]]


class CampaignDetail(CampaignInfo):
    summary: Summary | None = Field(description="summary.json; null until it is written")
    figures: list[str] = Field(description="names for GET /api/campaigns/{id}/figures/{name}")


# the service ----------------------------------------------------------------------------------
def shipped_names() -> list[str]:
    return sorted(p.stem for p in CAMPAIGN_DIR.glob("*.toml"))


def shipped() -> list[ShippedCampaign]:
    out = []
    for name in shipped_names():
        c, _ = load_campaign(name)
        seeds = c.seeds if isinstance(c.seeds, int) else len(c.seeds)
        out.append(ShippedCampaign(name=name, description=c.description, scenarios=c.scenarios,
                                   controllers=c.controllers, seeds=seeds))  # fmt: skip
    return out


def _finite(v: Any) -> Any:
    """JSON without NaN/inf (summary.json may hold them; a JSON response may not)."""
    if isinstance(v, float) and not math.isfinite(v):
        return None
    if isinstance(v, dict):
        return {k: _finite(x) for k, x in v.items()}
    if isinstance(v, list):
        return [_finite(x) for x in v]
    return v


def read_json(path: Path) -> dict[str, Any] | None:
    """The JSON object in `path`, or None (missing, unreadable, not an object)."""
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    return doc if isinstance(doc, dict) else None


def _pid_runs_campaign(pid: Any) -> bool:
    """Whether process `pid` lives and is a campaign (a reused pid is not)."""
    if not isinstance(pid, int) or pid <= 0:
        return False
    try:
        cmdline = Path(f"/proc/{pid}/cmdline").read_bytes()
    except OSError:
        if sys.platform.startswith("linux"):
            return False
        try:
            os.kill(pid, 0)
        except OSError:
            return False
        return True
    return b"campaign" in cmdline


def _log_tail(path: Path) -> str:
    try:
        lines = [ln.strip() for ln in path.read_text("utf-8", "replace").splitlines()]
    except OSError:
        return ""
    lines = [ln for ln in lines if ln and not ln.startswith("[")]  # not the progress bar
    return lines[-1][:300] if lines else ""


class _Run:
    """A campaign process this server started."""

    def __init__(
        self, proc: subprocess.Popen, planned: int, campaign: str, cid: str, out: Path
    ) -> None:
        self.proc, self.planned, self.campaign, self.campaign_id = proc, planned, campaign, cid
        self.out = out
        self.stopping = False
        self.timer: threading.Timer | None = None
        self.ended: str | None = None  # when this server first saw the process ended (ISO UTC)

    def alive(self) -> bool:
        if self.proc.poll() is None:  # poll() also reaps an ended process
            return True
        if self.ended is None:
            self.ended = datetime.now(UTC).isoformat(timespec="seconds")
        return False


class CampaignService:
    """The campaigns of `settings.dir`; thread-safe (the routes run in FastAPI's threadpool)."""

    def __init__(self, settings: CampaignSettings) -> None:
        self.settings = settings
        self.dir = settings.dir.resolve()
        self._runs: dict[str, _Run] = {}
        self._stop_asked: set[str] = set()  # campaigns not ours (another server, the CLI)
        self._lock = threading.RLock()
        atexit.register(_stop_all, weakref.ref(self))

    # reading ----------------------------------------------------------------------------------
    def _path(self, cid: str) -> Path:
        if not re.match(ID_PATTERN, cid) or cid in RESERVED_IDS:
            raise CommandError(404, "not_found", f"no campaign {cid!r} in {self.dir}")
        return self.dir / cid

    def _is_campaign(self, path: Path) -> bool:
        return path.is_dir() and (
            path.name in self._runs
            or (path / "campaign.json").is_file()
            or (path / "progress.json").is_file()
        )

    def list(self) -> Campaigns:
        with self._lock:
            names = sorted(p.name for p in self.dir.iterdir()) if self.dir.is_dir() else []
            infos = [self._info(self.dir / n) for n in names if re.match(ID_PATTERN, n)
                     and n not in RESERVED_IDS and self._is_campaign(self.dir / n)]  # fmt: skip
        return Campaigns(dir=str(self.dir), campaigns=infos)

    def info(self, cid: str) -> CampaignInfo:
        path = self._path(cid)
        with self._lock:
            if not self._is_campaign(path):
                raise CommandError(404, "not_found", f"no campaign {cid!r} in {self.dir}")
            return self._info(path)

    def detail(self, cid: str) -> CampaignDetail:
        info = self.info(cid)
        path = self.dir / cid
        raw = read_json(path / "summary.json")
        summary = None
        if raw is not None and info.status != "running":
            try:
                summary = Summary.model_validate(_finite(raw))
            except ValidationError:
                summary = None  # not a summary this version writes: shown without it
        figs = sorted(
            p.name for p in (path / "figures").glob("*.png") if re.match(FIGURE_PATTERN, p.name)
        )
        return CampaignDetail(**info.model_dump(), summary=summary, figures=figs)

    def figure(self, cid: str, name: str) -> Path:
        info = self.info(cid)
        fig_dir = (self.dir / info.id / "figures").resolve()
        path = (fig_dir / name).resolve()
        inside = fig_dir.is_relative_to(self.dir) and path.parent == fig_dir  # no symlink out
        if not re.match(FIGURE_PATTERN, name) or not inside or not path.is_file():
            raise CommandError(404, "not_found", f"campaign {cid!r} has no figure {name!r}")
        return path

    def _info(self, path: Path) -> CampaignInfo:
        cid = path.name
        run = self._runs.get(cid)
        prog = read_progress(path) or {}
        meta = read_json(path / "campaign.json") or {}
        summary = read_json(path / "summary.json")
        state = prog.get("state")
        reason = prog.get("reason")
        if run is not None and run.alive():
            status: Status = "running"
        elif run is None and state == "running" and _pid_runs_campaign(prog.get("pid")):
            status = "running"
        elif state in ("finished", "stopped", "failed"):
            status = state
        elif (run is not None and run.stopping) or cid in self._stop_asked:
            status = "stopped"
        elif run is not None or state == "running":  # ended without saying how
            status = "failed"
            code = run.proc.returncode if run is not None else None
            tail = _log_tail(path / LOG)
            reason = f"the campaign process ended{f' (exit code {code})' if code else ''}" + (
                f": {tail}" if tail else ""
            )
        else:  # a directory from before progress.json, or one the CLI left
            status = "finished" if summary is not None else "stopped"
        runs = (summary or {}).get("runs", {})
        planned = prog.get("planned", runs.get("planned", run.planned if run else None))
        if run is not None and run.alive() and not prog:
            planned = run.planned
        return CampaignInfo(
            id=cid,
            campaign=prog.get("campaign") or meta.get("campaign") or (run and run.campaign),
            campaign_id=prog.get("campaign_id") or meta.get("campaign_id")
            or (run and run.campaign_id),
            status=status,
            stopping=status == "running" and (bool(run and run.stopping)
                                              or cid in self._stop_asked),
            planned=planned,
            done=int(prog.get("done", runs.get("done", 0))),
            in_progress=float(prog.get("in_progress") or 0.0) if status == "running" else 0.0,
            failed=int(prog.get("failed", runs.get("failed", 0))),
            lost=int(prog.get("lost", len((summary or {}).get("lost_tasks", [])))),
            started=prog.get("started"),
            # a process ended from outside wrote no last state: when it was seen ended
            finished=(prog.get("finished") or (run and run.ended)) if status != "running" else None,
            reason=reason if status == "failed" else None,
        )  # fmt: skip

    def running(self) -> list[str]:
        return [c.id for c in self.list().campaigns if c.status == "running"]

    # starting and stopping ----------------------------------------------------------------------
    def start(self, body: StartCampaignBody, role: str = "pilot") -> CampaignInfo:
        """Check the campaign and count its runs (at most `MAX_RUNS[role]`, else 403), then
        start its process, which makes the plan: the web process never holds it."""
        cid = body.id or body.name
        path = self._path(cid)
        try:  # how many runs, and whether DIR/ID can hold it
            campaign, source = load_campaign(body.name)
            size = plan_size(campaign, body.seeds)
            cap = MAX_RUNS.get(role, MAX_RUNS["pilot"])
            if size > cap:
                raise CommandError(  # a limit of the role's authority: 403, not a bad body
                    403, "forbidden",
                    f"seeds: {body.name} would plan {size} runs; {_a(role)} may start at most "
                    f"{cap} (fewer seeds)",
                )  # fmt: skip
            campaign_id, _ = check_campaign(campaign, source)
        except CampaignError as exc:
            raise CommandError(422, "validation_error", f"name: {exc}") from None
        with self._lock:
            busy = self.running()
            if cid in busy:
                raise CommandError(409, "conflict", f"campaign {cid!r} is already running")
            if len(busy) >= MAX_RUNNING:
                raise CommandError(409, "conflict", f"campaign {busy[0]!r} is running; at most "
                                   f"{MAX_RUNNING} at a time (stop it first)")  # fmt: skip
            meta = read_json(path / "campaign.json")
            if meta is not None and (meta.get("campaign"), meta.get("campaign_id")) != (
                campaign.name, campaign_id,
            ):  # fmt: skip
                raise CommandError(
                    409, "conflict",
                    f"id: {cid!r} holds campaign {meta.get('campaign')!r} (id "
                    f"{meta.get('campaign_id')}), not {campaign.name!r} ({campaign_id}); "
                    "choose another id",
                )  # fmt: skip
            path.mkdir(parents=True, exist_ok=True)
            (path / "progress.json").unlink(missing_ok=True)  # the last run's; the new one writes
            self._stop_asked.discard(cid)
            cmd = [sys.executable, "-m", "cli.main", "campaign", body.name, "--out", str(path),
                   "--workers", str(self.settings.workers)]  # fmt: skip
            if body.seeds is not None:
                cmd += ["--seeds", str(body.seeds)]
            nice = shutil.which("nice")
            if self.settings.nice and nice:
                cmd = [nice, "-n", str(self.settings.nice), *cmd]
            env = {**os.environ, "PYTHONUNBUFFERED": "1"}
            with open(path / LOG, "ab") as log:
                proc = subprocess.Popen(
                    cmd, stdin=subprocess.DEVNULL, stdout=log, stderr=subprocess.STDOUT,
                    env=env, start_new_session=True, close_fds=True,
                )  # fmt: skip
            self._runs[cid] = _Run(proc, size, campaign.name, campaign_id, path)
            return self._info(path)

    def stop(self, cid: str) -> CampaignInfo:
        """Ask a running campaign to stop (SIGINT: it keeps what finished and writes
        runs.parquet); it is forced after `STOP_GRACE_S`."""
        with self._lock:
            info = self.info(cid)
            if info.status != "running":
                raise CommandError(
                    409, "conflict", f"campaign {cid!r} is not running ({info.status})"
                )
            run = self._runs.get(cid)
            if run is not None and run.alive():
                run.stopping = True
                _signal(run.proc.pid, signal.SIGINT)
                run.timer = threading.Timer(STOP_GRACE_S, _force, (run,))
                run.timer.daemon = True
                run.timer.start()
            else:
                pid = (read_progress(self.dir / cid) or {}).get("pid")
                self._stop_asked.add(cid)
                if isinstance(pid, int):
                    _signal(pid, signal.SIGINT)
            return self._info(self.dir / cid)

    def shutdown(self, timeout: float = STOP_GRACE_S) -> None:
        """Stop the campaigns this server started and wait for them (then force them)."""
        with self._lock:
            runs = [r for r in self._runs.values() if r.alive()]
            for r in runs:
                r.stopping = True
                _signal(r.proc.pid, signal.SIGINT)
        for r in runs:
            try:
                r.proc.wait(timeout)
            except subprocess.TimeoutExpired:
                _force(r)


def _a(role: str) -> str:
    return f"an {role}" if role[0] in "aeiou" else f"a {role}"


def _signal(pid: int, sig: int) -> None:
    with contextlib.suppress(OSError):  # it has just ended
        os.kill(pid, sig)


def _force(run: _Run) -> None:
    """SIGTERM then SIGKILL to the campaign's process group (its Dask workers included); then
    its progress.json says so if the process could not (stopped, finished, the reason)."""
    for sig in (signal.SIGTERM, signal.SIGKILL):
        if not run.alive():
            break
        try:
            os.killpg(run.proc.pid, sig)
        except OSError:
            break
        try:
            run.proc.wait(10.0)
        except subprocess.TimeoutExpired:
            continue
    if not run.alive():
        mark_forced(run.out, f"forced: it had not stopped {STOP_GRACE_S:g} s after SIGINT")


def _stop_all(ref: weakref.ref) -> None:
    service = ref()
    if service is not None:
        service.shutdown(timeout=10.0)
