"""A run's cross-section picture is derived (run_files.DERIVED_FILES): a clone holds none, the run check does
not need it, and the report draws it again from the run's snapshot (so a run commits only its data)."""
import os
import shutil

from analysis.model.angle import free_surface_angle
from analysis.paths import ROOT
from analysis.report.cross_section import draw_cross_section
from analysis.report.runs_figures import cross_section_png, cross_section_sheet
from analysis.study import run_check, run_files
from tests.synthetic.synthetic_bed import make_bed

RUN = ROOT / "studies/acerola_ccd/runs/paper_eq7/run16"


def _copy(tmp_path):
    d = tmp_path / "run16"
    shutil.copytree(RUN, d, ignore=shutil.ignore_patterns("cross_section.png"))
    return d


def test_a_committed_run_without_its_picture_is_intact_and_gets_it_drawn(tmp_path):
    d = _copy(tmp_path)
    summ = run_files.read_summary(str(d))
    assert "cross_section.png" in summ["files"]          # made before the picture was derived: still listed
    assert run_check.check_run(str(d)) is None
    png = cross_section_png(d)
    assert png == d / "cross_section.png" and run_check.check_png(str(png)) is None
    import matplotlib.pyplot as plt
    img = plt.imread(str(png))
    assert img.shape[0] == img.shape[1] >= 600             # the drum's square picture, not a placeholder
    assert run_check.check_run(str(d)) is None
    # a damaged picture is still caught (then the pipeline sets the run aside and computes it again)
    png.write_bytes(png.read_bytes()[:1000])
    assert "cross_section.png" in run_check.check_run(str(d))


def test_new_runs_do_not_digest_the_picture(tmp_path):
    d = _copy(tmp_path)
    cross_section_png(d)
    assert "cross_section.png" not in run_files.file_digests(str(d))
    assert "snapshot.csv.gz" in run_files.file_digests(str(d))


def test_the_best_worst_sheet_draws_from_run_folders(tmp_path):
    d = _copy(tmp_path)
    out = cross_section_sheet([("best", 16, 62.3, d)], tmp_path / "sheet.png", 52.6)
    assert out is not None and (d / "cross_section.png").is_file()
    import matplotlib.pyplot as plt
    img = plt.imread(str(out))[..., :3]
    assert (img.mean(axis=-1) < 0.9).mean() > 0.2           # the bed's discs fill the panel, not a "missing" note


def test_draw_cross_section_writes_png(tmp_path):
    b = make_bed(52.6, 0.35, 0.05, axis="y", length=0.1, seed=1)
    res = free_surface_angle(b.points, b.radii, 0.05)
    out = draw_cross_section(b.points, b.radii, 0.05, res, str(tmp_path / "x.png"), title="test")
    with open(out, "rb") as fh:
        assert fh.read(8) == b"\x89PNG\r\n\x1a\n"
    assert os.path.getsize(out) > 10_000
