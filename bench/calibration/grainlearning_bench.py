"""make bench-calibration: oracle calls to a CONFIRMED 52.6-deg set, GrainLearning against the
package's sequential loop, on the same analytic oracles, the same box and the same standard.

Runs under the bench-only venv (/work/venv-gl by default, made by bench/calibration/run_bench.sh: Debian's
python3 with --system-site-packages plus PyPI grainlearning, which brings scikit-learn >= 1.6 into the venv only).
The package's own loop is NOT run here: run_bench.sh runs it with Debian's /usr/bin/python3 (Debian's
scikit-learn), ``python3 -m analysis calibrate --oracle ...``, and this script reads its calibration.json files.

GrainLearning (BayesianCalibration, a Python-callback DynamicSystem, IterativeBayesianFilter = SMC +
GaussianMixtureModel resampling):

- parameters: static_friction in [0.018, 0.982], rolling_friction in [0.004, 0.246] (the study's coded box
  -1.607..1.607 in physical units), shear modulus, restitution and interface energy at the design centre, as the
  package's loop has them;
- observables: the angle (target 52.6 deg) AND the wall-layer ratio (target 1.0): the slip regime enters as a
  second observable, not as a penalty, so GrainLearning's likelihood sees it directly; a failed call (NaN) is
  given angle 0 and wall 0 (far from both targets);
- after each GrainLearning iteration its best set (the most probable sample, argmax of the posterior, by default)
  is CONFIRMED under the package's standard (analysis.stats.sequential.point_stats / verdict, study.toml
  [calibration]): replicates through the same oracle with new seeds, one at a time, until the verdict is
  'confirmed' (>= 2 replicates, mean within 0.5 deg, SE of the mean <= 0.4 from the larger of the spread's and the
  runs' own, every wall ratio >= 0.8, no flag) or 'rejected' (off by more than 0.5 + 2 SE, a slip, a flag, a failed
  run, or 6 replicates); the sample's own evaluation in the iteration is its first replicate; every replicate is
  a counted call. On 'rejected', GrainLearning goes on with its next iteration and the next best set is tried,
  until the cap of calls (400).

Usage (from the repository root):
  /work/venv-gl/bin/python bench/calibration/grainlearning_bench.py --ours DIR --out bench/calibration/results.json
      [--oracles drum,drum_curved] [--seeds 1,2,3] [--cap 400]
DIR holds <oracle>/seed<S>/calibration.json from the package's loop.
  .../grainlearning_bench.py --table bench/calibration/results.json     the README's Markdown table
"""
from __future__ import annotations

import argparse
import datetime
import hashlib
import io
import json
import math
import multiprocessing
import os
import platform
import subprocess
import sys
import tempfile
import time
from contextlib import redirect_stdout
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
# the package's source the loop ran from: the checkout, or a `git archive` of LOOP_REV (run_bench.sh)
SRC = Path(os.environ.get("CALIBRATION_BENCH_SRC") or ROOT).resolve()
sys.path.insert(0, str(SRC))

from analysis.runs.calibrate import load_oracle, oracle_evaluation, physical, standard_of  # noqa: E402
from analysis.stats.design import design_from_study  # noqa: E402
from analysis.stats.sequential import Evaluation, point_stats, same_point, verdict  # noqa: E402
from analysis.study.definition import load_study  # noqa: E402
from tests.synthetic import calibration_oracles as oracles  # noqa: E402

STUDY = SRC / "studies/acerola_ccd"
ORACLE_MODULE = "tests.synthetic.calibration_oracles"
TRUTH = {"drum": {"curvature": 0.25, "mu_s0": 0.37}, "drum_curved": {"curvature": 0.12, "mu_s0": 0.42}}

