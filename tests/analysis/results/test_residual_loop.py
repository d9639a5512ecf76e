"""analysis.results.residual_loop: residual against EDEM, its regression on the factors, before/after errors.

Fake run folders (test_results helpers) carry EDEM's Table 2 angle plus a known residual, so the tool must
give that residual back, its slope on the factor it was built from, and the errors before and after.
"""
import math

import numpy as np
import pandas as pd
import pytest

from analysis.results import residual_loop as mr
from analysis.errors import InputError
from analysis.paths import ROOT

from tests.synthetic.fake_runs import T2, make_study, write_fake_run

KEYS = ["x1", "x2", "x3", "x4", "x5"]


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    """'before': residual -6 - 2 x4 on every run but 21; 'after': residual -1 on runs 1, 2, 27, 28."""
    d = make_study(tmp_path_factory.mktemp("loop"))
    for r in T2.itertuples():
        if r.run != 21:
            write_fake_run(d, r.run, r.phi - 6.0 - 2.0 * r.x4, 1.0, preset="before")
        if r.run in (1, 2, 27, 28):
            write_fake_run(d, r.run, r.phi - 1.0, 1.0, preset="after")
    return d


def test_residual_is_yade_minus_edem(study):
    df = mr.residual_frame(study, ["before", "after"])
    row = df.set_index("run").loc[12]
    assert row["res_before"] == pytest.approx(-6.0 - 2.0 * 1.0)
    assert math.isnan(df.set_index("run").loc[21, "res_before"])
    assert df["res_after"].dropna().tolist() == pytest.approx([-1.0] * 4)


def test_regression_finds_the_built_in_slope_and_only_it(study):
    df = mr.residual_frame(study, ["before", "after"])
    reg = mr.regress_residual(df, "before", KEYS)
    assert reg["n"] == 27
    assert reg["single"]["x4"]["slope"] == pytest.approx(-2.0, abs=1e-9)
    assert reg["single"]["x4"]["p_holm"] < 1e-6
    for f in ("x1", "x2", "x3", "x5"):                        # orthogonal design: no slope leaks into them
        assert abs(reg["single"][f]["slope"]) < 1e-9
    assert reg["joint"]["x4"][0] == pytest.approx(-2.0, abs=1e-9)


def test_aliasing_is_named_on_a_sub_design():
    # runs 1, 2, 11, 12 of Table 2 and a centre: x1 = x3 and x4 = -x5 there
    sub = T2[T2["run"].isin([1, 2, 11, 12, 27])][["run"] + KEYS].copy()
    sub["res_p"] = -6.0 - 2.0 * sub["x4"]
    reg = mr.regress_residual(sub, "p", KEYS)
    assert reg["single"]["x1"]["aliased_with"] == ["x3"]
    assert reg["single"]["x4"]["aliased_with"] == ["x5"] and reg["single"]["x5"]["slope"] == pytest.approx(2.0)
    assert reg["joint"] is None                               # 5 runs cannot hold 6 terms + 2 df


def test_compare_on_the_common_runs(study):
    df = mr.residual_frame(study, ["before", "after"])
    c = mr.compare(df, "before", "after", 52.6, KEYS)
    assert c["runs"] == [1, 2, 27, 28]
    res_before = np.array([-6 - 2 * x for x in (-1, 1, 0, 0)], float)
    assert c["before"]["rmse"] == pytest.approx(math.sqrt(np.mean(res_before ** 2)))
    assert c["after"]["rmse"] == pytest.approx(1.0) and c["after"]["bias"] == pytest.approx(-1.0)
    assert c["change_after_minus_before"]["mean"] == pytest.approx(np.mean(-1.0 - res_before))
    # fake runs have se = sd / 3 = 1/3 in both presets: sqrt(4 x 2/9) / 4
    assert c["change_after_minus_before"]["se_from_run_se"] == pytest.approx(math.sqrt(4 * 2 / 9) / 4)
    e = c["centre_vs_experiment"]
    edem_centre = T2[T2["run"].isin([27, 28])]["phi"].mean()
    assert e["before_deg"] == pytest.approx(edem_centre - 6.0) and e["after_deg"] == pytest.approx(edem_centre - 1.0)


