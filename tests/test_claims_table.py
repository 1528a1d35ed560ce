"""The claims table's verdicts on small synthetic run tables (sim/campaign/claims_table.py)."""

from __future__ import annotations

import math

import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from cli.main import main
from sim.campaign.claims_table import (
    CLAIMS,
    HOLDS,
    MIN_SEEDS,
    NOT_REPRODUCED,
    REFUTED,
    REPRODUCED,
    evaluate,
    evaluate_claim,
    read_campaign_rows,
)

CLAIM = {c.id: c for c in CLAIMS}


def _rows(campaign: str, scenario: str, n: int, metrics) -> list[dict]:
    """One ok row per seed and controller; metrics(controller, seed) -> dict."""
    return [
        {"campaign": campaign, "campaign_id": "x", "run_id": f"{scenario}/{c}/g0/s{s}",
         "scenario": scenario, "controller": c, "seed": s, "grid": 0, "status": "ok",
         "reason": "", **metrics(c, s)}
        for s in range(n) for c in ("asmc", "ndo-asmc")
    ]  # fmt: skip


def _paper(n: int = 60, **over) -> list[dict]:
    base = {
        "max_abs_depth_error_window_m": {"asmc": 0.2, "ndo-asmc": 0.03},
        "overshoot_before_disturbance_m": {"asmc": 0.0, "ndo-asmc": 0.0},
        "observer_error_2s_after_onset_Nm": {"asmc": 9.0, "ndo-asmc": 0.5},
        "disturbance_peak_window_Nm": {"asmc": 10.0, "ndo-asmc": 10.0},
        "max_abs_pitch_window_deg": {"asmc": 3.0, "ndo-asmc": 2.0},
        "max_abs_pitch_rate_window_deg_s": {"asmc": 2.0, "ndo-asmc": 1.0},
    }
    base.update(over)
    return _rows("paper-claims", "paper", n, lambda c, s: {k: v[c] for k, v in base.items()})


def test_a_claim_that_holds_on_every_seed_is_reproduced():
    res = evaluate_claim(CLAIM["ndo-unmoved"], _paper())
    assert (res.verdict, res.n, res.value) == (REPRODUCED, 60, 1.0)
    assert res.ci[0] > 0.9 and "Wilson" in res.measured


def test_a_claim_that_fails_on_every_seed_is_refuted():
    rows = _paper(max_abs_pitch_window_deg={"asmc": 30.0, "ndo-asmc": 2.0})
    res = evaluate_claim(CLAIM["trim-5"], rows)  # no `differs`: a failure refutes it
    assert res.verdict == REFUTED and res.value == 0.0


def test_a_failure_the_setup_explains_is_not_reproduced_with_the_reason():
    res = evaluate_claim(CLAIM["asmc-overshoots"], _paper())  # overshoot 0 on every seed
    assert res.verdict == NOT_REPRODUCED
    assert "holds on 0 of 60" in res.reason and "shaped" in res.reason
    over = _paper(overshoot_before_disturbance_m={"asmc": 0.4, "ndo-asmc": 0.0})
    assert evaluate_claim(CLAIM["asmc-overshoots"], over).verdict == REPRODUCED


def test_half_the_seeds_is_undecided_and_few_seeds_are_not_enough():
    rows = [
        {**r, "max_abs_depth_error_window_m": 0.5 if r["seed"] % 2 else 0.01}
        if r["controller"] == "ndo-asmc" else r
        for r in _paper(100)
    ]  # fmt: skip
    res = evaluate_claim(CLAIM["ndo-unmoved"], rows)
    assert res.verdict == NOT_REPRODUCED and res.reason.startswith("undecided")
    few = evaluate_claim(CLAIM["ndo-unmoved"], _paper(MIN_SEEDS - 1))
    assert few.verdict == NOT_REPRODUCED and f"only {MIN_SEEDS - 1} seeds" in few.reason
    assert "it would hold" in few.reason


def test_a_claim_that_holds_on_most_but_not_nearly_all_seeds_is_not_reproduced():
    """The paper states each claim of its one run: 2 seeds of 3 is not "stays within"."""
    rows = [
        {**r, "max_abs_depth_error_window_m": 0.5 if r["seed"] % 3 == 0 else 0.01}
        if r["controller"] == "ndo-asmc" else r
        for r in _paper(300)
    ]  # fmt: skip
    res = evaluate_claim(CLAIM["ndo-unmoved"], rows)
    assert res.ci[0] > 0.5 and res.ci[1] < HOLDS  # most, clearly, yet not nearly all
    assert res.verdict == NOT_REPRODUCED and res.reason.startswith("undecided")