# GrainLearning's settings. "documented" is the primary set-up: the values of GrainLearning's own two-parameter
# tutorial (python_linear_regression_solve.py: 20 samples an iteration, ess_target 0.3, one GMM component,
# Halton initial sampling, slice sampling) with the full covariance its collision tutorial uses; the others are
# its other documented choices, run to show the primary is not a poor pick.
BASE = {"num_samples": 20, "ess_target": 0.3, "max_num_components": 1, "covariance_type": "full",
        "slice_sampling": True, "initial_sampling": "halton", "scale_cov_with_max": False,
        "inv_obs_weight": [1.0, 1.0], "sigma_tol": 1.0e-3, "best": "most_probable"}
VARIANTS = {
    "documented": {},
    "samples_10": {"num_samples": 10},
    "samples_6_dlogd": {"num_samples": int(5 * 2 * math.log(2))},     # the triaxial tutorial's 5 d log d rule: 6
    "gmm_5_tied": {"max_num_components": 5, "covariance_type": "tied"},  # the YADE triaxial tutorial's sampling
    "ess_0.2": {"ess_target": 0.2},
    "posterior_mean": {"best": "posterior_mean"},
    # GrainLearning's Halton start is unscrambled: the same 20 points whatever the seed. A Latin hypercube start
    # (its documented "LH" option, through its own generate_params_qmc with seed = the bench seed) shows how
    # much of the result is where those fixed points happen to fall against the 52.6-deg set.
    "initial_LH": {"initial_sampling": "LH"},
}
PRIMARY = "documented"


def settings_of(variant: str) -> dict:
    return {**BASE, **VARIANTS[variant]}


class Counter:
    """The oracle and its call count; seeds as the package's oracle mode draws them (seed * 100003 + call no.).
    ``joint``: the oracle's answer carries the observables beyond the angle (analysis.stats.joint)."""

    def __init__(self, study, oracle_name: str, seed: int, joint: bool = False):
        self.study, self.seed, self.calls, self.joint = study, seed, 0, joint
        self.oracle = load_oracle(f"{ORACLE_MODULE}:{oracle_name}")
        self.keys = list(study.factor_keys)
        self.centre = [0.0] * len(self.keys)
        self.i_s, self.i_r = self.keys.index("x3"), self.keys.index("x4")
        self.f_s, self.f_r = study.factors[self.i_s], study.factors[self.i_r]

    def box(self) -> list[tuple[float, float]]:
        """(low, high) of the two frictions: the design's axial levels."""
        return [(float(f.levels[0]), float(f.levels[-1])) for f in (self.f_s, self.f_r)]

    def coded_point(self, mu_s: float, mu_r: float) -> list[float]:
        x = list(self.centre)
        x[self.i_s], x[self.i_r] = float(self.f_s.to_coded(mu_s)), float(self.f_r.to_coded(mu_r))
        return x

    def __call__(self, mu_s: float, mu_r: float) -> Evaluation:
        self.calls += 1
        x = self.coded_point(mu_s, mu_r)
        if self.joint:
            return oracle_evaluation(self.study, self.oracle, f"gl{self.calls:03d}", x,
                                     self.seed * 100003 + self.calls, self.calls, joint=True)
        return oracle_evaluation(self.study, self.oracle, f"gl{self.calls:03d}", x, self.seed * 100003 + self.calls)


def simulator(call: Counter, last: list, observe):
    """GrainLearning's simulator callback: ``call`` at each of the iteration's samples, their evaluations kept in
    ``last`` (in sample order), their observables ``observe(evaluation)`` (a tuple, zeros for a failed call) given
    to GrainLearning as (num_obs, 1) arrays."""
    def run_sim(calib):
        last.clear()
        data = []
        for mu_s, mu_r in calib.system.param_data:
            e = call(float(mu_s), float(mu_r))
            last.append(e)
            data.append(np.array([[v] for v in observe(e)]))
        calib.system.set_sim_data(data)
    return run_sim


