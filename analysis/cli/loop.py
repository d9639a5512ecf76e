"""CLI verb ``loop``: YADE's residual against EDEM and the experiment, before and after a model change
(two presets of the same study; see analysis.results.residual_loop). Writes JSON and a figure.

``loop screen``: candidate presets simulated at the decisive design runs and ranked against the baseline
(analysis.runs.screen; the points and the baseline from the study's [screen] section)."""
from __future__ import annotations

import argparse
import json
import os
import time

from analysis.results import residual_loop as mr
from analysis.study.run_files import json_safe, REPORT_DIGITS
from analysis.study.run_files import write_text_atomic
from analysis.study.definition import load_study


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("action", nargs="?", default="compare", choices=("compare", "screen"),
                   help="compare (default): --before against --after on their runs; screen: --candidate presets "
                        "at the decisive points, then ranked")
    p.add_argument("--study", required=True, help="study folder (holds study.toml)")
    p.add_argument("--before", default="paper", help="preset of the model as it was")
    p.add_argument("--after", default="paper_lever", help="preset of the model with the added effect")
    p.add_argument("--factor", default="x4", help="coded factor on the figure's residual panel")
    p.add_argument("--out", default=None, help="output folder (default <study>/report/model_loop/<after>, "
                                                "screen: <study>/report/model_loop/screen)")
    g = p.add_argument_group("screen")
    g.add_argument("--candidate", action="append", default=[], metavar="PRESET[@RUNS]",
                   help="a candidate preset, optionally at its own runs (e.g. paper_eq7_jkr@16,12,20,26,27); "
                        "repeat for several")
    g.add_argument("--baseline", default=None, help="preset the candidates are measured against (default: [screen])")
    g.add_argument("--points", default=None, help="design runs to screen at (default: chosen by [screen]'s rules)")
    g.add_argument("--jobs", type=int, default=1, help="simultaneous YADE jobs")
    g.add_argument("--threads", type=int, default=1, help="OpenMP threads per job")
    g.add_argument("--no-run", action="store_true", help="simulate nothing: rank what is finished, list the rest")


def run(args: argparse.Namespace) -> int:
    if args.action == "screen":
        from analysis.cli.common import parse_runs
        from analysis.runs.screen import run_screen
        points = parse_runs(args.points, flag="--points") if args.points else None
        cmd = "python3 -m analysis loop screen " + " ".join(f"--candidate {c}" for c in args.candidate)
        return run_screen(args.study, args.candidate, points=points, baseline=args.baseline, jobs=args.jobs,
                          threads=args.threads, simulate=not args.no_run, out_dir=args.out, command=cmd)
    study = load_study(args.study)
    keys = study.factor_keys
    if args.factor not in keys:
        from analysis.errors import InputError
        raise InputError(f"--factor {args.factor!r}: not a coded factor of {study.path} ({', '.join(keys)})")
    df = mr.residual_frame(args.study, [args.before, args.after])
    target = float(study.experiment["dynamic_angle_deg"])
    res = {"made": time.strftime("%Y-%m-%dT%H:%M:%S%z"), "study": study.name, "target_deg": target,
           "residual_definition": "YADE phi - EDEM phi (Table 2), deg",
           "regression_before": mr.regress_residual(df, args.before, keys),
           "compare": mr.compare(df, args.before, args.after, target, keys),
           "transfer_vs_experiment": mr.transfer_vs_experiment(args.study, args.before, args.after, target),
           "surfaces": mr.surfaces(args.study, args.before, args.after),
           "runs": df.dropna(subset=[f"phi_{args.before}", f"phi_{args.after}"], how="all").to_dict("records")}
    out = args.out or os.path.join(study.directory, "report", "model_loop", args.after)
    os.makedirs(out, exist_ok=True)
    path, md = os.path.join(out, "loop.json"), os.path.join(out, "loop.md")
    safe = json_safe(res, REPORT_DIGITS)
    write_text_atomic(path, json.dumps(safe, indent=1) + "\n")
    fig = mr.residual_figure(df, [args.before, args.after], args.factor, os.path.join(out, "residual.png"))
    write_text_atomic(md, mr.loop_markdown(safe, df))
    c = res["compare"]
    print(f"loop: runs {c['runs']}: RMSE vs EDEM {c['before']['rmse']:.2f} ({args.before}) -> "
          f"{c['after']['rmse']:.2f} deg ({args.after}); change {c['change_after_minus_before']['mean']:+.2f} deg")
    if "centre_vs_experiment" in c:
        e = c["centre_vs_experiment"]
        print(f"loop: centre point vs experiment {target:g}: {e['before_deg']:.2f} -> {e['after_deg']:.2f} deg")
    for t in (res["transfer_vs_experiment"] or {}).get("sets", []):
        print(f"loop: EDEM's calibrated set {t['set']} vs experiment {target:g}: {t['before_deg']:.2f} -> "
              f"{t['after_deg']:.2f} deg")
    print(f"loop: wrote {path}, {md} and {fig}")
    return 0
