"""One rotating-drum run of the study (a YADE script; launch with yade_scripts/yade_job.py).

Parameters come from one line of a yade-batch job table (``YADE_BATCH=table:line``) via
``readParamsFromTable``; the preset's settings from ``<study>/runs/<preset>/preset.json``, written by the campaign
that wrote the table, whose digest must be the line's ``preset_digest`` (else the job is refused in one line, exit
2). Run alone, it takes the defaults below (the centre point) and resolves the preset from study.toml:

    yade_scripts/yade_job.py -x yade_scripts/drum.py            # centre point, smoke preset

Phases (all times simulated seconds, criteria in the study's [presets.NAME]):
fill (random non-overlapping clumps) -> settle (drum at rest until kinetic energy per particle is
small) -> spin-up (drum at 25 rpm until the angle's running mean is steady) -> measure (sample
the angle every ``sample_interval`` until its standard error is below ``target_se_deg``; a table column
``measure_time`` > 0 fixes the measuring phase's length instead, as ``make confirm MEASURE=s`` writes).
Output, in ``<out>`` (written in ``<out>.partial`` and renamed when complete): summary.json,
timeseries.csv, frames.npz, snapshot.csv.gz, progress.json (while running); the report draws the
cross_section.png from the snapshot (analysis.report.runs_figures.cross_section_png).
Checkpoints: every DRUM_CHECKPOINT_S wall seconds (default 600) the scene and the run's state go to
``<out>.partial/checkpoint*``; the same job started again after a crash or a kill resumes from there.
"""
import os
import sys

from yade import utils

utils.readParamsFromTable(
    noTableOk=True,
    run=27, shear_modulus=6.0e6, restitution=0.5, static_friction=0.5, rolling_friction=0.125,
    interface_energy=0.06, poisson_ratio=0.25,
    preset="smoke", study="studies/acerola_ccd", out="", seed=0, measure_time=0.0, preset_digest="",
)
from yade.params import table  # noqa: E402

from yade_scripts.drum_run import run_from_table  # noqa: E402

sys.exit(run_from_table(table, os.environ.get("YADE_BATCH", "")))