def test_too_few_runs_and_no_common_runs_are_errors(study):
    df = mr.residual_frame(study, ["before", "after"])
    with pytest.raises(InputError, match="at least 3"):
        mr.regress_residual(df[df["run"].isin([1, 2])], "before", KEYS)
    with pytest.raises(InputError, match="no finished run in common"):
        mr.compare(df[df["run"] == 5], "before", "after", 52.6, KEYS)


def test_loop_markdown_rows_and_errors_come_from_the_runs(study):
    """The Markdown has one row per common run with YADE before/after and EDEM's Table 2 angle, and its RMSEs
    are those of the printed residuals (before: -6 - 2 x4 on runs 1, 2, 27, 28; after: -1)."""
    df = mr.residual_frame(study, ["before", "after"])
    res = {"made": "now", "compare": mr.compare(df, "before", "after", 52.6, KEYS)}
    md = mr.loop_markdown(res, df)
    rows = [ln for ln in md.splitlines() if ln.startswith("| ") and ln[2].isdigit()]
    assert [int(r.split("|")[1]) for r in rows] == [1, 2, 27, 28]
    t2 = T2.set_index("run")
    for r in rows:
        cells = [c.strip() for c in r.split("|")[1:-1]]
        assert float(cells[4].rstrip("*")) == pytest.approx(t2.loc[int(cells[0]), "phi"], abs=0.005)
        assert cells[4].endswith("*") == bool(t2.loc[int(cells[0]), "inconsistent"])      # Table 2 star
        assert float(cells[6]) == pytest.approx(-1.0, abs=0.005)
    before = np.array([-6 - 2 * t2.loc[r, "x4"] for r in (1, 2, 27, 28)])
    assert f"**{np.sqrt(np.mean(before ** 2)):.2f} -> 1.00 deg**" in md
    # runs 1 and 2 differ in x4 and x5 only at x1 = x2 = x3 = -1: the slope table names the aliases
    assert "| x4 (aliased with x5) | -2.00" in md


def test_consistent_runs_and_flag_agreement(tmp_path):
    """Runs 1 and 2 are * runs in Table 2. 'after' flags both as slipping (as EDEM did) and misses their angle
    by 10 deg; both variants are right at 27 (after) and off by 5 (before): the error on the consistent runs
    is taken on 27 and 28 alone, and the flags agree with EDEM's on 4 of 4 runs after, 2 of 4 before."""
    d = make_study(tmp_path)
    t2 = T2.set_index("run")
    for r in (1, 2, 27, 28):
        write_fake_run(d, r, t2.loc[r, "phi"] - 5.0, 1.0, preset="before")
        slip = r in (1, 2)
        write_fake_run(d, r, t2.loc[r, "phi"] - (10.0 if slip else 0.0), 1.0, preset="after",
                       status="inconsistent" if slip else "ok", flags=["bed slips on the wall"] if slip else ())
    df = mr.residual_frame(d, ["before", "after"])
    c = mr.compare(df, "before", "after", 52.6, KEYS)
    assert c["consistent_runs"]["runs"] == [27, 28]
    assert c["consistent_runs"]["before"]["rmse"] == pytest.approx(5.0)
    assert c["consistent_runs"]["after"]["rmse"] == pytest.approx(0.0, abs=1e-9)
    assert c["after"]["rmse"] == pytest.approx(np.sqrt((100 + 100) / 4))          # all four runs
    fa = c["flag_agreement"]
    assert fa["edem_flagged"] == [1, 2] and fa["after"]["yade_flagged"] == [1, 2] and fa["after"]["agree"] == 4
    assert fa["before"]["yade_flagged"] == [] and fa["before"]["agree"] == 2
    md = mr.loop_markdown({"made": "now", "compare": c}, df)
    assert "| 1 | -1 -1 -1 -1 +1 |" in md and "* +- 1.00" in md


