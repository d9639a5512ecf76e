"""The picture of the pipeline in docs/architecture.md, made from the code (``python3 -m analysis architecture``).

It reads the source with ``ast`` (nothing is imported). A *stage* is a subpackage of ``analysis/`` (``study``,
``runs``, ...) or one of its top-level modules (``errors``, ``paths``, ``__main__``), and ``yade_scripts/``
(what runs inside YADE). Stage A *imports* stage B when a module of A imports one of B (function-local imports
included). A *starts* YADE when it imports from ``analysis/paths.py`` a path into ``yade_scripts/`` (the
launcher, the drum script). The picture draws an arrow A -> B for each import that no longer chain of imports
already implies (A -> C -> ... -> B); the others are written in A's box ("also: ..."), so every import is shown.

Two renderings of the one graph: a Mermaid flowchart written into docs/architecture.md between :data:`BEGIN` and
:data:`END` (text, GitHub draws it; tests/analysis/report/test_architecture_figure.py fails when it is not what
the code gives), and on request a PNG drawn with matplotlib (``--png``: ``make architecture`` writes
docs/architecture.png, which git ignores: it is rebuilt in seconds).
"""
from __future__ import annotations

import ast
import textwrap
from dataclasses import dataclass
from pathlib import Path

from analysis.errors import InputError
from analysis.paths import ROOT
from analysis.study import run_files

YADE = "yade_scripts"
BEGIN = "<!-- pipeline-figure: begin (written from the code by python3 -m analysis architecture; do not edit) -->"
END = "<!-- pipeline-figure: end -->"


def module_imports(path: Path) -> set[str]:
    """Every module name an import statement in ``path`` names, function-local ones included (``from a.b import
    c`` gives ``a.b`` and ``a.b.c``)."""
    out = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            out |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module:
            out.add(node.module)
            out |= {f"{node.module}.{a.name}" for a in node.names}
    return out


def stage_of(path: Path, root: Path = ROOT) -> str:
    """The stage of a source file: ``analysis/<stage>/...`` -> stage, ``analysis/<name>.py`` -> name,
    ``yade_scripts/...`` -> 'yade_scripts'."""
    rel = path.relative_to(root)
    if rel.parts[0] == YADE:
        return YADE
    rel = rel.relative_to("analysis")
    return rel.parts[0] if len(rel.parts) > 1 else rel.stem


def imported_stage(module: str) -> str | None:
    """The stage an ``analysis.<stage>...`` module name belongs to; None for anything else."""
    parts = module.split(".")
    return parts[1] if parts[0] == "analysis" and len(parts) > 1 else None


@dataclass(frozen=True)
class StageGraph:
    """The stages with their modules (paths inside the stage, without .py) and the arrows between stages."""
    modules: dict[str, tuple[str, ...]]
    imports: frozenset[tuple[str, str]]       # (stage, a stage one of its modules imports)
    starts: frozenset[tuple[str, str]]        # (stage, 'yade_scripts'): it takes a path into yade_scripts/

    def below(self, stage: str) -> list[str]:
        return sorted(b for a, b in self.imports if a == stage)

    def depth(self) -> dict[str, int]:
        """Each stage's longest chain of imports below it (0: it imports no stage); InputError on a cycle."""
        out: dict[str, int] = {}

        def visit(stage: str, chain: tuple[str, ...]) -> int:
            if stage in chain:
                raise InputError(f"imports go round in a circle: {' -> '.join(chain + (stage,))}")
            if stage not in out:
                out[stage] = 1 + max(visit(b, chain + (stage,)) for b in self.below(stage)) if self.below(stage) else 0
            return out[stage]

        for s in self.modules:
            visit(s, ())
        return out

    def order(self) -> list[str]:
        """The stages from the top of the pipeline (the deepest) down, by name within a depth."""
        d = self.depth()
        return sorted(self.modules, key=lambda s: (-d[s], s))

    def reaches(self, a: str, b: str) -> bool:
        return any(c == b or self.reaches(c, b) for c in self.below(a))

    def arrows(self) -> list[tuple[str, str]]:
        """The imports no longer chain implies, top down."""
        rank = {s: i for i, s in enumerate(self.order())}
        kept = [(a, b) for a, b in self.imports if not any(c != b and self.reaches(c, b) for c in self.below(a))]
        return sorted(kept, key=lambda e: (rank[e[0]], rank[e[1]]))

    def implied(self, stage: str) -> list[str]:
        """What ``stage`` imports that its arrows do not show (a longer chain does)."""
        shown = {b for a, b in self.arrows() if a == stage}
        return [b for b in self.below(stage) if b not in shown]


