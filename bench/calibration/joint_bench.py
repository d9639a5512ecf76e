"""make bench-calibration-joint: oracle calls to ONE confirmed set meeting two measurements at
once (the dynamic angle and the flowing-layer depth), the package's joint loop against GrainLearning, on the
analytic oracles ``drum_depth`` (the depth identifies mu_s, mu_r with the angle) and ``drum_flat_depth`` (a depth
that carries no information: the loop must say ``identified: false``), the same box and the same standard.

The measured values are a twin experiment: the noise-free ``true_angle`` and ``true_depth`` of a known truth (see
TRUTHS; the other factors at the design centre), with SE 0.3 deg and 0.035 d_p, written as
``[[experiment.measurement]]`` entries into a copy of studies/acerola_ccd/study.toml (its ``dynamic_angle_deg``
shorthand removed). The standard is the package's joint one (analysis.stats.joint.measurement_stats /
joint_verdict): each measurement's replicated mean within max(tol, 2 sqrt(se^2 + se_mean^2)) of its value, the SE
of the mean <= se_max (angle: tol 0.5, se_max 0.4; depth: tol 2 se = 0.07, se_max se = 0.035), at least 2
replicates, every replicate unflagged and turning at wall ratio >= 0.8.

Subcommands, each under the interpreter it needs (run_bench_joint.sh drives them):

- ``study --oracle O --truth T --out DIR`` (Debian python3): the twin study of truth T for oracle O;
- ``ours --work W --out F`` (Debian python3, whose scikit-learn the loop fits with): replays each of the loop's
  calibration.json (W/ours/<oracle>/<truth>/seed<S>/) round by round: calls to its first confirmed set, whether it
  says ``identified``, the coded distance of its confirmed set from the truth;
- ``gl --ours-summary F --out results_joint.json`` (the bench venv with GrainLearning): GrainLearning to its first
  set meeting the same standard, and the whole record;
- ``--table results_joint.json``: the README's Markdown tables.
"""
from __future__ import annotations

import argparse
import datetime
import hashlib
import json
import math
import os
import shutil
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
# the package's source the loop ran from: the checkout, or a `git archive` of LOOP_REV (run_bench_joint.sh)
SRC = Path(os.environ.get("CALIBRATION_BENCH_SRC") or ROOT).resolve()
sys.path.insert(0, str(SRC))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from analysis.runs.calibrate import load_oracle, oracle_evaluation, physical, standard_of  # noqa: E402
from analysis.stats.design import design_from_study  # noqa: E402
from analysis.stats.joint import JointEvaluation, joint_verdict, measurement_stats  # noqa: E402
from analysis.stats.sequential import same_point  # noqa: E402
from analysis.study.definition import load_study  # noqa: E402
from analysis.study.measurements import measurements_of  # noqa: E402
from tests.synthetic import calibration_oracles as oracles  # noqa: E402

BASE_STUDY = SRC / "studies/acerola_ccd"
ORACLE_MODULE = "tests.synthetic.calibration_oracles"
FREE = ("x3", "x4")
# twin-experiment truths (static_friction, rolling_friction), along the turning part of the box; the other factors
# at the design centre. PRIMARY is the brief's example; the others move along mu_s 0.45..0.9 and vary mu_r.
TRUTHS = {"t060_008": (0.60, 0.08), "t045_010": (0.45, 0.10), "t075_006": (0.75, 0.06), "t090_008": (0.90, 0.08)}
PRIMARY = "t060_008"
ANGLE_SE, DEPTH_SE = 0.3, 0.035
DEPTH = "flowing_layer_depth_dp"
FLAT_DEPTH = 3.7          # drum_flat_depth's constant depth (calibration_oracles._with_depth's argument)
IDENTIFIED_WITHIN = 0.2   # coded: the target distance of the identified set from the truth
CENTRE = {"shear_modulus": 6.0e6, "restitution": 0.5, "interface_energy": 0.06}


def truth_params(label: str) -> dict:
    mu_s, mu_r = TRUTHS[label]
    return {**CENTRE, "static_friction": mu_s, "rolling_friction": mu_r}


def measured_values(oracle_name: str, label: str) -> dict:
    """The twin experiment's measured values: the truth's noise-free angle and depth (drum_flat_depth: its
    constant depth, which every point gives)."""
    p = truth_params(label)
    return {"dynamic_angle_deg": oracles.true_angle(p),
            DEPTH: FLAT_DEPTH if oracle_name == "drum_flat_depth" else oracles.true_depth(p)}


