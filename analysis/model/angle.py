"""Dynamic angle of repose of a rotating-drum bed from sphere centres and radii.

Conventions (SI units, lengths in metres, angles in degrees unless a name ends in ``_rad``):

* Particle data are arrays ``points`` (N, 3) of sphere centres x, y, z and ``radii`` (N,).
* The drum axis passes through the origin along ``axis`` ('x' or 'y'); gravity is along -z.
  'z' is refused: the cross-section would then be horizontal.
* Cross-section coordinates (s, z): ``s = p . d`` with the *rising direction*
  ``d = e_z x e_axis`` (axis 'y': d = -x; axis 'x': d = +y).  A drum turning with angular
  velocity +omega about +axis (right-hand rule) moves its wall, and the bed with it, *up*
  on the +d side: for axis 'y' that is the -x side, for axis 'x' the +y side.
* Signed angle: positive when the free surface rises towards +d, i.e. for axis 'y' when the
  surface is higher at -x than at +x (dz/dx < 0), which is the steady state of a drum
  turning at +omega about +y.  ``angle_deg`` is its absolute value.

Two independent measures:

* :func:`free_surface_angle` fits a line to the upper silhouette of the bed projected on the
  cross-section (the whole drum length), over the central part of the free-surface chord.
* :func:`com_angle` gives the angle of the bed's centre of mass about the axis, measured from
  the downward vertical, and the orientation of the major principal axis of the projected
  bed.  For a flat-surface bed (a circular segment) both equal the surface angle exactly by
  symmetry; for a curved (S-shaped) surface they give a mass-averaged tilt instead.
"""
from __future__ import annotations

import math

import numpy as np

from analysis.errors import InputError

AXES = ("x", "y")
_UNIT = {"x": np.array([1.0, 0.0, 0.0]), "y": np.array([0.0, 1.0, 0.0]), "z": np.array([0.0, 0.0, 1.0])}
_EZ = _UNIT["z"]
PLOT_COORD = {"y": "x", "x": "y"}  # horizontal plot coordinate of the cross-section


# --------------------------------------------------------------------------- geometry
def check_axis(axis: str) -> str:
    """Return the drum axis name, or raise InputError for anything but 'x' or 'y'."""
    if axis == "z":
        raise InputError("axis 'z': the drum axis cannot be vertical with gravity along -z (allowed: 'x', 'y')")
    if axis not in AXES:
        raise InputError(f"axis {axis!r}: unknown drum axis (allowed: 'x', 'y')")
    return axis


def rise_direction(axis: str) -> np.ndarray:
    """Unit vector d = e_z x e_axis: the side where +omega about +axis lifts the bed."""
    return np.cross(_EZ, _UNIT[check_axis(axis)])


def axis_vector(axis: str) -> np.ndarray:
    """Unit vector along the drum axis."""
    return _UNIT[check_axis(axis)].copy()


def project(points: np.ndarray, axis: str) -> np.ndarray:
    """Cross-section coordinates (s, z) of points (N, 3), metres; s along the rising direction."""
    d = rise_direction(axis)
    return np.column_stack([points[:, 0] * d[0] + points[:, 1] * d[1], points[:, 2]])


def _along(sz: np.ndarray, v: np.ndarray) -> np.ndarray:
    """sz (N, 2) . v (2,), written out: a BLAS call here can cost milliseconds when its
    threads compete with a running simulation."""
    return sz[:, 0] * v[0] + sz[:, 1] * v[1]


def to_3d(sz: np.ndarray, axis: str, axial: float = 0.0) -> np.ndarray:
    """Inverse of :func:`project` for points (M, 2) at axial coordinate ``axial`` (m)."""
    sz = np.atleast_2d(sz)
    return (sz[:, :1] * rise_direction(axis) + sz[:, 1:2] * _EZ + axial * axis_vector(axis))


def to_plot(sz: np.ndarray, axis: str) -> np.ndarray:
    """(s, z) -> plot-plane coordinates (h, z): h = x for axis 'y', h = y for axis 'x'."""
    sz = np.atleast_2d(sz)
    sign = -1.0 if check_axis(axis) == "y" else 1.0
    return np.column_stack([sign * sz[:, 0], sz[:, 1]])


