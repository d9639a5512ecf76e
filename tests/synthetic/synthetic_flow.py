"""Synthetic run frames of KNOWN flow, for testing analysis.model.flow_field and analysis.report.animation (no YADE).

A bed of clumps fills the circular segment of a drum (radius R, axis +y through the origin, gravity -z)
holding ``fill_fraction`` of the cross-section under a flat free surface at signed angle ``angle_deg``
(sign of :mod:`analysis.model.angle`; > 0, the steady state of a drum turning at +omega); clump centres lie
uniformly (overlaps allowed) at least the clump's bounding radius inside the wall and below the surface.
Velocities, with depth xi below the surface and the frame of :mod:`analysis.model.flow_field` (downhill tangent
t, offset h0 < 0 of the surface from the axis):

* xi >= ``layer_depth``: rigid rotation about +y at omega, v = omega (z, 0, -x); clumps whose centre is
  farther than R - ``wall_width`` from the axis turn at ``wall_ratio`` x omega instead;
* xi < ``layer_depth`` (the flowing layer): v = v_s(xi) t with the linear profile
  v_s = U + (omega (h0 - L) - U) xi / L (U = ``surface_speed`` at xi = 0, L = ``layer_depth``), which meets
  the rigid rotation's streamwise speed omega (h0 - xi) at xi = L; it changes sign at
  xi0 = U L / (U - omega (h0 - L)).

``advect=False``: new random centres in every frame; ``advect=True``: one set carried along the flow
(passive clumps on their arc about the axis, layer clumps along the surface, each wrapped round at the end
of its path: a loop that looks like a turning bed in an animation).  Units: m, s, rad/s, deg.
"""
from __future__ import annotations

import math

import numpy as np

from analysis.model.angle import segment_half_angle_rad
from analysis.errors import InputError
from analysis.study.frames import PHASES, Frames


def _wrap(a: np.ndarray, half: np.ndarray) -> np.ndarray:
    """a wrapped into [-half, half)."""
    return np.mod(a + half, 2.0 * half) - half


def _random_quats(rng: np.random.Generator, n: int) -> np.ndarray:
    q = rng.normal(size=(n, 4))
    return q / np.linalg.norm(q, axis=1, keepdims=True)


