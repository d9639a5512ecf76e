#!/usr/bin/env bash
# make bench-scaling: cost of the paper-preset drum step against the particle count (150, 300, 627, 1250
# clumps; drum length grown with the count, so the bed is the paper's at every size), 1 and 2 threads,
# interleaved in ROUNDS rounds. The steady states are built once and cached (slow, not timed).
# Writes bench/speed/results/scaling.json and bench/speed/results/scaling.png (via bench/speed/scaling_summary.py).
# Usage: bench/speed/run_scaling.sh   [env: SIZES=150,300,627,1250 ROUNDS=2 STEPS=1000 WORK=/tmp/drum_scaling]
# For clean numbers nothing else should run on the cores (pause other YADE jobs: kill -STOP / -CONT).
set -euo pipefail
cd "$(dirname "$0")/../.."
sizes=${SIZES:-150,300,627,1250}
rounds=${ROUNDS:-2}
steps=${STEPS:-1000}
key=$(cat yade_scripts/*.py studies/acerola_ccd/study.toml studies/acerola_ccd/clump_template.json bench/speed/drum_scaling.py | sha256sum | cut -c1-12)
work=${WORK:-/tmp/drum_scaling}/$key
out=${OUT:-bench/speed/results}
mkdir -p "$work"
samples="$work/samples.jsonl"
: > "$samples"
job() { PYTHONPATH=. /usr/bin/python3 yade_scripts/yade_job.py --threads="$1" -x bench/speed/drum_scaling.py "$work" "$2" "$steps" "$3"; }
echo "bench-scaling: building the steady states that are not cached yet ($work; minutes per size)"
job 2 "$sizes" build | grep '^{' || true
for r in $(seq 1 "$rounds"); do
  for th in 1 2; do
    l=$(cut -d' ' -f1-3 /proc/loadavg)
    job "$th" "$sizes" time | grep '^{' | /usr/bin/python3 -c 'import json,sys
for line in sys.stdin:
    d=json.loads(line); d.update(round=int(sys.argv[1]), load_before=sys.argv[2]); print(json.dumps(d))' "$r" "$l" \
      | tee -a "$samples" | cut -c1-120
  done
done
PYTHONPATH=. /usr/bin/python3 bench/speed/scaling_summary.py --samples "$samples" --out "$out"
