"""Load and validate a study folder (``study.toml``, parsed with tomllib, never evaluated).

Units are SI (Pa, m, kg, J/m^2, rev/min for ``speed_rpm``), angles in degrees.
Coded <-> physical is linear through the -1/0/+1 levels of the factor table:
``physical = centre + coded * (level(+1) - centre)``.
"""
from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from analysis.errors import InputError
from analysis.study import schema
from analysis.study.measurements import parse_measurements
from analysis.study.schema import FACTOR_PARAMETERS, RANGES, Ctx, check_keys, check_table, check_values

if TYPE_CHECKING:                # only the annotations name pandas: a YADE job reads its study without it
    import pandas as pd

PAPER_DEFAULTS: dict[str, Any] = {k: spec.default for k, spec in schema.PAPER.keys.items()}


def check_range(where: str, name: str, value: float) -> None:
    """Raise InputError if ``value`` is outside the physical range of parameter ``name``."""
    if name in RANGES:
        schema.check_value(where, "", value, schema.key(schema.physical(name)), RANGE_STYLE)


RANGE_STYLE = schema.Style(value="{where}: {value!r} {reason}")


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


def _with_columns(frame: pd.DataFrame, conversions) -> pd.DataFrame:
    """Copy of ``frame`` with column ``dst`` = ``convert(frame[src])`` for each (src, dst, convert) whose src it has."""
    out = frame.copy()
    for src, dst, convert in conversions:
        if src in out.columns:
            out[dst] = convert(out[src].to_numpy(float))
    return out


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
        return _with_columns(coded, [(f.key, f.name, f.to_physical) for f in self.factors])

    def to_coded(self, physical: pd.DataFrame) -> pd.DataFrame:
        """Copy of ``physical`` with the coded columns x1..xk added from the parameter-name columns."""
        return _with_columns(physical, [(f.name, f.key, f.to_coded) for f in self.factors])

    def table_path(self, key: str = "table2") -> Path:
        return self.directory / str(self.design[key])

    @property
    def paper_table(self) -> Path | None:
        """The paper's own run table ([design] table2) when the study compares with a paper, else None."""
        return self.table_path() if self.has_paper and self.design.get("table2") else None


def _factor(src: str, key: str, tab: Any, coded_levels: tuple[float, ...]) -> Factor:
    """[factors.KEY] checked against the schema, its levels increasing, in range, and on one line."""
    where = f"{src}: [factors.{key}]"
    t = check_table(where, tab, schema.FACTOR, Ctx(n_levels=len(coded_levels)))
    name, lv = t["name"], t["levels"]
    for i in range(1, len(lv)):
        if not lv[i] > lv[i - 1]:
            raise InputError(f"{where}: levels not increasing: {lv[i - 1]!r} then {lv[i]!r}")
    for i, v in enumerate(lv):
        check_range(f"{where} levels[{i}]", name, v)
    f = Factor(key, name, t["unit"], lv, coded_levels)
    lo, hi = lv[coded_levels.index(-1.0)], lv[coded_levels.index(1.0)]
    if not math.isclose(f.centre - lo, hi - f.centre, rel_tol=1e-6):
        raise InputError(f"{where}: levels -1/0/+1 ({lo!r}, {f.centre!r}, {hi!r}) are not equally spaced")
    for c, v in zip(coded_levels, lv):  # axial levels: linear map within 0.01 coded unit (printed rounding)
        if abs(f.to_coded(v) - c) > 0.01:
            raise InputError(f"{where}: level {v!r} at coded {c} is not on the line through the -1/0/+1 levels "
                             f"(it codes to {f.to_coded(v):.4f})")
    return f


def _optional(src: str, name: str, table: Any, ctx: Ctx) -> tuple[str, dict[str, Any]]:
    """[name] checked against its schema, defaults filled in; {} when the study has no such section."""
    where = f"{src}: [{name}]"
    return where, ({} if table is None else check_table(where, table, schema.FILE.keys[name].sub, ctx))


def _speeds_rpm(where: str, src: str, out: dict, presets: dict, drum_rpm: float) -> None:
    """Each [speeds] preset sets a speed_rpm other than the base's (the base's speed again would measure nothing
    new)."""
    from analysis.study.presets import preset_keys   # the presets' like chains, resolved where presets are
    base_rpm = preset_keys(presets, out["base"], src).get("speed_rpm", drum_rpm)
    if not schema.is_number(base_rpm):   # not a speed to compare with: the base preset's own error
        schema.check_value(f"{src}: [presets.{out['base']}]", "speed_rpm", base_rpm,
                           schema.PRESET_KEYS.keys["speed_rpm"], schema.PRESET)
    base_rpm = float(base_rpm)
    for p in out["presets"]:
        rpm = preset_keys(presets, p, src).get("speed_rpm")
        if not schema.is_number(rpm) or float(rpm) == base_rpm:
            raise InputError(f"{where} preset {p!r} must set a speed_rpm other than the base's {base_rpm:g} rpm")


