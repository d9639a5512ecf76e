#!/usr/bin/env bash
# make bench-calibration: oracle calls to a confirmed 52.6-deg set, the package's sequential loop
# (first confirmed set and three; and as a one-target calibration, --sets 1) against GrainLearning (one), on the analytic oracles drum and drum_curved
# (tests/synthetic/calibration_oracles.py), the study's box and its [calibration] standard, SEEDS seeds each.
# GrainLearning lives only in a bench venv OUTSIDE the repository (default /work/venv-gl: Debian's python3 with
# --system-site-packages + PyPI grainlearning, which brings scikit-learn >= 1.6 into the venv only); made here if
# missing. The package's loop runs with Debian's /usr/bin/python3 and Debian's libraries, as it always does.
# LOOP_REV=<git rev>: the loop (and the oracles, the study, the standard) from `git archive <rev>` instead of the
# checkout's working tree (the committed results.json: LOOP_REV=HEAD of its commit; the source is recorded).
# Writes bench/calibration/results.json. Everything runs at nice 5.
# Usage: bench/calibration/run_bench.sh   [env: VENV=/work/venv-gl SEEDS=1,2,3 ORACLES=drum,drum_curved
#        BUDGET=40 BATCH=2 CAP=400 LOOP_REV= OUT=bench/calibration/results.json WORK=/tmp/calibration_bench]
set -euo pipefail
cd "$(dirname "$0")/../.."
root=$(pwd)
venv=${VENV:-/work/venv-gl}
seeds=${SEEDS:-1,2,3}
oracles=${ORACLES:-drum,drum_curved}
budget=${BUDGET:-40}
batch=${BATCH:-2}
cap=${CAP:-400}
out=${OUT:-bench/calibration/results.json}
work=$(realpath -m "${WORK:-/tmp/calibration_bench}")
. bench/calibration/common.sh
ensure_venv bench-calibration "$venv"
rm -rf "$work/ours"
mkdir -p "$work/ours"
loop_source bench-calibration "$work"
rm -rf "$work/ours_one"
for o in ${oracles//,/ }; do
  for s in ${seeds//,/ }; do
    # the loop as the study asks (three sets along the 52.6-deg set), and as a one-target calibration (--sets 1)
    for variant in ours ours_one; do
      sets=""; [ "$variant" = ours_one ] && sets="--sets 1"
      log="$work/${variant}_${o}_seed$s.log"
      (cd "$src" && PYTHONPATH="$src" nice -n 5 /usr/bin/python3 -m analysis calibrate --study studies/acerola_ccd \
        --oracle "tests.synthetic.calibration_oracles:$o" --out "$work/$variant/$o/seed$s" \
        --budget "$budget" --batch "$batch" --seed "$s" $sets) > "$log" 2>&1 || { tail -5 "$log" >&2; exit 1; }
      echo "package loop ($variant), $o seed $s: $(tail -1 "$log")"
    done
  done
done
env -u PYTHONPATH nice -n 5 "$venv/bin/python" -W ignore bench/calibration/grainlearning_bench.py --ours "$work/ours" \
  --ours-one "$work/ours_one" \
  --out "$out" --oracles "$oracles" --seeds "$seeds" --cap "$cap" --ours-budget "$budget" --ours-batch "$batch"