def make_study(oracle_name: str, label: str, out: Path) -> Path:
    """A copy of the acerola study aimed at the two measurements of truth ``label`` (its design, factors,
    [calibration] and presets unchanged; the angle shorthand removed)."""
    out.mkdir(parents=True, exist_ok=True)
    for f in ("table2.csv", "clump_template.json"):
        shutil.copy(BASE_STUDY / f, out / f)
    lines = [ln for ln in (BASE_STUDY / "study.toml").read_text().splitlines()
             if not ln.startswith("dynamic_angle_deg = 52.6")]
    v = measured_values(oracle_name, label)
    lines += ["", f"# twin experiment ({oracle_name}, truth {label}: mu_s, mu_r = {TRUTHS[label]}, the rest at the "
              "centre): bench/calibration/joint_bench.py",
              "[[experiment.measurement]]", 'observable = "dynamic_angle_deg"', f"value = {v['dynamic_angle_deg']!r}",
              f"se = {ANGLE_SE!r}",
              "[[experiment.measurement]]", f'observable = "{DEPTH}"', f"value = {v[DEPTH]!r}", f"se = {DEPTH_SE!r}"]
    (out / "study.toml").write_text("\n".join(lines) + "\n")
    return out


def ordered_measurements(study) -> tuple:
    """The study's measurements, the angle first (as analysis.runs.calibrate.make_calibrator orders them: the
    joint verdict reads the regime and replicate count from the first)."""
    ms = measurements_of(study)
    return tuple(sorted(ms, key=lambda m: m.observable != "dynamic_angle_deg"))


def coded_truth(study, label: str) -> list[float]:
    p = truth_params(label)
    return [float(study.factor(k).to_coded(p[study.factor(k).name])) for k in FREE]


def distance(study, coded: dict, label: str) -> dict:
    t = coded_truth(study, label)
    d = [float(coded[k]) - tv for k, tv in zip(FREE, t)]
    return {"euclidean": round(math.hypot(*d), 4), "per_factor": {k: round(v, 4) for k, v in zip(FREE, d)}}


def _nan(v) -> float:
    return math.nan if v is None else float(v)


def _evaluation(o: dict) -> JointEvaluation:
    """A round outcome of calibration.json back as the loop held it (NaN written as null)."""
    return JointEvaluation(o["name"], [float(v) for v in o["x"]], _nan(o["angle"]), _nan(o["se"]), _nan(o["wall"]),
                           list(o["flags"]), o.get("slot"), int(o.get("round", 0)),
                           obs={k: [_nan(a), _nan(b)] for k, (a, b) in (o.get("obs") or {}).items()})


