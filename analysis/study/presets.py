"""Run presets of a study: the settings one drum run needs, merged and validated (no YADE).

A preset is a table ``[presets.NAME]`` in study.toml. Every key below has a default; the
study's [drum] and [assumptions.drum_length] supply the drum geometry. ``like = "BASE"`` makes a
preset the preset BASE (itself resolved) with the preset's own keys on top, so a variant states
only what it changes. Times are simulated seconds, angles degrees, lengths metres.
"""
from __future__ import annotations

import json
import math
import os

from typing import Any, Mapping

from analysis.errors import InputError
from analysis.study import schema
from analysis.study.definition import RANGES, Study, check_range

LIKE = "like"   # a preset's base preset: its keys are the base's, resolved in turn, updated with the preset's own

# every key a preset takes and its default (the schema, analysis.study.schema.PRESET_KEYS, documents each)
DEFAULTS: dict[str, object] = {k: spec.default for k, spec in schema.PRESET_KEYS.keys.items() if k != LIKE}
# Keys of the single rolling interval, which study.toml does not take: written into the resolved settings,
# derived from object_rolling_hold and object_rolling_demand, so that a run recorded with them compares key by key
# (pipeline._stale_reason) and a change of hold or demand sets it aside. object_rolling_every = the hold;
# object_rolling_demand_every = None when the demand is recomputed with every torque (demand = hold), else the demand.
RENAMED = {"object_rolling_every": "object_rolling_hold", "object_rolling_demand_every": "object_rolling_demand"}
# Keys added to the schema after runs were committed, each with its default, the behaviour those runs had: at that
# default a key is left out of the settings digest (request.digest_of), so that the committed runs stay current.
ADDED_KEYS = {"tangential_damping": "stick", "cap_normal_force": "total"}
_GIVEN_RATIOS = "takes the damping ratios given (restitution_convention 'exact' or 'paper'), not YADE's en/es ('yade')"
# (key, value, other key, its value, why the two are refused together): each engine's needs of the law
EXCLUDED = (
    ("cap_normal_force", "elastic", "restitution_convention", "yade", _GIVEN_RATIOS),
    ("tangential_damping", "capped", "restitution_convention", "yade", _GIVEN_RATIOS),
    ("cap_normal_force", "elastic", "cohesion_model", "jkr",
     "adds its damping to YADE's Mindlin normal force, which the JKR engine replaces: use it with cohesion_model "
     "'mindlin'"),
    ("tangential_damping", "capped", "cohesion_model", "jkr",
     "caps with each contact's own friction, which the JKR engine rewrites: use it with cohesion_model 'mindlin'"),
    ("tangential_damping", "capped", "cap_normal_force", "elastic",
     "caps on YADE's total normal force: it does not take cap_normal_force = 'elastic'"),
)


def recorded_rolling_keys(hold: int, demand: int) -> dict:
    """The single-interval record of the engine's intervals (RENAMED): what a run made before the two holds."""
    return {"object_rolling_every": hold, "object_rolling_demand_every": None if demand == hold else demand}


def preset_keys(presets: Mapping[str, Mapping[str, Any]], name: str, where: Any) -> dict:
    """The keys preset ``name`` of the tables ``presets`` ([presets] of the study file ``where``) gives, its
    ``like`` chain resolved: the base's keys (its own base's under them), updated with the preset's own; ``like``
    itself dropped. InputError, one line, for an unknown preset or base, a chain that comes back on itself, or a
    key no preset takes."""
    if name not in presets:
        raise InputError(f"{where}: no preset '{name}' (have: {', '.join(sorted(presets)) or 'none'})")
    chain = [name]
    while (base := presets[chain[-1]].get(LIKE)) is not None:
        src = f"{where}: [presets.{chain[-1]}] {LIKE} = {base!r}"
        if not isinstance(base, str) or base not in presets:
            raise InputError(f"{src} must name a preset of the study ({', '.join(sorted(presets)) or 'none'})")
        if base in chain:
            cycle = chain[chain.index(base):] + [base]
            raise InputError(f"{src} closes a cycle ({' -> '.join(cycle)}); a chain must end at a preset without {LIKE}")
        chain.append(base)
    keys: dict = {}
    for n in reversed(chain):
        own = {k: v for k, v in presets[n].items() if k != LIKE}
        renamed = [k for k in own if k in RENAMED]
        if renamed:
            raise InputError(f"{where}: [presets.{n}]: '{renamed[0]}' is now '{RENAMED[renamed[0]]}' "
                             f"(object_rolling_hold: steps a torque is held; object_rolling_demand: steps between "
                             f"recomputations of the demand)")
        schema.check_keys(f"{where}: [presets.{n}]", own, schema.PRESET_KEYS)
        keys.update(own)
    return keys


