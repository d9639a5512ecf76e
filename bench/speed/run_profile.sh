#!/usr/bin/env bash
# make bench: engine profile of the paper-preset drum at the centre point, 1 and 2 threads, side by side
# in one run. Appends one JSON object per configuration to bench/speed/results/drum_profile.jsonl with the machine,
# date and load. Usage: bench/speed/run_profile.sh [VERLET_FACTORS] [STEPS]
set -euo pipefail
cd "$(dirname "$0")/../.."
factors=${1:-0.1}
steps=${2:-2000}
state=${STATE:-/tmp/drum_profile_state.yade.gz}
out=bench/speed/results/drum_profile.jsonl
for t in 1 2; do
  load=$(cut -d' ' -f1-3 /proc/loadavg)
  PYTHONPATH=. /usr/bin/python3 yade_scripts/yade_job.py --threads=$t -x bench/speed/drum_profile.py "$state" "$factors" "$steps" \
    | grep '^{' | while read -r line; do
      /usr/bin/python3 -c 'import json,sys,platform,os,time
d=json.loads(sys.argv[1]); d.update(date=time.strftime("%Y-%m-%dT%H:%M:%S%z"), load_before=sys.argv[2],
  machine=f"{platform.machine()} {os.cpu_count()} cores", yade="2023.02a")
print(json.dumps(d))' "$line" "$load" | tee -a "$out"
    done
done
