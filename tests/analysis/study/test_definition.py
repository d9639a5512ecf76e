"""analysis.study.definition: loading, coded<->physical against Table 3, validation errors."""
import re

import pytest

from analysis.stats.design import orthogonal_alpha
from analysis.errors import InputError
from analysis.study.definition import load_study
from analysis.paths import ROOT as PROJECT_ROOT

STUDY = PROJECT_ROOT / "studies" / "acerola_ccd"
TOML = (STUDY / "study.toml").read_text()
# paper Table 3, as printed (levels -1.607, -1, 0, +1, +1.607)
TABLE3 = {
    "shear_modulus": ["1.178e6", "3.000e6", "6.000e6", "9.000e6", "1.082e7"],
    "restitution": ["0.018", "0.200", "0.500", "0.800", "0.982"],
    "static_friction": ["0.018", "0.200", "0.500", "0.800", "0.982"],
    "rolling_friction": ["0.004", "0.050", "0.125", "0.200", "0.246"],
    "interface_energy": ["0.002", "0.024", "0.060", "0.096", "0.118"],
}


def half_unit(printed: str) -> float:
    """Half a unit in the last printed digit of a decimal like '1.178e6' or '0.004'."""
    mant, _, exp = printed.partition("e")
    decimals = len(mant.split(".")[1]) if "." in mant else 0
    return 0.5 * 10.0 ** (-decimals) * 10.0 ** int(exp or 0)


def test_loads_sections():
    s = load_study(STUDY)
    assert s.name == "acerola_ccd"
    assert [f.key for f in s.factors] == ["x1", "x2", "x3", "x4", "x5"]
    assert [f.name for f in s.factors] == list(TABLE3)
    assert s.drum["n_particles"] == 627 and s.experiment["dynamic_angle_deg"] == 52.6
    assert s.material["poisson_ratio"] == 0.25 and s.seed == 20260613
    assert "drum_length" in s.assumptions and isinstance(s.presets, dict)


def test_coded_physical_linear_through_table3():
    s = load_study(STUDY)
    a = orthogonal_alpha(16, 28)
    for f in s.factors:
        printed = TABLE3[f.name]
        for c, p in zip((-a, -1.0, 0.0, 1.0, a), printed):
            assert abs(f.to_physical(c) - float(p)) <= half_unit(p) * (1 + 1e-9), (f.name, c)
        assert f.to_coded(f.to_physical(0.37)) == pytest.approx(0.37)
    # Table 3's axial levels were computed with the exact alpha (1.6072), not the printed 1.607:
    g = s.factor("shear_modulus")
    assert abs(g.to_physical(-1.607) - 1.178e6) > half_unit("1.178e6")   # 1.179e6
    assert g.to_physical(-1.607) == pytest.approx(1.179e6)
    assert s.factor("rolling_friction").to_physical(-1.607) == pytest.approx(0.004475)
    assert s.factor("interface_energy").to_physical(-1.607) == pytest.approx(0.002148)


def write(tmp_path, text):
    (tmp_path / "study.toml").write_text(text)
    return tmp_path


