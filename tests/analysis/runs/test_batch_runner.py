"""Run states of the batch runner (analysis.runs.batch_runner.folder_states, analysis.runs.pipeline.run_states):
done / running / pending from the folders alone, and the progress block."""
import fcntl
import json
import os

from analysis.runs import batch_runner, pipeline


def _partial(tmp_path, run: int) -> str:
    folder = tmp_path / "runs" / "paper" / f"run{run:02d}"
    part = tmp_path / "runs" / "paper" / f"run{run:02d}.partial"
    part.mkdir(parents=True)
    (part / "progress.json").write_text(json.dumps({"phase": "measure", "time": 1.5, "target_time": 5.5,
                                                    "wall_s": 600.0}))
    return str(folder)


def test_interrupted_partial_is_pending_and_a_locked_one_is_running(tmp_path):
    live = _partial(tmp_path, 3)
    _partial(tmp_path, 13)                                   # left by a killed job: lock file, no holder
    open(str(tmp_path / "runs" / "paper" / "run13.lock"), "w").close()
    fd = os.open(live + ".lock", os.O_RDWR | os.O_CREAT, 0o644)
    fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    try:
        states = {s.run: s for s in pipeline.run_states(str(tmp_path), "paper", [3, 13, 20])}
        assert states[3].status == "running" and states[3].progress["time"] == 1.5
        assert states[13].status == "pending" and states[13].progress is None
        assert states[20].status == "pending"
        text = batch_runner.format_progress(list(states.values()), 0.0, 2, 0)
        assert "running 1," in text and "run03: measure" in text and "run13" not in text
    finally:
        os.close(fd)
    assert not batch_runner.run_lock_held(live)                  # released with its descriptor


def test_confirmation_folders_are_tracked_by_name(tmp_path):
    """A confirmation run (run id 901, folder confirm01) is reported under its folder's name."""
    folder = tmp_path / "runs" / "paper" / "confirm01"
    part = tmp_path / "runs" / "paper" / "confirm01.partial"
    part.mkdir(parents=True)
    (part / "progress.json").write_text(json.dumps({"phase": "settle", "time": 0.4, "target_time": 5.0,
                                                    "wall_s": 30.0}))
    fd = os.open(str(folder) + ".lock", os.O_RDWR | os.O_CREAT, 0o644)
    fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    try:
        states = batch_runner.folder_states([(901, str(folder)), (902, str(folder.with_name("confirm02")))])
        assert [(s.name, s.status) for s in states] == [("confirm01", "running"), ("confirm02", "pending")]
        text = batch_runner.format_progress(states, 0.0, 1, 0, label="confirm")
        assert text.startswith("[confirm] ") and "confirm01: settle   t = 0.40 of <= 5.00 s" in text
    finally:
        os.close(fd)