# ---- the package's loop: replay its calibration.json (Debian python3) --------------------------------------------
def ours_summary(study_dir: Path, oracle_name: str, label: str, seed: int, path: Path) -> dict:
    """Calls to the loop's first confirmed set, replayed from the rounds of calibration.json. After round r the
    evaluations are the design's 28 (recomputed: the same oracle and seeds) plus the outcomes of rounds 1..r; r is
    the first round after which a slot's point meets every measurement's standard. A run's missing SE (drum_depth's
    depth) counts the scatter of the loop's final joint surrogate (calibration.json ``surrogates``; the loop judged
    round r with its fit before round r, which refitting here would cost a GP fit a round). With one slot (the
    loop identifies one set) the loop stops at its first confirmed set, so the count is its ``oracle_calls``
    exactly, whatever the scatter; with the family's slots it is the replay's."""
    res = json.loads(path.read_text())
    study = load_study(str(study_dir))
    std, ms = standard_of(study), ordered_measurements(study)
    oracle = load_oracle(f"{ORACLE_MODULE}:{oracle_name}")
    evals = [oracle_evaluation(study, oracle, "d", [float(r[k]) for k in study.factor_keys], seed * 100003 + j + 1,
                               j + 1, joint=True) for j, (_, r) in enumerate(design_from_study(study).iterrows())]
    n0 = len(evals)
    scatter = {lab: float(v["scatter_sd"]) for lab, v in res["surrogates"].items()}
    calls, first, per_round = n0, None, []
    for rnd in res["rounds"]:
        evals = evals + [_evaluation(o) for o in rnd["outcome"]]
        calls += len(rnd["proposals"])
        verdicts = []
        for s in rnd["slots"]:
            if s["point"] is None:
                continue
            reps = [e for e in evals if same_point(e.x, s["point"])]
            st = {m.label: measurement_stats(reps, m, scatter[m.label]) for m in ms}
            verdicts.append(joint_verdict(st, ms, std))
        n_conf = verdicts.count("confirmed")
        per_round.append({"round": rnd["round"], "mode": rnd.get("mode"), "calls": calls, "confirmed": n_conf,
                          "slots": len(rnd["slots"])})
        if first is None and n_conf:
            first = {"round": rnd["round"], "calls": calls}
    assert calls == res["oracle_calls"], (path, calls, res["oracle_calls"])
    if res["stopped"] == "confirmed" and len(res["rounds"][-1]["slots"]) == 1:
        assert first and first["calls"] == res["oracle_calls"], (path, first, res["oracle_calls"])
    conf = []
    for c in res["confirmed"]:
        p = c["params"]
        conf.append({"params": {k: p[k] for k in ("static_friction", "rolling_friction")},
                     "coded": {k: c["coded"][k] for k in FREE}, "measurements": c["measurements"],
                     "calls_at_point": c["calls"], "distance_from_truth_coded": distance(study, c["coded"], label),
                     "true_angle_deg": oracles.true_angle(p), "true_depth_dp": oracles.true_depth(p),
                     "true_wall": oracles.true_wall(p)})
    reg = res.get("region") or {}
    t = truth_params(label)
    in_region = bool(reg) and all(lo <= t[k] <= hi for k, (lo, hi) in reg["range"].items())
    return {"stopped": res["stopped"], "stop_detail": res.get("stop_detail", ""), "identified": res["identified"],
            "mode": res["mode"], "oracle_calls": res["oracle_calls"], "design_calls": n0,
            "calls_to_first": first["calls"] if first else None, "first_round": first["round"] if first else None,
            "new_calls_to_first": first["calls"] - n0 if first else None,
            "scatter": scatter, "n_confirmed": len(conf), "confirmed": conf,
            "region": {"extent_coded": reg.get("extent_coded"), "range": reg.get("range"), "pieces": reg.get("pieces"),
                       "truth_inside": in_region},
            "per_round": per_round, "propose_s_total": round(sum(r.get("propose_s", 0.0) for r in res["rounds"]), 2)}


def ours_command(work: Path, out: Path, runs: list[tuple[str, str, int]]) -> None:
    summary: dict = {}
    for oracle_name, label, seed in runs:
        d = work / "ours" / oracle_name / label / f"seed{seed}"
        s = ours_summary(work / "studies" / oracle_name / label, oracle_name, label, seed, d / "calibration.json")
        s["exit_code"] = int((d / "exit_code").read_text()) if (d / "exit_code").exists() else None
        summary.setdefault(oracle_name, {}).setdefault(label, {})[str(seed)] = s
        c = s["confirmed"][0]["distance_from_truth_coded"]["euclidean"] if s["confirmed"] else None
        print(f"[bench-joint] loop {oracle_name} {label} seed {seed}: stopped {s['stopped']}, identified "
              f"{s['identified']}, first confirmed after {s['calls_to_first']} calls ({s['oracle_calls']} in all), "
              f"coded distance from the truth {c}", flush=True)
    out.write_text(json.dumps(summary, indent=1, default=float) + "\n")


