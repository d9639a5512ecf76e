"""Load and validate a study folder (``study.toml``, parsed with tomllib, never evaluated).

Units are SI (Pa, m, kg, J/m^2, rev/min for ``speed_rpm``), angles in degrees.
Coded <-> physical is linear through the -1/0/+1 levels of the factor table:
``physical = centre + coded * (level(+1) - centre)``.
"""
from __future__ import annotations

import math
import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from analysis.errors import InputError
from analysis.study.measurements import parse_measurements

SECTIONS_REQUIRED = ("study", "material", "drum", "experiment", "factors", "design", "seed")
SECTIONS_OPTIONAL = ("assumptions", "presets", "paper", "calibration", "clump", "screen", "speeds", "fixed",
                     "crosscheck")
KEYS: dict[str, tuple[tuple[str, ...], tuple[str, ...]]] = {
    # section: (required keys, optional keys)
    "study": (("name",), ("title", "source")),
    "material": (("particle_diameter", "real_density", "poisson_ratio"),
                 ("apparent_density", "sphericity", "particle_volume", "spheres_per_particle")),
    "drum": (("diameter", "speed_rpm", "n_particles"), ()),
    "experiment": ((), ("dynamic_angle_deg", "dynamic_angle_implied_deg", "replicates", "measurement")),
    "design": (("kind", "core", "generator", "n_center", "coded_levels"), ("run_order", "table2")),
    "seed": (("value",), ()),
}
FACTOR_KEYS = ("name", "unit", "levels")
# [assumptions] entries a run reads (the presets' default drum length, analysis.study.presets): an entry no code
# reads would look like a setting and set nothing, so an assumption of any other kind is a comment in study.toml
ASSUMPTIONS_READ = ("drum_length",)
# physical range of a factor value, by parameter name: (low, low_inclusive, high, high_inclusive)
RANGES: dict[str, tuple[float, bool, float, bool]] = {
    "shear_modulus": (0.0, False, math.inf, False),
    "restitution": (0.0, False, 1.0, True),
    "static_friction": (0.0, True, math.inf, False),
    "rolling_friction": (0.0, True, math.inf, False),
    "interface_energy": (0.0, True, math.inf, False),
    "poisson_ratio": (0.0, False, 0.5, False),
}
# the contact parameters a drum run takes from the design (poisson_ratio is [material], constant)
FACTOR_PARAMETERS = ("shear_modulus", "restitution", "static_friction", "rolling_friction", "interface_energy")
NAME_RE = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")


def _range_text(lo: float, lo_in: bool, hi: float, hi_in: bool) -> str:
    return f"{'[' if lo_in else '('}{lo:g}, {hi:g}{']' if hi_in else ')'}"


def check_range(where: str, name: str, value: float) -> None:
    """Raise InputError if ``value`` is outside the physical range of parameter ``name``."""
    if name not in RANGES:
        return
    lo, lo_in, hi, hi_in = RANGES[name]
    ok = (value >= lo if lo_in else value > lo) and (value <= hi if hi_in else value < hi)
    if not ok:
        raise InputError(f"{where}: {value!r} outside the allowed range {_range_text(lo, lo_in, hi, hi_in)} for {name}")


