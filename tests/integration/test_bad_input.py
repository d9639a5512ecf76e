"""Bad input: study files, presets, job tables, measured data and CLI flags are refused
before anything starts, with ONE line on stderr (file, row/key, value, allowed range), exit 2,
no traceback, and nothing already computed is touched (runs/ and results/ hashed before/after).

Each case goes through the real entry point: ``python3 -m analysis VERB``, ``make ccd`` or the job
launcher. The study copy holds a finished-looking run folder and a results CSV; a case whose
validation were missing would start ``ccd``, which would move that folder aside (hash change).
"""
from __future__ import annotations

import json
import re
import shutil
import subprocess

import pytest


STUDY_EDITS = {   # id: (old text in study.toml, new text, substrings the message must contain)
    "restitution_above_1": ("levels = [0.018, 0.2, 0.5, 0.8, 0.982]\n[factors.x3]",
                            "levels = [0.018, 0.2, 0.5, 0.8, 1.2]\n[factors.x3]",
                            ["[factors.x2] levels[4]", "1.2", "(0, 1]", "restitution"]),
    "restitution_zero": ("levels = [0.018, 0.2, 0.5, 0.8, 0.982]\n[factors.x3]",
                         "levels = [0.0, 0.2, 0.5, 0.8, 0.982]\n[factors.x3]",
                         ["[factors.x2] levels[0]", "0.0", "(0, 1]"]),
    "negative_friction": ('name = "static_friction"\nunit = "-"\nlevels = [0.018,',
                          'name = "static_friction"\nunit = "-"\nlevels = [-0.1,',
                          ["[factors.x3] levels[0]", "-0.1", "[0, inf)", "static_friction"]),
    "zero_modulus": ("levels = [1.178e6,", "levels = [0.0,", ["[factors.x1] levels[0]", "(0, inf)", "shear_modulus"]),
    "poisson_half": ("poisson_ratio = 0.25 ", "poisson_ratio = 0.5 ", ["poisson_ratio", "0.5", "(0, 0.5)"]),
    "poisson_zero": ("poisson_ratio = 0.25 ", "poisson_ratio = 0.0 ", ["poisson_ratio", "0.0", "(0, 0.5)"]),
    "negative_interface_energy": ("levels = [0.002,", "levels = [-0.002,",
                                  ["[factors.x5] levels[0]", "-0.002", "[0, inf)", "interface_energy"]),
    "unknown_parameter": ('name = "shear_modulus"', 'name = "shear_modulos"',
                          ["[factors.x1]", "'shear_modulos'", "allowed: shear_modulus"]),
    "missing_parameter": ('[factors.x5]\nname = "interface_energy"\nunit = "J/m^2"\n'
                          'levels = [0.002, 0.024, 0.06, 0.096, 0.118]\n', "",
                          ["[factors]", "'interface_energy'"]),
    "non_numeric_level": ("levels = [1.178e6, 3.0e6,", 'levels = [1.178e6, "3.0e6",',
                          ["[factors.x1] levels[1]", "'3.0e6'", "not a finite number"]),
    "level_off_the_line": ("levels = [0.004, 0.05,", "levels = [0.03, 0.05,",
                           ["[factors.x4]", "0.03", "coded -1.607"]),
    "unknown_drum_key": ("n_particles = 627 ", 'colour = "red"\nn_particles = 627 ', ["[drum]", "'colour'"]),
    "missing_drum_key": ("speed_rpm = 25.0 ", "", ["[drum]", "missing key 'speed_rpm'"]),
    "drum_zero_particles": ("n_particles = 627 ", "n_particles = 0 ", ["[drum] n_particles", "0", "> 0"]),
    "drum_zero_speed": ("speed_rpm = 25.0 ", "speed_rpm = 0.0 ", ["[drum] speed_rpm", "0.0", "> 0"]),
    "seed_not_integer": ("value = 20260613", "value = 1.5", ["[seed] value", "1.5", "integer"]),
    "not_toml": ("[study]\n", "[study\n", ["study.toml", "not valid TOML"]),
    "experiment_angle_out_of_range": ("dynamic_angle_deg = 52.6 ", "dynamic_angle_deg = 95.0 ",
                                      ["[experiment] dynamic_angle_deg", "95.0", "(0, 90)"]),
}
PRESET_EDITS = {  # id: (old line of the tiny preset, new line(s), substrings)
    "zero_particles": ("n_particles = 15", "n_particles = 0", ["[presets.tiny]", "n_particles = 0", "> 0"]),
    "fractional_particles": ("n_particles = 15", "n_particles = 15.5", ["n_particles = 15.5", "integer"]),
    "non_numeric_particles": ("n_particles = 15", 'n_particles = "many"', ["n_particles = 'many'", "number"]),
    "too_many_particles": ("n_particles = 15", "n_particles = 500",
                           ["n_particles = 500", "do not fit the drum", "allowed 1.."]),
    "zero_speed": ("drum_segments = 24", "drum_segments = 24\nspeed_rpm = 0", ["speed_rpm = 0", "> 0"]),
    "drum_too_small": ("drum_diameter = 0.05", "drum_diameter = 0.02",
                       ["drum_diameter = 0.02", "too small for the clump", "allowed > 0.03"]),
    "drum_too_short": ("drum_length = 0.025", "drum_length = 0.01", ["drum_length = 0.01", "allowed > 0.01"]),
    "negative_diameter": ("drum_diameter = 0.05", "drum_diameter = -0.05", ["drum_diameter = -0.05", "> 0"]),
    "unknown_preset_key": ("drum_segments = 24", "drum_segments = 24\nfoo = 1", ["unknown key 'foo'", "allowed:"]),
    "dt_fraction_unstable": ("drum_segments = 24", "drum_segments = 24\ndt_fraction = 0.9",
                             ["dt_fraction = 0.9", "0.5"]),
    "negative_time": ("settle_max_time = 0.1", "settle_max_time = -0.1", ["settle_max_time = -0.1", "> 0"]),
    "boolean_value": ("target_se_deg = 5.0", "target_se_deg = true", ["target_se_deg = True", "> 0"]),
    "unknown_convention": ("drum_segments = 24", 'drum_segments = 24\nrestitution_convention = "magic"',
                           ["restitution_convention = 'magic'", "'exact'"]),
    "min_above_max": ("measure_min_time = 0.05", "measure_min_time = 0.5",
                      ["measure_min_time 0.5 > measure_max_time 0.1"]),
    "negative_wall_friction": ("drum_segments = 24", "drum_segments = 24\nwall_friction = -0.2",
                               ["wall_friction", "-0.2", "[0, inf)"]),
    "missing_template": ("drum_segments = 24", 'drum_segments = 24\ntemplate = "nosuch.json"',
                         ["nosuch.json", "cannot read clump template"]),
    "like_unknown_base": ("drum_segments = 24", 'drum_segments = 24\nlike = "nosuch"',
                          ["[presets.tiny] like = 'nosuch'", "must name a preset of the study"]),
    "like_cycle": ("drum_segments = 24", 'drum_segments = 24\nlike = "tiny"',
                   ["[presets.tiny] like = 'tiny'", "closes a cycle (tiny -> tiny)"]),
}
CCD_FLAGS = {     # id: (ccd flags replacing the good ones, substrings)
    "unknown_preset": (["--preset", "nosuch"], ["no preset 'nosuch'", "have:"]),
    "unknown_run_id": (["--runs", "99"], ["--runs", "99", "1..28"]),
    "run_id_not_integer": (["--runs", "abc"], ["--runs", "'abc'"]),
    "zero_jobs": (["--jobs", "0"], ["--jobs 0", ">= 1"]),
    "zero_threads": (["--threads", "0"], ["--threads 0", ">= 1"]),
}


