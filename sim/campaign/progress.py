"""progress.json: where a campaign's run stands, in its output directory, for whoever watches it
from outside the process (the console lists campaigns from it; a terminal has the bar).

    {"campaign", "campaign_id", "state", "pid", "planned", "done", "failed", "resumed",
     "in_progress", "lost", "started", "updated", "finished", "reason"}

`state` is `running` (process `pid` is working on it), `finished` (runs.parquet, the summary and
the figures are written), `stopped` (interrupted; finished runs are kept, running it again
resumes) or `failed` (the process raised; `reason` says what). `done` and `failed` count runs
of the plan (resumed ones included); `in_progress` the unfinished tasks' runs done so far,
fractions of a batch included (a batch of 25 runs at 40 % counts 10); times are ISO 8601 UTC.
Each write is atomic (a temporary file renamed), so a reader never sees half a file; one
process writes it, from more than one thread (a lock keeps their writes apart).
"""

from __future__ import annotations

import json
import os
import threading
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

FILE = "progress.json"
STATES = ("running", "finished", "stopped", "failed")


def _now() -> str:
    return datetime.now(UTC).isoformat(timespec="seconds")


class ProgressFile:
    """The progress.json of one run of a campaign (this process)."""

    def __init__(self, out: Path, campaign: str, campaign_id: str, planned: int) -> None:
        self.path = Path(out) / FILE
        self._lock = threading.Lock()
        self.doc: dict[str, Any] = {
            "campaign": campaign,
            "campaign_id": campaign_id,
            "state": "running",
            "pid": os.getpid(),
            "planned": planned,
            "done": 0,
            "failed": 0,
            "resumed": 0,
            "in_progress": 0.0,
            "lost": 0,
            "started": _now(),
            "updated": None,
            "finished": None,
            "reason": None,
        }

    def update(self, **fields: Any) -> None:
        """Set `fields` (keys of the document) and write the file."""
        unknown = set(fields) - set(self.doc)
        if unknown:
            raise KeyError(f"not a progress field: {sorted(unknown)}")
        if fields.get("state", self.doc["state"]) not in STATES:
            raise ValueError(f"state must be one of {STATES}")
        with self._lock:
            if self.doc["state"] != "running" and "state" not in fields:
                return  # a late report after the end changes nothing
            self.doc.update(fields)
            self.doc["updated"] = _now()
            if self.doc["state"] != "running":
                self.doc["in_progress"] = 0.0
                if self.doc["finished"] is None:
                    self.doc["finished"] = self.doc["updated"]
            _write(self.path, self.doc)


def _write(path: Path, doc: dict[str, Any], tag: str = "") -> None:
    """`doc` to `path` atomically: a temporary file (`tag` keeps two writers' apart) renamed."""
    tmp = path.with_name(f".{FILE}{tag}.tmp")
    tmp.write_text(json.dumps(doc, indent=2) + "\n", encoding="utf-8")
    os.replace(tmp, path)


def read_progress(out: Path) -> dict[str, Any] | None:
    """The progress.json of `out`, or None when there is none (or it cannot be read)."""
    try:
        doc = json.loads((Path(out) / FILE).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    return doc if isinstance(doc, dict) else None


def mark_forced(out: Path, reason: str) -> None:
    """Record in `out`'s progress.json that its process was ended from outside (it could not
    write its own last state): a `running` state becomes `stopped`, with `finished` and the
    `reason`. A state the process wrote itself is left as it is."""
    doc = read_progress(out)
    if doc is None or doc.get("state") != "running":
        return
    now = _now()
    doc.update(state="stopped", updated=now, finished=now, reason=reason)
    _write(Path(out) / FILE, doc, ".forced")
