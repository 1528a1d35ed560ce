"""Issue 24: the README's sentences about the paper's claims follow docs/claims.md (the table
generated from the campaigns). Every seed count, ratio and millimetre figure the README's
claims paragraph quotes is one the table states, so a regenerated table that moves a number
fails here until the README says the same."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _paragraph() -> str:
    text = (ROOT / "README.md").read_text()
    start = text.index("The table\nin the repository")
    end = text.index("![ECDF", start)
    return " ".join(text[start:end].split())


def test_every_seed_count_in_the_readme_is_the_tables():
    table = (ROOT / "docs" / "claims.md").read_text()
    counts = re.findall(r"(\d+) of (\d+)", _paragraph())
    assert len(counts) >= 8  # the paragraph quotes them; an edit that drops them all is caught
    for held, seeds in counts:
        assert f"holds on {held} of {seeds} seeds" in table, f"README: {held} of {seeds}"


def _said(quoted: str, figures: list[str]) -> bool:
    """`quoted` (the README's, maybe rounded) is one of the table's `figures` to its digits."""
    digits = len(quoted.split(".")[1]) if "." in quoted else 0
    return any(round(float(f), digits) == float(quoted) for f in figures)


def test_every_ratio_and_error_in_the_readme_is_the_tables():
    table = (ROOT / "docs" / "claims.md").read_text()
    para = _paragraph()
    measured = {  # the table's measured figures, by unit: means with their bootstrap, ratios
        "×": re.findall(r"= (\d+\.\d+)×|\| (\d+\.\d+) \(bootstrap", table),
        " mm": re.findall(r"(\d+\.\d+) mm \(bootstrap", table),
        "°": re.findall(r"(\d+\.\d+)° \(bootstrap", table),
    }
    measured["×"] = [a or b for a, b in measured["×"]]
    papers = re.findall(r"paper (\d+(?:\.\d+)?)(?:×| mm|°)?", table)
    quoted = 0
    for unit, figures in measured.items():
        for q in re.findall(rf"(\d+\.\d+){unit}", para):
            quoted += 1
            assert _said(q, figures) or _said(q, papers), (
                f"README: {q}{unit} is not in docs/claims.md"
            )
    assert quoted >= 5


def test_the_verdict_counts_agree():
    table = (ROOT / "docs" / "claims.md").read_text()
    m = re.search(r"Verdicts: (\d+) reproduced, (\d+) refuted, (\d+) not reproduced", table)
    assert m
    para = _paragraph()
    if m.group(2) == "0":
        assert "None is refuted" in para
    else:
        assert "None is refuted" not in para
