"""The sequential calibration on analytic oracles (tests/synthetic/calibration_oracles.py: a slip regime, noise,
a curved 52.6-deg set): three confirmed sets whose TRUE angle is within 0.5 deg of the target and whose TRUE wall
ratio is >= 0.8, the schema of calibration.json, failing runs survived, bad input refused in one line."""
import json
import subprocess
import sys

import pytest

from analysis.paths import ROOT
from analysis.runs.calibrate import calibrate_with_oracle
from tests.synthetic import calibration_oracles as oracles

STUDY = ROOT / "studies/acerola_ccd"


def _check(result, target=52.6, n_sets=3):
    assert result["stopped"] == "confirmed"
    assert len(result["confirmed"]) == n_sets
    for c in result["confirmed"]:
        assert set(c) >= {"params", "mean_deg", "se_deg", "wall_ratio", "calls"}
        assert abs(c["mean_deg"] - target) <= 0.5 and c["se_deg"] <= 0.4 and c["wall_ratio"] >= 0.8
    return [(c["params"], c) for c in result["confirmed"]]


@pytest.mark.parametrize("name, curvature, mu_s0, seed", [("drum", 0.25, 0.37, 1), ("drum_curved", 0.12, 0.42, 2)])
def test_three_sets_confirmed_against_the_truth(tmp_path, name, curvature, mu_s0, seed):
    res = calibrate_with_oracle(str(STUDY), f"tests.synthetic.calibration_oracles:{name}", str(tmp_path),
                                budget=40, batch=2, seed=seed, out=open("/dev/null", "w"))
    sets = _check(res)
    mus = sorted(p["static_friction"] for p, _ in sets)
    for p, c in sets:
        assert abs(oracles.true_angle(p, curvature) - 52.6) <= 0.5, p
        assert oracles.true_wall(p, mu_s0) >= 0.8, p
    assert mus[-1] - mus[0] > 0.2                       # spread along the set, not three copies of one point
    for s in res["slots"]:                              # a point whose runs stood within tol was never moved
        for h in s["history"]:
            if h["verdict"] == "moved":
                assert abs(h["mean"] - 52.6) > 0.5, h
    on_disk = json.loads((tmp_path / "calibration.json").read_text())
    assert on_disk["oracle_calls"] == res["oracle_calls"] >= 28 + 9
    assert on_disk["oracle_calls"] == 28 + on_disk["new_evaluations"]
    assert sum(c["calls"] for c in on_disk["confirmed"]) <= on_disk["new_evaluations"]


def test_one_set_mode_confirms_one_true_set_in_the_arcs_middle(tmp_path):
    """--sets 1 (a one-target calibration, as GrainLearning's): one slot, at the middle of the feasible arc."""
    res = calibrate_with_oracle(str(STUDY), "tests.synthetic.calibration_oracles:drum", str(tmp_path),
                                budget=40, batch=2, seed=1, out=open("/dev/null", "w"), n_sets=1)
    [(p, c)] = _check(res, n_sets=1)
    assert abs(oracles.true_angle(p, 0.25) - 52.6) <= 0.5 and oracles.true_wall(p, 0.37) >= 0.8
    assert [s["fraction"] for s in res["slots"]] == [0.5]
    assert res["oracle_calls"] == 28 + res["new_evaluations"] and c["calls"] >= 2


def test_failing_runs_are_survived(tmp_path):
    res = calibrate_with_oracle(str(STUDY), "tests.synthetic.calibration_oracles:drum_failing", str(tmp_path),
                                budget=40, batch=2, seed=3, out=open("/dev/null", "w"))
    failed = [o for r in res["rounds"] for o in r["outcome"] if o["flags"] and o["flags"][0].startswith("failed")]
    assert failed                                         # some calls failed ...
    _check(res)                                           # ... and the family was still confirmed


def test_budget_stop_says_so(tmp_path):
    res = calibrate_with_oracle(str(STUDY), "tests.synthetic.calibration_oracles:drum", str(tmp_path),
                                budget=3, batch=2, seed=1, out=open("/dev/null", "w"))
    assert res["stopped"] == "budget" and res["new_evaluations"] == 3 and res["oracle_calls"] == 31


@pytest.mark.parametrize("args, text", [
    (["--oracle", "no_such_module:f", "--study", str(STUDY), "--out", "OUT"], "cannot load it"),
    (["--oracle", "nocolon", "--study", str(STUDY), "--out", "OUT"], "expected MODULE:FUNCTION"),
    (["--oracle", "tests.synthetic.calibration_oracles:drum", "--study", str(STUDY)], "needs --study DIR and --out"),
    (["--oracle", "tests.synthetic.calibration_oracles:drum", "--preset", "paper", "--study", str(STUDY)],
     "exactly one of"),
    (["--oracle", "tests.synthetic.calibration_oracles:drum", "--study", str(STUDY), "--out", "OUT", "--sets", "0"],
     "--sets 0: must be an integer in 1..9"),
])
def test_bad_input_one_line(tmp_path, capsys, args, text):
    from analysis.cli.main import main
    args = [a.replace("OUT", str(tmp_path / "o")) for a in args]
    assert main(["calibrate", *args]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and text in err and "Traceback" not in err
    assert not (tmp_path / "o").exists()


def test_bad_input_from_the_shell_is_one_line_too(tmp_path):
    r = subprocess.run([sys.executable, "-m", "analysis", "calibrate", "--oracle", "no_such_module:f", "--study",
                        str(STUDY), "--out", str(tmp_path / "o")], cwd=ROOT, capture_output=True, text=True,
                       timeout=120)
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "cannot load it" in r.stderr
    assert "Traceback" not in r.stderr and not (tmp_path / "o").exists()
