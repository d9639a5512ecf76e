# YADE DEM calibration study package: the two commands a newcomer needs are
#   make ccd     run the study (default STUDY=studies/acerola_ccd PRESET=paper)
#   make test    run the test suite
# Everything runs on Debian 12's /usr/bin/python3 (the interpreter YADE 2023.02a embeds).
PYTHON  ?= /usr/bin/python3
STUDY   ?= studies/acerola_ccd
PRESET  ?= paper
JOBS    ?= 2
THREADS ?= 1
# the one definition is analysis/paths.py
YADE_PY := $(shell sed -n 's/^YADE_PY = "\(.*\)"$$/\1/p' analysis/paths.py)
export PYTHONPATH := $(CURDIR):$(YADE_PY)

# Debian packages the project needs; installed only when missing.
DEB_PKGS := yade python3-numpy python3-pandas python3-statsmodels python3-matplotlib python3-pytest python3-scipy python3-pil \
	python3-sklearn iproute2
# ... and what only the tests need: a real single-node SLURM for tests/integration/test_slurm.py
TEST_PKGS := slurm-wlm munge python3-vtk9 ffmpeg liggghts python3-pytest-xdist
# make test: pytest workers (Debian's pytest-xdist), one more than the cores because many tests wait on the
# processes they start (YADE jobs, SLURM daemons, LIGGGHTS); each test file on one worker (module fixtures such as
# the private SLURM cluster start once); TEST_JOBS=1 for one worker (timings: docs/history.md)
TEST_JOBS ?= $(shell echo $$(( $$(nproc 2>/dev/null || echo 2) + 1 )))

.PHONY: setup setup-test test test-fast lint ccd ccd-dry ccd-status bench bench-scaling help
help:
	@echo "make ccd [PRESET=paper|smoke] [STUDY=dir]   run the CCD study and write its report"
	@echo "make ccd SCHEDULER=slurm [PARTITION=p] [ACCOUNT=a] [WAIT=1]   the same as a SLURM job array"
	@echo "make ccd-dry                               print the sbatch scripts SCHEDULER=slurm would submit"
	@echo "make ccd-status [SCHEDULER=slurm]          runs done / running / pending / failed"
	@echo "make confirm [SETS=1] [REPLICATES=1] [MEASURE=s] simulate the set(s) calibrated on the preset's own surface"
	@echo "make calibrate [PRESET=paper_eq7] [BATCH=2] [BUDGET=16] [SCHEDULER=slurm]  sequential calibration to confirmed sets"
	@echo "make screen CANDIDATES='p1 p2@16,27' [POINTS=..] [NO_RUN=1]  candidate presets at the decisive points, ranked"
	@echo "make speeds [NO_RUN=1]                     the confirmed sets at the other drum speeds ([speeds]): which tells them apart"
	@echo "make transfer [PRESET=p] [SETS=1]          simulate the set(s) calibrated on the paper's Table 2 (EDEM)"
	@echo "make test                                  run all tests (analysis, physics, integration)"
	@echo "make lint                                  pyflakes checks on the tree (Debian's python3-flake8, .flake8); study.toml keys in the schema"
	@echo "make vtk RUN=runs/<preset>/runNN           ParaView files of a run's frames (replayed, not simulated)"
	@echo "make crosscheck [POINTS=27,28] [COHESION=off]  the drum in LIGGGHTS at design points (docs/crosscheck.md)"
	@echo "make crosscheck-table                      the cross-check table and figure from the points that exist"
	@echo "make bench                                 speed benchmark (writes bench/speed/results/drum_vs_liggghts.json)"
	@echo "make contact-table                         oblique single-contact impacts, YADE vs the cap orderings (docs/contact_model.md 8)"
	@echo "make bench-rolling                         the object-rolling engine's cost per step alone (object_rolling.json)"
	@echo "make bench-scaling                         step cost vs particle count (bench/speed/results/scaling.json)"
	@echo "make bench-calibration [SEEDS=1,2,3]       oracle calls to a confirmed set: the loop vs GrainLearning (bench venv)"
	@echo "make bench-calibration-joint [SEEDS=1,..,10] the same to one set meeting angle and depth at once (results_joint.json)"
	@echo "make architecture                          the pipeline figure of docs/architecture.md from the code (+ docs/architecture.png)"

# $(call install_missing,PACKAGES): apt-get install those not installed yet
define install_missing
	@missing=""; for p in $(1); do \
	  dpkg-query -W -f='$${Status}' $$p 2>/dev/null | grep -q "install ok installed" || missing="$$missing $$p"; \
	done; \
	if [ -n "$$missing" ]; then \
	  echo "setup: installing$$missing"; \
	  apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq $$missing >/dev/null || \
	  { echo "setup: apt-get install$$missing failed (are you root?)" >&2; exit 1; }; \
	fi
endef

setup:
	$(call install_missing,$(DEB_PKGS))

setup-test:
	$(call install_missing,$(DEB_PKGS) $(TEST_PKGS))

test: setup-test
	$(PYTHON) -m pytest -q -n $(TEST_JOBS) --dist loadfile --durations=12 tests

