"""A run's folder: checksummed summary, atomic publish, corrupted files detected (analysis.study.run_files)."""
import json
import os

import numpy as np

from analysis.study import run_files


def _summary():
    return {"status": "ok", "run": 3, "params": {"shear_modulus": 6e6}, "angle": {"mean_deg": 52.1},
            "dt": 2.3e-5, "steps": 1000, "wall_time_s": 12.0}


def test_published_run_is_complete_and_partial_is_not(tmp_path):
    final = str(tmp_path / "run03")
    work = final + ".partial"
    run_files.start_work_dir(work)
    run_files.write_summary(work, _summary())
    assert not run_files.is_complete(work)
    assert not run_files.is_complete(final)
    run_files.publish(work, final)
    assert run_files.is_complete(final) and not os.path.exists(work)
    assert run_files.read_summary(final)["angle"]["mean_deg"] == 52.1


def test_edited_or_truncated_summary_is_rejected(tmp_path):
    d = str(tmp_path)
    run_files.write_summary(d, _summary())
    path = os.path.join(d, "summary.json")
    text = open(path).read()
    open(path, "w").write(text.replace("52.1", "52.2"))
    assert run_files.read_summary(d) is None
    open(path, "w").write(text[: len(text) // 2])
    assert run_files.read_summary(d) is None
    data = json.loads(text)
    del data["angle"]
    open(path, "w").write(json.dumps(data))
    assert run_files.read_summary(d) is None
    open(path, "w").write(text)
    assert run_files.read_summary(d) is not None


def test_start_work_dir_discards_a_stale_partial_folder(tmp_path):
    work = str(tmp_path / "run01.partial")
    os.makedirs(work)
    open(os.path.join(work, "timeseries.csv"), "w").write("stale\n")
    run_files.start_work_dir(work)
    assert os.listdir(work) == []


def test_timeseries_and_snapshot_round_trip(tmp_path):
    d = str(tmp_path)
    run_files.append_timeseries(d, {"time": 0.1, "phase": "measure", "angle_deg": 51.5})
    run_files.append_timeseries(d, {"time": 0.2, "phase": "measure", "angle_deg": 52.5})
    lines = open(os.path.join(d, "timeseries.csv")).read().splitlines()
    assert lines[0].startswith("time,phase,iter,angle_deg") and len(lines) == 3
    pts = np.array([[0.01, 0.0, -0.02], [0.0, 0.03, 0.0]])
    run_files.write_snapshot(os.path.join(d, "s.csv.gz"), pts, np.array([2e-3, 2e-3]), np.array([0, 1]))
    p, r = run_files.read_snapshot(os.path.join(d, "s.csv.gz"))
    np.testing.assert_allclose(p, pts, rtol=1e-6)
    np.testing.assert_allclose(r, [2e-3, 2e-3])


def test_the_same_bed_written_twice_gives_the_same_snapshot_bytes(tmp_path, monkeypatch):
    """No write time in the gzip header: a bed written at two times (the clock moved by a day) is the same file,
    so a rerun's summary records the same snapshot checksum; gzip reads it back as written."""
    import gzip
    import time
    pts, radii, owner = np.array([[0.01, 0.0, -0.02], [0.0, 0.03, 0.0]]), np.array([2e-3, 2e-3]), np.array([0, 1])
    first, second = str(tmp_path / "a" / "snapshot.csv.gz"), str(tmp_path / "b" / "snapshot.csv.gz")
    os.makedirs(os.path.dirname(first))
    os.makedirs(os.path.dirname(second))
    run_files.write_snapshot(first, pts, radii, owner)
    later = time.time() + 86400.0
    monkeypatch.setattr(time, "time", lambda: later)
    run_files.write_snapshot(second, pts, radii, owner)
    assert open(first, "rb").read() == open(second, "rb").read()
    assert gzip.decompress(open(first, "rb").read()).decode().splitlines()[0] == "x,y,z,r,particle"


def test_file_digests_cover_every_file_but_summary_and_progress(tmp_path):
    d = str(tmp_path)
    for name, text in (("timeseries.csv", "a"), ("progress.json", "{}"), ("summary.json", "{}"), ("x.png", "b")):
        open(os.path.join(d, name), "w").write(text)
    dig = run_files.file_digests(d)
    assert sorted(dig) == ["timeseries.csv", "x.png"]
    assert dig["x.png"] == "3e23e8160039594a33894f6564e1b1348bbd7a0088d42c4acb73eeaed59c009d"  # sha256(b"b")
