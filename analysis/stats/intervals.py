"""Run-id lists written as ranges and read back: [2, 3, 4, 7, 9, 10] <-> '2-4,7,9-10'."""
from __future__ import annotations

from typing import Iterable

import pandas as pd

from analysis.errors import InputError


def contiguous_ranges(ids: Iterable[int]) -> list[str]:
    """Sorted, de-duplicated integers as 'a-b' for each run of consecutive values, 'a' for a lone one."""
    xs = sorted({int(x) for x in ids})
    out: list[str] = []
    i = 0
    while i < len(xs):
        j = i
        while j + 1 < len(xs) and xs[j + 1] == xs[j] + 1:
            j += 1
        out.append(str(xs[i]) if i == j else f"{xs[i]}-{xs[j]}")
        i = j + 1
    return out


def run_ranges(runs: Iterable[int]) -> str:
    """The ranges as prose: [2, 3, 4, 7] -> '2-4, 7' ('none' for no run)."""
    return ", ".join(contiguous_ranges(runs)) or "none"


def parse_runs(text: str | None, df: pd.DataFrame | None = None, flag: str = "--exclude") -> list[int]:
    """'21', '1,2,21' or '9,13-26' -> ints; '*' (or 'inconsistent') -> the runs flagged inconsistent=1 in ``df``."""
    if not text:
        return []
    out: list[int] = []
    for tok in text.replace(" ", "").split(","):
        if not tok:
            continue
        if tok in ("*", "inconsistent"):
            if df is None or "inconsistent" not in df.columns:
                raise InputError(f"{flag} {tok!r}: the data has no 'inconsistent' column")
            out += [int(r) for r in df.loc[pd.to_numeric(df["inconsistent"], errors="coerce") == 1, "run"]]
            continue
        try:
            a, _, b = tok.partition("-")
            lo, hi = int(a), int(b or a)
        except ValueError:
            raise InputError(f"{flag}: {tok!r} is not a run id (expected integers like 21, 1,2,21 or 13-26, "
                             "or '*')") from None
        if hi < lo:
            raise InputError(f"{flag}: {tok!r}: the range runs backwards")
        out += range(lo, hi + 1)
    return sorted(set(out))