test-fast: setup
	$(PYTHON) -m pytest -q -m analysis

lint:
	$(call install_missing,python3-flake8)
	$(PYTHON) -m flake8 analysis yade_scripts tests bench studies
	$(PYTHON) -m analysis.study.schema studies/*/study.toml
	@media=$$(git ls-files | grep -E '\.gif$$|/inspect/[^/]+/flow\.png$$|/runs/.*/cross_section\.png$$|^docs/architecture\.png$$' || true); \
	  if [ -n "$$media" ]; then echo "lint: derived media tracked in git (rebuilt by a command; see .gitignore):" >&2; \
	  echo "$$media" | sed 's/^/  /' >&2; exit 1; fi

# make architecture: the pipeline figure of docs/architecture.md, made from the code's imports (a Mermaid block
# between its markers; tests/analysis/report/test_architecture_figure.py fails when it is stale) and drawn as
# docs/architecture.png (untracked: rebuilt in seconds)
.PHONY: architecture
architecture:
	$(PYTHON) -m analysis architecture --png docs/architecture.png

# ---- the study ------------------------------------------------------------
# make ccd [STUDY=...] [PRESET=paper|smoke] [JOBS=2] [THREADS=1] [RUNS=1,5,27]
#          [SCHEDULER=local|slurm] [PARTITION=...] [ACCOUNT=...] [DRY_RUN=1] [WAIT=1]   (docs/cluster.md)
#          [NO_REPORT=1]: run (or resume) the runs only; the next make ccd writes the results and the report
SCHEDULER ?= local
CCD_ARGS = --study $(STUDY) --preset $(PRESET) --jobs $(JOBS) --threads $(THREADS) $(if $(RUNS),--runs $(RUNS)) \
	--scheduler $(SCHEDULER) $(if $(PARTITION),--partition $(PARTITION)) $(if $(ACCOUNT),--account $(ACCOUNT))
ccd: setup
	$(PYTHON) -m analysis ccd $(CCD_ARGS) $(if $(DRY_RUN),--dry-run) $(if $(WAIT),--wait) $(if $(NO_REPORT),--no-report)

ccd-dry:
	@$(MAKE) --no-print-directory ccd SCHEDULER=slurm DRY_RUN=1

ccd-status:
	$(PYTHON) -m analysis ccd $(CCD_ARGS) --status

# make confirm [STUDY=...] [PRESET=...] [SETS=1] [REPLICATES=1] [MEASURE=s] [REFINE=k] [NO_REPORT=1]: simulate the calibrated set(s) of the preset's surface again
SETS ?= 1
REPLICATES ?= 1
CONFIRM_ARGS = --study $(STUDY) --preset $(PRESET) --sets $(SETS) --replicates $(REPLICATES) --jobs $(JOBS) \
	$(if $(MEASURE),--measure-time $(MEASURE)) $(if $(REFINE),--refine $(REFINE)) \
	--threads $(THREADS) --scheduler $(SCHEDULER) $(if $(PARTITION),--partition $(PARTITION)) \
	$(if $(ACCOUNT),--account $(ACCOUNT)) $(if $(DRY_RUN),--dry-run) $(if $(WAIT),--wait) $(if $(NO_REPORT),--no-report)
.PHONY: confirm
confirm: setup
	$(PYTHON) -m analysis confirm $(CONFIRM_ARGS)

# make calibrate [PRESET=paper_eq7] [BATCH=2] [BUDGET=16]: the sequential, regime-aware calibration:
# reuses every finished run of the preset, proposes BATCH runs a round on the predicted target set where the bed
# turns with margin (study.toml [calibration]), runs them (runs/<preset>/calibNN), refits, repeats until the
# [calibration] standard holds for its n_sets sets or BUDGET new runs are spent; resumable (runs/<preset>/calibrate.json);
# SCHEDULER=slurm [PARTITION=p] [ACCOUNT=a]: each round one job array (the loop waits for it, here or on a login node)
BATCH ?= 2
BUDGET ?= 16
CAL_PRESET = $(if $(filter command line environment,$(origin PRESET)),$(PRESET),paper_eq7)
.PHONY: calibrate
calibrate: setup
	$(PYTHON) -m analysis calibrate --study $(STUDY) --preset $(CAL_PRESET) --batch $(BATCH) --budget $(BUDGET) \
	  --threads $(THREADS) --scheduler $(SCHEDULER) $(if $(PARTITION),--partition $(PARTITION)) \
	  $(if $(ACCOUNT),--account $(ACCOUNT))

# make screen CANDIDATES="paper_eq7_wall05 paper_eq7_jkr@16,12,20,26,27" [JOBS=1] [POINTS=16,22] [NO_RUN=1]: the
# loop's screen: each candidate preset simulated at the decisive design runs ([screen] in study.toml
# chooses them from the baseline's residual; NAME@runs gives a costly candidate its own), then ranked by the
# consistent-run RMSE against EDEM it predicts, with SEs and core-hours: report/model_loop/screen/
SCREEN_JOBS = $(if $(filter command line environment,$(origin JOBS)),$(JOBS),1)
.PHONY: screen
screen: setup
	@test -n "$(CANDIDATES)" || { echo "make screen: give CANDIDATES='preset1 preset2@runs'" >&2; exit 2; }
	$(PYTHON) -m analysis loop screen --study $(STUDY) $(foreach c,$(CANDIDATES),--candidate $(c)) \
	  --jobs $(SCREEN_JOBS) --threads $(THREADS) $(if $(POINTS),--points $(POINTS)) $(if $(NO_RUN),--no-run)