# ---- GrainLearning (the bench venv) -----------------------------------------------------------------------------
def grainlearning_to_confirmed(study_dir: str, oracle_name: str, label: str, seed: int, cfg: dict, cap: int,
                               scatter: dict, progress: str | None = None) -> dict:
    """GrainLearning with the angle, the depth and the wall ratio as its observables, to its first set meeting the
    joint standard (the most probable sample after each iteration, replicated with counted calls; its own
    evaluation is its first replicate), and on to its first such set within IDENTIFIED_WITHIN coded of the truth.
    ``scatter``: per measurement, what stands in for a run's missing SE (the loop's, the same standard)."""
    import grainlearning_bench as glb

    study = load_study(study_dir)
    std, ms = standard_of(study), ordered_measurements(study)
    call = glb.Counter(study, oracle_name, seed, joint=True)
    last: list[JointEvaluation] = []

    run_sim = glb.simulator(call, last, lambda e: (e.angle, e.value(DEPTH)[0], e.wall) if e.ok else (0.0, 0.0, 0.0))

    target = {m.observable: m.value for m in ms}
    calibration = glb.bayesian_calibration(cfg, seed, call.box(), ["angle_deg", DEPTH, "wall_ratio"],
                                           [[target["dynamic_angle_deg"]], [target[DEPTH]], [1.0]],
                                           f"bench_{oracle_name}", run_sim)
    it = glb.Iterations(calibration, call, cfg, cap, last)
    t0 = time.perf_counter()

    def result() -> dict:                              # good: a confirmed set within IDENTIFIED_WITHIN of the truth
        return it.result(t0, confirmed_within=bool(it.first and it.first["within"]),
                         calls_to_within=it.good["calls_after"] if it.good else None)
    save = it.saver(progress, result)

    def stats(reps):
        return {m.label: measurement_stats(reps, m, scatter.get(m.label, 0.0)) for m in ms}
    for mu_s, mu_r, reps, x in it.best_sets(save):
        p = {"static_friction": mu_s, "rolling_friction": mu_r}
        v = it.replicate(mu_s, mu_r, reps, lambda r: joint_verdict(stats(r), ms, std))
        st = stats(reps)
        coded = dict(zip(study.factor_keys, x))
        dist = distance(study, coded, label)
        full = physical(study, x)
        att = {"iteration": it.iteration, "params": p, "coded": {k: round(coded[k], 6) for k in FREE}, "verdict": v,
               "replicates": len(reps), "measurements": {lab: {"mean": s.mean, "se": s.se, "n": s.n}
                                                         for lab, s in st.items()},
               "wall_min": st[ms[0].label].wall_min, "distance_from_truth_coded": dist,
               "within": dist["euclidean"] <= IDENTIFIED_WITHIN, "true_angle_deg": oracles.true_angle(full),
               "true_depth_dp": oracles.true_depth(full), "true_wall": oracles.true_wall(full),
               "calls_after": call.calls}
        if it.record(att, att["within"]):
            break
    save()
    return result()


EMPTY = {"reached": False, "calls": 0, "iterations": 0, "confirmed": None, "confirmed_within": False,
         "calls_to_within": None, "calls_spent": 0, "iterations_done": 0, "attempts": [], "gl_own_stop": None}


def _median(v: list) -> float | None:
    v = [math.inf if x is None else x for x in v]
    return float(np.median(v)) if v else None