def bayesian_calibration(cfg: dict, seed: int, box: list, obs_names: list, obs_data: list, sim_name: str,
                         run_sim) -> object:
    """GrainLearning's BayesianCalibration of the two frictions over ``box`` with these observables (each weighted
    1), its settings ``cfg`` (settings_of), ``run_sim`` its one simulator callback; iterations are driven by the
    caller (num_iter unbounded). A non-Halton initial sampling is given ``seed`` (GrainLearning's
    IterativeBayesianFilter.initialize passes none)."""
    from grainlearning import BayesianCalibration

    calibration = BayesianCalibration.from_dict({
        "num_iter": 10 ** 6,                           # driven here: one run_one_iteration at a time
        "callback": run_sim,
        "system": {
            "param_names": ["static_friction", "rolling_friction"],
            "param_min": [box[0][0], box[1][0]], "param_max": [box[0][1], box[1][1]],
            "num_samples": cfg["num_samples"],
            "obs_names": obs_names, "obs_data": obs_data,
            "inv_obs_weight": [1.0] * len(obs_names),
            "sim_name": sim_name, "sigma_tol": cfg["sigma_tol"],
        },
        "inference": {
            "Bayes_filter": {"ess_target": cfg["ess_target"], "scale_cov_with_max": cfg["scale_cov_with_max"]},
            "sampling": {"max_num_components": cfg["max_num_components"], "covariance_type": cfg["covariance_type"],
                         "slice_sampling": cfg["slice_sampling"], "random_state": seed},
            "initial_sampling": cfg["initial_sampling"],
        },
        "save_fig": -1,
    })
    if cfg["initial_sampling"] != "halton":
        from grainlearning.sampling import generate_params_qmc
        ibf = calibration.inference

        def initialize(system):
            system.param_data = generate_params_qmc(system, system.num_samples, cfg["initial_sampling"], seed=seed)
            ibf.param_data_list.append(system.param_data)
        ibf.initialize = initialize
    return calibration


class Iterations:
    """GrainLearning's iterations as both benches drive them: ``best_sets(save)`` runs one iteration at a time while
    another one fits under ``cap`` calls (``save()`` first, for run_isolated) and yields each new best set (mu_s,
    mu_r, its replicates so far, its coded point): the most probable sample, whose own evaluation (``last``, this
    iteration's in sample order) is its first replicate, or the posterior mean (no replicate yet). A set already
    tried is recorded in ``attempts`` as such and not yielded."""

    def __init__(self, calibration, call: Counter, cfg: dict, cap: int, last: list):
        self.calibration, self.call, self.cfg, self.cap, self.last = calibration, call, cfg, cap, last
        self.iteration = 0
        self.gl_own_stop = None
        self.tried: list[list[float]] = []
        self.attempts: list[dict] = []
        self.first = None               # the attempt of the first set meeting the standard
        self.good = None                # ... of the first one meeting it that is also good by the bench's truth

    def record(self, att: dict, good: bool) -> bool:
        """Keep a set's attempt (its verdict in att["verdict"]); True when it is the good confirmed set that ends
        the run."""
        self.attempts.append(att)
        if att["verdict"] == "confirmed":
            self.first = self.first or att
            if good:
                self.good = att
                return True
        return False

    def result(self, t0: float, **own) -> dict:
        """What a bench records of a run so far: calls and iterations to the first set meeting the standard, the
        calls and iterations spent, the attempts, GrainLearning's own stop, and ``own``, the bench's keys; ``t0``:
        its time.perf_counter() at the start."""
        first = self.first
        return {"reached": first is not None, "calls": first["calls_after"] if first else self.call.calls,
                "iterations": first["iteration"] if first else self.iteration, "confirmed": first, **own,
                "calls_spent": self.call.calls, "iterations_done": self.iteration, "attempts": self.attempts,
                "gl_own_stop": self.gl_own_stop, "timed_out": None, "wall_s": round(time.perf_counter() - t0, 2)}

    def saver(self, progress: str | None, result):
        """The ``save`` of best_sets: ``result()`` written to ``progress`` (if given)."""
        def save() -> None:
            if progress:
                Path(progress).write_text(json.dumps(result(), default=float))
        return save

    def replicate(self, mu_s: float, mu_r: float, reps: list, judge) -> str:
        """More replicates of a set (counted calls) while ``judge(reps)`` says 'replicate' and the cap allows; the
        last verdict ('replicate' when the cap stopped it)."""
        v = judge(reps) if reps else "replicate"
        while v == "replicate" and self.call.calls < self.cap:
            reps.append(self.call(mu_s, mu_r))
            v = judge(reps)
        return v

    def best_sets(self, save):
        call, cfg = self.call, self.cfg
        while call.calls + cfg["num_samples"] <= self.cap:
            save()
            with redirect_stdout(io.StringIO()):
                own_stop = self.calibration.run_one_iteration()
            if own_stop:
                self.gl_own_stop = self.gl_own_stop or {"iteration": self.iteration, "calls": call.calls}
                self.calibration.increase_curr_iter()   # run_one_iteration leaves curr_iter alone when it stops
            self.iteration += 1
            system = self.calibration.system
            if cfg["best"] == "posterior_mean":
                mu_s, mu_r = (float(v) for v in system.estimated_params[-1])
                reps = []
            else:
                i = int(np.argmax(self.calibration.inference.posterior))
                mu_s, mu_r = (float(v) for v in system.param_data[i])
                reps = [self.last[i]]
            x = call.coded_point(mu_s, mu_r)
            if any(same_point(x, t) for t in self.tried):
                self.attempts.append({"iteration": self.iteration,
                                      "params": {"static_friction": mu_s, "rolling_friction": mu_r},
                                      "verdict": "already tried", "calls_after": call.calls})
                continue
            self.tried.append(x)
            yield mu_s, mu_r, reps, x


