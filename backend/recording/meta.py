"""What a recording says about how it was made: the software version and, per segment, the
scenario, parameters, gains, seed and controllers (built where the session lives, in the
physics process, and sent to the recorder with the segment's start)."""

from __future__ import annotations

import functools
import subprocess
from importlib import metadata
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parents[2]


@functools.cache
def software_version() -> str:
    """`uvms-console <version>` plus the git commit (and `+dirty`) when run from a checkout."""
    try:
        version = metadata.version("uvms-console")
    except metadata.PackageNotFoundError:  # pragma: no cover - not installed
        version = "unknown"
    try:
        commit = subprocess.run(
            ["git", "-C", str(REPO), "describe", "--always", "--dirty=+dirty"],
            capture_output=True, text=True, timeout=5, check=True,
        ).stdout.strip()  # fmt: skip
    except (OSError, subprocess.SubprocessError):
        commit = ""
    return f"uvms-console {version}" + (f" ({commit})" if commit else "")


def segment_meta(session: Any) -> dict[str, Any]:
    """A `backend.session.Session`'s scenario (as loaded), parameters, gains, seed and modes."""
    sim = session.sim
    return {
        "scenario": session.scenario_name,
        "seed": session.scenario.seed,
        "compare": session.compare,
        "plants": {label: s.modes() for label, s in session.plants},
        "setpoints": session.setpoints(),
        "gains": {ch: g.model_dump(by_alias=True, mode="json") for ch, g in sim.gains.items()},
        "scenario_config": session.scenario.model_dump(mode="json"),
        "parameters": sim.params.model_dump(mode="json"),
        "physics_hz": session.scenario.simulation.rate_hz,
        "control_hz": session.scenario.control.rate_hz,
    }