@pytest.fixture
def study(tmp_path, h):
    """A study copy (preset tiny) with a finished-looking run 27 and a results CSV to guard."""
    s = h.make_study(tmp_path / "study")
    run = s / "runs" / "tiny" / "run27"
    run.mkdir(parents=True)
    (run / "summary.json").write_text(json.dumps({"status": "ok", "run": 27}))
    (run / "timeseries.csv").write_text("time,phase\n0.02,settle\n")
    (s / "results" / "tiny").mkdir(parents=True)
    (s / "results" / "tiny" / "results.csv").write_text("run,phi\n27,50.0\n")
    return s


def _check_refused(h, r: subprocess.CompletedProcess, study, before, expect, make: bool = False) -> None:
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    if make:   # make adds its own 'make: *** [...] Error 2' line ('make[1]: ...' when run under make test)
        lines = [ln for ln in lines if not re.match(r"^make(\[\d+\])?: ", ln)]
    assert r.returncode == 2, (r.returncode, r.stdout, r.stderr)
    assert "Traceback" not in r.stderr, r.stderr
    assert len(lines) == 1, r.stderr
    assert lines[0].startswith("error: "), lines[0]
    for piece in expect:
        assert piece in lines[0], (piece, lines[0])
    assert h.tree_hash(study / "runs", study / "results") == before
    assert not (study / "runs" / "tiny" / "jobs.table").exists()


def _ccd(h, study, *flags):
    args = {"--preset": "tiny", "--runs": "27", "--jobs": "1", "--threads": "1"}
    for k, v in zip(flags[::2], flags[1::2]):
        args[k] = v
    return h.cli("ccd", "--study", str(study), "--no-report", "--poll", "0.5",
                 *[x for kv in args.items() for x in kv], timeout=60)


