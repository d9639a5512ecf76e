"""Security of running simulations: no YADE job listens on any port, yade-batch's status
page is on loopback only, and a hostile job-table cell is refused before any YADE reader evaluates it.

Sockets are read from /proc/PID/net/{tcp,tcp6,udp,udp6}, mapped to the processes of the run's tree
through the socket inodes of /proc/PID/fd, every 0.1 s while ``make ccd`` runs.
"""
from __future__ import annotations

import os
import subprocess
import time

import pytest

pytestmark = pytest.mark.skipif(not os.path.exists("/usr/bin/yade-batch"), reason="YADE not installed")


def _is_job(cmd: str) -> bool:
    """A job process: the launcher (or the shell yade-batch starts it with), not yade-batch itself."""
    return "batch.py" not in cmd.split(" -", 1)[0] and "yade_job.py" in cmd


def test_make_ccd_opens_no_port_but_the_loopback_status_page(h, tiny_study, tmp_path):
    proc = h.start_ccd(tiny_study, runs="27", use_make=True, log=tmp_path / "ccd.log")
    seen: dict[tuple, str] = {}           # (proto, addr, port, pid) -> command line
    job_seen_running = False
    partial = tiny_study / "runs" / "tiny" / "run27.partial" / "progress.json"
    try:
        while proc.poll() is None:
            for pid in h.descendants(proc.pid):
                cmd = h.cmdline(pid)
                if _is_job(cmd) and partial.exists():
                    job_seen_running = True      # the job got past `import yade` and is simulating
                for s in h.bound_sockets(pid):
                    seen[(s["proto"], s["addr"], s["port"], pid)] = cmd
            time.sleep(0.1)
    finally:
        if proc.poll() is None:
            proc.kill()
    log = (tmp_path / "ccd.log").read_text()
    assert proc.returncode == 0, log
    assert job_seen_running, "never saw the job simulating: the socket scan did not cover it"
    outside = {k: c for k, c in seen.items() if not h.is_loopback(k[1])}
    assert not outside, f"sockets outside loopback: {outside}"
    from_jobs = {k: c for k, c in seen.items() if _is_job(c)}
    assert not from_jobs, f"job processes listen: {from_jobs}"
    # the one expected listener: yade-batch's status page, on 127.0.0.1 (proves the scan sees sockets)
    pages = [k for k, c in seen.items() if "batch.py" in c and k[0] == "tcp"]
    assert pages and all(k[1] == "127.0.0.1" and k[2] >= 9080 for k in pages), seen
    assert len(seen) == len(pages), seen


HOSTILE = "__import__('pathlib').Path('{marker}').touch()"


def _hostile_table(tmp_path, marker, column="shear_modulus"):
    """A job table of one run (27) whose ``column`` cell, if evaluated, creates ``marker``."""
    cells = {"description": "run27", "run": "27", "shear_modulus": "6000000.0", "restitution": "0.5",
             "static_friction": "0.5", "rolling_friction": "0.125", "interface_energy": "0.06",
             "poisson_ratio": "0.25", "preset": "'tiny'", "study": f"'{tmp_path / 'study'}'"}
    cells[column] = HOSTILE.format(marker=marker)
    path = tmp_path / "hostile.table"
    path.write_text("  ".join(cells) + "\n" + "  ".join(cells.values()) + "\n")
    return path


def test_hostile_cell_is_live_for_yades_own_reader(h, tmp_path):
    """Control: YADE's readParamsFromTable really evaluates the cell (the marker appears)."""
    marker = tmp_path / "marker_control"
    table = _hostile_table(tmp_path, marker)
    code = ("from yade import utils\n"
            "utils.readParamsFromTable(noTableOk=False, run=0, shear_modulus=0.0, restitution=0.0, "
            "static_friction=0.0, rolling_friction=0.0, interface_energy=0.0, poisson_ratio=0.0, "
            "preset='', study='')\n")
    e = h.env()
    e["YADE_BATCH"] = f"{table}:2"
    subprocess.run([h.PY, "-c", code], env=e, capture_output=True, timeout=120)
    assert marker.exists()


@pytest.mark.parametrize("column", ["shear_modulus", "preset"])
def test_launcher_refuses_hostile_cell_before_yade_reads_it(h, tmp_path, column):
    h.make_study(tmp_path / "study")
    marker = tmp_path / "marker"
    table = _hostile_table(tmp_path, marker, column)
    e = h.env()
    e["YADE_BATCH"] = f"{table}:2"
    r = subprocess.run([h.PY, str(h.ROOT / "yade_scripts" / "yade_job.py"), "-x",
                        str(h.ROOT / "yade_scripts" / "drum.py")], env=e, capture_output=True, text=True,
                       timeout=120, cwd=h.ROOT)
    assert r.returncode == 2
    assert "refused job table" in r.stderr and f"column '{column}'" in r.stderr and "line 2" in r.stderr
    assert "Traceback" not in r.stderr
    assert not marker.exists()
    assert not (tmp_path / "study" / "runs").exists()      # nothing started


@pytest.mark.parametrize("column", ["shear_modulus", "!COUNT"])
def test_yade_batch_refuses_hostile_table_before_any_job(h, tmp_path, column):
    """Through yade-batch (yade_scripts/batch.py): stock yade-batch evals '!COUNT' cells itself,
    and its jobs eval every cell; the wrapper refuses the table before either happens."""
    h.make_study(tmp_path / "study")
    marker = tmp_path / "marker"
    table = _hostile_table(tmp_path, marker)
    if column == "!COUNT":
        lines = table.read_text().splitlines()
        lines = [lines[0] + "  !COUNT", lines[1].replace(HOSTILE.format(marker=marker), "6000000.0") + "  "
                 + HOSTILE.format(marker=marker)]
        table.write_text("\n".join(lines) + "\n")
    logs = tmp_path / "logs"
    logs.mkdir()
    r = subprocess.run([h.PY, str(h.ROOT / "yade_scripts" / "batch.py"), "--jobs", "1", "--executable",
                        str(h.ROOT / "yade_scripts" / "yade_job.py"), "--log", str(logs / "@.log"),
                        "--plot-update", "0", "--disable-pynotify", str(table),
                        str(h.ROOT / "yade_scripts" / "drum.py")],
                       env=h.env(), capture_output=True, text=True, timeout=120, cwd=h.ROOT)
    assert r.returncode == 2, r.stdout + r.stderr
    assert "refused job table" in r.stderr and f"column '{column}'" in r.stderr
    assert not marker.exists()
    assert not any(logs.iterdir())                          # no job was started