def grainlearning_to_confirmed(study, oracle_name: str, seed: int, variant: str, cap: int,
                               progress: str | None = None) -> dict:
    """GrainLearning to its first confirmed set (see the module doc); ``progress``: a file rewritten with the result
    so far after every iteration (what is left when run_isolated stops a run that hangs)."""
    cfg = settings_of(variant)
    std = standard_of(study)
    call = Counter(study, oracle_name, seed)
    last: list[Evaluation] = []               # this iteration's evaluations, in sample order

    run_sim = simulator(call, last, lambda e: (e.angle, e.wall) if e.ok else (0.0, 0.0))

    calibration = bayesian_calibration(cfg, seed, call.box(), ["angle_deg", "wall_ratio"], [[std.target], [1.0]],
                                       f"bench_{oracle_name}", run_sim)
    it = Iterations(calibration, call, cfg, cap, last)
    t0 = time.perf_counter()

    def result() -> dict:                              # good: a confirmed set true to the oracle
        return it.result(t0, confirmed_is_true=bool(it.first and it.first["true_within_standard"]),
                         calls_to_true_confirmed=it.good["calls_after"] if it.good else None)
    save = it.saver(progress, result)
    for mu_s, mu_r, reps, x in it.best_sets(save):
        v = it.replicate(mu_s, mu_r, reps, lambda r: verdict(point_stats(r), std))
        ps = point_stats(reps)
        p = {"static_friction": mu_s, "rolling_friction": mu_r}
        full = physical(study, x)
        ta = oracles.true_angle(full, TRUTH[oracle_name]["curvature"])
        tw = oracles.true_wall(full, TRUTH[oracle_name]["mu_s0"])
        att = {"iteration": it.iteration, "params": p, "verdict": v, "replicates": len(reps),
               "mean_deg": ps.mean, "se_deg": ps.se, "wall_min": ps.wall_min, "true_angle_deg": ta, "true_wall": tw,
               "true_within_standard": bool(abs(ta - std.target) <= std.tol and tw >= std.wall_min),
               "calls_after": call.calls}
        if it.record(att, att["true_within_standard"]):
            break
    save()
    return result()


def _child(target, args, progress, out):
    Path(out).write_text(json.dumps(target(*args, progress=progress), default=float))


