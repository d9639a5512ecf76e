"""Shared helpers of the integration tests: a tiny copy of the study, CLI/make runners, folder
hashes, and the listening sockets of a process tree (from /proc, no external tools).

The tiny preset (15 clumps in a 0.05 m x 0.025 m drum, 0.1 s phases) makes one drum run take
about 3 s of YADE time plus ~2 s of start-up, so tests can run real jobs through yade-batch.
"""
from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest

from analysis.paths import ROOT, YADE_PY

STUDY = ROOT / "studies" / "acerola_ccd"
PY = sys.executable
STUDY_FILES = ("study.toml", "clump_template.json", "table2.csv")

TINY_PRESET = """
[presets.tiny]                  # integration tests only: seconds per run
n_particles = 15
drum_diameter = 0.05
drum_length = 0.025
drum_segments = 24
sample_interval = 0.02
settle_min_time = 0.02
settle_max_time = 0.1
spinup_min_time = 0.05
spinup_max_time = 0.1
steady_window = 0.04
measure_min_time = 0.05
measure_max_time = 0.1
target_se_deg = 5.0
"""


def env() -> dict:
    """Environment of a project process: repository and YADE's module folder on PYTHONPATH."""
    e = dict(os.environ)
    e["PYTHONPATH"] = os.pathsep.join([str(ROOT), YADE_PY])
    e.pop("YADE_BATCH", None)
    return e


def make_study(dest: Path, extra_toml: str = TINY_PRESET) -> Path:
    """Copy the study's input files to ``dest`` (a fresh folder) and append ``extra_toml``."""
    dest.mkdir(parents=True, exist_ok=True)
    for name in STUDY_FILES:
        shutil.copy(STUDY / name, dest / name)
    with open(dest / "study.toml", "a", encoding="utf-8") as f:
        f.write(extra_toml)
    return dest


@pytest.fixture
def tiny_study(tmp_path: Path) -> Path:
    """A copy of the study with preset 'tiny', in tmp_path/study."""
    return make_study(tmp_path / "study")


def cli(*args: str, timeout: float = 120, cwd: Path = ROOT) -> subprocess.CompletedProcess:
    """``python3 -m analysis ARGS`` as a user would run it; text output captured."""
    return subprocess.run([PY, "-m", "analysis", *args], cwd=cwd, env=env(), capture_output=True, text=True,
                          timeout=timeout)


def make(*args: str, timeout: float = 300) -> subprocess.CompletedProcess:
    """``make ARGS`` in the repository (PYTHON pinned to this interpreter)."""
    return subprocess.run(["make", "--no-print-directory", f"PYTHON={PY}", *args], cwd=ROOT, env=env(),
                          capture_output=True, text=True, timeout=timeout)


def start_ccd(study: Path, preset: str = "tiny", runs: str = "27", jobs: int = 2, poll: float = 0.5,
              use_make: bool = False, log: Path | None = None) -> subprocess.Popen:
    """Start ``make ccd`` / ``python3 -m analysis ccd`` in the background (output to ``log``)."""
    if use_make:
        cmd = ["make", "--no-print-directory", f"PYTHON={PY}", "ccd", f"STUDY={study}", f"PRESET={preset}",
               f"RUNS={runs}", f"JOBS={jobs}"]
    else:
        cmd = [PY, "-m", "analysis", "ccd", "--study", str(study), "--preset", preset, "--runs", runs,
               "--jobs", str(jobs), "--poll", str(poll), "--no-report"]
    out = open(log, "w") if log else subprocess.DEVNULL
    return subprocess.Popen(cmd, cwd=ROOT, env=env(), stdout=out, stderr=subprocess.STDOUT)


def tree_hash(*folders: Path) -> dict[str, str]:
    """relative path -> sha256 of every file under ``folders`` (missing folders are empty)."""
    out = {}
    for top in folders:
        top = Path(top)
        if not top.exists():
            continue
        for p in sorted(top.rglob("*")):
            if p.is_file():
                out[str(p.relative_to(top.parent))] = hashlib.sha256(p.read_bytes()).hexdigest()
    return out