@pytest.mark.parametrize("old,new,msg", [
    ('dynamic_angle_deg = 52.6', 'dynamic_angle_deg = "steep"', "not a finite number"),
    ('n_particles = 627', 'n_particles = 0', "n_particles"),
    ('speed_rpm = 25.0', 'speed_rpm = 0.0', "speed_rpm"),
    ('poisson_ratio = 0.25', 'poisson_ratio = 0.5', "poisson_ratio"),
    ('poisson_ratio = 0.25', 'poisson_ratio = 0.0', "poisson_ratio"),
    ('levels = [0.018, 0.2, 0.5, 0.8, 0.982]\n[factors.x3]', 'levels = [0.018, 0.2, 0.5, 0.8, 1.1]\n[factors.x3]', "restitution"),
    ('levels = [0.018, 0.2, 0.5, 0.8, 0.982]\n[factors.x4]', 'levels = [-0.1, 0.2, 0.5, 0.8, 0.982]\n[factors.x4]', "static_friction"),
    ('levels = [1.178e6, 3.0e6, 6.0e6, 9.0e6, 1.082e7]', 'levels = [-1.0e6, 3.0e6, 6.0e6, 9.0e6, 1.082e7]', "shear_modulus"),
    ('levels = [0.002, 0.024, 0.06, 0.096, 0.118]', 'levels = [-0.002, 0.024, 0.06, 0.096, 0.118]', "interface_energy"),
    ('levels = [0.004, 0.05, 0.125, 0.2, 0.246]', 'levels = [0.004, 0.05, 0.125, 0.1, 0.246]', "not increasing"),
    ('levels = [0.004, 0.05, 0.125, 0.2, 0.246]', 'levels = [0.004, 0.05, "x", 0.2, 0.246]', "not a finite number"),
    ('diameter = 0.1 ', 'diameter = 0.1\nlength = 0.1 ', "unknown key 'length'"),
    ('real_density = 1344.85', 'density = 1344.85', "missing key 'real_density'"),
    ('[seed]\nvalue = 20260613', '[sead]\nvalue = 20260613', "missing key 'seed'"),
    ('removed_runs = [21]', 'removed_runs = ["21"]', "removed_runs = ['21'] must be a list of run ids"),
    ('best_runs = [16, 20, 25]', 'best_runs = [16, 0]', "best_runs = [16, 0] must be a list of run ids"),
    ('dominant_factors = ["x3", "x4"]', 'dominant_factors = ["x3", "x9"]', "dominant_factors = ['x3', 'x9']"),
    ('removed_runs = [21]', 'removed_run = [21]', "[paper] unknown key 'removed_run'"),
    ('baseline = "paper_eq7"', 'baseline = "paper_eq9"', "[screen] baseline = 'paper_eq9' must name a preset"),
    ('pair_factor = "x4"', 'pair_factor = "x7"', "[screen] pair_factor = 'x7' must be a factor key"),
    ('worst = 2 ', 'worst = -1 ', "[screen] worst = -1 must be an integer in 0..10"),
    ('centre = true', 'centre = 1', "[screen] centre = 1 must be true or false"),
    ('min_gain_deg = 1.0', 'min_gain = 1.0', "[screen] unknown key 'min_gain'"),
    ('max_regime_loss = 1 ', 'max_regime_loss = -1 ', "[screen] max_regime_loss = -1 must be an integer >= 0"),
    ('max_regime_loss = 1 ', 'max_regime_loss = 1\nregime_reasons = {paper_eq9 = "why"} ',
     "[screen] regime_reasons = {'paper_eq9': 'why'} must be a table of preset"),
    ('max_regime_loss = 1 ', 'max_regime_loss = 1\nregime_reasons = {paper = ""} ',
     "[screen] regime_reasons = {'paper': ''} must be a table of preset"),
    ('plus = [8, 16]', 'plus = [8, 8]', "[screen] contrasts plus = [8, 8] must be a list of distinct run ids"),
    ('minus = [4, 12]}', 'minus = [4, 12], min_fraction = 1.5}', "[screen] contrasts min_fraction = 1.5 must be a "
     "number in (0, 1]"),
    ('{name = "e at mu_s 0.8", ', '{', "[screen] contrasts: missing key 'name'"),
    ('plus = [8, 16]', 'plus = [8, 4]', "[screen] contrasts 'e at mu_s 0.8, mu_r 0.2': run 4 is both in plus and"),
    ('minus = [4, 12]}', 'minus = [4, 12], runs = [1]}', "[screen] contrasts: unknown key 'runs'"),
    ('base = "paper_eq7" ', 'base = "paper_eq9" ', "[speeds] base = 'paper_eq9' must name a preset"),
    ('presets = ["paper_eq7_10rpm", "paper_eq7_40rpm"]', 'presets = ["paper_eq7_10rpm", "paper_eq7_10rpm"]',
     "must be a list of 1 to 3 distinct presets"),
    ('presets = ["paper_eq7_10rpm", "paper_eq7_40rpm"]', 'presets = ["paper_eq7_10rpm", "paper_eq7_wall05"]',
     "[speeds] preset 'paper_eq7_wall05' must set a speed_rpm other than the base's 25 rpm"),
    ('speed_rpm = 40.0', 'speed_rpm = 25.0', "[speeds] preset 'paper_eq7_40rpm' must set a speed_rpm other than"),
    ('replicates = 2 ', 'replicates = 0 ', "[speeds] replicates = 0 must be an integer in 1..6"),
    ('preset = "paper" ', 'preset = "paper9" ', "[crosscheck] preset = 'paper9' must name a preset of the study"),
    ('points = [27, 28, 23,', 'points = [27, 27, 23,', "[crosscheck] points = [27, 27, 23, 24, 21, 22, 2, 4, 12, 14] "
     "must be a list of distinct run ids"),
    ('points = [27, 28, 23,', 'points = [0, 28, 23,', "[crosscheck] points = [0, 28, "),
    ('{low = 21, high = 22}', '{low = 21, high = 21}', "[crosscheck] axial_pairs = [21, 21] must be a list of distinct"),
    ('{low = 21, high = 22}', '{low = 21}', "[crosscheck] axial_pairs: missing key 'high'"),
    ('high = 24, com_angle = true}', 'high = 24, com_angle = 1}', "[crosscheck] axial_pairs com_angle = 1 must be true"),
    ('{factor = "x3", level = -1,', '{factor = "x6", level = -1,', "[crosscheck] factorial_notes factor = 'x6' must be"),
    ('level = 1, note = "high mu_r"', 'level = "+1", note = "high mu_r"', "factorial_notes level: '+1' is not a finite"),
    ('note = "high mu_r"', 'note = ""', "[crosscheck] factorial_notes note = '' must be a non-empty string"),
    ('common = ["paper", "paper_eq7"]', 'common = ["paper_lever"]', "[crosscheck] common = ['paper_lever'] must be a "
     "list of the presets in [crosscheck.yade]"),
    ('paper_eq7 = "YADE Eq. 7 every step (paper_eq7)"', 'paper_eq9 = "YADE"', "[crosscheck] yade must be a table of "
     "presets of the study"),
    ('table2 = "table2.csv"', '', "[crosscheck] needs the reference code's run table ([design] table2)"),
    ('axial_pairs = [', 'axial_pair = [', "[crosscheck] unknown key 'axial_pair'"),
    ('taper = 0.5', 'taper = 2.5', "[clump] taper = 2.5 must be a number in [0, 1.9]"),
    ('jitter_over_r = 0.05', 'jiter_over_r = 0.05', "[clump] unknown key 'jiter_over_r'"),
    ('label = "acerola"', 'label = ""', "[clump] label = '' must be a non-empty string"),
    ('measured_diameter_key = "paper_pycnometer_d_p"', 'measured_diameter_key = "d p"', "is not an identifier"),
    ('[assumptions.drum_length]', '[assumptions.rolling_model]\nvalue = "capped spring"\n[assumptions.drum_length]',
     "[assumptions.rolling_model]: no run reads it (read: drum_length); state the assumption as a comment"),
])
def test_validation_errors(tmp_path, old, new, msg):
    assert old in TOML, old
    d = write(tmp_path, TOML.replace(old, new, 1))
    with pytest.raises(InputError, match=re.escape(msg)) as e:
        load_study(d)
    assert "\n" not in str(e.value) and "study.toml" in str(e.value)


