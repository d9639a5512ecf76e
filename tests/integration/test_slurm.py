"""``make ccd SCHEDULER=slurm`` against a real slurmctld/slurmd started here.

A private single-node SLURM (tests/integration/slurm_cluster.py: generated munge key, munged, slurmctld,
slurmd, all in a temporary folder) runs for the module and is stopped afterwards, with nothing of it left
running. On copies of the study: the dry-run scripts; the tiny preset submitted through make, waited for
and compared with the local path on the same runs (same seed -> same summary, same results and report);
one array task cancelled mid-run, then a resubmission that computes that run alone; bad input.
"""
from __future__ import annotations

import csv
import gzip
import json
import os
import re
import shutil
import subprocess
import tempfile
import time
from pathlib import Path

import pytest

from analysis.runs import calibrate
from analysis.study.definition import load_study
from conftest import PY, ROOT, env, make_study, tree_hash, wait_for
from slurm_cluster import SlurmCluster, SlurmUnavailable
from tests.synthetic import calibration_oracles as oracles
from tests.synthetic.fake_calibration import fake_launcher, PRESET as CAL_PRESET, study_with_ccd

pytestmark = pytest.mark.skipif(not os.path.exists("/usr/bin/yade-batch"), reason="YADE not installed")

VARYING = ("wall_time_s", "date", "host", "machine")      # provenance that legitimately differs between paths


@pytest.fixture(scope="module")
def slurm():
    """A running one-node SLURM for this module; skips with the daemons' own words when it cannot start."""
    base = Path(tempfile.mkdtemp(prefix="ccd-slurm-"))
    cluster = SlurmCluster(base)
    try:
        cluster.start()
    except SlurmUnavailable as exc:
        shutil.rmtree(base, ignore_errors=True)
        pytest.skip(f"SLURM cannot start here: {exc}")
    yield cluster
    left = cluster.stop()
    daemons = [p.pid for p in cluster.procs.values() if p.poll() is None]
    assert not left and not daemons, f"left running: {[(p, _cmd(p)) for p in left + daemons]}"
    shutil.rmtree(base, ignore_errors=True)


def _cmd(pid: int) -> str:
    try:
        return Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")
    except OSError:
        return ""


def _env(cluster: SlurmCluster | None = None, **extra) -> dict:
    e = env()
    for k in [k for k in e if k.startswith(("SBATCH_", "SLURM_"))]:
        del e[k]
    if cluster is not None:
        e["SLURM_CONF"] = str(cluster.conf)
    e.update(extra)
    return e


def _make(*args: str, cluster=None, timeout: float = 600, **extra) -> subprocess.CompletedProcess:
    return subprocess.run(["make", "--no-print-directory", f"PYTHON={PY}", *args], cwd=ROOT,
                          env=_env(cluster, **extra), capture_output=True, text=True, timeout=timeout)


def _ccd(*args: str, cluster=None, timeout: float = 600, **extra) -> subprocess.CompletedProcess:
    return subprocess.run([PY, "-m", "analysis", "ccd", *args], cwd=ROOT, env=_env(cluster, **extra),
                          capture_output=True, text=True, timeout=timeout)


def _scripts(text: str) -> dict[str, str]:
    """The '# ---- <path>' sections of a dry run: {'array': ..., 'collect': ...}."""
    parts = re.split(r"(?m)^# ---- (\S+)\n", text)
    out = {}
    for path, body in zip(parts[1::2], parts[2::2]):
        out["array" if path.endswith("array.sbatch") else "collect"] = body
    return out


def _directive(script: str, name: str) -> str | None:
    m = re.search(rf"(?m)^#SBATCH --{name}=(\S+)$", script)
    return m.group(1) if m else None


def _minutes(limit: str) -> float:
    days, _, hms = limit.rpartition("-")
    h, m, s = (int(x) for x in hms.split(":"))
    return (int(days) if days else 0) * 1440 + h * 60 + m + s / 60


def _mb(mem: str) -> float:
    return float(mem[:-1]) * {"M": 1, "G": 1024}[mem[-1]]