def run_isolated(target, args: tuple, limit_s: float, empty: dict, what: str) -> dict:
    """``target(*args, progress=FILE)`` (a GrainLearning run to a confirmed set) in a child process, stopped after
    ``limit_s`` s: GrainLearning's GMM resampling (regenerate_params: a secant search for how many slice-sampled
    Halton points give num_samples inside the box) can ask for ever more points when the mixture sits against the
    box's edge; no signal stops that compiled loop. A stopped run keeps the calls and attempts of its last finished
    iteration (``empty`` if it finished none) and says why in ``timed_out``; ``what`` names the run in errors."""
    ctx = multiprocessing.get_context("fork")
    with tempfile.TemporaryDirectory() as td:
        prog, out = Path(td) / "progress.json", Path(td) / "result.json"
        p = ctx.Process(target=_child, args=(target, args, str(prog), str(out)))
        p.start()
        p.join(limit_s)
        if p.is_alive():
            p.terminate()
            p.join()
            r = json.loads(prog.read_text()) if prog.exists() else dict(empty)
            r["timed_out"] = (f"stopped after {limit_s:g} s wall in iteration {r['iterations_done'] + 1}'s "
                              f"GrainLearning step (run_one_iteration), {r['calls_spent']} calls spent")
            r["wall_s"] = limit_s
            return r
        if not out.exists():
            raise RuntimeError(f"GrainLearning run {what}: the child died (exit code {p.exitcode})")
        return json.loads(out.read_text())


EMPTY = {"reached": False, "calls": 0, "iterations": 0, "confirmed": None, "confirmed_is_true": False,
         "calls_to_true_confirmed": None, "calls_spent": 0, "iterations_done": 0, "attempts": [], "gl_own_stop": None}


def _angle_run(oracle_name, seed, variant, cap, progress=None):
    return grainlearning_to_confirmed(load_study(str(STUDY)), oracle_name, seed, variant, cap, progress)


# ---- the package's loop: read its calibration.json ----------------------------------------------------------
def ours_summary(study, oracle_name: str, seed: int, path: Path, n_sets: int = 3) -> dict:
    """Calls to the first confirmed set and to three, replayed from the rounds of calibration.json: after round r
    the evaluations are the design's 28 (recomputed: same oracle, same seeds) plus every outcome of rounds 1..r,
    each slot's point is the one round r ran; the first round after which a slot's point meets the standard."""
    res = json.loads(path.read_text())
    std = standard_of(study)
    oracle = load_oracle(f"{ORACLE_MODULE}:{oracle_name}")
    design = design_from_study(study)
    evals = [oracle_evaluation(study, oracle, "d", [float(r[k]) for k in study.factor_keys], seed * 100003 + j + 1)
             for j, (_, r) in enumerate(design.iterrows())]
    n0 = len(evals)
    calls, first, per_round = n0, None, []
    for rnd in res["rounds"]:
        for o in rnd["outcome"]:
            evals.append(Evaluation(o["name"], o["x"], o["angle"], o["se"], o["wall"], o["flags"]))
        calls += len(rnd["proposals"])
        n_conf = 0
        for s in rnd["slots"]:
            if s["point"] is None:
                continue
            reps = [e for e in evals if same_point(e.x, s["point"])]
            n_conf += verdict(point_stats(reps), std) == "confirmed"
        per_round.append({"round": rnd["round"], "calls": calls, "confirmed": n_conf})
        if first is None and n_conf:
            first = {"round": rnd["round"], "calls": calls}
    assert calls == res["oracle_calls"], (calls, res["oracle_calls"])
    done = res["stopped"] == "confirmed" and len(res["confirmed"]) == n_sets
    truth = []
    for c in res["confirmed"]:
        truth.append({"params": {k: c["params"][k] for k in ("static_friction", "rolling_friction")},
                      "mean_deg": c["mean_deg"], "se_deg": c["se_deg"], "wall_ratio": c["wall_ratio"],
                      "calls": c["calls"],
                      "true_angle_deg": oracles.true_angle(c["params"], TRUTH[oracle_name]["curvature"]),
                      "true_wall": oracles.true_wall(c["params"], TRUTH[oracle_name]["mu_s0"])})
        truth[-1]["true_within_standard"] = bool(abs(truth[-1]["true_angle_deg"] - std.target) <= std.tol
                                                 and truth[-1]["true_wall"] >= std.wall_min)
    return {"stopped": res["stopped"], "oracle_calls": res["oracle_calls"], "design_calls": n0,
            "calls_to_first": first["calls"] if first else None, "first_round": first["round"] if first else None,
            "calls_to_three": res["oracle_calls"] if done else None, "n_confirmed": len(res["confirmed"]),
            "all_confirmed_true": all(t["true_within_standard"] for t in truth),
            "confirmed": truth, "per_round": per_round,
            "propose_s_total": round(sum(r.get("propose_s", 0.0) for r in res["rounds"]), 2)}


