"""The cross-check table (analysis.crosscheck.table): flags, pair effects, comparisons; points without a run
are blank and marked, never filled in."""
import math

import numpy as np
import pandas as pd
import pytest

from analysis.crosscheck import table
from analysis.paths import ROOT
from analysis.study.definition import load_study


def test_short_flags():
    assert table.short_flags("inconsistent", "bed slips on the wall: wall-layer rotation 0.30 of the drum's") == "slip"
    assert table.short_flags("inconsistent", "bed not settled at t=1.00 s; no steady state within 2.5 s") == \
        "unsettled,unsteady"
    assert table.short_flags("failed", "") == "failed"
    assert table.short_flags("ok", "") == ""


def test_pair_effects_and_comparisons_on_known_numbers():
    df = pd.DataFrame({"run": [23, 24, 27], "edem": [47.5, 64.0, 53.6], "code": [49.5, 54.6, math.nan]})
    e = table.pair_effects(df, 23, 24, ["edem", "code"])
    assert e["edem"] == pytest.approx(16.5) and e["code"] == pytest.approx(5.1)
    c = table.comparisons(df, "edem", "code")
    assert c["n"] == 2 and c["runs"] == [23, 24]
    assert c["mean"] == pytest.approx((2.0 - 9.4) / 2)
    assert c["rmse"] == pytest.approx(math.sqrt((2.0 ** 2 + 9.4 ** 2) / 2))


def test_a_point_never_run_in_liggghts_is_pending_not_a_number():
    study = load_study(ROOT / "studies" / "acerola_ccd")
    df = table.build_table(study, points=(1,))
    r = df.iloc[0]
    assert r["edem"] == pytest.approx(46.24)                     # Table 2, run 1
    assert not np.isfinite(r["liggghts_cdt"]) and r["liggghts_cdt_flags"] == "pending"
    assert "| 1 |" in table.markdown(df, study)


def test_a_failed_point_is_marked_failed_in_the_cost_table_not_nan():
    """A LIGGGHTS point that ran but gave no angle (run 4's incomplete fill, committed as failed): its cost row
    says so and prints no 'nan'."""
    study = load_study(ROOT / "studies" / "acerola_ccd")
    df = table.build_table(study, points=(4,))
    r = df.iloc[0]
    assert r["liggghts_cdt_flags"] == "failed" and not np.isfinite(r["liggghts_cdt"])
    md = table.markdown(df, study)
    cost = md.split("## LIGGGHTS points: bed and cost", 1)[1]
    row = next(ln for ln in cost.splitlines() if ln.startswith("| 4 | LIGGGHTS cdt |"))
    assert "(failed: no angle)" in row and "nan" not in row


def _summary(run, date, wall, end_s, steps, **extra):
    return {"run": run, "date": date, "wall_time_s": wall, "phases": {"end_s": end_s}, "steps": steps, **extra}


def test_side_by_side_pairs_only_runs_that_ran_at_the_same_time():
    """A YADE run 12:05-12:30 (1500 s, 3.3 simulated s, 66000 steps) and a LIGGGHTS point 12:15-12:20 (300 s,
    4.0 s, 174000 steps) of the same design point: ratios by hand 1500 / 300 = 5, (1500 / 3.3) / (300 / 4) =
    6.06, (1500 / 66000) / (300 / 174000) = 13.18. An hour apart, another point, or only 90 % covered: no pair."""
    yade = _summary(26, "2026-12-16T12:30:00+0000", 1500.0, 3.3, 66000, preset="paper_eq7")
    lig = _summary(26, "2026-12-16T12:20:00+0000", 300.0, 4.0, 174000, nice=10)
    p = table.side_by_side(yade, lig)
    assert p["overlap"] == pytest.approx(1.0) and p["ratio_per_run"] == pytest.approx(5.0)
    assert p["ratio_per_simulated_s"] == pytest.approx((1500 / 3.3) / (300 / 4.0))
    assert p["ratio_per_step"] == pytest.approx((1500 / 66000) / (300 / 174000))
    assert table.side_by_side(yade, dict(lig, date="2026-12-16T11:20:00+0000")) is None
    assert table.side_by_side(yade, dict(lig, run=25)) is None
    # LIGGGHTS 12:02-12:07: 2 of its 5 minutes inside the YADE run (from 12:05); 12:04:30-12:09:30: 270 s of 300
    # (90 %, below the 95 % rule); 12:04:45-12:09:45: 285 of 300 (95 %), a pair
    assert table.side_by_side(yade, dict(lig, date="2026-12-16T12:07:00+0000")) is None
    assert table.side_by_side(yade, dict(lig, date="2026-12-16T12:09:30+0000")) is None
    assert table.side_by_side(yade, dict(lig, date="2026-12-16T12:09:45+0000"))["overlap"] == pytest.approx(285 / 300)
    lines = table.side_by_side_lines([p])
    assert any(ln.startswith("| 26 | paper_eq7 | 1500 (3.30, 66000) | 300 (4.00, 174000) | 5.00 | 6.06 | 13.18 | 10 | 100 % |")
               for ln in lines)
    assert table.side_by_side_lines([]) == []


def test_the_table_takes_every_finished_liggghts_point():
    study = load_study(ROOT / "studies" / "acerola_ccd")
    pts = table.points_with_results(study)
    assert pts[:len(table.DEFAULT_POINTS)] == table.DEFAULT_POINTS and len(set(pts)) == len(pts)


def test_roles_name_axial_points_by_their_factor():
    assert table.role(26, {"x1": 0, "x2": 0, "x3": 0, "x4": 0, "x5": 1.607}) == "gamma axial high"
    assert table.role(17, {"x1": -1.607, "x2": 0, "x3": 0, "x4": 0, "x5": 0}) == "G axial low"
    assert table.role(24, {"x1": 0, "x2": 0, "x3": 0, "x4": 1.607, "x5": 0}) == "mu_r axial high"
    assert table.role(2, {"x1": -1, "x2": -1, "x3": -1, "x4": 1, "x5": -1}) == "factorial: mu_s 0.2 (*), high mu_r"
