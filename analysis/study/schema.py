"""The schema of study.toml: every section, its keys, their types, ranges and allowed values, and the reason an
error gives; one checker applies it.

A :class:`Section` maps each key to a :class:`Key`: its default (:data:`REQUIRED`, :data:`ABSENT` = optional and
not filled in, or the value) and its :class:`Rule` s, tried in order; the first that fails gives the one-line
:class:`~analysis.errors.InputError`, worded by the section's :class:`Style`. A rule's reason may name the study's
factor keys and presets (``{c.factors}``, ``{c.presets}``: :class:`Ctx`). Checks between keys (a factor's levels
on one line, a preset's intervals) stay with the code that reads them.

A table-driven checker rather than pydantic (Debian's python3-pydantic 1.10): the errors are one line each, worded
per section as the tests pin them, and the checker needs no new package.

``python3 -m analysis.study.schema FILE...`` lists each key of a study.toml the schema does not know (make lint).
"""
from __future__ import annotations

import math
import re
import sys
import tomllib
from dataclasses import dataclass
from typing import Any, Callable

from analysis.errors import InputError

REQUIRED = object()   # Key default: the key must be given
ABSENT = object()     # Key default: optional, and left out when not given
NAME_RE = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")


@dataclass(frozen=True)
class Ctx:
    """What a rule may compare a value with: the study's factor keys and preset names."""
    factor_keys: tuple[str, ...] = ()
    preset_names: tuple[str, ...] = ()
    n_levels: int = 0

    @property
    def factors(self) -> str:
        return ", ".join(self.factor_keys)

    @property
    def presets(self) -> str:
        return ", ".join(sorted(self.preset_names)) or "none"

    @property
    def k(self) -> int:
        return len(self.factor_keys)


@dataclass(frozen=True)
class Rule:
    """``test(value, ctx)`` must hold, else the error gives ``reason``; ``form`` rewords it for this rule alone;
    ``each``: the test is ``inner``, applied to each item of a list (the key shown as ``key[i]``); ``then``: the
    value, once it passes, as the rules after it test and show it (e.g. float: an integer shown as 0.0)."""
    test: Callable[[Any, Ctx], bool]
    reason: str = ""
    form: str | None = None
    inner: "Rule | None" = None
    then: Callable[[Any], Any] | None = None


def rule(test: Callable[[Any], bool], reason: str, form: str | None = None) -> Rule:
    return Rule(lambda v, c: test(v), reason, form)


def each(inner: Rule) -> Rule:
    """``inner`` for each item of a list (the list's shape is another rule's)."""
    return Rule(lambda v, c: True, inner=inner)


def is_number(v: Any) -> bool:
    return not isinstance(v, bool) and isinstance(v, (int, float))


def is_int(v: Any) -> bool:
    return not isinstance(v, bool) and isinstance(v, int)


def is_finite(v: Any) -> bool:
    return is_number(v) and math.isfinite(v)


def is_text(v: Any) -> bool:
    return isinstance(v, str) and bool(v.strip())


def interval(text: str) -> tuple[float, bool, float, bool]:
    """``'(0, 0.5]'`` -> (low, low inclusive, high, high inclusive)."""
    lo, hi = (float(s) for s in text[1:-1].split(","))
    return lo, text[0] == "[", hi, text[-1] == "]"


def range_text(lo: float, lo_in: bool, hi: float, hi_in: bool) -> str:
    return f"{'[' if lo_in else '('}{lo:g}, {hi:g}{']' if hi_in else ')'}"


def within(v: float, lo: float, lo_in: bool, hi: float, hi_in: bool) -> bool:
    return (v >= lo if lo_in else v > lo) and (v <= hi if hi_in else v < hi)


def number(text: str, unit: str = "") -> Rule:
    """A number (not a bool) in the interval ``text``, e.g. ``'(0, 90)'``."""
    lim = interval(text)
    return rule(lambda v: is_number(v) and within(float(v), *lim), f"must be a number in {range_text(*lim)}{unit}")


def integer(lo: int, hi: int) -> Rule:
    return rule(lambda v: is_int(v) and lo <= v <= hi, f"must be an integer in {lo}..{hi}")


def one_of(*allowed: str) -> Rule:
    return rule(lambda v: v in allowed, f"(allowed: {', '.join(map(repr, allowed))})")