def machine() -> dict:
    cpu = ""
    try:
        cpu = next(line.split(":", 1)[1].strip() for line in open("/proc/cpuinfo") if line.startswith("model name"))
    except (OSError, StopIteration):
        pass
    return {"host": platform.node(), "cpu": cpu, "cores": os.cpu_count(), "os": platform.platform(),
            "loadavg_at_start": open("/proc/loadavg").read().split()[:3]}


def versions() -> dict:
    import importlib.metadata as md
    import scipy
    import sklearn
    deb = subprocess.run(["/usr/bin/python3", "-c", "import sklearn, numpy, scipy; print(sklearn.__version__, "
                          "numpy.__version__, scipy.__version__)"], capture_output=True, text=True,
                         env={k: v for k, v in os.environ.items() if k not in ("VIRTUAL_ENV", "PYTHONHOME")})
    commit = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--short", "HEAD"], capture_output=True,
                            text=True).stdout.strip()
    d = deb.stdout.split()
    loop_files = ["analysis/stats/sequential.py", "analysis/stats/surrogate.py", "analysis/runs/calibrate.py",
                  "tests/synthetic/calibration_oracles.py"]
    sha = {f: hashlib.sha256((SRC / f).read_bytes()).hexdigest()[:16] for f in loop_files}
    if SRC == ROOT:
        dirty = subprocess.run(["git", "-C", str(ROOT), "status", "--porcelain", "--"] + loop_files,
                               capture_output=True, text=True).stdout.split("\n")
        source = f"the checkout at {commit}" + (f", with uncommitted changes to: "
                                               f"{', '.join(x[3:] for x in dirty if x.strip())}"
                                               if any(x.strip() for x in dirty) else " (clean)")
    else:
        source = os.environ.get("CALIBRATION_BENCH_SRC_DESC", str(SRC))
    return {"grainlearning": md.version("grainlearning"), "python": platform.python_version(),
            "venv_numpy": np.__version__, "venv_scipy": scipy.__version__, "venv_scikit_learn": sklearn.__version__,
            "package_loop_interpreter": "/usr/bin/python3 (Debian)",
            "debian_scikit_learn": d[0] if d else None, "debian_numpy": d[1] if len(d) > 1 else None,
            "debian_scipy": d[2] if len(d) > 2 else None, "package_commit": commit,
            "loop_source": source, "loop_files_sha256_16": sha}


def gl_cell(r: dict, good: str, calls_to_good: str) -> str:
    """A GrainLearning run's cell in a README table: its calls to its first confirmed set, with '*' and the calls to
    the first good one (``calls_to_good``) when that set is not good (``good`` False); 'timeout' where it was
    stopped without one."""
    timeout = ", timeout" if r.get("timed_out") else ""
    if not r["reached"]:
        return f"not reached ({r['calls']}{timeout})"
    if r[good]:
        return f"{r['calls']}"
    to_good = r[calls_to_good]
    return f"{r['calls']}* ({to_good if to_good is not None else 'none' + timeout})"


