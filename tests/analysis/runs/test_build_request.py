"""analysis.runs.request: the one builder (study -> preset -> design -> runs), its job-table rows, centre first."""
import pytest

from analysis.errors import InputError
from analysis.paths import ROOT
from analysis.runs.request import build_request, design_rows, start_campaign
from analysis.study.jobtable import read_jobtable, write_jobtable
from analysis.study.request import read_preset_file, resolve_preset

STUDY_DIR = str(ROOT / "studies/acerola_ccd")


def test_the_request_is_resolved_once_and_frozen():
    req = build_request(STUDY_DIR, "paper")
    assert req.preset == resolve_preset(req.study, "paper")
    assert req.runs == tuple(range(1, 29)) and len(req.design) == 28
    assert req.centre_runs() == {27, 28}        # the two centre points, last in the paper order
    assert build_request(STUDY_DIR, "paper", [27, 3]).runs == (3, 27)
    with pytest.raises(AttributeError):
        req.runs = (1,)


@pytest.mark.parametrize("preset,runs,msg", [("nosuch", None, "no preset 'nosuch'"),
                                             ("paper", [0, 3], "unknown run id 0")])
def test_bad_request_is_one_line(preset, runs, msg):
    with pytest.raises(InputError, match=msg):
        build_request(STUDY_DIR, preset, runs)


def test_rows_put_the_centre_points_first_and_carry_the_digest(tmp_path):
    req = build_request(STUDY_DIR, "paper", [1, 2, 26, 27, 28])
    rows = design_rows(req, threads=1, study_ref="studies/acerola_ccd")
    assert [int(r["run"]) for r in rows] == [27, 28, 1, 2, 26]
    write_jobtable(tmp_path / "t.table", rows)
    back = read_jobtable(tmp_path / "t.table")
    assert {r["preset_digest"] for r in back} == {req.preset.digest}


def test_start_campaign_writes_what_the_drum_reads(tmp_path):
    import io
    import shutil
    study = tmp_path / "study"
    shutil.copytree(STUDY_DIR, study, ignore=shutil.ignore_patterns("runs", "results", "report", "measurements"))
    req = build_request(str(study), "smoke")
    out = io.StringIO()
    start_campaign(req, out)
    assert read_preset_file(str(study), "smoke", req.preset.digest) == req.preset and out.getvalue() == ""
    toml = study / "study.toml"
    head, tail = toml.read_text().split("[presets.smoke]", 1)
    assert "n_particles = 40" in tail.split("[presets.", 1)[0]
    toml.write_text(head + "[presets.smoke]" + tail.replace("n_particles = 40", "n_particles = 30", 1))
    new = build_request(str(study), "smoke")
    assert new.preset.digest != req.preset.digest
    start_campaign(new, out)
    assert "changed since the last campaign" in out.getvalue() and req.preset.digest[:12] in out.getvalue()
