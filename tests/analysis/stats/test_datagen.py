"""Test-data generator: CCD sizes and alpha, Eq. 13 base, injected effects in closed form."""
import math
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest

from analysis.stats.datagen import design, generate
from analysis.errors import InputError
from analysis.paths import ROOT as PROJECT_ROOT

ROOT = str(PROJECT_ROOT)


@pytest.mark.parametrize("k,F", [(2, 4), (3, 8), (4, 16), (5, 16), (6, 32)])
def test_design_size_and_orthogonal_alpha(k, F):
    d = design(k)
    n0 = 2 if k == 5 else 4
    N = F + 2 * k + n0
    assert len(d) == N
    alpha = (F * (math.sqrt(N) - math.sqrt(F)) ** 2 / 4) ** 0.25
    X = d[[f"x{i + 1}" for i in range(k)]].to_numpy()
    assert np.abs(X).max() == pytest.approx(alpha, abs=1e-12)
    assert np.allclose(X.T @ X, np.diag(np.diag(X.T @ X)))  # linear columns orthogonal


def test_k5_design_is_the_papers_table2():
    t2 = pd.read_csv(f"{ROOT}/studies/acerola_ccd/table2.csv")
    d = design(5)
    cols = [f"x{i}" for i in range(1, 6)]
    assert np.allclose(d[cols].to_numpy(), t2[cols].to_numpy(), atol=5e-4)


def paper_eq13():
    """The acerola paper's Eq. 13 as regression coefficients (study.toml [paper.surface])."""
    from analysis.stats.paper import printed_surface
    from analysis.study.definition import load_study
    return printed_surface(load_study(f"{ROOT}/studies/acerola_ccd")).terms()


def test_paper_base_is_eq13_without_noise():
    PAPER_EQ13 = paper_eq13()
    df, _ = generate(5, "none", noise=0.0, seed=3, base="paper", shuffle=False, base_terms=PAPER_EQ13)
    centre = df[(df[[f"x{i}" for i in range(1, 6)]] == 0).all(axis=1)]
    assert np.allclose(centre["phi"], 54.731)
    r21 = df[df.run == 21].iloc[0]   # x3 = -alpha: b0 + b33 x3^2
    assert r21.phi == pytest.approx(54.731 - 8.502 * r21.x3 ** 2, abs=1e-3)
    r1 = df[df.run == 1].iloc[0]     # (-1,-1,-1,-1,+1)
    expect = (54.731 + 1.066 - 4.021 + 1.691 - 8.502 + 1.156 + 1.588 - 0.15 + 1.632 + 1.214)
    assert r1.phi == pytest.approx(expect, abs=1e-3)
    assert PAPER_EQ13["x1:x2"] == pytest.approx(1.156)


@pytest.mark.parametrize("kind,factor,level,run", [("cubic", "x3", None, None), ("threshold", "x2", -0.5, None),
                                                   ("outlier", None, None, 7), ("aliased", "x1:x2:x4", None, None),
                                                   ("run_order", None, None, None)])
def test_injected_effect_closed_form(kind, factor, level, run):
    S = 2.5
    base, _ = generate(5, "none", noise=0.0, seed=11)
    df, inj = generate(5, kind, factor, S, noise=0.0, seed=11, level=level, run=run)
    d = (df.phi - base.phi).to_numpy()
    if kind == "cubic":
        expect = S * df.x3 ** 3
    elif kind == "threshold":
        expect = S * np.maximum(0.0, -0.5 - df.x2)
    elif kind == "outlier":
        expect = S * (df.run == 7)
    elif kind == "aliased":
        expect = S * df.x1 * df.x2 * df.x4
    else:
        expect = S * ((df.order - 1) / (len(df) - 1) - 0.5)
        assert d.max() == pytest.approx(S / 2, abs=1e-3) and d.min() == pytest.approx(-S / 2, abs=1e-3)
    assert np.allclose(d, np.asarray(expect, float), atol=2e-4)


def test_order_shuffled_or_standard_and_seeded():
    a, _ = generate(4, "none", seed=5)
    b, _ = generate(4, "none", seed=5)
    c, _ = generate(4, "none", seed=5, shuffle=False)
    assert sorted(a.order) == list(range(1, len(a) + 1)) and list(a.order) != list(range(1, len(a) + 1))
    assert a.equals(b)
    assert list(c.order) == list(range(1, len(c) + 1))


def test_extra_axial_adds_levels():
    d = design(3, extra_axial=(0.5,))
    assert len(d) == 8 + 6 + 4 + 6
    assert len(np.unique(d.x2.round(6))) == 7


@pytest.mark.parametrize("kw", [dict(k=7), dict(k=5, kind="cubic", factor="x9"), dict(k=2, kind="aliased"),
                                dict(k=5, kind="wobble"), dict(k=5, kind="outlier", run=99), dict(k=4, base="paper")])
def test_bad_generator_input(kw):
    with pytest.raises(InputError):
        generate(**kw)


def test_cli_generate(tmp_path):
    out = tmp_path / "g.csv"
    p = subprocess.run([sys.executable, "-m", "analysis", "generate", "--k", "3", "--kind", "cubic", "--factor", "x2",
                        "--size", "2", "--noise", "0.5", "--seed", "1", "--out", str(out)], cwd=ROOT,
                       capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    df = pd.read_csv(out)
    assert list(df.columns) == ["run", "x1", "x2", "x3", "phi", "order"] and len(df) == 18
    p = subprocess.run([sys.executable, "-m", "analysis", "generate", "--k", "7", "--kind", "none", "--out",
                        str(out)], cwd=ROOT, capture_output=True, text=True)
    assert p.returncode == 2 and p.stderr.count("\n") == 1 and "between 2 and 6" in p.stderr
