"""Residual diagnosis: each kind found and named on generated data, 'none' on noise, bad input."""
import itertools
import json
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest

from analysis.stats.datagen import generate
from analysis.stats.diagnosis import diagnose, run_diagnosis
from analysis.errors import InputError
from analysis.stats.response_surface import fit_terms, quadratic_terms
from analysis.paths import ROOT as PROJECT_ROOT

ROOT = str(PROJECT_ROOT)
MC = 400  # Monte-Carlo draws: enough for p near 0.05 to +-0.011 (1 SD), fast


def _diag(df, **kw):
    return diagnose(df, n_mc=MC, **kw)


def _improved(r):
    b, a = r["baseline"], r["augmented"]
    assert a["loo_rmse"] < b["loo_rmse"] and a["rmse"] < b["rmse"]
    assert a["evaluated_on_runs"] == b["evaluated_on_runs"]


@pytest.mark.parametrize("factor,seed", [("x3", 1), ("x5", 2), ("x1", 4)])
def test_cubic_named(factor, seed):
    df, _ = generate(5, "cubic", factor, 3.0, 1.0, seed)
    r = _diag(df)
    assert r["effect"]["kind"] == "cubic" and r["effect"]["factors"] == [factor]
    assert r["effect"]["p_value"] <= r["alpha"]
    assert f"{factor}^3" in r["augmented"]["terms"]
    _improved(r)


@pytest.mark.parametrize("k,run,seed", [(4, 5, 0), (4, 12, 2), (5, 27, 1)])   # factorial, factorial, centre
def test_outlier_named(k, run, seed):
    """(In the k=5 design a core-run outlier is masked: its 16 runs carry 16 model columns.)"""
    df, _ = generate(k, "outlier", size=14.0, noise=1.0, seed=seed, run=run)
    r = _diag(df)
    assert r["effect"]["kind"] == "outlier" and r["effect"]["runs"] == [run]
    assert run not in r["augmented"]["evaluated_on_runs"]       # same runs: the outlier's own is left out
    _improved(r)


def test_outlier_t_is_externally_studentized_residual():
    df, _ = generate(4, "outlier", size=10.0, noise=1.0, seed=0, run=5)
    r, ctx = run_diagnosis(df, n_mc=MC)
    full = fit_terms(ctx["sub"], quadratic_terms(r["factors"]), "phi")   # candidates are tested on the full quadratic
    ext = full.results.get_influence().resid_studentized_external
    rows = {c["name"]: c for c in r["scan"]}
    for run in (5, 9, 20):
        i = int(np.flatnonzero(ctx["sub"].run.to_numpy() == run)[0])
        assert rows[f"outlier_run_{run}"]["t"] == pytest.approx(ext[i], abs=1e-3)


def test_added_variable_t_matches_statsmodels():
    df, _ = generate(5, "cubic", "x2", 3.0, 1.0, 7)
    r, ctx = run_diagnosis(df, n_mc=MC)
    fit = fit_terms(ctx["sub"], quadratic_terms(r["factors"]) + ["x2^3"], "phi")
    t_sm = fit.tvalues()["x2^3"]
    t_ours = {c["name"]: c for c in r["scan"]}["x2^3"]["t"]
    assert t_ours == pytest.approx(t_sm, abs=1e-3)


@pytest.mark.parametrize("k,seed", [(4, 0), (4, 3), (6, 1)])
def test_run_order_drift(k, seed):
    df, _ = generate(k, "run_order", size=8.0, noise=1.0, seed=seed)
    r = _diag(df)
    assert r["effect"]["kind"] == "run_order"
    _improved(r)


@pytest.mark.parametrize("factor,seed", [("x2", 0), ("x4", 1)])
def test_threshold_named_on_seven_level_design(factor, seed):
    df, _ = generate(5, "threshold", factor, -30.0, 1.0, seed, level=0.0, extra_axial=(0.5,))
    r = _diag(df)
    e = r["effect"]
    assert e["kind"] == "threshold" and e["factors"] == [factor]
    assert abs(e["level"]) <= 0.5
    _improved(r)


def test_one_sided_threshold_on_ccd_is_the_axial_runs_outlier():
    """Below x3 = -1 only the -alpha axial run lies: a hinge there IS that run's dummy."""
    df, _ = generate(5, "threshold", "x3", -80.0, 1.0, 2, level=-1.3)
    r = _diag(df)
    e = r["effect"]
    run = int(df.run[df.x3 < -1.5].iloc[0])
    assert e["kind"] == "outlier" and e["runs"] == [run]
    assert any("x3" in a for a in e["aliased_with"])


def test_central_hinge_on_ccd_is_aliased_across_factors():
    """On a 5-level CCD the even part of a one-factor effect is common to all factors."""
    df, _ = generate(5, "threshold", "x2", -40.0, 1.0, 2, level=0.0)
    r = _diag(df)
    e = r["effect"]
    assert e["kind"] == "aliased"
    named = set(e["factors"]) | {a.split("_")[2] for a in e["aliased_with"] if a.startswith("hinge")}
    assert {"x1", "x2", "x3", "x4", "x5"} <= named


def test_three_factor_interaction_aliased_k6():
    df, _ = generate(6, "aliased", "x1:x2:x3", 2.0, 1.0, 0)
    r = _diag(df)
    e = r["effect"]
    assert e["kind"] == "aliased"
    assert {e["candidate"]} | set(e["aliased_with"]) == {"x1:x2:x3", "x4:x5:x6"}   # F=ABCDE: ABC = DEF
    _improved(r)


