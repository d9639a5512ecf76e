#!/usr/bin/env bash
# make bench-calibration-joint: oracle calls to one set meeting two measurements at once (the
# dynamic angle and the flowing-layer depth), the package's joint loop against GrainLearning with the same
# observables, on the oracles drum_depth and drum_flat_depth (tests/synthetic/calibration_oracles.py). Each twin
# study is a copy of studies/acerola_ccd/study.toml aimed at a known truth's two values (joint_bench.py study).
# The loop runs with Debian's /usr/bin/python3 (as it always does) and is replayed there; GrainLearning runs in the
# bench venv OUTSIDE the repository (default /work/venv-gl, made as run_bench.sh makes it). Everything at nice 5.
# SEEDS: seeds of the primary truth on drum_depth; FLAT_SEEDS (default SEEDS): on drum_flat_depth; OTHER_SEEDS: seeds of the other truths
# (OTHER_TRUTHS; empty: none). LOOP_REV=<git rev>: the loop, oracles and study from `git archive <rev>`.
# KEEP=1: keep WORK's finished loop runs (those with an exit_code) and run only the others, then the replay and
# GrainLearning (the loop is seeded: a kept run is the run this would make).
# Usage: bench/calibration/run_bench_joint.sh   [env: VENV=/work/venv-gl SEEDS=1,...,10 OTHER_SEEDS=1
#        OTHER_TRUTHS=t045_010,t075_006,t090_008 BUDGET=40 BATCH=2 CAP=400 LOOP_REV= WORK=/tmp/calibration_bench_joint
#        OUT=bench/calibration/results_joint.json VARIANTS=documented,samples_10,samples_6_dlogd]
set -euo pipefail
cd "$(dirname "$0")/../.."
root=$(pwd)
venv=${VENV:-/work/venv-gl}
seeds=${SEEDS:-1,2,3,4,5,6,7,8,9,10}
flat_seeds=${FLAT_SEEDS:-$seeds}
other_seeds=${OTHER_SEEDS:-1}
other_truths=${OTHER_TRUTHS-t045_010,t075_006,t090_008}
primary=t060_008
budget=${BUDGET:-40}
batch=${BATCH:-2}
cap=${CAP:-400}
variants=${VARIANTS:-documented,samples_10,samples_6_dlogd}
out=${OUT:-bench/calibration/results_joint.json}
work=$(realpath -m "${WORK:-/tmp/calibration_bench_joint}")
. bench/calibration/common.sh
ensure_venv bench-calibration-joint "$venv"
keep=${KEEP:-}
[ -n "$keep" ] || rm -rf "$work/ours" "$work/studies"
mkdir -p "$work/ours"
loop_source bench-calibration-joint "$work"
bench=$root/bench/calibration/joint_bench.py
pypath="$src:/usr/lib/x86_64-linux-gnu/yade-double/py"
runs=()
# seed by seed, both oracles (an interrupted run kept with KEEP=1 then covers the first seeds of both)
for s in $(echo "${seeds//,/ } ${flat_seeds//,/ }" | tr ' ' '\n' | sort -nu); do
  case ",$seeds," in *",$s,"*) runs+=("drum_depth:$primary:$s");; esac
  case ",$flat_seeds," in *",$s,"*) runs+=("drum_flat_depth:$primary:$s");; esac
done
for t in ${other_truths//,/ }; do for s in ${other_seeds//,/ }; do runs+=("drum_depth:$t:$s"); done; done
for r in "${runs[@]}"; do
  IFS=: read -r o t s <<< "$r"
  st="$work/studies/$o/$t"
  [ -f "$st/study.toml" ] || PYTHONPATH="$pypath" /usr/bin/python3 "$bench" study --oracle "$o" --truth "$t" --out "$st"
  dir="$work/ours/$o/$t/seed$s"
  if [ -n "$keep" ] && [ -f "$dir/exit_code" ] && [ -f "$dir/calibration.json" ]; then
    echo "package loop, $o $t seed $s (kept): $(tail -1 "$dir/calibrate.log")"; continue
  fi
  rm -rf "$dir"
  mkdir -p "$dir"
  log="$dir/calibrate.log"
  # exit 1 is a calibration that stopped unconfirmed (a result); anything else is a crash
  rc=0
  (cd "$src" && PYTHONPATH="$pypath" nice -n 5 /usr/bin/python3 -m analysis calibrate --study "$st" \
    --oracle "tests.synthetic.calibration_oracles:$o" --out "$dir" --budget "$budget" --batch "$batch" \
    --seed "$s") > "$log" 2>&1 || rc=$?
  echo "$rc" > "$dir/exit_code"
  if [ "$rc" -gt 1 ] || [ ! -f "$dir/calibration.json" ]; then
    echo "bench-calibration-joint: the loop crashed on $o $t seed $s (exit $rc): $log" >&2; tail -5 "$log" >&2; exit 1
  fi
  echo "package loop, $o $t seed $s: $(tail -1 "$log")"
done
list=$(IFS=,; echo "${runs[*]}")
PYTHONPATH="$pypath" nice -n 5 /usr/bin/python3 "$bench" ours --work "$work" --runs "$list" --out "$work/ours_summary.json"
env -u PYTHONPATH nice -n 5 "$venv/bin/python" -W ignore "$bench" gl --work "$work" --ours-summary "$work/ours_summary.json" \
  --out "$out" --variants "$variants" --cap "$cap" --ours-budget "$budget" --ours-batch "$batch" \
  --seeds-note "primary truth $primary: seeds $seeds (drum_depth), $flat_seeds (drum_flat_depth); other truths ${other_truths:-none}: seeds $other_seeds"
