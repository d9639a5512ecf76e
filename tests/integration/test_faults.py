"""Faults: numerical blow-ups are caught and recorded, kill -9 anywhere is recovered by
running ``make ccd`` again (finished runs kept byte for byte, nothing left running, no run computed
twice), damaged run files are detected and the run redone, and a run is deterministic.

All runs use the tiny preset (15 clumps, 0.1 s phases): a few seconds each.
"""
from __future__ import annotations

import fcntl
import gzip
import json
import os
import signal
import subprocess
import time

import pytest

from analysis.study import run_check

from analysis.study import run_files

pytestmark = pytest.mark.skipif(not os.path.exists("/usr/bin/yade-batch"), reason="YADE not installed")

BLOW_SCRIPT = '''"""Test-only drum script: run 1 gets a time step DT_FACTOR x its stable one (a numerical blow-up)."""
import builtins, os, runpy
from yade import O
from yade_scripts import drum_run
_build = drum_run.DrumRun.build
def build(self):
    _build(self)
    if int(self.params["run"]) == 1:
        O.dt *= float(os.environ["DT_FACTOR"])
drum_run.DrumRun.build = build
runpy.run_path(os.environ["DRUM_SCRIPT"], init_globals={"__builtins__": builtins}, run_name="__main__")
'''


def _runs(study, preset="tiny"):
    return study / "runs" / preset


def _summary(study, run, preset="tiny"):
    return run_files.read_summary(str(_runs(study, preset) / f"run{run:02d}"))


def _wait_running(study, run, proc, timeout=60.0):
    """Wait until run ``run`` is simulating (its progress.json exists)."""
    p = _runs(study) / f"run{run:02d}.partial" / "progress.json"
    t_end = time.time() + timeout
    while time.time() < t_end and proc.poll() is None:
        if p.exists():
            return
        time.sleep(0.05)
    raise AssertionError(f"run {run} never started simulating")


def _pgid(study, timeout=30.0) -> int:
    f = _runs(study) / ".batch.pgid"
    t_end = time.time() + timeout
    while time.time() < t_end:
        try:
            return int(f.read_text().split()[0])
        except (OSError, ValueError, IndexError):
            time.sleep(0.05)
    raise AssertionError("no .batch.pgid")


def _assert_group_gone(h, pgid, timeout=10.0):
    assert h.wait_for(lambda: not h.group_pids(pgid), timeout), \
        [h.cmdline(p) for p in h.group_pids(pgid)]


