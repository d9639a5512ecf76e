"""``python3 -m analysis crosscheck``: bad input is one line on stderr and exit 2; ``input`` writes a point's files."""
import os
import subprocess
import sys

import pytest

from analysis.cli.main import main
from analysis.paths import ROOT

STUDY = str(ROOT / "studies" / "acerola_ccd")


def _err(capsys, *args):
    capsys.readouterr()
    rc = main([str(a) for a in args])
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert rc == 2, err
    assert len(lines) == 1 and lines[0].startswith("error:"), err
    return lines[0]


@pytest.mark.parametrize("points, words", [("99", "no design run 99"), ("0", "no design run 0"),
                                           ("27,x", "'x' is not a run number")])
def test_unknown_point_is_one_line_and_exit_2(capsys, points, words):
    assert words in _err(capsys, "crosscheck", "run", "--study", STUDY, "--points", points, "--liggghts", "/bin/true")


def test_missing_liggghts_is_one_line_and_exit_2(capsys, tmp_path):
    line = _err(capsys, "crosscheck", "run", "--study", STUDY, "--points", "27", "--liggghts", str(tmp_path / "liggghts"),
                "--root", str(tmp_path / "out"))
    assert "liggghts not found" in line
    assert not (tmp_path / "out").exists()


def test_same_through_a_subprocess_no_traceback():
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    r = subprocess.run([sys.executable, "-m", "analysis", "crosscheck", "run", "--study", STUDY, "--points", "40"], cwd=ROOT, env=env,
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert r.stderr.strip().splitlines() == ["error: " + r.stderr.strip().split("error: ", 1)[1]]


def test_input_writes_the_files_of_a_point(capsys, tmp_path):
    assert main(["crosscheck", "input", "--study", STUDY, "--points", "24", "--out", str(tmp_path)]) == 0
    assert sorted(os.listdir(tmp_path)) == ["clump.txt", "drum.stl", "in.seg00"]
    text = (tmp_path / "in.seg00").read_text()
    assert "design run 24" in text and "particletemplate/multisphere" in text


@pytest.mark.parametrize("action", ["table", "status", "input", "run"])
def test_a_study_without_crosscheck_points_is_said_in_one_line(capsys, tmp_path, action):
    """The glass-bead study has no [crosscheck] table: every action says so in one line, exit 2, and writes
    nothing (no report folder)."""
    study = ROOT / "studies" / "glass_beads_drum"
    line = _err(capsys, "crosscheck", action, "--study", study, "--out", tmp_path / "in", "--root", tmp_path / "pts")
    assert line.endswith("no [crosscheck] table: the study defines no cross-check points"), line
    assert not (study / "report" / "crosscheck").exists() and not list(tmp_path.iterdir())


def test_the_study_is_required_as_for_every_verb(capsys):
    with pytest.raises(SystemExit) as e:
        main(["crosscheck", "table"])
    assert e.value.code == 2 and "--study" in capsys.readouterr().err
