"""Tuning runs for the Campaigns view: the output directories of `uvms tune` (sim/tune/report.py)
in the tunings directory (`UVMS_TUNINGS_DIR`), each controller's Pareto front (tracking error
against effort, from its summary.json) and the gains file of every front point.

Read only: applying a point is the page's gains command with that file's gains (the gains
panel's path, `PUT /api/controllers/{channel}/gains`: the lease, the event log, the recording),
so nothing here changes the session.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

from pydantic import BaseModel, Field

from backend.campaigns import ID_PATTERN, read_json
from backend.session import CommandError
from sim.control.channel import MODES

GAINS_PATTERN = r"^[A-Za-z0-9][A-Za-z0-9_.-]{0,100}\.json$"
CONTROLLER_PATTERN = r"[a-z0-9][a-z0-9_-]{0,31}"
"""A controller's name in a summary (its <name>.json beside it): others are not looked up."""


class FrontPoint(BaseModel):
    trial: int
    error: float = Field(description="the study's tracking-error objective (its `objectives`[0])")
    effort: float = Field(description="the study's effort objective (its `objectives`[1])")
    gains_file: str | None = Field(description="gains/<file> of this point (null: not written)")
    knee: bool


class TunedController(BaseModel):
    controller: str
    scenario: str
    channel: str
    objectives: tuple[str, str] = Field(description="(error, effort) metric names")
    trials: int
    failed: int
    feasible: int
    seeds: list[int]
    front: list[FrontPoint]


class TuningInfo(BaseModel):
    id: str
    controllers: list[str]


class Tunings(BaseModel):
    dir: str
    tunings: list[TuningInfo]


class TuningDetail(TuningInfo):
    fronts: list[TunedController]
    figure: bool = Field(description="fronts.png exists (GET .../figure)")


class GainsFile(BaseModel):
    """A gains file of `uvms tune` (sim/tune/report.py `gains_doc`): what the gains command
    takes (`channel`, `gains`) and where the point came from."""

    scenario: str
    kind: str
    controller: str
    channel: str
    trial: int
    role: str
    objectives: dict[str, float]
    gains: dict[str, float]


class TuningService:
    """The `uvms tune` directories directly under `root`."""

    def __init__(self, root: Path) -> None:
        self.dir = Path(root).resolve()

    def _summary(self, path: Path) -> dict[str, Any] | None:
        """The run's summary.json, or None: not a tuning run directly in the tunings
        directory (a link out of it counts as none), or no readable summary."""
        if not (path.is_dir() and path.resolve().parent == self.dir):
            return None
        doc = read_json(path / "summary.json")
        if doc is None or not isinstance(doc.get("controllers"), dict):
            return None
        names = [c for c in doc["controllers"] if re.fullmatch(CONTROLLER_PATTERN, str(c))]
        if not any((path / f"{c}.json").is_file() for c in names):
            return None  # a campaign's summary.json, not a tuning's
        return doc

    def _path(self, tid: str) -> tuple[Path, dict[str, Any]]:
        path = self.dir / tid
        doc = self._summary(path) if re.match(ID_PATTERN, tid) else None
        if doc is None:
            raise CommandError(404, "not_found", f"no tuning run {tid!r} in {self.dir}")
        return path, doc

    def list(self) -> Tunings:
        names = sorted(p.name for p in self.dir.iterdir()) if self.dir.is_dir() else []
        out = []
        for n in names:
            doc = self._summary(self.dir / n) if re.match(ID_PATTERN, n) else None
            if doc is not None:
                out.append(TuningInfo(id=n, controllers=_ordered(doc["controllers"])))
        return Tunings(dir=str(self.dir), tunings=out)

    def detail(self, tid: str) -> TuningDetail:
        """The run's fronts; 422 (one line) when its summary.json is not what `uvms tune`
        writes (a key missing, a wrong type)."""
        path, doc = self._path(tid)
        try:
            return self._detail(tid, path, doc)
        except (KeyError, TypeError, ValueError, AttributeError) as exc:  # ValidationError too
            raise CommandError(
                422, "validation_error", _corrupt(tid, "summary.json", exc)
            ) from None

    def _detail(self, tid: str, path: Path, doc: dict[str, Any]) -> TuningDetail:
        fronts = []
        for ctl in _ordered(doc["controllers"]):
            c = doc["controllers"][ctl]
            e, f = c["objectives"]
            knee = (c.get("knee") or {}).get("trial")
            points = []
            for p in c.get("front", []):
                name = f"{ctl}-t{p['trial']}.json"
                points.append(FrontPoint(
                    trial=p["trial"], error=p[e], effort=p[f], knee=p["trial"] == knee,
                    gains_file=name if (path / "gains" / name).is_file() else None,
                ))  # fmt: skip
            fronts.append(TunedController(
                controller=ctl, scenario=c["scenario"], channel=c["channel"], objectives=(e, f),
                trials=c["trials"], failed=c["failed"], feasible=c["feasible"],
                seeds=c["seeds"], front=points,
            ))  # fmt: skip
        return TuningDetail(
            id=tid, controllers=[x.controller for x in fronts], fronts=fronts,
            figure=_figure(path) is not None,
        )  # fmt: skip

    def gains(self, tid: str, name: str) -> GainsFile:
        path, _ = self._path(tid)
        gains_dir = (path / "gains").resolve()
        file = (gains_dir / name).resolve()
        doc = (
            read_json(file) if re.match(GAINS_PATTERN, name) and file.parent == gains_dir else None
        )
        if doc is None:
            raise CommandError(404, "not_found", f"tuning run {tid!r} has no gains file {name!r}")
        try:
            return GainsFile.model_validate(doc)
        except ValueError as exc:  # pydantic's ValidationError
            raise CommandError(422, "validation_error", _corrupt(tid, name, exc)) from None

    def figure(self, tid: str) -> Path:
        path, _ = self._path(tid)
        fig = _figure(path)
        if fig is None:
            raise CommandError(404, "not_found", f"tuning run {tid!r} has no fronts figure")
        return fig


def _figure(run: Path) -> Path | None:
    """The run's fronts.png, or None (none, or a link out of the run)."""
    fig = (run / "fronts.png").resolve()
    return fig if fig.is_file() and fig.parent == run.resolve() else None


def _corrupt(tid: str, file: str, exc: Exception) -> str:
    """One line: which file of which run is not what `uvms tune` writes, and the first error."""
    first = str(exc).splitlines()[0] if str(exc) else ""
    text = (
        f"tuning run {tid!r}: {file} is not what uvms tune writes ({type(exc).__name__}: {first})"
    )
    return " ".join(text.split())[:300]


def _ordered(controllers: dict[str, Any]) -> list[str]:
    """The controllers in the modes' order (then any other)."""
    return sorted(controllers, key=lambda c: (MODES.index(c) if c in MODES else len(MODES), c))
