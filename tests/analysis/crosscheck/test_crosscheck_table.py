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
