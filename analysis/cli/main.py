"""Command-line entry: ``/usr/bin/python3 -m analysis <verb> [options]``.

Each verb lives in its own module, listed in ``VERBS``. A verb module defines
``add_arguments(parser)`` and ``run(args) -> int``. Bad input raises
:class:`analysis.errors.InputError`; it is printed as one line on stderr and the
exit status is 2.
"""
from __future__ import annotations

import argparse
import importlib
import sys

from analysis.errors import InputError

# verb -> (module, one-line help). Add one line per verb.
VERBS: dict[str, tuple[str, str]] = {
    "diagnose": ("analysis.cli.diagnose", "search the residuals of the quadratic fit for a missing effect, add it, refit"),
    "generate": ("analysis.cli.generate", "draw CCD test data with one injected, undeclared effect"),
    "design": ("analysis.cli.design", "write a study's central composite design (coded + physical) as CSV"),
    "jobtable": ("analysis.cli.jobtable", "write a study's design as a yade-batch parameter table"),
    "fit": ("analysis.cli.fit", "fit a quadratic response surface (backward elimination) to a runs CSV"),
    "calibrate": ("analysis.cli.calibrate", "parameter sets a fitted surface predicts to give the target angle"),
    "paper": ("analysis.cli.paper", "compare the paper's printed surface with a refit of its run table; write report/paper/"),
    "clump": ("analysis.cli.clump", "build the clump template (JSON + PNG) of a study from its [clump] shape"),
    "confirm": ("analysis.cli.confirm", "simulate the calibrated parameter sets again (runs/<preset>/confirmKK), then report"),
    "speeds": ("analysis.cli.speeds", "the calibration's confirmed sets at the study's other drum speeds: which speed tells them apart"),
    "loop": ("analysis.cli.loop", "YADE's residual against EDEM and the experiment, before/after a model change (two presets)"),
    "ccd": ("analysis.cli.ccd", "run a study's design through yade-batch (resumable), then collect and report"),
    "angle": ("analysis.cli.angle", "dynamic angle of repose (free-surface line fit) from a CSV of spheres x,y,z,r"),
    "collect": ("analysis.cli.collect", "collect the finished runs of a preset into one CSV (paper Table 2 columns)"),
    "report": ("analysis.cli.report", "write the study report of a preset (beside the paper's runs and surface when the study has a [paper])"),
    "inspect": ("analysis.cli.inspect", "a run's animation, flow field and four angle estimators, from its frames"),
    "crosscheck": ("analysis.cli.crosscheck", "the drum in LIGGGHTS (cdt rolling) at chosen design points, measured by the project's code"),
    "architecture": ("analysis.cli.architecture", "the pipeline figure of docs/architecture.md, from the code's imports"),
}


def build_parser(only: str | None = None) -> argparse.ArgumentParser:
    """The parser of every verb; ``only``: import and define the arguments of that verb alone (the others are
    listed with their help line): each verb module imports its own stage, and importing them all (statsmodels,
    matplotlib, scipy) costs seconds that a one-line command, or a test that runs hundreds of them, pays."""
    parser = argparse.ArgumentParser(prog="python3 -m analysis", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="verb", metavar="VERB")
    for verb, (module_name, help_text) in VERBS.items():
        p = sub.add_parser(verb, help=help_text, description=help_text)
        if only is None or verb == only:
            module = importlib.import_module(module_name)
            module.add_arguments(p)
            p.set_defaults(_run=module.run)
    return parser




def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    verb = next((a for a in argv if not a.startswith("-")), None)
    parser = build_parser(verb if verb in VERBS else "")
    args = parser.parse_args(argv)
    if not getattr(args, "verb", None):
        parser.print_help(sys.stderr)
        return 2
    try:
        return int(args._run(args) or 0)
    except InputError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:              # a missing file, a full disk, a read-only folder: one line, the path
        where = exc.filename or "?"
        print(f"error: {where}: {exc.strerror or exc}", file=sys.stderr)
        return 2