def test_three_factor_interaction_in_k5_is_absorbed_by_its_alias():
    """E=ABCD makes every abc equal to the complementary two-factor interaction."""
    df, _ = generate(5, "aliased", "x1:x2:x3", 4.0, 1.0, 0)
    r = _diag(df)
    assert "x1:x2:x3" not in [r["effect"].get("candidate")] + r["effect"].get("aliased_with", [])
    for a, b, c in itertools.combinations([f"x{i}" for i in range(1, 6)], 3):
        d, e = sorted({"x1", "x2", "x3", "x4", "x5"} - {a, b, c}, key=lambda s: int(s[1:]))
        assert r["aliases"][f"{d}:{e}"] == [f"{a}:{b}:{c}"]
    untestable = {u["name"] for c in r["candidates"] if c["kind"] == "interaction" for u in c.get("untestable", [])}
    assert len(untestable) == 10


def test_three_factor_interaction_estimable_k3():
    df, _ = generate(3, "aliased", "x1:x2:x3", 2.5, 1.0, 0)
    r = _diag(df)
    assert r["effect"]["kind"] == "interaction" and r["effect"]["factors"] == ["x1", "x2", "x3"]
    _improved(r)


def test_near_detection_limit_cubic():
    """Cubic of 1.5 noise SD (x3): the bench gives about half detected; here a rate, not one seed."""
    hits = sum(_diag(generate(5, "cubic", "x3", 1.5, 1.0, s)[0], seed=s)["effect"]["kind"] == "cubic"
               for s in range(8))
    tiny = sum(_diag(generate(5, "cubic", "x3", 0.3, 1.0, s)[0], seed=s)["effect"]["kind"] != "none"
               for s in range(8))
    assert hits >= 2 and tiny <= 2


def test_false_positive_rate_on_pure_noise():
    """60 pure-noise data sets (k = 2..6): at alpha = 0.05, 8 or more claims has binomial p < 0.03."""
    claims = 0
    for s in range(60):
        k = (2, 3, 4, 5, 5, 6)[s % 6]
        df, _ = generate(k, "none", noise=1.0, seed=1000 + s)
        claims += _diag(df, seed=s)["effect"]["kind"] != "none"
    assert claims <= 7


def test_bench_false_positive_rate_committed():
    with open(f"{ROOT}/bench/validation/diagnose_false_positive.json") as fh:
        b = json.load(fh)
    fp = b["false_positive"]["k5_paper_design"]
    assert fp["seeds"] >= 500 and fp["wilson95"][0] <= b["alpha"]


def test_paper_table2_names_run_21():
    df = pd.read_csv(f"{ROOT}/studies/acerola_ccd/table2.csv")
    r = _diag(df)
    e = r["effect"]
    assert e["kind"] == "outlier" and e["runs"] == [21] and e["at"]["x3"] == pytest.approx(-1.607)
    assert r["augmented"]["loo_rmse"] < r["baseline"]["loo_rmse"]


def _cli(tmp_path, csv_text, *extra):
    p = tmp_path / "d.csv"
    p.write_text(csv_text)
    return subprocess.run([sys.executable, "-m", "analysis", "diagnose", "--data", str(p), "--json",
                           str(tmp_path / "o.json"), "--mc", "200", *extra], cwd=ROOT, capture_output=True, text=True)


def _csv(df):
    return df.to_csv(index=False)


def test_cli_end_to_end(tmp_path):
    df, _ = generate(4, "cubic", "x2", 3.0, 0.5, 0)
    p = _cli(tmp_path, _csv(df), "--figures", str(tmp_path / "fig"))
    assert p.returncode == 0, p.stderr
    r = json.loads((tmp_path / "o.json").read_text())
    assert {"baseline", "augmented", "effect", "candidates", "alpha"} <= set(r)
    assert {c["kind"] for c in r["candidates"]} >= {"cubic", "threshold", "run_order", "outlier"}
    assert (tmp_path / "fig" / "residuals_before_after.png").stat().st_size > 10_000


@pytest.mark.parametrize("mutate,extra,msg", [
    (lambda d: d.drop(columns="run"), (), "missing column 'run'"),
    (lambda d: d.assign(x2=d.x2.astype(object).where(d.index != 3, "abc")), (), "row 4, column 'x2'"),
    (lambda d: d.head(12), (), "runs"),
    (lambda d: d, ("--exclude", "99"), "unknown run id"),
    (lambda d: d[["run", "x1", "phi"]], (), "between 2 and 6"),
    (lambda d: d.drop(columns=[f"x{i}" for i in range(1, 5)]), (), "no coded factor columns"),
])
def test_cli_bad_input(tmp_path, mutate, extra, msg):
    df, _ = generate(4, "none", seed=0)
    p = _cli(tmp_path, _csv(mutate(df)), *extra)
    assert p.returncode == 2 and msg in p.stderr and p.stderr.count("\n") == 1, p.stderr


def test_k7_rejected():
    df = pd.DataFrame({"run": range(1, 40), **{f"x{i}": np.tile([-1.0, 1.0], 20)[:39] for i in range(1, 8)},
                       "phi": np.zeros(39)})
    with pytest.raises(InputError, match="between 2 and 6"):
        diagnose(df)