def test_residual_figure_is_written_with_flagged_runs(tmp_path, monkeypatch):
    """The figure is a PNG, and a flagged run adds its ring (one more line per panel than without flags)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    d = make_study(tmp_path)
    t2 = T2.set_index("run")
    for r in (1, 27):
        write_fake_run(d, r, t2.loc[r, "phi"] - 5.0, 1.0, preset="before")
        write_fake_run(d, r, t2.loc[r, "phi"], 1.0, preset="after",
                       status="inconsistent" if r == 1 else "ok", flags=["bed slips"] if r == 1 else ())
    df = mr.residual_frame(d, ["before", "after"])
    closed = []
    real_close = plt.close
    monkeypatch.setattr(plt, "close", lambda fig=None: (closed.append(fig), real_close(fig)))
    counts = []
    for frame in (df, df.assign(inconsistent_after=0.0)):
        path = mr.residual_figure(frame, ["before", "after"], "x4", tmp_path / "fig.png")
        assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        counts.append(sum(len(ax.lines) for ax in closed[-1].axes))
    assert counts[0] == counts[1] + 2


def test_edem_calibrated_set_before_and_after(tmp_path):
    """transferKK folders (make transfer) in both presets give the calibrated angle against the experiment;
    a set run in one preset only, or failed in one, is left out."""
    d = make_study(tmp_path)
    params = {"shear_modulus": 5.892e6, "restitution": 0.5105, "static_friction": 0.4412,
              "rolling_friction": 0.114, "interface_energy": 0.05984}
    write_fake_run(d, 951, 46.10, 4.0, preset="before", folder="transfer01", params=params)
    write_fake_run(d, 951, 53.30, 4.0, preset="after", folder="transfer01", params=params)
    write_fake_run(d, 952, 47.00, 4.0, preset="before", folder="transfer02", params=params)
    write_fake_run(d, 953, 47.00, 4.0, preset="before", folder="transfer03", params=params)
    write_fake_run(d, 953, None, None, preset="after", folder="transfer03", params=params, status="failed")
    assert mr.transfer_vs_experiment(d, "before", "nothing_here", 52.6) is None
    t = mr.transfer_vs_experiment(d, "before", "after", 52.6)
    assert [s["set"] for s in t["sets"]] == ["transfer01"]
    s = t["sets"][0]
    assert s["before_error_deg"] == pytest.approx(46.10 - 52.6) and s["after_error_deg"] == pytest.approx(53.30 - 52.6)
    assert s["params"]["x3"] == pytest.approx((0.4412 - 0.5) / 0.3)                  # Table 3 coding of mu_s
    write_fake_run(d, 1, T2.phi[0] - 5, 1.0, preset="before")
    write_fake_run(d, 1, T2.phi[0] - 1, 1.0, preset="after")
    df = mr.residual_frame(d, ["before", "after"])
    md = mr.loop_markdown({"made": "now", "compare": mr.compare(df, "before", "after", 52.6, KEYS),
                           "transfer_vs_experiment": t}, df)
    assert "EDEM's calibrated set `transfer01`" in md and "**46.10 -> 53.30 deg**" in md and "-6.50 -> +0.70" in md


def test_surfaces_term_by_term_against_the_table2_refit(tmp_path):
    """'before' holds Table 2 itself (run 21 left out, as the paper did): its surface is EDEM's refit, term
    for term. 'after' adds 2 + 1.5 x4 to every run: the same residuals, so the same terms survive, with the
    intercept 2 and the x4 coefficient 1.5 higher. (Table 2 prints the axial levels rounded to +-1.61; the
    runs carry the design's 1.607, hence the 0.01 tolerance against EDEM's refit.)"""
    d = make_study(tmp_path)
    for r in T2.itertuples():
        if r.run != 21:
            write_fake_run(d, r.run, r.phi, 1.0, preset="before")
            write_fake_run(d, r.run, r.phi + 2.0 + 1.5 * r.x4, 1.0, preset="after")
    sfc = mr.surfaces(d, "before", "after")
    rows = {r["term"]: r for r in sfc["terms"]}
    assert set(rows) >= {"Intercept", "x3", "x4", "x3^2"}
    for t, r in rows.items():
        assert r["before"] == pytest.approx(r["edem"], abs=0.01), t
        shift = {"Intercept": 2.0, "x4": 1.5}.get(t, 0.0)
        assert r["after"] == pytest.approx(r["before"] + shift, abs=1e-3), t     # 1.5 x the printed 1.61
    assert sfc["fits"]["before"]["n"] == sfc["fits"]["edem"]["n"] == 27
    # the printed Eq. 13 beside them (paper sec. 4): b0 54.731, x2 -1.066, x4 4.021, x3^2 -8.502, and the
    # matrix's x1:x2 entry 0.578 as the regression coefficient 1.156; a term Eq. 13 does not print is 0
    assert rows["Intercept"]["eq13"] == 54.731 and rows["x4"]["eq13"] == 4.021 and rows["x3^2"]["eq13"] == -8.502
    assert rows["x1:x2"]["eq13"] == pytest.approx(1.156) and rows["x3"]["eq13"] == 0.0
    md = "\n".join(mr.surfaces_markdown(sfc))
    assert f"| Intercept | {rows['Intercept']['before']:+.2f} | {rows['Intercept']['before'] + 2:+.2f} |" in md


def test_regime_agreement_is_the_2x2_table_with_run_numbers():
    """Six runs, the paper's * on 1-3, the model's flag on 1, 3, 5: slip in both 1, 3; turn in both 4, 6; the
    paper's bed slips and the model's turns at 2; the model's slips where the paper's turns at 5; 4 of 6 agree."""
    t = mr.regime_agreement([1, 2, 3, 4, 5, 6], [1, 1, 1, 0, 0, 0], [True, False, True, False, True, False])
    assert t == {"slip_both": [1, 3], "turn_both": [4, 6], "paper_slips_model_turns": [2],
                 "model_slips_paper_turns": [5], "agree": 4, "of": 6}
    md = "\n".join(mr.regime_markdown({"m": t}))
    assert "| `m`: **4 / 6** agree | paper * (slips) | paper turns |" in md
    assert "| model slips | 2: 1, 3 | 1: 5 |" in md and "| model turns | 1: 2 | 2 |" in md
    with pytest.raises(ValueError, match="2 runs, 1 paper flags"):
        mr.regime_agreement([1, 2], [1], [0, 0])


ACEROLA = ROOT / "studies" / "acerola_ccd"


def _committed_table(preset):
    """The preset's collected results table as committed (results/<preset>/, else its report's copy)."""
    for sub in ("results", "report"):
        path = ACEROLA / sub / preset / "results.csv"
        if path.exists():
            return pd.read_csv(path)
    raise AssertionError(f"no committed results table of {preset}")


@pytest.mark.parametrize("preset,agree,slip_both,paper_only,model_only", [
    ("paper", 21, [21], [1, 2, 5, 6, 9, 10, 14], []),
    ("paper_eq7", 27, [1, 2, 5, 6, 9, 10, 14, 21], [], [13]),
    ("paper_eq7_wall05", 20, [], [1, 2, 5, 6, 9, 10, 14, 21], []),
])
def test_the_acerola_models_regime_against_the_papers_stars(preset, agree, slip_both, paper_only, model_only):
    """The paper's * runs (table2.csv's inconsistent column: 1, 2, 5, 6, 9, 10, 14, 21) against each model's own
    slip flag in its committed results table, and the same from the loop's own frame of the run summaries."""
    t2 = pd.read_csv(ACEROLA / "table2.csv", comment="#").set_index("run")
    assert sorted(t2.index[t2["inconsistent"] == 1]) == [1, 2, 5, 6, 9, 10, 14, 21]
    res = _committed_table(preset).set_index("run").reindex(t2.index)
    assert len(res) == 28 and res["inconsistent"].notna().all()
    t = mr.regime_agreement(t2.index, t2["inconsistent"] == 1, res["inconsistent"] == 1)
    assert (t["agree"], t["of"]) == (agree, 28)
    assert t["slip_both"] == slip_both and t["paper_slips_model_turns"] == paper_only
    assert t["model_slips_paper_turns"] == model_only
    assert mr.regime_of(mr.residual_frame(ACEROLA, [preset], flow=False), preset) == t