def run_ids(v: Any, distinct: bool = False) -> bool:
    return isinstance(v, list) and all(is_int(r) and r >= 1 for r in v) and \
        (not distinct or (bool(v) and len(set(v)) == len(v)))


# the physical range of a contact parameter, by name (a factor's levels, [fixed], [material] poisson_ratio)
RANGES: dict[str, tuple[float, bool, float, bool]] = {name: interval(text) for name, text in {
    "shear_modulus": "(0, inf)",
    "restitution": "(0, 1]",
    "static_friction": "[0, inf)",
    "rolling_friction": "[0, inf)",
    "interface_energy": "[0, inf)",
    "poisson_ratio": "(0, 0.5)",
}.items()}
# the contact parameters a drum run takes from the design (poisson_ratio is [material], constant)
FACTOR_PARAMETERS = ("shear_modulus", "restitution", "static_friction", "rolling_friction", "interface_energy")


def physical(name: str) -> Rule:
    """Inside the physical range of parameter ``name``."""
    lim = RANGES[name]
    return rule(lambda v: is_number(v) and within(v, *lim),
                f"outside the allowed range {range_text(*lim)} for {name}")


FINITE = rule(is_finite, "is not a finite number")
FINITE_FLOAT = Rule(FINITE.test, FINITE.reason, then=float)   # a finite number, passed on as a float (0 shown 0.0)
INT = rule(is_int, "is not an integer")
STRING = rule(lambda v: isinstance(v, str), "is not a string")
TEXT = rule(is_text, "must be a non-empty string")
BOOL = rule(lambda v: isinstance(v, bool), "must be true or false")
POSITIVE = rule(lambda v: v > 0, "must be > 0")
PRESET_NAME = Rule(lambda v, c: isinstance(v, str) and v in c.preset_names, "must name a preset of the study "
                   "({c.presets})")
FACTOR_KEY = Rule(lambda v, c: v in c.factor_keys, "must be a factor key ({c.factors})")


@dataclass(frozen=True)
class Key:
    """One key: its default (REQUIRED, ABSENT or the value), its rules in order, ``cast`` of the valid value;
    ``hint`` ends the error when it is missing; ``sub``: the schema of the table (or list of tables) it holds."""
    rules: tuple[Rule, ...] = ()
    default: Any = ABSENT
    cast: Callable[[Any], Any] | None = None
    hint: str = ""
    sub: "Section | None" = None


def key(*rules: Rule, default: Any = ABSENT, cast: Callable | None = None, hint: str = "",
        sub: "Section | None" = None) -> Key:
    return Key(rules, default, cast, hint, sub)


@dataclass(frozen=True)
class Style:
    """How a section words its errors (``where``: the file and section, e.g. 'study.toml: [drum]')."""
    value: str = "{where} {key} = {value!r} {reason}"
    unknown: str = "{where} unknown key '{key}' (allowed: {allowed})"
    missing: str = "{where}: missing key '{key}' (required: {required})"
    table: str = "{where} must be a table"
    missing_first: bool = True


# the required sections, [material], [drum], ...: "[drum] diameter: 0 must be > 0 m"
CORE = Style(value="{where} {key}: {value!r} {reason}", unknown="{where}: unknown key '{key}' (allowed: {allowed})",
             table="{where}: expected a table, got {table!r}")
# the optional sections, [calibration], [screen], ...: "[screen] worst = -1 must be an integer in 0..10"
OPTIONAL = Style()
PRESET = Style(value="{where}: {key} = {value!r} {reason}", unknown=CORE.unknown)
ENTRY = Style(unknown=CORE.unknown, table=CORE.table)
MEASUREMENT = Style(unknown=CORE.unknown, missing="{where}: missing '{key}'{hint}", missing_first=False)
FIXED = Style(value=CORE.value)
ASSUMPTIONS = Style(unknown="{where}: [assumptions.{key}]: no run reads it (read: {allowed}); state the "
                    "assumption as a comment, beside the setting that carries it")
SHOWN_WITHOUT_VALUE = "{where} {key} {reason}"