def preset_settings(study: Study, name: str) -> dict:
    """The full settings of preset ``name`` (its ``like`` chain resolved, defaults filled in); raises InputError."""
    given = preset_keys(study.presets, name, study.path)
    src = f"{study.path}: [presets.{name}]"
    s = dict(DEFAULTS)
    s.update(given)
    for key, default in (("n_particles", study.drum["n_particles"]), ("drum_diameter", study.drum["diameter"]),
                         ("speed_rpm", study.drum["speed_rpm"])):
        if s[key] is None:
            s[key] = default
    if s["drum_length"] is None:
        v = study.assumptions.get("drum_length", {}).get("value", study.drum["diameter"])
        s["drum_length"] = float(v) if schema.is_number(v) else v   # not a number: refused below, by its key
    s = schema.check_values(src, s, schema.PRESET_KEYS)
    if s["object_rolling_demand"] % s["object_rolling_hold"]:
        raise InputError(f"{src}: object_rolling_demand = {s['object_rolling_demand']!r} must be a multiple of "
                         f"object_rolling_hold = {s['object_rolling_hold']!r} (the demand is recomputed when a "
                         f"torque is)")
    if s["rolling_model"] == "object" and s["rolling_lever"] != "sphere":
        raise InputError(f"{src}: rolling_model = 'object' takes each contact's own lever: leave rolling_lever "
                         f"at 'sphere' (it is {s['rolling_lever']!r})")
    for key, value, other, other_value, why in EXCLUDED:
        if s[key] == value and s[other] == other_value:
            raise InputError(f"{src}: {key} = {value!r} {why}")
    for a, b in (("settle_min_time", "settle_max_time"), ("spinup_min_time", "spinup_max_time"),
                 ("measure_min_time", "measure_max_time")):
        if s[a] > s[b]:
            raise InputError(f"{src}: {a} {s[a]!r} > {b} {s[b]!r} (need {a} <= {b})")
    check_drum_fits(src, s, load_template(os.path.join(study.directory, s["template"])))
    s.update(recorded_rolling_keys(s["object_rolling_hold"], s["object_rolling_demand"]))
    return s


def check_measure_time(measure_time) -> None:
    """InputError unless ``measure_time`` is a finite number of simulated seconds >= 0 (0: the preset's window)."""
    if not schema.is_finite(measure_time) or measure_time < 0:
        raise InputError(f"measure time {measure_time!r}: must be a number of simulated seconds >= 0 (0: the preset's)")


def with_measure_time(settings: dict, measure_time: float) -> dict:
    """``settings`` with a measuring phase of exactly ``measure_time`` simulated seconds (measure_min_time =
    measure_max_time), or unchanged for 0. Only the length of the measurement changes, not the physics: a
    confirmation measures longer to bring its standard error down. InputError if negative or not finite."""
    check_measure_time(measure_time)
    if measure_time == 0:
        return settings
    return {**settings, "measure_min_time": float(measure_time), "measure_max_time": float(measure_time)}


MAX_SOLID_FRACTION = 0.5   # particle volume / drum volume; a random packing (~0.6) would overfill the drum


def template_bounding_radius(template: dict) -> float:
    """Radius (m) of the smallest sphere about the clump's origin (its centre of mass) holding every sphere."""
    return max(math.sqrt(x * x + y * y + z * z) + r for x, y, z, r in template["spheres"])


def check_drum_fits(src: str, s: dict, template: dict) -> None:
    """InputError if the drum is too small for the clump or for ``n_particles`` of them."""
    rb = template_bounding_radius(template)
    if not s["drum_diameter"] > 4 * rb:
        raise InputError(f"{src}: drum_diameter = {s['drum_diameter']!r} m too small for the clump (bounding "
                         f"radius {rb:.4g} m): allowed > {4 * rb:.4g} m (two particles across)")
    if not s["drum_length"] > 2 * rb:
        raise InputError(f"{src}: drum_length = {s['drum_length']!r} m too short for the clump (bounding "
                         f"radius {rb:.4g} m): allowed > {2 * rb:.4g} m")
    vol = template.get("union_volume")
    if isinstance(vol, (int, float)) and vol > 0:
        drum = math.pi * (0.5 * s["drum_diameter"]) ** 2 * s["drum_length"]
        frac = s["n_particles"] * vol / drum
        if frac > MAX_SOLID_FRACTION:
            n_max = int(MAX_SOLID_FRACTION * drum / vol)
            raise InputError(f"{src}: n_particles = {s['n_particles']!r} do not fit the drum (solid fraction "
                             f"{frac:.2f} > {MAX_SOLID_FRACTION}): allowed 1..{n_max}")


def load_template(path: str) -> dict:
    """The clump template JSON (spheres [[x,y,z,r]...] in m, mass kg, principal_inertia kg m^2)."""
    try:
        with open(path, encoding="utf-8") as f:
            t = json.load(f)
    except OSError as exc:
        raise InputError(f"{path}: cannot read clump template ({exc.strerror})") from None
    except ValueError as exc:
        raise InputError(f"{path}: not valid JSON ({exc})") from None
    if not isinstance(t, dict):
        raise InputError(f"{path}: clump template must be a JSON object")
    for k in ("spheres", "mass", "principal_inertia"):
        if k not in t:
            raise InputError(f"{path}: clump template lacks '{k}'")
    ok = isinstance(t["spheres"], list) and t["spheres"] and all(
        isinstance(s, list) and len(s) == 4 and all(isinstance(v, (int, float)) and not isinstance(v, bool)
                                                   and math.isfinite(v) for v in s) and s[3] > 0
        for s in t["spheres"])
    if not ok:
        raise InputError(f"{path}: 'spheres' must be a non-empty list of [x, y, z, r>0] (m)")
    if isinstance(t["mass"], bool) or not isinstance(t["mass"], (int, float)) or not t["mass"] > 0:
        raise InputError(f"{path}: mass {t['mass']!r} must be > 0")
    return t


def validate_params(params: dict, where: str = "run parameters") -> None:
    """Physical range check of one run's contact parameters (InputError names the offender)."""
    for k, (lo, lo_in, hi, hi_in) in RANGES.items():
        if k not in params:
            raise InputError(f"{where}: missing parameter '{k}'")
        v = params[k]
        if not schema.is_finite(v):
            raise InputError(f"{where}: {k} = {v!r} is not a finite number")
        check_range(f"{where}", k, v)


def run_folder(study_dir: str, preset: str, run: int) -> str:
    """Where run ``run`` of ``preset`` lives: <study>/runs/<preset>/runNN."""
    return os.path.join(study_dir, "runs", preset, f"run{int(run):02d}")
