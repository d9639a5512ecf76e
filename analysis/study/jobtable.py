"""yade-batch parameter tables: write the design, read one back without eval.

YADE's ``readParamsFromTable`` evaluates every cell (except ``description`` and
``!`` columns) with Python's ``eval``. So the writer emits only validated
numbers (``repr`` of a float or int) and plain quoted names matching
``^'[A-Za-z0-9_./-]+'$``; the reader accepts nothing else.
Columns: description run <physical parameters, SI> preset preset_digest study !OMP_NUM_THREADS; preset_digest is
the resolved preset's digest (analysis.study.request), which the drum checks against ``runs/<preset>/preset.json``.
"""
from __future__ import annotations

import os
import re
from pathlib import Path
from typing import TYPE_CHECKING, Any

from analysis.errors import InputError
from analysis.study.definition import check_range
from analysis.study.request import Preset
from analysis.study.run_files import write_text_atomic
from analysis.study.schema import is_finite, is_int

if TYPE_CHECKING:                # only the annotations name pandas: a one-line error needs no pandas
    import pandas as pd

PARAM_COLUMNS = ("shear_modulus", "restitution", "static_friction", "rolling_friction",
                 "interface_energy", "poisson_ratio")
ALLOWED_BANG = ("!OMP_NUM_THREADS",)
NUMBER_RE = re.compile(r"^[+-]?(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?$")
QUOTED_RE = re.compile(r"^'[A-Za-z0-9_./-]+'$")
DESC_RE = re.compile(r"^[A-Za-z0-9_.-]+$")
HEADER_RE = re.compile(r"^!?[A-Za-z_][A-Za-z0-9_]*$")


def quote_name(value: str, what: str = "name") -> str:
    """``value`` as a plain quoted cell ``'value'``; InputError if it has other characters."""
    cell = f"'{value}'"
    if not QUOTED_RE.match(cell):
        raise InputError(f"job table {what} {value!r}: only letters, digits and _ . / - are allowed")
    return cell


def number_cell(value: Any, what: str) -> str:
    """repr of a finite int/float, checked against the number pattern."""
    if not is_finite(value):
        raise InputError(f"job table {what}: {value!r} is not a finite number")
    cell = repr(int(value)) if isinstance(value, int) else repr(float(value))
    if not NUMBER_RE.match(cell):
        raise InputError(f"job table {what}: {cell!r} is not a plain number")
    return cell


def _param_cells(study, values, range_where: str, cell_where: str) -> dict[str, str]:
    """The parameter cells of one row: ``values[name]`` for each contact parameter (the study's Poisson ratio; a
    parameter held constant, study.toml [fixed], from there), range-checked and written as plain numbers; errors
    name ``<where> column '<name>'``."""
    cells = {}
    for col in PARAM_COLUMNS:
        if col == "poisson_ratio":
            v = float(study.material["poisson_ratio"])
        else:
            v = float(values[col] if col in values or col not in study.fixed else study.fixed[col])
        check_range(f"{range_where} column '{col}'", col, v)
        cells[col] = number_cell(v, f"{cell_where} column '{col}'")
    return cells


def _preset_cells(preset: Preset) -> dict[str, str]:
    """The preset's name and digest as plain quoted cells."""
    return {"preset": quote_name(preset.name, "preset"), "preset_digest": quote_name(preset.digest, "preset digest")}


def jobtable_rows(study, design: pd.DataFrame, preset: Preset, threads: int = 1,
                  study_ref: str | None = None) -> list[dict[str, str]]:
    """Rows (column -> cell text) for the design's runs of the resolved ``preset``; physical values in SI."""
    if not is_int(threads) or threads < 1:
        raise InputError(f"job table --threads: {threads!r} must be an integer >= 1")
    ref = study_ref if study_ref is not None else os.path.relpath(study.directory)
    rows = []
    for _, r in design.iterrows():
        run = int(r["run"])
        row = {"description": f"run{run:02d}", "run": number_cell(run, f"run {run} column 'run'"),
               **_param_cells(study, r, f"job table run {run}", f"run {run}")}
        row.update(_preset_cells(preset))
        row["study"] = quote_name(ref, "study path")
        row["!OMP_NUM_THREADS"] = number_cell(threads, "!OMP_NUM_THREADS")
        rows.append(row)
    return rows


def write_jobtable(path: str | Path, rows: list[dict[str, str]]) -> None:
    """Write rows as a whitespace-aligned table, header first (atomically: a reader never sees half a table)."""
    cols = list(rows[0])
    widths = {c: max(len(c), *(len(r[c]) for r in rows)) for c in cols}
    lines = ["  ".join(c.ljust(widths[c]) for c in cols).rstrip()]
    lines += ["  ".join(r[c].ljust(widths[c]) for c in cols).rstrip() for r in rows]
    write_text_atomic(str(path), "\n".join(lines) + "\n")