@dataclass(frozen=True)
class Section:
    """A table's keys (``keys``) and the wording of its errors; ``names``: a table of free names each holding a
    table of this schema instead ([factors.x1], [presets.NAME])."""
    keys: dict[str, Key]
    style: Style = OPTIONAL
    names: "Section | None" = None
    free: bool = False    # a table of free names to values ([crosscheck.yade]); no key is unknown

    @property
    def fills_defaults(self) -> bool:
        return any(k.default not in (REQUIRED, ABSENT) for k in self.keys.values())


def check_keys(where: str, table: Any, section: Section) -> dict:
    """InputError unless ``table`` is a table holding the required keys of ``section`` and no other."""
    st = section.style
    if not isinstance(table, dict):
        raise InputError(st.table.format(where=where, table=table))
    required = [k for k, spec in section.keys.items() if spec.default is REQUIRED]
    missing = [k for k in required if k not in table]
    unknown = [k for k in table if k not in section.keys]
    errors = []
    if missing:
        errors.append(st.missing.format(where=where, key=missing[0], required=", ".join(required),
                                        hint=section.keys[missing[0]].hint))
    if unknown:
        errors.insert(len(errors) if st.missing_first else 0,
                      st.unknown.format(where=where, key=unknown[0], allowed=", ".join(section.keys)))
    if errors:
        raise InputError(errors[0])
    return table


def _failure(r: Rule, name: str, value: Any, ctx: Ctx) -> tuple[Rule, str, Any] | None:
    if r.inner is not None:
        for i, item in enumerate(value):
            bad = _failure(r.inner, f"{name}[{i}]", item, ctx)
            if bad:
                return bad
        return None
    return None if r.test(value, ctx) else (r, name, value)


def check_value(where: str, name: str, value: Any, spec: Key, style: Style, ctx: Ctx = Ctx()) -> Any:
    """``value`` of key ``name`` checked by its rules (InputError at the first that fails), then cast."""
    for r in spec.rules:
        bad = _failure(r, name, value, ctx)
        if bad:
            r, name, value = bad
            raise InputError((r.form or style.value).format(where=where, key=name, value=value,
                                                            reason=r.reason.format(c=ctx)))
        if r.then is not None:
            value = r.then(value)
    return spec.cast(value) if spec.cast else value


def check_values(where: str, values: dict, section: Section, ctx: Ctx = Ctx()) -> dict:
    """Each value of ``values`` checked and cast by its key's rules (values of keys the section lacks unchecked)."""
    return {k: check_value(where, k, v, section.keys[k], section.style, ctx) if k in section.keys else v
            for k, v in values.items()}


def check_table(where: str, table: Any, section: Section, ctx: Ctx = Ctx()) -> dict:
    """``table`` checked against ``section``: its keys, then each value; the defaults filled in (in the schema's
    order then, else in the table's)."""
    check_keys(where, table, section)
    order = section.keys if section.fills_defaults else table
    given = {k: table.get(k, section.keys[k].default) for k in order}
    return check_values(where, {k: v for k, v in given.items() if v is not ABSENT}, section, ctx)


def entries(where: str, name: str, value: Any, section: Section, ctx: Ctx = Ctx()) -> list[dict]:
    """A list of inline tables, each checked against ``section`` (named ``where name``)."""
    if not isinstance(value, list) or any(not isinstance(e, dict) for e in value):
        raise InputError(f"{where} {name} must be a list of tables {{{', '.join(section.keys)}}}")
    return [check_table(f"{where} {name}", e, section, ctx) for e in value]


