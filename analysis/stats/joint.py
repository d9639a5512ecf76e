"""Joint calibration to several measurements: one surrogate an observable, their joint likelihood over the two
free factors, the identified region, and proposals where that posterior shrinks most.

The loop is :class:`JointCalibrator`, the sequential loop of :mod:`analysis.stats.sequential` with

- **a surrogate per measurement**: the regime surrogate's angle GP for the angle, a GP of the same kernel on the
  turning runs for any other observable (its white-noise term is the fill-to-fill scatter, which stands in for a
  run's own SE when the run gives none), the wall GP as before;
- **the posterior** on a grid of the free plane (the other factors at their fixed coded values): the product over
  measurements of N(value; mu_m(x), sd_m(x)^2 + se_m^2), times P(wall ratio >= wall_min) (a lab's bed turns with
  its drum), normalised; the **identified region** is its 95 % highest-density set; it *identifies one set* when
  that set is one piece no wider than ``identified_extent`` (coded) in either free factor;
- **the mode decision** each round: the same posterior with the surrogates' own uncertainty taken away (their means
  as if exact) says whether the measurements *can* identify one set. If not, the loop traces the family along the
  angle's target set as the angle-only loop does ("family"); if they can, it either explores, placing the batch
  greedily where the expected shrinkage of the posterior's variance is largest among points that turn with margin
  (P >= p_min), or, once the region is identified, replicates its mode until every measurement's standard is met;
- **the standard of each measurement** (analysis.study.measurements.Measurement): the replicated mean within
  max(tol, 2 sqrt(se^2 + se_mean^2)) of the value, the SE of the mean <= se_max, every run unflagged and turning
  at >= wall_min.

Everything here is pure; what runs a proposal is the Evaluator passed in.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from typing import Sequence

import numpy as np

from analysis.errors import InputError
from analysis.stats.sequential import (Calibrator, Evaluation, PointStats, Proposal, SlotState, Space, Standard,
                                       slot_fractions)
from analysis.stats.surrogate import GP, RegimeSurrogate, fit_gp, fit_regime, turning
from analysis.study.measurements import Measurement

GRID = 61                 # grid points a free factor
LEVEL = 0.95              # the identified region's posterior mass
MIN_COMPONENT = 0.01      # a piece of the region holding less posterior mass than this is not counted
MOVE = 0.1                # coded: a replicating point moves to the refitted mode when that is this far away
MET_Z = 3.0               # a measurement no feasible point predicts within this many SDs is met nowhere


@dataclass
class JointEvaluation(Evaluation):
    """An evaluation with every observable it gave: name -> [value, SE] (SE NaN when the run gives none)."""
    obs: dict = field(default_factory=dict)

    def value(self, observable: str) -> tuple[float, float]:
        if observable == "dynamic_angle_deg":
            return self.angle, self.se
        v = self.obs.get(observable) or [math.nan, math.nan]
        return float(v[0]), float(v[1])


# ---- the surrogates -------------------------------------------------------------------------------------------
@dataclass
class JointSurrogate:
    """The regime surrogate and one GP per measurement (label -> GP), each with its fill-to-fill sd."""
    regime: RegimeSurrogate
    gps: dict[str, GP]
    scatter: dict[str, float]
    n_runs: dict[str, int]

    def predict(self, m: Measurement, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return self.gps[m.label].predict(X)

    def describe(self, factors: list[str]) -> dict:
        return {lab: {"n_runs": self.n_runs[lab], "scatter_sd": round(self.scatter[lab], 5),
                      **self.gps[lab].describe(factors)} for lab in self.gps}


def fit_joint(evals: Sequence[JointEvaluation], measurements: Sequence[Measurement], keys: Sequence[str],
              turning_ratio: float, seed: int) -> JointSurrogate:
    """Fit the regime surrogate and a GP for every measurement to the evaluations (all of the calibrated
    condition: a measurement at another preset is fitted to no other data here)."""
    ok = [e for e in evals if math.isfinite(e.wall)]
    X = np.array([e.x for e in ok])
    wall = np.array([e.wall for e in ok])
    regime = fit_regime(X, np.array([e.angle for e in ok]), np.array([e.se for e in ok]), wall, list(keys),
                        turning_ratio, seed)
    turn = turning(wall, turning_ratio)
    gps, scatter, n_runs = {}, {}, {}
    for m in measurements:
        if m.observable == "dynamic_angle_deg":
            gp = regime.angle
            n = regime.n_angle
        else:
            vals = np.array([e.value(m.observable) for e in ok]).reshape(-1, 2)
            keep = turn & np.isfinite(vals[:, 0])
            n = int(keep.sum())
            if n < 3:
                raise InputError(f"surrogate: {n} turning run(s) give {m.observable}: at least 3 are needed")
            own = vals[keep, 1]
            gp = fit_gp(X[keep], vals[keep, 0], own if np.all(np.isfinite(own)) else None, seed)
        gps[m.label], n_runs[m.label] = gp, n
        scatter[m.label] = math.sqrt(gp.white()) * gp.y_scale
    return JointSurrogate(regime, gps, scatter, n_runs)


# ---- the posterior --------------------------------------------------------------------------------------------
@dataclass
class Posterior:
    """The joint posterior on the free plane's grid and what is read off it."""
    axis: np.ndarray              # grid coordinates of a free factor (coded)
    post: np.ndarray              # GRID x GRID, normalised (rows: second free factor, columns: first)
    p_turning: np.ndarray         # GRID x GRID
    region: np.ndarray            # bool GRID x GRID: the LEVEL highest-density set
    extent: tuple[float, float]   # the region's extent in each free factor (coded)
    pieces: int                   # its pieces holding >= MIN_COMPONENT of the mass
    identified: bool
    mode: list[float]             # the feasible mode, (a, b) coded
    z_best: dict[str, float]      # each measurement's smallest |z| over feasible points
    met_nowhere: list[str]        # measurements no feasible point meets within MET_Z

    def summary(self) -> dict:
        return {"identified": self.identified, "extent_coded": [round(v, 3) for v in self.extent],
                "pieces": self.pieces, "mode_coded": [round(v, 4) for v in self.mode],
                "z_best": {k: round(v, 3) for k, v in self.z_best.items()}}