def parse_cell(value: str) -> float | int | str:
    """Number -> int/float, plain quoted name -> str without quotes; else ValueError."""
    if NUMBER_RE.match(value):
        return int(value) if re.match(r"^[+-]?\d+$", value) else float(value)
    if QUOTED_RE.match(value):
        return value[1:-1]
    raise ValueError(value)


def read_jobtable(path: str | Path) -> list[dict[str, Any]]:
    """Parse a job table without eval; one dict per run line (plus '_line': line number).

    Refuses (InputError naming file, line, column, value) any cell that is not a
    number or a plain quoted name, unknown ``!`` columns, duplicate descriptions or runs.
    """
    p = Path(path)
    if not p.is_file():
        raise InputError(f"{p}: no such job table")
    header: list[str] | None = None
    out: list[dict[str, Any]] = []
    seen: dict[str, dict[Any, int]] = {"description": {}, "run": {}}
    for lineno, raw in enumerate(p.read_text(encoding="utf-8").splitlines(), start=1):
        text = re.sub(r"\s*#.*", "", raw)
        if not text.strip():
            continue
        cells = text.split()
        if header is None:
            for c in cells:
                if not HEADER_RE.match(c):
                    raise InputError(f"{p}: line {lineno}: column name {c!r} is not an identifier")
                if c.startswith("!") and c not in ALLOWED_BANG:
                    raise InputError(f"{p}: line {lineno}: column {c!r}: only {', '.join(ALLOWED_BANG)} "
                                     f"may start with '!' (yade-batch fails on others)")
                if c.endswith("!"):
                    raise InputError(f"{p}: line {lineno}: column {c!r}: trailing '!' is not supported")
            if len(set(cells)) != len(cells):
                raise InputError(f"{p}: line {lineno}: duplicate column name")
            if "description" not in cells:
                raise InputError(f"{p}: line {lineno}: missing column 'description'")
            header = cells
            continue
        if len(cells) != len(header):
            raise InputError(f"{p}: line {lineno}: {len(cells)} cells, expected {len(header)} (one per column)")
        row: dict[str, Any] = {"_line": lineno}
        for col, cell in zip(header, cells):
            if col == "description":
                if not DESC_RE.match(cell):
                    raise InputError(f"{p}: line {lineno}, column 'description': {cell!r} is not a plain name "
                                     f"(letters, digits, _ . -)")
                row[col] = cell
                continue
            try:
                val = parse_cell(cell)
            except ValueError:
                raise InputError(f"{p}: line {lineno}, column '{col}': {cell!r} is not a number or a plain "
                                 f"quoted name '[A-Za-z0-9_./-]+'") from None
            if col == "!OMP_NUM_THREADS" and not (isinstance(val, int) and val >= 1):
                raise InputError(f"{p}: line {lineno}, column '{col}': {cell!r} must be an integer >= 1")
            if col == "run" and not isinstance(val, int):
                raise InputError(f"{p}: line {lineno}, column 'run': {cell!r} must be an integer run id")
            row[col] = val
        for key in seen:
            if key in row:
                if row[key] in seen[key]:
                    raise InputError(f"{p}: line {lineno}, column '{key}': duplicate {row[key]!r} "
                                     f"(first on line {seen[key][row[key]]})")
                seen[key][row[key]] = lineno
        out.append(row)
    if header is None:
        raise InputError(f"{p}: empty job table (no header line)")
    return out


def named_run_row(study, name: str, run: int, params: dict, study_ref: str, preset: Preset, threads: int,
                  measure_time: float = 0.0) -> dict[str, str]:
    """The job-table row of one named run outside the design (a confirmation, a calibration run): run id,
    physical ``params`` (factor name -> value; the study's Poisson ratio), the resolved preset, study, out folder
    ``<study_ref>/runs/<preset>/<name>``, and ``measure_time`` [simulated s] when > 0 (the drum's measuring window)."""
    row = {"description": name, "run": number_cell(run, f"{name} column 'run'"), **_param_cells(study, params, name, name)}
    row.update(_preset_cells(preset))
    row["study"] = quote_name(study_ref, "study path")
    row["out"] = quote_name(os.path.join(study_ref, "runs", preset.name, name), "out folder")
    if measure_time:
        row["measure_time"] = number_cell(float(measure_time), f"{name} column 'measure_time'")
    row["!OMP_NUM_THREADS"] = number_cell(threads, "!OMP_NUM_THREADS")
    return row