def assert_run_kept(folder: Path, kept: dict[str, str]) -> None:
    """The finished run ``folder`` is as it was when ``kept`` (its tree_hash) was taken: every file it had is
    byte for byte the same, and the only files added are derived ones (run_files.DERIVED_FILES: the report
    draws the cross-section picture from the run's snapshot into a folder that lacks it)."""
    from analysis.study.run_files import DERIVED_FILES
    now = tree_hash(folder)
    assert {k: now.get(k) for k in kept} == kept
    added = sorted(k for k in now if k not in kept)
    assert all(Path(k).name in DERIVED_FILES for k in added), added


# ---------------------------------------------------------------- processes and sockets
def _stat(pid: int) -> tuple[int, int] | None:
    """(ppid, pgid) of ``pid`` from /proc/PID/stat, None if gone."""
    try:
        with open(f"/proc/{pid}/stat", encoding="utf-8", errors="replace") as f:
            fields = f.read().rsplit(")", 1)[1].split()
        return int(fields[1]), int(fields[2])
    except (OSError, IndexError, ValueError):
        return None


def descendants(root: int) -> list[int]:
    """``root`` and every live descendant (by parent pid), from /proc."""
    parent = {}
    for d in os.listdir("/proc"):
        if d.isdigit() and (st := _stat(int(d))) is not None:
            parent[int(d)] = st[0]
    out, frontier = [root], [root]
    while frontier:
        kids = [p for p, pp in parent.items() if pp in frontier]
        out += kids
        frontier = kids
    return [p for p in out if p in parent]


def cmdline(pid: int) -> str:
    try:
        with open(f"/proc/{pid}/cmdline", "rb") as f:
            return f.read().replace(b"\0", b" ").decode("utf-8", "replace").strip()
    except OSError:
        return ""


def group_pids(pgid: int) -> list[int]:
    """Live processes of process group ``pgid``."""
    return [int(d) for d in os.listdir("/proc") if d.isdigit() and (st := _stat(int(d))) and st[1] == pgid]


def _socket_inodes(pid: int) -> set[int]:
    out = set()
    try:
        for fd in os.listdir(f"/proc/{pid}/fd"):
            try:
                link = os.readlink(f"/proc/{pid}/fd/{fd}")
            except OSError:
                continue
            if link.startswith("socket:["):
                out.add(int(link[8:-1]))
    except OSError:
        pass
    return out


def _addr(hexaddr: str, v6: bool) -> str:
    if not v6:
        b = bytes.fromhex(hexaddr)[::-1]
        return ".".join(str(x) for x in b)
    words = [bytes.fromhex(hexaddr[i:i + 8])[::-1] for i in range(0, 32, 8)]
    raw = b"".join(words)
    import ipaddress
    return str(ipaddress.IPv6Address(raw))


def bound_sockets(pid: int) -> list[dict]:
    """TCP sockets in LISTEN and UDP sockets bound by ``pid``: [{proto, addr, port, pid}]."""
    inodes = _socket_inodes(pid)
    if not inodes:
        return []
    out = []
    for proto, fname, v6 in (("tcp", "tcp", False), ("tcp6", "tcp6", True), ("udp", "udp", False),
                             ("udp6", "udp6", True)):
        try:
            lines = open(f"/proc/{pid}/net/{fname}", encoding="ascii").read().splitlines()[1:]
        except OSError:
            continue
        for ln in lines:
            f = ln.split()
            local, state, inode = f[1], f[3], int(f[9])
            if inode not in inodes or (proto.startswith("tcp") and state != "0A"):
                continue
            host, port = local.split(":")
            out.append({"proto": proto, "addr": _addr(host, v6), "port": int(port, 16), "pid": pid})
    return out


def is_loopback(addr: str) -> bool:
    return addr.startswith("127.") or addr == "::1"


def wait_for(pred, timeout: float, step: float = 0.1) -> bool:
    t_end = time.time() + timeout
    while time.time() < t_end:
        if pred():
            return True
        time.sleep(step)
    return bool(pred())


@pytest.fixture
def h():
    """This module's helpers (cli, make, start_ccd, tree_hash, bound_sockets, ...) for a test."""
    return sys.modules[__name__]
