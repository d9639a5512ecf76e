"""``paper`` verb: the paper's printed surface (study.toml [paper.surface]) vs a refit of its run table; writes
report/paper/ (Markdown + figures)."""
from __future__ import annotations

import argparse
from pathlib import Path

from analysis.errors import InputError
from analysis.stats.calibration import calibrate, summary_text
from analysis.stats.paper import comparison_table, compare, markdown, printed_surface, r2_text, runs_text
from analysis.stats.response_surface import read_runs_csv
from analysis.study.definition import load_study


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--study", required=True, help="study folder (holds study.toml and the paper's run table)")
    p.add_argument("--out", help="report folder (default STUDY/report/paper)")
    p.add_argument("--no-figures", action="store_true", help="skip the PNGs")
    p.add_argument("--starts", type=int, default=100, help="random starts of the calibration (default 100)")


def run(args: argparse.Namespace) -> int:
    study = load_study(args.study)
    printed = printed_surface(study)
    if study.paper_table is None or printed is None:
        raise InputError(f"{study.path}: no paper to compare with (needs [paper], [paper.surface] and [design] table2)")
    table2 = read_runs_csv(str(study.paper_table), "phi")
    removed = tuple(study.paper["removed_runs"])
    c = compare(table2, printed, removed)
    target = float(study.experiment["dynamic_angle_deg"])
    names = {f.key: f.name for f in study.factors}
    print(comparison_table(c))
    print()
    print(r2_text(c))
    cal = calibrate(c.refit, target, "alpha", max(1, args.starts), study.seed, check_runs=tuple(study.paper["best_runs"]),
                    study=study)
    cal_txt = summary_text(cal, top=3, names=names)
    print()
    print("calibration on the refit surface:")
    print(cal_txt)
    out = Path(args.out) if args.out else study.directory / "report" / "paper"
    out.mkdir(parents=True, exist_ok=True)
    figs: list[str] = []
    if not args.no_figures:
        from analysis.report import figures
        paths = figures.write_all(c.refit, out, target, prefix="refit_", names=names, pareto_fit=c.full)
        outlier = f"; {runs_text(removed)} {'is' if len(removed) == 1 else 'are'} the outlier" if removed else ""
        paths.append(figures.parity_xy(table2["phi"].to_numpy(), printed.predict(table2), table2["run"].to_numpy(),
                                       out / "eq13_parity.png", target,
                                       title=f"Printed Eq. 13 on Table 2 (all {len(table2)} runs{outlier})"))
        figs = [p.name for p in paths]
    cal_md = "## Calibration on the refit surface (target %g deg)\n\n```\n%s\n```" % (target, cal_txt)
    md = markdown(c, figs, cal_md, study_ref=str(study.directory), factor_names=[f.name for f in study.factors])
    (out / "paper_comparison.md").write_text(md, encoding="utf-8")
    print(f"\nwrote {out / 'paper_comparison.md'}" + (f" and {len(figs)} figures" if figs else ""))
    return 0
