"""A full disk and a folder that cannot be written, on real small tmpfs mounts: one line naming
the folder and what is missing, exit 2, nothing finished damaged, nothing started, and the same command completes
once the cause is gone. Needs root to mount (CI runs as root); elsewhere the tests skip, and in CI (CI=true) a
mount that cannot be made fails instead of skipping."""
import os
import shutil
import subprocess
import sys

import pytest

from conftest import env, make_study as make_tiny_study
from analysis.paths import ROOT
from analysis.study import run_files
from tests.synthetic.fake_runs import T2, table2_study


def _mount(path, size="1m", ro=False):
    path.mkdir(parents=True, exist_ok=True)
    opts = f"size={size}" + (",ro" if ro else "")
    r = subprocess.run(["mount", "-t", "tmpfs", "-o", opts, "tmpfs", str(path)], capture_output=True, text=True)
    if r.returncode != 0:
        why = f"cannot mount a tmpfs here ({r.stderr.strip() or r.returncode})"
        if os.environ.get("CI"):
            pytest.fail(why)
        pytest.skip(why)


@pytest.fixture
def mounts():
    made = []

    def mount(path, **kw):
        _mount(path, **kw)
        made.append(path)
        return path
    yield mount
    for p in reversed(made):
        subprocess.run(["umount", "-l", str(p)], capture_output=True)


def _fill(path):
    """Fill the tmpfs at ``path`` to the last byte (files filler, filler2)."""
    for name, chunk in (("filler", 65536), ("filler2", 1)):
        fd = os.open(path / name, os.O_WRONLY | os.O_CREAT, 0o644)
        try:
            while True:
                os.write(fd, b"\0" * chunk)
        except OSError:
            pass
        finally:
            os.close(fd)


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "analysis", *args], cwd=ROOT, env=env(), capture_output=True,
                          text=True, timeout=300)


def _one_line(r, *words):
    assert r.returncode == 2, r.stdout[-2000:] + r.stderr[-2000:]
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and "Traceback" not in r.stderr and lines[0].startswith("error:"), r.stderr[-3000:]
    for w in words:
        assert w in lines[0], lines[0]
    return lines[0]


def test_a_full_runs_disk_is_refused_before_anything_starts(tmp_path, mounts):
    study = make_tiny_study(tmp_path / "study")
    runs = mounts(study / "runs", size="1m")
    # room, but not for what the runs need (their measured bytes, plus the margin for results and report)
    r = _cli("ccd", "--study", str(study), "--preset", "tiny", "--runs", "27,28", "--jobs", "1")
    _one_line(r, str(runs / "tiny"), "MB free", "2 pending run(s)", "nothing was started")
    assert not (runs / "tiny" / ".pipeline.lock").exists() and not (runs / "tiny" / "run27.partial").exists()
    # no room at all: the write probe says so
    _fill(runs)
    r = _cli("ccd", "--study", str(study), "--preset", "tiny", "--runs", "27,28", "--jobs", "1")
    _one_line(r, str(runs / "tiny"), "No space left on device", "nothing was started")
    r = _cli("calibrate", "--study", str(study), "--preset", "tiny")
    assert r.returncode == 2 and "Traceback" not in r.stderr
    os.unlink(runs / "filler")                       # room again: the same command goes
    os.unlink(runs / "filler2")
    subprocess.run(["umount", "-l", str(runs)], check=True)
    r = _cli("ccd", "--study", str(study), "--preset", "tiny", "--runs", "27", "--jobs", "1", "--poll", "0.5",
             "--no-report")
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]
    assert run_files.read_summary(str(study / "runs" / "tiny" / "run27")) is not None


def test_a_read_only_runs_folder_is_refused_in_one_line(tmp_path, mounts):
    study = make_tiny_study(tmp_path / "study")
    ro = mounts(study / "runs", ro=True)
    r = _cli("ccd", "--study", str(study), "--preset", "tiny", "--runs", "27", "--jobs", "1")
    _one_line(r, str(ro), "cannot write there", "Read-only file system")
    r = _cli("confirm", "--study", str(study), "--preset", "tiny")
    assert r.returncode == 2 and "Traceback" not in r.stderr


def test_a_full_report_disk_fails_in_one_line_and_damages_nothing(tmp_path, mounts):
    """The report folder fills while the report is written: one line, the report that was there before (and
    the results) left as they were, no temporary file left behind; once room is made, the same command writes it."""
    (tmp_path / "s").mkdir()
    study = table2_study(tmp_path / "s")            # Table 2 as fake runs: 21 failed, the * runs inconsistent
    rep = mounts(study / "report" / "smoke", size="256k")
    (rep / "report.md").write_text("the previous report\n")
    _fill(rep)
    r = _cli("report", "--study", str(study), "--preset", "smoke")
    _one_line(r, str(rep), "No space left on device")
    assert (rep / "report.md").read_text() == "the previous report\n"
    assert not [p for p in os.listdir(rep) if ".tmp" in p]
    os.unlink(rep / "filler")
    os.unlink(rep / "filler2")
    subprocess.run(["umount", "-l", str(rep)], check=True)
    shutil.rmtree(rep, ignore_errors=True)
    r = _cli("report", "--study", str(study), "--preset", "smoke")
    assert r.returncode == 0, r.stderr[-2000:]
    assert "Table 2" in (study / "report" / "smoke" / "report.md").read_text()


def test_a_full_results_disk_fails_in_one_line_and_damages_nothing(tmp_path, mounts):
    """The results folder is full when the runs are collected (``collect``, and ``ccd --collect-only``, the end of
    ``make ccd`` and the SLURM collect job):
    one line naming it, the results table that was there left as it was, no temporary file; once room is made,
    the same command writes the table of every run."""
    (tmp_path / "s").mkdir()
    study = table2_study(tmp_path / "s")            # Table 2 as fake runs: 21 failed, the * runs inconsistent
    res = mounts(study / "results" / "smoke", size="256k")
    (res / "results.csv").write_text("run,phi\n1,40.0\n")
    _fill(res)
    for verb in (["collect"], ["ccd", "--collect-only"]):
        r = _cli(*verb, "--study", str(study), "--preset", "smoke")
        _one_line(r, str(res), "No space left on device")
        assert (res / "results.csv").read_text() == "run,phi\n1,40.0\n"
        assert not [p for p in os.listdir(res) if ".tmp" in p]
    os.unlink(res / "filler")
    os.unlink(res / "filler2")
    r = _cli("collect", "--study", str(study), "--preset", "smoke")
    assert r.returncode == 0, r.stderr[-2000:]
    with open(res / "results.csv") as f:
        assert sum(1 for _ in f) == 1 + len(T2)