def _grid_points(space: Space, axis: np.ndarray) -> np.ndarray:
    A, B = np.meshgrid(axis, axis)
    return np.array([space.point(a, b) for a, b in zip(A.ravel(), B.ravel())])


def _log_terms(sur: JointSurrogate, ms: Sequence[Measurement], X: np.ndarray, exact: bool
               ) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Sum over measurements of the Gaussian log likelihood at X, and each one's z."""
    total = np.zeros(len(X))
    zs = {}
    for m in ms:
        mu, sd = sur.predict(m, X)
        se = m.se if m.se is not None else m.tol / 2.0
        var = se ** 2 + (0.0 if exact else sd ** 2)
        z = (mu - m.value) / np.sqrt(var)
        zs[m.label] = z
        total += -0.5 * z ** 2 - 0.5 * np.log(var)
    return total, zs


def posterior(sur: JointSurrogate, ms: Sequence[Measurement], space: Space, std: Standard, extent_max: float,
              exact: bool = False, n: int = GRID) -> Posterior:
    """The joint posterior (see the module doc); ``exact``: the surrogates' means taken as exact (what the
    measurements alone could identify)."""
    from scipy import ndimage
    axis = np.linspace(-space.bound, space.bound, n)
    X = _grid_points(space, axis)
    ll, zs = _log_terms(sur, ms, X, exact)
    pt = sur.regime.p_turning(X, std.wall_min)
    lp = ll + np.log(np.maximum(pt, 1e-300))
    post = np.exp(lp - lp.max())
    post /= post.sum()
    order = np.argsort(post)[::-1]
    cum = np.cumsum(post[order])
    region = np.zeros(len(post), bool)
    region[order[:int(np.searchsorted(cum, LEVEL)) + 1]] = True
    step = float(axis[1] - axis[0])
    R = region.reshape(n, n)
    labels, k = ndimage.label(R, structure=np.ones((3, 3)))
    masses = [float(post.reshape(n, n)[labels == i].sum()) for i in range(1, k + 1)]
    pieces = sum(1 for mm in masses if mm >= MIN_COMPONENT)
    cols, rows = np.where(R.T)        # R[row=b, col=a]
    ext = (float(axis[cols].max() - axis[cols].min() + step), float(axis[rows].max() - axis[rows].min() + step))
    feas = pt >= std.p_min
    if feas.any():
        i = int(np.flatnonzero(feas)[np.argmax(post[feas])])
        z_best = {lab: float(np.min(np.abs(z[feas]))) for lab, z in zs.items()}
    else:
        i = int(np.argmax(post))
        z_best = {lab: math.inf for lab in zs}
    mode = [float(X[i][space.keys.index(space.free[0])]), float(X[i][space.keys.index(space.free[1])])]
    # the combined condition: some feasible point must meet every measurement at once
    if feas.any():
        worst = np.max(np.abs(np.array([zs[m.label] for m in ms])), axis=0)
        nowhere = [] if np.min(worst[feas]) <= MET_Z else [lab for lab, v in z_best.items() if v > MET_Z] or \
            ["the measurements together"]
    else:
        nowhere = ["every measurement: no point turns with the drum with margin"]
    identified = pieces == 1 and ext[0] <= extent_max and ext[1] <= extent_max
    return Posterior(axis, post.reshape(n, n), pt.reshape(n, n), R, ext, pieces, identified, mode, z_best, nowhere)