def gl_command(a) -> int:
    import grainlearning_bench as glb                  # the angle-only bench: GrainLearning's settings, machine()
    ours = json.loads(Path(a.ours_summary).read_text())
    variants = a.variants.split(",")
    work = Path(a.work)
    mach, vers = glb.machine(), glb.versions()
    sha = {**vers["loop_files_sha256_16"], **sha256_16(["analysis/stats/joint.py", "analysis/study/measurements.py"])}
    t0 = time.time()
    gl: dict = {v: {} for v in variants}
    for label, by_seed in ours.get("drum_depth", {}).items():
        for seed, o in by_seed.items():
            scatter = o["scatter"]
            for v in variants:
                args = (str(work / "studies" / "drum_depth" / label), "drum_depth", label, int(seed),
                        glb.settings_of(v), a.cap, scatter)
                r = glb.run_isolated(grainlearning_to_confirmed, args, a.time_limit, EMPTY,
                                     f"{label} seed {seed} {v}")
                r["scatter_used"] = scatter
                gl[v].setdefault(label, {})[seed] = r
                print(f"[bench-joint] GrainLearning {v} {label} seed {seed}: "
                      + (f"confirmed after {r['calls']} calls, within {IDENTIFIED_WITHIN} coded of the truth: "
                         f"{r['confirmed_within']}; first confirmed within after {r['calls_to_within']}"
                         if r["reached"] else f"not reached in {r['calls']} calls")
                      + (f" [{r['timed_out']}]" if r["timed_out"] else ""), flush=True)
    summary = {}
    for label, by_seed in ours.get("drum_depth", {}).items():
        os_ = list(by_seed.values())
        row = {"seeds": len(os_),
               "loop_calls_to_first_median": _median([o["calls_to_first"] for o in os_]),
               "loop_new_calls_to_first_median": _median([o["new_calls_to_first"] for o in os_]),
               "loop_identified": sum(bool(o["identified"]) for o in os_),
               "loop_within": sum(bool(o["confirmed"]) and o["confirmed"][0]["distance_from_truth_coded"]["euclidean"]
                                  <= IDENTIFIED_WITHIN for o in os_),
               "loop_distance_median": _median([o["confirmed"][0]["distance_from_truth_coded"]["euclidean"]
                                                if o["confirmed"] else None for o in os_])}
        for v in variants:
            rs = [gl[v][label][s] for s in by_seed]
            row[f"gl_{v}_calls_median"] = _median([r["calls"] if r["reached"] else None for r in rs])
            row[f"gl_{v}_calls_to_within_median"] = _median([r["calls_to_within"] for r in rs])
            row[f"gl_{v}_within"] = sum(r["confirmed_within"] for r in rs)
            row[f"gl_{v}_loop_fewer_seeds"] = sum(
                o["calls_to_first"] is not None and (not r["reached"] or o["calls_to_first"] < r["calls"])
                for o, r in zip(os_, rs))
            row[f"gl_{v}_ties"] = sum(r["reached"] and o["calls_to_first"] == r["calls"] for o, r in zip(os_, rs))
        summary[label] = row
    flat = ours.get("drum_flat_depth", {})
    study = load_study(str(work / "studies" / "drum_depth" / PRIMARY))
    ms = ordered_measurements(study)
    std = standard_of(study)
    out = {
        "what": "oracle calls to one set meeting two measurements (angle and flowing-layer depth): the package's "
                "joint loop against GrainLearning with the same observables, issue 35 item 8",
        "date": datetime.datetime.now().astimezone().isoformat(timespec="seconds"),
        "wall_s_grainlearning": round(time.time() - t0, 1), "machine": mach,
        "versions": {**vers, "loop_files_sha256_16": sha},
        "oracles": {"drum_depth": f"{ORACLE_MODULE}:drum_depth", "drum_flat_depth": f"{ORACLE_MODULE}:drum_flat_depth"},
        "truths": {lab: {"static_friction": TRUTHS[lab][0], "rolling_friction": TRUTHS[lab][1],
                         "coded": dict(zip(FREE, coded_truth(study, lab))),
                         "measured": measured_values("drum_depth", lab)} for lab in ours.get("drum_depth", {})},
        "flat_truths": {lab: {"measured": measured_values("drum_flat_depth", lab)} for lab in flat},
        "primary_truth": PRIMARY, "fixed_at_centre": CENTRE,
        "box": {"static_friction": [0.018, 0.982], "rolling_friction": [0.004, 0.246]},
        "standard": {"measurements": [{"observable": m.observable, "se": m.se, "tol": m.tol, "se_max": m.se_max}
                                      for m in ms],
                     "band": "max(tol, 2 sqrt(se^2 + se_mean^2))", "wall_min": std.wall_min,
                     "min_replicates": std.min_replicates, "max_replicates": std.max_replicates, "no_flags": True,
                     "judge": "analysis.stats.joint.measurement_stats / joint_verdict",
                     "missing_run_se": "drum_depth's depth has no SE of its own: the loop counts its surrogate's "
                                       "fill-to-fill scatter; GrainLearning's replicates are judged with the same "
                                       "value, the loop's (its final joint surrogate's) on that seed"},
        "identified_within_coded": IDENTIFIED_WITHIN, "seeds": a.seeds_note,
        "package_loop": {"command": "/usr/bin/python3 -m analysis calibrate --study <twin study> --oracle "
                                    f"{ORACLE_MODULE}:<oracle> --out <dir> --budget {a.ours_budget} "
                                    f"--batch {a.ours_batch} --seed <seed>",
                         "note": "calls include the study's 28-run design evaluated through the oracle; calls to "
                                 "the first confirmed set = 28 + the proposals of rounds 1..r, r the first round "
                                 "after which a slot's point met every measurement's standard",
                         "runs": ours},
        "grainlearning": {"primary": glb.PRIMARY, "settings": {v: {**glb.settings_of(v),
                                                                   "inv_obs_weight": [1.0, 1.0, 1.0]}
                                                               for v in variants},
                          "cap_calls": a.cap, "time_limit_s_per_run": a.time_limit,
                          "set_up": "as bench/calibration/grainlearning_bench.py, with obs_names [angle_deg, "
                                    "flowing_layer_depth_dp, wall_ratio] and obs_data [[angle], [depth], [1.0]]; "
                                    "the most probable sample after each iteration replicated under the joint "
                                    "standard; rejected -> next iteration",
                          "runs": gl},
        "summary": summary,
        "flat_summary": {lab: {"seeds": len(bs), "identified_false": sum(o["identified"] is False for o in bs.values()),
                               "modes": sorted({o["mode"] for o in bs.values()}),
                               "stopped": sorted({o["stopped"] for o in bs.values()})} for lab, bs in flat.items()},
    }
    Path(a.out).write_text(json.dumps(out, indent=1, default=float) + "\n")
    print(f"[bench-joint] wrote {a.out}", flush=True)
    return 0


