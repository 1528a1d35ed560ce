"""Running a campaign: on Dask (a LocalCluster by default, or an existing scheduler) or serially
in this process; results saved as they arrive, so a campaign resumes where it stopped.

Layout of the output directory:

    campaign.json     which campaign (name, id) the directory holds; another one is refused
    parts/*.parquet   the rows of each finished task, written atomically as it completes
    runs.parquet      every finished run of the plan, in plan order (rewritten at the end)
    summary.md/.json  statistics, paired comparisons, claim fractions (summary.py)
    figures/*.png     ECDFs, claim fractions, scatters (figures.py)
    progress.json     state (running/finished/stopped/failed), runs done and failed (progress.py)

Resume: runs whose rows are in parts/ are not run again (failed runs included: a run is a
pure function, it would fail the same way). Dask does the scheduling, the retries and the
recovery from lost workers (their tasks are rerun elsewhere); a task Dask gives up on is
reported and left out, so running the campaign again retries it. Ctrl-C cancels what is
queued, keeps what finished, and writes runs.parquet.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import logging
import math
import os
import sys
import threading
import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from importlib import metadata
from pathlib import Path
from typing import Any, TextIO

import pyarrow as pa
import pyarrow.parquet as pq

from sim.campaign.plan import Plan, Task
from sim.campaign.progress import ProgressFile
from sim.campaign.runs import run_task
from sim.campaign.spec import CampaignError
from sim.campaign.summary import BASE_COLUMNS, build_summary, write_summary

try:
    VERSION = metadata.version("uvms-console")
except metadata.PackageNotFoundError:  # pragma: no cover - running from a bare checkout
    VERSION = "unknown"


@dataclass
class Outcome:
    out: Path
    planned: int
    done: int = 0
    failed: int = 0
    resumed: int = 0
    interrupted: bool = False
    lost: list[str] = field(default_factory=list)
    wall_s: float = 0.0
    run_s: float = 0.0  # of which running the tasks (the rest: set-up, summary, figures)


# -- storage ------------------------------------------------------------------------------


def _claim(out: Path, plan: Plan) -> None:
    """Refuse a directory holding another campaign (or the same one with changed inputs)."""
    meta = out / "campaign.json"
    mine = {"campaign": plan.campaign.name, "campaign_id": plan.campaign_id}
    if meta.exists():
        theirs = json.loads(meta.read_text(encoding="utf-8"))
        if {k: theirs.get(k) for k in mine} != mine:
            raise CampaignError(
                f"{out} holds campaign {theirs.get('campaign')!r} (id {theirs.get('campaign_id')}),"
                f" not {plan.campaign.name!r} (id {plan.campaign_id}): the campaign file or a "
                "scenario changed; use another --out"
            )
    else:
        out.mkdir(parents=True, exist_ok=True)
        doc = {**mine, "source": str(plan.source), "version": VERSION}
        meta.write_text(json.dumps(doc, indent=2) + "\n", encoding="utf-8")


def _stamp(rows: list[dict[str, Any]], plan: Plan) -> list[dict[str, Any]]:
    extra = {"campaign": plan.campaign.name, "campaign_id": plan.campaign_id, "version": VERSION}
    return [{**extra, **r} for r in rows]


def write_part(out: Path, task: Task, rows: list[dict[str, Any]]) -> None:
    parts = out / "parts"
    parts.mkdir(parents=True, exist_ok=True)
    name = hashlib.sha1(task.task_id.encode()).hexdigest()[:20]
    tmp = parts / f".{name}.tmp"
    pq.write_table(pa.Table.from_pylist(rows), tmp)
    os.replace(tmp, parts / f"{name}.parquet")


def read_parts(out: Path) -> dict[str, dict[str, Any]]:
    """run_id -> row of every finished run stored under out/parts."""
    rows: dict[str, dict[str, Any]] = {}
    for path in sorted((out / "parts").glob("*.parquet")):
        for r in pq.read_table(path).to_pylist():
            rows.setdefault(r["run_id"], r)
    return rows


def _ordered(rows: list[dict[str, Any]], plan: Plan) -> list[dict[str, Any]]:
    """Rows with the same columns in the same order: base, varied parameters, metrics."""
    varied = plan.campaign.varied_keys()
    cols = [c for c in BASE_COLUMNS if c not in ("wall_s", "version")] + varied
    extra: dict[str, None] = {}
    for r in rows:
        extra.update((k, None) for k in r if k not in cols and k not in ("wall_s", "version"))
    cols += [*extra, "wall_s", "version"]
    return [{c: r.get(c) for c in cols} for r in rows]


def write_runs(out: Path, rows: list[dict[str, Any]], plan: Plan) -> Path:
    path = out / "runs.parquet"
    tmp = out / ".runs.parquet.tmp"
    pq.write_table(pa.Table.from_pylist(_ordered(rows, plan)), tmp)
    os.replace(tmp, path)
    return path


def read_runs(out: Path) -> list[dict[str, Any]]:
    return pq.read_table(out / "runs.parquet").to_pylist()


# -- progress -----------------------------------------------------------------------------


class Progress:
    """`[#####.....] 120/400 runs (+37.5 running)  3 failed  52 runs/min  ETA 5m23s` on a
    terminal; a line every 10 s otherwise. The running part counts the unfinished tasks' runs
    by how far they are (`partial`: a batch of 25 runs at 40 % is 10), so a campaign of a few
    long tasks moves and has an ETA before its first task ends. `partial` may come from
    another thread (the Dask client's): a lock keeps the counts and the lines whole."""

    def __init__(self, total: int, already: int, stream: TextIO | None) -> None:
        self.total, self.already, self.stream = total, already, stream
        self.done = self.failed = 0
        self.t0 = time.perf_counter()
        self._last = 0.0
        self.tty = bool(stream is not None and getattr(stream, "isatty", lambda: False)())
        self.running: dict[str, float] = {}  # task id -> its runs done so far
        self._ended: set[str] = set()
        self._lock = threading.RLock()

    def update(self, rows: list[dict[str, Any]], task_id: str) -> None:
        """Task `task_id` has ended with these rows."""
        with self._lock:
            self.done += len(rows)
            self.failed += sum(r.get("status") != "ok" for r in rows)
            self._ended.add(task_id)
            self.running.pop(task_id, None)
            self.show()

    def partial(self, task_id: str, runs: float) -> bool:
        """Task `task_id` has `runs` of its runs done (fractions of a batch included); False
        for a task that has ended already (a late report)."""
        with self._lock:
            if task_id in self._ended:
                return False
            self.running[task_id] = float(runs)
            self.show()
            return True

    @property
    def in_progress(self) -> float:
        """The unfinished tasks' runs done so far (fractions included)."""
        with self._lock:
            return sum(self.running.values())

    def line(self) -> str:
        with self._lock:
            n = self.already + self.done
            part = self.in_progress
        width = 30
        fill = min(width, round(width * (n + part) / self.total)) if self.total else width
        elapsed = time.perf_counter() - self.t0
        got = self.done + part
        rate = got / elapsed * 60.0 if elapsed > 0 and got else 0.0
        left = max(0.0, self.total - n - part)
        eta = f"{int(left / rate * 60) // 60}m{int(left / rate * 60) % 60:02d}s" if rate else "?"
        resumed = f" ({self.already} from before)" if self.already else ""
        running = f" (+{part:.1f} running)" if part else ""
        return (
            f"[{'#' * fill}{'.' * (width - fill)}] {n}/{self.total} runs{resumed}{running}  "
            f"{self.failed} failed  {rate:.1f} runs/min  ETA {eta}"
        )

    def show(self, final: bool = False) -> None:
        if self.stream is None:
            return
        with self._lock:
            now = time.perf_counter()
            if self.tty:
                self.stream.write("\r" + self.line() + ("\n" if final else ""))
            elif final or now - self._last >= 10.0:
                self.stream.write(self.line() + "\n")
                self._last = now
            self.stream.flush()


PROGRESS_TOPIC = "uvms-campaign-progress"
"""The Dask event topic a worker reports a task's progress on (`run_task_reporting`)."""


def run_task_reporting(task: Task, campaign_id: str) -> list[dict[str, Any]]:
    """`run_task` on a Dask worker, its progress sent to the client as events on
    PROGRESS_TOPIC ({"campaign_id", "task", "runs"}), at most one a second."""
    from distributed import get_worker

    worker = get_worker()
    last = [-math.inf]

    def report(runs: float) -> None:
        now = time.monotonic()
        if now - last[0] >= 1.0:
            last[0] = now
            msg = {"campaign_id": campaign_id, "task": task.task_id, "runs": float(runs)}
            worker.log_event(PROGRESS_TOPIC, msg)

    return run_task(task, report)


# -- execution ----------------------------------------------------------------------------


_STOP = threading.Event()


def request_stop(signum: int | None = None, frame: Any = None) -> None:
    """Ctrl-C and the console's Stop (SIGINT; the `uvms campaign` process's handler): stop
    keeping what finished. It raises KeyboardInterrupt as Python's own handler does, and sets
    a flag that the run loop also checks: an interrupt that lands inside Dask's start-up or
    its event loop's thread can be swallowed there, and the stop would be lost."""
    _STOP.set()
    raise KeyboardInterrupt


def _check_stop() -> None:
    if _STOP.is_set():
        raise KeyboardInterrupt


@contextlib.contextmanager
def dask_client(scheduler: str | None = None, workers: int | None = None) -> Iterator[Any]:
    """A client of `scheduler`, or of a new LocalCluster with one single-threaded worker
    process per core (loopback only, no dashboard)."""
    from dask.distributed import Client, LocalCluster

    if scheduler:
        with Client(scheduler) as client:
            yield client
        return
    n = workers if workers else (os.cpu_count() or 1)
    with (
        LocalCluster(
            n_workers=n,
            threads_per_worker=1,
            processes=True,
            host="127.0.0.1",
            dashboard_address=":0",  # any free port: no clash with another cluster's 8787
            silence_logs=logging.ERROR,
        ) as cluster,
        Client(cluster) as client,
    ):
        yield client


def _unsubscribe(client: Any) -> None:
    with contextlib.suppress(Exception):
        client.unsubscribe_topic(PROGRESS_TOPIC)


def run_campaign(
    plan: Plan,
    out: Path,
    *,
    client: Any = None,
    scheduler: str | None = None,
    workers: int | None = None,
    serial: bool = False,
    progress: TextIO | None = sys.stderr,
    figures: bool = True,
) -> Outcome:
    """Run the plan's unfinished runs, then write runs.parquet, the summary and figures;
    progress.json says where it stands throughout."""
    t_start = time.perf_counter()
    out = Path(out)
    _claim(out, plan)
    watch = ProgressFile(out, plan.campaign.name, plan.campaign_id, len(plan.runs))
    try:
        outcome = _execute(plan, out, watch, client, scheduler, workers, serial, progress, figures)
    except BaseException as exc:  # Ctrl-C outside the run loop counts as a stop
        stopped = isinstance(exc, KeyboardInterrupt)
        watch.update(state="stopped" if stopped else "failed",
                     reason=None if stopped else f"{type(exc).__name__}: {exc}")  # fmt: skip
        raise
    outcome.wall_s = time.perf_counter() - t_start
    return outcome


def _execute(
    plan: Plan,
    out: Path,
    watch: ProgressFile,
    client: Any,
    scheduler: str | None,
    workers: int | None,
    serial: bool,
    progress: TextIO | None,
    figures: bool,
) -> Outcome:
    finished = read_parts(out)
    todo = [r for r in plan.runs if r.run_id not in finished]
    outcome = Outcome(out, len(plan.runs), resumed=len(plan.runs) - len(todo))
    tasks = plan.tasks(todo)
    bar = Progress(len(plan.runs), outcome.resumed, progress)
    bar.show()
    failed_before = sum(finished[r.run_id].get("status") != "ok" for r in plan.runs
                        if r.run_id in finished)  # fmt: skip
    watch.update(done=outcome.resumed, failed=failed_before, resumed=outcome.resumed)

    def store(task: Task, rows: list[dict[str, Any]]) -> None:
        write_part(out, task, _stamp(rows, plan))
        bar.update(rows, task.task_id)
        watch.update(done=bar.already + bar.done, failed=failed_before + bar.failed,
                     in_progress=round(bar.in_progress, 1))  # fmt: skip

    def running(task_id: str, runs: float) -> None:
        if bar.partial(task_id, runs):
            watch.update(in_progress=round(bar.in_progress, 1))

    def event(ev: tuple[float, dict[str, Any]]) -> None:  # on the Dask client's thread
        msg = ev[1]
        if isinstance(msg, dict) and msg.get("campaign_id") == plan.campaign_id:
            running(str(msg["task"]), float(msg["runs"]))

    futures: list[Any] = []
    t_run = time.perf_counter()
    try:
        if serial or not tasks:
            for task in tasks:
                _check_stop()
                store(task, run_task(task, lambda runs, t=task.task_id: running(t, runs)))
        else:
            from dask.distributed import as_completed

            with contextlib.ExitStack() as stack:
                cl = client if client is not None else stack.enter_context(
                    dask_client(scheduler, workers))  # fmt: skip
                _check_stop()  # asked while the cluster started
                cl.subscribe_topic(PROGRESS_TOPIC, event)
                stack.callback(_unsubscribe, cl)
                futures = cl.map(
                    run_task_reporting, tasks, campaign_id=plan.campaign_id, pure=False, retries=1
                )
                by_key = {f.key: t for f, t in zip(futures, tasks, strict=True)}
                try:
                    for fut in as_completed(futures):
                        _check_stop()
                        task = by_key[fut.key]
                        try:
                            rows = fut.result()
                        except Exception as exc:  # Dask gave up on the task (KilledWorker)
                            outcome.lost.append(f"{task.task_id}: {type(exc).__name__}: {exc}")
                            continue
                        store(task, rows)
                        fut.release()
                except KeyboardInterrupt:  # cancel before the cluster closes, not after
                    outcome.interrupted = True
                    with contextlib.suppress(Exception):
                        cl.cancel(futures, force=True)
    except KeyboardInterrupt:
        outcome.interrupted = True
        for f in futures:
            with contextlib.suppress(Exception):
                f.cancel()
    finally:
        outcome.run_s = time.perf_counter() - t_run
        bar.show(final=True)

    stored = read_parts(out)
    rows = [stored[r.run_id] for r in plan.runs if r.run_id in stored]
    write_runs(out, rows, plan)
    outcome.done = len(rows)
    outcome.failed = sum(r.get("status") != "ok" for r in rows)
    if not outcome.interrupted:
        doc = build_summary(rows, plan, len(plan.runs))
        doc["lost_tasks"] = outcome.lost
        write_summary(doc, out)
        if figures:
            from sim.campaign.figures import write_figures

            write_figures(rows, plan, doc, out)
    watch.update(state="stopped" if outcome.interrupted else "finished", done=outcome.done,
                 failed=outcome.failed, lost=len(outcome.lost))  # fmt: skip
    return outcome
