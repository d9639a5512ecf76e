"""The pipeline figure of docs/architecture.md (analysis.report.architecture_figure): it is what the code gives, the
ast walk sees the imports a tree really has, and the PNG is drawn."""
import pytest

from analysis.errors import InputError
from analysis.paths import ROOT
from analysis.report import architecture_figure as af

DOC = ROOT / "docs" / "architecture.md"


def test_the_docs_figure_is_what_the_code_gives():
    """Fails when a stage, a module or an import changed and docs/architecture.md was not rewritten (make
    architecture)."""
    block, _, _ = af.current_block(DOC)
    assert block == af.doc_block(af.stage_graph()), "docs/architecture.md's pipeline figure is stale: make architecture"


def test_the_graph_of_this_tree_has_its_known_imports():
    """runs/request.py imports study.definition (runs -> study); cli imports runs only inside functions (the lazy
    verbs); yade_scripts uses model and study; runs starts YADE (batch_runner takes paths.LAUNCHER); no stage
    imports itself or anything above it in the rule of tests/analysis/test_import_direction.py."""
    g = af.stage_graph()
    assert {("runs", "study"), ("cli", "runs"), ("yade_scripts", "model"), ("yade_scripts", "study")} <= g.imports
    assert g.starts == {("runs", "yade_scripts")}
    assert all(a != b for a, b in g.imports)
    assert "request" in g.modules["runs"] and "slurm/resources" in g.modules["runs"] and "drum_run" in g.modules[af.YADE]
    assert g.depth()["errors"] == 0 and g.depth()["cli"] > g.depth()["runs"] > g.depth()["report"]


def _tree(tmp_path, files: dict[str, str]):
    for rel, text in files.items():
        p = tmp_path / rel
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_text(text)
    return tmp_path


def test_a_made_up_tree_gives_its_arrows_and_what_they_imply(tmp_path):
    """top imports mid at module level and low inside a function, mid imports low: the arrows are top -> mid ->
    low, top -> low is in top's box; a path into yade_scripts/ taken from paths.py is 'starts'; a module outside
    analysis/ (numpy) and a stage's import of itself are not arrows."""
    root = _tree(tmp_path, {
        "analysis/__init__.py": "",
        "analysis/paths.py": 'from pathlib import Path\nROOT = Path(".")\nLAUNCHER = ROOT / "yade_scripts" / "j.py"\n',
        "analysis/low/__init__.py": "",
        "analysis/low/base.py": "import numpy\n",
        "analysis/mid/m.py": "from analysis.low import base\nfrom analysis.mid import m2\n",
        "analysis/mid/m2.py": "",
        "analysis/top/t.py": "import analysis.mid.m\n\ndef f():\n    from analysis.low.base import x\n    return x\n",
        "analysis/top/go.py": "from analysis.paths import LAUNCHER, ROOT\n",
        "yade_scripts/j.py": "from analysis.low import base\n",
    })
    g = af.stage_graph(root)
    assert g.imports == {("top", "mid"), ("top", "low"), ("mid", "low"), ("top", "paths"), ("yade_scripts", "low")}
    assert g.starts == {("top", "yade_scripts")}
    assert g.arrows() == [("top", "mid"), ("top", "paths"), ("mid", "low"), ("yade_scripts", "low")]
    assert g.implied("top") == ["low"] and g.implied("mid") == []
    assert g.modules["mid"] == ("m", "m2") and g.modules["paths"] == ()
    text = af.mermaid(g)
    assert "  top --> mid" in text and "  top -. starts .-> yade_scripts" in text and "top --> low" not in text
    assert 'top["top/<br/>go, t<br/>also: low"]' in text and 'paths["paths.py"]' in text


def test_an_import_cycle_is_said_in_one_line(tmp_path):
    root = _tree(tmp_path, {"analysis/a/x.py": "from analysis.b import y\n", "analysis/b/y.py": "import analysis.a.x\n"})
    with pytest.raises(InputError, match=r"imports go round in a circle: a -> b -> a") as e:
        af.stage_graph(root).depth()
    assert "\n" not in str(e.value)


def test_the_block_is_written_between_the_markers_only(tmp_path):
    """Text around the markers is kept; a second write changes nothing; --check tells a stale block; a document
    without markers is refused in one line."""
    g = af.stage_graph(_tree(tmp_path / "src", {"analysis/a/x.py": "from analysis.b import y\n",
                                                "analysis/b/y.py": ""}))
    doc = tmp_path / "doc.md"
    doc.write_text(f"# Title\n\nbefore\n\n{af.BEGIN}\nold picture\n{af.END}\n\nafter\n")
    assert af.write_doc(doc, g) is True
    text = doc.read_text()
    assert text.startswith("# Title\n\nbefore\n\n" + af.BEGIN + "\n```mermaid\nflowchart TD\n")
    assert text.endswith(af.END + "\n\nafter\n") and "old picture" not in text and "  a --> b\n" in text
    assert af.write_doc(doc, g) is False and doc.read_text() == text
    status, said = af.write(str(doc), check=True)          # the real tree's graph is not this one
    assert status == 1 and "not the code's" in said and doc.read_text() == text
    doc.write_text("no markers\n")
    with pytest.raises(InputError, match="no pipeline-figure markers"):
        af.write_doc(doc, g)


def test_the_png_is_drawn(tmp_path):
    """A PNG of the real graph, taller than wide (one row a depth: eight rows of at most two boxes)."""
    from PIL import Image
    path = af.draw(af.stage_graph(), tmp_path / "pipeline.png")
    with Image.open(path) as im:
        assert im.format == "PNG" and im.size[1] > im.size[0] > 600
