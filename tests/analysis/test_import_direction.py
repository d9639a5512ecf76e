"""Imports point one way (ast walk of the source, nothing imported): the command-line modules
(analysis/cli*.py, analysis/__main__.py) may import anything; no other module of analysis/ imports them;
nothing in analysis/ imports YADE (it is plain Python, also used inside YADE by yade_scripts/); and
yade_scripts/ never imports the command line. Issue 17's full layering (subpackages per pipeline stage) is
the next step; this is the check that holds for the flat package today."""
import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def _imports(path: Path) -> set[str]:
    out = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            out |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module:
            out.add(node.module)
            out |= {f"{node.module}.{a.name}" for a in node.names}
    return out


def _is_cli(name: str) -> bool:
    return name.startswith("analysis.cli") or name == "analysis.__main__"


def test_only_the_command_line_imports_the_command_line():
    offenders = []
    for path in sorted((ROOT / "analysis").glob("*.py")):
        if path.name.startswith("cli") or path.name == "__main__.py":
            continue
        offenders += [f"{path.name} imports {m}" for m in _imports(path) if _is_cli(m)]
    for path in sorted((ROOT / "yade_scripts").glob("*.py")):
        offenders += [f"yade_scripts/{path.name} imports {m}" for m in _imports(path) if _is_cli(m)]
    assert not offenders, offenders


def test_analysis_never_imports_yade():
    offenders = [f"{p.name} imports {m}" for p in sorted((ROOT / "analysis").rglob("*.py"))
                 for m in _imports(p) if m == "yade" or m.startswith("yade.") or m.startswith("yade_scripts")]
    assert not offenders, offenders


def test_the_check_sees_an_upward_import(tmp_path):
    """The walk finds a function-local import too (the kind the report once used)."""
    p = tmp_path / "report.py"
    p.write_text("def f():\n    from analysis.cli_diagnose import write_figures\n    return write_figures\n")
    assert any(_is_cli(m) for m in _imports(p))