@pytest.mark.parametrize("case", sorted(STUDY_EDITS))
def test_bad_study_file(h, study, case):
    old, new, expect = STUDY_EDITS[case]
    toml = study / "study.toml"
    text = toml.read_text()
    assert old in text
    toml.write_text(text.replace(old, new, 1))
    before = h.tree_hash(study / "runs", study / "results")
    _check_refused(h, _ccd(h, study), study, before, [str(toml)] + expect)


@pytest.mark.parametrize("case", sorted(PRESET_EDITS))
def test_bad_preset(h, study, case):
    old, new, expect = PRESET_EDITS[case]
    assert old in h.TINY_PRESET
    toml = study / "study.toml"
    toml.write_text(toml.read_text().replace(h.TINY_PRESET, h.TINY_PRESET.replace(old, new, 1)))
    before = h.tree_hash(study / "runs", study / "results")
    _check_refused(h, _ccd(h, study), study, before, expect)


@pytest.mark.parametrize("case", sorted(CCD_FLAGS))
def test_bad_ccd_flags(h, study, case):
    flags, expect = CCD_FLAGS[case]
    before = h.tree_hash(study / "runs", study / "results")
    _check_refused(h, _ccd(h, study, *flags), study, before, expect)


def test_study_path_unsafe_for_yade_batchs_shell(h, study, tmp_path):
    """yade-batch pastes the table path unquoted into `sh -c`: such a path is refused up front."""
    bad = tmp_path / "st;touch pwned"
    shutil.copytree(study, bad)
    before = h.tree_hash(bad / "runs", bad / "results")
    r = _ccd(h, bad)
    _check_refused(h, r, bad, before, ["--study", "st;touch pwned", "allowed: letters"])
    assert not (h.ROOT / "pwned").exists()


# ---------------------------------------------------------------- measured data and other verbs
def _csv(tmp_path, text, name="runs.csv"):
    p = tmp_path / name
    p.write_text(text)
    return str(p)


GOOD_ROWS = "".join(f"{i},{x:.3f},{50 + i * 0.3:.2f}\n" for i, x in enumerate([-1, 1, -1, 1, 0, 0, -1.6, 1.6], 1))
DATA_CASES = {    # id: (argv builder(tmp_path, study) -> list, substrings)
    "fit_non_numeric_cell": (lambda t, s: ["fit", "--data", _csv(t, "run,x1,phi\n1,-1,46.2\n2,1,abc\n")],
                             ["runs.csv", "row 2", "column 'phi'", "'abc'", "finite number"]),
    "fit_duplicate_run": (lambda t, s: ["fit", "--data", _csv(t, "run,x1,phi\n1,-1,46.2\n1,1,50.1\n")],
                          ["runs.csv", "column 'run'", "duplicate run id 1"]),
    "fit_missing_response": (lambda t, s: ["fit", "--data", _csv(t, "run,x1,angle\n1,-1,46.2\n")],
                             ["runs.csv", "missing response column 'phi'"]),
    "fit_no_such_file": (lambda t, s: ["fit", "--data", str(t / "nosuch.csv")], ["nosuch.csv", "no such file"]),
    "fit_alpha_out_of_range": (lambda t, s: ["fit", "--data", _csv(t, "run,x1,phi\n" + GOOD_ROWS), "--alpha", "2"],
                               ["--alpha", "2", "(0, 1)"]),
    "diagnose_infinite_value": (lambda t, s: ["diagnose", "--data", _csv(t, "run,x1,phi\n1,-1,inf\n2,1,50\n"),
                                              "--json", str(t / "d.json")],
                                ["runs.csv", "row 1", "column 'phi'", "'inf'"]),
    "calibrate_bad_region": (lambda t, s: ["calibrate", "--data", _csv(t, "run,x1,phi\n" + GOOD_ROWS),
                                           "--region", "everywhere", "--check-runs", "1"],
                             ["region 'everywhere'", "'alpha', 'cube' or a number"]),
    "ccd_without_preset": (lambda t, s: ["ccd", "--study", str(s), "--no-report"],
                           ["--preset: give one of the presets of", "tiny"]),
    "confirm_refine_without_preset": (lambda t, s: ["confirm", "--study", str(s), "--refine", "1"],
                                      ["--preset: give one of the presets of", "tiny"]),
    "loop_without_after": (lambda t, s: ["loop", "--study", str(s), "--before", "tiny"],
                           ["--after: give one of the presets of", "tiny"]),
    "calibrate_unknown_scheduler": (lambda t, s: ["calibrate", "--study", str(s), "--preset", "tiny",
                                                  "--scheduler", "pbs"], ["--scheduler 'pbs'", "local or slurm"]),
    "calibrate_collect_before_any_round": (lambda t, s: ["calibrate", "--study", str(s), "--preset", "tiny",
                                                         "--collect-only"], ["calibrate.json", "no calibration round"]),
    "angle_negative_radius": (lambda t, s: ["angle", "--points", _csv(t, "x,y,z,r\n0,0,0,0.004\n0,0,0.01,-1\n", "p.csv"),
                                            "--drum-diameter", "0.1", "--json", str(t / "a.json")],
                              ["p.csv", "row 2", "column 'r'", "'-1'", "radius > 0"]),
    "angle_zero_diameter": (lambda t, s: ["angle", "--points", _csv(t, "x,y,z,r\n0,0,0,0.004\n", "p.csv"),
                                          "--drum-diameter", "0", "--json", str(t / "a.json")],
                            ["--drum-diameter", "'0'", "> 0 m"]),
    "jobtable_zero_threads": (lambda t, s: ["jobtable", "--study", str(s), "--out", str(t / "j.table"),
                                            "--preset", "tiny", "--threads", "0"], ["--threads", "0", ">= 1"]),
    "jobtable_unknown_preset": (lambda t, s: ["jobtable", "--study", str(s), "--out", str(t / "j.table"),
                                              "--preset", "a;b"], ["preset", "'a;b'"]),
    "design_no_study": (lambda t, s: ["design", "--study", str(t / "nowhere")], ["nowhere", "no such study file"]),
    "paper_bad_table2": (lambda t, s: (s.joinpath("table2.csv").write_text(
        s.joinpath("table2.csv").read_text().replace("46.24", "x46", 1)) and
        ["paper", "--study", str(s), "--out", str(t / "rep"), "--no-figures"]),
        ["table2.csv", "'x46'"]),
}


