"""Shared pytest set-up: each test is marked by its folder (paths: pyproject.toml); YADE imported in this process
runs one OpenMP thread.

One thread (unless OMP_NUM_THREADS is set), set here before any test module imports YADE (libgomp reads it once,
when YADE loads it): the physics scenes hold a few bodies, and with two threads each PyRunner (the JKR and
object-rolling engines run in one every step) burns CPU in the idle OpenMP worker while it holds the GIL.
Measured on the 2-core machine under load: tests/physics (63 tests) 49.4 s with two threads, 21.6 s with one.
The drum runs that tests start set their own threads (yade_scripts/yade_job.py).

The longest files are collected first. pytest-xdist's ``--dist loadfile`` hands a worker the next whole file, in
collection order, whenever the worker runs dry; longest first keeps the suite from ending on one worker finishing a
long file while the others idle."""
import os

os.environ.setdefault("OMP_NUM_THREADS", "1")

import pytest  # noqa: E402

_STAGE_MARKS = ("analysis", "physics", "integration")

# The files that take a worker longest, longest first (one worker's wall seconds for each, the whole suite run
# beside a 2-job campaign on the 2-core VM: 286 s for test_slurm.py down to 34 s; every other file took under 33 s).
LONG_FIRST = ("test_slurm.py", "test_faults.py", "test_drum_run.py", "test_ccd_smoke_e2e.py", "test_document.py",
              "test_bad_input.py", "test_calibrate_runs.py", "test_full_disk.py", "test_diagnosis.py", "test_security.py",
              "test_second_study_e2e.py", "test_calibrate_oracle.py", "test_crosscheck_liggghts.py",
              "test_angle_methods.py", "test_calibrate_joint.py", "test_angle.py")


def _handout_rank(item) -> int:
    """Where the item's file comes in the hand-out: its place in LONG_FIRST, or after all of them."""
    try:
        return LONG_FIRST.index(item.path.name)
    except ValueError:
        return len(LONG_FIRST)


def pytest_collection_modifyitems(config, items):
    """The longest files first (LONG_FIRST; the rest, and the tests inside each file, keep their order); each test
    marked by its folder (tests/analysis, tests/physics, tests/integration): ``pytest -m analysis``."""
    items.sort(key=_handout_rank)
    for item in items:
        parts = item.path.parts
        for mark in _STAGE_MARKS:
            if mark in parts:
                item.add_marker(getattr(pytest.mark, mark))
