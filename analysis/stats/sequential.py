"""Sequential, regime-aware calibration: propose runs on the predicted target set where the bed turns with margin,
replicate the promising ones, stop when a family of sets meets the confirmation standard.

The loop is one class, :class:`Calibrator`; what evaluates a proposal is passed in (an ``Evaluator``: an analytic
oracle for the tests and the benchmark, YADE through the one launcher in ``analysis.runs.calibrate``). Everything
here is pure: the state is the list of evaluations and the ledger of rounds, both plain data.

One round:

1. fit the regime surrogate (:mod:`analysis.stats.surrogate`) to every finished evaluation;
2. trace the predicted target contour in the plane of the two free factors (the others at the design centre) and
   keep the part where P(wall ratio >= ``wall_min``) >= ``p_min``: the *feasible arc*;
3. ``n_sets`` slots sit at fixed fractions of that arc (its two ends, inset, and its middle). A slot's point is
   *confirmed* when its replicates meet the standard (mean within ``tol`` of the target, SE of the mean <= ``se_max``
   judged by the larger of the spread's and the runs' own, no flag, every wall ratio >= ``wall_min``); *rejected*
   (a new point is taken on the refitted arc) when a replicate slips or is flagged or fails, or the mean is off the
   target by more than ``tol`` + 2 SE; otherwise it gets another replicate, where it is if its runs' mean is
   within ``tol`` of the target, else (the refitted surrogate putting it more than ``move_tol`` off, or, after a
   single run, the slot's place on the refitted arc having moved) at a new point;
4. the batch: one run for each slot that needs one, spare places to the replicates of the slots nearest done.

It stops when every slot is confirmed ("confirmed") or the budget of new evaluations is spent ("budget"), or when
the feasible arc is empty ("no feasible set").
"""
from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass, field
from typing import Callable, Protocol, Sequence

import numpy as np

from analysis.errors import InputError
from analysis.stats.surrogate import RegimeSurrogate, fit_regime

MIN_MOVE = 0.02           # coded distance: a smaller move of a replicating point is not worth its replicates
FOLLOW_ARC = 0.15          # coded distance: a point with one run follows its slot's place on the refitted arc
SAME_POINT = 1e-6          # coded distance below which two evaluations are replicates of one point


@dataclass(frozen=True)
class Standard:
    """The confirmation standard and the proposal's regime margin."""
    target: float                  # deg
    tol: float = 0.5               # |mean - target| <= tol
    se_max: float = 0.4            # SE of the mean <= se_max
    wall_min: float = 0.8          # every replicate's wall ratio >= wall_min
    p_min: float = 0.95            # proposals only where P(wall ratio >= wall_min) >= p_min
    min_replicates: int = 2        # a spread needs two
    max_replicates: int = 6        # then the point is given up
    turning_ratio: float = 0.5     # the angle surrogate's data: wall ratio >= this (the slip flag's threshold)
    move_tol: float = 0.25         # a point still replicating moves when the refitted surrogate puts it this far off


@dataclass(frozen=True)
class Space:
    """The coded factor space: all factor keys, the two free ones, the coded box half-width, fixed coded values."""
    keys: tuple[str, ...]
    free: tuple[str, str]
    bound: float
    fixed: dict = field(default_factory=dict)      # key -> coded value for the non-free factors (default 0)

    def point(self, a: float, b: float) -> np.ndarray:
        x = np.array([float(self.fixed.get(k, 0.0)) for k in self.keys])
        x[self.keys.index(self.free[0])] = a
        x[self.keys.index(self.free[1])] = b
        return x


@dataclass
class Evaluation:
    """One run (or oracle call) at coded point ``x``; angle, se, wall NaN when it failed."""
    name: str
    x: list[float]
    angle: float
    se: float
    wall: float
    flags: list[str]
    slot: int | None = None        # the family slot that asked for it (None: initial data)
    round: int = 0

    @property
    def ok(self) -> bool:
        return all(math.isfinite(v) for v in (self.angle, self.se, self.wall))


@dataclass
class Proposal:
    name: str
    x: list[float]
    slot: int
    why: str
    pred: float
    pred_sd: float
    wall_pred: float
    p_turning: float


class Evaluator(Protocol):
    def __call__(self, proposals: Sequence[Proposal], round_no: int) -> list[Evaluation]: ...


# ---- the family's arc ---------------------------------------------------------------------------------------
def contour_lines(sur: RegimeSurrogate, space: Space, target: float, n: int = 121) -> list[np.ndarray]:
    """Polylines (m x 2, free-factor coded coordinates) where the predicted angle equals ``target``."""
    import contourpy
    g = np.linspace(-space.bound, space.bound, n)
    A, B = np.meshgrid(g, g)
    X = np.array([space.point(a, b) for a, b in zip(A.ravel(), B.ravel())])
    Z = sur.predict(X)["angle"].reshape(A.shape)
    lines = contourpy.contour_generator(A, B, Z).lines(float(target))
    return [np.asarray(seg, float) for seg in lines if len(seg) >= 2]


