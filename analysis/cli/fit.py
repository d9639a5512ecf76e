"""``fit`` verb: quadratic response surface with backward elimination on a runs CSV."""
from __future__ import annotations

import argparse
import json

from analysis.cli.common import parse_runs, parse_terms
from analysis.errors import InputError
from analysis.stats.response_surface import (backward_eliminate, factor_columns, fit_terms, quadratic_terms,
                                             read_runs_csv, require_response, select_runs)


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--data", required=True, help="CSV with columns run, x1..xk and the response")
    p.add_argument("--response", default="phi", help="response column (default phi, deg)")
    p.add_argument("--exclude", help="run ids to drop, e.g. 21 or 1,2,21; '*' = runs with inconsistent=1")
    p.add_argument("--alpha", type=float, default=0.1, help="elimination threshold on p (default 0.1)")
    p.add_argument("--hierarchical", action="store_true", help="keep main effects of remaining terms")
    p.add_argument("--terms", help="starting terms (comma list, e.g. x1,x2,x1^2,x1:x2); default full quadratic")
    p.add_argument("--no-eliminate", action="store_true", help="plain OLS on the starting terms")
    p.add_argument("--json", help="write the fit summary as JSON here")
    p.add_argument("--figures", help="folder for the Pareto/parity/residual/contour PNGs")
    p.add_argument("--target", type=float, help="angle [deg] drawn on the figures (e.g. the study's experiment)")


def fit_from_args(args: argparse.Namespace):
    """Read the CSV and fit as the flags say; returns (fit, data, full-model fit or None)."""
    if not 0 < args.alpha < 1:
        raise InputError(f"--alpha {args.alpha!r}: must be in (0, 1)")
    df = read_runs_csv(args.data, args.response, missing_response=True)
    exclude = parse_runs(args.exclude, df)
    sub = select_runs(df, exclude)
    require_response(sub, args.response, args.data)
    factors = factor_columns(df)
    start = parse_terms(getattr(args, "terms", None)) or quadratic_terms(factors)
    where = f"{args.data}"
    try:
        terms = start if getattr(args, "no_eliminate", False) else \
            backward_eliminate(sub, start, args.response, args.alpha, args.hierarchical)
        fit = fit_terms(sub, terms, args.response, factors=factors, excluded=exclude)
    except InputError as exc:
        raise InputError(f"{where}: {exc} [{len(sub)} runs used]") from None
    return fit, df


def print_fit(fit) -> None:
    print(f"{fit.response} ~ {len(fit.terms) - 1} terms, n = {fit.n} runs"
          + (f" (excluded {','.join(map(str, fit.excluded))})" if fit.excluded else ""))
    print(f"{'term':<10} {'coef':>10} {'p':>10}")
    for t, c in fit.terms.items():
        print(f"{t:<10} {c:>10.4f} {fit.pvalues[t]:>10.3g}")
    lof = "-" if fit.lack_of_fit_p is None else f"{fit.lack_of_fit_p:.3g}"
    print(f"R2 {fit.r2:.4f}  adj R2 {fit.r2_adj:.4f}  pred R2 {fit.r2_pred:.4f}  lack-of-fit p {lof}")
    print(f"RMSE {fit.rmse:.3f}  LOO RMSE {fit.loo_rmse:.3f}  max |resid| {fit.max_abs:.3f}")


def run(args: argparse.Namespace) -> int:
    fit, _ = fit_from_args(args)
    print_fit(fit)
    if args.json:
        out = fit.to_dict()
        out.update({"alpha": args.alpha, "hierarchical": bool(args.hierarchical), "data": args.data})
        with open(args.json, "w", encoding="utf-8") as fh:
            json.dump(out, fh, indent=2)
    if args.figures:
        from analysis.report.figures import write_all
        full = fit_terms(fit.data, quadratic_terms(fit.factors), fit.response, factors=fit.factors) \
            if fit.n > len(quadratic_terms(fit.factors)) + 1 else None
        for p in write_all(fit, args.figures, args.target, pareto_fit=full, alpha=args.alpha):
            print(f"wrote {p}")
    return 0
