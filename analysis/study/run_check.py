"""Is a finished run folder intact? Schema and cross-checks of every file against the summary (no YADE).

``summary.json`` carries its own sha256 (analysis.study.run_files). The other files are tied to it here:

* ``timeseries.csv``: the expected header, every row complete and numeric, times increasing, the
  last sample at the summary's ``phases.end_s``, and the measure-phase angles reproduce the
  summary's sample count and mean |angle| (to the CSV's 6 significant digits);
* ``snapshot.csv.gz``: a complete gzip stream (its CRC32 and length trailer detect truncation and
  flipped bytes), header ``x,y,z,r,particle``, one row per sphere (``n_spheres``);
* ``cross_section.png`` (derived, optional: drawn again from the snapshot where absent): PNG signature and
  the final IEND chunk (truncation), when it is there;
* ``frames.npz`` (runs that list ``frames`` in their summary): readable, every array of the expected
  shape, one frame per sample (analysis.study.frames).

If the summary lists ``files`` ({name: sha256}), those digests are checked too, except the derived files'
(run_files.DERIVED_FILES: older summaries list the picture, which a clone does not hold).
A run that fails any check is not used: the pipeline moves it aside and computes it again.
"""
from __future__ import annotations

import csv
import gzip
import math
import os
import zlib

from analysis.study import frames as frames_mod
from analysis.study import run_files
from analysis.errors import InputError

PNG_SIG = b"\x89PNG\r\n\x1a\n"
PNG_END = b"IEND\xaeB`\x82"
SNAPSHOT_HEADER = "x,y,z,r,particle"


def _sha256(path: str) -> str:
    return run_files.sha256_of(path)


def _float(cell: str) -> float:
    return float(cell) if cell != "" else math.nan


def check_timeseries(path: str, summary: dict) -> str | None:
    """None if ``timeseries.csv`` agrees with the summary, else the reason."""
    try:
        with open(path, newline="", encoding="utf-8") as f:
            rows = list(csv.reader(f))
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        return f"timeseries.csv unreadable ({exc})"
    if not rows or tuple(rows[0]) != run_files.TIMESERIES_COLUMNS:
        return "timeseries.csv: header is not the expected one"
    cols = rows[0]
    it, ia, ip = cols.index("time"), cols.index("angle_deg"), cols.index("phase")
    times, meas = [], []
    for k, r in enumerate(rows[1:], start=2):
        if len(r) != len(cols):
            return f"timeseries.csv line {k}: {len(r)} cells, expected {len(cols)}"
        if r[ip] not in ("settle", "spinup", "measure"):
            return f"timeseries.csv line {k}: unknown phase {r[ip]!r}"
        try:
            vals = [_float(c) for i, c in enumerate(r) if i != ip]
        except ValueError:
            return f"timeseries.csv line {k}: a cell is not a number"
        times.append(vals[it if it < ip else it - 1])
        if r[ip] == "measure":
            meas.append(_float(r[ia]))
    if not times:
        return "timeseries.csv has no samples"
    if any(not b > a for a, b in zip(times, times[1:])):
        return "timeseries.csv: times are not increasing"
    end = (summary.get("phases") or {}).get("end_s")
    if isinstance(end, (int, float)) and not math.isclose(times[-1], end, rel_tol=2e-5, abs_tol=1e-9):
        return f"timeseries.csv ends at t = {times[-1]} s but the summary at {end} s (truncated?)"
    ang = summary.get("angle") or {}
    fin = [abs(a) for a in meas if math.isfinite(a)]
    if isinstance(ang.get("n_samples"), int) and ang["n_samples"] != len(fin):
        return f"timeseries.csv has {len(fin)} measured angles, the summary {ang['n_samples']}"
    mean = ang.get("mean_deg")
    if fin and isinstance(mean, (int, float)) and not math.isclose(sum(fin) / len(fin), mean, rel_tol=1e-5,
                                                                   abs_tol=1e-4):
        return f"timeseries.csv mean angle {sum(fin) / len(fin):.6g} deg differs from the summary's {mean:.6g}"
    return None