@pytest.mark.parametrize("case", sorted(DATA_CASES))
def test_bad_data_and_flags(h, study, tmp_path, case):
    build, expect = DATA_CASES[case]
    argv = build(tmp_path, study)
    before = h.tree_hash(study / "runs", study / "results")
    _check_refused(h, h.cli(*argv, timeout=60), study, before, expect)


# ---------------------------------------------------------------- job tables given to the launcher
JOB_TABLES = {
    "duplicate_run_id": ("description run shear_modulus\nrun27 27 6e6\nrun28 27 6e6\n",
                         ["line 3", "column 'run'", "duplicate 27", "first on line 2"]),
    "unknown_bang_column": ("description run !EXEC\nrun27 27 'sh'\n", ["column '!EXEC'", "!OMP_NUM_THREADS"]),
    "equals_cell": ("description run shear_modulus\nrun27 27 6e6\nrun28 28 =\n",
                    ["line 3", "column 'shear_modulus'", "'='"]),
}


@pytest.mark.parametrize("case", sorted(JOB_TABLES))
def test_bad_job_table_refused_by_launcher(h, study, tmp_path, case):
    text, expect = JOB_TABLES[case]
    table = tmp_path / "bad.table"
    table.write_text(text)
    e = h.env()
    e["YADE_BATCH"] = f"{table}:2"
    before = h.tree_hash(study / "runs", study / "results")
    r = subprocess.run([h.PY, str(h.ROOT / "yade_scripts" / "yade_job.py"), "-x",
                        str(h.ROOT / "yade_scripts" / "drum.py")], env=e, capture_output=True, text=True,
                       timeout=60, cwd=h.ROOT)
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert r.returncode == 2 and len(lines) == 1 and "Traceback" not in r.stderr, r.stderr
    assert lines[0].startswith("yade_job: refused job table: ") and str(table) in lines[0]
    for piece in expect:
        assert piece in lines[0], (piece, lines[0])
    assert h.tree_hash(study / "runs", study / "results") == before


# ---------------------------------------------------------------- through make
MAKE_CASES = {
    "unknown_preset": (lambda s: [f"STUDY={s}", "PRESET=nosuch"], lambda s: s, ["no preset 'nosuch'"]),
    "drum_too_small": (lambda s: [f"STUDY={s}", "PRESET=tiny"],
                       lambda s: s.joinpath("study.toml").write_text(
                           s.joinpath("study.toml").read_text().replace("drum_diameter = 0.05\nd",
                                                                        "drum_diameter = 0.03\nd")),
                       ["drum_diameter = 0.03", "too small"]),
    "unknown_run": (lambda s: [f"STUDY={s}", "PRESET=tiny", "RUNS=0"], lambda s: s, ["--runs", "unknown run id 0"]),
}


@pytest.mark.parametrize("case", sorted(MAKE_CASES))
def test_make_ccd_bad_input(h, study, case):
    args, edit, expect = MAKE_CASES[case]
    edit(study)
    before = h.tree_hash(study / "runs", study / "results")
    r = h.make("ccd", *args(study), timeout=60)
    _check_refused(h, r, study, before, expect, make=True)
    assert "Error 2" in r.stderr