def _yade_paths(paths_py: Path) -> set[str]:
    """The names ``analysis/paths.py`` assigns a path under yade_scripts/ to (``LAUNCHER = ROOT / "yade_scripts"
    / ...``)."""
    names = set()
    for node in ast.parse(paths_py.read_text(encoding="utf-8")).body:
        if isinstance(node, ast.Assign) and any(isinstance(c, ast.Constant) and c.value == YADE
                                                for c in ast.walk(node.value)):
            names |= {t.id for t in node.targets if isinstance(t, ast.Name)}
    return names


def stage_graph(root: Path = ROOT) -> StageGraph:
    """The stage graph of the source tree at ``root`` (its ``analysis/`` and ``yade_scripts/``)."""
    files = [p for p in sorted((root / "analysis").rglob("*.py")) + sorted((root / YADE).glob("*.py"))
             if p != root / "analysis" / "__init__.py"]
    paths_py = root / "analysis" / "paths.py"
    yade_paths = _yade_paths(paths_py) if paths_py.is_file() else set()
    modules: dict[str, list[str]] = {}
    for path in files:
        stage = stage_of(path, root)
        inner = path.relative_to(root / (YADE if stage == YADE else "analysis")).with_suffix("").parts
        inner = inner if stage == YADE else inner[1:]       # the module's path inside its stage
        modules.setdefault(stage, [])
        if inner and path.name != "__init__.py":
            modules[stage].append("/".join(inner))
    imports, starts = set(), set()
    for path in files:
        stage = stage_of(path, root)
        for m in module_imports(path):
            target = imported_stage(m)
            if target in modules and target != stage:
                imports.add((stage, target))
            if target == "paths" and m.rsplit(".", 1)[-1] in yade_paths and stage != YADE:
                starts.add((stage, YADE))
    return StageGraph({s: tuple(sorted(v)) for s, v in modules.items()}, frozenset(imports), frozenset(starts))


def label_lines(graph: StageGraph, stage: str, width: int = 44) -> list[str]:
    """A stage's box: its name (a folder with a slash), its modules wrapped at ``width`` characters, and what it
    also imports."""
    mods = graph.modules[stage]
    lines = [f"{stage}/" if mods else f"{stage}.py"] + textwrap.wrap(", ".join(mods), width)
    also = graph.implied(stage)
    return lines + (textwrap.wrap("also: " + ", ".join(also), width) if also else [])


def _node(stage: str) -> str:
    return stage.strip("_")     # Mermaid ids: __main__ -> main


def mermaid(graph: StageGraph) -> str:
    """The graph as a Mermaid flowchart (top: the command line; an arrow: imports; dotted: starts YADE)."""
    out = ["```mermaid", "flowchart TD"]
    out += [f'  {_node(s)}["{"<br/>".join(label_lines(graph, s))}"]' for s in graph.order()]
    out += [f"  {_node(a)} --> {_node(b)}" for a, b in graph.arrows()]
    out += [f"  {_node(a)} -. starts .-> {_node(b)}" for a, b in sorted(graph.starts)]
    out += [f"  style {_node(YADE)} fill:#fde7c8"] if YADE in graph.modules else []
    return "\n".join(out + ["```"])


def doc_block(graph: StageGraph) -> str:
    """What stands between the markers, the markers included."""
    return f"{BEGIN}\n{mermaid(graph)}\n{END}"


def current_block(doc: Path) -> tuple[str, int, int]:
    """(the block now in ``doc``, markers included, where it starts, where it ends); InputError without markers."""
    text = doc.read_text(encoding="utf-8")
    start, end = text.find(BEGIN), text.find(END)
    if start < 0 or end < start:
        raise InputError(f"{doc}: no pipeline-figure markers ({BEGIN} ... {END})")
    return text[start:end + len(END)], start, end + len(END)


def write_doc(doc: Path, graph: StageGraph) -> bool:
    """Put the graph's block between the markers of ``doc``; True when that changed the file."""
    block, start, end = current_block(doc)
    new = doc_block(graph)
    if block == new:
        return False
    text = doc.read_text(encoding="utf-8")
    run_files.write_text_atomic(str(doc), text[:start] + new + text[end:])
    return True


def _layout(graph: StageGraph) -> dict[str, tuple[float, int]]:
    """(x in [0, 1], row) of each stage: a row a depth, the command line on top; within a row ordered by the mean
    x of the stages above that import it (a sweep from the top), so that arrows cross little."""
    depth = graph.depth()
    rows: dict[int, list[str]] = {}
    for s in graph.order():
        rows.setdefault(depth[s], []).append(s)
    x: dict[str, float] = {}
    for d in sorted(rows, reverse=True):
        def mean_above(s: str) -> float:
            ups = [x[a] for a, b in graph.imports | graph.starts if b == s and a in x]
            return sum(ups) / len(ups) if ups else 0.5
        rows[d].sort(key=lambda s: (mean_above(s), s))
        for i, s in enumerate(rows[d]):
            x[s] = (i + 0.5) / len(rows[d])
    return {s: (x[s], max(rows) - depth[s]) for s in x}


