"""``collect`` and ``report`` verbs: the finished runs of a preset as one CSV, and the study report.

collect: ``--study DIR --preset NAME [--out CSV]`` (default ``DIR/results/NAME/results.csv``).
report:  ``--study DIR --preset NAME [--out FOLDER]`` (default ``DIR/report/NAME/``, holds report.md).
Register both in analysis/cli/main.py VERBS with this module.
"""
from __future__ import annotations

import argparse
import sys

from analysis.errors import InputError


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--study", required=True, help="study folder (holds study.toml and runs/)")
    p.add_argument("--preset", required=True, help="run preset whose runs/<preset>/runNN/ folders are read")
    p.add_argument("--out", help="collect: CSV path (default STUDY/results/PRESET/results.csv); "
                                 "report: folder (default STUDY/report/PRESET)")
    p.add_argument("--starts", type=int, default=100, help="report: random starts of the calibration (default 100)")
    p.add_argument("--no-figures", action="store_true", help="report: skip the PNGs")


def _verb(args: argparse.Namespace) -> str:
    verb = getattr(args, "verb", None)
    if verb in ("collect", "report"):
        return verb
    raise InputError(f"cli_report: unknown verb {verb!r} (expected collect or report)")


def run(args: argparse.Namespace) -> int:
    from analysis.results import runs_table as results
    if _verb(args) == "collect":
        df = results.collect(args.study, args.preset)
        out = args.out or results.default_results_path(args.study, args.preset)
        results.write_results(df, out)
        counts = df["status"].value_counts()
        print(f"wrote {out}: {len(df)} runs (" + ", ".join(f"{s} {int(counts.get(s, 0))}"
                                                         for s in results.STATUSES) + ")")
        return 0
    if args.starts < 1:
        raise InputError(f"--starts {args.starts}: must be >= 1")
    from analysis.report.document import write_report
    path = write_report(args.study, args.preset, args.out, n_starts=args.starts, with_figures=not args.no_figures)
    first = path.read_text(encoding="utf-8").splitlines()[2]
    print(f"wrote {path} ({first.replace('**', '')})", file=sys.stdout)
    return 0