def check_snapshot(path: str, summary: dict) -> str | None:
    """None if ``snapshot.csv.gz`` is a complete gzip file with one row per sphere, else the reason."""
    try:
        with gzip.open(path, "rt", encoding="utf-8") as f:
            lines = f.read().splitlines()
    except (OSError, EOFError, zlib.error, UnicodeDecodeError) as exc:
        return f"snapshot.csv.gz corrupted ({exc.__class__.__name__}: {exc})"
    if not lines or lines[0] != SNAPSHOT_HEADER:
        return "snapshot.csv.gz: header is not x,y,z,r,particle"
    n = summary.get("n_spheres")
    if isinstance(n, int) and len(lines) - 1 != n:
        return f"snapshot.csv.gz has {len(lines) - 1} spheres, the summary {n}"
    for k, ln in enumerate(lines[1:], start=2):
        parts = ln.split(",")
        try:
            if len(parts) != 5 or not all(math.isfinite(float(p)) for p in parts):
                raise ValueError
        except ValueError:
            return f"snapshot.csv.gz line {k}: not 5 finite numbers"
    return None


def check_png(path: str) -> str | None:
    """None if ``path`` starts with the PNG signature and ends with the IEND chunk."""
    try:
        with open(path, "rb") as f:
            head = f.read(8)
            f.seek(max(0, os.path.getsize(path) - 8))
            tail = f.read(8)
    except OSError as exc:
        return f"{os.path.basename(path)} unreadable ({exc.strerror})"
    if head != PNG_SIG or tail != PNG_END:
        return f"{os.path.basename(path)} is not a complete PNG (truncated?)"
    return None


def check_frames(path: str, summary: dict) -> str | None:
    """None if ``frames.npz`` reads back with one frame per recorded sample and one clump per particle."""
    try:
        f = frames_mod.read_frames(path)
    except InputError as exc:
        return str(exc).replace(path, os.path.basename(path))
    want = (summary.get("frames") or {}).get("n_frames")
    if isinstance(want, int) and f.n_frames != want:
        return f"frames.npz has {f.n_frames} frames, the summary {want}"
    n = summary.get("n_particles")
    if isinstance(n, int) and f.pos.shape[1] != n:
        return f"frames.npz has {f.pos.shape[1]} particles, the summary {n}"
    return None


def check_run(folder: str, summary: dict | None = None) -> str | None:
    """None if the finished run ``folder`` is intact, else one line saying what is wrong."""
    summary = summary if summary is not None else run_files.read_summary(folder)
    if summary is None:
        return "summary.json missing, truncated or altered (checksum)"
    for name, digest in (summary.get("files") or {}).items():
        if name in run_files.DERIVED_FILES:
            continue
        p = os.path.join(folder, name)
        if not os.path.isfile(p) or _sha256(p) != digest:
            return f"{name}: sha256 differs from the summary's"
    ts = os.path.join(folder, "timeseries.csv")
    if not os.path.isfile(ts):
        return "timeseries.csv missing"
    why = check_timeseries(ts, summary)
    if why:
        return why
    needs_pictures = summary.get("status") != "failed" and (summary.get("angle") or {}).get("n_samples")
    snap, png = os.path.join(folder, "snapshot.csv.gz"), os.path.join(folder, "cross_section.png")
    if os.path.exists(snap) or needs_pictures:
        why = check_snapshot(snap, summary) if os.path.exists(snap) else "snapshot.csv.gz missing"
        if why:
            return why
    if os.path.exists(png):
        why = check_png(png)
        if why:
            return why
    if summary.get("frames"):
        frames = os.path.join(folder, summary["frames"].get("file", frames_mod.FRAMES_FILE))
        why = check_frames(frames, summary) if os.path.exists(frames) else "frames.npz missing"
        if why:
            return why
    return None
