"""analysis.stats.estimator_comparison on hand-made readings with known errors and rankings."""
import math

import pandas as pd
import pytest

from analysis.stats.estimator_comparison import estimator_table, spread_per_run

RUNS = pd.DataFrame({
    "run": [1, 2, 3, 4],
    "free_surface": [40.0, 50.0, 60.0, 45.0],
    "offset": [45.0, 55.0, 65.0, 50.0],          # free_surface + 5 on every run: same ranking
    "reversed": [60.0, 50.0, 40.0, 55.0],        # the opposite ranking
    "edem": [41.0, 49.0, 62.0, 30.0],
    "consistent": [True, True, True, False],     # run 4 flagged: no error counted there
})


def test_errors_over_consistent_runs_and_rankings_over_all():
    t = estimator_table(RUNS, ["free_surface", "offset", "reversed"]).set_index("estimator")
    # free_surface - EDEM on runs 1-3: -1, +1, -2
    assert t.loc["free_surface", "n_consistent"] == 3
    assert t.loc["free_surface", "bias_deg"] == pytest.approx(-2.0 / 3)
    assert t.loc["free_surface", "rmse_deg"] == pytest.approx(math.sqrt((1 + 1 + 4) / 3))
    assert t.loc["offset", "bias_deg"] == pytest.approx(5 - 2.0 / 3)
    assert t.loc["offset", "offset_from_reference_deg"] == pytest.approx(5.0)
    assert t.loc["offset", "rank_correlation"] == pytest.approx(1.0)
    assert t.loc["reversed", "rank_correlation"] == pytest.approx(-1.0)
    assert t.loc["free_surface", "n_runs"] == 4


def test_spread_is_largest_minus_smallest_per_run():
    s = spread_per_run(RUNS, ["free_surface", "offset", "reversed"])
    assert s.to_dict() == {1: 20.0, 2: 5.0, 3: 25.0, 4: 10.0}
