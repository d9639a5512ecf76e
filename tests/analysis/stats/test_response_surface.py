"""analysis.stats.response_surface against closed forms: exact polynomials, brute-force LOO, hand F test."""
import numpy as np
import pandas as pd
import pytest
from scipy import stats

from analysis.stats.design import ccd
from analysis.errors import InputError
from analysis.stats.response_surface import (backward_eliminate, fit_quadratic, fit_terms, matrix_form,
                                             model_matrix, quadratic_terms)

F5 = ["x1", "x2", "x3", "x4", "x5"]


def design5():
    return ccd(5, "E=ABCD", 2)


def test_quadratic_terms_order_and_count():
    t = quadratic_terms(["x1", "x2", "x3"])
    assert t == ["x1", "x2", "x3", "x1^2", "x2^2", "x3^2", "x1:x2", "x1:x3", "x2:x3"]
    assert len(quadratic_terms(F5)) == 5 + 5 + 10


def test_model_matrix_columns():
    df = pd.DataFrame({"x1": [1.0, 2.0], "x2": [3.0, -1.0], "z": [7.0, 8.0]})
    M = model_matrix(df, ["x1", "x1^2", "x1:x2", "x2^3", "z"])
    assert list(M.columns) == ["Intercept", "x1", "x1^2", "x1:x2", "x2^3", "z"]
    assert M.loc[1].tolist() == [1.0, 2.0, 4.0, -2.0, -1.0, 8.0]
    with pytest.raises(InputError):
        model_matrix(df, ["x9"])


def test_exact_quadratic_recovered_and_matrix_form():
    d = design5()
    X = d[F5].to_numpy()
    b0, b = 50.0, np.array([1.0, -2.0, 0.5, 3.0, 0.0])
    B = np.zeros((5, 5)); B[0, 0] = 1.5; B[2, 2] = -4.0; B[0, 1] = B[1, 0] = 0.3; B[3, 4] = B[4, 3] = -0.6
    d["phi"] = b0 + X @ b + np.einsum("ni,ij,nj->n", X, B, X)
    fit = fit_terms(d, quadratic_terms(F5))
    assert fit.r2 == pytest.approx(1.0)
    assert fit.terms["x1:x2"] == pytest.approx(0.6)      # full coefficient = 2 * B[0,1]
    assert fit.terms["x3^2"] == pytest.approx(-4.0)
    c0, cb, cB = matrix_form(fit)
    assert c0 == pytest.approx(b0) and np.allclose(cb, b) and np.allclose(cB, B, atol=1e-9)
    assert np.allclose(fit.predict(d), d["phi"])


def test_press_and_loo_match_brute_force():
    rng = np.random.default_rng(1)
    d = design5()
    d["phi"] = 50 + 2 * d.x1 - d.x3 ** 2 + rng.normal(0, 1.0, len(d))
    terms = ["x1", "x3", "x3^2", "x1:x2"]
    fit = fit_terms(d, terms)
    press = 0.0
    for i in range(len(d)):
        f = fit_terms(d.drop(index=i), terms)
        press += (d.phi[i] - f.predict(d.iloc[[i]])[0]) ** 2
    sst = ((d.phi - d.phi.mean()) ** 2).sum()
    assert fit.loo_rmse == pytest.approx(np.sqrt(press / len(d)))
    assert fit.r2_pred == pytest.approx(1 - press / sst)
    r = d.phi - fit.predict(d)
    assert fit.rmse == pytest.approx(np.sqrt(np.mean(r ** 2)))
    assert fit.max_abs == pytest.approx(np.abs(r).max())
    k = len(terms) + 1
    assert fit.r2_adj == pytest.approx(1 - (1 - fit.r2) * (len(d) - 1) / (len(d) - k))


def test_lack_of_fit_by_hand():
    # two-factor design with 3 replicated settings; model linear, truth quadratic
    x = np.array([-1, -1, 0, 0, 0, 1, 1, 1, 0.5])
    y = np.array([1.0, 1.4, 3.0, 3.2, 2.7, 1.1, 0.8, 1.3, 2.5])
    d = pd.DataFrame({"x1": x, "phi": y})
    fit = fit_terms(d, ["x1"])
    sse = float(np.sum(fit.residuals() ** 2))
    groups = [y[x == v] for v in (-1, 0, 1)]
    ss_pe = sum(((g - g.mean()) ** 2).sum() for g in groups)
    df_pe = sum(len(g) - 1 for g in groups)  # 1 + 2 + 2
    df_lof = (len(y) - 2) - df_pe
    F = ((sse - ss_pe) / df_lof) / (ss_pe / df_pe)
    assert fit.lack_of_fit_p == pytest.approx(stats.f.sf(F, df_lof, df_pe))
    assert fit.lack_of_fit_p < 0.05  # curvature is real here
    d2 = pd.DataFrame({"x1": [0.0, 1, 2, 3, 4], "phi": [1.0, 2.1, 2.9, 4.2, 5.0]})
    assert fit_terms(d2, ["x1"]).lack_of_fit_p is None  # no replicates


def test_backward_elimination_drops_noise_and_hierarchy():
    rng = np.random.default_rng(7)
    d = design5()
    d["phi"] = 50 + 4 * d.x4 + 3 * d.x1 * d.x2 + rng.normal(0, 0.3, len(d))
    kept = backward_eliminate(d, quadratic_terms(F5), alpha=0.1)
    assert "x4" in kept and "x1:x2" in kept
    assert "x1" not in kept or "x2" not in kept  # main effects of a pure interaction are noise
    kept_h = backward_eliminate(d, quadratic_terms(F5), alpha=0.1, hierarchical=True)
    assert {"x1", "x2", "x1:x2", "x4"} <= set(kept_h)
    kept_k = backward_eliminate(d, quadratic_terms(F5), alpha=0.1, keep=("x5^2",))
    assert "x5^2" in kept_k


def test_fit_quadratic_exclude_and_errors():
    d = design5()
    d["phi"] = 50 + d.x1 + np.random.default_rng(0).normal(0, 0.5, len(d))
    fit = fit_quadratic(d, exclude=[21])
    assert fit.n == 27 and fit.excluded == [21]
    with pytest.raises(InputError, match="unknown run"):
        fit_quadratic(d, exclude=[99])
    with pytest.raises(InputError, match="too few runs"):
        fit_terms(d.iloc[:10], quadratic_terms(F5))
    bad = d.astype({"phi": object}); bad.loc[3, "phi"] = "abc"
    with pytest.raises(InputError, match="row 4"):
        fit_quadratic(bad)