def test_blowup_is_stopped_and_recorded_while_other_runs_go_on(h, tiny_study, tmp_path):
    """dt = 10 x the preset's (2 Rayleigh times) for run 1 only, both runs through yade-batch."""
    script = tmp_path / "blow_drum.py"
    script.write_text(BLOW_SCRIPT)
    table = tmp_path / "all.table"
    assert h.cli("jobtable", "--study", str(tiny_study), "--preset", "tiny", "--out", str(table)).returncode == 0
    lines = table.read_text().splitlines()
    two = tmp_path / "two.table"
    two.write_text("\n".join([lines[0], lines[1], lines[27]]) + "\n")     # runs 1 and 27
    e = h.env()
    e.update(DT_FACTOR="10", DRUM_SCRIPT=str(h.ROOT / "yade_scripts" / "drum.py"))
    (tmp_path / "logs").mkdir()
    r = subprocess.run([h.PY, str(h.ROOT / "yade_scripts" / "batch.py"), "--jobs", "2", "--executable",
                        str(h.ROOT / "yade_scripts" / "yade_job.py"), "--log", str(tmp_path / "logs" / "@.log"),
                        "--plot-update", "0", "--disable-pynotify", str(two), str(script)],
                       env=e, cwd=h.ROOT, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stdout + r.stderr
    bad, good = _summary(tiny_study, 1), _summary(tiny_study, 27)
    assert bad["status"] == "failed"
    assert "blow-up" in bad["failure"] or "left the drum" in bad["failure"], bad["failure"]
    assert bad["phases"]["end_s"] <= 1.0                  # caught within a second of simulated time
    assert good["status"] in ("ok", "inconsistent") and good["failure"] is None
    assert run_check.check_run(str(_runs(tiny_study) / "run27")) is None


def test_overlap_limit_fails_the_run_and_make_ccd_reports_it(h, tmp_path):
    preset = h.TINY_PRESET.replace("[presets.tiny]", "[presets.tiny]\nmax_overlap_fraction = 1e-5")
    study = h.make_study(tmp_path / "study", preset)
    r = h.make("ccd", f"STUDY={study}", "PRESET=tiny", "RUNS=27", timeout=120)
    assert r.returncode == 2 and "Error 1" in r.stderr, r.stdout + r.stderr   # make: pipeline exit 1
    s = _summary(study, 27)
    assert s["status"] == "failed" and "exceeds 1e-05 r" in s["failure"]
    assert "run27 FAILED: overlap" in r.stdout


def test_kill9_of_a_job_then_rerun(h, tiny_study, tmp_path):
    proc = h.start_ccd(tiny_study, runs="27,28", jobs=1, log=tmp_path / "a.log")
    _wait_running(tiny_study, 28, proc)
    kept = h.tree_hash(_runs(tiny_study) / "run27")
    pgid = _pgid(tiny_study)
    job = [p for p in h.group_pids(pgid) if h.cmdline(p).split()[1:2] == [str(h.ROOT / "yade_scripts" / "yade_job.py")]]
    assert len(job) == 1, [(p, h._stat(p), h.cmdline(p)) for p in job]
    os.kill(job[0], signal.SIGKILL)
    assert proc.wait(60) == 1                         # run 28 reported failed
    assert "run28 FAILED" in (tmp_path / "a.log").read_text()
    _assert_group_gone(h, pgid)
    proc = h.start_ccd(tiny_study, runs="27,28", jobs=1, log=tmp_path / "b.log")
    assert proc.wait(120) == 0, (tmp_path / "b.log").read_text()
    assert h.tree_hash(_runs(tiny_study) / "run27") == kept
    assert _summary(tiny_study, 28) is not None


def test_kill9_of_yade_batch_lets_running_jobs_finish(h, tiny_study, tmp_path):
    proc = h.start_ccd(tiny_study, runs="27,28", jobs=1, log=tmp_path / "a.log")
    _wait_running(tiny_study, 27, proc)
    pgid = _pgid(tiny_study)
    os.kill(pgid, signal.SIGKILL)                     # yade-batch is its group's leader
    rc = proc.wait(120)
    log = (tmp_path / "a.log").read_text()
    assert "still running; waiting for them" in log, log
    _assert_group_gone(h, pgid)
    assert _summary(tiny_study, 27) is not None       # the running job finished its run
    assert rc == 1 and _summary(tiny_study, 28) is None
    kept = h.tree_hash(_runs(tiny_study) / "run27")
    r = h.make("ccd", f"STUDY={tiny_study}", "PRESET=tiny", "RUNS=27,28", "NO_REPORT=1", timeout=120)
    assert r.returncode == 0, r.stdout + r.stderr
    h.assert_run_kept(_runs(tiny_study) / "run27", kept)


def test_kill9_of_make_stops_everything_and_rerun_completes(h, tiny_study, tmp_path):
    proc = h.start_ccd(tiny_study, runs="27,28", jobs=1, use_make=True, log=tmp_path / "a.log")
    _wait_running(tiny_study, 28, proc)
    kept = h.tree_hash(_runs(tiny_study) / "run27")
    pgid = _pgid(tiny_study)
    pipeline = [p for p in h.descendants(proc.pid) if "-m analysis ccd" in h.cmdline(p)]
    proc.send_signal(signal.SIGKILL)
    proc.wait(10)
    _assert_group_gone(h, pgid)                       # yade-batch and its jobs
    assert h.wait_for(lambda: not any(os.path.exists(f"/proc/{p}") and h.cmdline(p) for p in pipeline), 10)
    assert "SIGTERM: stopped yade-batch" in (tmp_path / "a.log").read_text()
    r = h.make("ccd", f"STUDY={tiny_study}", "PRESET=tiny", "RUNS=27,28", "NO_REPORT=1", timeout=120)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "1 already finished, 1 to run" in r.stdout
    h.assert_run_kept(_runs(tiny_study) / "run27", kept)
    assert not (tiny_study / "report" / "tiny" / "report.md").exists()   # NO_REPORT=1: the runs alone


def test_kill9_of_the_pipeline_leftover_jobs_stopped_by_the_next(h, tiny_study, tmp_path):
    proc = h.start_ccd(tiny_study, runs="27,28", jobs=1, log=tmp_path / "a.log")
    _wait_running(tiny_study, 28, proc)
    kept = h.tree_hash(_runs(tiny_study) / "run27")
    pgid = _pgid(tiny_study)
    proc.kill()
    proc.wait(10)
    # yade-batch dies with the pipeline (PDEATHSIG); its job is left running, holding run 28's lock
    assert h.wait_for(lambda: pgid not in h.group_pids(pgid), 10)
    r = h.make("ccd", f"STUDY={tiny_study}", "PRESET=tiny", "RUNS=27,28", timeout=120)
    assert r.returncode == 0, r.stdout + r.stderr
    if h.group_pids(pgid) or "leftover" in r.stdout:   # the orphan may have finished first
        assert "stopped 1 leftover process" in r.stdout or "stopped 2 leftover process" in r.stdout, r.stdout
    _assert_group_gone(h, pgid)
    h.assert_run_kept(_runs(tiny_study) / "run27", kept)
    assert _summary(tiny_study, 28) is not None


def test_a_run_locked_by_another_process_is_not_started_twice(h, tiny_study, tmp_path):
    runs = _runs(tiny_study)
    runs.mkdir(parents=True)
    fd = os.open(runs / "run27.lock", os.O_RDWR | os.O_CREAT, 0o644)
    fcntl.flock(fd, fcntl.LOCK_EX)                    # as a live job of another pipeline would
    try:
        r = h.cli("ccd", "--study", str(tiny_study), "--preset", "tiny", "--runs", "27", "--no-report",
                  "--poll", "0.5", timeout=120)
    finally:
        os.close(fd)
    assert r.returncode == 1
    assert "run27 FAILED" in r.stdout and "being computed by another process" in r.stdout
    assert not (runs / "run27").exists() and not (runs / "run27.partial").exists()


def _flip_timeseries_value(folder):
    p = folder / "timeseries.csv"
    lines = p.read_text().splitlines()
    cells = lines[-1].split(",")
    cells[3] = f"{float(cells[3]) + 1.0:.6g}"        # one measured angle, +1 deg
    lines[-1] = ",".join(cells)
    p.write_text("\n".join(lines) + "\n")


def _truncate(name, keep=0.5):
    def f(folder):
        p = folder / name
        data = p.read_bytes()
        p.write_bytes(data[: int(len(data) * keep)])
    return f


def _derived_png_truncated(folder):
    """The cross-section picture the report draws into a run folder, damaged."""
    from analysis.report.runs_figures import cross_section_png
    cross_section_png(folder)
    _truncate("cross_section.png", 0.5)(folder)


def _flip_gzip_byte(folder):
    p = folder / "snapshot.csv.gz"
    data = bytearray(p.read_bytes())
    data[len(data) // 2] ^= 0xFF
    p.write_bytes(bytes(data))


def _flip_byte(name):
    def f(folder):
        p = folder / name
        data = bytearray(p.read_bytes())
        data[len(data) // 2] ^= 0xFF
        p.write_bytes(bytes(data))
    return f


def _edit_summary_keep_json_valid(folder):
    p = folder / "summary.json"
    s = json.loads(p.read_text())
    s["angle"]["mean_deg"] += 1.0
    p.write_text(json.dumps(s))


CORRUPTIONS = {
    "summary_truncated": _truncate("summary.json"),
    "summary_edited": _edit_summary_keep_json_valid,
    "timeseries_value_changed": _flip_timeseries_value,
    "timeseries_truncated": _truncate("timeseries.csv", 0.7),
    "snapshot_truncated": _truncate("snapshot.csv.gz", 0.6),
    "snapshot_byte_flipped": _flip_gzip_byte,
    "png_truncated": _derived_png_truncated,
    "frames_truncated": _truncate("frames.npz", 0.6),
    "frames_byte_flipped": _flip_byte("frames.npz"),
    "frames_missing": lambda folder: (folder / "frames.npz").unlink(),
}


def _finished_run(h, study, tmp_path):
    """Compute runs 27 and 28 (the two centre points) of the tiny preset once."""
    r = h.cli("ccd", "--study", str(study), "--preset", "tiny", "--runs", "27,28", "--no-report",
              "--poll", "0.5", timeout=120)
    assert r.returncode == 0, r.stdout + r.stderr
    return _runs(study)


@pytest.fixture(scope="module")
def finished(tmp_path_factory):
    """A study copy with runs 27 and 28 finished (shared by the tests below; copy before damaging)."""
    import conftest as h
    study = h.make_study(tmp_path_factory.mktemp("finished") / "study")
    _finished_run(h, study, None)
    return study


@pytest.mark.parametrize("name", sorted(CORRUPTIONS))
def test_each_damage_is_detected_and_set_aside(h, finished, tmp_path, name):
    import shutil
    from analysis.runs.pipeline import set_aside_bad_runs
    from analysis.runs.request import build_request
    study = tmp_path / "study"
    shutil.copytree(finished, study)
    folder = _runs(study) / "run27"
    assert run_check.check_run(str(folder)) is None
    CORRUPTIONS[name](folder)
    assert run_check.check_run(str(folder)) is not None
    import io
    out = io.StringIO()
    assert set_aside_bad_runs(build_request(str(study), "tiny", [27, 28]), out) == [27]
    assert not folder.exists() and len(list(_runs(study).glob("run27.bad-*"))) == 1
    assert "it will be computed again" in out.getvalue()


def test_stale_run_is_set_aside(h, finished, tmp_path):
    """A valid run whose parameters no longer match the study (levels edited) is not reused."""
    import io
    import shutil
    from analysis.runs.pipeline import set_aside_bad_runs
    from analysis.runs.request import build_request
    study = tmp_path / "study"
    shutil.copytree(finished, study)
    toml = study / "study.toml"
    toml.write_text(toml.read_text().replace("levels = [1.178e6, 3.0e6, 6.0e6, 9.0e6, 1.082e7]",
                                             "levels = [2.178e6, 4.0e6, 7.0e6, 10.0e6, 1.182e7]"))
    out = io.StringIO()
    assert set_aside_bad_runs(build_request(str(study), "tiny", [27, 28]), out) == [27, 28]
    assert "shear_modulus" in out.getvalue()


def test_damaged_and_half_published_runs_are_redone_identically(h, finished, tmp_path):
    """Run 27's timeseries gets one angle changed and run 28 is put back to ``run28.partial`` with
    its complete summary (publish never happened): ``make ccd`` redoes both, and each redone run
    is byte-identical in its angle series and snapshot to the first computation (determinism:
    same study, seed, thread count and machine)."""
    import shutil
    study = tmp_path / "study"
    shutil.copytree(finished, study)
    runs = _runs(study)
    first = {r: ((runs / r / "timeseries.csv").read_text(),
                 gzip.decompress((runs / r / "snapshot.csv.gz").read_bytes())) for r in ("run27", "run28")}
    _flip_timeseries_value(runs / "run27")
    os.replace(runs / "run28", runs / "run28.partial")
    r = h.make("ccd", f"STUDY={study}", "PRESET=tiny", "RUNS=27,28", "NO_REPORT=1", timeout=120)
    assert r.returncode == 0, r.stdout + r.stderr
    # caught by the per-file sha256 in the summary (or, for runs written without it, the angle cross-check)
    assert ("run27: timeseries.csv: sha256 differs" in r.stdout or "run27: timeseries.csv mean angle" in r.stdout)
    assert "it will be computed again" in r.stdout
    assert "0 already finished, 2 to run" in r.stdout
    for run, (ts, snap) in first.items():
        assert run_check.check_run(str(runs / run)) is None
        assert (runs / run / "timeseries.csv").read_text() == ts, run
        assert gzip.decompress((runs / run / "snapshot.csv.gz").read_bytes()) == snap, run
