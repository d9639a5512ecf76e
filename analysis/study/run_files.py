"""A run's folder on disk: atomic writes, checksummed summary, publish-on-complete (no YADE).

Layout: the run works in ``<run>.partial/`` and renames it to ``<run>/`` only when its
``summary.json`` is written, so a folder without ``.partial`` and with a valid summary is a
finished run; anything else is unfinished (the drum resumes a ``.partial`` folder from its checkpoint,
if it has a usable one, else starts it over). The summary carries a sha256 of its own content
(key ``sha256``, computed over the JSON without that key, sorted keys), so a truncated or
edited file is detected.
"""
from __future__ import annotations

import csv
import gzip
import hashlib
import io
import json
import math
import os
import shutil
from typing import Any

import numpy as np

SUMMARY_SCHEMA = "drum-run-summary/1"
SUMMARY_REQUIRED = ("schema", "status", "run", "params", "angle", "dt", "steps", "wall_time_s", "sha256")


def write_json_atomic(path: str, data: dict) -> None:
    """Write JSON to ``path`` via a temporary file and rename (readers never see half a file)."""
    write_text_atomic(path, json.dumps(data, indent=1, sort_keys=True, allow_nan=True))


def write_text_atomic(path: str, text: str) -> None:
    """Write ``text`` to ``path`` via a temporary file, fsync and rename (readers never see half a file). On a full
    disk or an unwritable folder the old file is left as it was, the temporary one removed, and the OSError names
    ``path``."""
    tmp = f"{path}.tmp{os.getpid()}"
    try:
        with open(tmp, "w", encoding="utf-8") as f:
            f.write(text)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except OSError as exc:
        _drop(tmp)
        raise OSError(exc.errno, exc.strerror, str(path)) from None


def _drop(path: str) -> None:
    try:
        os.unlink(path)
    except OSError:
        pass


def save_figure(fig, path, dpi: float | str = "figure") -> str:
    """Save a matplotlib figure as ``path`` atomically (temporary file, rename), with no software version or date
    in its metadata, so a figure that did not change has the same bytes; an OSError names ``path``."""
    path = str(path)
    ext = os.path.splitext(path)[1].lstrip(".").lower() or "png"
    tmp = f"{path}.tmp{os.getpid()}.{ext}"
    meta = {"Software": None} if ext == "png" else ({"CreationDate": None} if ext == "pdf" else None)
    try:
        fig.savefig(tmp, dpi=dpi, metadata=meta)
        os.replace(tmp, path)
    except OSError as exc:
        _drop(tmp)
        raise OSError(exc.errno, exc.strerror, path) from None
    return path


def _digest(data: dict) -> str:
    body = {k: v for k, v in data.items() if k != "sha256"}
    return hashlib.sha256(json.dumps(body, sort_keys=True, allow_nan=True).encode()).hexdigest()


def write_summary(folder: str, summary: dict) -> None:
    """Write ``summary.json`` with its checksum."""
    summary = dict(summary)
    summary["schema"] = SUMMARY_SCHEMA
    summary["sha256"] = _digest(summary)
    write_json_atomic(os.path.join(folder, "summary.json"), summary)


# files of a run folder that a command rebuilds from its measured data (not committed, not digested, optional):
# the cross-section picture is drawn again from snapshot.csv.gz (analysis.report.runs_figures.cross_section_png)
DERIVED_FILES = ("cross_section.png",)


def file_digests(folder: str, skip: tuple[str, ...] = ("summary.json", "progress.json") + DERIVED_FILES) -> dict[str, str]:
    """sha256 of every file of a run folder except the summary itself, the progress file and the derived ones."""
    out = {}
    for name in sorted(os.listdir(folder)):
        path = os.path.join(folder, name)
        if name in skip or not os.path.isfile(path):
            continue
        out[name] = sha256_of(path)
    return out


def sha256_of(path: str) -> str:
    """The sha256 (hex) of a file's bytes, read in 1-MiB blocks."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def read_summary(folder: str) -> dict | None:
    """The run's summary if present, complete and unaltered; None otherwise."""
    path = os.path.join(folder, "summary.json")
    try:
        with open(path, encoding="utf-8") as f:
            data = json.load(f)
    except (OSError, ValueError):
        return None
    if not isinstance(data, dict) or any(k not in data for k in SUMMARY_REQUIRED):
        return None
    if data.get("schema") != SUMMARY_SCHEMA or data.get("sha256") != _digest(data):
        return None
    return data


