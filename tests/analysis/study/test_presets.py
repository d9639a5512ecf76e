"""Run presets: defaults filled from the study, bad values refused with one line (analysis.study.presets)."""
import shutil

import pytest

from analysis.errors import InputError
from analysis.study.presets import load_template, preset_settings, validate_params, with_measure_time
from analysis.study.definition import load_study

STUDY = "studies/acerola_ccd"


def test_paper_preset_takes_the_drum_from_the_study():
    s = preset_settings(load_study(STUDY), "paper")
    assert s["n_particles"] == 627 and s["drum_diameter"] == 0.1 and s["speed_rpm"] == 25.0
    assert s["drum_length"] == 0.1 and s["dt_fraction"] == 0.2
    assert s["restitution_convention"] == "exact"


def _study_with(tmp_path, extra):
    d = tmp_path / "s"
    shutil.copytree(STUDY, d, ignore=shutil.ignore_patterns("runs", "results", "report"))
    with open(d / "study.toml", "a") as f:
        f.write("\n[presets.bad]\n" + extra + "\n")
    return load_study(d)


@pytest.mark.parametrize("extra, msg", [
    ("n_particles = 0", "n_particles = 0 must be a number > 0"),
    ("speed_rpm = -3", "speed_rpm = -3"),
    ("dt_fraction = 0.9", "unstable"),
    ("restitution_convention = 'edem'", "allowed: 'exact', 'paper', 'yade'"),
    ("rolling_lever = 'centroid'", "allowed: 'sphere', 'particle'"),
    ("rolling_model = 'spin'", "allowed: 'relative', 'object'"),
    ("cohesion_model = 'dmt'", "allowed: 'mindlin', 'jkr'"),
    ("object_rolling_cap = 'half'", "allowed: 'stop', 'none'"),
    ("jkr_work = 'eq13'", "allowed: 'eq12', 'eq8'"),
    ("cap_normal_force = 'damped'", "allowed: 'total', 'elastic'"),
    ("cap_normal_force = 'elastic'\nrestitution_convention = 'yade'", "not YADE's en/es"),
    ("cap_normal_force = 'elastic'\ncohesion_model = 'jkr'", "use it with cohesion_model 'mindlin'"),
    ("tangential_damping = 'lammps'", "allowed: 'stick', 'always', 'capped'"),
    ("tangential_damping = 'capped'\nrestitution_convention = 'yade'", "not YADE's en/es"),
    ("tangential_damping = 'capped'\ncohesion_model = 'jkr'", "the JKR engine rewrites"),
    ("tangential_damping = 'capped'\ncap_normal_force = 'elastic'", "does not take cap_normal_force = 'elastic'"),
    ("jkr_hysteresis = 1", "jkr_hysteresis = 1 must be true or false"),
    ("object_rolling_hold = 0", "object_rolling_hold = 0 must be an integer >= 1"),
    ("rolling_model = 'object'\nrolling_lever = 'particle'", "each contact's own lever"),
    ("object_rolling_demand = 0", "object_rolling_demand = 0 must be an integer >= 1"),
    ("object_rolling_demand = 2.5", "object_rolling_demand = 2.5 must be an integer >= 1"),
    ("object_rolling_hold = 3\nobject_rolling_demand = 10", "object_rolling_demand = 10 must be a multiple of object_rolling_hold = 3"),
    ("object_rolling_every = 1", "'object_rolling_every' is now 'object_rolling_hold'"),
    ("object_rolling_demand_every = 10", "'object_rolling_demand_every' is now 'object_rolling_demand'"),
    ("wall_friction = -0.1", "outside the allowed range"),
    ("colour = 3", "unknown key 'colour'"),
    ("sample_interval = 'fast'", "sample_interval = 'fast' must be a number"),
    ("measure_min_time = 4.0\nmeasure_max_time = 2.0", "measure_min_time 4.0 > measure_max_time 2.0"),
])
def test_bad_preset_values_are_refused(tmp_path, extra, msg):
    with pytest.raises(InputError, match=msg.replace("(", r"\(").replace(")", r"\)").replace("'", "'")):
        preset_settings(_study_with(tmp_path, extra), "bad")