# ------------------------------------------------------------------------------------------ no cluster needed
def test_dry_run_prints_the_scripts_it_would_submit_and_changes_nothing(tmp_path):
    study = make_study(tmp_path / "study")
    before = tree_hash(study)
    r = _make("ccd-dry", f"STUDY={study}", "PRESET=tiny", "RUNS=3,27,28", "THREADS=2", "PARTITION=short",
              "ACCOUNT=dem-group", timeout=120)
    assert r.returncode == 0, r.stderr
    assert tree_hash(study) == before and not (study / "runs").exists()
    sc = _scripts(r.stdout)
    arr, col = sc["array"], sc["collect"]
    # one task per job-table line: centre points first (lines 2, 3), then run 3 (line 4)
    assert _directive(arr, "array") == "2-4"
    assert re.findall(r"(?m)^\s+(\d+)\) RUN=(run\d\d) ;;$", arr) == [("2", "run27"), ("3", "run28"), ("4", "run03")]
    assert _directive(arr, "cpus-per-task") == "2"
    assert _directive(arr, "partition") == _directive(col, "partition") == "short"
    assert _directive(arr, "account") == _directive(col, "account") == "dem-group"
    assert 5 <= _minutes(_directive(arr, "time")) <= 15            # the tiny preset: a few minutes
    assert _mb(_directive(arr, "mem")) >= 2 * 324                    # measured peak of a tiny job: 324 MB
    assert _directive(arr, "output").startswith(str(study / "runs" / "tiny" / "logs") + "/")
    table = study / "runs" / "tiny" / "slurm" / "jobs.table"
    launch = (f"YADE_BATCH={table}:${{SLURM_ARRAY_TASK_ID}} PYTHONPATH={ROOT} OMP_NUM_THREADS=2 \\\n"
              f"  {PY} {ROOT}/yade_scripts/yade_job.py --threads=2 -x {ROOT}/yade_scripts/drum.py "
              f"> {study}/runs/tiny/logs/${{RUN}}.log 2>&1")
    assert launch in arr
    code = "\n".join(ln for ln in arr.splitlines() if not ln.startswith("#"))
    assert "eval" not in code and "yade-batch" not in code and "/usr/bin/yade " not in code
    assert f"--study {study} --preset tiny --runs 3,27,28 --threads 2 --collect-only" in col
    assert "--dependency=afterany:<array job id>" in r.stdout
    for name, text in sc.items():                                   # both are valid bash
        p = tmp_path / f"{name}.sbatch"
        p.write_text(text)
        assert subprocess.run(["bash", "-n", str(p)]).returncode == 0, name
    # no partition/account unless asked; SLURM_PARTITION from the environment is used
    plain = _scripts(_make("ccd-dry", f"STUDY={study}", "PRESET=tiny", "RUNS=27", timeout=120).stdout)
    assert _directive(plain["array"], "partition") is None and _directive(plain["array"], "account") is None
    envp = _scripts(_make("ccd-dry", f"STUDY={study}", "PRESET=tiny", "RUNS=27", timeout=120,
                          SLURM_PARTITION="long").stdout)
    assert _directive(envp["array"], "partition") == "long"
    # the paper preset: at least the slowest measured paper run (2573 s on 1 thread), at most a day
    paper = _scripts(_make("ccd-dry", f"STUDY={study}", "PRESET=paper", timeout=120).stdout)["array"]
    assert _directive(paper, "array") == "2-29"
    assert 2573 / 60 <= _minutes(_directive(paper, "time")) <= 24 * 60
    assert _mb(_directive(paper, "mem")) >= 2 * 334                 # measured peak of a paper job: 334 MB


@pytest.mark.parametrize("args, words", [
    (("--scheduler", "pbs"), ("--scheduler", "'pbs'", "local, slurm")),
    (("--dry-run",), ("--dry-run", "--scheduler slurm")),
    (("--wait",), ("--wait", "--scheduler slurm")),
    (("--scheduler", "slurm", "--dry-run", "--partition", "a;b"), ("--partition", "'a;b'")),
    (("--scheduler", "slurm", "--dry-run", "--threads", "0"), ("--threads", "0")),
])
def test_bad_scheduler_input_is_one_line_and_exit_2(tmp_path, args, words):
    study = make_study(tmp_path / "study")
    before = tree_hash(study)
    r = _ccd("--study", str(study), "--preset", "tiny", *args, timeout=60)
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 2 and len(lines) == 1 and lines[0].startswith("error: "), r.stderr
    assert all(w in lines[0] for w in words), lines[0]
    assert tree_hash(study) == before


def test_make_ccd_unknown_scheduler_and_no_sbatch_exit_2(tmp_path):
    study = make_study(tmp_path / "study")
    r = _make("ccd", f"STUDY={study}", "PRESET=tiny", "SCHEDULER=pbs", timeout=60)
    errs = [ln for ln in r.stderr.splitlines() if ln.startswith("error:")]
    assert r.returncode == 2 and len(errs) == 1 and "'pbs'" in errs[0], r.stderr
    bare = Path(tmp_path / "bin")                                   # a PATH without sbatch
    bare.mkdir()
    r = _ccd("--study", str(study), "--preset", "tiny", "--scheduler", "slurm", timeout=60, PATH=str(bare))
    assert r.returncode == 2 and r.stderr.strip().count("\n") == 0 and "'sbatch' not found" in r.stderr, r.stderr
    assert not (study / "runs").exists()


