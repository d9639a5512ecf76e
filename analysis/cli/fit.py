"""``fit`` verb: quadratic response surface with backward elimination on a runs CSV (analysis.report.fit_files)."""
from __future__ import annotations

import argparse

from analysis.report.fit_files import fit_files


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--data", required=True, help="CSV with columns run, x1..xk and the response")
    p.add_argument("--response", default="phi", help="response column (default phi, deg)")
    p.add_argument("--exclude", help="run ids to drop, e.g. 5 or 1,2,5; '*' = runs with inconsistent=1")
    p.add_argument("--alpha", type=float, default=0.1, help="elimination threshold on p (default 0.1)")
    p.add_argument("--hierarchical", action="store_true", help="keep main effects of remaining terms")
    p.add_argument("--terms", help="starting terms (comma list, e.g. x1,x2,x1^2,x1:x2); default full quadratic")
    p.add_argument("--no-eliminate", action="store_true", help="plain OLS on the starting terms")
    p.add_argument("--json", help="write the fit summary as JSON here")
    p.add_argument("--figures", help="folder for the Pareto/parity/residual/contour PNGs")
    p.add_argument("--target", type=float, help="angle [deg] drawn on the figures (e.g. the study's experiment)")


def run(args: argparse.Namespace) -> int:
    print(fit_files(args.data, args.response, args.exclude, args.alpha, args.hierarchical, args.terms,
                    not args.no_eliminate, args.json, args.figures, args.target))
    return 0