def _resample(seg: np.ndarray, step: float) -> np.ndarray:
    d = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(seg, axis=0), axis=1))]
    if d[-1] <= 0:
        return seg[:1]
    s = np.linspace(0.0, d[-1], max(2, int(math.ceil(d[-1] / step)) + 1))
    return np.column_stack([np.interp(s, d, seg[:, 0]), np.interp(s, d, seg[:, 1])])


def feasible_arc(sur: RegimeSurrogate, space: Space, std: Standard, step: float = 0.02) -> np.ndarray:
    """The longest stretch of the predicted target contour where P(wall >= wall_min) >= p_min, as points (m x 2)
    ordered by the first free factor rising; empty (0 x 2) when there is none."""
    best = np.zeros((0, 2))
    for seg in contour_lines(sur, space, std.target):
        pts = _resample(seg, step)
        X = np.array([space.point(a, b) for a, b in pts])
        ok = sur.p_turning(X, std.wall_min) >= std.p_min
        # split into runs of feasible points
        edges = np.flatnonzero(np.diff(np.r_[0, ok.astype(int), 0]))
        for i0, i1 in zip(edges[::2], edges[1::2]):
            part = pts[i0:i1]
            if _length(part) > _length(best) or (len(best) == 0 and len(part)):
                best = part
    if len(best) > 1 and best[0, 0] > best[-1, 0]:
        best = best[::-1]
    return best


def _length(pts: np.ndarray) -> float:
    return float(np.linalg.norm(np.diff(pts, axis=0), axis=1).sum()) if len(pts) > 1 else 0.0


def slot_fractions(n_sets: int, inset: float = 0.05) -> list[float]:
    """Positions of the slots along the arc: both ends (inset by ``inset`` of its length) and evenly between."""
    if n_sets == 1:
        return [0.5]
    return [inset + (1.0 - 2.0 * inset) * i / (n_sets - 1) for i in range(n_sets)]


def at_fraction(arc: np.ndarray, f: float) -> np.ndarray:
    """The point at fraction ``f`` of the arc's length."""
    if len(arc) == 1:
        return arc[0]
    d = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(arc, axis=0), axis=1))]
    s = f * d[-1]
    return np.array([np.interp(s, d, arc[:, 0]), np.interp(s, d, arc[:, 1])])


# ---- a slot's verdict -----------------------------------------------------------------------------------------
@dataclass
class PointStats:
    """The replicates of one point: n, mean, SE of the mean (the larger of spread's and runs'), min wall, flags."""
    n: int
    n_failed: int
    mean: float
    se: float
    se_spread: float
    se_runs: float
    wall_min: float
    flagged: bool


def point_stats(evals: Sequence[Evaluation]) -> PointStats:
    ok = [e for e in evals if e.ok]
    n = len(ok)
    if not n:
        return PointStats(0, len(evals), math.nan, math.nan, math.nan, math.nan, math.nan,
                          any(e.flags for e in evals))
    phi = np.array([e.angle for e in ok])
    se_runs = float(math.sqrt(sum(e.se ** 2 for e in ok)) / n)
    se_spread = float(np.std(phi, ddof=1) / math.sqrt(n)) if n > 1 else math.nan
    se = max(v for v in (se_runs, se_spread) if math.isfinite(v))
    return PointStats(n, len(evals) - n, float(phi.mean()), se, se_spread, se_runs,
                      float(min(e.wall for e in ok)), any(e.flags for e in evals))


def verdict(ps: PointStats, std: Standard) -> str:
    """'confirmed', 'rejected' or 'replicate' for a point's replicates (see the module doc)."""
    if ps.n_failed or ps.flagged or (ps.n and ps.wall_min < std.wall_min):
        return "rejected"
    if not ps.n:
        return "replicate"
    off = abs(ps.mean - std.target)
    if ps.n >= std.min_replicates and off <= std.tol and ps.se <= std.se_max:
        return "confirmed"
    if off > std.tol + 2.0 * ps.se or ps.n >= std.max_replicates:
        return "rejected"
    return "replicate"


def replicates_needed(ps: PointStats, std: Standard) -> int:
    """More replicates a 'replicate' point is expected to need for its SE to reach ``se_max`` (>= 1)."""
    if not ps.n:
        return 1
    run_se = ps.se_runs * math.sqrt(ps.n)          # one run's SE, from those measured
    n_need = max(std.min_replicates, math.ceil((run_se / std.se_max) ** 2 - 1e-9))
    return max(1, n_need - ps.n)