def refine_mode(sur: JointSurrogate, ms: Sequence[Measurement], space: Space, std: Standard,
                start: Sequence[float]) -> list[float]:
    """The posterior's mode refined from a grid point (Nelder-Mead inside the box, kept where it turns with
    margin; the grid point when the refinement leaves that)."""
    from scipy.optimize import minimize
    b = space.bound

    def neg(ab):
        ab = np.clip(ab, -b, b)
        X = space.point(*ab)[None, :]
        ll, _ = _log_terms(sur, ms, X, False)
        return -float(ll[0] + np.log(max(float(sur.regime.p_turning(X, std.wall_min)[0]), 1e-300)))
    res = minimize(neg, np.asarray(start, float), method="Nelder-Mead",
                   options={"xatol": 1e-3, "fatol": 1e-4, "maxiter": 300})
    ab = np.clip(res.x, -b, b)
    if float(sur.regime.p_turning(space.point(*ab)[None, :], std.wall_min)[0]) < std.p_min:
        return [float(v) for v in start]
    return [float(v) for v in ab]


# ---- where the posterior shrinks most -------------------------------------------------------------------------
def shrink_points(sur: JointSurrogate, ms: Sequence[Measurement], space: Space, std: Standard, post: Posterior,
                  k: int, seed: int = 0, n_cand: int = 150, n_ref: int = 300) -> list[tuple[list[float], float]]:
    """``k`` points (coded a, b) chosen greedily where one more run shrinks the posterior most: for each
    measurement, the GP's variance removed at the region's points (weighted by their posterior mass, relative to
    their total variance there) by a run at the candidate; after each pick the GPs' covariances are updated as if
    it had been run. Candidates: the region's points that turn with margin. Each with its score."""
    rng = np.random.default_rng(seed)
    A, B = np.meshgrid(post.axis, post.axis)
    flat = post.region.ravel()
    cand = np.flatnonzero(flat & (post.p_turning.ravel() >= std.p_min))
    if not len(cand):
        return []
    ref = np.flatnonzero(flat)
    if len(cand) > n_cand:
        cand = rng.choice(cand, n_cand, replace=False)
    if len(ref) > n_ref:
        ref = rng.choice(ref, n_ref, replace=False, p=post.post.ravel()[ref] / post.post.ravel()[ref].sum())
    w = post.post.ravel()[ref]
    w = w / w.sum()
    pts = np.column_stack([A.ravel(), B.ravel()])
    Xc = np.array([space.point(*pts[i]) for i in cand])
    Xr = np.array([space.point(*pts[i]) for i in ref])
    X = np.vstack([Xc, Xr])
    nc = len(Xc)
    covs, noise, total = [], [], []
    for m in ms:
        gp = sur.gps[m.label]
        _, cov = gp.model.predict(X, return_cov=True)
        white = gp.white()
        cov = cov - white * np.eye(len(X))                 # latent covariance (normalised units)
        se = (m.se if m.se is not None else m.tol / 2.0) / gp.y_scale
        covs.append(cov)
        noise.append(white)
        total.append(np.diag(cov)[nc:] + se ** 2)
    chosen: list[tuple[list[float], float]] = []
    for _ in range(k):
        score = np.zeros(nc)
        for cov, nz, tot in zip(covs, noise, total):
            cc = np.maximum(np.diag(cov)[:nc], 0.0) + nz
            score += (w[None, :] * cov[:nc, nc:] ** 2 / tot[None, :]).sum(axis=1) / cc
        j = int(np.argmax(score))
        chosen.append(([float(v) for v in pts[cand[j]]], float(score[j])))
        for q, (cov, nz) in enumerate(zip(covs, noise)):
            c = cov[:, j].copy()
            covs[q] = cov - np.outer(c, c) / (max(cov[j, j], 0.0) + nz)
    return chosen


