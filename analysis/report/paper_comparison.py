"""``python3 -m analysis paper``: the paper's printed Eq. 13 against a refit of its Table 2
(analysis.stats.paper), a calibration on the refit surface, written as ``report/paper/paper_comparison.md``
with its figures."""
from __future__ import annotations

from pathlib import Path

from analysis.stats.calibration import calibrate, summary_text
from analysis.stats.paper import comparison_table, compare, eq13_predict, markdown, r2_text
from analysis.stats.response_surface import read_runs_csv
from analysis.study.definition import load_study


def paper_comparison(study_dir: str, out: str | None = None, figures: bool = True, n_starts: int = 100,
                     echo=print) -> Path:
    """Compare, calibrate on the refit (checked at the study's [paper] best runs), write the Markdown (default
    ``STUDY/report/paper/``) and, with ``figures``, its PNGs; ``echo`` is handed each block of the text as it
    is ready. The Markdown's path."""
    study = load_study(study_dir)
    table2 = read_runs_csv(str(study.table_path()), "phi")
    c = compare(table2)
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
        removed = study.paper["removed_runs"]
        outlier = f"; run {', '.join(map(str, removed))} is the outlier" if removed else ""
        paths = fig.write_all(c.refit, folder, target, prefix="refit_", names=names, pareto_fit=c.full)
        paths.append(fig.parity_xy(table2["phi"].to_numpy(), eq13_predict(table2), table2["run"].to_numpy(),
                                   folder / "eq13_parity.png", target,
                                   title=f"Printed Eq. 13 on Table 2 (all {len(table2)} runs{outlier})"))
        figs = [p.name for p in paths]
    cal_md = "## Calibration on the refit surface (target %g deg)\n\n```\n%s\n```" % (target, cal_txt)
    md = markdown(c, figs, cal_md)
    path = folder / "paper_comparison.md"
    path.write_text(md, encoding="utf-8")
    echo(f"\nwrote {path}" + (f" and {len(figs)} figures" if figs else ""))
    return path