# --- the sections of study.toml -------------------------------------------------------------------------------
GT0 = rule(lambda v: v > 0, "must be > 0")
ANGLE = rule(lambda v: 0 < v < 90, "outside (0, 90) deg")
STUDY = Section({"name": key(default=REQUIRED), "title": key(), "source": key()}, CORE)
MATERIAL = Section({
    "particle_diameter": key(FINITE, GT0, default=REQUIRED),   # m
    "real_density": key(FINITE, GT0, default=REQUIRED),        # kg/m^3
    "poisson_ratio": key(FINITE, physical("poisson_ratio"), default=REQUIRED),
    "apparent_density": key(FINITE, GT0),
    "sphericity": key(FINITE, GT0),
    "particle_volume": key(FINITE, GT0),
    "spheres_per_particle": key(INT, rule(lambda v: v >= 1, "must be >= 1")),
}, CORE)
DRUM = Section({
    "diameter": key(FINITE, rule(lambda v: v > 0, "must be > 0 m"), default=REQUIRED),
    "speed_rpm": key(FINITE, rule(lambda v: v > 0, "must be > 0 rev/min"), default=REQUIRED),
    "n_particles": key(INT, GT0, default=REQUIRED),
}, CORE)
# one measured value of [[experiment.measurement]] (analysis.study.measurements)
POSITIVE_NUMBER = rule(lambda v: is_finite(v) and v > 0, "must be a positive number")
MEASUREMENT_ENTRY = Section({
    "observable": key(default=REQUIRED),          # a name of analysis.study.observables
    "value": key(rule(is_finite, "must be a finite number"), default=REQUIRED, cast=float),
    "se": key(POSITIVE_NUMBER, default=REQUIRED, cast=float, hint=" (the measurement's own standard error, > 0)"),
    "preset": key(Rule(lambda v, c: isinstance(v, str) and v in c.preset_names,
                       "is not a preset of [presets] ({c.presets})")),   # another operating condition
    "tol": key(POSITIVE_NUMBER, cast=float),
    "se_max": key(POSITIVE_NUMBER, cast=float),
}, MEASUREMENT)
EXPERIMENT = Section({
    "dynamic_angle_deg": key(FINITE, ANGLE),
    "dynamic_angle_implied_deg": key(FINITE, ANGLE),
    "replicates": key(INT, GT0),
    "measurement": key(sub=MEASUREMENT_ENTRY),
}, CORE)
DESIGN = Section({
    "kind": key(STRING, default=REQUIRED),
    "core": key(STRING, default=REQUIRED),
    "generator": key(STRING, default=REQUIRED),
    "n_center": key(INT, rule(lambda v: v >= 0, "must be >= 0"), default=REQUIRED),
    "coded_levels": key(rule(lambda v: isinstance(v, list) and len(v) >= 3, "must be a list of >= 3 numbers"),
                        each(FINITE),
                        rule(lambda v: all(b > a for a, b in zip(v, v[1:])) and {-1, 0, 1} <= set(v),
                             "must increase and contain -1, 0, 1"), default=REQUIRED),
    "run_order": key(),
    "table2": key(),
}, CORE)
SEED = Section({"value": key(INT, default=REQUIRED)}, CORE)
FACTOR = Section({
    "name": key(rule(lambda v: isinstance(v, str) and bool(NAME_RE.match(v)), "is not an identifier",
                     "{where}: {key} {value!r} {reason}"),
                rule(lambda v: v in FACTOR_PARAMETERS, "is not a contact parameter (allowed: "
                     + ", ".join(FACTOR_PARAMETERS) + ")", "{where}: {key} {value!r} {reason}"), default=REQUIRED),
    "unit": key(rule(lambda v: isinstance(v, str), "is not a string", "{where}: {key} {value!r} {reason}"),
                default=REQUIRED),
    "levels": key(Rule(lambda v, c: isinstance(v, list) and len(v) == c.n_levels,
                       "must be a list of {c.n_levels} numbers (one per coded level)", "{where}: {key} {reason}"),
                  each(FINITE), default=REQUIRED, cast=lambda v: tuple(float(x) for x in v)),
}, CORE)
FACTORS = Section({}, CORE, names=FACTOR)
ASSUMPTION = Section({"value": key(default=REQUIRED), "unit": key(), "why": key()}, CORE)
# [assumptions] entries a run reads (the presets' default drum length, analysis.study.presets): an entry no code
# reads would look like a setting and set nothing, so an assumption of any other kind is a comment in study.toml
ASSUMPTIONS_SECTION = Section({"drum_length": key(sub=ASSUMPTION)}, ASSUMPTIONS)
PAPER_SURFACE = Section({   # the paper's printed quadratic Phi = b0 + X'b + X'BX and the R2 it claims for it
    "b0": key(FINITE, default=REQUIRED, cast=float),
    "b": key(Rule(lambda v, c: isinstance(v, list) and len(v) == c.k,
                  "must be a list of {c.k} numbers (one per factor)", SHOWN_WITHOUT_VALUE),
             each(FINITE), default=REQUIRED, cast=lambda v: [float(x) for x in v]),
    "B": key(Rule(lambda v, c: isinstance(v, list) and len(v) == c.k
                  and all(isinstance(row, list) and len(row) == c.k for row in v),
                  "must be a {c.k} x {c.k} list of lists", SHOWN_WITHOUT_VALUE), each(each(FINITE)),
             rule(lambda v: all(v[i][j] == v[j][i] for i in range(len(v)) for j in range(len(v))),
                  "must be symmetric", SHOWN_WITHOUT_VALUE),
             default=REQUIRED, cast=lambda v: [[float(x) for x in row] for row in v]),
    "r2_claimed": key(FINITE, cast=float),
}, CORE)
RUN_IDS = rule(run_ids, "must be a list of run ids (integers >= 1)")
DISTINCT_RUN_IDS = rule(lambda v: run_ids(v, distinct=True), "must be a list of distinct run ids (integers >= 1)")
PAPER = Section({   # what the source paper says of its own analysis (no claim when the study has no [paper])
    "removed_runs": key(RUN_IDS, default=[], cast=list),
    "best_runs": key(RUN_IDS, default=[], cast=list),
    "dominant_factors": key(Rule(lambda v, c: isinstance(v, list) and all(f in c.factor_keys for f in v),
                                 "must be a list of factor keys ({c.factors})"), default=[], cast=list),
    "removed_note": key(rule(lambda v: isinstance(v, str), "must be a string"), default=""),   # its removed runs
    "star_note": key(rule(lambda v: isinstance(v, str), "must be a string"), default=""),      # its * runs
    "surface": key(default=None, sub=PAPER_SURFACE),
})
FIXED_SECTION = Section({name: key(FINITE_FLOAT, physical(name)) for name in FACTOR_PARAMETERS}, FIXED)
CALIBRATION = Section({   # make calibrate: the sequential calibration
    # the two factor keys the family is traced in; the others stay at the design centre
    "free": key(Rule(lambda v, c: isinstance(v, list) and len(v) == 2 and all(f in c.factor_keys for f in v)
                     and len(set(v)) == 2, "must be two different factor keys of {c.factors}"),
                default=None),
    "tol_deg": key(number("(0, 90)"), default=0.5, cast=float),  # a confirmed set's mean within this of the angle
    "se_max_deg": key(number("(0, 90)"), default=0.4, cast=float),   # ... with a standard error at most this
    "wall_min": key(number("(0, 1)"), default=0.8, cast=float),  # ... every wall layer turning >= this of the drum
    "p_min": key(number("(0, 1)"), default=0.95, cast=float),    # proposals where P(wall ratio >= wall_min) >= this
    "n_sets": key(integer(1, 20), default=3),                   # sets confirmed along the target set
    "measure_time": key(number("(-1e-12, 1e4)"), default=0.0, cast=float),   # s measured a run (0: the preset's)
    "max_replicates": key(integer(1, 20), default=6),           # a point given up after this many replicates
    # run folders of the same preset in other studies, reused as prior data
    "library": key(rule(lambda v: isinstance(v, list) and all(isinstance(p, str) and p for p in v),
                        "must be a list of run folders (paths relative to the study)"), default=[], cast=list),
    # coded: the 95 % region counts as one set when no wider than this in each free factor
    "identified_extent": key(number("(0, 10]", " (coded units)"), default=0.8, cast=float),
})
CLUMP = Section({   # the clump template's shape and what it records (analysis.model.clump_template)
    "taper": key(number("[0, 1.9]"), cast=float),                 # -: half-width +-taper/2 narrow to broad end
    "bend_per_r": key(number("[0, 1]"), cast=float),              # 1/r: curvature of the centre line
    "jitter_over_r": key(number("[0, 0.5]"), cast=float),         # r: std of each centre's fixed-seed displacement
    "width_over_thickness": key(number("[1, 10]"), cast=float),   # -: how flat the body is
    "sphericity_sd": key(number("[0, 1]"), cast=float),           # -: the measured sphericity's spread
    "label": key(TEXT),                                           # what the particle is (default: the study name)
    "about": key(TEXT),                                           # the template's first line
    "note": key(TEXT),                                            # a remark on the source
    # record [material] particle_diameter in the template under this key
    "measured_diameter_key": key(TEXT, rule(lambda v: bool(NAME_RE.match(v)), "is not an identifier")),
})
CONTRAST = Section({   # an effect of EDEM's table a candidate earns a full design by reproducing
    "name": key(TEXT, default=REQUIRED),                                  # what it is, on the page
    "plus": key(DISTINCT_RUN_IDS, default=REQUIRED, cast=list),           # mean angle of these runs ...
    "minus": key(DISTINCT_RUN_IDS, default=REQUIRED, cast=list),          # ... minus that of these
    "min_fraction": key(number("(0, 1]"), default=0.5, cast=float),       # EDEM's sign and this share of its size
}, ENTRY)
SCREEN = Section({   # the loop's screening of candidate model variants at decisive design points
    "baseline": key(PRESET_NAME, default=None),   # the preset the candidates are measured against
    "worst": key(integer(0, 10), default=2),      # points: the baseline's largest misses among consistent runs,
    "pair_factor": key(Rule(lambda v, c: v is None or v in c.factor_keys, FACTOR_KEY.reason),
                       default=None),             # ... both axial ends of this coded factor (optional),
    "centre": key(BOOL, default=True),            # ... the first centre point,
    "slipping": key(integer(0, 10), default=1),   # ... and this many beds the baseline flags
    "min_gain_deg": key(number("[0, 90)"), default=1.0, cast=float),   # a full design recommended at this gain
    "max_regime_loss": key(rule(lambda v: is_int(v) and v >= 0, "must be an integer >= 0 (runs)"),
                           default=1),            # ... and at most this loss of agreement with the slip flags
    "contrasts": key(default=[], sub=CONTRAST),   # ... or it reproduces one of these effects of EDEM's
    # preset -> why it should run although it loses more regime agreement (shown on the page)
    "regime_reasons": key(Rule(lambda v, c: isinstance(v, dict) and all(p in c.preset_names for p in v)
                               and all(is_text(t) for t in v.values()),
                               "must be a table of preset = \"why it should run anyway\" (presets: {c.presets})"),
                          default={}, cast=dict, sub=Section({}, free=True)),
})
SPEEDS = Section({   # make speeds: the calibration's confirmed family at other drum speeds
    "base": key(PRESET_NAME, default=None),   # the preset whose calibration's confirmed sets are run
    # presets that differ from it in their drum speed (speed_rpm)
    "presets": key(Rule(lambda v, c: isinstance(v, list) and 1 <= len(v) <= 3
                        and all(isinstance(p, str) and p in c.preset_names for p in v) and len(set(v)) == len(v),
                        "must be a list of 1 to 3 distinct presets of the study ({c.presets})"), default=None),
    "replicates": key(integer(1, 6), default=1),   # runs of each set at each speed (own seeds)
})
AXIAL_PAIR = Section({"low": key(default=REQUIRED), "high": key(default=REQUIRED),
                      "com_angle": key(BOOL, default=False)}, ENTRY)
