"""Central composite designs built from their definition (no pyDOE).

A 2^(k-p) two-level core from generators such as ``"E=ABCD"`` (letters A, B, ...
are x1, x2, ...), in the order of the paper's Table 2: the first base factor
changes slowest, the last base factor fastest; then the 2k axial points
-alpha, +alpha for x1, then x2, ...; then the centre points. Coded units.
"""
from __future__ import annotations

import itertools
import math
import re
from typing import Sequence

import numpy as np
import pandas as pd

from analysis.errors import InputError

GEN_RE = re.compile(r"^\s*([A-Z])\s*=\s*(-?)\s*([A-Z]+)\s*$")


def orthogonal_alpha(n_factorial: int, n_total: int) -> float:
    """Axial distance making the CCD orthogonal: [F (sqrt(N) - sqrt(F))^2 / 4]^(1/4)."""
    F, N = float(n_factorial), float(n_total)
    return (F * (math.sqrt(N) - math.sqrt(F)) ** 2 / 4.0) ** 0.25


def parse_generators(generators: str | Sequence[str]) -> list[tuple[int, int, list[int]]]:
    """``"E=ABCD"`` -> [(4, +1, [0, 1, 2, 3])]: (generated index, sign, base indices), 0-based."""
    if isinstance(generators, str):
        generators = [g for g in re.split(r"[,;]", generators) if g.strip()]
    out = []
    for g in generators:
        m = GEN_RE.match(g)
        if not m:
            raise InputError(f"design generator {g!r}: expected the form 'E=ABCD' or 'E=-ABCD'")
        out.append((ord(m.group(1)) - 65, -1 if m.group(2) else 1, [ord(c) - 65 for c in m.group(3)]))
    return out


def fractional_factorial(k: int, generators: str | Sequence[str] = ()) -> np.ndarray:
    """2^(k-p) core, +-1 coded, first base factor slowest; generated columns by the generators."""
    gens = parse_generators(generators)
    gen_idx = [g[0] for g in gens]
    base = [i for i in range(k) if i not in gen_idx]
    if len(set(gen_idx)) != len(gen_idx) or any(i >= k for i in gen_idx):
        raise InputError(f"design generators {generators!r}: each must define a distinct factor among the first {k}")
    for i, _, parts in gens:
        if not parts or any(j not in base for j in parts):
            raise InputError(f"design generator for {chr(65 + i)}: must be a product of base factors "
                             f"{''.join(chr(65 + j) for j in base)}")
    rows = np.array(list(itertools.product([-1.0, 1.0], repeat=len(base))))
    X = np.zeros((len(rows), k))
    X[:, base] = rows
    for i, sign, parts in gens:
        X[:, i] = sign * np.prod(X[:, parts], axis=1)
    return X


def ccd(k: int = 5, generators: str | Sequence[str] = ("E=ABCD",), n_center: int = 2,
        alpha: float | str = "orthogonal") -> pd.DataFrame:
    """CCD in the paper's run order: columns run, x1..xk, point ('factorial', 'axial', 'center').

    ``alpha='orthogonal'`` uses :func:`orthogonal_alpha` with F core points and
    N = F + 2k + n_center; a number is used as given.
    """
    if k < 2:
        raise InputError(f"design: k={k}: need at least 2 factors")
    core = fractional_factorial(k, generators)
    F = len(core)
    N = F + 2 * k + n_center
    a = orthogonal_alpha(F, N) if alpha == "orthogonal" else float(alpha)
    axial = np.zeros((2 * k, k))
    for i in range(k):
        axial[2 * i, i], axial[2 * i + 1, i] = -a, a
    X = np.vstack([core, axial, np.zeros((n_center, k))])
    df = pd.DataFrame(X, columns=[f"x{i + 1}" for i in range(k)])
    df.insert(0, "run", np.arange(1, N + 1))
    df["point"] = ["factorial"] * F + ["axial"] * (2 * k) + ["center"] * n_center
    return df


def design_from_study(study) -> pd.DataFrame:
    """The study's CCD (from its [design] section) with physical columns added.

    Uses the exact orthogonal alpha; checks that it agrees with the study's
    printed coded level (e.g. 1.607) to its printed precision.
    """
    des = study.design
    if des["kind"] != "ccd_orthogonal":
        raise InputError(f"{study.path}: [design] kind {des['kind']!r}: only 'ccd_orthogonal' is supported")
    if des.get("run_order", "paper") != "paper":
        raise InputError(f"{study.path}: [design] run_order {des['run_order']!r}: only 'paper' is supported")
    k = len(study.factors)
    m = re.match(r"^\s*2\^\((\d+)-(\d+)\)\s*$", des["core"])
    gens = parse_generators(des["generator"]) if des["generator"].strip() else []
    if not m or int(m.group(1)) != k or int(m.group(2)) != len(gens):
        raise InputError(f"{study.path}: [design] core {des['core']!r} does not match {k} factors and "
                         f"{len(gens)} generator(s) {des['generator']!r}")
    df = ccd(k, des["generator"], int(des["n_center"]), "orthogonal")
    a = float(df[[f"x{i + 1}" for i in range(k)]].abs().to_numpy().max())
    printed = max(study.factors[0].coded_levels)
    if abs(a - printed) > 0.0005 + 1e-12:
        raise InputError(f"{study.path}: [design] coded_levels: +{printed} differs from the orthogonal alpha {a:.4f}")
    return study.to_physical(df)


def write_design(study_dir: str, out: str | None = None) -> None:
    """``python3 -m analysis design``: the study's CCD, coded and physical, as CSV to ``out`` (None: stdout)."""
    import sys
    from analysis.study.definition import load_study
    d = design_from_study(load_study(study_dir))
    if out:
        d.to_csv(out, index=False)
        print(f"wrote {out} ({len(d)} runs)", file=sys.stderr)
    else:
        d.to_csv(sys.stdout, index=False)