def test_presets_exposed(tmp_path):
    d = write(tmp_path, TOML + '\n[presets.test_extra]\nn_particles = 100\nt_end = 0.5\n')
    s = load_study(d)
    assert s.presets["test_extra"] == {"n_particles": 100, "t_end": 0.5}
    d = write(tmp_path, TOML + '\n[presets]\nbad = 3\n')
    with pytest.raises(InputError, match="presets"):
        load_study(d)


def test_missing_file(tmp_path):
    with pytest.raises(InputError, match="no such study"):
        load_study(tmp_path)


def test_paper_section_is_study_data(tmp_path):
    """The paper's own statements about its analysis come from [paper]; a study without it claims none."""
    s = load_study(STUDY)
    assert {k: s.paper[k] for k in ("removed_runs", "best_runs", "dominant_factors")} == \
        {"removed_runs": [21], "best_runs": [16, 20, 25], "dominant_factors": ["x3", "x4"]}
    assert s.has_paper and s.paper["removed_note"] == "strongly numeric inconsistent"
    assert s.paper["surface"]["b0"] == 54.731 and s.paper["surface"]["B"][2][2] == -8.502
    assert s.paper_table == s.directory / "table2.csv"
    start, end = TOML.index("[paper]"), TOML.index("# ---- Named assumptions")
    bare = load_study(write(tmp_path, TOML[:start] + TOML[end:]))
    assert bare.paper == {"removed_runs": [], "best_runs": [], "dominant_factors": [], "removed_note": "",
                          "star_note": "", "surface": None}
    assert not bare.has_paper and bare.paper_table is None


