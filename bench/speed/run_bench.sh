#!/usr/bin/env bash
# make bench: the paper-preset YADE drum (centre point, steady rotation) and the LIGGGHTS peer baseline of
# the same case, measured one after the other in ONE run on this machine, interleaved so that slow drifts of
# a shared machine hit both: YADE 1 thread, YADE 1 thread as before the collision masks, YADE 2 threads,
# LIGGGHTS 1 process, LIGGGHTS 2 processes (ROUNDS rounds).
# Writes bench/speed/results/drum_vs_liggghts.json (via bench/speed/summarize.py): ms per step and wall s per simulated s of every
# sample, medians, the ratios YADE / LIGGGHTS at 1 and 2 threads/processes, YADE's engine profile, machine,
# date and load. Installs LIGGGHTS (Debian's liggghts) only here, never for make ccd or make test.
# Usage: bench/speed/run_bench.sh   [env: ROUNDS=2 STEPS=3000 PEER=../shared/peers/liggghts_drum OUT=bench/speed/results/drum_vs_liggghts.json]
#        ONLY=object: the object-rolling engine's part alone (make bench-rolling; no LIGGGHTS, no peer case needed)
set -euo pipefail
cd "$(dirname "$0")/../.."
rounds=${ROUNDS:-2}
steps=${STEPS:-3000}
peer=${PEER:-$(cd .. && pwd)/shared/peers/liggghts_drum}
out=${OUT:-bench/speed/results/drum_vs_liggghts.json}
work=${WORK:-/tmp/drum_bench}
only=${ONLY:-}
[ -z "$only" ] || [ "$only" = object ] || { echo "bench: ONLY=$only (have: object)" >&2; exit 2; }
[ -n "$only" ] || [ -f "$peer/in.drum" ] || { echo "bench: no peer case at $peer (set PEER=dir holding in.drum and gen.py)" >&2; exit 2; }
[ -n "$only" ] || command -v liggghts >/dev/null || { echo "bench: installing Debian's liggghts (benchmark only)";
  apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq liggghts >/dev/null; }
mkdir -p "$work"
samples="$work/samples.jsonl"
: > "$samples"
# YADE's steady state is built once per version of the drum code and study (cached by their hash)
key=$(cat yade_scripts/*.py studies/acerola_ccd/study.toml studies/acerola_ccd/clump_template.json | sha256sum | cut -c1-12)
state="$work/yade_state_$key.yade.gz"
load() { cut -d' ' -f1-3 /proc/loadavg; }
yade_sample() {  # threads round [variant]
  local l; l=$(load)
  PYTHONPATH=. /usr/bin/python3 yade_scripts/yade_job.py --threads="$1" -x bench/speed/drum_profile.py "$state" 0.1 "$steps" "${3:-current}" \
    | grep '^{' | /usr/bin/python3 -c 'import json,sys
for line in sys.stdin:
    d=json.loads(line); d.update(code="yade", round=int(sys.argv[1]), load_before=sys.argv[2]); print(json.dumps(d))' "$2" "$l" >> "$samples"
  tail -1 "$samples" | cut -c1-160
}
peer_sample() {  # procs round
  local l d; l=$(load); d="$work/liggghts_np$1_r$2"
  rm -rf "$d"; mkdir -p "$d"; cp "$peer/in.drum" "$d/"
  (cd "$d" && /usr/bin/python3 "$peer/gen.py" &&
   if [ "$1" = 1 ]; then liggghts -in in.drum -log log.liggghts -var nfill 16000 -var nsettle 12000 -var nrot 18519 -var nrotchunks 4 -var tag np1 > screen.txt;
   else mpirun --allow-run-as-root --oversubscribe -np "$1" liggghts -in in.drum -log log.liggghts -var nfill 16000 -var nsettle 12000 -var nrot 18519 -var nrotchunks 4 -var tag np$1 > screen.txt; fi)
  PYTHONPATH=. /usr/bin/python3 bench/speed/summarize.py --peer-log "$d/log.liggghts" --procs "$1" --round "$2" --load "$l" >> "$samples"
  tail -1 "$samples" | cut -c1-160
}
if [ ! -f "$state" ]; then
  echo "bench: building YADE's steady state (fill, settle, 0.6 s of rotation; a few minutes) -> $state"
  PYTHONPATH=. /usr/bin/python3 yade_scripts/yade_job.py --threads=2 -x bench/speed/drum_profile.py "$state" 0.1 10 > /dev/null
fi
if [ -z "$only" ]; then
  for r in $(seq 1 "$rounds"); do
    echo "bench: round $r of $rounds"
    yade_sample 1 "$r"
    yade_sample 1 "$r" no_facet_mask
    yade_sample 2 "$r"
    peer_sample 1 "$r"
    peer_sample 2 "$r"
  done
  PYTHONPATH=. /usr/bin/python3 bench/speed/summarize.py --samples "$samples" --out "$out"
fi
# the object-rolling engine at the settings of presets paper_object_rolling, paper_object_every_step and
# paper_eq7 against YADE's step on the same bed, interleaved in one process: bench/speed/results/object_rolling.json
echo "bench: object-rolling engine's overhead (${ROUNDS_OBJECT:-3} rounds)"
PYTHONPATH=. /usr/bin/python3 yade_scripts/yade_job.py --threads=1 -x bench/speed/object_rolling_cost.py "$state" \
  "${STEPS_OBJECT:-1000}" "${ROUNDS_OBJECT:-3}" "${OUT_OBJECT:-bench/speed/results/object_rolling.json}" | grep '^{' | tail -1
