"""The paper's Eq. 13 against its own Table 2: which printed coefficients a refit reproduces, and R2s.

Expected values come from the paper (Eq. 13, Table 2) and from closed-form least-squares contrasts
computed here with numpy, not from the code under test. The printed surface and the removed run are the acerola
study's data (study.toml [paper], [paper.surface]).
"""

import numpy as np
import pandas as pd
import pytest

from analysis.stats import paper
from analysis.stats.paper import orthogonal_terms
from analysis.paths import ROOT
from analysis.study.definition import load_study

STUDY = load_study(ROOT / "studies/acerola_ccd")
PRINTED = paper.printed_surface(STUDY)
T2 = pd.read_csv(ROOT / "studies/acerola_ccd/table2.csv", comment="#")
NO21 = T2[T2.run != 21]
FACTORS = ["x1", "x2", "x3", "x4", "x5"]


def compare(table):
    """The paper's procedure on its table, its removed run 21 left out."""
    return paper.compare(table, PRINTED, (21,))


def eq13_by_hand(d):
    """Eq. 13 written out term by term (X'BX counts each off-diagonal B_ij twice)."""
    x1, x2, x3, x4, x5 = (d[c].to_numpy() for c in ["x1", "x2", "x3", "x4", "x5"])
    return (54.731 - 1.066 * x2 + 4.021 * x4 + 1.691 * x1 ** 2 - 8.502 * x3 ** 2 + 2 * 0.578 * x1 * x2
            + 2 * 0.794 * x1 * x3 - 2 * 0.075 * x2 * x4 - 2 * 0.816 * x2 * x5 - 2 * 0.607 * x4 * x5)


def r2(y, p):
    return 1 - np.sum((y - p) ** 2) / np.sum((y - np.mean(y)) ** 2)


def contrast(d, cols):
    """Least-squares coefficient of an orthogonal column: sum(c*y)/sum(c^2)."""
    c = np.prod([d[k].to_numpy() for k in cols], axis=0)
    return float(np.sum(c * d.phi) / np.sum(c ** 2))


def test_eq13_matrix_form_equals_written_out():
    assert np.allclose(PRINTED.predict(T2), eq13_by_hand(T2))


def test_printed_eq13_r2_is_0137_on_27_runs_not_0915():
    p = eq13_by_hand(T2)
    m = T2.run != 21
    assert r2(T2.phi[m], p[m]) == pytest.approx(0.137, abs=5e-4)   # run 21 excluded, as the paper says
    assert r2(T2.phi, p) == pytest.approx(0.500, abs=5e-4)         # all 28: run 21's variance inflates R2
    assert PRINTED.r2_claimed == 0.915 and r2(T2.phi[m], p[m]) < 0.2


def test_refit_reproduces_orthogonal_terms():
    c = compare(T2)
    got = {r["term"]: r for r in c.rows}
    # closed-form contrasts on the 27 runs; matrix form halves interactions
    for term, cols, printed, half in [("x2", ["x2"], -1.066, 1), ("x4", ["x4"], 4.021, 1),
                                      ("x1:x2", ["x1", "x2"], 0.578, 2), ("x2:x5", ["x2", "x5"], -0.816, 2),
                                      ("x4:x5", ["x4", "x5"], -0.607, 2)]:
        ls = contrast(NO21, cols) / half
        assert abs(ls - printed) <= 0.001, term          # printed value is the LS contrast (truncated)
        assert got[term]["refit"] == pytest.approx(ls)
        assert got[term]["reproduced"] and got[term]["orthogonal"]
    assert set(c.reproduced()) == {"x2", "x4", "x1:x2", "x2:x5", "x4:x5"}


def test_x3_terms_and_two_orthogonal_interactions_not_reproduced():
    c = compare(T2)
    got = {r["term"]: r for r in c.rows}
    # x1:x3 and x2:x4 are orthogonal contrasts too, yet the printed values are not theirs
    assert contrast(NO21, ["x1", "x3"]) / 2 == pytest.approx(-0.512, abs=1e-3)   # printed +0.794
    assert contrast(NO21, ["x2", "x4"]) / 2 == pytest.approx(-0.503, abs=1e-3)   # printed -0.075
    assert {"x1:x3", "x2:x4"} <= set(orthogonal_terms(NO21, FACTORS))
    # x3 (printed 0) is kept with a tiny p; x3^2 is about half the printed -8.502
    assert got["x3"]["refit_p"] < 1e-4 and got["x3"]["refit"] == pytest.approx(3.469, abs=1e-3)
    assert got["x3^2"]["refit"] == pytest.approx(-4.654, abs=1e-3)
    assert set(c.not_reproduced()) == {"Intercept", "x1", "x3", "x1^2", "x3^2", "x1:x3", "x2:x4"}
    # without run 21 the x3 column is not orthogonal (x3 = -alpha only there)
    assert "x3" not in orthogonal_terms(NO21, FACTORS) and "x3" in orthogonal_terms(T2, FACTORS)


def test_refit_r2_about_093_on_27_runs():
    c = compare(T2)
    assert c.refit.n == 27 and c.refit.excluded == [21]
    assert c.refit.r2 == pytest.approx(0.928, abs=5e-4)
    rows = {(r["what"], r["runs"]): r["r2"] for r in c.r2_rows}
    assert rows[("printed Eq. 13", "27 runs (run 21 excluded)")] == pytest.approx(0.137, abs=5e-4)
    # the refit's R2 from its residuals, by hand
    p = c.refit.predict(NO21)
    assert r2(NO21.phi.to_numpy(), p) == pytest.approx(c.refit.r2)


def test_study_data_names_the_removed_run_in_the_labels():
    """The run-set labels come from the table and the removed runs, not from the code."""
    c = compare(T2)
    runs = {r["runs"] for r in c.r2_rows}
    assert {"all 28 runs", "27 runs (run 21 excluded)", "20 consistent runs (all * runs excluded)"} <= runs
    assert c.removed_axial == ("x3", "-") and c.n_centre == 2
    other = paper.compare(T2, PRINTED, (5, 21))
    assert "26 runs (runs 5, 21 excluded)" in {r["runs"] for r in other.r2_rows} and other.removed_axial is None
    md = paper.markdown(c, study_ref="studies/x", factor_names=["a_b", "c", "d", "e", "f"])
    assert "run 21 excluded (n = 27)" in md and "Run 21 is the x3 = -alpha point" in md and "= a b, c," in md
    assert "pure error from the 2 centre runs, 1 df" in md