def _num(where: str, value: Any, integer: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        kind = "an integer" if integer else "a finite number"
        raise InputError(f"{where}: {value!r} is not {kind}")
    if integer and not isinstance(value, int):
        raise InputError(f"{where}: {value!r} is not an integer")
    return value


@dataclass(frozen=True)
class Factor:
    """A coded factor ``key`` (x1..xk) for physical parameter ``name`` [unit]; ``levels`` at ``coded_levels``."""
    key: str
    name: str
    unit: str
    levels: tuple[float, ...]
    coded_levels: tuple[float, ...]

    @property
    def centre(self) -> float:
        return self.levels[self.coded_levels.index(0.0)]

    @property
    def half_range(self) -> float:
        """level(+1) - centre, the physical step of one coded unit."""
        return self.levels[self.coded_levels.index(1.0)] - self.centre

    def to_physical(self, coded: Any) -> Any:
        """centre + coded * half_range; exactly the table value at coded -1, 0, +1."""
        c = np.asarray(coded, float)
        out = self.centre + c * self.half_range
        for lev in (-1.0, 0.0, 1.0):
            out = np.where(c == lev, self.levels[self.coded_levels.index(lev)], out)
        return out if np.ndim(coded) else float(out)

    def to_coded(self, physical: Any) -> Any:
        return (np.asarray(physical, float) - self.centre) / self.half_range if np.ndim(physical) else \
            (float(physical) - self.centre) / self.half_range


@dataclass(frozen=True)
class Study:
    """A validated study: sections of study.toml as dicts, factors as :class:`Factor`."""
    path: Path
    name: str
    title: str
    material: dict[str, Any]
    drum: dict[str, Any]
    experiment: dict[str, Any]
    factors: list[Factor]
    design: dict[str, Any]
    assumptions: dict[str, dict[str, Any]]
    seed: int
    presets: dict[str, dict[str, Any]] = field(default_factory=dict)
    # [paper]: what the source paper says of its own analysis (removed_runs, best_runs, dominant_factors, the notes
    # it gives for them, its printed surface); PAPER_DEFAULTS (no claim) when the study has no [paper] section
    paper: dict[str, Any] = field(default_factory=lambda: dict(PAPER_DEFAULTS))
    # [calibration]: the sequential calibration's free factors and its confirmation standard (CALIBRATION_DEFAULTS)
    calibration: dict[str, Any] = field(default_factory=dict)
    # [clump]: the clump template's shape and what it records (CLUMP_KEYS; analysis.model.clump_template)
    clump: dict[str, Any] = field(default_factory=dict)
    # [screen]: the loop's screening of candidate model variants at decisive design points (SCREEN_DEFAULTS)
    screen: dict[str, Any] = field(default_factory=dict)
    # [speeds]: the calibration's confirmed family run at other drum speeds (SPEEDS_DEFAULTS; make speeds)
    speeds: dict[str, Any] = field(default_factory=dict)
    # [crosscheck]: the LIGGGHTS cross-check's design points, their pairs and notes, its YADE columns
    # (CROSSCHECK_DEFAULTS); {} when the study defines no cross-check
    crosscheck: dict[str, Any] = field(default_factory=dict)
    # [fixed]: contact parameters held constant (parameter name -> SI value), those that are not factors
    fixed: dict[str, float] = field(default_factory=dict)
    # True when study.toml has a [paper] section: the report then sets the study's runs beside the paper's
    has_paper: bool = False

    @property
    def directory(self) -> Path:
        return self.path.parent

    @property
    def factor_keys(self) -> list[str]:
        return [f.key for f in self.factors]

    def factor(self, key_or_name: str) -> Factor:
        for f in self.factors:
            if key_or_name in (f.key, f.name):
                return f
        raise KeyError(key_or_name)

    def to_physical(self, coded: pd.DataFrame) -> pd.DataFrame:
        """Copy of ``coded`` with a physical column (parameter name) added for each x column."""
        out = coded.copy()
        for f in self.factors:
            if f.key in out.columns:
                out[f.name] = f.to_physical(out[f.key].to_numpy(float))
        return out

    def to_coded(self, physical: pd.DataFrame) -> pd.DataFrame:
        """Copy of ``physical`` with the coded columns x1..xk added from the parameter-name columns."""
        out = physical.copy()
        for f in self.factors:
            if f.name in out.columns:
                out[f.key] = f.to_coded(out[f.name].to_numpy(float))
        return out

    def table_path(self, key: str = "table2") -> Path:
        return self.directory / str(self.design[key])

    @property
    def paper_table(self) -> Path | None:
        """The paper's own run table ([design] table2) when the study compares with a paper, else None."""
        return self.table_path() if self.has_paper and self.design.get("table2") else None


def _check_keys(where: str, table: Any, required: tuple[str, ...], optional: tuple[str, ...]) -> dict:
    if not isinstance(table, dict):
        raise InputError(f"{where}: expected a table, got {table!r}")
    missing = [k for k in required if k not in table]
    if missing:
        raise InputError(f"{where}: missing key '{missing[0]}' (required: {', '.join(required)})")
    unknown = [k for k in table if k not in required + optional]
    if unknown:
        raise InputError(f"{where}: unknown key '{unknown[0]}' (allowed: {', '.join(required + optional)})")
    return table


def _factor(src: str, key: str, tab: Any, coded_levels: tuple[float, ...]) -> Factor:
    where = f"{src}: [factors.{key}]"
    _check_keys(where, tab, FACTOR_KEYS, ())
    name, unit, levels = tab["name"], tab["unit"], tab["levels"]
    if not isinstance(name, str) or not NAME_RE.match(name):
        raise InputError(f"{where}: name {name!r} is not an identifier")
    if name not in FACTOR_PARAMETERS:
        raise InputError(f"{where}: name {name!r} is not a contact parameter (allowed: {', '.join(FACTOR_PARAMETERS)})")
    if not isinstance(unit, str):
        raise InputError(f"{where}: unit {unit!r} is not a string")
    if not isinstance(levels, list) or len(levels) != len(coded_levels):
        raise InputError(f"{where}: levels must be a list of {len(coded_levels)} numbers (one per coded level)")
    lv = tuple(float(_num(f"{where} levels[{i}]", v)) for i, v in enumerate(levels))
    for i in range(1, len(lv)):
        if not lv[i] > lv[i - 1]:
            raise InputError(f"{where}: levels not increasing: {lv[i - 1]!r} then {lv[i]!r}")
    for i, v in enumerate(lv):
        check_range(f"{where} levels[{i}]", name, v)
    f = Factor(key, name, unit, lv, coded_levels)
    lo, hi = lv[coded_levels.index(-1.0)], lv[coded_levels.index(1.0)]
    if not math.isclose(f.centre - lo, hi - f.centre, rel_tol=1e-6):
        raise InputError(f"{where}: levels -1/0/+1 ({lo!r}, {f.centre!r}, {hi!r}) are not equally spaced")
    for c, v in zip(coded_levels, lv):  # axial levels: linear map within 0.01 coded unit (printed rounding)
        if abs(f.to_coded(v) - c) > 0.01:
            raise InputError(f"{where}: level {v!r} at coded {c} is not on the line through the -1/0/+1 levels "
                             f"(it codes to {f.to_coded(v):.4f})")
    return f


def _section(where: str, table: Any, allowed: dict) -> str:
    """An optional section ``where`` (e.g. 'study.toml: [paper]') must be a table of ``allowed``'s keys; ``where``."""
    if not isinstance(table, dict):
        raise InputError(f"{where} must be a table")
    unknown = [k for k in table if k not in allowed]
    if unknown:
        raise InputError(f"{where} unknown key '{unknown[0]}' (allowed: {', '.join(allowed)})")
    return where


PAPER_DEFAULTS: dict[str, Any] = {"removed_runs": [], "best_runs": [], "dominant_factors": [],
                                  "removed_note": "", "star_note": "", "surface": None}
PAPER_SURFACE_KEYS = ("b0", "b", "B", "r2_claimed")


def _paper_surface(src: str, table: Any, k: int) -> dict[str, Any]:
    """[paper.surface]: the paper's printed quadratic Phi = b0 + X'b + X'BX (b: k numbers, B: k x k symmetric)
    and the R2 it claims for it."""
    where = f"{src}: [paper.surface]"
    _check_keys(where, table, ("b0", "b", "B"), ("r2_claimed",))
    b0 = float(_num(f"{where} b0", table["b0"]))
    b, B = table["b"], table["B"]
    if not isinstance(b, list) or len(b) != k:
        raise InputError(f"{where} b must be a list of {k} numbers (one per factor)")
    if not isinstance(B, list) or len(B) != k or any(not isinstance(row, list) or len(row) != k for row in B):
        raise InputError(f"{where} B must be a {k} x {k} list of lists")
    bv = [float(_num(f"{where} b[{i}]", v)) for i, v in enumerate(b)]
    Bv = [[float(_num(f"{where} B[{i}][{j}]", v)) for j, v in enumerate(row)] for i, row in enumerate(B)]
    if any(Bv[i][j] != Bv[j][i] for i in range(k) for j in range(k)):
        raise InputError(f"{where} B must be symmetric")
    r2 = table.get("r2_claimed")
    if r2 is not None:
        r2 = float(_num(f"{where} r2_claimed", r2))
    return {"b0": b0, "b": bv, "B": Bv, "r2_claimed": r2}


def _paper_section(src: str, table: Any, factor_keys: list[str]) -> dict[str, Any]:
    """[paper]: removed_runs and best_runs (lists of run ids >= 1), dominant_factors (factor keys), the paper's words
    for its removed runs and its * runs (removed_note, star_note), its printed surface ([paper.surface])."""
    _section(f"{src}: [paper]", table, PAPER_DEFAULTS)
    out = {k: table.get(k, list(v) if isinstance(v, list) else v) for k, v in PAPER_DEFAULTS.items()}
    for k in ("removed_runs", "best_runs"):
        v = out[k]
        if not isinstance(v, list) or any(isinstance(r, bool) or not isinstance(r, int) or r < 1 for r in v):
            raise InputError(f"{src}: [paper] {k} = {table.get(k)!r} must be a list of run ids (integers >= 1)")
    v = out["dominant_factors"]
    if not isinstance(v, list) or any(f not in factor_keys for f in v):
        raise InputError(f"{src}: [paper] dominant_factors = {table.get('dominant_factors')!r} must be a list of "
                         f"factor keys ({', '.join(factor_keys)})")
    for k in ("removed_note", "star_note"):
        if not isinstance(out[k], str):
            raise InputError(f"{src}: [paper] {k} = {out[k]!r} must be a string")
    if out["surface"] is not None:
        out["surface"] = _paper_surface(src, out["surface"], len(factor_keys))
    return out


def _fixed_section(src: str, table: Any, factor_names: list[str]) -> dict[str, float]:
    """[fixed]: contact parameters held constant over the design (name -> SI value), range-checked; none of them a
    factor."""
    if table is None:
        return {}
    if not isinstance(table, dict):
        raise InputError(f"{src}: [fixed] must be a table")
    out = {}
    for k, v in table.items():
        if k not in FACTOR_PARAMETERS:
            raise InputError(f"{src}: [fixed] unknown key '{k}' (allowed: {', '.join(FACTOR_PARAMETERS)})")
        if k in factor_names:
            raise InputError(f"{src}: [fixed] {k} is also a factor: give it one place")
        out[k] = float(_num(f"{src}: [fixed] {k}", v))
        check_range(f"{src}: [fixed] {k}", k, out[k])
    return out


# [calibration] key -> default (None: required when the section is used); make calibrate
CALIBRATION_DEFAULTS: dict[str, Any] = {
    "free": None,             # the two factor keys the family is traced in; the others stay at the design centre
    "tol_deg": 0.5,           # a confirmed set's replicated mean within this of the experiment's angle
    "se_max_deg": 0.4,        # ... with a standard error of the mean at most this
    "wall_min": 0.8,          # ... and every replicate's wall layer turning at >= this share of the drum's
    "p_min": 0.95,            # proposals only where P(wall ratio >= wall_min) >= p_min
    "n_sets": 3,              # sets confirmed along the target set
    "measure_time": 0.0,      # simulated s of measuring per run (0: the preset's window)
    "max_replicates": 6,      # a point given up after this many replicates
    "library": [],            # run folders of the same preset in other studies, reused as prior data
    "identified_extent": 0.8,  # coded: the 95 % region counts as one set when no wider than this in each free factor
}


def _calibration_section(src: str, table: Any, factor_keys: list[str]) -> dict[str, Any]:
    """[calibration]: validated, with defaults filled in; {} when the study has no such section."""
    if table is None:
        return {}
    where = _section(f"{src}: [calibration]", table, CALIBRATION_DEFAULTS)
    out = {k: table.get(k, v) for k, v in CALIBRATION_DEFAULTS.items()}
    free = out["free"]
    if not isinstance(free, list) or len(free) != 2 or len(set(free)) != 2 or any(f not in factor_keys for f in free):
        raise InputError(f"{where} free = {free!r} must be two different factor keys of {', '.join(factor_keys)}")
    for k, lo, hi in (("tol_deg", 0, 90), ("se_max_deg", 0, 90), ("wall_min", 0, 1), ("p_min", 0, 1),
                      ("measure_time", -1e-12, 1e4)):
        v = out[k]
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not lo < float(v) < hi:
            raise InputError(f"{where} {k} = {v!r} must be a number in ({lo:g}, {hi:g})")
        out[k] = float(v)
    for k in ("n_sets", "max_replicates"):
        v = out[k]
        if isinstance(v, bool) or not isinstance(v, int) or not 1 <= v <= 20:
            raise InputError(f"{where} {k} = {v!r} must be an integer in 1..20")
    v = out["identified_extent"]
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not 0 < float(v) <= 10:
        raise InputError(f"{where} identified_extent = {v!r} must be a number in (0, 10] (coded units)")
    out["identified_extent"] = float(v)
    lib = out["library"]
    if not isinstance(lib, list) or any(not isinstance(p, str) or not p for p in lib):
        raise InputError(f"{where} library = {lib!r} must be a list of run folders (paths relative to the study)")
    base = Path(src).parent
    for p in lib:
        if not (base / p).is_dir():
            raise InputError(f"{where} library: {p!r} is not a folder ({(base / p).resolve()})")
    out["library"] = list(lib)
    return out


# [clump] key -> (lowest, highest) for a number, None for a string; all optional here, the shape's four are
# required by the clump template (python3 -m analysis clump)
CLUMP_KEYS: dict[str, tuple[float, float] | None] = {
    "taper": (0.0, 1.9),                 # -: half-width +-taper/2 from the narrow to the broad end
    "bend_per_r": (0.0, 1.0),            # 1/r: curvature of the centre line
    "jitter_over_r": (0.0, 0.5),         # r: std of each centre's fixed-seed displacement
    "width_over_thickness": (1.0, 10.0), # -: how flat the body is
    "sphericity_sd": (0.0, 1.0),         # -: the measured sphericity's spread, drawn on the template's figure
    "label": None,                       # what the particle is, for the figure's title (default: the study name)
    "about": None,                       # the template's first line
    "note": None,                        # a remark on the source, recorded in the template
    "measured_diameter_key": None,       # record [material] particle_diameter in the template under this key
}


def _clump_section(src: str, table: Any) -> dict[str, Any]:
    """[clump]: numbers in their ranges, strings not empty; {} when the study has no such section."""
    if table is None:
        return {}
    where = _section(f"{src}: [clump]", table, CLUMP_KEYS)
    out: dict[str, Any] = {}
    for k, v in table.items():
        rng = CLUMP_KEYS[k]
        if rng is None:
            if not isinstance(v, str) or not v.strip():
                raise InputError(f"{where} {k} = {v!r} must be a non-empty string")
            out[k] = v
            continue
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not rng[0] <= float(v) <= rng[1]:
            raise InputError(f"{where} {k} = {v!r} must be a number in [{rng[0]:g}, {rng[1]:g}]")
        out[k] = float(v)
    if "measured_diameter_key" in out and not NAME_RE.match(out["measured_diameter_key"]):
        raise InputError(f"{where} measured_diameter_key = {out['measured_diameter_key']!r} is not an identifier")
    return out


# [screen] key -> default (None: required when the section is used); python3 -m analysis loop screen
SCREEN_DEFAULTS: dict[str, Any] = {
    "baseline": None,         # the preset the candidates are measured against (it must have the design's runs)
    "worst": 2,               # points: the baseline's largest misses against the reference among consistent runs,
    "pair_factor": None,      # ... both axial ends of this coded factor (optional),
    "centre": True,           # ... the first centre point,
    "slipping": 1,            # ... and this many beds the baseline flags (largest misses first)
    "min_gain_deg": 1.0,      # a full design is recommended when the predicted consistent-run RMSE drops this much
    "max_regime_loss": 1,     # ... and the predicted agreement with the reference's slip flags falls by at most this
    "regime_reasons": {},     # preset -> why it should run although it loses more regime agreement (shown on the page)
}


def _screen_section(src: str, table: Any, factor_keys: list[str], presets: dict) -> dict[str, Any]:
    """[screen]: validated, with defaults filled in; {} when the study has no such section."""
    if table is None:
        return {}
    where = _section(f"{src}: [screen]", table, SCREEN_DEFAULTS)
    out = {k: table.get(k, v) for k, v in SCREEN_DEFAULTS.items()}
    if not isinstance(out["baseline"], str) or out["baseline"] not in presets:
        raise InputError(f"{where} baseline = {out['baseline']!r} must name a preset of the study "
                         f"({', '.join(sorted(presets)) or 'none'})")
    if out["pair_factor"] is not None and out["pair_factor"] not in factor_keys:
        raise InputError(f"{where} pair_factor = {out['pair_factor']!r} must be a factor key "
                         f"({', '.join(factor_keys)})")
    for k in ("worst", "slipping"):
        v = out[k]
        if isinstance(v, bool) or not isinstance(v, int) or not 0 <= v <= 10:
            raise InputError(f"{where} {k} = {v!r} must be an integer in 0..10")
    if not isinstance(out["centre"], bool):
        raise InputError(f"{where} centre = {out['centre']!r} must be true or false")
    v = out["min_gain_deg"]
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not 0 <= float(v) < 90:
        raise InputError(f"{where} min_gain_deg = {v!r} must be a number in [0, 90)")
    out["min_gain_deg"] = float(v)
    v = out["max_regime_loss"]
    if isinstance(v, bool) or not isinstance(v, int) or v < 0:
        raise InputError(f"{where} max_regime_loss = {v!r} must be an integer >= 0 (runs)")
    reasons = out["regime_reasons"]
    if not isinstance(reasons, dict) or any(not isinstance(k, str) or k not in presets for k in reasons) \
            or any(not isinstance(t, str) or not t.strip() for t in reasons.values()):
        raise InputError(f"{where} regime_reasons = {reasons!r} must be a table of preset = \"why it should run "
                         f"anyway\" (presets: {', '.join(sorted(presets)) or 'none'})")
    out["regime_reasons"] = dict(reasons)
    return out


# [speeds] key -> default (None: required when the section is used); make speeds
SPEEDS_DEFAULTS: dict[str, Any] = {
    "base": None,             # the preset whose calibration's confirmed sets are run (report/<base>/calibration.json)
    "presets": None,          # presets that differ from it in their drum speed (speed_rpm), one or more
    "replicates": 1,          # runs of each set at each speed (own seeds)
}


def _speeds_section(src: str, table: Any, presets: dict, drum_rpm: float) -> dict[str, Any]:
    """[speeds]: validated, with defaults filled in; {} when the study has no such section. Each preset must set
    a speed_rpm other than the base's (a speed study that runs the base's speed again would measure nothing new)."""
    if table is None:
        return {}
    where = _section(f"{src}: [speeds]", table, SPEEDS_DEFAULTS)
    out = {k: table.get(k, v) for k, v in SPEEDS_DEFAULTS.items()}
    names = ", ".join(sorted(presets)) or "none"
    if not isinstance(out["base"], str) or out["base"] not in presets:
        raise InputError(f"{where} base = {out['base']!r} must name a preset of the study ({names})")
    ps = out["presets"]
    if not isinstance(ps, list) or not 1 <= len(ps) <= 3 or any(not isinstance(p, str) or p not in presets for p in ps) \
            or len(set(ps)) != len(ps):
        raise InputError(f"{where} presets = {ps!r} must be a list of 1 to 3 distinct presets of the study ({names})")
    from analysis.study.presets import preset_keys   # the presets' like chains, resolved where presets are
    base_rpm = float(preset_keys(presets, out["base"], src).get("speed_rpm", drum_rpm))
    for p in ps:
        rpm = preset_keys(presets, p, src).get("speed_rpm")
        if rpm is None or isinstance(rpm, bool) or not isinstance(rpm, (int, float)) or float(rpm) == base_rpm:
            raise InputError(f"{where} preset {p!r} must set a speed_rpm other than the base's {base_rpm:g} rpm")
    v = out["replicates"]
    if isinstance(v, bool) or not isinstance(v, int) or not 1 <= v <= 6:
        raise InputError(f"{where} replicates = {v!r} must be an integer in 1..6")
    return out


# [crosscheck] key -> default (None: required when the section is used); python3 -m analysis crosscheck
CROSSCHECK_DEFAULTS: dict[str, Any] = {
    "preset": None,           # whose drum, particle count and phase rules the LIGGGHTS points take
    "points": None,           # the design runs of the table (and of crosscheck run), in table order
    "axial_pairs": [],        # {low, high, com_angle}: effects high minus low (and of the COM angle if com_angle)
    "factorial_notes": [],    # {factor, level, note}: words the table adds to a factorial point at that coded level
    "yade": {},               # YADE presets set beside LIGGGHTS: preset -> column label, in table order
    "common": [],             # the RMSE on the same points: where these YADE presets and LIGGGHTS all have an angle
}


def _run_ids(where: str, key: str, value: Any) -> list[int]:
    """A non-empty list of distinct run ids (integers >= 1); InputError naming ``where`` ``key`` otherwise."""
    if (not isinstance(value, list) or not value or len(set(value)) != len(value)
            or any(isinstance(r, bool) or not isinstance(r, int) or r < 1 for r in value)):
        raise InputError(f"{where} {key} = {value!r} must be a list of distinct run ids (integers >= 1)")
    return list(value)


def _entries(where: str, key: str, value: Any, required: tuple[str, ...], optional: tuple[str, ...]) -> list[dict]:
    """A list of inline tables with the keys ``required`` (+ ``optional``); InputError otherwise."""
    if not isinstance(value, list) or any(not isinstance(e, dict) for e in value):
        raise InputError(f"{where} {key} must be a list of tables {{{', '.join(required + optional)}}}")
    for e in value:
        _check_keys(f"{where} {key}", e, required, optional)
    return value


def _crosscheck_section(src: str, table: Any, factor_keys: list[str], presets: dict, design: dict) -> dict[str, Any]:
    """[crosscheck]: validated, with defaults filled in; {} when the study has no such section."""
    if table is None:
        return {}
    where = _section(f"{src}: [crosscheck]", table, CROSSCHECK_DEFAULTS)
    out = {k: table.get(k, v) for k, v in CROSSCHECK_DEFAULTS.items()}
    if not design.get("table2"):
        raise InputError(f"{where} needs the reference code's run table ([design] table2): its angle is a column")
    names = ", ".join(sorted(presets)) or "none"
    if not isinstance(out["preset"], str) or out["preset"] not in presets:
        raise InputError(f"{where} preset = {out['preset']!r} must name a preset of the study ({names})")
    out["points"] = _run_ids(where, "points", out["points"])
    pairs = []
    for e in _entries(where, "axial_pairs", out["axial_pairs"], ("low", "high"), ("com_angle",)):
        low, high = _run_ids(where, "axial_pairs", [e["low"], e["high"]])
        if not isinstance(e.get("com_angle", False), bool):
            raise InputError(f"{where} axial_pairs com_angle = {e['com_angle']!r} must be true or false")
        pairs.append({"low": low, "high": high, "com_angle": e.get("com_angle", False)})
    out["axial_pairs"] = pairs
    notes = []
    for e in _entries(where, "factorial_notes", out["factorial_notes"], ("factor", "level", "note"), ()):
        if e["factor"] not in factor_keys:
            raise InputError(f"{where} factorial_notes factor = {e['factor']!r} must be a factor key "
                             f"({', '.join(factor_keys)})")
        if not isinstance(e["note"], str) or not e["note"].strip():
            raise InputError(f"{where} factorial_notes note = {e['note']!r} must be a non-empty string")
        notes.append({"factor": e["factor"], "level": float(_num(f"{where} factorial_notes level", e["level"])),
                      "note": e["note"]})
    out["factorial_notes"] = notes
    yade = out["yade"]
    if (not isinstance(yade, dict) or any(p not in presets for p in yade)
            or any(not isinstance(v, str) or not v.strip() for v in yade.values())):
        raise InputError(f"{where} yade must be a table of presets of the study ({names}), each with its column label")
    if not isinstance(out["common"], list) or any(p not in yade for p in out["common"]):
        raise InputError(f"{where} common = {out['common']!r} must be a list of the presets in [crosscheck.yade]")
    out["yade"], out["common"] = dict(yade), list(out["common"])
    return out


def load_study(path: str | Path) -> Study:
    """Read ``DIR/study.toml`` (or the toml file itself) and validate it; raises InputError."""
    p = Path(path)
    if p.is_dir():
        p = p / "study.toml"
    if not p.is_file():
        raise InputError(f"{p}: no such study file")
    src = str(p)
    try:
        data = tomllib.loads(p.read_text(encoding="utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise InputError(f"{src}: not valid TOML ({exc})") from None
    _check_keys(src, data, SECTIONS_REQUIRED, SECTIONS_OPTIONAL)
    sec = {s: _check_keys(f"{src}: [{s}]", data[s], *KEYS[s]) for s in KEYS}

    mat = sec["material"]
    for k, v in mat.items():
        _num(f"{src}: [material] {k}", v, integer=(k == "spheres_per_particle"))
    for k in ("particle_diameter", "real_density", "apparent_density", "particle_volume", "sphericity"):
        if k in mat and not mat[k] > 0:
            raise InputError(f"{src}: [material] {k}: {mat[k]!r} must be > 0")
    if "spheres_per_particle" in mat and mat["spheres_per_particle"] < 1:
        raise InputError(f"{src}: [material] spheres_per_particle: {mat['spheres_per_particle']!r} must be >= 1")
    check_range(f"{src}: [material] poisson_ratio", "poisson_ratio", mat["poisson_ratio"])

    drum = sec["drum"]
    _num(f"{src}: [drum] diameter", drum["diameter"])
    _num(f"{src}: [drum] speed_rpm", drum["speed_rpm"])
    _num(f"{src}: [drum] n_particles", drum["n_particles"], integer=True)
    if not drum["diameter"] > 0:
        raise InputError(f"{src}: [drum] diameter: {drum['diameter']!r} must be > 0 m")
    if not drum["speed_rpm"] > 0:
        raise InputError(f"{src}: [drum] speed_rpm: {drum['speed_rpm']!r} must be > 0 rev/min")
    if not drum["n_particles"] > 0:
        raise InputError(f"{src}: [drum] n_particles: {drum['n_particles']!r} must be > 0")

    exp = sec["experiment"]
    presets_tab = data.get("presets", {})
    measurement = parse_measurements(src, exp.pop("measurement", None), presets_tab if isinstance(presets_tab, dict)
                                     else {})
    angle = [m for m in measurement if m["observable"] == "dynamic_angle_deg" and "preset" not in m]
    if "dynamic_angle_deg" not in exp:
        if not angle:
            raise InputError(f"{src}: [experiment]: no dynamic_angle_deg, and no [[experiment.measurement]] of "
                             "observable dynamic_angle_deg at the study's own condition")
        exp["dynamic_angle_deg"] = angle[0]["value"]
    elif angle and float(exp["dynamic_angle_deg"]) != angle[0]["value"]:
        raise InputError(f"{src}: [experiment] dynamic_angle_deg = {exp['dynamic_angle_deg']!r} but its "
                         f"[[experiment.measurement]] says {angle[0]['value']!r}: give the angle once")
    for k, v in exp.items():
        _num(f"{src}: [experiment] {k}", v, integer=(k == "replicates"))
        if not 0 < v < (90 if k.endswith("_deg") else math.inf):
            raise InputError(f"{src}: [experiment] {k}: {v!r} outside (0, 90) deg" if k.endswith("_deg")
                             else f"{src}: [experiment] {k}: {v!r} must be > 0")

    des = sec["design"]
    for k in ("kind", "core", "generator"):
        if not isinstance(des[k], str):
            raise InputError(f"{src}: [design] {k}: {des[k]!r} is not a string")
    _num(f"{src}: [design] n_center", des["n_center"], integer=True)
    if des["n_center"] < 0:
        raise InputError(f"{src}: [design] n_center: {des['n_center']!r} must be >= 0")
    cl = des["coded_levels"]
    if not isinstance(cl, list) or len(cl) < 3:
        raise InputError(f"{src}: [design] coded_levels: {cl!r} must be a list of >= 3 numbers")
    coded = tuple(float(_num(f"{src}: [design] coded_levels[{i}]", v)) for i, v in enumerate(cl))
    if any(not coded[i] > coded[i - 1] for i in range(1, len(coded))) or not {-1.0, 0.0, 1.0} <= set(coded):
        raise InputError(f"{src}: [design] coded_levels: {cl!r} must increase and contain -1, 0, 1")

    facs_tab = data["factors"]
    if not isinstance(facs_tab, dict) or not facs_tab:
        raise InputError(f"{src}: [factors]: expected tables [factors.x1] .. [factors.xk]")
    expect = [f"x{i}" for i in range(1, len(facs_tab) + 1)]
    if sorted(facs_tab, key=lambda s: (len(s), s)) != expect:
        bad = [k for k in facs_tab if k not in expect]
        raise InputError(f"{src}: [factors]: unknown factor key '{bad[0] if bad else '?'}' (expected {', '.join(expect)})")
    factors = [_factor(src, k, facs_tab[k], coded) for k in expect]
    names = [f.name for f in factors]
    if len(set(names)) != len(names):
        raise InputError(f"{src}: [factors]: duplicate parameter name in {names}")
    fixed = _fixed_section(src, data.get("fixed"), names)
    missing = [n for n in FACTOR_PARAMETERS if n not in names and n not in fixed]
    if missing:
        raise InputError(f"{src}: [factors]: no factor for parameter '{missing[0]}' and no [fixed] value "
                         f"(a drum run needs all of: {', '.join(FACTOR_PARAMETERS)})")

    seed = sec["seed"]["value"]
    _num(f"{src}: [seed] value", seed, integer=True)
    assumptions = data.get("assumptions", {})
    if not isinstance(assumptions, dict) or any(not isinstance(v, dict) or "value" not in v for v in assumptions.values()):
        raise InputError(f"{src}: [assumptions]: each entry must be a table with a 'value' key")
    unread = [k for k in assumptions if k not in ASSUMPTIONS_READ]
    if unread:
        raise InputError(f"{src}: [assumptions.{unread[0]}]: no run reads it (read: {', '.join(ASSUMPTIONS_READ)}); "
                         f"state the assumption as a comment, beside the setting that carries it")
    presets = data.get("presets", {})
    if not isinstance(presets, dict) or any(not isinstance(v, dict) for v in presets.values()):
        raise InputError(f"{src}: [presets]: each preset must be a table [presets.NAME]")
    study = sec["study"]
    paper = _paper_section(src, data.get("paper", {}), [f.key for f in factors])
    calibration = _calibration_section(src, data.get("calibration"), [f.key for f in factors])
    clump = _clump_section(src, data.get("clump"))
    screen = _screen_section(src, data.get("screen"), [f.key for f in factors], presets)
    speeds = _speeds_section(src, data.get("speeds"), presets, float(drum["speed_rpm"]))
    crosscheck = _crosscheck_section(src, data.get("crosscheck"), [f.key for f in factors], presets, des)
    return Study(path=p, name=str(study["name"]), title=str(study.get("title", "")), material=dict(mat),
                 drum=dict(drum), experiment={**exp, **({"measurement": measurement} if measurement else {})},
                 factors=factors, design=dict(des),
                 assumptions={k: dict(v) for k, v in assumptions.items()}, seed=int(seed),
                 presets={k: dict(v) for k, v in presets.items()}, paper=paper,
                 calibration=calibration, clump=clump, screen=screen, speeds=speeds, crosscheck=crosscheck,
                 fixed=fixed,
                 has_paper="paper" in data)
