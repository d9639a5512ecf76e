#!/usr/bin/env bash
# Instruction counts per engine and per functor of the paper drum's step (valgrind's callgrind: exact counts,
# unaffected by the load of a shared machine, unlike wall-clock timing). Runs the cached steady state of
# make bench for N1 and N2 steps and differences the two, so loading and the collider's first full sort cancel.
# Usage: bench/speed/callgrind_profile.sh STATE [N1=40] [N2=240] [VARIANT=current|no_facet_mask]
#        -> bench/speed/results/callgrind_profile[_VARIANT].json   (~10 min; no_facet_mask = before the collision masks)
set -euo pipefail
cd "$(dirname "$0")/../.."
state=${1:?usage: bench/speed/callgrind_profile.sh STATE [N1] [N2]}
n1=${2:-40}; n2=${3:-240}; variant=${4:-current}
case "$variant" in
  current) pre=""; out=bench/speed/results/callgrind_profile.json ;;
  no_facet_mask) pre="O.engines[1].avoidSelfInteractionMask = 0; "; out=bench/speed/results/callgrind_profile_no_facet_mask.json ;;
  *) echo "callgrind_profile: variant '$variant' (allowed: current, no_facet_mask)" >&2; exit 2 ;;
esac
YADE_PY=$(sed -n 's/^YADE_PY = "\(.*\)"$/\1/p' analysis/paths.py)
work=${WORK:-/tmp/drum_callgrind}/$variant; mkdir -p "$work"
for n in "$n1" "$n2"; do
  OMP_NUM_THREADS=1 PYTHONPATH=.:$YADE_PY valgrind --tool=callgrind \
    --callgrind-out-file="$work/cg$n.out" /usr/bin/python3 -c "import yade; from yade import O; O.load('$state'); ${pre}O.run($n, True)" \
    > "$work/cg$n.log" 2>&1
  callgrind_annotate --inclusive=yes --threshold=100 "$work/cg$n.out" > "$work/cg$n.txt"
done
/usr/bin/python3 bench/speed/callgrind_summary.py "$work/cg$n1.txt" "$n1" "$work/cg$n2.txt" "$n2" > "$out"
cat "$out"
