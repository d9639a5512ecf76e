"""CLI verb ``clump``: build the multi-sphere clump template of a study (analysis.model.clump_template) and
its figure (analysis.report.clump_figure).

``python3 -m analysis clump --study studies/acerola_ccd`` writes ``clump_template.json`` and
``clump_template.png`` in the study folder, from its [material] targets and its [clump] shape.
Deterministic: same study -> same files.
"""
from __future__ import annotations

import argparse

from analysis.report.clump_figure import write_template


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--study", required=True, help="study folder holding study.toml")
    parser.add_argument("--out", default=None, help="output JSON (default STUDY/clump_template.json)")
    parser.add_argument("--png", default=None, help="output PNG (default next to the JSON; 'none' to skip)")
    parser.add_argument("--volume", type=float, default=None, help="override target union volume, m^3")
    parser.add_argument("--sphericity", type=float, default=None,
                        help="override target 2D sphericity (mean 4 pi A / P^2 over random views)")


def run(args: argparse.Namespace) -> int:
    print(write_template(args.study, args.out, args.png, args.volume, args.sphericity))
    return 0
