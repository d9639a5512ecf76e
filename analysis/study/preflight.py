"""Before a campaign starts: every folder it writes can be written, and the disk holds the runs it will make.

A cluster's scratch fills up, and a folder can sit on a read-only mount (root ignores permission bits, so only
a write tells). ``make ccd``, ``make confirm``, ``make calibrate`` and ``make crosscheck`` call :func:`preflight`
before they take a lock or start YADE; it refuses in one line (InputError, exit 2) naming the folder and what is
missing. The bytes a run needs are measured: twice the largest finished run folder of the same kind beside it
(a run in progress holds its frames and two checkpoints at once), or, before any run has finished there,
``BYTES_PER_CLUMP`` x clumps.
"""
from __future__ import annotations

import os
import shutil
from pathlib import Path
from typing import Iterable

from analysis.errors import InputError

# a run's peak bytes per clump when none has finished yet, measured on the largest run folder on 2026-12-18,
# studies/acerola_ccd/runs/paper_eq7/confirm02r02: 5.3 MB for its 627 clumps with a 5-s
# window (float32 frames), twice that at its peak: 17 kB a clump, rounded up
BYTES_PER_CLUMP = 18_000
MARGIN_BYTES = 8 << 20          # kept free beyond the runs' need: the results, report and figures


def existing_ancestor(path: str | os.PathLike) -> Path:
    p = Path(path).absolute()
    while not p.exists() and p != p.parent:
        p = p.parent
    return p


def check_writable(folder: str | os.PathLike) -> None:
    """Create ``folder`` if needed and write, sync and remove a probe file in it; InputError in one line if not."""
    folder = Path(folder)
    probe = folder / f".write-probe-{os.getpid()}"
    try:
        folder.mkdir(parents=True, exist_ok=True)
        with open(probe, "w", encoding="utf-8") as f:
            f.write("probe\n")
            f.flush()
            os.fsync(f.fileno())
        probe.unlink()
    except OSError as exc:
        try:
            probe.unlink()
        except OSError:
            pass
        raise InputError(f"{folder}: cannot write there ({exc.strerror}); nothing was started") from None


def _folder_bytes(folder: Path) -> int:
    total = 0
    for root, _, files in os.walk(folder):
        for name in files:
            try:
                total += os.path.getsize(os.path.join(root, name))
            except OSError:
                pass
    return total


def bytes_per_run(runs_dir: str | os.PathLike, n_particles: int) -> tuple[int, str]:
    """(peak bytes of one run, how it was measured): twice the largest finished run folder in ``runs_dir`` (a
    folder with a summary.json), else BYTES_PER_CLUMP x ``n_particles``."""
    runs_dir = Path(runs_dir)
    sizes = []
    if runs_dir.is_dir():
        for p in runs_dir.iterdir():
            if p.is_dir() and not p.name.endswith(".partial") and (p / "summary.json").is_file():
                sizes.append(_folder_bytes(p))
    if sizes:
        return 2 * max(sizes), f"twice the largest of {len(sizes)} finished run folder(s) there"
    return BYTES_PER_CLUMP * int(n_particles), f"{BYTES_PER_CLUMP // 1000} kB a clump x {int(n_particles)} clumps"


def check_space(runs_dir: str | os.PathLike, n_pending: int, per_run: int, how: str) -> None:
    """InputError in one line when the disk under ``runs_dir`` has less free space than ``n_pending`` runs need."""
    if n_pending <= 0:
        return
    free = shutil.disk_usage(existing_ancestor(runs_dir)).free
    need = n_pending * per_run + MARGIN_BYTES
    if free < need:
        raise InputError(f"{runs_dir}: {free / 1e6:.1f} MB free, the {n_pending} pending run(s) need about "
                         f"{need / 1e6:.1f} MB ({per_run / 1e6:.1f} MB a run: {how}); free some space, nothing was "
                         "started")


def preflight(runs_dir: str | os.PathLike, n_pending: int, n_particles: int,
              also_writes: Iterable[str | os.PathLike] = ()) -> None:
    """The folders writable (the runs folder and ``also_writes``: results, report) and room for the pending runs."""
    for folder in [runs_dir, *also_writes]:
        check_writable(folder)
    per_run, how = bytes_per_run(runs_dir, n_particles)
    check_space(runs_dir, n_pending, per_run, how)