def _pool(mean: dict[str, float], spread: float = 0.1, n: int = 60) -> list[dict]:
    def m(c: str, s: int) -> dict:
        wobble = 1.0 + spread * math.sin(1.7 * s + (c == "asmc"))
        return {"depth_error_mean_m": mean[c] * wobble, "depth_error_max_abs_m": 0.04}

    return _rows("paper-pool", "pool-depth", n, m)


def test_figures_against_the_papers_within_a_factor_two():
    near = evaluate_claim(CLAIM["pool-ndo-mean"], _pool({"asmc": 0.03, "ndo-asmc": 0.006}))
    assert near.verdict == REPRODUCED and near.ci[0] < 0.006 < near.ci[1]
    far = evaluate_claim(CLAIM["pool-ndo-mean"], _pool({"asmc": 0.03, "ndo-asmc": 0.001}))
    assert far.verdict == NOT_REPRODUCED and "assumed currents" in far.reason  # its `differs`
    assert "ours/paper 0.14" in far.measured


def test_the_ratio_claim_weighs_the_papers_magnitude():
    paper_like = evaluate_claim(
        CLAIM["pool-mean-larger"], _pool({"asmc": 0.033, "ndo-asmc": 0.007})
    )
    assert paper_like.verdict == REPRODUCED and paper_like.value == pytest.approx(4.7, rel=0.05)
    # larger, but 1.2x where the paper has 4.7x: not within a factor 2 of the paper's ratio
    weak = evaluate_claim(CLAIM["pool-mean-larger"], _pool({"asmc": 0.012, "ndo-asmc": 0.01}))
    assert weak.verdict == NOT_REPRODUCED and "not within 2× of the paper's ratio" in weak.reason
    reversed_ = evaluate_claim(CLAIM["pool-mean-larger"], _pool({"asmc": 0.002, "ndo-asmc": 0.01}))
    assert reversed_.verdict == REFUTED and "not larger" in reversed_.reason


def test_a_seed_without_the_metric_is_left_out_not_failed():
    rows = [
        {k: v for k, v in r.items() if k != "max_abs_pitch_rate_window_deg_s"} for r in _paper()
    ]
    res = evaluate_claim(CLAIM["trim-rate-5"], rows)
    assert res.n == 0 and res.verdict == NOT_REPRODUCED and "metrics" in res.reason
    mixed = _paper(30) + [
        {**r, "seed": r["seed"] + 30} for r in rows[:60]
    ]  # 30 seeds with the metric, 30 without
    res = evaluate_claim(CLAIM["trim-rate-5"], mixed)
    assert res.n == 30 and "30 seeds lack" in res.note


def test_rows_of_another_campaign_or_a_missing_controller_do_not_count():
    rows = [r for r in _paper() if r["controller"] == "asmc"]
    assert evaluate_claim(CLAIM["ndo-unmoved"], rows).n == 0
    lost = {"heading_error_max_abs_deg": 0.5, "max_abs_pitch_deg": 60.0}
    rated = _rows("paper-pool-rated", "pool-heading", 60, lambda c, s: lost)
    assert evaluate_claim(CLAIM["heading-ndo-2"], rated).n == 0  # the 1.5 m/s runs are apart
    res = evaluate_claim(CLAIM["rated-speed"], rated)
    assert res.verdict == NOT_REPRODUCED and "diverges at 1.5 m/s" in res.reason


def test_cli_writes_the_table_from_campaign_folders(tmp_path, capsys):
    for name, rows in (("pc", _paper()), ("pool", _pool({"asmc": 0.033, "ndo-asmc": 0.007}))):
        (tmp_path / name).mkdir()
        pq.write_table(pa.Table.from_pylist(rows), tmp_path / name / "runs.parquet")
    out = tmp_path / "claims.md"
    assert main(["claims", str(tmp_path / "pc"), str(tmp_path / "pool"), "--out", str(out)]) == 0
    text = out.read_text()
    rows, _ = read_campaign_rows([tmp_path / "pc", tmp_path / "pool"])
    for res in evaluate(rows):  # every claim has a row with its verdict
        assert f"| {res.claim.id} |" in text and f"**{res.verdict}**" in text
    assert "`paper-claims` (x, 120 ok runs of 120)" in text and "--out" in text
    assert main(["claims", str(tmp_path / "nothing")]) == 2