# ------------------------------------------------------------------------------------------ on the cluster
def _summary(study: Path, preset: str, run: int) -> dict:
    return json.loads((study / "runs" / preset / f"run{run:02d}" / "summary.json").read_text())


def _rows(path: Path) -> list[dict]:
    with open(path, newline="") as f:
        return [{k: v for k, v in row.items() if k not in VARYING} for row in csv.DictReader(f)]


def _report(study: Path, preset: str) -> list[str]:
    text = (study / "report" / preset / "report.md").read_text().replace(str(study), "<study>")
    return [ln for ln in text.splitlines() if not re.match(r"^\| (dates|wall time, total|hosts|machine) ", ln)]


def test_tiny_study_through_make_slurm_matches_the_local_path(slurm, tmp_path):
    """Runs 27 and 1 through `make ccd SCHEDULER=slurm WAIT=1`, then the same runs locally. The tiny preset: the
    comparison is byte for byte, which a bigger bed would not make more telling, only slower."""
    s_study = make_study(tmp_path / "slurm_study")
    l_study = make_study(tmp_path / "local_study")
    t0 = time.time()
    r = _make("ccd", "SCHEDULER=slurm", f"STUDY={s_study}", "PRESET=tiny", "RUNS=27,1", "WAIT=1", cluster=slurm)
    t_slurm = time.time() - t0
    out = r.stdout + r.stderr
    assert "2 runs, 0 already finished, 2 to submit" in out and "tasks 2-3" in out, out
    m = re.search(r"collect job (\d+) ended", out)
    assert m, out
    rc_file = s_study / "runs" / "tiny" / "logs" / f"collect-{m.group(1)}.rc"
    assert r.returncode == int(rc_file.read_text()), out             # --wait returns the collect job's status
    assert slurm.jobs() == []                                       # array and collect ended
    t0 = time.time()
    loc = _ccd("--study", str(l_study), "--preset", "tiny", "--runs", "27,1", "--jobs", "2", "--poll", "2")
    t_local = time.time() - t0
    assert loc.returncode == r.returncode, loc.stdout[-2000:]
    for run in (27, 1):
        a, b = _summary(s_study, "tiny", run), _summary(l_study, "tiny", run)
        assert a["seed"] == b["seed"] == 20260613 + run
        assert a["angle"] == b["angle"] and a["steps"] == b["steps"] and a["status"] == b["status"]
        assert a["job"].endswith(f"runs/tiny/slurm/jobs.table:{2 if run == 27 else 3}")
        ra, rb = (st / "runs" / "tiny" / f"run{run:02d}" for st in (s_study, l_study))
        assert (ra / "timeseries.csv").read_bytes() == (rb / "timeseries.csv").read_bytes()
        assert gzip.decompress((ra / "snapshot.csv.gz").read_bytes()) == \
            gzip.decompress((rb / "snapshot.csv.gz").read_bytes())
        assert (s_study / "runs" / "tiny" / "logs" / f"run{run:02d}.log").stat().st_size > 0
    rows = _rows(s_study / "results" / "tiny" / "results.csv")
    assert rows == _rows(l_study / "results" / "tiny" / "results.csv") and len(rows) == 28
    assert _report(s_study, "tiny") == _report(l_study, "tiny")
    print(f"tiny runs 27+1: SLURM {t_slurm:.0f} s, local {t_local:.0f} s")


def _live(cluster) -> bool:
    return bool(cluster.jobs())


