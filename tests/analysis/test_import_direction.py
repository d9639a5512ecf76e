"""Imports point one way (an ast walk of the source; nothing is imported).

analysis/ is layered by pipeline stage, and a module may import only from its own subpackage or from a
lower layer:

    cli -> runs | crosscheck -> report -> results -> stats | model -> study -> errors, paths

``runs`` and ``crosscheck`` are peers, as are ``stats`` and ``model``: peers do not import each other. Nothing in analysis/ imports YADE,
yade_scripts/ or tests/ (it is plain Python; yade_scripts/ runs parts of it inside YADE), and yade_scripts/
uses only the layers that run inside YADE: model, study, errors and paths. The walk is the one that draws
docs/architecture.md's pipeline figure (analysis.report.architecture_figure).
"""
from pathlib import Path

import pytest

from analysis.paths import ROOT
from analysis.report.architecture_figure import imported_stage, module_imports, stage_of

LAYERS = {"errors": 0, "paths": 0, "study": 1, "model": 2, "stats": 2, "results": 3, "report": 4,
          "runs": 5, "crosscheck": 5, "cli": 6, "__main__": 7}
INSIDE_YADE = {"model", "study", "errors", "paths"}


_imports = module_imports


def _layer(module: str) -> str | None:
    """The stage of an ``analysis.<stage>...`` module name; None for anything else."""
    stage = imported_stage(module)
    return stage if stage in LAYERS else None


def _stage_of(path: Path) -> str:
    return stage_of(path, ROOT)


def upward(modules: set[str], stage: str) -> list[str]:
    """Those of ``modules``, imported by a module of ``stage``, that point up or sideways."""
    return sorted(m for m in modules
                  if _layer(m) not in (None, stage) and LAYERS[_layer(m)] >= LAYERS[stage])


def test_every_module_of_analysis_belongs_to_a_layer():
    strays = [str(p.relative_to(ROOT)) for p in (ROOT / "analysis").rglob("*.py")
              if p.name != "__init__.py" and _stage_of(p) not in LAYERS]
    assert not strays, strays


def test_imports_of_analysis_only_point_down():
    offenders = []
    for path in sorted((ROOT / "analysis").rglob("*.py")):
        stage = _stage_of(path)
        if stage in LAYERS:
            offenders += [f"{path.relative_to(ROOT)} ({stage}) imports {m}" for m in upward(_imports(path), stage)]
    assert not offenders, offenders


def test_analysis_never_imports_yade_or_the_tests():
    offenders = [f"{p.relative_to(ROOT)} imports {m}" for p in sorted((ROOT / "analysis").rglob("*.py"))
                 for m in _imports(p)
                 if m.split(".")[0] in ("yade", "yade_scripts", "tests")]
    assert not offenders, offenders


def test_yade_scripts_use_only_what_runs_inside_yade():
    offenders = [f"yade_scripts/{p.name} imports {m}" for p in sorted((ROOT / "yade_scripts").glob("*.py"))
                 for m in _imports(p) if _layer(m) is not None and _layer(m) not in INSIDE_YADE]
    assert not offenders, offenders


@pytest.mark.parametrize("stage, source, bad", [
    ("report", "def f():\n    from analysis.cli.diagnose import write_figures\n    return write_figures\n", True),
    ("stats", "from analysis.model import angle\n", True),          # a peer, not below
    ("study", "import analysis.results.runs_table\n", True),
    ("report", "from analysis.stats import paper\nfrom analysis.report import figures\n", False),
])
def test_the_check_sees_an_upward_import(tmp_path, stage, source, bad):
    """The walk finds a function-local import and a sideways one; a downward or same-stage one passes."""
    p = tmp_path / "module.py"
    p.write_text(source)
    found = upward(_imports(p), stage)
    assert bool(found) == bad, found