# make speeds [STUDY=...] [JOBS=2] [NO_RUN=1]: the calibration's confirmed sets ([speeds] base) run at the study's
# other drum speeds ([speeds] presets), then report/<base>/speeds.{md,png}: the speed at which the sets differ most
.PHONY: speeds
speeds: setup
	$(PYTHON) -m analysis speeds --study $(STUDY) --jobs $(JOBS) --threads $(THREADS) $(if $(NO_RUN),--no-run)

# make transfer [PRESET=...] [SETS=1]: simulate the set(s) calibrated on the paper's own Table 2 (EDEM's
# calibration carried into YADE; needs no YADE CCD), into runs/<preset>/transferKK
.PHONY: transfer
transfer: setup
	$(PYTHON) -m analysis confirm --surface table2 $(CONFIRM_ARGS)

# make vtk RUN=studies/acerola_ccd/runs/paper_eq7/run24 [OUT=dir] [PHASE=measure|all] [EVERY=1]: ParaView files of
# a finished run's frames (YADE's VTKRecorder, compressed XML, + .pvd collections) in OUT (default
# vtk/<preset>/<run>/, not committed); nothing is simulated
.PHONY: vtk
vtk: setup
	@test -n "$(RUN)" || { echo "make vtk: give RUN=<a finished run folder with frames.npz>" >&2; exit 2; }
	$(PYTHON) yade_scripts/yade_job.py -x yade_scripts/replay_vtk.py $(RUN) \
	  $(or $(OUT),vtk/$(notdir $(patsubst %/,%,$(dir $(RUN:%/=%))))/$(notdir $(RUN:%/=%))) $(or $(PHASE),measure) $(or $(EVERY),1)

# ---- speed, measured (never in timed tests) --------------------------------
bench: setup
	bench/speed/run_bench.sh

# the object-rolling engine's cost alone (the part of make bench that the final models' engines are judged on):
# bench/speed/results/object_rolling.json
.PHONY: bench-rolling
bench-rolling: setup
	ONLY=object bench/speed/run_bench.sh

# oblique single-contact impacts, YADE and the Python orderings (docs/contact_model.md 8; ~15 s, one thread):
# studies/acerola_ccd/measurements/oblique_impact.json and the write-up's tables on stdout
.PHONY: contact-table
contact-table: setup
	OMP_NUM_THREADS=1 $(PYTHON) -m yade_scripts.oblique_impact && $(PYTHON) -m yade_scripts.oblique_impact --markdown

# step cost against particle count (150-1250 clumps, 1 and 2 threads): bench/speed/results/scaling.{json,png}
bench-scaling: setup
	bench/speed/run_scaling.sh

# oracle calls to a confirmed 52.6-deg set, the sequential loop against GrainLearning, on the analytic
# oracles: bench/calibration/results.json; GrainLearning only in a venv outside the repository (VENV=/work/venv-gl)
.PHONY: bench-calibration
bench-calibration: setup
	bench/calibration/run_bench.sh

# oracle calls to one set meeting two measurements (angle and flowing-layer depth), the joint loop against
# GrainLearning with the same observables: bench/calibration/results_joint.json
.PHONY: bench-calibration-joint
bench-calibration-joint: setup
	bench/calibration/run_bench_joint.sh

# the calibration step's own cost per round (read, refit, propose, report) against a run's wall time, on the
# committed paper_eq7 calibration: bench/calibration/overhead.json
.PHONY: bench-calibration-overhead
bench-calibration-overhead: setup
	$(PYTHON) bench/calibration/overhead.py --out bench/calibration/overhead.json

# engine profile over Verlet distances (the earlier sweep): make bench-verlet
bench-verlet: setup
	bench/speed/run_profile.sh 0.02,0.05,0.1,0.3

# ---- a third code as referee (docs/crosscheck.md) ---------------------------
# make crosscheck [POINTS=27,28,23,24,...] [COHESION=matched|off]: the same drum in LIGGGHTS 3.8.0 (Debian's
# liggghts, installed here only, as root, if missing) at those design points, one at a time at nice 19, into
# studies/acerola_ccd/crosscheck/liggghts_cdt/runNN[_cohoff]/ (resumable: a finished point is never rerun, an
# interrupted one resumes from its last restart), then the table and figure in report/crosscheck/
.PHONY: crosscheck crosscheck-table
crosscheck: setup
	$(call install_missing,liggghts)
	$(PYTHON) -m analysis crosscheck run --study $(STUDY) $(if $(POINTS),--points $(POINTS)) $(if $(COHESION),--cohesion $(COHESION))

crosscheck-table:
	$(PYTHON) -m analysis crosscheck table --study $(STUDY)