def test_unknown_preset_and_bad_parameters():
    with pytest.raises(InputError, match="no preset 'nope'"):
        preset_settings(load_study(STUDY), "nope")
    ok = dict(shear_modulus=6e6, restitution=0.5, static_friction=0.5, rolling_friction=0.1,
              interface_energy=0.06, poisson_ratio=0.25)
    validate_params(ok)
    for k, v in [("restitution", 1.2), ("restitution", 0.0), ("static_friction", -0.1), ("shear_modulus", 0.0),
                 ("poisson_ratio", 0.5), ("interface_energy", -1.0), ("rolling_friction", float("nan"))]:
        with pytest.raises(InputError, match=k):
            validate_params({**ok, k: v})
    with pytest.raises(InputError, match="missing parameter 'poisson_ratio'"):
        validate_params({k: v for k, v in ok.items() if k != "poisson_ratio"})


def test_template_checks(tmp_path):
    t = load_template(f"{STUDY}/clump_template.json")
    assert len(t["spheres"]) == 12 and t["mass"] > 0
    bad = tmp_path / "t.json"
    bad.write_text('{"spheres": [[0, 0, 0, -1]], "mass": 1, "principal_inertia": [1, 1, 1]}')
    with pytest.raises(InputError, match="r>0"):
        load_template(str(bad))
    bad.write_text("{not json")
    with pytest.raises(InputError, match="not valid JSON"):
        load_template(str(bad))


def test_the_corrected_model_preset_applies_eq7_every_step():
    s = preset_settings(load_study(STUDY), "paper_eq7")
    assert (s["rolling_model"], s["object_rolling_hold"], s["object_rolling_demand"]) == ("object", 1, 10)


# (hold, demand) of each preset, and the keys its finished runs recorded (every, demand_every): unchanged,
# so that no finished run is set aside as stale (pipeline._stale_reason compares the keys a run recorded)
ROLLING = {"paper": (10, 10, 10, None), "paper_lever": (10, 10, 10, None), "smoke": (10, 10, 10, None),
           "paper_object_rolling": (10, 10, 10, None), "paper_object_every_step": (1, 1, 1, None),
           "paper_eq7": (1, 10, 1, 10), "paper_eq7_wall05": (1, 10, 1, 10)}


@pytest.mark.parametrize("preset", sorted(ROLLING))
def test_the_rolling_intervals_and_the_keys_runs_recorded_before_them(preset):
    s = preset_settings(load_study(STUDY), preset)
    assert (s["object_rolling_hold"], s["object_rolling_demand"], s["object_rolling_every"],
            s["object_rolling_demand_every"]) == ROLLING[preset]


def test_the_recorded_keys_follow_the_intervals(tmp_path):
    """A preset's own hold and demand, recorded in the old keys too: a change of either changes what a finished
    run is compared on."""
    s = preset_settings(_study_with(tmp_path, "rolling_model = 'object'\nobject_rolling_hold = 5\n"
                                              "object_rolling_demand = 20"), "bad")
    assert (s["object_rolling_every"], s["object_rolling_demand_every"]) == (5, 20)


def test_a_measure_time_fixes_the_measuring_window_and_nothing_else():
    """with_measure_time(settings, S): measure_min_time = measure_max_time = S, every other key as given;
    0 leaves the preset's window; a negative or non-finite time is refused."""
    paper = preset_settings(load_study(STUDY), "paper")
    longer = with_measure_time(paper, 4.5)
    assert longer["measure_min_time"] == longer["measure_max_time"] == 4.5
    assert paper["measure_max_time"] == 2.0          # the preset itself is not changed
    assert {k: v for k, v in longer.items() if not k.startswith("measure_")} == \
        {k: v for k, v in paper.items() if not k.startswith("measure_")}
    assert with_measure_time(paper, 0) == paper
    for bad in (-1.0, float("nan"), float("inf"), True):
        with pytest.raises(InputError, match="measure time"):
            with_measure_time(paper, bad)


def test_a_preset_like_another_is_that_preset_with_its_own_keys_on_top():
    """like = "BASE": the base's resolved settings, the preset's own keys over them, down a chain of any length;
    ``like`` itself is no setting."""
    study = load_study(STUDY)
    eq7 = preset_settings(study, "paper_eq7")
    assert preset_settings(study, "paper_eq7_40rpm") == {**eq7, "speed_rpm": 40.0}
    assert preset_settings(study, "paper_eq7_wall05_w5") == {**eq7, "wall_friction": 0.5, "measure_min_time": 5.0,
                                                             "measure_max_time": 5.0}
    assert eq7["spinup_max_time"] == preset_settings(study, "paper")["spinup_max_time"] == 2.5
    assert "like" not in eq7 and study.presets["paper_eq7"]["like"] == "paper"


