"""CLI verbs through subprocess: outputs, and bad input -> one line on stderr, exit 2, no traceback."""
import json
import os
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest

from analysis.study.jobtable import read_jobtable
from analysis.paths import ROOT

STUDY = ROOT / "studies/acerola_ccd"
T2 = STUDY / "table2.csv"


def cli(*args, cwd=ROOT):
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    return subprocess.run([sys.executable, "-m", "analysis", *map(str, args)], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=120)


class Result:
    def __init__(self, returncode, stdout, stderr):
        self.returncode, self.stdout, self.stderr = returncode, stdout, stderr


def inproc(capsys, *args):
    """Same entry point, in this process (fast); main() catches InputError exactly as in a subprocess."""
    from analysis.cli.main import main
    capsys.readouterr()
    rc = main([str(a) for a in args])
    out = capsys.readouterr()
    return Result(rc, out.out, out.err)


def assert_clean_error(r, *words):
    assert r.returncode == 2, (r.stdout, r.stderr)
    assert "Traceback" not in r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error:"), r.stderr
    for w in words:
        assert w in lines[0], (w, lines[0])


def test_design_matches_table2(tmp_path):
    out = tmp_path / "d.csv"
    r = cli("design", "--study", STUDY, "--out", out)
    assert r.returncode == 0, r.stderr
    d, t = pd.read_csv(out), pd.read_csv(T2, comment="#")
    cols = ["x1", "x2", "x3", "x4", "x5"]
    assert np.abs(d[cols].to_numpy() - t[cols].to_numpy()).max() < 5e-4
    assert "shear_modulus" in d.columns


def test_jobtable_written_and_readable(tmp_path, capsys):
    out = tmp_path / "ccd.table"
    r = inproc(capsys, "jobtable", "--study", STUDY, "--out", out, "--preset", "smoke", "--threads", "2")
    assert r.returncode == 0, r.stderr
    rows = read_jobtable(out)
    assert len(rows) == 28 and rows[0]["preset"] == "smoke" and rows[0]["study"] == "studies/acerola_ccd"
    assert_clean_error(inproc(capsys, "jobtable", "--study", STUDY, "--out", out, "--preset", "nope"), "nope")


def test_fit_json(tmp_path):
    js = tmp_path / "fit.json"
    r = cli("fit", "--data", T2, "--exclude", "21", "--json", js)
    assert r.returncode == 0, r.stderr
    o = json.loads(js.read_text())
    assert o["excluded"] == [21] and o["r2"] == pytest.approx(0.928, abs=1e-3)
    assert {"x4", "x3^2", "x2:x5"} <= set(o["terms"]) and "Intercept" in o["terms"]
    for k in ("r2_adj", "r2_pred", "lack_of_fit_p", "pvalues", "rmse"):
        assert k in o


def test_fit_figures(tmp_path, capsys):
    r = inproc(capsys, "fit", "--data", T2, "--exclude", "21", "--figures", tmp_path / "f", "--target", "52.6")
    assert r.returncode == 0, r.stderr
    assert len(list((tmp_path / "f").glob("*.png"))) == 4


def write_csv(tmp_path, text):
    p = tmp_path / "bad.csv"
    p.write_text(text)
    return p


def test_fit_bad_inputs_subprocess(tmp_path):
    assert_clean_error(cli("fit", "--data", tmp_path / "missing.csv"), "missing.csv")
    txt = T2.read_text().replace("52.23", "abc")
    assert_clean_error(cli("fit", "--data", write_csv(tmp_path, txt)), "row 16", "'phi'", "abc")
    few = "\n".join(T2.read_text().splitlines()[:12])
    assert_clean_error(cli("fit", "--data", write_csv(tmp_path, few)), "too few runs")
    assert_clean_error(cli("fit", "--data", T2, "--exclude", "99"), "99")


def test_fit_bad_inputs(tmp_path, capsys):
    assert_clean_error(inproc(capsys, "fit", "--data", T2, "--response", "angle"), "'angle'")
    assert_clean_error(inproc(capsys, "fit", "--data", T2, "--exclude", "x"), "--exclude")
    assert_clean_error(inproc(capsys, "fit", "--data", T2, "--exclude", "*"), "too few runs")  # 20 runs < 21 terms
    nox = "run,phi\n1,2\n2,3\n"
    assert_clean_error(inproc(capsys, "fit", "--data", write_csv(tmp_path, nox)), "x1..xk")
    dup = T2.read_text().replace("\n2,-1.000", "\n1,-1.000")
    assert_clean_error(inproc(capsys, "fit", "--data", write_csv(tmp_path, dup)), "duplicate run id 1")
    assert_clean_error(inproc(capsys, "fit", "--data", T2, "--terms", "x1,x9"), "x9")
    assert_clean_error(inproc(capsys, "calibrate", "--data", T2, "--region", "ball"), "region")
    assert_clean_error(inproc(capsys, "jobtable", "--study", STUDY, "--out", tmp_path / "t", "--preset", "paper", "--threads", "0"),
                       "threads")