FACTORIAL_NOTE = Section({"factor": key(FACTOR_KEY, default=REQUIRED),
                          "level": key(Rule(FINITE.test, FINITE.reason, CORE.value), default=REQUIRED, cast=float),
                          "note": key(TEXT, default=REQUIRED)}, ENTRY)
CROSSCHECK = Section({   # python3 -m analysis crosscheck: the LIGGGHTS cross-check
    "preset": key(PRESET_NAME, default=None),   # whose drum, particle count and phase rules the points take
    "points": key(DISTINCT_RUN_IDS, default=None, cast=list),                # the design runs of the table, in table order
    "axial_pairs": key(default=[], sub=AXIAL_PAIR),   # effects high minus low (and of the COM angle if com_angle)
    "factorial_notes": key(default=[], sub=FACTORIAL_NOTE),   # words the table adds to a factorial point
    # YADE presets set beside LIGGGHTS: preset -> column label, in table order
    "yade": key(Rule(lambda v, c: isinstance(v, dict) and all(p in c.preset_names for p in v)
                     and all(is_text(t) for t in v.values()), "must be a table of presets of the study "
                     "({c.presets}), each with its column label", SHOWN_WITHOUT_VALUE),
                default={}, cast=dict, sub=Section({}, free=True)),
    "common": key(default=[]),   # the RMSE on the same points: where these YADE presets and LIGGGHTS all have one
})
POSITIVE_SETTING = rule(lambda v: is_finite(v) and v > 0, "must be a number > 0")
COUNT = rule(is_int, "must be an integer >= 1")
STEPS = rule(lambda v: is_int(v) and v >= 1, "must be an integer >= 1")
NON_NEGATIVE = rule(lambda v: is_finite(v) and v >= 0, "must be a number >= 0")
PRESET_KEYS = Section({   # one drum run's settings: [presets.NAME] (analysis.study.presets)
    "like": key(),   # the preset's base: its keys are the base's, resolved in turn, updated with the preset's own
    "template": key(rule(lambda v: isinstance(v, str) and bool(v), "must be a file name in the study folder"),
                    default="clump_template.json"),   # file in the study folder
    "n_particles": key(POSITIVE_SETTING, COUNT, default=None, cast=int),   # default: [drum] n_particles
    "drum_diameter": key(POSITIVE_SETTING, default=None),   # default: [drum] diameter
    "drum_length": key(POSITIVE_SETTING, default=None),     # default: [assumptions.drum_length] value
    "speed_rpm": key(POSITIVE_SETTING, default=None),       # default: [drum] speed_rpm
    "drum_segments": key(POSITIVE_SETTING, COUNT, default=48, cast=int),   # facets around the circumference
    "wall_friction": key(Rule(lambda v, c: v is None or physical("static_friction").test(v, c),
                              physical("static_friction").reason, "{where}: {key}: {value!r} {reason}"),
                         default=None),             # None = the run's static friction
    # 'exact' (rebound e as asked, as EDEM), 'paper' (Eqs. 4, 6 betas), 'yade'
    "restitution_convention": key(one_of("exact", "paper", "yade"), default="exact"),
    # Eq. 7's R_i: 'sphere' = member radius (YADE); 'particle' = mean distance of the clump surface from its
    # centre of mass (EDEM's R_i)
    "rolling_lever": key(one_of("sphere", "particle"), default="sphere"),
    # 'relative': YADE's rolling spring on the relative rotation, capped at eta R |Fn|; 'object': Eq. 7 literally,
    # a torque on each particle's own rotation, R_i per contact (contact_model.ObjectRolling)
    "rolling_model": key(one_of("relative", "object"), default="relative"),
    # 'object': steps a computed torque is held (the engine's PyRunner period; 1 = a fresh torque every step)
    "object_rolling_hold": key(STEPS, default=10),
    # 'object': steps between recomputations of Eq. 7's demand mu_r sum_c R_c |Fn_c| from the contacts (the walk,
    # the cost); a multiple of object_rolling_hold (= hold: recomputed with every torque)
    "object_rolling_demand": key(STEPS, default=10),
    # 'object': 'stop' = a torque never reverses a spin within its hold (the corrected engine); 'none' = EDEM's
    # constant torque as it reads: the full demand against the spin, a slow spin reversed at every update
    "object_rolling_cap": key(one_of("stop", "none"), default="stop"),
    # 'mindlin': YADE's Mindlin law with includeAdhesion (DMT-like, pull-off 4 pi gamma_yade R*); 'jkr': the law
    # without adhesion + the JKR engine (yade_scripts.jkr_cohesion, the paper's Eqs. 8-12, friction on the
    # repulsive part)
    "cohesion_model": key(one_of("mindlin", "jkr"), default="mindlin"),
    # 'stick': YADE's law alone (tangential damping only on a sticking contact); 'always': the damping -cs v_s added to
    # sliding contacts too, outside the Coulomb cap (yade_scripts.sliding_damping); 'capped': the damping at every
    # step with the cap on elastic plus damping, the spring rescaled (LAMMPS; yade_scripts.capped_damping);
    # docs/contact_model.md 8
    "tangential_damping": key(one_of("stick", "always", "capped"), default="stick"),
    # the normal force the Coulomb cap multiplies: 'total' = YADE's law (elastic + normal damping); 'elastic' = the
    # elastic force alone, the normal damping added after the law (yade_scripts.normal_damping; docs/contact_model.md 8)
    "cap_normal_force": key(one_of("total", "elastic"), default="total"),
    # 'jkr': w = gamma ('eq12', pull-off Eq. 12's 3/2 pi gamma R*) or 2 gamma ('eq8')
    "jkr_work": key(one_of("eq12", "eq8"), default="eq12"),
    # 'jkr': contact made at touch, kept to delta_c (True); or the curve on approach too, no loop energy (False;
    # needs geometry at a gap)
    "jkr_hysteresis": key(BOOL, default=True),
    "fill_rounds": key(POSITIVE_SETTING, COUNT, default=12, cast=int),   # random-addition rounds, each settled
    "fill_max_failures": key(POSITIVE_SETTING, COUNT, default=3000, cast=int),   # rejected tries ending a round
    "fill_settle_time": key(POSITIVE_SETTING, default=0.08),   # s of settling between rounds
    # of the Rayleigh time (paper sec. 3.2)
    "dt_fraction": key(POSITIVE_SETTING, rule(lambda v: v <= 0.5, "above 0.5 of the Rayleigh time is unstable"),
                       default=0.2),
    "verlet_factor": key(rule(is_finite, "must be a finite number"), default=0.1),   # collider Verlet distance, r
    "sample_interval": key(POSITIVE_SETTING, default=0.04),   # s between angle samples
    "settle_speed": key(POSITIVE_SETTING, default=0.01),  # m/s: settled when the rms particle speed is below this
    "settle_min_time": key(NON_NEGATIVE, default=0.1),
    "settle_max_time": key(POSITIVE_SETTING, default=1.0),
    "spinup_min_time": key(NON_NEGATIVE, default=0.5),
    "spinup_max_time": key(POSITIVE_SETTING, default=3.0),
    "steady_window": key(POSITIVE_SETTING, default=0.4),  # s, windows compared by the steady-state test
    "steady_tol_deg": key(POSITIVE_SETTING, default=1.0),
    "measure_min_time": key(POSITIVE_SETTING, default=1.0),
    "measure_max_time": key(POSITIVE_SETTING, default=3.0),
    "target_se_deg": key(POSITIVE_SETTING, default=0.3),
    "max_speed": key(POSITIVE_SETTING, default=3.0),      # m/s rms: above this the run has blown up
    "max_overlap_fraction": key(POSITIVE_SETTING, default=0.25),   # of the sphere radius
    # wall-layer rotation below this fraction of the drum's = slip
    "slip_ratio": key(rule(lambda v: is_number(v) and 0 <= v <= 1, "outside the allowed range [0, 1]"),
                      default=0.5),
}, PRESET)
PRESETS = Section({}, CORE, names=PRESET_KEYS)
# the file: its sections, the seven required ones first
FILE = Section({
    "study": key(default=REQUIRED, sub=STUDY),
    "material": key(default=REQUIRED, sub=MATERIAL),
    "drum": key(default=REQUIRED, sub=DRUM),
    "experiment": key(default=REQUIRED, sub=EXPERIMENT),
    "factors": key(default=REQUIRED, sub=FACTORS),
    "design": key(default=REQUIRED, sub=DESIGN),
    "seed": key(default=REQUIRED, sub=SEED),
    "assumptions": key(sub=ASSUMPTIONS_SECTION),
    "presets": key(sub=PRESETS),
    "paper": key(sub=PAPER),
    "calibration": key(sub=CALIBRATION),
    "clump": key(sub=CLUMP),
    "screen": key(sub=SCREEN),
    "speeds": key(sub=SPEEDS),
    "fixed": key(sub=FIXED_SECTION),
    "crosscheck": key(sub=CROSSCHECK),
}, CORE)


def unknown_keys(data: Any, section: Section = FILE, path: str = "") -> list[str]:
    """Dotted paths of the keys in ``data`` (a parsed study.toml) that ``section`` does not know, at any depth."""
    if isinstance(data, list):
        return [p for i, item in enumerate(data) for p in unknown_keys(item, section, f"{path}[{i}]")]
    if not isinstance(data, dict) or section.free:
        return []
    out = []
    for k, v in data.items():
        here = f"{path}.{k}" if path else k
        if section.names is not None:
            out += unknown_keys(v, section.names, here)
        elif k not in section.keys:
            out.append(here)
        elif section.keys[k].sub is not None:
            out += unknown_keys(v, section.keys[k].sub, here)
    return out


def main(argv: list[str]) -> int:
    """Print each key of the study files ``argv`` the schema does not know; 1 if there is one."""
    bad = 0
    for name in argv:
        with open(name, "rb") as f:
            for k in unknown_keys(tomllib.load(f)):
                print(f"{name}: key {k} is not in the study schema (analysis/study/schema.py)")
                bad += 1
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
