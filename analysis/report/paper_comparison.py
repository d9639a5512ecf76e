"""``python3 -m analysis paper``: the paper's printed surface (study.toml [paper.surface]) against a refit of its
run table (analysis.stats.paper), a calibration on the refit surface, written as
``report/paper/paper_comparison.md`` with its figures."""
from __future__ import annotations

from pathlib import Path

from analysis.errors import InputError
from analysis.stats.calibration import calibrate, summary_text
from analysis.stats.paper import comparison_table, compare, markdown, printed_surface, r2_text, runs_text
from analysis.stats.response_surface import read_runs_csv
from analysis.study.definition import load_study


def paper_comparison(study_dir: str, out: str | None = None, figures: bool = True, n_starts: int = 100,
                     echo=print) -> Path:
    """Compare, calibrate on the refit (checked at the study's [paper] best runs), write the Markdown (default
    ``STUDY/report/paper/``) and, with ``figures``, its PNGs; ``echo`` is handed each block of the text as it
    is ready. The Markdown's path. InputError for a study without a paper to compare with."""
    study = load_study(study_dir)
    printed = printed_surface(study)
    if study.paper_table is None or printed is None:
        raise InputError(f"{study.path}: no paper to compare with (needs [paper], [paper.surface] and [design] table2)")
    table2 = read_runs_csv(str(study.paper_table), "phi")
    removed = tuple(study.paper["removed_runs"])
    c = compare(table2, printed, removed)
    target = float(study.experiment["dynamic_angle_deg"])
    names = {f.key: f.name for f in study.factors}
    echo(comparison_table(c))
    echo()
    echo(r2_text(c))
    cal = calibrate(c.refit, target, "alpha", max(1, n_starts), study.seed, check_runs=tuple(study.paper["best_runs"]),
                    study=study)
    cal_txt = summary_text(cal, top=3, names=names)
    echo()
    echo("calibration on the refit surface:")
    echo(cal_txt)
    folder = Path(out) if out else study.directory / "report" / "paper"
    folder.mkdir(parents=True, exist_ok=True)
    figs: list[str] = []
    if figures:
        from analysis.report import figures as fig
        outlier = f"; {runs_text(removed)} {'is' if len(removed) == 1 else 'are'} the outlier" if removed else ""
        paths = fig.write_all(c.refit, folder, target, prefix="refit_", names=names, pareto_fit=c.full)
        paths.append(fig.parity_xy(table2["phi"].to_numpy(), printed.predict(table2), table2["run"].to_numpy(),
                                   folder / "eq13_parity.png", target,
                                   title=f"Printed Eq. 13 on Table 2 (all {len(table2)} runs{outlier})"))
        figs = [p.name for p in paths]
    cal_md = "## Calibration on the refit surface (target %g deg)\n\n```\n%s\n```" % (target, cal_txt)
    md = markdown(c, figs, cal_md, study_ref=str(study.directory), factor_names=[f.name for f in study.factors])
    path = folder / "paper_comparison.md"
    path.write_text(md, encoding="utf-8")
    echo(f"\nwrote {path}" + (f" and {len(figs)} figures" if figs else ""))
    return path