def test_crosscheck_section_is_study_data(tmp_path):
    """[crosscheck] as written in study.toml, the defaults filled in; a study without it has none."""
    c = load_study(STUDY).crosscheck
    assert c["preset"] == "paper" and c["points"] == [27, 28, 23, 24, 21, 22, 2, 4, 12, 14]
    assert c["axial_pairs"] == [{"low": 23, "high": 24, "com_angle": True}, {"low": 21, "high": 22, "com_angle": False}]
    assert [n["factor"] for n in c["factorial_notes"]] == ["x3", "x4"] and c["factorial_notes"][0]["level"] == -1.0
    assert list(c["yade"]) == ["paper", "paper_object_rolling", "paper_eq7"] and c["common"] == ["paper", "paper_eq7"]
    start, end = TOML.index("[crosscheck]"), TOML.index("[clump]")
    assert load_study(write(tmp_path, TOML[:start] + TOML[end:])).crosscheck == {}
    minimal = TOML[:start] + '[crosscheck]\npreset = "smoke"\npoints = [3]\n' + TOML[end:]
    assert load_study(write(tmp_path, minimal)).crosscheck == {
        "preset": "smoke", "points": [3], "axial_pairs": [], "factorial_notes": [], "yade": {}, "common": []}


def test_paper_surface_and_fixed_parameters_are_validated(tmp_path):
    bad_b = TOML.replace("b = [0.0, -1.066, 0.0, 4.021, 0.0]", "b = [0.0, -1.066]")
    with pytest.raises(InputError, match=r"\[paper.surface\] b must be a list of 5 numbers"):
        load_study(write(tmp_path, bad_b))
    asym = TOML.replace("B = [[1.691, 0.578,", "B = [[1.691, 0.579,")
    with pytest.raises(InputError, match="B must be symmetric"):
        load_study(write(tmp_path, asym))
    # a contact parameter that is not a factor needs a [fixed] value; a factor cannot also be fixed
    start = TOML.index("[factors.x5]")
    end = TOML.index("[design]")
    four = TOML[:start] + TOML[end:]
    four = four[:four.index("[paper]")] + four[four.index("[calibration]"):]     # its surface is in 5 factors
    with pytest.raises(InputError, match="no factor for parameter 'interface_energy' and no \\[fixed\\] value"):
        load_study(write(tmp_path, four))
    s = load_study(write(tmp_path, four + "\n[fixed]\ninterface_energy = 0.0\n"))
    assert s.fixed == {"interface_energy": 0.0}
    with pytest.raises(InputError, match="restitution is also a factor"):
        load_study(write(tmp_path, TOML + "\n[fixed]\nrestitution = 0.5\n"))
    with pytest.raises(InputError, match="outside the allowed range"):
        load_study(write(tmp_path, four + "\n[fixed]\ninterface_energy = -1.0\n"))


def test_fixed_value_shown_as_the_number_it_is_and_a_factor_refused_before_its_value(tmp_path):
    """[fixed] shows an integer given as the float it becomes; a factor given a [fixed] value is refused as such,
    whatever the value."""
    start, end = TOML.index("[factors.x5]"), TOML.index("[design]")
    four = TOML[:start] + TOML[end:]
    four = four[:four.index("[paper]")] + four[four.index("[calibration]"):]
    with pytest.raises(InputError, match=r"\[fixed\] interface_energy: -1\.0 outside the allowed range \[0, inf\)"):
        load_study(write(tmp_path, four + "\n[fixed]\ninterface_energy = -1\n"))
    with pytest.raises(InputError, match=r"\[fixed\] restitution is also a factor: give it one place"):
        load_study(write(tmp_path, TOML + "\n[fixed]\nrestitution = 5\n"))


@pytest.mark.parametrize("old,new,msg", [
    ('free = ["x3", "x4"]', 'free = [["x3"], "x4"]',
     "[calibration] free = [['x3'], 'x4'] must be two different factor keys of x1, x2, x3, x4, x5"),
    ('common = ["paper", "paper_eq7"]', 'common = [["paper"]]',
     "[crosscheck] common = [['paper']] must be a list of the presets in [crosscheck.yade]"),
])
def test_a_list_where_a_name_goes_is_one_line_not_a_traceback(tmp_path, old, new, msg):
    assert old in TOML, old
    with pytest.raises(InputError, match=re.escape(msg)) as e:
        load_study(write(tmp_path, TOML.replace(old, new, 1)))
    assert "\n" not in str(e.value)