def markdown_table(res: dict) -> str:
    """The README's table from a results.json: calls per oracle and seed, both tools; '*' marks a confirmed set
    whose true angle is off by more than 0.5 deg (or true wall < 0.8), with the calls to the first true one."""
    variants = list(res["grainlearning"]["settings"])

    def cell(r):
        return gl_cell(r, "confirmed_is_true", "calls_to_true_confirmed")
    one = res.get("package_loop_one_set", {}).get("runs")
    head = ["oracle", "seed", "loop: 1st set", "loop: 3 sets"] + (["loop --sets 1"] if one else []) + [
        f"GL {v}" for v in variants]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * 2 + "---:|" * (len(head) - 2)]
    for name, by_seed in res["package_loop"]["runs"].items():
        for seed, o in by_seed.items():
            row = [name, seed, str(o["calls_to_first"]), str(o["calls_to_three"])
                   + ("" if o["all_confirmed_true"] else "*")]
            if one:
                o1 = one[name][seed]
                row.append(str(o1["calls_to_first"]) + ("" if o1["all_confirmed_true"] else "*"))
            row += [cell(res["grainlearning"]["runs"][v][name][seed]) for v in variants]
            lines.append("| " + " | ".join(row) + " |")
        med = [float(np.median([o[k] for o in by_seed.values()])) for k in ("calls_to_first", "calls_to_three")]
        row = [f"**{name} median**", "", f"{med[0]:g}", f"{med[1]:g}"]
        if one:
            row.append(f"{float(np.median([o['calls_to_first'] for o in one[name].values()])):g}")
        for v in variants:
            rs = list(res["grainlearning"]["runs"][v][name].values())
            m = np.median([r["calls"] if r["reached"] else math.inf for r in rs])
            nf = sum(r["reached"] and not r["confirmed_is_true"] for r in rs)
            row.append(f"{m:g}" + (f" ({nf} false)" if nf else ""))
        lines.append("| " + " | ".join(row) + " |")
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    if argv is None and sys.argv[1:2] == ["--table"]:
        print(markdown_table(json.loads(Path(sys.argv[2]).read_text())), end="")
        return 0
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--ours", required=True, help="folder of the package loop's <oracle>/seed<S>/calibration.json")
    ap.add_argument("--ours-one", default=None, help="the same for the loop run as a one-target calibration "
                    "(--sets 1)")
    ap.add_argument("--out", required=True)
    ap.add_argument("--oracles", default="drum,drum_curved")
    ap.add_argument("--seeds", default="1,2,3")
    ap.add_argument("--cap", type=int, default=400)
    ap.add_argument("--time-limit", type=float, default=120.0,
                    help="wall seconds for one GrainLearning run (a normal one takes 1-5 s here)")
    ap.add_argument("--variants", default=",".join(VARIANTS))
    ap.add_argument("--ours-budget", type=int, default=40)
    ap.add_argument("--ours-batch", type=int, default=2)
    a = ap.parse_args(argv)
    study = load_study(str(STUDY))
    std = standard_of(study)
    names, seeds = a.oracles.split(","), [int(s) for s in a.seeds.split(",")]
    variants = a.variants.split(",")
    mach, vers = machine(), versions()
    t0 = time.time()
    ours, ours1, gl = {}, {}, {v: {} for v in variants}
    for name in names:
        ours[name], ours1[name] = {}, {}
        for v in variants:
            gl[v][name] = {}
        for seed in seeds:
            ours[name][str(seed)] = ours_summary(study, name, seed, Path(a.ours) / name / f"seed{seed}" /
                                                 "calibration.json")
            if a.ours_one:
                ours1[name][str(seed)] = ours_summary(study, name, seed, Path(a.ours_one) / name / f"seed{seed}" /
                                                      "calibration.json", n_sets=1)
            for v in variants:
                r = run_isolated(_angle_run, (name, seed, v, a.cap), a.time_limit, EMPTY, f"{name} seed {seed} {v}")
                gl[v][name][str(seed)] = r
                print(f"[bench] {name} seed {seed} GrainLearning {v}: "
                      + (f"confirmed after {r['calls']} calls ({r['iterations']} iterations), true to the oracle: "
                         f"{r['confirmed_is_true']}; first true confirmed set after {r['calls_to_true_confirmed']}"
                         if r["reached"] else f"not reached in {r['calls']} calls")
                      + (f" [{r['timed_out']}]" if r["timed_out"] else ""), flush=True)
            o = ours[name][str(seed)]
            print(f"[bench] {name} seed {seed} package loop: first confirmed after {o['calls_to_first']} calls, "
                  f"three after {o['calls_to_three']}"
                  + (f"; as a one-target calibration: {ours1[name][str(seed)]['calls_to_first']}" if a.ours_one
                     else ""), flush=True)
    table = []
    for name in names:
        for seed in seeds:
            o = ours[name][str(seed)]
            row = {"oracle": name, "seed": seed, "ours_calls_to_first": o["calls_to_first"],
                   "ours_calls_to_three": o["calls_to_three"], "ours_all_true": o["all_confirmed_true"]}
            if a.ours_one:
                o1 = ours1[name][str(seed)]
                row["ours_one_set_calls"] = o1["calls_to_first"]
                row["ours_one_set_true"] = o1["all_confirmed_true"]
            for v in variants:
                r = gl[v][name][str(seed)]
                row[f"grainlearning_{v}"] = r["calls"] if r["reached"] else f"not reached ({r['calls']})"
                row[f"grainlearning_{v}_true"] = r["confirmed_is_true"]
                row[f"grainlearning_{v}_to_true"] = r["calls_to_true_confirmed"]
            table.append(row)
    out = {
        "what": "oracle calls to a confirmed 52.6-deg set: GrainLearning (one set) against the package's "
                "sequential loop (first set, three sets), issue 24 item 6",
        "date": datetime.datetime.now().astimezone().isoformat(timespec="seconds"),
        "wall_s": round(time.time() - t0, 1), "machine": mach, "versions": vers,
        "oracles": {n: f"{ORACLE_MODULE}:{n}" for n in names}, "truth": {n: TRUTH[n] for n in names},
        "seeds": seeds, "cap_calls": a.cap, "time_limit_s_per_grainlearning_run": a.time_limit,
        "box": {"static_friction": [0.018, 0.982], "rolling_friction": [0.004, 0.246],
                "fixed_at_centre": {k: v for k, v in physical(study, [0.0] * 5).items()
                                    if k not in ("static_friction", "rolling_friction")}},
        "standard": {"target_deg": std.target, "tol_deg": std.tol, "se_max_deg": std.se_max,
                     "wall_min": std.wall_min, "min_replicates": std.min_replicates,
                     "max_replicates": std.max_replicates, "no_flags": True,
                     "se": "max(SE from the replicates' spread, sqrt(sum run SE^2)/n)"},
        "package_loop": {"command": "/usr/bin/python3 -m analysis calibrate --study studies/acerola_ccd --oracle "
                                    f"{ORACLE_MODULE}:<oracle> --out <dir> --budget {a.ours_budget} "
                                    f"--batch {a.ours_batch} --seed <seed>",
                         "note": "calls include the study's 28-run design evaluated through the oracle; calls to "
                                 "the first confirmed set = 28 + the proposals of rounds 1..r, r the first round "
                                 "after which a slot's point met the standard",
                         "runs": ours},
        **({"package_loop_one_set": {
            "command": "the same with --sets 1 (a one-target calibration: one slot, at the middle of the feasible "
                       "arc; the same standard)", "runs": ours1}} if a.ours_one else {}),
        "grainlearning": {"primary": PRIMARY, "settings": {v: settings_of(v) for v in variants},
                          "set_up": "BayesianCalibration.from_dict, DynamicSystem with a Python callback calling "
                                    "the oracle; obs_names [angle_deg, wall_ratio], obs_data [[52.6], [1.0]] (the "
                                    "slip regime as a second observable); param ranges the box; the best set each "
                                    "iteration = argmax of the posterior (get_most_prob_params) or, for "
                                    "'posterior_mean', the posterior mean (estimated_params); confirmed with "
                                    "replicates (new seeds, counted) under the package's standard; rejected -> "
                                    "next iteration; cap on calls",
                          "runs": gl},
        "table": table,
    }
    Path(a.out).write_text(json.dumps(out, indent=1, default=float) + "\n")
    print(f"[bench] wrote {a.out}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