def draw(graph: StageGraph, path: Path) -> Path:
    """The graph as a PNG: boxes with their modules, one row a depth; an arrow between neighbouring rows goes
    straight down, a longer one along the side of the boxes it passes."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import FancyArrowPatch, FancyBboxPatch
    from matplotlib.path import Path as MPath

    place = _layout(graph)
    per_row = max(sum(1 for _, r in place.values() if r == row) for _, row in place.values())
    box_w, col_w, row_h, line_h = 4.4, 6.2, 1.75, 0.165
    width = col_w * per_row
    centre = {s: (x * width, -row * row_h) for s, (x, row) in place.items()}
    lines = {s: label_lines(graph, s, 48) for s in place}
    height = {s: 0.3 + line_h * len(lines[s]) for s in place}
    fig, ax = plt.subplots(figsize=(width * 0.9, (max(r for _, r in place.values()) + 1) * row_h * 0.95))
    for s, (x, y) in centre.items():
        w, h = box_w, height[s]
        ax.add_patch(FancyBboxPatch((x - w / 2, y - h / 2), w, h, boxstyle="round,pad=0.05", lw=1.0, zorder=3,
                                    fc="#fde7c8" if s == YADE else "#dfe9f5", ec="#34495e"))
        title, *rest = lines[s]
        ax.text(x, y + h / 2 - 0.16, title, ha="center", va="center", fontsize=10, weight="bold", zorder=4)
        ax.text(x, y + h / 2 - 0.3, "\n".join(rest), ha="center", va="top", fontsize=6.6, zorder=4, linespacing=1.3)
    lanes: dict[int, int] = {}
    edges = [(e, False) for e in graph.arrows()] + [(e, True) for e in sorted(graph.starts)]
    # long arrows, the shortest first, take the lanes nearest the boxes: fewer crossings
    for (a, b), dashed in sorted(edges, key=lambda e: place[e[0][1]][1] - place[e[0][0]][1]):
        (xa, ya), (xb, yb) = centre[a], centre[b]
        if place[b][1] - place[a][1] == 1:
            verts = [(xa, ya - height[a] / 2), (xb, yb + height[b] / 2)]
        else:       # along the outer side of the two boxes, in a lane of its own
            side = 1 if (xa + xb) / 2 >= width / 2 else -1
            lanes[side] = lanes.get(side, 0) + 1
            lane = (max(xa, xb) if side > 0 else min(xa, xb)) + side * (box_w / 2 + 0.25 * lanes[side])
            dy = 0.08 * (lanes[side] - 1)
            verts = [(xa + side * box_w / 2, ya - dy), (lane, ya - dy), (lane, yb + dy), (xb + side * box_w / 2, yb + dy)]
        ax.add_patch(FancyArrowPatch(path=MPath(verts), arrowstyle="-|>", mutation_scale=12, lw=1.1, zorder=5,
                                     ls="--" if dashed else "-", color="#c0392b" if dashed else "#566573"))
        if dashed:
            ax.text(*verts[len(verts) // 2], " starts", color="#c0392b", fontsize=8, va="center", zorder=5)
    xs = [x for x, _ in centre.values()]
    ax.set_xlim(min(xs) - box_w / 2 - 1.2, max(xs) + box_w / 2 + 1.2)
    ys = [y for _, y in centre.values()]
    ax.set_ylim(min(ys) - row_h / 2, max(ys) + row_h / 2)
    ax.axis("off")
    ax.set_title("analysis/ and yade_scripts/: an arrow, a stage importing another (those a longer chain implies: "
                 "'also' in its box);\nred, dashed: it starts YADE. Drawn from the code by python3 -m analysis "
                 "architecture", fontsize=10)
    fig.tight_layout()
    run_files.save_figure(fig, path, 110)
    plt.close(fig)
    return path


def write(doc: str | None = None, png: str | None = None, check: bool = False) -> tuple[int, str]:
    """``python3 -m analysis architecture``: (exit status, what was done). Writes the block into ``doc`` (default
    docs/architecture.md); ``check``: writes nothing, status 1 when the block is not the code's; ``png``: also
    draws the PNG there."""
    graph = stage_graph()
    path = Path(doc) if doc else ROOT / "docs" / "architecture.md"
    if check:
        if current_block(path)[0] == doc_block(graph):
            return 0, f"{path}: the pipeline figure is the code's"
        return 1, f"{path}: the pipeline figure is not the code's (python3 -m analysis architecture rewrites it)"
    said = [f"{path}: pipeline figure {'rewritten' if write_doc(path, graph) else 'already the code'}"]
    if png:
        said.append(f"{draw(graph, Path(png))}: drawn")
    return 0, "\n".join(said)