# ---- a point's verdict against every measurement ---------------------------------------------------------------
def measurement_stats(evals: Sequence[JointEvaluation], m: Measurement, scatter: float) -> PointStats:
    """The replicates' statistics of one measurement's observable: the SE of the mean the larger of the spread's
    and the runs' own (a run with no SE of its own counts the surrogate's fill-to-fill ``scatter``)."""
    ok = [e for e in evals if e.ok]
    flagged = any(e.flags for e in evals)
    vals = [(v, s) for v, s in (e.value(m.observable) for e in ok) if math.isfinite(v)]
    n = len(vals)
    if not n:
        return PointStats(0, len(evals), math.nan, math.nan, math.nan, math.nan, math.nan, flagged)
    y = np.array([v for v, _ in vals])
    se_i = np.array([s if math.isfinite(s) else scatter for _, s in vals])
    se_runs = float(math.sqrt(float((se_i ** 2).sum())) / n)
    se_spread = float(np.std(y, ddof=1) / math.sqrt(n)) if n > 1 else math.nan
    se = max(v for v in (se_runs, se_spread) if math.isfinite(v))
    return PointStats(n, len(evals) - len(ok), float(y.mean()), se, se_spread, se_runs,
                      float(min(e.wall for e in ok)), flagged)


def joint_verdict(stats: dict[str, PointStats], ms: Sequence[Measurement], std: Standard) -> str:
    """'confirmed', 'rejected' or 'replicate' of a point against every measurement."""
    first = stats[ms[0].label]
    if first.n_failed or first.flagged or (first.n and first.wall_min < std.wall_min):
        return "rejected"
    if any(not stats[m.label].n for m in ms):
        return "replicate"
    met = all(abs(stats[m.label].mean - m.value) <= m.band(stats[m.label].se) and stats[m.label].se <= m.se_max
              for m in ms)
    if first.n >= std.min_replicates and met:
        return "confirmed"
    if any(abs(stats[m.label].mean - m.value) > m.band(stats[m.label].se) + 2.0 * stats[m.label].se for m in ms) \
            or first.n >= std.max_replicates:
        return "rejected"
    return "replicate"