def is_complete(folder: str) -> bool:
    """A finished run: the folder exists (not ``.partial``) and holds a valid summary."""
    return not folder.endswith(".partial") and read_summary(folder) is not None


def start_work_dir(work: str) -> None:
    """Empty ``work`` (a ``.partial`` folder left by an interrupted run is discarded)."""
    if os.path.isdir(work):
        shutil.rmtree(work)
    os.makedirs(work)


def publish(work: str, final: str) -> None:
    """Make the finished ``work`` folder the run folder (an invalid old one is moved aside)."""
    if os.path.exists(final):
        shutil.rmtree(final)
    os.replace(work, final)


def append_timeseries(folder: str, row: dict, columns: tuple[str, ...] | None = None) -> None:
    """Append one sample to ``timeseries.csv`` (header written on first call), flushed."""
    path = os.path.join(folder, "timeseries.csv")
    cols = columns or TIMESERIES_COLUMNS
    new = not os.path.exists(path)
    with open(path, "a", newline="", encoding="utf-8") as f:
        w = csv.writer(f)
        if new:
            w.writerow(cols)
        w.writerow([_csv_value(row.get(c, "")) for c in cols])


TIMESERIES_COLUMNS = ("time", "phase", "iter", "angle_deg", "com_angle_deg", "kinetic_energy",
                      "wall_rotation_ratio", "max_overlap_frac", "n_outside", "surface_rms_m")


def _csv_value(v):
    """A time-series cell: floats to 6 significant digits."""
    return f"{v:.6g}" if isinstance(v, float) else v


def write_snapshot(path: str, points: np.ndarray, radii: np.ndarray, particle: np.ndarray) -> None:
    """Sphere centres and radii (m) with their particle index, gzip CSV (x,y,z,r,particle). The gzip header's time
    is 0, so the same bed gives the same bytes (and the same checksum in the summary) whenever it is written."""
    with open(path, "wb") as raw, gzip.GzipFile(filename=os.path.basename(path), mode="wb", fileobj=raw, mtime=0) as gz, \
            io.TextIOWrapper(gz, encoding="utf-8") as f:
        f.write("x,y,z,r,particle\n")
        for (x, y, z), r, p in zip(points, radii, particle):
            f.write(f"{x:.6e},{y:.6e},{z:.6e},{r:.6e},{int(p)}\n")


def read_snapshot(path: str) -> tuple[np.ndarray, np.ndarray]:
    """Inverse of write_snapshot: (points (n,3), radii (n,))."""
    a = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    return a[:, :3], a[:, 3]


REPORT_DIGITS = 6     # significant digits of the floats in a report's JSON (committed, rebuilt by make ccd): far
#                       beyond what a DEM angle carries, far above the last-bit differences between CPUs


def json_safe(obj: Any, digits: int | None = None, finite: bool = True) -> Any:
    """JSON-safe copy: numpy scalars and arrays -> Python numbers and lists, tuples -> lists, dict keys -> str,
    NaN/inf -> None (``finite=False``: kept, for a record still to be rendered, whose sections test for them);
    ``digits``: floats rounded to that many significant digits (a report's numbers, so that another CPU's last bit
    does not rewrite the file)."""
    if isinstance(obj, dict):
        return {str(k): json_safe(v, digits, finite) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [json_safe(v, digits, finite) for v in obj]
    if isinstance(obj, np.ndarray) and obj.ndim:
        return [json_safe(v, digits, finite) for v in obj.tolist()]
    if hasattr(obj, "item") and not isinstance(obj, (str, bytes)):
        obj = obj.item()
    if isinstance(obj, float):
        if not math.isfinite(obj):
            return None if finite else obj
        if digits is not None:
            return significant(obj, digits)
    return obj


def significant(x: float, digits: int = REPORT_DIGITS) -> float:
    """``x`` rounded to ``digits`` significant digits (0.0 stays 0.0)."""
    return float(f"{x:.{digits}g}")


def report_json(obj: Any) -> str:
    """The text of a report's JSON file: json_safe with REPORT_DIGITS, indented, one final newline."""
    return json.dumps(json_safe(obj, REPORT_DIGITS), indent=1) + "\n"
