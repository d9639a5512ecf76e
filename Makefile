# YADE DEM calibration study package: the two commands a newcomer needs are
#   make ccd     run the study (default STUDY=studies/acerola_ccd PRESET=paper)
#   make test    run the test suite
# Everything runs on Debian 12's /usr/bin/python3 (the interpreter YADE 2023.02a embeds).
PYTHON  ?= /usr/bin/python3
STUDY   ?= studies/acerola_ccd
PRESET  ?= paper
JOBS    ?= 2
THREADS ?= 1
YADE_PY := /usr/lib/x86_64-linux-gnu/yade-double/py
export PYTHONPATH := $(CURDIR):$(YADE_PY)

# Debian packages the project needs; installed only when missing.
DEB_PKGS := yade python3-numpy python3-pandas python3-statsmodels python3-matplotlib python3-pytest python3-scipy iproute2

.PHONY: setup test test-fast ccd bench help
help:
	@echo "make ccd [PRESET=paper|smoke] [STUDY=dir]   run the CCD study and write its report"
	@echo "make test                                  run all tests (analysis, physics, integration)"
	@echo "make bench                                 speed benchmark (writes bench/results.json)"

setup:
	@missing=""; for p in $(DEB_PKGS); do \
	  dpkg-query -W -f='$${Status}' $$p 2>/dev/null | grep -q "install ok installed" || missing="$$missing $$p"; \
	done; \
	if [ -n "$$missing" ]; then \
	  echo "setup: installing$$missing"; \
	  apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq $$missing >/dev/null || \
	  { echo "setup: apt-get install$$missing failed (are you root?)" >&2; exit 1; }; \
	fi

test: setup
	$(PYTHON) -m pytest -q --durations=12 tests

test-fast: setup
	$(PYTHON) -m pytest -q tests/analysis

# ---- the study ------------------------------------------------------------
# make ccd [STUDY=...] [PRESET=paper|smoke] [JOBS=2] [THREADS=1] [RUNS=1,5,27]
ccd: setup
	$(PYTHON) -m analysis ccd --study $(STUDY) --preset $(PRESET) --jobs $(JOBS) --threads $(THREADS) $(if $(RUNS),--runs $(RUNS))

# make confirm [STUDY=...] [PRESET=...] [SETS=1]: simulate the calibrated set(s) of the preset's surface again
SETS ?= 1
.PHONY: confirm
confirm: setup
	$(PYTHON) -m analysis confirm --study $(STUDY) --preset $(PRESET) --sets $(SETS) --jobs $(JOBS) --threads $(THREADS)

# ---- speed, measured (never in timed tests) --------------------------------
bench: setup
	bench/run_profile.sh
