"""analysis.stats.design: the orthogonal CCD from its definition vs Table 2 and Table 3."""

import numpy as np
import pandas as pd
import pytest

from analysis.stats.design import ccd, design_from_study, fractional_factorial, orthogonal_alpha
from analysis.errors import InputError
from analysis.stats.response_surface import model_matrix, quadratic_terms
from analysis.study.definition import load_study
from analysis.paths import ROOT

T2 = pd.read_csv(ROOT / "studies/acerola_ccd/table2.csv", comment="#")
X5 = ["x1", "x2", "x3", "x4", "x5"]


def test_alpha_formula():
    a = orthogonal_alpha(16, 28)
    assert round(a, 3) == 1.607
    # orthogonality condition for the centred squares: F*N = (F + 2 alpha^2)^2
    assert 16 * 28 == pytest.approx((16 + 2 * a ** 2) ** 2)
    # a full 2^2 with 1 centre point: alpha = 1 (the classical result)
    assert orthogonal_alpha(4, 9) == pytest.approx(1.0)


def test_equals_table2_coded_matrix():
    d = ccd(5, "E=ABCD", 2)
    assert list(d.run) == list(T2.run)
    assert np.abs(d[X5].to_numpy() - T2[X5].to_numpy()).max() < 5e-4  # Table 2 prints 3 decimals
    core = d[d.point == "factorial"]
    assert (core.x5 == core.x1 * core.x2 * core.x3 * core.x4).all()


def orthogonality_gram(d, factors):
    M = model_matrix(d, quadratic_terms(factors))
    for f in factors:  # centre the square columns, as the orthogonal CCD's promise is about those
        M[f"{f}^2"] -= M[f"{f}^2"].mean()
    G = M.to_numpy().T @ M.to_numpy()
    return G - np.diag(np.diag(G))


def test_quadratic_model_columns_orthogonal():
    off = orthogonality_gram(ccd(5, "E=ABCD", 2), X5)
    assert np.abs(off).max() < 1e-9
    # with Table 2's rounded alpha the columns are orthogonal only approximately
    assert np.abs(orthogonality_gram(T2, X5)).max() < 0.01
    # a resolution III core (E=AB) aliases x5 with x1:x2: not orthogonal
    assert np.abs(orthogonality_gram(ccd(5, "E=AB", 2), X5)).max() > 1


def test_generic_full_factorial_and_sign():
    X = fractional_factorial(3)
    assert X.tolist()[:2] == [[-1, -1, -1], [-1, -1, 1]]  # first factor slowest
    Y = fractional_factorial(4, ["D=-ABC"])
    assert (Y[:, 3] == -Y[:, 0] * Y[:, 1] * Y[:, 2]).all()
    d = ccd(3, (), 6)
    assert len(d) == 8 + 6 + 6 and d.x1.abs().max() == pytest.approx(orthogonal_alpha(8, 20))
    with pytest.raises(InputError):
        fractional_factorial(5, ["E=ABXD"])


def test_design_from_study_decodes_to_table3():
    d = design_from_study(load_study(ROOT / "studies/acerola_ccd"))
    assert d.shear_modulus.min() == pytest.approx(1.178e6, abs=500)
    assert d.shear_modulus.max() == pytest.approx(1.082e7, abs=5e3)
    assert sorted(set(np.round(d.restitution, 3))) == [0.018, 0.2, 0.5, 0.8, 0.982]
    assert sorted(set(np.round(d.rolling_friction, 3))) == [0.004, 0.05, 0.125, 0.2, 0.246]
    assert sorted(set(np.round(d.interface_energy, 3))) == [0.002, 0.024, 0.06, 0.096, 0.118]
    r1 = d.iloc[0]
    assert (r1.shear_modulus, r1.restitution, r1.static_friction, r1.rolling_friction, r1.interface_energy) == \
        pytest.approx((3e6, 0.2, 0.2, 0.05, 0.096))
