"""A study's measurements: what a calibration aims at, validated before any run starts.

``[[experiment.measurement]]`` entries of study.toml (observable, value, se; optional preset, tol, se_max), or, when
there are none, the one-measurement shorthand ``[experiment] dynamic_angle_deg``: a target with no SE of its own,
met within the ``[calibration]`` tolerance alone (the sequential calibration's original standard).

A measurement's ``preset`` is another operating condition of the calibrated model (the drum's speed): the two
presets' resolved settings may differ in :data:`OPERATING_KEYS` (and the measuring window) and nothing else.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Mapping

from analysis.errors import InputError
from analysis.study import schema
from analysis.study.observables import observable, why_cannot_give

RECORD_ORDER = ("observable", "value", "se", "tol", "se_max", "preset")   # a parsed entry's keys, in order
OPERATING_KEYS = ("speed_rpm",)                        # what a measurement's preset may change
WINDOW_KEYS = ("measure_min_time", "measure_max_time")  # how long a run measures: not the model


@dataclass(frozen=True)
class Measurement:
    """One measured value with its standard error and the confirmation standard it sets."""
    observable: str
    value: float
    se: float | None          # None: the shorthand target, met within tol alone
    tol: float                # a confirmed mean lies within max(tol, 2 sqrt(se^2 + se_mean^2)) of value
    se_max: float             # ... with an SE of the mean at most this
    preset: str | None = None  # another operating condition of the calibrated preset (None: the calibrated one)

    @property
    def label(self) -> str:
        return self.observable if self.preset is None else f"{self.observable}@{self.preset}"

    def band(self, se_mean: float) -> float:
        """How far a replicated mean with SE ``se_mean`` may lie from the value and still meet it."""
        if self.se is None:
            return self.tol
        s = se_mean if math.isfinite(se_mean) else 0.0
        return max(self.tol, 2.0 * math.sqrt(self.se ** 2 + s ** 2))


def parse_measurements(src: str, entries: Any, presets: Mapping[str, Any]) -> list[dict]:
    """The ``[[experiment.measurement]]`` list of study.toml, validated one entry at a time against its schema
    (plain dicts, defaults of tol and se_max left unset: they depend on [calibration]); [] when there is none."""
    if entries is None:
        return []
    if not isinstance(entries, list) or not entries or any(not isinstance(e, dict) for e in entries):
        raise InputError(f"{src}: [[experiment.measurement]] must be a list of tables")
    out, seen = [], set()
    ctx = schema.Ctx(preset_names=tuple(presets))
    for i, e in enumerate(entries, 1):
        where = f"{src}: [[experiment.measurement]] {i}"
        schema.check_keys(where, e, schema.MEASUREMENT_ENTRY)
        observable(e["observable"], where)
        given = schema.check_table(where, e, schema.MEASUREMENT_ENTRY, ctx)
        rec = {k: given[k] for k in RECORD_ORDER if k in given}
        key = (rec["observable"], rec.get("preset"))
        if key in seen:
            raise InputError(f"{where}: {rec['observable']}" + (f" at preset {key[1]}" if key[1] else "")
                             + " is measured twice: give it once")
        seen.add(key)
        out.append(rec)
    return out


def measurements_of(study) -> list[Measurement]:
    """The study's measurements with their standards filled in: the angle's tol and se_max from [calibration]
    (tol_deg, se_max_deg), any other observable's 2 x its se and its se; the shorthand when there is no list."""
    cal = study.calibration or {}
    tol_deg, se_max_deg = float(cal.get("tol_deg", 0.5)), float(cal.get("se_max_deg", 0.4))
    entries = study.experiment.get("measurement") or []
    if not entries:
        return [Measurement("dynamic_angle_deg", float(study.experiment["dynamic_angle_deg"]), None, tol_deg,
                            se_max_deg)]
    out = []
    for e in entries:
        angle = e["observable"] == "dynamic_angle_deg"
        out.append(Measurement(e["observable"], e["value"], e["se"],
                               e.get("tol", tol_deg if angle else 2.0 * e["se"]),
                               e.get("se_max", se_max_deg if angle else e["se"]), e.get("preset")))
    return out


def is_joint(study) -> bool:
    """True when the study lists its measurements (the joint calibration), False for the shorthand."""
    return bool(study.experiment.get("measurement"))


def check_against_presets(measurements: list[Measurement], preset_name: str, settings_of, measure_time: float,
                          where: str) -> None:
    """Before any run: every measurement's observable can be given by its preset's runs, and a measurement's own
    preset differs from the calibrated one only in its operating condition. ``settings_of(name)``: the resolved
    settings of a preset."""
    base = dict(settings_of(preset_name))
    for i, m in enumerate(measurements, 1):
        name = m.preset or preset_name
        s = base if m.preset is None else dict(settings_of(m.preset))
        why = why_cannot_give(m.observable, s, measure_time)
        if why:
            raise InputError(f"{where} {i}: preset {name} cannot give {m.observable}: {why}")
        if m.preset is not None:
            diff = sorted(k for k in set(s) | set(base) if k not in OPERATING_KEYS + WINDOW_KEYS
                          and s.get(k) != base.get(k))
            if diff:
                k = diff[0]
                raise InputError(f"{where} {i}: preset {m.preset} differs from the calibrated {preset_name} in "
                                 f"{k} ({base.get(k)!r} -> {s.get(k)!r}), not only in its operating condition "
                                 f"({', '.join(OPERATING_KEYS)})")


def settings_differ(ran_with: Mapping[str, Any], now: Mapping[str, Any]) -> list[str]:
    """Keys of both settings whose values differ, the measuring window aside (keys added to the presets since a
    run was made take their defaults, so only shared keys count)."""
    return sorted(k for k in now if k in ran_with and k not in WINDOW_KEYS and ran_with[k] != now[k])
