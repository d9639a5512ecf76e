"""Verb ``collect``: the finished runs of a preset as one CSV (the paper's Table 2 columns).

  python3 -m analysis collect --study DIR --preset NAME [--out CSV]   (default DIR/results/NAME/results.csv)
"""
from __future__ import annotations

import argparse

from analysis.results.runs_table import collect_csv


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--study", required=True, help="study folder (holds study.toml and runs/)")
    p.add_argument("--preset", required=True, help="run preset whose runs/<preset>/runNN/ folders are read")
    p.add_argument("--out", help="CSV path (default STUDY/results/PRESET/results.csv)")


def run(args: argparse.Namespace) -> int:
    print(collect_csv(args.study, args.preset, args.out))
    return 0
