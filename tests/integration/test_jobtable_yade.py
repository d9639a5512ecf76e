"""YADE's own reader (yade.utils.readParamsFromTable) reads a table written by analysis.study.jobtable."""

import pytest

from analysis.stats.design import design_from_study
from analysis.study.jobtable import jobtable_rows, write_jobtable
from analysis.study.definition import load_study
from analysis.study.request import resolve_preset
from analysis.paths import ROOT


def test_yade_reads_written_table(tmp_path, monkeypatch):
    study = load_study(ROOT / "studies/acerola_ccd")
    path = tmp_path / "ccd.table"
    paper = resolve_preset(study, "paper")
    write_jobtable(path, jobtable_rows(study, design_from_study(study), paper, threads=1,
                                       study_ref="studies/acerola_ccd"))
    yade = pytest.importorskip("yade")
    from yade import utils
    monkeypatch.setenv("YADE_BATCH", f"{path}:18")  # line 18 = run 17 (header is line 1)
    defaults = dict(run=0, shear_modulus=0.0, restitution=0.0, static_friction=0.0, rolling_friction=0.0,
                    interface_energy=0.0, poisson_ratio=0.0, preset="", preset_digest="", study="")
    n = utils.readParamsFromTable(noTableOk=False, **defaults)
    from yade.params import table as t  # filled by readParamsFromTable
    assert n == 10
    assert t.run == 17 and t.preset == "paper" and t.study == "studies/acerola_ccd"
    assert t.preset_digest == paper.digest
    assert t.shear_modulus == pytest.approx(1.178e6, abs=500)
    assert (t.restitution, t.static_friction, t.poisson_ratio) == (0.5, 0.5, 0.25)
    assert yade.O.tags["description"] == "run17"