def _crosscheck(where: str, table: Any, ctx: Ctx, design: dict) -> dict[str, Any]:
    """[crosscheck]: the schema's checks, then its pairs' run ids and the presets its RMSE is common to."""
    check_keys(where, table, schema.CROSSCHECK)
    if not design.get("table2"):
        raise InputError(f"{where} needs the reference code's run table ([design] table2): its angle is a column")
    out = check_table(where, table, schema.CROSSCHECK, ctx)
    pairs = schema.entries(where, "axial_pairs", out["axial_pairs"], schema.AXIAL_PAIR, ctx)
    for e in pairs:
        schema.check_value(where, "axial_pairs", [e["low"], e["high"]], schema.key(schema.DISTINCT_RUN_IDS),
                           schema.OPTIONAL)
    out["axial_pairs"] = pairs
    out["factorial_notes"] = schema.entries(where, "factorial_notes", out["factorial_notes"], schema.FACTORIAL_NOTE,
                                            ctx)
    if not isinstance(out["common"], list) or any(not isinstance(p, str) or p not in out["yade"]
                                                  for p in out["common"]):
        raise InputError(f"{where} common = {out['common']!r} must be a list of the presets in [crosscheck.yade]")
    out["common"] = list(out["common"])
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
    check_keys(src, data, schema.FILE)
    sec = {s: check_keys(f"{src}: [{s}]", data[s], schema.FILE.keys[s].sub)
           for s in ("study", "material", "drum", "experiment", "design", "seed")}
    mat = check_values(f"{src}: [material]", sec["material"], schema.MATERIAL)
    drum = check_values(f"{src}: [drum]", sec["drum"], schema.DRUM)

    exp = dict(sec["experiment"])
    presets_tab = data.get("presets", {})
    measurement = parse_measurements(src, exp.pop("measurement", None), presets_tab if isinstance(presets_tab, dict)
                                     else {})
    angle = [m for m in measurement if m["observable"] == "dynamic_angle_deg" and "preset" not in m]
    if "dynamic_angle_deg" not in exp and not angle:
        raise InputError(f"{src}: [experiment]: no dynamic_angle_deg, and no [[experiment.measurement]] of "
                         "observable dynamic_angle_deg at the study's own condition")
    exp = check_values(f"{src}: [experiment]", exp if "dynamic_angle_deg" in exp
                       else {**exp, "dynamic_angle_deg": angle[0]["value"]}, schema.EXPERIMENT)
    if angle and float(exp["dynamic_angle_deg"]) != angle[0]["value"]:
        raise InputError(f"{src}: [experiment] dynamic_angle_deg = {exp['dynamic_angle_deg']!r} but its "
                         f"[[experiment.measurement]] says {angle[0]['value']!r}: give the angle once")

    des = check_values(f"{src}: [design]", sec["design"], schema.DESIGN)
    coded = tuple(float(v) for v in des["coded_levels"])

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
    if data.get("fixed") is not None:   # a factor given a [fixed] value too, before the value's own checks
        also = [k for k in check_keys(f"{src}: [fixed]", data["fixed"], schema.FIXED_SECTION) if k in names]
        if also:
            raise InputError(f"{src}: [fixed] {also[0]} is also a factor: give it one place")
    _, fixed = _optional(src, "fixed", data.get("fixed"), Ctx())
    missing = [n for n in FACTOR_PARAMETERS if n not in names and n not in fixed]
    if missing:
        raise InputError(f"{src}: [factors]: no factor for parameter '{missing[0]}' and no [fixed] value "
                         f"(a drum run needs all of: {', '.join(FACTOR_PARAMETERS)})")

    seed = check_values(f"{src}: [seed]", sec["seed"], schema.SEED)["value"]
    assumptions = data.get("assumptions", {})
    if not isinstance(assumptions, dict) or any(not isinstance(v, dict) or "value" not in v for v in assumptions.values()):
        raise InputError(f"{src}: [assumptions]: each entry must be a table with a 'value' key")
    check_keys(src, assumptions, schema.ASSUMPTIONS_SECTION)
    presets = data.get("presets", {})
    if not isinstance(presets, dict) or any(not isinstance(v, dict) for v in presets.values()):
        raise InputError(f"{src}: [presets]: each preset must be a table [presets.NAME]")
    ctx = Ctx(factor_keys=tuple(f.key for f in factors), preset_names=tuple(presets))
    _, paper = _optional(src, "paper", data.get("paper", {}), ctx)
    if paper["surface"] is not None:
        surface = check_table(f"{src}: [paper.surface]", paper["surface"], schema.PAPER_SURFACE, ctx)
        paper["surface"] = {k: surface.get(k) for k in schema.PAPER_SURFACE.keys}
    where, calibration = _optional(src, "calibration", data.get("calibration"), ctx)
    for lib in calibration.get("library", []):
        if not (p.parent / lib).is_dir():
            raise InputError(f"{where} library: {lib!r} is not a folder ({(p.parent / lib).resolve()})")
    _, clump = _optional(src, "clump", data.get("clump"), ctx)
    where, screen = _optional(src, "screen", data.get("screen"), ctx)
    if screen:
        screen["contrasts"] = schema.entries(where, "contrasts", screen["contrasts"], schema.CONTRAST, ctx)
        for c in screen["contrasts"]:
            both = sorted(set(c["plus"]) & set(c["minus"]))
            if both:
                raise InputError(f"{where} contrasts {c['name']!r}: run {both[0]} is both in plus and in minus")
    where, speeds = _optional(src, "speeds", data.get("speeds"), ctx)
    if speeds:
        _speeds_rpm(where, src, speeds, presets, float(drum["speed_rpm"]))
    crosscheck = {} if data.get("crosscheck") is None else \
        _crosscheck(f"{src}: [crosscheck]", data["crosscheck"], ctx, des)
    study = sec["study"]
    return Study(path=p, name=str(study["name"]), title=str(study.get("title", "")), material=dict(mat),
                 drum=dict(drum), experiment={**exp, **({"measurement": measurement} if measurement else {})},
                 factors=factors, design=dict(des),
                 assumptions={k: dict(v) for k, v in assumptions.items()}, seed=int(seed),
                 presets={k: dict(v) for k, v in presets.items()}, paper=paper,
                 calibration=calibration, clump=clump, screen=screen, speeds=speeds, crosscheck=crosscheck,
                 fixed=fixed,
                 has_paper="paper" in data)