def sha256_16(files: list[str]) -> dict:
    """The joint loop's own files' sha256 (16 hex digits), beside the angle-only bench's list."""
    return {f: hashlib.sha256((SRC / f).read_bytes()).hexdigest()[:16] for f in files}


# ---- the README's tables ----------------------------------------------------------------------------------------
def markdown_tables(res: dict) -> str:
    variants = list(res["grainlearning"]["settings"])
    lim = res["identified_within_coded"]

    import grainlearning_bench as glb

    def gl_cell(r):
        return glb.gl_cell(r, "confirmed_within", "calls_to_within")
    head = ["truth", "seed", "loop: calls to its set", "new", "identified", "distance (coded)"] + [
        f"GL {v}" for v in variants]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * 2 + "---:|" * (len(head) - 2)]
    for label, by_seed in res["package_loop"]["runs"].get("drum_depth", {}).items():
        for seed, o in by_seed.items():
            d = o["confirmed"][0]["distance_from_truth_coded"]["euclidean"] if o["confirmed"] else None
            row = [label, seed, str(o["calls_to_first"]), str(o["new_calls_to_first"]),
                   str(o["identified"]).lower(), "-" if d is None else f"{d:.3f}" + ("" if d <= lim else " (far)")]
            row += [gl_cell(res["grainlearning"]["runs"][v][label][seed]) for v in variants]
            lines.append("| " + " | ".join(row) + " |")
        s = res["summary"][label]
        row = [f"**{label} median**", "", f"{s['loop_calls_to_first_median']:g}",
               f"{s['loop_new_calls_to_first_median']:g}", f"{s['loop_identified']} of {s['seeds']}",
               f"{s['loop_distance_median']:.3f}"]
        for v in variants:
            nf = s["seeds"] - s[f"gl_{v}_within"]
            row.append(f"{s[f'gl_{v}_calls_median']:g}" + (f" ({nf} far)" if nf else ""))
        lines.append("| " + " | ".join(row) + " |")
    out = "\n".join(lines) + "\n"
    flat = res["package_loop"]["runs"].get("drum_flat_depth", {})
    if flat:
        lines = ["", "| truth (flat depth) | seed | identified | mode | stopped | oracle calls | confirmed sets |",
                 "|---|---|---|---|---|---:|---:|"]
        for label, by_seed in flat.items():
            for seed, o in by_seed.items():
                lines.append(f"| {label} | {seed} | {str(o['identified']).lower()} | {o['mode']} | {o['stopped']} | "
                             f"{o['oracle_calls']} | {o['n_confirmed']} |")
        out += "\n".join(lines) + "\n"
    return out


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if argv[:1] == ["--table"]:
        print(markdown_tables(json.loads(Path(argv[1]).read_text())), end="")
        return 0
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    s = sub.add_parser("study")
    s.add_argument("--oracle", required=True, choices=["drum_depth", "drum_flat_depth"])
    s.add_argument("--truth", required=True, choices=list(TRUTHS))
    s.add_argument("--out", required=True)
    o = sub.add_parser("ours")
    o.add_argument("--work", required=True)
    o.add_argument("--out", required=True)
    o.add_argument("--runs", required=True, help="oracle:truth:seed,... the loop runs to read")
    g = sub.add_parser("gl")
    g.add_argument("--work", required=True)
    g.add_argument("--ours-summary", required=True)
    g.add_argument("--out", required=True)
    g.add_argument("--variants", default="documented,samples_10,samples_6_dlogd")
    g.add_argument("--cap", type=int, default=400)
    g.add_argument("--time-limit", type=float, default=120.0)
    g.add_argument("--ours-budget", type=int, default=40)
    g.add_argument("--ours-batch", type=int, default=2)
    g.add_argument("--seeds-note", default="")
    a = ap.parse_args(argv)
    if a.cmd == "study":
        make_study(a.oracle, a.truth, Path(a.out))
        return 0
    if a.cmd == "ours":
        runs = [(r.split(":")[0], r.split(":")[1], int(r.split(":")[2])) for r in a.runs.split(",")]
        ours_command(Path(a.work), Path(a.out), runs)
        return 0
    return gl_command(a)


if __name__ == "__main__":
    sys.exit(main())
