"""CLI verb ``architecture``: the pipeline figure of docs/architecture.md, made from the code
(analysis.report.architecture_figure: the stages of analysis/ and yade_scripts/ and which imports which).

``python3 -m analysis architecture [--png PATH]`` writes the Mermaid block between the document's markers (and
draws the PNG); ``--check`` writes nothing and exits 1 when the document's figure is not the code's.
"""
from __future__ import annotations

import argparse

from analysis.report.architecture_figure import write


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--doc", default=None,
                        help="the document holding the figure's markers (default docs/architecture.md)")
    parser.add_argument("--png", default=None,
                        help="also draw the figure as a PNG there (make architecture: docs/architecture.png, untracked)")
    parser.add_argument("--check", action="store_true",
                        help="write nothing; exit 1 when the document's figure is not what the code gives")


def run(args: argparse.Namespace) -> int:
    status, said = write(args.doc, args.png, args.check)
    print(said)
    return status
