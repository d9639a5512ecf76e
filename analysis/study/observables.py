"""What a drum run measures, by stable name: the quantities a calibration can aim at and a lab can measure.

Each observable is read from a run's ``summary.json`` (written by the drum driver from its frames); the lab's way of
measuring the same thing is in docs/observables.md. ``value_of`` reads one from a summary: (value, SE), the SE NaN
when the run gives none of its own (the calibration then takes the fill-to-fill scatter its surrogate learns).

``[[experiment.measurement]]`` entries of study.toml name these (analysis.study.definition validates them).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Mapping

from analysis.errors import InputError

MIN_FLOW_FRAMES = 10      # the flow field's time average needs this many frames of the measuring window


@dataclass(frozen=True)
class Observable:
    """One measured quantity: its name, unit, where the summary keeps it (and its SE), and what it needs."""
    name: str
    unit: str
    path: tuple[str, ...]             # keys into summary.json
    se_path: tuple[str, ...] | None   # keys of the run's own SE, None when a run gives none
    about: str
    needs_frames: bool = False        # computed from the time-averaged velocity field of the measuring window


OBSERVABLES: dict[str, Observable] = {o.name: o for o in (
    Observable("dynamic_angle_deg", "deg", ("angle", "mean_deg"), ("angle", "se_deg"),
               "dynamic angle of repose: free-surface line fit over the central 60 % of the chord, mean of the "
               "measuring window's frames"),
    Observable("com_angle_deg", "deg", ("com_angle", "mean_deg"), None,
               "the bed's centre of mass about the drum axis, from the downward vertical (the bed's position)"),
    Observable("flowing_layer_depth_dp", "d_p", ("flow", "flowing_layer_depth_dp"), None,
               "depth of the flowing layer at mid-chord, normal to the free surface, in particle diameters",
               needs_frames=True),
    Observable("flowing_layer_depth_m", "m", ("flow", "flowing_layer_depth_m"), None,
               "the same depth in metres", needs_frames=True),
    Observable("surface_velocity_m_s", "m/s", ("flow", "surface_velocity_m_s"), None,
               "downslope speed of the free surface at mid-chord, time-averaged", needs_frames=True),
    Observable("wall_rotation_ratio", "-", ("wall_rotation_ratio",), None,
               "the wall layer's rotation as a share of the drum's (1: turns with the drum; < 0.5: slips)"),
)}


def observable(name: Any, where: str) -> Observable:
    """The observable called ``name``; a one-line InputError naming the known ones otherwise."""
    if not isinstance(name, str) or name not in OBSERVABLES:
        raise InputError(f"{where}: unknown observable {name!r} (known: {', '.join(OBSERVABLES)})")
    return OBSERVABLES[name]


def _get(summary: Mapping, path: tuple[str, ...]) -> float:
    v: Any = summary
    for k in path:
        if not isinstance(v, Mapping):
            return math.nan
        v = v.get(k)
    try:
        v = float(v)
    except (TypeError, ValueError):
        return math.nan
    return v if math.isfinite(v) else math.nan


def value_of(summary: Mapping, name: str) -> tuple[float, float]:
    """(value, the run's own SE) of observable ``name`` in a run summary; NaN where absent."""
    o = OBSERVABLES[name]
    return _get(summary, o.path), (_get(summary, o.se_path) if o.se_path else math.nan)


def values_of(summary: Mapping) -> dict[str, list[float]]:
    """Every observable of a summary: name -> [value, SE] (NaN where absent)."""
    return {n: list(value_of(summary, n)) for n in OBSERVABLES}


def why_cannot_give(name: str, settings: Mapping[str, Any], measure_time: float = 0.0) -> str | None:
    """Why a run of the resolved preset ``settings`` cannot give observable ``name`` (None when it can):
    a flow observable needs MIN_FLOW_FRAMES frames of the measuring window (``measure_time`` > 0 overrides the
    preset's own shortest window)."""
    o = OBSERVABLES[name]
    if not o.needs_frames:
        return None
    window = float(measure_time) if measure_time and measure_time > 0 else float(settings.get("measure_min_time", 0))
    dt = float(settings.get("sample_interval") or 0)
    frames = window / dt if dt > 0 else 0.0
    if frames < MIN_FLOW_FRAMES:
        return (f"its measuring window gives {frames:.0f} frame(s) ({window:g} s at sample_interval {dt:g} s); "
                f"the flow field needs {MIN_FLOW_FRAMES}")
    return None
