"""[[experiment.measurement]] and [calibration] library: every malformed entry refused in one line at load (before
any run), the standards' defaults, the checks against resolved presets, and a library whose runs were made with
other settings refused."""
import shutil

import pytest

from analysis.errors import InputError
from analysis.paths import ROOT
from analysis.study.definition import load_study
from analysis.study.measurements import Measurement, check_against_presets, measurements_of, settings_differ
from analysis.study.observables import OBSERVABLES, value_of, why_cannot_give

MATB = ROOT / "studies/acerola_material_b"


def _study(tmp_path, text: str, replace: tuple[str, str] | None = None):
    d = tmp_path / "s"
    d.mkdir(exist_ok=True)
    shutil.copy(MATB / "clump_template.json", d / "clump_template.json")
    src = (MATB / "study.toml").read_text(encoding="utf-8")
    src = src.replace('library = ["../acerola_ccd/runs/paper_eq7"]', f'library = ["{ROOT}/studies/acerola_ccd/runs/paper_eq7"]')
    if replace:
        assert replace[0] in src
        src = src.replace(*replace)
    (d / "study.toml").write_text(src + text, encoding="utf-8")
    return d


def test_material_b_reads_three_measurements_with_their_standards():
    st = load_study(MATB)
    ms = measurements_of(st)
    assert [m.observable for m in ms] == ["dynamic_angle_deg", "flowing_layer_depth_dp", "surface_velocity_m_s"]
    a, d, v = ms
    assert (a.tol, a.se_max) == (0.5, 0.4)                  # the angle's from [calibration]
    assert d.tol == pytest.approx(0.07) and d.se_max == pytest.approx(0.035)   # 2 x se and se
    assert st.experiment["dynamic_angle_deg"] == 54.96      # filled from the list for the rest of the package
    # the band: max(tol, 2 sqrt(se^2 + se_mean^2))
    assert a.band(0.3) == pytest.approx(2 * (0.44 ** 2 + 0.3 ** 2) ** 0.5)
    assert Measurement("dynamic_angle_deg", 52.6, None, 0.5, 0.4).band(0.39) == 0.5   # the shorthand: tol alone


def test_the_shorthand_is_one_measurement_without_se():
    (m,) = measurements_of(load_study(ROOT / "studies/acerola_ccd"))
    assert (m.observable, m.value, m.se, m.tol, m.se_max) == ("dynamic_angle_deg", 52.6, None, 0.5, 0.4)


@pytest.mark.parametrize("old, new, text", [
    ("se = 0.44\n", "", "[[experiment.measurement]] 1: missing 'se'"),
    ("se = 0.44\n", "se = 0\n", "[[experiment.measurement]] 1 se = 0 must be a positive number"),
    ("se = 0.035\n", "se = -0.01\n", "[[experiment.measurement]] 2 se = -0.01 must be a positive number"),
    ('observable = "surface_velocity_m_s"', 'observable = "surface_speed"',
     "[[experiment.measurement]] 3: unknown observable 'surface_speed' (known: dynamic_angle_deg,"),
    ("value = 0.442\n", 'value = "fast"\n', "[[experiment.measurement]] 3 value = 'fast' must be a finite number"),
    ("se = 0.007\n", "se = 0.007\nunit = \"m/s\"\n", "[[experiment.measurement]] 3: unknown key 'unit'"),
    ("se = 0.007\n", "se = 0.007\npreset = \"paper_eq7_10rpm\"\n",
     "[[experiment.measurement]] 3 preset = 'paper_eq7_10rpm' is not a preset of [presets] (paper_eq7)"),
    ("se = 0.007\n", "se = 0.007\ntol = -1\n", "[[experiment.measurement]] 3 tol = -1 must be a positive number"),
    ('observable = "surface_velocity_m_s"', 'observable = "flowing_layer_depth_dp"',
     "[[experiment.measurement]] 3: flowing_layer_depth_dp is measured twice: give it once"),
])
def test_a_malformed_measurement_is_one_line(tmp_path, old, new, text):
    d = _study(tmp_path, "", (old, new))
    with pytest.raises(InputError) as exc:
        load_study(d)
    msg = str(exc.value)
    assert text in msg and "\n" not in msg, msg


def test_no_angle_at_all_is_refused(tmp_path):
    d = _study(tmp_path, "", ('observable = "dynamic_angle_deg"        # the default free-surface estimator',
                              'observable = "com_angle_deg"'))
    with pytest.raises(InputError, match="no dynamic_angle_deg, and no"):
        load_study(d)


def test_the_angle_given_twice_with_two_values_is_refused(tmp_path):
    d = _study(tmp_path, "", ("[drum]", "[experiment]\ndynamic_angle_deg = 52.6\n\n[drum]"))
    with pytest.raises(InputError, match="give the angle once"):
        load_study(d)


