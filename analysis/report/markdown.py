"""Markdown helpers of the report: numbers, p-values, the span of the coded factors, tables, a surface in matrix
form."""
from __future__ import annotations

from typing import Sequence

import numpy as np



def fmt_num(v, fmt: str = ".2f", none: str = "-") -> str:
    """A number formatted by ``fmt``; ``none`` ('-') for None, NaN and inf, str(v) for what is not a number."""
    try:
        if v is None or not np.isfinite(float(v)):
            return none
    except (TypeError, ValueError):
        return str(v)
    return format(float(v), fmt)


def fmt_p(v) -> str:
    """A p-value: 3 decimals, scientific below 1e-3, '-' for None/NaN."""
    if v is None or not np.isfinite(v):
        return "-"
    return f"{v:.3f}" if v >= 1e-3 else f"{v:.1e}"


def factor_span(study) -> str:
    """'x1..x5' for the study's coded factors."""
    return f"{study.factor_keys[0]}..{study.factor_keys[-1]}"


def md_table(headers: Sequence[str], rows: Sequence[Sequence], align: str | None = None) -> list[str]:
    """Markdown table lines; ``align`` one char per column: l, r or c."""
    align = align or "l" + "r" * (len(headers) - 1)
    sep = {"l": "---", "r": "---:", "c": ":---:"}
    out = ["| " + " | ".join(map(str, headers)) + " |", "| " + " | ".join(sep[a] for a in align) + " |"]
    out += ["| " + " | ".join(str(c).replace("|", "/") for c in r) + " |" for r in rows]
    return out


def matrix_text(b0: float, b: np.ndarray, B: np.ndarray, name: str = "Phi") -> str:
    """The paper's matrix notation Phi = b0 + X'b + X'BX as an aligned text block."""
    k = len(b)
    lines = []
    for i in range(k):
        lead = f"{name} = {b0:.3f} + X' " if i == k // 2 else " " * len(f"{name} = {b0:.3f} + X' ")
        mid = " + X' " if i == k // 2 else "      "
        tail = " X" if i == k // 2 else "  "
        row = " ".join(f"{v:7.3f}" for v in B[i])
        lines.append(f"{lead}[{b[i]:7.3f} ]{mid}[{row} ]{tail}")
    return "\n".join(lines)
