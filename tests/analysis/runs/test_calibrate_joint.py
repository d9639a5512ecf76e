"""The joint calibration on analytic oracles with two observables (tests/synthetic/calibration_oracles.py: the
angle with its slip regime, and a flowing-layer depth), judged against the oracles' noise-free truth:

- an identifiable pair (angle and a depth that crosses its contours) converges to the truth, inside its own
  95 % region, in few calls beyond the design;
- a depth that carries no information leaves a family: ``identified`` false, the family traced as the angle-only
  loop traces it;
- a measurement no point can meet: the loop says which and stops;
- an oracle's malformed answer is refused in one line naming the call.
"""
import json
import shutil
import subprocess
import sys

import pytest

from analysis.paths import ROOT
from analysis.runs.calibrate import calibrate_with_oracle
from analysis.study.definition import load_study
from tests.synthetic import calibration_oracles as oracles

ACEROLA = ROOT / "studies/acerola_ccd"
TRUTH = {"static_friction": 0.6, "rolling_friction": 0.08, "shear_modulus": 6e6, "restitution": 0.5,
         "interface_energy": 0.06}


def joint_study(tmp_path, angle: float, depth: float, angle_se: float = 0.3, depth_se: float = 0.035):
    """A copy of the acerola study aimed at an angle and a flowing-layer depth (its own shorthand removed)."""
    d = tmp_path / "study"
    d.mkdir()
    shutil.copy(ACEROLA / "table2.csv", d / "table2.csv")
    src = (ACEROLA / "study.toml").read_text(encoding="utf-8")
    src = "\n".join(ln for ln in src.splitlines() if not ln.startswith("dynamic_angle_deg ="))
    src += (f"\n[[experiment.measurement]]\nobservable = \"dynamic_angle_deg\"\nvalue = {angle!r}\nse = {angle_se!r}\n"
            f"[[experiment.measurement]]\nobservable = \"flowing_layer_depth_dp\"\nvalue = {depth!r}\n"
            f"se = {depth_se!r}\n")
    (d / "study.toml").write_text(src, encoding="utf-8")
    return d


def _coded(study, params):
    return {f.key: f.to_coded(params[f.name]) for f in study.factors}


def test_an_identifiable_pair_converges_to_the_truth_within_its_region(tmp_path):
    d = joint_study(tmp_path, oracles.true_angle(TRUTH), oracles.true_depth(TRUTH))
    res = calibrate_with_oracle(str(d), "tests.synthetic.calibration_oracles:drum_depth", str(tmp_path / "o"),
                                budget=30, batch=2, seed=3, out=open("/dev/null", "w"))
    assert res["stopped"] == "confirmed" and res["identified"] is True and res["mode"] == "identify"
    assert len(res["confirmed"]) == 1
    assert res["oracle_calls"] - 28 <= 30
    study = load_study(d)
    got, want = _coded(study, res["confirmed"][0]["params"]), _coded(study, TRUTH)
    dist = ((got["x3"] - want["x3"]) ** 2 + (got["x4"] - want["x4"]) ** 2) ** 0.5
    assert dist <= 0.2, (got, want)
    lo_hi = res["region"]["range"]
    for name in ("static_friction", "rolling_friction"):   # the truth lies in the reported 95 % region
        lo, hi = lo_hi[name]
        step = 0.06 * (0.3 if name == "static_friction" else 0.075)       # a grid cell, in physical units
        assert lo - step <= TRUTH[name] <= hi + step, (name, lo_hi[name])
    # every measurement met at the confirmed set, judged by its own standard
    m = res["confirmed"][0]["measurements"]
    assert abs(m["flowing_layer_depth_dp"]["mean"] - oracles.true_depth(TRUTH)) <= 2 * (0.035 ** 2 + 0.035 ** 2) ** .5
    assert json.loads((tmp_path / "o" / "calibration.json").read_text())["identified"] is True


def test_an_uninformative_second_observable_leaves_a_family(tmp_path):
    d = joint_study(tmp_path, 52.6, 3.7)
    res = calibrate_with_oracle(str(d), "tests.synthetic.calibration_oracles:drum_flat_depth", str(tmp_path / "o"),
                                budget=40, batch=2, seed=1, out=open("/dev/null", "w"))
    assert res["identified"] is False and res["mode"] == "family"
    assert res["region"]["extent_coded"]["x3"] > 0.8 or res["region"]["extent_coded"]["x4"] > 0.8
    assert res["confirmed"], res["stopped"]
    for c in res["confirmed"]:                 # the family's sets, each true to the angle and turning
        assert abs(oracles.true_angle(c["params"]) - 52.6) <= 0.6
        assert oracles.true_wall(c["params"]) >= 0.8
    mus = sorted(c["params"]["static_friction"] for c in res["confirmed"])
    assert len(mus) >= 2 and mus[-1] - mus[0] > 0.1       # spread along the family, not one point
    # the measurement that would identify one set: the oracle's surface velocity rises with mu_s along the family
    best = res["next_measurement"]["best"]
    assert best["observable"] == "surface_velocity_m_s" and best["z"] > 3, res["next_measurement"]
    depth = next(r for r in res["next_measurement"]["ranked"] if r["observable"] == "flowing_layer_depth_dp")
    assert depth["measured"] and depth["z"] < best["z"]


def test_a_measurement_no_point_can_meet_stops_and_says_which(tmp_path):
    d = joint_study(tmp_path, 80.0, oracles.true_depth(TRUTH))
    res = calibrate_with_oracle(str(d), "tests.synthetic.calibration_oracles:drum_depth", str(tmp_path / "o"),
                                budget=20, batch=2, seed=1, out=open("/dev/null", "w"))
    assert res["stopped"] == "no feasible set" and not res["confirmed"]
    assert "dynamic_angle_deg" in res["stop_detail"] and res["oracle_calls"] == 28


@pytest.mark.parametrize("fn, text", [
    ("hello", "oracle call 1 (design01): returned str 'hello', not a dict"),
    ("crashing", "oracle call 1 (design01): raised RuntimeError: simulator crashed"),
    ("bad_numbers", "oracle call 1 (design01): 'se_deg' = -1.0 must be > 0"),
])
def test_a_malformed_oracle_answer_is_refused_in_one_line(tmp_path, fn, text):
    d = joint_study(tmp_path, 53.4, 3.4)
    r = subprocess.run([sys.executable, "-m", "analysis", "calibrate", "--study", str(d), "--oracle",
                        f"tests.synthetic.calibration_oracles:{fn}", "--out", str(tmp_path / "o")], cwd=ROOT,
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and text in r.stderr, r.stderr
    assert "Traceback" not in r.stderr and not (tmp_path / "o").exists()


def test_a_wall_ratio_outside_0_1_is_refused():
    from analysis.errors import InputError
    from analysis.runs.calibrate import oracle_evaluation
    study = load_study(ACEROLA)
    with pytest.raises(InputError, match=r"oracle call 4 \(calib01\): 'wall_ratio' = 2.0 must lie in \[0, 1\]"):
        oracle_evaluation(study, lambda p, s: {"angle_deg": 50.0, "se_deg": 0.5, "wall_ratio": 2.0, "flags": []},
                          "calib01", [0.0] * 5, 1, 4)
