"""Verb ``generate``: CCD test data with one injected, undeclared effect (analysis.stats.datagen).

  python3 -m analysis generate --k 5 --kind cubic --factor x3 --size 2 --noise 1 --seed 0 --out CSV
"""
from __future__ import annotations

import argparse

from analysis.stats.datagen import KINDS, write_generated


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--k", type=int, required=True, help="number of factors, 2..6")
    p.add_argument("--kind", required=True, choices=KINDS, help="injected effect")
    p.add_argument("--factor", default=None, help="factor (x3), or x1:x2:x3 for --kind aliased")
    p.add_argument("--size", type=float, default=0.0, help="effect size [deg] (sign kept; see analysis.stats.datagen)")
    p.add_argument("--noise", type=float, default=1.0, help="noise SD [deg]")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", required=True, help="output CSV (run, x1..xk, phi, order)")
    p.add_argument("--level", type=float, default=None, help="threshold level (coded, default 0)")
    p.add_argument("--run", type=int, default=None, help="outlier run id (default: drawn with the seed)")
    p.add_argument("--center", type=int, default=None, help="centre points (default 2 for k=5, else 4)")
    p.add_argument("--extra-axial", default="", help="further axial distances, e.g. 0.5")
    p.add_argument("--base", default="random", choices=("random", "paper"),
                   help="base quadratic: random, or the paper's printed surface of --study ([paper.surface])")
    p.add_argument("--study", default=None, help="--base paper: the study whose [paper.surface] is the base")
    p.add_argument("--no-shuffle", action="store_true", help="run order = standard order")


def run(args: argparse.Namespace) -> int:
    print(write_generated(args.out, args.k, args.kind, args.factor, args.size, args.noise, args.seed, args.level,
                          args.run, not args.no_shuffle, args.center, args.base, args.extra_axial, args.study))
    return 0
