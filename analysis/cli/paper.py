"""``paper`` verb: printed Eq. 13 vs a refit of Table 2; writes report/paper/ (Markdown + figures)."""
from __future__ import annotations

import argparse
from pathlib import Path

from analysis.stats.calibration import calibrate, summary_text
from analysis.stats.paper import comparison_table, compare, eq13_predict, markdown, r2_text
from analysis.stats.response_surface import read_runs_csv
from analysis.study.definition import load_study


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--study", required=True, help="study folder (holds study.toml and the Table 2 CSV)")
    p.add_argument("--out", help="report folder (default STUDY/report/paper)")
    p.add_argument("--no-figures", action="store_true", help="skip the PNGs")
    p.add_argument("--starts", type=int, default=100, help="random starts of the calibration (default 100)")


def run(args: argparse.Namespace) -> int:
    study = load_study(args.study)
    table2 = read_runs_csv(str(study.table_path()), "phi")
    c = compare(table2)
    target = float(study.experiment["dynamic_angle_deg"])
    names = {f.key: f.name for f in study.factors}
    print(comparison_table(c))
    print()
    print(r2_text(c))
    cal = calibrate(c.refit, target, "alpha", max(1, args.starts), study.seed, check_runs=(16, 20, 25), study=study)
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
        paths.append(figures.parity_xy(table2["phi"].to_numpy(), eq13_predict(table2), table2["run"].to_numpy(),
                                       out / "eq13_parity.png", target,
                                       title="Printed Eq. 13 on Table 2 (all 28 runs; run 21 is the outlier)"))
        figs = [p.name for p in paths]
    cal_md = "## Calibration on the refit surface (target %g deg)\n\n```\n%s\n```" % (target, cal_txt)
    md = markdown(c, figs, cal_md)
    (out / "paper_comparison.md").write_text(md, encoding="utf-8")
    print(f"\nwrote {out / 'paper_comparison.md'}" + (f" and {len(figs)} figures" if figs else ""))
    return 0
