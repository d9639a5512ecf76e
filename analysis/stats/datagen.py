"""Synthetic CCD responses with one injected, undeclared effect (test data for ``diagnose``).

Response ``phi`` in degrees; coded factors ``x1..xk``. The design is an orthogonal CCD
(:func:`analysis.stats.design.ccd`) with the standard core for k factors: full 2^k for k <= 4,
2^(5-1) with E=ABCD (resolution V) and 2^(6-1) with F=ABCDE (resolution VI).

Injected effect of ``size`` [deg] (its sign is kept), one of:
- ``cubic``:     size * xf^3
- ``threshold``: size * max(0, level - xf)   (hinge below ``level``; size < 0 is a drop,
  e.g. a bed that slips when friction is low)
- ``run_order``: linear drift of ``size`` over the campaign: size * ((order-1)/(n-1) - 1/2)
- ``outlier``:   size added to one run (``run``, or one drawn with the seed)
- ``aliased``:   size * xa*xb*xc, a three-factor interaction (x1x2x3 = x4x5 in the k=5 design,
  = x4x5x6 in the k=6 design; estimable with a full 2^k core)
- ``none``:      nothing
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from analysis.stats.design import ccd
from analysis.errors import InputError
from analysis.stats.response_surface import model_matrix, quadratic_terms, term_factors

KINDS = ("none", "cubic", "threshold", "run_order", "outlier", "aliased")
STANDARD_GENERATORS: dict[int, tuple[str, ...]] = {2: (), 3: (), 4: (), 5: ("E=ABCD",), 6: ("F=ABCDE",)}
DEFAULT_CENTER: dict[int, int] = {2: 4, 3: 4, 4: 4, 5: 2, 6: 4}



def design(k: int, n_center: int | None = None, extra_axial: tuple[float, ...] = ()) -> pd.DataFrame:
    """Orthogonal CCD for ``k`` factors (2..6) with the standard core; columns run, x1..xk, point.

    ``extra_axial``: further axial distances (e.g. 0.5), each adding 2k star points after
    the CCD, so that each factor has more than five levels.
    """
    if k not in STANDARD_GENERATORS:
        raise InputError(f"generate: --k {k}: k must be between 2 and 6")
    n0 = DEFAULT_CENTER[k] if n_center is None else int(n_center)
    if n0 < 1:
        raise InputError(f"generate: --center {n0}: need at least 1 centre point")
    df = ccd(k, STANDARD_GENERATORS[k], n0, "orthogonal")
    rows = []
    for a in extra_axial:
        if not 0 < float(a):
            raise InputError(f"generate: --extra-axial {a}: axial distances must be > 0")
        for i in range(k):
            for sgn in (-1.0, 1.0):
                r = {f"x{j + 1}": 0.0 for j in range(k)}
                r[f"x{i + 1}"] = sgn * float(a)
                rows.append(r)
    if rows:
        extra = pd.DataFrame(rows)
        extra.insert(0, "run", np.arange(len(df) + 1, len(df) + len(rows) + 1))
        extra["point"] = "axial"
        df = pd.concat([df, extra], ignore_index=True)
    return df


def random_quadratic(k: int, rng: np.random.Generator) -> dict[str, float]:
    """Coefficients of DEM size [deg]: intercept 54, linear U(-4,4), squares U(-3,3), interactions U(-1,1)."""
    factors = [f"x{i + 1}" for i in range(k)]
    coefs = {"Intercept": 54.0}
    for t in quadratic_terms(factors):
        half = 1.0 if ":" in t else (3.0 if t.endswith("^2") else 4.0)
        coefs[t] = float(rng.uniform(-half, half))
    return coefs


def _factor_list(spec: str | None, kind: str, k: int) -> list[str]:
    """'x3' -> ['x3']; 'x1:x2:x3' -> three factors (aliased); checks they exist."""
    names = [f"x{i + 1}" for i in range(k)]
    if spec is None:
        spec = "x1:x2:x3" if kind == "aliased" else "x1"
    parts = [p.strip() for p in spec.split(":") if p.strip()]
    bad = [p for p in parts if p not in names]
    if bad:
        raise InputError(f"generate: --factor {spec!r}: unknown factor {bad[0]!r} (allowed: {', '.join(names)})")
    if kind == "aliased":
        if k < 3:
            raise InputError(f"generate: --kind aliased needs k >= 3 (a three-factor interaction), got k={k}")
        if len(parts) == 1:
            i = names.index(parts[0])
            parts = [names[(i + j) % k] for j in range(3)]
        if len(parts) != 3 or len(set(parts)) != 3:
            raise InputError(f"generate: --factor {spec!r}: --kind aliased needs three distinct factors, e.g. x1:x2:x3")
    elif len(parts) != 1:
        raise InputError(f"generate: --factor {spec!r}: --kind {kind} takes one factor, e.g. x3")
    return parts


@dataclass
class Injected:
    """What was injected: kind, factors, size [deg], level (threshold), run (outlier)."""
    kind: str
    factors: list[str]
    size: float
    level: float | None = None
    run: int | None = None


def effect_values(df: pd.DataFrame, inj: Injected) -> np.ndarray:
    """The injected effect [deg] at each row of ``df`` (needs x columns, 'order', 'run')."""
    n = len(df)
    if inj.kind == "none":
        return np.zeros(n)
    if inj.kind == "cubic":
        return inj.size * df[inj.factors[0]].to_numpy(float) ** 3
    if inj.kind == "threshold":
        return inj.size * np.maximum(0.0, float(inj.level) - df[inj.factors[0]].to_numpy(float))
    if inj.kind == "run_order":
        o = df["order"].to_numpy(float)
        return inj.size * ((o - 1.0) / (n - 1.0) - 0.5)
    if inj.kind == "outlier":
        return inj.size * (df["run"].to_numpy(int) == int(inj.run)).astype(float)
    if inj.kind == "aliased":
        return inj.size * np.prod(df[inj.factors].to_numpy(float), axis=1)
    raise InputError(f"generate: --kind {inj.kind!r}: allowed {', '.join(KINDS)}")


def generate(k: int, kind: str = "none", factor: str | None = None, size: float = 0.0,
             noise: float = 1.0, seed: int = 0, level: float | None = None,
             run: int | None = None, shuffle: bool = True, n_center: int | None = None,
             base: str = "random", extra_axial: tuple[float, ...] = (),
             base_terms: dict[str, float] | None = None) -> tuple[pd.DataFrame, Injected]:
    """Draw phi [deg] on the k-factor CCD: base quadratic + injected effect + N(0, noise^2).

    ``base`` 'random' (:func:`random_quadratic`) or 'paper': the regression coefficients ``base_terms`` (a study's
    printed surface, analysis.stats.paper.PrintedSurface.terms(), in k factors). ``order``
    is a random permutation of 1..n when ``shuffle``, else the standard order.
    Returns the table (run, x1..xk, phi, order) and the :class:`Injected` record.
    """
    if kind not in KINDS:
        raise InputError(f"generate: --kind {kind!r}: allowed {', '.join(KINDS)}")
    if not noise >= 0:
        raise InputError(f"generate: --noise {noise}: must be >= 0 deg")
    rng = np.random.default_rng(seed)
    df = design(k, n_center, tuple(extra_axial))
    n = len(df)
    factors = [f"x{i + 1}" for i in range(k)]
    if base == "paper":
        if not base_terms:
            raise InputError("generate: --base paper needs the paper's printed surface (--study with [paper.surface])")
        extra = [t for t in base_terms if t != "Intercept" and any(f not in factors for f in term_factors(t))]
        if extra:
            raise InputError(f"generate: --base paper: the printed surface's term {extra[0]} is not in k={k} factors")
        coefs = dict(base_terms)
    elif base == "random":
        coefs = random_quadratic(k, rng)
    else:
        raise InputError(f"generate: --base {base!r}: allowed random, paper")
    df["order"] = rng.permutation(n) + 1 if shuffle else np.arange(1, n + 1)
    facs = _factor_list(factor, kind, k) if kind not in ("none", "run_order", "outlier") else []
    if kind == "outlier":
        if run is None:
            run = int(rng.integers(1, n + 1))
        elif not 1 <= int(run) <= n:
            raise InputError(f"generate: --run {run}: allowed 1..{n}")
    if kind == "threshold" and level is None:
        level = 0.0
    inj = Injected(kind, facs, float(size), level if kind == "threshold" else None,
                   int(run) if kind == "outlier" else None)
    terms = [t for t in coefs if t != "Intercept"]
    X = model_matrix(df[factors], terms).to_numpy(float)
    beta = np.array([coefs["Intercept"]] + [coefs[t] for t in terms])
    phi = X @ beta + effect_values(df, inj) + rng.normal(0.0, noise, n)
    out = df[["run"] + factors].copy()
    out["phi"] = np.round(phi, 4)
    out["order"] = df["order"].to_numpy(int)
    return out, inj


def write_generated(out: str, k: int, kind: str = "none", factor: str | None = None, size: float = 0.0,
                    noise: float = 1.0, seed: int = 0, level: float | None = None, run: int | None = None,
                    shuffle: bool = True, n_center: int | None = None, base: str = "random",
                    extra_axial: str = "", study_dir: str | None = None) -> str:
    """``python3 -m analysis generate``: :func:`generate` written as CSV to ``out`` (``extra_axial``: further
    axial distances as text, e.g. '0.5'; ``base`` 'paper': the printed surface of the study ``study_dir``'s
    [paper.surface]); the line that says what was drawn."""
    import os
    try:
        extra = tuple(float(a) for a in extra_axial.split(",") if a.strip())
    except ValueError:
        raise InputError(f"--extra-axial {extra_axial!r}: expected numbers such as 0.5") from None
    terms = None
    if base == "paper":
        if not study_dir:
            raise InputError("generate --base paper: give --study DIR (its [paper.surface] is the base)")
        from analysis.stats.paper import printed_surface
        from analysis.study.definition import load_study
        printed = printed_surface(load_study(study_dir))
        if printed is None:
            raise InputError(f"generate --base paper: {study_dir} has no [paper.surface]")
        terms = printed.terms()
    df, inj = generate(k, kind, factor, size, noise, seed, level, run, shuffle, n_center, base, extra, terms)
    os.makedirs(os.path.dirname(os.path.abspath(out)), exist_ok=True)
    df.to_csv(out, index=False)
    return (f"generate: {len(df)} runs, k={k}, injected {inj.kind} {':'.join(inj.factors)} size {inj.size:g}"
            + (f" level {inj.level:g}" if inj.level is not None else "") + (f" run {inj.run}" if inj.run else "")
            + f", noise {noise:g}; wrote {out}")
