"""Verb ``collect``: the finished runs of a preset as one CSV (the paper's Table 2 columns).

  python3 -m analysis collect --study DIR --preset NAME [--out CSV]   (default DIR/results/NAME/results.csv)
"""
from __future__ import annotations

import argparse

from analysis.results import runs_table as results


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--study", required=True, help="study folder (holds study.toml and runs/)")
    p.add_argument("--preset", required=True, help="run preset whose runs/<preset>/runNN/ folders are read")
    p.add_argument("--out", help="CSV path (default STUDY/results/PRESET/results.csv)")


def run(args: argparse.Namespace) -> int:
    df = results.collect(args.study, args.preset)
    out = args.out or results.default_results_path(args.study, args.preset)
    results.write_results(df, out)
    counts = df["status"].value_counts()
    print(f"wrote {out}: {len(df)} runs (" + ", ".join(f"{s} {int(counts.get(s, 0))}"
                                                     for s in results.STATUSES) + ")")
    return 0
