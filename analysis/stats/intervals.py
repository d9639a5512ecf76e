"""Run-id lists written as ranges: [2, 3, 4, 7, 9, 10] -> ['2-4', '7', '9-10']."""
from __future__ import annotations

from typing import Iterable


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
