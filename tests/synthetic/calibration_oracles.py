"""Analytic oracles for the sequential calibration: a drum-like angle with a slip regime, noise and a
curved target set, in the acerola study's physical factors. Each is ``f(params, seed) -> {"angle_deg", "se_deg",
"wall_ratio", "flags"}``; ``true_angle`` and ``true_wall`` give the noise-free values the tests judge by.

The shape follows the corrected model's measured runs: the angle rises with mu_r and saturates with mu_s; the wall
layer's rotation falls smoothly below mu_s ~0.4 (0.90 at 0.44, 0.39 at 0.34 in paper_eq7), a little faster at high
mu_r; a slipping bed stands lower. G, e, gamma move the angle a little.
"""
from __future__ import annotations

import math

import numpy as np

RUN_SE = 0.6            # deg, each call's reported SE (a 5-s window's)


def true_wall(p: dict, mu_s0: float = 0.37, width: float = 0.025) -> float:
    z = (p["static_friction"] - mu_s0) / width - 6.0 * (p["rolling_friction"] - 0.1)
    return 1.0 / (1.0 + math.exp(-z))


def true_angle(p: dict, curvature: float = 0.25) -> float:
    """Turning-regime angle lowered by (1 - wall) x 15 deg where the bed slips."""
    mu_s, mu_r = p["static_friction"], p["rolling_friction"]
    turning = (35.0 + 15.0 * (1.0 - math.exp(-mu_s / curvature)) + 60.0 * mu_r
               + 0.3 * (p["shear_modulus"] - 6e6) / 3e6 - 0.4 * (p["restitution"] - 0.5) / 0.3)
    return turning - 15.0 * (1.0 - true_wall(p))


def _answer(angle: float, wall: float, seed: int, noise: float) -> dict:
    rng = np.random.default_rng(seed)
    a = angle + noise * rng.standard_normal()
    w = float(np.clip(wall + 0.015 * rng.standard_normal(), 0.0, 1.0))
    flags = [f"bed slips on the wall: wall-layer rotation {w:.2f} of the drum's"] if w < 0.5 else []
    return {"angle_deg": float(a), "se_deg": RUN_SE, "wall_ratio": w, "flags": flags}


def drum(params: dict, seed: int) -> dict:
    """The reference oracle: noise RUN_SE on the angle."""
    return _answer(true_angle(params), true_wall(params), seed, RUN_SE)


def drum_curved(params: dict, seed: int) -> dict:
    """A more strongly curved target set (mu_s saturates faster) and a slip boundary at higher mu_s."""
    return _answer(true_angle(params, curvature=0.12), true_wall(params, mu_s0=0.42), seed, RUN_SE)


def drum_failing(params: dict, seed: int) -> dict:
    """The reference oracle, but every 7th seed's run fails (NaN numbers, the reason in flags)."""
    if seed % 7 == 0:
        return {"angle_deg": float("nan"), "se_deg": float("nan"), "wall_ratio": float("nan"),
                "flags": ["failed: simulated crash"]}
    return drum(params, seed)


# ---- several observables: the flowing layer's depth beside the angle ----------------------------------------
DEPTH_SD = 0.05          # d_p, fill-to-fill scatter of the depth (the confirmed sets' replicate spread)


def true_depth(p: dict) -> float:
    """A depth that deepens with sliding friction and thins with rolling friction, as the committed paper_eq7
    runs do along the 52.6-deg family (3.4 d_p at mu_s 0.39 to 4.1 at 0.98): it crosses the angle's contours."""
    return 2.2 + 2.4 * p["static_friction"] - 3.0 * p["rolling_friction"]


def _with_depth(params: dict, seed: int, depth: float, own_se: bool) -> dict:
    r = drum(params, seed)
    rng = np.random.default_rng(seed + 7919)
    r["observables"] = {"flowing_layer_depth_dp": {"value": float(depth + DEPTH_SD * rng.standard_normal()),
                                                   "se": DEPTH_SD if own_se else None},
                        "com_angle_deg": {"value": float(r["angle_deg"] - 0.5), "se": None},
                        "surface_velocity_m_s": {"value": float(true_velocity(params)
                                                                + VELOCITY_SD * rng.standard_normal()),
                                                 "se": None}}
    return r


VELOCITY_SD = 0.005      # m/s, fill-to-fill scatter of the surface velocity


def true_velocity(p: dict) -> float:
    """A surface velocity that rises with sliding friction (measured by no test study: the observable a family
    left by an uninformative depth should name as the one that would identify it)."""
    return 0.3 + 0.2 * p["static_friction"]


def drum_depth(params: dict, seed: int) -> dict:
    """The reference oracle with a flowing-layer depth that identifies (mu_s, mu_r) jointly with the angle."""
    return _with_depth(params, seed, true_depth(params), own_se=False)


def drum_flat_depth(params: dict, seed: int) -> dict:
    """The reference oracle with a depth that carries no information on the factors (constant plus noise)."""
    return _with_depth(params, seed, 3.7, own_se=True)


def hello(params: dict, seed: int):
    return "hello"


def crashing(params: dict, seed: int) -> dict:
    raise RuntimeError("simulator crashed")


def bad_numbers(params: dict, seed: int) -> dict:
    return {"angle_deg": 50.0, "se_deg": -1.0, "wall_ratio": 2.0, "flags": []}