def test_cancelled_task_then_resubmission_completes_without_rerunning(slurm, tmp_path):
    study = make_study(tmp_path / "study")
    runs = study / "runs" / "tiny"
    first = _ccd("--study", str(study), "--preset", "tiny", "--runs", "27,1,2", "--scheduler", "slurm",
                 cluster=slurm, timeout=60)
    assert first.returncode == 0, first.stderr
    sub = json.loads((runs / "slurm" / "submissions.jsonl").read_text().splitlines()[-1])
    assert sub["lines"] == {"27": 2, "1": 3, "2": 4}
    # a second submission while these jobs are queued or running is refused
    again = _ccd("--study", str(study), "--preset", "tiny", "--runs", "27,1,2", "--scheduler", "slurm",
                 cluster=slurm, timeout=60)
    assert again.returncode == 2 and "still queued or running" in again.stderr, again.stderr
    # cancel run 1's task (line 3) while it simulates
    progress = runs / "run01.partial" / "progress.json"
    assert wait_for(progress.exists, 120, step=0.02), slurm.jobs()
    # the teardown's "nothing left" check sees job processes: the running launchers are the cluster's
    assert any("yade_job.py" in _cmd(p) for p in slurm.processes()), [_cmd(p) for p in slurm.processes()]
    r = slurm.run("scancel", f"{sub['array_job']}_3")
    assert r.returncode == 0, r.stderr
    assert not (runs / "run01").exists()                            # it had not finished
    assert wait_for(lambda: not _live(slurm), 180, step=0.5), slurm.jobs()
    rc = (runs / "logs" / f"collect-{sub['collect_job']}.rc").read_text().strip()
    log = (runs / "logs" / f"collect-{sub['collect_job']}.log").read_text()
    assert rc == "1" and "run01 FAILED" in log and "2 of 3 runs done" in log, log
    st = _make("ccd-status", "SCHEDULER=slurm", f"STUDY={study}", "PRESET=tiny", "RUNS=27,1,2", cluster=slurm)
    assert re.search(rf"run01  FAILED .*job {sub['array_job']}_3 CANCELLED", st.stdout), st.stdout
    assert "runs done 2/3" in st.stdout and "failed 1" in st.stdout, st.stdout
    kept = {r: tree_hash(runs / f"run{r:02d}") for r in (27, 2)}
    stamps = {p: p.stat().st_mtime_ns for r in (27, 2) for p in (runs / f"run{r:02d}").iterdir()}
    # resubmit: only run 1 (line 3) is submitted, and the study completes
    r = _make("ccd", "SCHEDULER=slurm", f"STUDY={study}", "PRESET=tiny", "RUNS=27,1,2", "WAIT=1", cluster=slurm)
    out = r.stdout + r.stderr
    assert "3 runs, 2 already finished, 1 to submit" in out and "(tasks 3)" in out, out
    assert r.returncode == 0 and "finished: 3 of 3 runs done" in out and "0 failed" in out, out
    sub2 = json.loads((runs / "slurm" / "submissions.jsonl").read_text().splitlines()[-1])
    assert sub2["lines"] == {"1": 3}
    assert sorted(p.name for p in (runs / "logs").glob(f"slurm-{sub2['array_job']}_*.out")) == \
        [f"slurm-{sub2['array_job']}_3.out"]
    assert {r: tree_hash(runs / f"run{r:02d}") for r in (27, 2)} == kept
    assert {p: p.stat().st_mtime_ns for p in stamps} == stamps      # finished runs were not touched
    assert _summary(study, "tiny", 1)["seed"] == 20260613 + 1
    assert (study / "results" / "tiny" / "results.csv").exists() and (study / "report" / "tiny" / "report.md").exists()
    assert slurm.jobs() == []


def test_confirm_through_slurm_runs_the_set_as_locally_and_reports_it(slurm, tmp_path):
    """make confirm SCHEDULER=slurm: the calibrated set (surface = the fake Table 2 runs of preset tiny) as a
    one-task array through the safe launcher, then the collect job's report; the dry run before it writes
    nothing; the same set run locally gives the same summary (same seed, same fill)."""
    from tests.synthetic.fake_runs import T2, write_fake_run
    studies = {}
    for name in ("slurm", "local"):
        d = make_study(tmp_path / name)
        for r in T2.itertuples():
            if r.run != 21:
                write_fake_run(d, r.run, r.phi, r.phi_sd, preset="tiny")
        studies[name] = d
    s_study, l_study = studies["slurm"], studies["local"]
    dry = _make("confirm", "SCHEDULER=slurm", "DRY_RUN=1", f"STUDY={s_study}", "PRESET=tiny")
    assert dry.returncode == 0, dry.stdout + dry.stderr
    assert "1 runs, 0 already finished, 1 to submit" in dry.stdout and "RUN=confirm01 ;;" in dry.stdout
    assert "-m analysis confirm --study" in dry.stdout and "--collect-only" in dry.stdout
    assert not (s_study / "runs" / "tiny" / "confirm.json").exists() and not (s_study / "runs" / "tiny" / "slurm").exists()
    r = _make("confirm", "SCHEDULER=slurm", "WAIT=1", f"STUDY={s_study}", "PRESET=tiny", cluster=slurm)
    assert r.returncode == 0, (r.stdout + r.stderr)[-3000:]
    assert slurm.jobs() == []
    runs = s_study / "runs" / "tiny"
    a = json.loads((runs / "confirm01" / "summary.json").read_text())
    assert a["run"] == 901 and a["job"].endswith("runs/tiny/slurm/confirm.table:2")
    assert (runs / "logs" / "confirm01.log").stat().st_size > 0
    assert "| confirm01 |" in (s_study / "report" / "tiny" / "report.md").read_text()
    loc = _make("confirm", f"STUDY={l_study}", "PRESET=tiny", "JOBS=1", "NO_REPORT=1")    # the run is compared
    assert loc.returncode == 0, (loc.stdout + loc.stderr)[-3000:]
    b = json.loads((l_study / "runs" / "tiny" / "confirm01" / "summary.json").read_text())
    assert a["seed"] == b["seed"] and a["angle"] == b["angle"] and a["steps"] == b["steps"]