def test_a_library_folder_that_does_not_exist_is_refused(tmp_path):
    d = _study(tmp_path, "", (f'library = ["{ROOT}/studies/acerola_ccd/runs/paper_eq7"]', 'library = ["nowhere"]'))
    with pytest.raises(InputError, match=r"\[calibration\] library: 'nowhere' is not a folder"):
        load_study(d)


def test_a_library_run_made_with_other_settings_is_refused(tmp_path):
    from analysis.results.evaluations import library_evaluations
    from analysis.runs.request import build_request
    d = _study(tmp_path, "", ("target_se_deg = 0.5\n", "target_se_deg = 0.4\n"))
    req = build_request(str(d), "paper_eq7")
    with pytest.raises(InputError) as exc:
        library_evaluations(req.study, dict(req.preset.settings), joint=True)
    assert "was made with other settings (target_se_deg: 0.5, this study's preset has 0.4)" in str(exc.value)


def test_the_library_of_material_b_is_the_acerola_preset_run_for_run():
    from analysis.results.evaluations import finished_evaluations, library_evaluations
    from analysis.runs.request import build_request
    req = build_request(str(MATB), "paper_eq7")
    lib = library_evaluations(req.study, dict(req.preset.settings))
    own = finished_evaluations(load_study(ROOT / "studies/acerola_ccd"), ROOT / "studies/acerola_ccd/runs/paper_eq7")
    assert sorted(e.name.rsplit("/", 1)[1] for e in lib) == sorted(e.name for e in own)
    assert all(e.name.startswith("../acerola_ccd/runs/paper_eq7/") for e in lib)
    by = {e.name.rsplit("/", 1)[1]: e for e in lib}
    for e in own:                          # the same coded points and angles: the factor spaces agree
        assert by[e.name].x == pytest.approx(e.x) and by[e.name].angle == e.angle


def test_settings_differ_ignores_the_window_and_keys_added_since():
    ran = {"a": 1, "measure_min_time": 1.0, "measure_max_time": 2.0}
    now = {"a": 1, "measure_min_time": 5.0, "measure_max_time": 5.0, "new_key": 3}
    assert settings_differ(ran, now) == []
    assert settings_differ({**ran, "a": 2}, now) == ["a"]


def test_a_measurement_preset_may_change_only_the_operating_condition():
    base = {"speed_rpm": 25.0, "spinup_max_time": 2.5, "measure_min_time": 1.0, "sample_interval": 0.04}
    presets = {"p": base, "slow": {**base, "speed_rpm": 10.0, "measure_min_time": 5.0},
               "other": {**base, "speed_rpm": 10.0, "spinup_max_time": 5.0}}
    ok = [Measurement("dynamic_angle_deg", 50.0, 0.4, 0.5, 0.4, "slow")]
    check_against_presets(ok, "p", presets.get, 5.0, "w")
    bad = [Measurement("dynamic_angle_deg", 50.0, 0.4, 0.5, 0.4, "other")]
    with pytest.raises(InputError, match=r"w 1: preset other differs from the calibrated p in spinup_max_time "
                                         r"\(2.5 -> 5.0\), not only in its operating condition"):
        check_against_presets(bad, "p", presets.get, 5.0, "w")


def test_an_observable_the_preset_cannot_give_is_refused():
    s = {"measure_min_time": 0.2, "sample_interval": 0.04}          # 5 frames
    assert "the flow field needs 10" in why_cannot_give("flowing_layer_depth_dp", s)
    assert why_cannot_give("dynamic_angle_deg", s) is None
    assert why_cannot_give("flowing_layer_depth_dp", s, measure_time=5.0) is None
    m = [Measurement("surface_velocity_m_s", 0.4, 0.01, 0.02, 0.01)]
    with pytest.raises(InputError, match="preset p cannot give surface_velocity_m_s"):
        check_against_presets(m, "p", {"p": s}.get, 0.0, "w")


def test_every_observable_reads_from_a_real_summary():
    import json
    s = json.loads((ROOT / "studies/acerola_ccd/runs/paper_eq7/calib01/summary.json").read_text())
    got = {n: value_of(s, n) for n in OBSERVABLES}
    assert got["dynamic_angle_deg"] == (s["angle"]["mean_deg"], s["angle"]["se_deg"])
    assert got["flowing_layer_depth_dp"][0] == s["flow"]["flowing_layer_depth_dp"]
    assert got["surface_velocity_m_s"][0] == s["flow"]["surface_velocity_m_s"]
    assert got["wall_rotation_ratio"][0] == s["wall_rotation_ratio"]
    assert all(v == v for v, _ in got.values())          # every one present (no NaN) in a run that records flow
