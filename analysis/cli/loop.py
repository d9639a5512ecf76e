"""CLI verb ``loop``: YADE's residual against EDEM and the experiment, before and after a model change
(two presets of the same study; see analysis.results.residual_loop). Writes JSON and a figure."""
from __future__ import annotations

import argparse

from analysis.results.residual_loop import write_loop


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--study", required=True, help="study folder (holds study.toml)")
    p.add_argument("--before", default="paper", help="preset of the model as it was")
    p.add_argument("--after", default="paper_lever", help="preset of the model with the added effect")
    p.add_argument("--factor", default="x4", help="coded factor on the figure's residual panel")
    p.add_argument("--out", default=None, help="output folder (default <study>/report/model_loop/<after>)")


def run(args: argparse.Namespace) -> int:
    print(write_loop(args.study, args.before, args.after, args.factor, args.out))
    return 0