def segment_half_angle_rad(fill_fraction: float) -> float:
    """Half central angle (rad) of a circular segment holding ``fill_fraction`` of the disc area.

    Area fraction f = (alpha - sin alpha) / (2 pi), alpha = full central angle; 0 < f < 1.
    """
    from scipy.optimize import brentq

    f = float(fill_fraction)
    if not (0.0 < f < 1.0):
        raise InputError(f"fill fraction {f!r} out of range (allowed 0 < f < 1)")
    alpha = brentq(lambda a: (a - math.sin(a)) / (2.0 * math.pi) - f, 0.0, 2.0 * math.pi, xtol=1e-14)
    return 0.5 * alpha


def flat_segment_com_radius(drum_radius: float, fill_fraction: float) -> float:
    """Distance (m) of the centroid of a flat-surface circular segment from the drum axis."""
    half = segment_half_angle_rad(fill_fraction)
    alpha = 2.0 * half
    return 4.0 * drum_radius * math.sin(half) ** 3 / (3.0 * (alpha - math.sin(alpha)))


# --------------------------------------------------------------------------- validation
def _as_points(points, radii, who: str = "points") -> tuple[np.ndarray, np.ndarray]:
    """Validate and return float arrays points (N, 3), radii (N,)."""
    try:
        p = np.asarray(points, dtype=float)
        r = np.asarray(radii, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InputError(f"{who}: not numeric ({exc})") from None
    if p.ndim != 2 or p.shape[1] != 3:
        raise InputError(f"{who}: shape {p.shape} (expected (N, 3) sphere centres x, y, z in m)")
    if p.shape[0] == 0:
        raise InputError(f"{who}: no spheres (expected N >= 1 rows x, y, z, r)")
    if r.shape != (p.shape[0],):
        raise InputError(f"{who}: radii shape {r.shape} does not match {p.shape[0]} centres")
    bad = np.flatnonzero(~np.isfinite(p).all(axis=1))
    if bad.size:
        i = int(bad[0])
        raise InputError(f"{who}: row {i}, centre {p[i].tolist()} is not finite (expected finite metres)")
    bad = np.flatnonzero(~(np.isfinite(r) & (r > 0)))
    if bad.size:
        i = int(bad[0])
        raise InputError(f"{who}: row {i}, column 'r': {r[i]!r} (expected a finite radius > 0 m)")
    return p, r


def _check_drum_radius(drum_radius) -> float:
    try:
        big_r = float(drum_radius)
    except (TypeError, ValueError):
        raise InputError(f"drum radius {drum_radius!r} is not a number (expected > 0 m)") from None
    if not (math.isfinite(big_r) and big_r > 0):
        raise InputError(f"drum radius {drum_radius!r} out of range (expected finite > 0 m)")
    return big_r


def _check_inside(sz: np.ndarray, big_r: float, who: str = "points") -> None:
    rho = np.hypot(sz[:, 0], sz[:, 1])
    bad = np.flatnonzero(rho > big_r * (1.0 + 1e-6))
    if bad.size:
        i = int(bad[np.argmax(rho[bad])])
        raise InputError(f"{who}: row {i}, centre at {rho[i]:.6g} m from the drum axis is outside the drum "
                         f"(allowed <= drum radius {big_r:.6g} m)")


# --------------------------------------------------------------------------- bed selection
def main_bed_mask(sz: np.ndarray, radii: np.ndarray, pixel: float, min_share: float = 0.05,
                  n_classes: int = 4) -> np.ndarray:
    """Spheres whose projected disc belongs to the bed's silhouette (like image analysis).

    Sphere centres ``sz`` (N, 2, cross-section, m) are marked on square pixels of side
    ``pixel``; the marks of each of ``n_classes`` radius classes (quantiles) are dilated by a
    disc of that class's largest radius, giving the silhouette; 8-connected regions holding at
    least ``min_share`` of the occupied pixels are the bed.  A sphere is kept when its centre
    pixel lies in the bed, so particles or clumps in flight are dropped when separated from
    the bed, in projection, by more than about one pixel plus twice the class width.
    """
    from scipy import ndimage

    rmax = float(radii.max())
    k = int(math.ceil(rmax / pixel))
    lo = sz.min(axis=0) - (k + 1) * pixel
    cen = np.floor((sz - lo) / pixel).astype(np.int64)
    shape = tuple(int(v) for v in cen.max(axis=0) + k + 2)
    edges = np.quantile(radii, np.linspace(0.0, 1.0, n_classes + 1))
    cls = np.clip(np.searchsorted(edges, radii, side="left") - 1, 0, n_classes - 1)
    off = np.arange(-k, k + 1) * pixel
    dist2 = off[:, None] ** 2 + off[None, :] ** 2
    img = np.zeros(shape, dtype=bool)
    for c in np.unique(cls):
        marks = np.zeros(shape, dtype=bool)
        sel = cls == c
        marks[cen[sel, 0], cen[sel, 1]] = True
        img |= ndimage.binary_dilation(marks, structure=dist2 <= float(radii[sel].max()) ** 2)
    labels, nlab = ndimage.label(img, structure=np.ones((3, 3), dtype=bool))
    sizes = np.bincount(labels.ravel(), minlength=nlab + 1)
    sizes[0] = 0
    big = sizes >= max(min_share * sizes.sum(), 1)
    if not big.any():
        big[np.argmax(sizes)] = True
    return big[labels[cen[:, 0], cen[:, 1]]]


# --------------------------------------------------------------------------- surface profile
def surface_envelope(u: np.ndarray, w: np.ndarray, r: np.ndarray, u_lo: float, u_hi: float,
                     bin_width: float) -> tuple[np.ndarray, np.ndarray]:
    """Upper silhouette of discs (centre u, w; radius r) on columns of width ``bin_width``.

    Returns column centres and the highest disc point above each (-inf where no disc).
    Exact for the projected circles: max_i (w_i + sqrt(r_i^2 - (u_c - u_i)^2)).
    """
    ncol = max(int(math.ceil((u_hi - u_lo) / bin_width)), 1)
    centres = u_lo + (np.arange(ncol) + 0.5) * bin_width
    sel = (u + r >= u_lo) & (u - r <= u_lo + ncol * bin_width)
    u, w, r = u[sel], w[sel], r[sel]
    env = np.full(ncol, -np.inf)
    if u.size > 64:  # drop discs that cannot reach the silhouette (cheap lower bound first)
        from scipy.ndimage import minimum_filter1d

        own = np.floor((u - u_lo) / bin_width).astype(np.int64)
        inw = (own >= 0) & (own < ncol)
        du = u_lo + (own + 0.5) * bin_width - u
        low = np.full(ncol, -np.inf)
        np.maximum.at(low, own[inw], (w + np.sqrt(np.maximum(r * r - du * du, 0.0)))[inw])
        reach = int(math.ceil(float(r.max()) / bin_width)) + 1
        low_min = minimum_filter1d(low, size=2 * reach + 1, mode="nearest")
        may = ~inw
        may[inw] = (w + r)[inw] >= low_min[own[inw]]
        u, w, r = u[may], w[may], r[may]
    if u.size == 0:
        return centres, env
    first = np.ceil((u - r - u_lo) / bin_width - 0.5).astype(np.int64)
    k = int(math.ceil(2.0 * float(r.max()) / bin_width)) + 1
    cols = first[:, None] + np.arange(k)[None, :]
    du = u_lo + (cols + 0.5) * bin_width - u[:, None]
    h2 = r[:, None] ** 2 - du ** 2
    ok = (h2 >= 0.0) & (cols >= 0) & (cols < ncol)
    np.maximum.at(env, cols[ok], (w[:, None] + np.sqrt(np.where(ok, h2, 0.0)))[ok])
    return centres, env


def robust_line(x: np.ndarray, y: np.ndarray, floor: float, k: float = 3.0,
                 max_iter: int = 10) -> tuple[float, float, np.ndarray]:
    """Line y = a + b x: Theil-Sen start (median pairwise slope, median intercept), then
    least squares with iterative rejection of |residual| > max(k*MAD-sigma, floor).

    Returns (a, b, mask of points kept).
    """
    if x.size < 3:
        raise InputError(f"free surface: only {x.size} surface points in the fit window (need >= 3)")
    i, j = np.triu_indices(x.size, 1)
    dx = x[j] - x[i]
    ok = dx != 0
    b = float(np.median((y[j] - y[i])[ok] / dx[ok]))
    a = float(np.median(y - b * x))
    keep = None
    for _ in range(max_iter):
        res = y - (a + b * x)
        rk = res if keep is None else res[keep]
        sigma = 1.4826 * float(np.median(np.abs(rk - np.median(rk))))
        new = np.abs(res) <= max(k * sigma, floor)
        if new.sum() < 3:
            raise InputError(f"free surface: only {int(new.sum())} usable surface points (need >= 3)")
        if keep is not None and np.array_equal(new, keep):
            break
        keep = new
        xm, ym = x[keep], y[keep]
        xc = xm - xm.mean()
        b = float((xc * (ym - ym.mean())).sum() / (xc * xc).sum())
        a = float(ym.mean() - b * xm.mean())
    return a, b, keep


def quantile_line(x: np.ndarray, y: np.ndarray, q: float, a: float, b: float,
                  eps: float = 1e-7, max_iter: int = 60) -> tuple[float, float]:
    """Quantile-``q`` regression line y = a + b x (iteratively reweighted least squares from
    the start a, b; residuals floored at ``eps``): about a fraction q of the points lie below."""
    for _ in range(max_iter):
        res = y - (a + b * x)
        wt = np.where(res > 0, q, 1.0 - q) / np.maximum(np.abs(res), eps)
        sw = wt.sum()
        xm, ym = (wt * x).sum() / sw, (wt * y).sum() / sw
        xc = x - xm
        b_new = float((wt * xc * (y - ym)).sum() / (wt * xc * xc).sum())
        a_new = float(ym - b_new * xm)
        done = abs(b_new - b) < 1e-9 and abs(a_new - a) < 1e-9
        a, b = a_new, b_new
        if done:
            break
    return a, b


def fit_profile(x: np.ndarray, y: np.ndarray, floor: float, quantile: float | None) -> tuple[float, float, np.ndarray]:
    """Line through a surface profile: outliers (spikes of stray particles, deep holes) removed
    by :func:`robust_line`, then, if ``quantile`` is given, the quantile line of the rest (the
    outermost surface points).  Returns (a, b, mask of points used)."""
    a, b, keep = robust_line(x, y, floor)
    if quantile is not None:
        a, b = quantile_line(x[keep], y[keep], quantile, a, b, eps=1e-3 * floor)
    return a, b, keep


def _frame(theta: float) -> tuple[np.ndarray, np.ndarray]:
    """Surface tangent t (uphill towards +s) and upward normal n for signed angle theta (rad)."""
    return np.array([math.cos(theta), math.sin(theta)]), np.array([-math.sin(theta), math.cos(theta)])


def _com_theta(sz: np.ndarray, weights: np.ndarray) -> tuple[float, float]:
    """(signed angle of the centre of mass from the downward vertical (rad), its distance (m))."""
    com = (sz * weights[:, None]).sum(axis=0) / weights.sum()
    return math.atan2(com[0], -com[1]), float(np.hypot(*com))


# --------------------------------------------------------------------------- method 1
def free_surface_angle(points, radii, drum_radius: float, axis: str = "y", central_fraction: float = 0.6,
                       bin_width: float | None = None, drop_isolated: bool = True,
                       pixel_size: float | None = None, quantile: float | None = 0.9,
                       max_iter: int = 6) -> dict:
    """Angle of the bed's free surface (deg from horizontal), line fit over the central chord.

    Method: (1) drop particles in flight: those outside the bed's connected silhouette in the
    cross-section, rasterised on pixels ``pixel_size`` wide (default half the median radius;
    see :func:`main_bed_mask`); (2) first guess of the surface normal: from the bed's
    centre of mass towards the axis; (3) in the frame of the current surface estimate, the
    upper silhouette of the projected discs on columns ``bin_width`` wide (default half the
    median radius); (4) least-squares line over the columns within ``central_fraction`` of
    the chord (the current line cut by the drum circle, centred on the foot of the
    perpendicular from the axis): outliers beyond 3 MAD-sigma (floor: 0.25 median radius)
    rejected, trimmed least-squares line; (5) rotate the frame by the fitted slope and repeat
    from (3) until it is < 1e-5 rad; (6) final line: the ``quantile`` regression line of the
    kept profile points (default 0.9: the outermost surface points, least noisy for a rough
    surface; None: keep the trimmed least-squares line).

    Returns a dict: ``angle_deg`` (>= 0), ``angle_signed_deg`` (sign convention: module
    docstring), ``n_points`` (profile columns in the final fit), ``n_spheres`` (bed spheres kept),
    ``n_dropped`` (spheres dropped as in flight), ``line`` (``point`` and unit uphill
    ``direction``, 3-D, at the bed's mean axial position), ``line_plot`` (same in the plot
    plane (h, z), h = x for axis 'y', y for axis 'x'), ``chord`` and ``central`` (3-D and plot
    endpoints of the full chord and of the fitted window), ``surface_offset_m`` (signed
    distance of the line from the axis along the upward normal), ``residual_rms_m``.
    """
    p, r = _as_points(points, radii)
    big_r = _check_drum_radius(drum_radius)
    check_axis(axis)
    if quantile is not None and not (0.0 < float(quantile) < 1.0):
        raise InputError(f"quantile {quantile!r} out of range (allowed 0 < q < 1, or None)")
    if not (0.0 < float(central_fraction) <= 1.0):
        raise InputError(f"central_fraction {central_fraction!r} out of range (allowed 0 < f <= 1)")
    r_med = float(np.median(r))
    bw = 0.5 * r_med if bin_width is None else float(bin_width)
    if not (math.isfinite(bw) and bw > 0):
        raise InputError(f"bin_width {bin_width!r} out of range (expected > 0 m)")
    pixel = 0.5 * r_med if pixel_size is None else float(pixel_size)
    if not (math.isfinite(pixel) and pixel > 0):
        raise InputError(f"pixel_size {pixel_size!r} out of range (expected > 0 m)")
    sz_all = project(p, axis)
    _check_inside(sz_all, big_r)

    keep = main_bed_mask(sz_all, r, pixel) if drop_isolated else np.ones(len(r), dtype=bool)
    sz, rr = sz_all[keep], r[keep]
    theta, com_dist = _com_theta(sz, rr ** 3)
    if com_dist < 0.02 * big_r:
        raise InputError(f"points: bed centre of mass is {com_dist:.3g} m from the drum axis; "
                         "cannot orient a free surface (expected a partly filled drum, fill < ~90 %)")
    t, n = _frame(theta)
    u, w = _along(sz, t), _along(sz, n)
    # first level guess: median silhouette height over the middle half of the bed's extent
    lo, hi = float(u.min()), float(u.max())
    c, env = surface_envelope(u, w, rr, lo + 0.25 * (hi - lo), hi - 0.25 * (hi - lo), bw)
    level = float(np.median(env[np.isfinite(env)]))
    floor = 0.25 * r_med
    for it in range(max_iter + 1):
        if abs(level) >= big_r:
            raise InputError(f"points: free surface found {level:.3g} m from the axis, outside the drum "
                             f"(radius {big_r:.3g} m)")
        half = math.sqrt(big_r ** 2 - level ** 2)
        span = central_fraction * half
        t, n = _frame(theta)
        u, w = _along(sz, t), _along(sz, n)
        c, env = surface_envelope(u, w, rr, -span, span, bw)
        good = np.isfinite(env)
        x, y = c[good], env[good]
        a, b, used = fit_profile(x, y, floor, None)
        delta = math.atan(b)
        if abs(delta) < 1e-5 or it == max_iter:
            break       # frame converged (trimmed least squares); the final fit is below
        theta += delta
        level = a * math.cos(delta)
    if quantile is not None:
        a, b = quantile_line(x[used], y[used], float(quantile), a, b, eps=1e-3 * floor)
    delta = math.atan(b)
    theta += delta
    level = a * math.cos(delta)
    res = (y - (a + b * x))[used]
    half = math.sqrt(big_r ** 2 - level ** 2)
    t, n = _frame(theta)
    foot = level * n
    axial = float(p[keep, "xy".index(axis)].mean())
    ends = np.array([foot - half * t, foot + half * t])
    cends = np.array([foot - central_fraction * half * t, foot + central_fraction * half * t])
    up = t if theta >= 0 else -t          # uphill: z component >= 0
    dir_plot = to_plot(up[None, :], axis)[0]
    signed = math.degrees(theta)
    return {
        "angle_deg": abs(signed),
        "angle_signed_deg": signed,
        "n_points": int(used.sum()),
        "n_spheres": int(keep.sum()),
        "n_dropped": int((~keep).sum()),
        "line": {"point": to_3d(foot[None, :], axis, axial)[0].tolist(),
                 "direction": to_3d(up[None, :], axis, 0.0)[0].tolist()},
        "line_plot": {"coords": [PLOT_COORD[axis], "z"], "point": to_plot(foot[None, :], axis)[0].tolist(),
                      "direction": dir_plot.tolist()},
        "chord": {"endpoints": to_3d(ends, axis, axial).tolist(), "endpoints_plot": to_plot(ends, axis).tolist(),
                  "length_m": 2.0 * half},
        "central": {"endpoints": to_3d(cends, axis, axial).tolist(),
                    "endpoints_plot": to_plot(cends, axis).tolist(), "fraction": float(central_fraction)},
        "surface_offset_m": level,
        "residual_rms_m": float(np.sqrt(np.mean(res ** 2))),
        "axis": axis,
        "drum_radius_m": big_r,
        "bin_width_m": bw,
    }


# --------------------------------------------------------------------------- method 2
def com_angle(points, radii, axis: str = "y", masses=None, fill_fraction: float | None = None,
              drum_radius: float | None = None) -> dict:
    """Bed tilt from its mass distribution in the cross-section (deg; sign as in the module docstring).

    * ``com_signed_deg``: angle of the centre of mass about the drum axis from the downward
      vertical, atan2(s_com, -z_com).  Weights: ``masses`` if given, else r**3.
    * ``principal_signed_deg``: orientation of the major principal axis of the weighted
      (s, z) distribution, in (-90, 90].
    For a flat-surface segment bed of fill < 50 %, the centroid lies on the perpendicular from
    the axis to the chord and the major axis is parallel to the chord, so both equal the
    surface angle (also for sphere centres, whose region is the segment eroded by r, still
    symmetric about that perpendicular); sampling noise is of order (bed spread)/sqrt(N).
    ``com_se_deg`` is the standard error of the centre-of-mass angle for independently placed
    particles (spread across the centre-of-mass direction / sqrt(N_eff) / com distance):
    about 1-1.5 deg for ~1000 spheres in a 0.1 m drum, so this method is much noisier than
    the free-surface fit; the principal axis is steadier (sd ~0.4 deg, max ~1.1 deg over 72
    synthetic beds of 700-6000 spheres).
    For an S-shaped surface both give a mass-weighted mean tilt, not the central slope.
    With ``fill_fraction`` and ``drum_radius``, ``flat_com_radius_m`` is the centroid distance
    of the flat continuum segment, to compare with ``com_radius_m``.
    """
    p, r = _as_points(points, radii)
    check_axis(axis)
    wts = r ** 3 if masses is None else np.asarray(masses, dtype=float)
    if wts.shape != r.shape or not (np.isfinite(wts).all() and (wts > 0).all()):
        raise InputError(f"masses: expected {len(r)} finite values > 0 kg")
    sz = project(p, axis)
    if drum_radius is not None:
        _check_inside(sz, _check_drum_radius(drum_radius))
    theta, dist = _com_theta(sz, wts)
    com = (sz * wts[:, None]).sum(axis=0) / wts.sum()
    d = sz - com
    cov = np.array([[(wts * d[:, a] * d[:, b]).sum() for b in (0, 1)] for a in (0, 1)]) / wts.sum()
    evals, evecs = np.linalg.eigh(cov)
    major = evecs[:, int(np.argmax(evals))]
    if major[0] < 0 or (major[0] == 0 and major[1] < 0):
        major = -major
    principal = math.degrees(math.atan2(major[1], major[0]))
    perp = np.array([-com[1], com[0]]) / max(dist, 1e-300)      # across the centre-of-mass direction
    n_eff = wts.sum() ** 2 / (wts ** 2).sum()
    spread = math.sqrt(float((wts * _along(d, perp) ** 2).sum() / wts.sum()))
    se = math.degrees(spread / math.sqrt(n_eff) / max(dist, 1e-300))
    out = {
        "com_angle_deg": abs(math.degrees(theta)),
        "com_signed_deg": math.degrees(theta),
        "com_radius_m": dist,
        "com_se_deg": se,
        "com_point_plot": to_plot(com[None, :], axis)[0].tolist(),
        "principal_signed_deg": principal,
        "principal_ratio": float(evals.max() / max(evals.min(), 1e-300)),
    }
    if fill_fraction is not None and drum_radius is not None:
        out["flat_com_radius_m"] = flat_segment_com_radius(_check_drum_radius(drum_radius), fill_fraction)
    return out