def test_fit_star_runs_with_smaller_model(tmp_path, capsys):
    r = inproc(capsys, "fit", "--data", T2, "--exclude", "*", "--terms", "x1,x2,x3,x4,x5,x1^2,x3^2", "--no-eliminate")
    assert r.returncode == 0, r.stderr
    assert "n = 20 runs" in r.stdout


def test_study_errors(tmp_path, capsys):
    assert_clean_error(inproc(capsys, "design", "--study", tmp_path), "no such study")
    bad = (STUDY / "study.toml").read_text().replace("n_particles = 627", "n_particles = 0")
    (tmp_path / "study.toml").write_text(bad)
    assert_clean_error(cli("design", "--study", tmp_path), "n_particles")


def test_calibrate_and_paper(tmp_path, capsys):
    js = tmp_path / "cal.json"
    r = inproc(capsys, "calibrate", "--data", T2, "--exclude", "21", "--starts", "10", "--json", js)
    assert r.returncode == 0, r.stderr
    o = json.loads(js.read_text())
    assert o["reachable"] and o["nearest"][0]["pred"] == pytest.approx(52.6, abs=1e-3)
    assert "shear_modulus" in o["nearest"][0] and {c["run"] for c in o["checks"]} == {16, 20, 25}
    r = inproc(capsys, "paper", "--study", STUDY, "--out", tmp_path / "paper", "--no-figures", "--starts", "5")
    assert r.returncode == 0, r.stderr
    assert "0.137" in r.stdout and "x2:x5" in r.stdout
    assert (tmp_path / "paper" / "paper_comparison.md").is_file()


def test_results_csv_with_runs_not_yet_done(tmp_path, capsys):
    """A collected results.csv has empty angles for missing/failed runs: named, with the --exclude to use."""
    df = pd.read_csv(T2, comment="#")
    df.loc[df.run.isin([4, 9, 10, 11]), "phi"] = np.nan               # written as empty cells
    p = tmp_path / "results.csv"
    df.to_csv(p, index=False)
    for verb in (("fit",), ("diagnose", "--json", tmp_path / "d.json")):
        r = inproc(capsys, *verb, "--data", p)
        assert_clean_error(r, "no phi for run(s) 4, 9-11", "--exclude 4,9-11")
    r = inproc(capsys, "fit", "--data", p, "--exclude", "4,9-11")
    assert r.returncode == 0, r.stderr
    assert "n = 24 runs (excluded 4,9,10,11)" in r.stdout
    r = inproc(capsys, "diagnose", "--data", p, "--exclude", "4,9-11", "--json", tmp_path / "d.json", "--mc", "200")
    assert r.returncode == 0, r.stderr
    assert json.loads((tmp_path / "d.json").read_text())["excluded"] == [4, 9, 10, 11]
    assert_clean_error(inproc(capsys, "fit", "--data", p, "--exclude", "11-9"), "runs backwards")
    # a cell that is text, not empty, is still an error of the file, whatever is excluded
    p.write_text(p.read_text().replace("52.23", "abc"))
    assert_clean_error(inproc(capsys, "fit", "--data", p, "--exclude", "4,9-11"), "'phi'", "abc")


def test_architecture_check_and_a_document_without_markers(tmp_path, capsys):
    """``architecture --check``: 0 for docs/architecture.md as committed (its figure is the code's), 1 and nothing
    written for a stale one; a document without the markers is one line, exit 2."""
    assert inproc(capsys, "architecture", "--check").returncode == 0
    from analysis.report.architecture_figure import BEGIN, END
    stale = tmp_path / "stale.md"
    stale.write_text(f"{BEGIN}\nold\n{END}\n")
    r = inproc(capsys, "architecture", "--check", "--doc", stale)
    assert r.returncode == 1 and "not the code's" in r.stdout and stale.read_text() == f"{BEGIN}\nold\n{END}\n"
    bare = tmp_path / "bare.md"
    bare.write_text("no figure here\n")
    assert_clean_error(inproc(capsys, "architecture", "--doc", bare), "no pipeline-figure markers")
