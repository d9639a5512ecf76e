"""analysis.model.run_stats: the phase rules (what the YADE drum and the LIGGGHTS driver both call after each
sample), a run's flags, status and angle statistics, from hand-made samples and the paper preset (no YADE)."""
import math

import numpy as np
import pytest

from analysis.model import run_stats
from analysis.paths import STUDIES
from analysis.study.definition import load_study
from analysis.study.presets import preset_settings

PAPER = preset_settings(load_study(STUDIES / "acerola_ccd"), "paper")   # 0.04 s samples, 0.4 s windows


def rows(angles, wall=1.0, phase="measure", com=None):
    com = angles if com is None else com
    return [{"phase": phase, "angle_deg": a, "com_angle_deg": c, "wall_rotation_ratio": wall}
            for a, c in zip(angles, com)]


def test_statistics_are_of_the_measuring_phase_magnitudes():
    """Signed angles -50, -52, -54 deg (the surface rises the other way) -> 52 +- 2 (ddof 1), SE 2/sqrt(3);
    spin-up samples do not count."""
    r = rows([10.0, 20.0], phase="spinup") + rows([-50.0, -52.0, -54.0], com=[-40.0, -41.0, -42.0])
    angle, com = run_stats.angle_statistics(r)
    assert angle["mean_deg"] == pytest.approx(52.0) and angle["std_deg"] == pytest.approx(2.0)
    assert angle["se_deg"] == pytest.approx(2.0 / math.sqrt(3)) and angle["n_samples"] == 3
    assert com["mean_deg"] == pytest.approx(41.0) and com["std_deg"] == pytest.approx(1.0)


def test_unreadable_samples_are_left_out_and_flagged_past_20_percent():
    r = rows([50.0, np.nan, 52.0, 54.0, 56.0])                  # 1 of 5 unreadable: 80 %, not flagged
    assert run_stats.angle_statistics(r)[0]["n_samples"] == 4
    assert run_stats.run_flags(r, [], 0.5) == []
    r2 = rows([50.0, np.nan, np.nan, 54.0, 56.0])              # 60 % readable
    assert run_stats.run_flags(r2, [], 0.5) == ["free surface unreadable in more than 20 % of samples"]


def test_a_slipping_bed_is_flagged_inconsistent_and_a_failure_wins():
    r = rows([50.0, 51.0], wall=0.12)
    flags = run_stats.run_flags(r, ["bed not settled at t=2.00 s"], slip_ratio=0.5)
    assert flags == ["bed not settled at t=2.00 s", "bed slips on the wall: wall-layer rotation 0.12 of the drum's"]
    assert run_stats.run_status(None, flags) == "inconsistent"
    assert run_stats.run_status("overlap 0.30 r exceeds 0.25 r at t=1.000 s", flags) == "failed"
    assert run_stats.run_status(None, []) == "ok"


def test_no_measuring_phase_gives_no_angle_and_no_new_flag():
    r = rows([40.0], phase="spinup")
    angle, com = run_stats.angle_statistics(r)
    assert angle["mean_deg"] is None and angle["se_deg"] is None and com["mean_deg"] is None
    assert math.isnan(run_stats.wall_rotation_ratio(r)) and run_stats.run_flags(r, ["x"], 0.5) == ["x"]


def test_settled_below_the_kinetic_energy_of_627_clumps_at_1_cm_per_s():
    """1/2 m (0.01 m/s)^2 per clump (paper preset: settle_speed 0.01 m/s, settle 0.1-1.0 s)."""
    mass = 1.0e-4
    limit = run_stats.settle_energy_limit(mass, 627, PAPER)
    assert limit == pytest.approx(0.5 * mass * 0.01 ** 2 * 627)
    assert run_stats.settle_verdict(0.6, 0.99 * limit, limit, PAPER) == "settled"
    assert run_stats.settle_verdict(0.6, 1.01 * limit, limit, PAPER) is None
    assert run_stats.settle_verdict(0.05, 0.0, limit, PAPER) is None                  # before settle_min_time
    assert run_stats.settle_verdict(1.0, 10 * limit, limit, PAPER) == "unsettled"     # settle_max_time


def test_steady_after_two_agreeing_windows_of_0_4_s():
    rng = np.random.default_rng(0)
    flat = list(50 + 0.1 * rng.standard_normal(40))
    # two 10-sample windows (0.4 s at 0.04 s) are needed: 19 samples are not enough, 20 are
    assert run_stats.steady_verdict(flat[:19], 0.76, PAPER) is None
    assert run_stats.steady_verdict(flat[:20], 0.80, PAPER) == "steady"
    assert run_stats.steady_verdict(flat[:20], 0.40, PAPER) is None                   # before spinup_min_time 0.5
    # a bed still rising by 0.5 deg per sample is not steady, and is given up at spinup_max_time 2.5 s
    rising = [30 + 0.5 * k for k in range(62)]
    assert run_stats.steady_verdict(rising[:40], 1.60, PAPER) is None
    assert run_stats.steady_verdict(rising, 2.5, PAPER) == "not steady"
    assert run_stats.steady_verdict(rising, 2.5 - 1e-12, PAPER) == "not steady"       # sample times carry rounding


def test_measure_stops_at_half_a_degree_after_one_second_or_at_two():
    quiet = [50.0 + 0.2 * (-1) ** k for k in range(25)]
    assert not run_stats.measure_done(quiet[:24], 0.96, PAPER)      # measure_min_time 1.0 s
    assert run_stats.measure_done(quiet, 1.0, PAPER)
    noisy = [50.0 + 8.0 * (-1) ** k for k in range(26)]
    assert not run_stats.measure_done(noisy, 1.04, PAPER)           # SE 1.6 deg > 0.5
    assert run_stats.measure_done(noisy, 2.0, PAPER)                # measure_max_time 2.0 s


def test_phase_angles_are_that_phase_s_in_order_with_nan_kept():
    r = rows([10.0, 20.0], phase="spinup") + rows([50.0, np.nan, 52.0]) + [{"phase": "measure"}]
    assert run_stats.phase_angles(r, "spinup") == [10.0, 20.0]
    got = run_stats.phase_angles(r, "measure")
    assert got[0] == 50.0 and np.isnan(got[1]) and got[2] == 52.0 and np.isnan(got[3]) and len(got) == 4
