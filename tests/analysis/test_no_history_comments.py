"""The code's comments and docstrings say what a thing is and why, not which issue brought it: no comment or
docstring in analysis/, yade_scripts/, bench/ or studies/ (their Python files) names an issue by number. The project's history
lives in docs/history.md and in git. Strings that are data (messages, what a report or a record prints) are not
comments and are not read here."""
import ast
import io
import re
import tokenize
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
SCANNED = ("analysis", "yade_scripts", "bench", "studies")
ISSUE = re.compile(r"\bissues?\s*#?\s*\d+|\bissue-\d+", re.IGNORECASE)


def python_files():
    for top in SCANNED:
        yield from sorted((ROOT / top).rglob("*.py"))


def comments_and_docstrings(path: Path):
    """(line, text) of each comment and of each line of each module, class and function docstring."""
    source = path.read_text(encoding="utf-8")
    for tok in tokenize.generate_tokens(io.StringIO(source).readline):
        if tok.type == tokenize.COMMENT:
            yield tok.start[0], tok.string
    for node in ast.walk(ast.parse(source, filename=str(path))):
        if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)) and node.body:
            first = node.body[0]
            if isinstance(first, ast.Expr) and isinstance(first.value, ast.Constant) \
                    and isinstance(first.value.value, str):
                for k, line in enumerate(first.value.value.splitlines()):
                    yield first.lineno + k, line


def test_the_scan_finds_an_issue_number_in_a_comment_and_a_docstring(tmp_path):
    f = tmp_path / "m.py"
    f.write_text('"""A module (Issue 7)."""\nX = "issue 7"  # a string is data\n\n\ndef g():\n'
                 '    """G."""\n    return 1  # see issue #12\n')
    hits = sorted((n, t) for n, t in comments_and_docstrings(f) if ISSUE.search(t))
    assert [n for n, _ in hits] == [1, 7]


def test_no_comment_or_docstring_names_an_issue_number():
    found = [f"{p.relative_to(ROOT)}:{n}: {t.strip()}"
             for p in python_files() for n, t in comments_and_docstrings(p) if ISSUE.search(t)]
    assert not found, "comments or docstrings naming an issue (say what the thing is and why):\n" + "\n".join(found)
