# Sourced by run_bench.sh and run_bench_joint.sh (bash, set -euo pipefail, from the repository root).

# ensure_venv NAME VENV: the bench-only venv OUTSIDE the repository (Debian's python3 with --system-site-packages
# plus PyPI grainlearning, which brings scikit-learn >= 1.6 into the venv only), made if it has no grainlearning.
ensure_venv() {
  local name=$1 venv=$2
  case "$(realpath -m "$venv")/" in "$(pwd)"/*) echo "$name: VENV=$venv is inside the repository; put it outside" >&2; exit 2;; esac
  if ! "$venv/bin/python" -c 'import grainlearning' 2>/dev/null; then
    echo "$name: making the bench venv $venv (python3 -m venv --system-site-packages; pip install grainlearning)"
    /usr/bin/python3 -m venv --system-site-packages "$venv"
    nice -n 5 "$venv/bin/pip" install -q grainlearning
  fi
}

# loop_source NAME WORK: sets src to the source the package's loop runs from: the checkout, or with LOOP_REV set a
# `git archive` of that commit's loop, oracles and study in WORK/src; exports CALIBRATION_BENCH_SRC(_DESC) for the
# bench scripts, which record it.
loop_source() {
  local name=$1 work=$2 rev
  src=$(pwd)
  export CALIBRATION_BENCH_SRC=
  if [ -n "${LOOP_REV:-}" ]; then
    rev=$(git rev-parse --short "$LOOP_REV")
    rm -rf "$work/src"
    mkdir -p "$work/src"
    git archive "$rev" analysis tests/synthetic studies/acerola_ccd/study.toml studies/acerola_ccd/table2.csv \
      studies/acerola_ccd/clump_template.json | tar -x -C "$work/src"
    src="$work/src"
    export CALIBRATION_BENCH_SRC="$src" CALIBRATION_BENCH_SRC_DESC="git archive of commit $rev"
    echo "$name: the loop from commit $rev ($src)"
  fi
}