# ---- the loop ---------------------------------------------------------------------------------------------------
@dataclass
class SlotState:
    fraction: float
    point: list[float] | None = None          # coded x of the slot's current point
    history: list[dict] = field(default_factory=list)   # each point tried: x, verdict, stats


def same_point(a: Sequence[float], b: Sequence[float]) -> bool:
    return float(np.linalg.norm(np.asarray(a, float) - np.asarray(b, float))) < SAME_POINT


@dataclass
class Calibrator:
    """Owns the loop: the evaluations, the slots, the rounds; ``evaluate`` is where runs come from."""
    space: Space
    std: Standard
    n_sets: int
    evaluate: Evaluator
    name_of: Callable[[int], str]             # k-th new evaluation (1-based) -> its name
    seed: int = 0
    evals: list[Evaluation] = field(default_factory=list)
    slots: list[SlotState] = field(default_factory=list)
    rounds: list[dict] = field(default_factory=list)
    log: Callable[[str], None] = print
    on_change: Callable[["Calibrator"], None] | None = None     # called when a round is proposed and when measured
    surrogate: RegimeSurrogate | None = None

    def __post_init__(self) -> None:
        if not self.slots:
            self.slots = [SlotState(f) for f in slot_fractions(self.n_sets)]

    # the data
    def fit(self) -> RegimeSurrogate:
        ok = [e for e in self.evals if math.isfinite(e.wall)]
        X = np.array([e.x for e in ok])
        self.surrogate = fit_regime(X, np.array([e.angle for e in ok]), np.array([e.se for e in ok]),
                                    np.array([e.wall for e in ok]), list(self.space.keys), self.std.turning_ratio,
                                    self.seed)
        return self.surrogate

    def at(self, x: Sequence[float]) -> list[Evaluation]:
        return [e for e in self.evals if same_point(e.x, x)]

    def new_count(self) -> int:
        """New evaluations asked for so far (every round's proposals, failed ones included): the budget spent."""
        return sum(len(r["proposals"]) for r in self.rounds)

    def slot_verdict(self, i: int) -> tuple[str, PointStats | None]:
        s = self.slots[i]
        if s.point is None:
            return "empty", None
        ps = point_stats(self.at(s.point))
        return verdict(ps, self.std), ps

    def confirmed(self) -> list[int]:
        return [i for i in range(len(self.slots)) if self.slot_verdict(i)[0] == "confirmed"]

    # one round
    def _new_point(self, i: int, arc: np.ndarray) -> np.ndarray | None:
        """Slot i's point on the current arc, away from the points it gave up (0.05 coded)."""
        tried = [np.asarray(h["x"], float) for h in self.slots[i].history]
        for df in (0.0, 0.05, -0.05, 0.1, -0.1, 0.15, -0.15):
            f = min(1.0, max(0.0, self.slots[i].fraction + df))
            ab = at_fraction(arc, f)
            x = self.space.point(*ab)
            if all(np.linalg.norm(x - t) > 0.05 for t in tried):
                return x
        return None

    def propose(self, batch: int) -> tuple[list[Proposal], np.ndarray]:
        sur = self.fit()
        arc = feasible_arc(sur, self.space, self.std)
        wants: list[tuple[float, int, str]] = []         # (priority, slot, why)
        for i, s in enumerate(self.slots):
            v, ps = self.slot_verdict(i)
            if v == "confirmed":
                continue
            if v in ("empty", "rejected"):
                if s.point is not None:
                    s.history.append({"x": list(map(float, s.point)), "verdict": v, **asdict(ps)})
                s.point = None
                if len(arc) == 0:
                    continue
                x = self._new_point(i, arc)
                if x is None:
                    continue
                s.point = [float(v) for v in x]
                wants.append((0.0, i, "new point on the predicted target set" if v == "empty"
                              else f"new point: the last one was {v} ({_why_rejected(ps, self.std)})"))
            else:
                m = float(sur.predict(np.asarray(s.point, float)[None, :])["angle"][0])
                x = self._new_point(i, arc) if len(arc) else None
                moved = 0.0 if x is None else float(np.linalg.norm(x - np.asarray(s.point)))
                off = abs(m - self.std.target) > self.std.move_tol and moved > MIN_MOVE
                follow = ps.n <= 1 and moved > FOLLOW_ARC        # one run so far: it was exploration, follow the arc
                # a point whose own runs already stand within tol of the target is replicated where it is: moving
                # it for a surrogate's 0.25 deg, or because the arc's ends moved, spends its runs on noise
                held = ps.n >= 1 and abs(ps.mean - self.std.target) <= self.std.tol
                if (off or follow) and not held:
                    if ps.n:
                        s.history.append({"x": list(map(float, s.point)), "verdict": "moved", **asdict(ps)})
                    why = ("new point on the predicted target set (the last was never run)" if not ps.n else
                           f"moved: the refitted surrogate puts its point at {m:.2f} deg (measured {ps.mean:.2f} over "
                           f"{ps.n})" if off else f"moved {moved:.2f} coded along the refitted arc (one run so far: "
                           f"{ps.mean:.2f})")
                    s.point = [float(v) for v in x]
                    wants.append((0.0, i, why))
                    continue
                need = replicates_needed(ps, self.std)
                for r in range(need):
                    wants.append((1.0 + r, i, f"replicate {ps.n + r + 1} of its point (mean {ps.mean:.2f}, "
                                              f"SE {ps.se:.2f} over {ps.n})"))
        wants.sort(key=lambda t: (t[0], t[1]))
        proposals = []
        k0 = self.new_count()
        for j, (_, i, why) in enumerate(wants[:batch]):
            x = np.asarray(self.slots[i].point, float)
            p = sur.predict(x[None, :])
            proposals.append(Proposal(self.name_of(k0 + j + 1), [float(v) for v in x], i, why,
                                      float(p["angle"][0]), float(p["angle_sd"][0]), float(p["wall"][0]),
                                      float(sur.p_turning(x[None, :], self.std.wall_min)[0])))
        return proposals, arc

    def run(self, budget: int, batch: int, resume: Sequence[Proposal] = ()) -> str:
        """Rounds until the standard is met for every slot ('confirmed'), the budget of new evaluations is spent
        ('budget') or no proposal can be made ('no feasible set'). ``resume``: the last round's proposals that were
        never measured (an interrupted run): measured first, with no new proposal."""
        if batch < 1 or budget < 0:
            raise InputError(f"calibrate: --batch {batch} must be >= 1 and --budget {budget} >= 0")
        if resume:
            self._measure(list(resume), self.rounds[-1]["round"], budget)
        while True:
            if len(self.confirmed()) == len(self.slots):
                return "confirmed"
            room = budget - self.new_count()
            if room <= 0:
                return "budget"
            t0 = time.perf_counter()
            proposals, arc = self.propose(min(batch, room))
            propose_s = time.perf_counter() - t0
            if not proposals:
                return "no feasible set"
            rno = len(self.rounds) + 1
            self.rounds.append({"round": rno, "propose_s": round(propose_s, 3), **self.round_extra(),
                                "surrogate": self.surrogate.describe(),
                                "arc": [[round(float(a), 4), round(float(b), 4)] for a, b in arc[::5]],
                                "slots": [dict(fraction=s.fraction, point=s.point) for s in self.slots],
                                "proposals": [asdict(p) for p in proposals], "outcome": []})
            self.log(f"[calibrate] round {rno}: {len(proposals)} run(s): " + "; ".join(
                f"{p.name} slot {p.slot + 1} ({p.why}) predicted {p.pred:.2f} +- {p.pred_sd:.2f} deg, "
                f"wall {p.wall_pred:.2f}, P(wall >= {self.std.wall_min:g}) {p.p_turning:.2f}" for p in proposals))
            if self.on_change:
                self.on_change(self)
            self._measure(proposals, rno, budget)

    def round_extra(self) -> dict:
        """What a round's ledger entry holds beyond the base loop's (a subclass's own state)."""
        return {}

    def _measure(self, proposals: list[Proposal], rno: int, budget: int) -> None:
        got = self.evaluate(proposals, rno)
        for p, e in zip(proposals, got):
            e.slot, e.round = p.slot, rno
        self.evals.extend(got)
        self.rounds[-1]["outcome"] = self.rounds[-1].get("outcome", []) + [asdict(e) for e in got]
        done = self.confirmed()
        self.log(f"[calibrate] round {rno} measured: " + "; ".join(
            f"{e.name} {e.angle:.2f} +- {e.se:.2f} deg, wall {e.wall:.2f}" + (f" ({'; '.join(e.flags)})" if e.flags else "")
            for e in got) + f". Confirmed sets: {len(done)} of {len(self.slots)}; new evaluations "
            f"{self.new_count()} of {budget}")
        if self.on_change:
            self.on_change(self)


def _why_rejected(ps: PointStats | None, std: Standard) -> str:
    if ps is None:
        return "none"
    if ps.n_failed:
        return f"{ps.n_failed} run(s) failed"
    if ps.flagged:
        return "flagged"
    if ps.n and ps.wall_min < std.wall_min:
        return f"wall ratio {ps.wall_min:.2f} < {std.wall_min:g}"
    return f"mean {ps.mean:.2f} over {ps.n}, SE {ps.se:.2f}"
