"""Which measurement to make next: the pooled SE and the spread with known numbers, and on the committed acerola
family the ranking the issue reads off its runs (the flowing-layer depth of the runs already made separates the
three confirmed sets; the angle at 10 rpm does so only at z ~2.5)."""
import math

import pytest

from analysis.paths import ROOT
from analysis.results.next_measurement import rank, set_stats, spread_of
from analysis.study.definition import load_study


def test_set_stats_pool_the_fill_to_fill_sd_over_the_sets():
    per_set = [[(1.0, math.nan), (3.0, math.nan)], [(10.0, math.nan), (10.0, math.nan), (13.0, math.nan)], [(5.0, math.nan)]]
    st = set_stats(per_set)
    # squared deviations 2 + 6 over 1 + 2 degrees of freedom
    pooled = math.sqrt(8.0 / 3.0)
    assert st[0]["se"] == pytest.approx(pooled / math.sqrt(2)) and st[1]["se"] == pytest.approx(pooled / math.sqrt(3))
    assert st[2]["se"] == pytest.approx(pooled) and st[2]["mean"] == 5.0      # one run: the pooled sd
    # a run's own SE counts when larger
    st = set_stats([[(0.0, 5.0), (0.1, 5.0)], [(1.0, 5.0), (1.1, 5.0)]])
    assert st[0]["se"] == pytest.approx(math.sqrt(50.0) / 2)


def test_spread_z_and_the_closest_pair():
    pts = [{"n": 3, "mean": 0.0, "se": 0.1}, {"n": 3, "mean": 1.0, "se": 0.1}, {"n": 3, "mean": 1.2, "se": 0.1}]
    sp = spread_of(pts, [1, 2, 3])
    assert sp["spread"] == pytest.approx(1.2) and sp["z"] == pytest.approx(1.2 / math.hypot(0.1, 0.1))
    assert sp["closest_pair_z"] == pytest.approx(0.2 / math.hypot(0.1, 0.1))
    assert (sp["high_set"], sp["low_set"]) == (3, 1)
    assert spread_of([{"n": 1, "mean": 0.0, "se": math.nan}, pts[1]], [1, 2]) is None


def test_the_acerola_family_is_told_apart_by_the_depth_of_its_own_runs():
    rec = rank(load_study(ROOT / "studies/acerola_ccd"))
    best = rec["best"]
    assert (best["observable"], best["preset"], best["extra_runs"]) == ("flowing_layer_depth_dp", "paper_eq7", 0)
    assert best["z"] > 10 and best["closest_pair_z"] >= 2.0
    assert 0.55 < best["spread"] < 0.8                  # sets 1 and 3: 3.37-3.46 vs 4.04-4.11 d_p
    # the angle at the calibration's own speed is what was calibrated on: not ranked
    assert not any(e["observable"] == "dynamic_angle_deg" and e["preset"] == "paper_eq7" for e in rec["ranked"])
    slow = next(e for e in rec["ranked"] if e["observable"] == "dynamic_angle_deg" and e["preset"] == "paper_eq7_10rpm")
    assert 1.5 < slow["spread"]["z"] < 4 and slow["extra_runs"] == 3
    zs = [e["spread"]["z"] for e in rec["ranked"]]
    assert zs == sorted(zs, reverse=True)
