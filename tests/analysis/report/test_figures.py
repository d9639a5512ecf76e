"""analysis.report.figures: each figure is written as a PNG; factor ranking and t critical value."""
import numpy as np
import pytest
from scipy import stats

from analysis.stats.design import ccd
from analysis.report.figures import most_significant_factors, t_critical, write_all
from analysis.stats.response_surface import fit_quadratic, fit_terms, quadratic_terms


def fitted():
    d = ccd(5, "E=ABCD", 2)
    d["phi"] = 50 + 5 * d.x3 - 3 * d.x5 ** 2 + 0.3 * d.x1 + np.random.default_rng(0).normal(0, 0.4, len(d))
    return d


def test_write_all_pngs(tmp_path):
    d = fitted()
    fit = fit_quadratic(d)
    full = fit_terms(d, quadratic_terms(fit.factors))
    paths = write_all(fit, tmp_path, target=52.0, pareto_fit=full)
    assert [p.name for p in paths] == ["pareto.png", "parity.png", "residuals.png", "contour.png"]
    for p in paths:
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and p.stat().st_size > 10_000


def test_most_significant_and_tcrit():
    fit = fit_quadratic(fitted())
    assert set(most_significant_factors(fit, 2)) == {"x3", "x5"}
    assert t_critical(fit, 0.1) == pytest.approx(stats.t.ppf(0.95, fit.results.df_resid))
