"""``calibrate`` verb: parameter sets predicted to give the experimental angle.

Three modes: ``--data CSV`` inverts a fitted quadratic surface (analysis.stats.calibration); ``--preset P`` runs the
sequential, regime-aware calibration with YADE (``make calibrate``, analysis.runs.calibrate.calibrate_preset);
``--oracle MODULE:FUNCTION --out DIR`` runs the same loop on an analytic oracle (calibrate_with_oracle)."""
from __future__ import annotations

import argparse

from analysis.runs.calibrate import calibrate_command


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--data", help="CSV with columns run, x1..xk and the response (surface inversion)")
    p.add_argument("--preset", help="sequential calibration with YADE runs of this preset (make calibrate)")
    p.add_argument("--oracle", metavar="MODULE:FUNCTION", help="sequential calibration on an oracle "
                   "f(params, seed) -> {angle_deg, se_deg, wall_ratio, flags} (needs --study, --out)")
    p.add_argument("--out", help="--oracle: folder for calibration.json")
    p.add_argument("--sets", type=int, default=None, help="--oracle: sets to confirm (default the study's "
                   "[calibration] n_sets; 1 = a one-target calibration)")
    p.add_argument("--budget", type=int, default=None, help="sequential: most new runs/calls after the initial "
                   "data (default 16 with --preset, 40 with --oracle)")
    p.add_argument("--batch", type=int, default=2, help="sequential: runs per round (default 2: one per core)")
    p.add_argument("--jobs", type=int, default=None, help="--preset: simultaneous YADE jobs (default: the batch)")
    p.add_argument("--threads", type=int, default=1, help="--preset: OpenMP threads per job")
    p.add_argument("--scheduler", default="local",
                   help="--preset: local (yade-batch here) or slurm (each round one job array, waited for)")
    p.add_argument("--partition", default=None, help="--scheduler slurm: partition (default $SLURM_PARTITION)")
    p.add_argument("--account", default=None, help="--scheduler slurm: account (default $SLURM_ACCOUNT)")
    p.add_argument("--collect-only", action="store_true", help="--preset: run nothing, write the calibration's "
                   "report as its ledger and runs stand (what a SLURM round's collect job runs)")
    p.add_argument("--poll", type=float, default=30.0, help="--preset: seconds between progress lines")
    p.add_argument("--target", type=float, default=None,
                   help="angle to reach [deg] (default: the study's [experiment] dynamic_angle_deg)")
    p.add_argument("--response", default="phi")
    p.add_argument("--exclude", help="run ids to drop before fitting (e.g. the paper's removed runs, [paper] removed_runs)")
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
    return calibrate_command(data=args.data, preset=args.preset, oracle=args.oracle, study_dir=args.study,
                             out_dir=args.out, budget=args.budget, batch=args.batch, jobs=args.jobs,
                             threads=args.threads, scheduler=args.scheduler, poll_s=args.poll, seed=args.seed,
                             partition=args.partition, account=args.account, collect_only=args.collect_only,
                             n_sets=args.sets,
                             target=args.target, region=args.region, n_starts=args.starts,
                             check_runs=args.check_runs, response=args.response, exclude=args.exclude,
                             alpha=args.alpha, hierarchical=args.hierarchical, json_path=args.json)
