"""Table 2's sigma column from sigma% = (phi_exp - phi)/phi_exp*100."""
import numpy as np
import pandas as pd
import pytest

from analysis.stats.error_metrics import rounding_tolerance, sigma_pct

from analysis.paths import ROOT as PROJECT_ROOT
T2 = pd.read_csv(PROJECT_ROOT / "studies/acerola_ccd/table2.csv", comment="#")


def test_sigma_sign_and_value():
    assert sigma_pct(50.0, 52.6) == pytest.approx(100 * 2.6 / 52.6)
    assert sigma_pct(60.0, 52.6) < 0


def test_52_56_reproduces_table2_sigma_except_run26_sign():
    diff = np.abs(sigma_pct(T2.phi, 52.56) - T2.sigma_pct)
    # 24 of 28 rows agree to 0.01; all but run 26 agree within the printed rounding (0.0145)
    assert (diff <= 0.01).sum() == 24
    ok = diff <= rounding_tolerance(52.56)
    assert list(T2.run[~ok]) == [26]
    # run 26 (phi 53.11 > 52.56) is printed +1.05; the formula gives -1.05: a sign slip in the paper
    r26 = T2[T2.run == 26].iloc[0]
    assert sigma_pct(r26.phi, 52.56) == pytest.approx(-r26.sigma_pct, abs=0.01)


def test_52_6_does_not_reproduce_sigma():
    diff = np.abs(sigma_pct(T2.phi, 52.6) - T2.sigma_pct)
    assert (diff > 0.01).sum() == 28          # wrong by more than 0.01 in every row
    assert (diff > rounding_tolerance(52.6)).sum() >= 27
