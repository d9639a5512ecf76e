"""analysis.stats.calibration on surfaces with known inverses, the PI formula, and the paper's best runs."""

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from analysis.stats.calibration import calibrate, polynomial, prediction_interval, refine
from analysis.stats.design import ccd
from analysis.stats.response_surface import fit_quadratic, fit_terms, read_runs_csv
from analysis.errors import InputError
from analysis.paths import ROOT

F5 = ["x1", "x2", "x3", "x4", "x5"]


def synthetic(fun, noise=0.01, seed=3):
    d = ccd(5, "E=ABCD", 2)
    d["phi"] = fun(d) + np.random.default_rng(seed).normal(0, noise, len(d))
    return d


def test_linear_surface_inverse_is_closed_form():
    d = synthetic(lambda d: 50 + 2 * d.x1)
    fit = fit_terms(d, ["x1"])
    b0, b1 = fit.terms["Intercept"], fit.terms["x1"]
    cal = calibrate(fit, 52.0, n_starts=20)
    best = cal.nearest.iloc[0]
    assert best.x1 == pytest.approx((52.0 - b0) / b1, abs=1e-3)
    assert np.allclose(best[["x2", "x3", "x4", "x5"]].astype(float), 0, atol=1e-3)
    assert (cal.level_set.pred.sub(52.0).abs() < 1e-3).all()
    assert (cal.level_set[F5].abs() <= cal.bound + 1e-9).all().all()


def test_sphere_nearest_distance_and_regions():
    d = synthetic(lambda d: 50 + d.x1 ** 2 + d.x2 ** 2, noise=0.001)
    fit = fit_terms(d, ["x1^2", "x2^2"])
    c0, c1 = fit.terms["Intercept"], fit.terms["x1^2"]
    cal = calibrate(fit, 51.0, n_starts=20)
    assert cal.nearest.distance.iloc[0] == pytest.approx(np.sqrt((51.0 - c0) / c1), abs=2e-3)
    far = calibrate(fit, 53.5, region="cube", n_starts=5)   # needs x1^2+x2^2 = 3.5 > 2: outside the cube
    assert not far.reachable and far.bound == 1.0
    near = calibrate(fit, 53.5, region="alpha", n_starts=20)  # inside |x| <= 1.607 (max 2*2.58)
    assert near.reachable and near.bound == pytest.approx(1.6072, abs=1e-4)


def test_prediction_interval_closed_form():
    d = synthetic(lambda d: 50 + 2 * d.x1 - d.x3 ** 2, noise=1.0)
    fit = fit_terms(d, ["x1", "x3^2"])
    X = np.column_stack([np.ones(len(d)), d.x1, d.x3 ** 2])
    s2 = np.sum(fit.residuals() ** 2) / (len(d) - 3)
    x0 = np.array([1.0, 0.3, 0.5 ** 2])
    half = stats.t.ppf(0.975, len(d) - 3) * np.sqrt(s2 * (1 + x0 @ np.linalg.inv(X.T @ X) @ x0))
    pi = prediction_interval(fit, pd.DataFrame({f: [0.0] for f in F5}).assign(x1=0.3, x3=0.5))
    assert pi.pi_width.iloc[0] == pytest.approx(2 * half)


def test_polynomial_gradient():
    d = synthetic(lambda d: 50 + d.x1 * d.x2 + d.x3 ** 2 - d.x4, noise=0.5)
    fit = fit_terms(d, ["x1", "x4", "x3^2", "x1:x2", "x2:x5"])
    f, g = polynomial(fit)
    x = np.array([0.2, -0.7, 1.1, 0.4, -0.3])
    assert f(x) == pytest.approx(fit.predict(pd.DataFrame([x], columns=F5))[0])
    num = [(f(x + 1e-6 * e) - f(x - 1e-6 * e)) / 2e-6 for e in np.eye(5)]
    assert np.allclose(g(x), num, atol=1e-6)


def test_paper_best_runs_on_refit_surface():
    t2 = read_runs_csv(str(ROOT / "studies/acerola_ccd/table2.csv"))
    fit = fit_quadratic(t2, exclude=[21])
    cal = calibrate(fit, 52.6, n_starts=20, check_runs=(16, 20, 25))
    ch = cal.checks.set_index("run")
    # the runs the paper calls best (observed within 1 % of 52.6) are predicted within their 95 % PI,
    # but the surface puts runs 16 and 25 1.5-2 deg above the target; only run 20 is predicted near it
    assert ch.target_in_pi.all()
    assert abs(ch.loc[20, "pred"] - 52.6) < 0.5
    assert ch.loc[16, "pred"] - 52.6 > 1.5 and ch.loc[25, "pred"] - 52.6 > 1.0
    # a target-angle set exists close to the centre (|x| < 0.5 coded)
    assert cal.nearest.distance.iloc[0] < 0.5


def test_refine_steps_along_the_gradient_by_the_measured_offset():
    """On a surface phi = 50 + 4 x1 + 3 x2 (fitted exactly to a 3^2 grid), a set at (0.5, 0.2) predicted 52.6
    that measured 54.6 moves by -(54.6 - 52.6) g / |g|^2 = -2 (4, 3) / 25 = (-0.32, -0.24): the surface then
    predicts 50.6 there, and with the measured offset (+2.0) the expected angle is the target. A set against
    the box is clipped; a flat surface is an error."""
    g = [(a, b) for a in (-1.0, 0.0, 1.0) for b in (-1.0, 0.0, 1.0)]
    df = pd.DataFrame({"run": range(1, 10), "x1": [a for a, _ in g], "x2": [b for _, b in g]})
    df["phi"] = 50 + 4 * df.x1 + 3 * df.x2 + 0.01 * np.array([1, -1, 0, 1, 0, -1, 0, 1, -1])
    fit = fit_terms(df, ["x1", "x2"], factors=["x1", "x2"])
    r = refine(fit, [0.5, 0.2], 54.6, 52.6, bound=1.5).iloc[0]
    f_x = 50 + 4 * 0.5 + 3 * 0.2
    gx, gy = fit.terms["x1"], fit.terms["x2"]
    step = (54.6 - 52.6) / (gx ** 2 + gy ** 2)
    assert r["x1"] == pytest.approx(0.5 - step * gx, abs=1e-4) and r["x2"] == pytest.approx(0.2 - step * gy, abs=1e-4)
    assert r["offset"] == pytest.approx(54.6 - f_x, abs=0.01) and r["expected"] == pytest.approx(52.6, abs=0.01)
    assert refine(fit, [1.4, 0.0], 30.0, 52.6, bound=1.5).iloc[0]["x1"] == 1.5
    flat = fit_terms(df.assign(phi=50.0 + 0.01 * np.arange(9) % 2), [], factors=["x1", "x2"])
    with pytest.raises(InputError, match="flat"):
        refine(flat, [0.0, 0.0], 54.0, 52.6, bound=1.5)
