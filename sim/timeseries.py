"""Writing time series: CSV with the units in the column names."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np


def write_csv(path: Path, data: Mapping[str, np.ndarray], columns: Sequence[str]) -> Path:
    """Write `columns` of `data` (equal-length 1-D arrays) as CSV, header first."""
    table = np.column_stack([np.asarray(data[c], dtype=float) for c in columns])
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savetxt(path, table, delimiter=",", header=",".join(columns), comments="", fmt="%.10g")
    return path


def read_csv(path: Path) -> dict[str, np.ndarray]:
    """Read a CSV written by `write_csv` back into columns."""
    with path.open(encoding="utf-8") as fh:
        header = fh.readline().strip().split(",")
    table = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    return {name: table[:, i] for i, name in enumerate(header)}