def _calibrate_in_child(study: str, launcher: str, env_vars: dict) -> None:
    """A make calibrate SCHEDULER=slurm process (forked), for the test below to stop mid-round."""
    os.environ.clear()
    os.environ.update(env_vars)
    calibrate.calibrate_preset(study, CAL_PRESET, budget=2, batch=2, poll_s=0.2, launcher=launcher, check=False,
                               scheduler="slurm", out=open(os.devnull, "w"))


def test_calibrate_through_slurm_runs_each_round_as_one_array_and_a_resumed_loop_waits_for_it(slurm, tmp_path,
                                                                                              monkeypatch, capsys):
    """make calibrate SCHEDULER=slurm with a stand-in drum job (the analytic oracle, tests/synthetic/fake_calibration):
    a loop stopped while its first round's array runs leaves that array queued; the loop started again waits for
    it instead of submitting the round twice, then submits round 2 as its own array; each round's collect job
    writes the calibration report and exits 0."""
    import multiprocessing
    study = study_with_ccd(tmp_path)
    runs = study / "runs" / CAL_PRESET
    fake = fake_launcher(tmp_path)
    for k, v in _env(slurm, FAKE_SLEEP="2").items():
        monkeypatch.setenv(k, v)
    for k in [k for k in os.environ if k.startswith(("SBATCH_", "SLURM_")) and k != "SLURM_CONF"]:
        monkeypatch.delenv(k)
    child = multiprocessing.get_context("fork").Process(target=_calibrate_in_child,
                                                         args=(str(study), str(fake), dict(os.environ)))
    child.start()
    subs_file = runs / "slurm" / "submissions.jsonl"
    assert wait_for(subs_file.exists, 60, step=0.1), slurm.jobs()
    child.terminate()                              # the loop's process stops; its array goes on in SLURM
    child.join(10)
    assert _live(slurm) and not (runs / "calib01").exists()
    stop = calibrate.calibrate_preset(str(study), CAL_PRESET, budget=4, batch=2, poll_s=0.2, launcher=fake,
                                      check=False, scheduler="slurm")
    out = capsys.readouterr().out
    assert stop == "budget", out
    assert "resuming round 1: calib01, calib02" in out and "still queued or running: waiting for them" in out, out
    subs = [json.loads(ln) for ln in subs_file.read_text().splitlines()]
    assert [sorted(s["lines"]) for s in subs] == [["701", "702"], ["703", "704"]]      # each round once
    for s in subs:
        tasks = sorted(p.name for p in (runs / "logs").glob(f"slurm-{s['array_job']}_*.out"))
        assert tasks == [f"slurm-{s['array_job']}_{line}.out" for line in (2, 3)], tasks
        assert (runs / "logs" / f"collect-{s['collect_job']}.rc").read_text().strip() == "0"
    ledger = json.loads((runs / "calibrate.json").read_text())
    outcome = [o for r in ledger["rounds"] for o in r["outcome"]]
    assert [o["name"] for o in outcome] == ["calib01", "calib02", "calib03", "calib04"]
    for o in outcome:                                 # the oracle's answer at the proposed point came back
        params = calibrate.physical(load_study(study), o["x"])
        assert o["angle"] == pytest.approx(oracles.drum(params, 700 + int(o["name"][5:]))["angle_deg"])
    log = (runs / "logs" / f"collect-{subs[-1]['collect_job']}.log").read_text()
    assert "round 2: calib03" in log and "round 2: calib04" in log, log
    assert "calib04" in (study / "report" / CAL_PRESET / "calibration.md").read_text()
    assert slurm.jobs() == []
