"""``calibrate`` verb: parameter sets predicted to give the experimental angle.

Three modes: ``--data CSV`` inverts a fitted quadratic surface (analysis.stats.calibration); ``--preset P`` runs the
sequential, regime-aware calibration with YADE (``make calibrate``, analysis.runs.calibrate.calibrate_preset);
``--oracle MODULE:FUNCTION --out DIR`` runs the same loop on an analytic oracle (calibrate_with_oracle)."""
from __future__ import annotations

import argparse
import json
import os

from analysis.runs.calibrate import calibrate_preset, calibrate_with_oracle
from analysis.stats.calibration import calibrate, summary_text
from analysis.cli.common import parse_runs
from analysis.cli.fit import fit_from_args
from analysis.errors import InputError
from analysis.study.definition import load_study


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--data", help="CSV with columns run, x1..xk and the response (surface inversion)")
    p.add_argument("--preset", help="sequential calibration with YADE runs of this preset (make calibrate)")
    p.add_argument("--oracle", metavar="MODULE:FUNCTION", help="sequential calibration on an oracle "
                   "f(params, seed) -> {angle_deg, se_deg, wall_ratio, flags} (needs --study, --out)")
    p.add_argument("--out", help="--oracle: folder for calibration.json")
    p.add_argument("--budget", type=int, default=None, help="sequential: most new runs/calls after the initial "
                   "data (default 16 with --preset, 40 with --oracle)")
    p.add_argument("--batch", type=int, default=2, help="sequential: runs per round (default 2: one per core)")
    p.add_argument("--jobs", type=int, default=None, help="--preset: simultaneous YADE jobs (default: the batch)")
    p.add_argument("--threads", type=int, default=1, help="--preset: OpenMP threads per job")
    p.add_argument("--scheduler", default="local", help="--preset: local (only local for now)")
    p.add_argument("--poll", type=float, default=30.0, help="--preset: seconds between progress lines")
    p.add_argument("--target", type=float, default=None,
                   help="angle to reach [deg] (default: the study's [experiment] dynamic_angle_deg)")
    p.add_argument("--response", default="phi")
    p.add_argument("--exclude", help="run ids to drop before fitting (e.g. 21 for the paper's Table 2)")
    p.add_argument("--alpha", type=float, default=0.1, help="elimination threshold on p (default 0.1)")
    p.add_argument("--hierarchical", action="store_true")
    p.add_argument("--region", default="alpha", help="'alpha' (|x|<=alpha, default), 'cube' (|x|<=1) or a number")
    p.add_argument("--starts", type=int, default=100, help="random starts (default 100)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--check-runs", default=None,
                   help="runs to check the surface at (default: the study's [paper] best_runs)")
    p.add_argument("--study", help="study folder for physical values (default: the CSV's folder, if it has one)")
    p.add_argument("--json", help="write candidates as JSON here")


def run(args: argparse.Namespace) -> int:
    modes = [m for m in ("data", "preset", "oracle") if getattr(args, m)]
    if len(modes) != 1:
        raise InputError("calibrate: give exactly one of --data CSV, --preset NAME, --oracle MODULE:FUNCTION")
    if args.oracle:
        if not args.study or not args.out:
            raise InputError("calibrate --oracle: needs --study DIR and --out DIR")
        budget = 40 if args.budget is None else args.budget
        res = calibrate_with_oracle(args.study, args.oracle, args.out, budget=budget, batch=args.batch,
                                    seed=args.seed)
        return 0 if res["stopped"] == "confirmed" else 1
    if args.preset:
        if not args.study:
            raise InputError("calibrate --preset: needs --study DIR")
        if args.scheduler != "local":
            raise InputError(f"calibrate --scheduler {args.scheduler!r}: the sequential calibration runs locally "
                             "only (SLURM arrays: not yet)")
        budget = 16 if args.budget is None else args.budget
        stop = calibrate_preset(args.study, args.preset, budget=budget, batch=args.batch, jobs=args.jobs,
                                threads=args.threads, poll_s=args.poll)
        return 0 if stop == "confirmed" else 1
    if args.starts < 1:
        raise InputError(f"--starts {args.starts}: must be >= 1")
    fit, df = fit_from_args(args)
    study_dir = args.study or os.path.dirname(os.path.abspath(args.data))
    study = load_study(study_dir) if args.study or os.path.isfile(os.path.join(study_dir, "study.toml")) else None
    target = args.target if args.target is not None else \
        (float(study.experiment["dynamic_angle_deg"]) if study is not None else None)
    if target is None:
        raise InputError("calibrate --data: give --target DEG (no study.toml beside the CSV to take it from)")
    check = args.check_runs if args.check_runs is not None else \
        (",".join(map(str, study.paper["best_runs"])) if study is not None else "")
    checks = [r for r in parse_runs(check, df, "--check-runs") if r in set(df["run"])] \
        if "run" in df.columns and check else []
    cal = calibrate(fit, target, args.region, args.starts, args.seed, check_runs=checks, study=study)
    names = {f.key: f.name for f in study.factors} if study else None
    print(f"surface: {len(fit.terms) - 1} terms, n = {fit.n}, R2 = {fit.r2:.3f}")
    print(summary_text(cal, names=names))
    if args.json:
        out = {"target": cal.target, "bound": cal.bound, "level": cal.level, "reachable": cal.reachable,
               "fit": fit.to_dict(), "nearest": cal.nearest.to_dict("records"),
               "narrowest": cal.narrowest.head(20).to_dict("records"),
               "checks": cal.checks.to_dict("records")}
        with open(args.json, "w", encoding="utf-8") as fh:
            json.dump(out, fh, indent=2, default=lambda o: o.item() if hasattr(o, "item") else str(o))
    return 0