def replicates_for(stats: dict[str, PointStats], ms: Sequence[Measurement], std: Standard,
                   scatter: dict[str, float], typical_se: dict[str, float] | None = None) -> int:
    """More replicates a point is expected to need for every measurement's SE to reach its se_max (>= 1); a point
    with no run yet counts a run's ``typical_se`` (the median SE runs give of their own), else the scatter."""
    typical_se = typical_se or {}
    need = std.min_replicates
    for m in ms:
        ps = stats[m.label]
        run_se = ps.se_runs * math.sqrt(ps.n) if ps.n else typical_se.get(m.label, scatter.get(m.label, 0.0))
        need = max(need, math.ceil((run_se / m.se_max) ** 2 - 1e-9))
    n = stats[ms[0].label].n
    return max(1, min(need, std.max_replicates) - n)


def _fmt_stats(stats: dict[str, PointStats]) -> str:
    return "; ".join(f"{lab} {ps.mean:.4g} +- {ps.se:.2g}" for lab, ps in stats.items() if ps.n)


# ---- the loop -------------------------------------------------------------------------------------------------
@dataclass
class JointCalibrator(Calibrator):
    """The sequential loop aimed at several measurements (see the module doc)."""
    measurements: tuple[Measurement, ...] = ()
    extent_max: float = 0.8
    mode: str = ""                            # "identify" or "family", decided each round
    joint: JointSurrogate | None = None
    last: dict = field(default_factory=dict)  # the last round's posterior summaries
    stop_detail: str = ""

    def __post_init__(self) -> None:
        if not self.measurements:
            raise InputError("calibrate: no measurement to aim at")
        super().__post_init__()

    def _data_key(self) -> tuple:
        return tuple((e.name, e.ok) for e in self.evals)

    def fit(self):
        """The surrogates of every evaluation so far, refitted only when the evaluations changed (the report and
        the verdicts ask for them several times a round)."""
        key = self._data_key()
        if self.joint is None or getattr(self, "_fitted_on", None) != key:
            self.joint = fit_joint(self.evals, self.measurements, self.space.keys, self.std.turning_ratio, self.seed)
            self._fitted_on = key
            self._post = None
        self.surrogate = self.joint.regime
        return self.surrogate

    def point_stats_all(self, x) -> dict[str, PointStats]:
        ev = self.at(x)
        sc = self.joint.scatter if self.joint else {}
        return {m.label: measurement_stats(ev, m, sc.get(m.label, 0.0)) for m in self.measurements}

    def slot_verdict(self, i: int):
        s = self.slots[i]
        if s.point is None:
            return "empty", None
        if self.joint is None:
            self.fit()
        st = self.point_stats_all(s.point)
        return joint_verdict(st, self.measurements, self.std), st[self.measurements[0].label]

    def typical_se(self) -> dict[str, float]:
        """Each measurement's median own SE over the runs that give one (the angle's: about 0.6 deg a 5-s run)."""
        out = {}
        for m in self.measurements:
            se = [s for s in (e.value(m.observable)[1] for e in self.evals if e.ok) if math.isfinite(s)]
            if se:
                out[m.label] = max(float(np.median(se)), self.joint.scatter.get(m.label, 0.0))
        return out

    def round_extra(self) -> dict:
        return {"mode": self.mode, "posterior": self.last}

    def _set_mode(self, mode: str) -> None:
        if mode == self.mode and self.slots:
            return
        if self.mode and self.mode != mode:
            self.log(f"[calibrate] the measurements {'can' if mode == 'identify' else 'cannot'} identify one set: "
                     f"{'one set, identified' if mode == 'identify' else 'tracing the family'} from here")
        self.mode = mode
        n = 1 if mode == "identify" else self.n_sets
        if len(self.slots) != n or any(s.point is not None for s in self.slots[n:]):
            self.slots = [SlotState(f) for f in slot_fractions(n)]

    def propose(self, batch: int) -> tuple[list[Proposal], np.ndarray]:
        post = self.identified_now()
        exact = posterior(self.joint, self.measurements, self.space, self.std, self.extent_max, exact=True)
        self.last = {"now": post.summary(), "if_exact": exact.summary()}
        self.posterior_now = post
        if post.met_nowhere:
            self.stop_detail = ("no point that turns with the drum meets " + ", ".join(post.met_nowhere) + " (" +
                                "; ".join(f"{m.label} {m.value:g}: nearest |z| {post.z_best[m.label]:.1f}"
                                          for m in self.measurements) + ")")
            self.log(f"[calibrate] {self.stop_detail}")
            return [], np.zeros((0, 2))
        self._set_mode("identify" if exact.identified else "family")
        if self.mode == "family":
            props, arc = super().propose(batch)
            return props, arc
        s = self.slots[0]
        verdict, _ = self.slot_verdict(0)
        wants: list[tuple[list[float], str]] = []
        if post.identified:
            mode = refine_mode(self.joint, self.measurements, self.space, self.std, post.mode)
            x_mode = self.space.point(*mode)
            if verdict in ("empty", "rejected"):
                if s.point is not None:
                    s.history.append({"x": list(map(float, s.point)), "verdict": verdict,
                                      **asdict(self.point_stats_all(s.point)[self.measurements[0].label])})
                tried = [np.asarray(h["x"], float) for h in s.history]
                if any(np.linalg.norm(x_mode - t) <= 0.05 for t in tried):
                    self.stop_detail = "the identified set's mode was tried and rejected; no other point to try"
                    return [], np.zeros((0, 2))
                s.point = [float(v) for v in x_mode]
                st = self.point_stats_all(s.point)
                k = replicates_for(st, self.measurements, self.std, self.joint.scatter, self.typical_se())
                why = ("the identified region's mode" if verdict == "empty"
                       else "the refitted mode: the last point was rejected")
                wants += [(s.point, f"{why}, replicate {r + 1}") for r in range(k)]
            else:
                st = self.point_stats_all(s.point)
                held = all(abs(st[m.label].mean - m.value) <= m.band(st[m.label].se) for m in self.measurements
                           if st[m.label].n)
                moved = float(np.linalg.norm(x_mode - np.asarray(s.point)))
                if not held and moved > MOVE:
                    s.history.append({"x": list(map(float, s.point)), "verdict": "moved",
                                      **asdict(st[self.measurements[0].label])})
                    s.point = [float(v) for v in x_mode]
                    st = self.point_stats_all(s.point)
                    why = f"moved {moved:.2f} coded to the refitted mode"
                else:
                    why = f"its point ({_fmt_stats(st)})"
                k = replicates_for(st, self.measurements, self.std, self.joint.scatter)
                n0 = st[self.measurements[0].label].n
                wants += [(s.point, f"replicate {n0 + r + 1}: {why}") for r in range(k)]
        else:
            for ab, sc in shrink_points(self.joint, self.measurements, self.space, self.std, post, batch, self.seed):
                wants.append(([float(v) for v in self.space.point(*ab)],
                              f"where the posterior shrinks most (score {sc:.3g}; region {post.extent[0]:.2f} x "
                              f"{post.extent[1]:.2f} coded, {post.pieces} piece(s))"))
        proposals = []
        k0 = self.new_count()
        for j, (x, why) in enumerate(wants[:batch]):
            xa = np.asarray(x, float)[None, :]
            p = self.surrogate.predict(xa)
            proposals.append(Proposal(self.name_of(k0 + j + 1), [float(v) for v in x], 0, why, float(p["angle"][0]),
                                      float(p["angle_sd"][0]), float(p["wall"][0]),
                                      float(self.surrogate.p_turning(xa, self.std.wall_min)[0])))
        return proposals, np.zeros((0, 2))

    def identified_now(self) -> Posterior:
        """The posterior of every evaluation so far."""
        self.fit()
        if getattr(self, "_post", None) is None:
            self._post = posterior(self.joint, self.measurements, self.space, self.std, self.extent_max)
        return self._post
