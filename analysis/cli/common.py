"""Small helpers shared by the CLI verb modules (argument parsing of run lists)."""
from __future__ import annotations


import pandas as pd

from analysis.errors import InputError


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


def parse_terms(text: str | None) -> list[str] | None:
    """'x1,x2,x1^2,x1:x2' -> list of term names (None when not given)."""
    if not text:
        return None
    return [t for t in text.replace(" ", "").split(",") if t]