def shear_bed_frames(n_clumps: int = 600, n_frames: int = 20, drum_radius: float = 0.05,
                     drum_length: float = 0.1, angle_deg: float = 40.0, fill_fraction: float = 0.35,
                     omega: float = 25.0 * 2.0 * math.pi / 60.0, layer_depth: float = 0.0,
                     surface_speed: float = 0.0, wall_ratio: float = 1.0, wall_width: float | None = None,
                     member_offsets: np.ndarray | None = None, member_radii: np.ndarray | None = None,
                     dt: float = 0.04, t0: float = 0.0, phases: list[str] | None = None,
                     advect: bool = False, seed: int = 0) -> Frames:
    """Frames of the bed described in the module docstring.  Clumps: ``member_offsets`` (m, 3) [m] in
    the body frame and ``member_radii`` (m,) [m] (default one sphere of radius 3.915 mm, d = 7.83 mm);
    ``wall_width`` default 2.5 x the smallest member radius; ``phases``: one name per frame (default all
    'measure')."""
    if not angle_deg > 0:
        raise InputError(f"angle {angle_deg!r} deg: the synthetic flow needs a positive angle (a drum at +omega)")
    rng = np.random.default_rng(seed)
    offs = np.zeros((1, 3)) if member_offsets is None else np.asarray(member_offsets, float)
    rads = np.full(len(offs), 3.915e-3) if member_radii is None else np.asarray(member_radii, float)
    r_b = float(np.max(np.linalg.norm(offs, axis=1) + rads))        # bounding radius of the clump
    big_r = float(drum_radius)
    h0 = -big_r * math.cos(segment_half_angle_rad(fill_fraction))   # surface offset (below the axis)
    a = math.radians(angle_deg)
    t_dn, n_up = np.array([math.cos(a), -math.sin(a)]), np.array([math.sin(a), math.cos(a)])
    w_width = 2.5 * float(rads.min()) if wall_width is None else float(wall_width)

    def sample(m: int) -> tuple[np.ndarray, np.ndarray]:              # (u, xi) uniform in the region
        out = np.zeros((0, 2))
        while len(out) < m:
            uv = rng.uniform(-big_r, big_r, (4 * m, 2))
            xz = uv[:, :1] * t_dn + (h0 - uv[:, 1:2]) * n_up
            ok = (np.hypot(xz[:, 0], xz[:, 1]) <= big_r - r_b) & (uv[:, 1] >= r_b)
            out = np.vstack([out, uv[ok]])
        return out[:m, 0], out[:m, 1]

    def v_layer(xi: np.ndarray) -> np.ndarray:
        return surface_speed + (omega * (h0 - layer_depth) - surface_speed) * xi / layer_depth

    u0, xi0 = sample(n_clumps)
    y0 = rng.uniform(-0.5 * drum_length + r_b, 0.5 * drum_length - r_b, n_clumps)
    pos = np.zeros((n_frames, n_clumps, 3), np.float32)
    vel = np.zeros((n_frames, n_clumps, 3), np.float32)
    ang = np.zeros((n_frames, n_clumps, 3), np.float32)
    quat = np.zeros((n_frames, n_clumps, 4), np.float32)
    q0 = _random_quats(rng, n_clumps)
    for k in range(n_frames):
        t = k * dt
        if advect:
            (u, xi), y, q = _advected(u0, xi0, t, big_r, r_b, h0, omega, layer_depth, v_layer, wall_ratio,
                                      w_width), y0, q0
        else:
            (u, xi), y, q = sample(n_clumps), rng.uniform(y0.min(), y0.max(), n_clumps), _random_quats(rng, n_clumps)
        xz = u[:, None] * t_dn + (h0 - xi)[:, None] * n_up
        rho = np.hypot(xz[:, 0], xz[:, 1])
        om = np.where(rho > big_r - w_width, wall_ratio * omega, omega)
        v = np.column_stack([om * xz[:, 1], -om * xz[:, 0]])
        flowing = xi < layer_depth
        if flowing.any():
            v[flowing] = v_layer(xi[flowing])[:, None] * t_dn
        pos[k] = np.column_stack([xz[:, 0], y, xz[:, 1]])
        vel[k] = np.column_stack([v[:, 0], np.zeros(n_clumps), v[:, 1]])
        ang[k, :, 1] = np.where(flowing, 0.0, om)
        quat[k] = q
    times = t0 + dt * (1 + np.arange(n_frames))
    half = 0.5 * omega * (times - t0)
    drum_q = np.column_stack([np.cos(half), np.zeros(n_frames), np.sin(half), np.zeros(n_frames)])
    names = phases if phases is not None else ["measure"] * n_frames
    return Frames(time=times, iter=np.arange(1, n_frames + 1, dtype=np.int64) * 1000,
                  phase=np.array([PHASES.index(p) for p in names], np.int8), drum_quat=drum_q,
                  pos=pos, quat=quat, vel=vel, angvel=ang,
                  member_offsets=np.broadcast_to(offs, (n_clumps,) + offs.shape).copy(),
                  member_radii=np.broadcast_to(rads, (n_clumps, len(rads))).copy())


def _advected(u0, xi0, t, big_r, r_b, h0, omega, layer_depth, v_layer, wall_ratio, w_width):
    """(u, xi) at time t of clumps that started at (u0, xi0): layer clumps move along the surface at
    v_s(xi), passive ones along their arc about the axis; both wrapped round inside the region."""
    u, xi = u0.copy(), xi0.copy()
    flowing = xi0 < layer_depth
    if flowing.any():
        c = np.sqrt(np.maximum((big_r - r_b) ** 2 - (h0 - xi0[flowing]) ** 2, 1e-12))
        u[flowing] = _wrap(u0[flowing] + v_layer(xi0[flowing]) * t, c)
    pas = ~flowing
    lam = h0 - xi0[pas]                                    # normal coordinate (< 0)
    rho = np.hypot(u0[pas], lam)
    phi = np.arctan2(u0[pas], -lam)                        # from the downward normal, + downhill
    lam_max = h0 - max(layer_depth, r_b)
    beta = np.arccos(np.clip(-lam_max / rho, -1.0, 1.0))
    om = np.where(rho > big_r - w_width, wall_ratio * omega, omega)
    phi = _wrap(phi - om * t, np.maximum(beta, 1e-9))
    u[pas], xi[pas] = rho * np.sin(phi), h0 + rho * np.cos(phi)
    return u, xi
