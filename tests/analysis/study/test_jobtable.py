"""analysis.study.jobtable: written tables parse back; hostile cells are refused without eval."""

import pytest

from analysis.stats.design import design_from_study
from analysis.errors import InputError
from analysis.study.jobtable import jobtable_rows, read_jobtable, write_jobtable
from analysis.study.definition import load_study
from analysis.study.request import Preset, resolve_preset
from analysis.paths import ROOT

STUDY = load_study(ROOT / "studies/acerola_ccd")
PAPER = resolve_preset(STUDY, "paper")
HEADER = "description run shear_modulus restitution preset study !OMP_NUM_THREADS"


def make_table(tmp_path, **kw):
    path = tmp_path / "ccd.table"
    write_jobtable(path, jobtable_rows(STUDY, design_from_study(STUDY), **kw))
    return path


def test_roundtrip(tmp_path):
    path = make_table(tmp_path, preset=PAPER, threads=2, study_ref="studies/acerola_ccd")
    lines = path.read_text().splitlines()
    assert lines[0].split() == ["description", "run", "shear_modulus", "restitution", "static_friction",
                                "rolling_friction", "interface_energy", "poisson_ratio", "preset", "preset_digest",
                                "study", "!OMP_NUM_THREADS"]
    rows = read_jobtable(path)
    assert len(rows) == 28 and rows[0]["description"] == "run01" and rows[27]["run"] == 28
    r1 = rows[0]
    assert (r1["shear_modulus"], r1["restitution"], r1["static_friction"], r1["rolling_friction"],
            r1["interface_energy"], r1["poisson_ratio"]) == (3e6, 0.2, 0.2, 0.05, 0.096, 0.25)
    assert r1["preset"] == "paper" and r1["preset_digest"] == PAPER.digest and r1["study"] == "studies/acerola_ccd" and r1["!OMP_NUM_THREADS"] == 2
    assert rows[16]["shear_modulus"] == pytest.approx(1.178e6, abs=500)  # run 17 at -alpha


@pytest.mark.parametrize("cell", [
    "__import__('os').system('x')", "'a'+'b'", "os.getcwd()", "1+1", "'x;y'", "inf", "nan",
    "pi", "'\"'", "True", "[1]", "0x10", "*", "=",
])
def test_hostile_cells_refused(tmp_path, cell):
    p = tmp_path / "t.table"
    p.write_text(f"{HEADER}\nrun01 1 3e6 {cell} 'paper' 'studies/x' 1\n")
    with pytest.raises(InputError) as e:
        read_jobtable(p)
    msg = str(e.value)
    assert "t.table" in msg and "line 2" in msg and "restitution" in msg and repr(cell) in msg


@pytest.mark.parametrize("text,msg", [
    ("description run !FOO\nrun01 1 2\n", "'!FOO'"),
    ("description run\nrun01 1\nrun01 2\n", "duplicate 'run01'"),
    ("description run\nrun01 1\nrun02 1\n", "duplicate 1"),
    ("description run\nrun01 1 2\n", "3 cells, expected 2"),
    ("description run x\nrun01 1 'a b'\n", "4 cells, expected 3"),
    ("description run\nrun(1) 1\n", "description"),
    ("run x1\n1 2\n", "missing column 'description'"),
    ("description run\nrun01 1.5\n", "integer run id"),
])
def test_structural_errors(tmp_path, text, msg):
    p = tmp_path / "t.table"
    p.write_text(text)
    with pytest.raises(InputError, match=msg.replace("(", r"\(")):
        read_jobtable(p)


def test_comments_and_blank_lines(tmp_path):
    p = tmp_path / "t.table"
    p.write_text("# a table\ndescription run x\n\nrun01 1 -2.5e-3  # first\n")
    assert read_jobtable(p) == [{"_line": 4, "description": "run01", "run": 1, "x": -2.5e-3}]


def test_writer_refuses_bad_names():
    d = design_from_study(STUDY)
    with pytest.raises(InputError, match="preset"):
        jobtable_rows(STUDY, d, Preset.of("pa per", PAPER.settings))
    with pytest.raises(InputError, match="study path"):
        jobtable_rows(STUDY, d, PAPER, study_ref="x'); import os; ('")
    with pytest.raises(InputError, match="threads"):
        jobtable_rows(STUDY, d, PAPER, threads=0)
