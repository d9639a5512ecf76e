"""analysis.runs.slurm without a cluster: the parsers of what squeue, scontrol and sacct print, the --array
spellings, the status lines a run's folder and its task give, the measured step cost (the real cluster:
tests/integration/test_slurm.py)."""
import json

import pytest

from analysis.paths import ROOT
from analysis.runs import status
from analysis.runs.batch_runner import RunState
from analysis.runs.slurm import commands, ledger, resources
from analysis.runs.slurm.status import task_states


def test_array_spec_round_trips_through_expand_spec():
    assert commands.array_spec([2, 3, 4, 7, 9, 10]) == "2-4,7,9-10"
    assert commands.expand_spec("2-4,7,9-10") == [2, 3, 4, 7, 9, 10]
    assert commands.expand_spec("2-4,7") == [2, 3, 4, 7]
    assert commands.expand_spec("2-4%2") == [2, 3, 4]          # a throttle
    assert commands.expand_spec("3-9:3") == list(range(3, 10))  # a step is read as the whole range


def test_squeue_lines_of_other_jobs_and_array_ranges():
    text = "101|2-3|PENDING|101_[2-3]\n101|4|RUNNING|101_4\n999|N/A|RUNNING|999\n102|N/A|PENDING|102\nbad line\n"
    assert commands.parse_squeue(text, {"101", "102"}) == {
        ("101", 2): "PENDING", ("101", 3): "PENDING", ("101", 4): "RUNNING", ("102", None): "PENDING"}


def test_scontrol_one_line_per_task():
    text = ("JobId=105 ArrayJobId=101 ArrayTaskId=2 JobState=COMPLETED Reason=None ExitCode=0:0\n"
            "JobId=106 ArrayJobId=101 ArrayTaskId=3 JobState=CANCELLED Reason=None ExitCode=0:15\n"
            "no state here\n")
    assert commands.parse_scontrol(text) == {2: ("COMPLETED", "0:0"), 3: ("CANCELLED", "0:15")}
    assert commands.parse_scontrol("JobId=7 JobState=FAILED ExitCode=1:0") == {None: ("FAILED", "1:0")}


def test_sacct_tasks_ranges_and_cancelled_by():
    text = "101_2|COMPLETED|0:0\n101_[4-5]|PENDING|0:0\n101_3|CANCELLED by 0|0:15\n1011_2|FAILED|1:0\n101|x\n"
    assert commands.parse_sacct(text, "101") == {2: ("COMPLETED", "0:0"), 4: ("PENDING", "0:0"),
                                                 5: ("PENDING", "0:0"), 3: ("CANCELLED", "0:15")}
    assert commands.parse_sacct("102|TIMEOUT|0:1\n", "102") == {None: ("TIMEOUT", "0:1")}


def _states(tmp_path):
    done = RunState(1, str(tmp_path / "run01"), "done", summary={"status": "ok"})
    failed = RunState(2, str(tmp_path / "run02"), "done", summary={"status": "failed", "failure": "blew up"})
    return [done, failed] + [RunState(r, str(tmp_path / f"run{r:02d}"), "pending") for r in (3, 4, 5, 6)]


def test_status_lines_from_folders_and_tasks(tmp_path):
    (tmp_path / "run03.partial").mkdir()
    (tmp_path / "run03.partial" / "progress.json").write_text('{"phase": "settle", "time": 1.5, "target_time": 4}')
    tasks = {3: status.Task("RUNNING", "101_4", running=True, live=True),
             4: status.Task("PENDING", "101_5", running=False, live=True),
             5: status.Task("CANCELLED", "101_6", running=False, live=False)}
    lines, counts = status.status_lines(_states(tmp_path), tasks)
    assert counts == {"done": 1, "running": 1, "pending": 2, "failed": 2}
    assert lines == ["    run01  done (ok)", "    run02  FAILED: blew up",
                     "    run03  running (settle, t = 1.50 of <= 4.00 s simulated)  job 101_4 RUNNING",
                     "    run04  pending (queued)  job 101_5 PENDING",
                     "    run05  FAILED (task CANCELLED; no summary; resubmit to compute it)  job 101_6 CANCELLED",
                     "    run06  pending (not submitted)"]
    local, counts = status.status_lines(_states(tmp_path))          # the local scheduler: no tasks
    assert local[2:] == [f"    run0{r}  pending (not submitted)" for r in (3, 4, 5, 6)]
    assert counts == {"done": 1, "running": 0, "pending": 4, "failed": 1}


def test_task_states_take_the_latest_submission_and_ended_jobs(tmp_path, monkeypatch):
    (tmp_path / "slurm").mkdir()
    ledger.record(str(tmp_path), {"array_job": "101", "collect_job": "102", "lines": {"1": 2, "2": 3}})
    ledger.record(str(tmp_path), {"array_job": "103", "collect_job": "104", "lines": {"2": 2}})
    assert [s["array_job"] for s in ledger.submissions(str(tmp_path))] == ["101", "103"]
    monkeypatch.setattr("analysis.runs.slurm.status.queued", lambda ids: {("103", 2): "RUNNING"})
    monkeypatch.setattr("analysis.runs.slurm.status.ended", lambda job: {2: ("COMPLETED", "0:0")})
    t = task_states(str(tmp_path))
    assert t == {2: status.Task("RUNNING", "103_2", True, True), 1: status.Task("COMPLETED", "101_2", False, False)}


def test_count_line_names_every_count():
    line = status.count_line({"done": 3, "running": 1, "pending": 2, "failed": 0}, 6, "confirm")
    assert line.startswith("[confirm] ") and line.endswith("runs done 3/6, running 1, pending 2, failed 0")


def test_the_step_cost_is_that_of_the_run_it_was_measured_on():
    """resources.STEP_S_PER_CLUMP is the wall time per step and clump that its comment cites: the committed summary
    of studies/acerola_ccd/runs/paper/run01 (its wall time, steps and clump count, not a number of the code's)."""
    s = json.loads((ROOT / "studies" / "acerola_ccd" / "runs" / "paper" / "run01" / "summary.json").read_text())
    measured = float(s["wall_time_s"]) / int(s["steps"]) / int(s["n_particles"])
    assert resources.STEP_S_PER_CLUMP == pytest.approx(measured, rel=1e-4)
    assert s["threads"] == 1 and s["preset"] == "paper"