@pytest.mark.parametrize("extra, msg", [
    ('like = "nosuch"', "[presets.bad] like = 'nosuch' must name a preset of the study ("),
    ("like = 3", "[presets.bad] like = 3 must name a preset of the study"),
    ('like = "bad"', "[presets.bad] like = 'bad' closes a cycle (bad -> bad)"),
    ('like = "bad2"\n[presets.bad2]\nlike = "bad"', "[presets.bad2] like = 'bad' closes a cycle (bad -> bad2 -> bad)"),
    ('like = "c1"\n[presets.c1]\nlike = "c2"\n[presets.c2]\nlike = "c1"', "closes a cycle (c1 -> c2 -> c1)"),
    ('like = "bad2"\n[presets.bad2]\ncolour = 1', "[presets.bad2]: unknown key 'colour' (allowed: like, template"),
    ('like = "bad2"\n[presets.bad2]\nobject_rolling_every = 1', "[presets.bad2]: 'object_rolling_every' is now"),
    ('like = "bad2"\n[presets.bad2]\nn_particles = 0', "[presets.bad]: n_particles = 0 must be a number > 0"),
])
def test_a_bad_like_chain_is_one_line(tmp_path, extra, msg):
    with pytest.raises(InputError) as e:
        preset_settings(_study_with(tmp_path, extra), "bad")
    assert msg in str(e.value) and "\n" not in str(e.value)


def test_a_preset_key_overrides_its_base_and_the_base_keeps_its_own(tmp_path):
    study = _study_with(tmp_path, 'like = "paper_eq7_10rpm"\nspeed_rpm = 25.0\nwall_friction = 0.8')
    s = preset_settings(study, "bad")
    assert (s["speed_rpm"], s["wall_friction"], s["spinup_max_time"], s["rolling_model"]) == (25.0, 0.8, 5.0, "object")
    assert preset_settings(study, "paper_eq7_10rpm")["speed_rpm"] == 10.0


@pytest.mark.parametrize("value, msg", [('"long"', "drum_length = 'long' must be a number > 0"),
                                        ("[0.1]", r"drum_length = \[0.1\] must be a number > 0"),
                                        ("-0.1", "drum_length = -0.1 must be a number > 0")])
def test_an_assumed_drum_length_not_a_length_is_one_line(tmp_path, value, msg):
    """[assumptions.drum_length] value, the presets' default drum length, refused by its key when not a length."""
    d = tmp_path / "s"
    shutil.copytree(STUDY, d, ignore=shutil.ignore_patterns("runs", "results", "report"))
    toml = (d / "study.toml").read_text()
    old = "[assumptions.drum_length]\nvalue = 0.1\n"
    assert old in toml
    (d / "study.toml").write_text(toml.replace(old, f"[assumptions.drum_length]\nvalue = {value}\n"))
    with pytest.raises(InputError, match=msg) as e:
        preset_settings(load_study(d), "paper")
    assert "\n" not in str(e.value)


def test_template_not_a_file_name_is_refused_as_such(tmp_path):
    with pytest.raises(InputError, match="template = '' must be a file name in the study folder"):
        preset_settings(_study_with(tmp_path, 'template = ""'), "bad")


def test_speeds_base_speed_not_a_number_is_the_base_presets_one_line(tmp_path):
    """[speeds] compares its presets' speeds with the base's: a base speed_rpm that is not a number is refused as
    the base preset would refuse it, not a traceback."""
    d = tmp_path / "s"
    shutil.copytree(STUDY, d, ignore=shutil.ignore_patterns("runs", "results", "report"))
    toml = (d / "study.toml").read_text()
    head = toml.index("\n", toml.index("\n[presets.paper_eq7]") + 1) + 1   # after the base preset's header line
    (d / "study.toml").write_text(toml[:head] + 'speed_rpm = "fast"\n' + toml[head:])
    with pytest.raises(InputError, match=r"\[presets.paper_eq7\]: speed_rpm = 'fast' must be a number > 0$"):
        load_study(d)


def test_verlet_factor_not_a_finite_number_is_refused(tmp_path):
    with pytest.raises(InputError, match="verlet_factor = inf must be a finite number"):
        preset_settings(_study_with(tmp_path, "verlet_factor = inf"), "bad")
