"""Image-analysis estimators of a drum bed's dynamic angle of repose (no YADE), beside
:func:`analysis.model.angle.free_surface_angle`.

The paper measured the experiment and EDEM by image analysis; these estimators render the
bed as a binary image at camera resolution and fit a straight line to its free-surface edge:

* :func:`end_wall_angle`: the spheres near an end wall (what a camera sees through it);
* :func:`projected_image_angle`: the projection of the whole drum length;
* :func:`time_averaged_interface_angle`: the 0.5 contour of the occupancy averaged over frames;
* :func:`angles_from_frames`: all of them, and ``free_surface_angle``, on a run's frames.

Conventions (those of :mod:`analysis.model.angle`): metres and degrees; sphere centres ``points``
(N, 3) and ``radii`` (N,); the drum axis passes through the origin along ``axis`` ('x' or
'y'), the drum spans ``-drum_length/2 .. +drum_length/2`` along it (as ``facetCylinder`` in
``yade_scripts/scene.py`` builds it); gravity -z.  Images are in the cross-section (s, z),
``s = p . d`` with ``d = e_z x e_axis``; the signed angle is positive when the surface rises
towards +d (axis 'y': higher at -x).  Plot coordinates (h, z): h = x for axis 'y', y for 'x'.

Image method (shared, :func:`image_angle`): pixel centres inside a sphere's projected disc
(radius r: an orthographic camera looking along the axis) are solid.  The bed is the largest
8-connected solid region (an image whose largest region holds less than MIN_REGION_SHARE of
the solid pixels is refused as fragmented); the free-surface edge of column i is the top
boundary of that region's highest pixel in the column.  The edge points whose column centre
lies within the central ``central_fraction`` of the chord (the fitted line cut by the drum
circle, centred on its midpoint) are fitted by ordinary least squares z = a + b s; the window
follows the fit until it selects the same columns twice (start: the flat surface of a
circular segment of the region's area, tilted to the region's centroid).

Default pixel: DEFAULT_PIXELS_ACROSS (400) pixels across the drum diameter, 0.25 mm for
D = 0.1 m: nine pixels per member-sphere radius (2.242 mm), so the edge quantisation
(+- pixel/2, about independent from column to column) is far below the surface roughness of
about one radius, and a 400 x 400 image renders in milliseconds.  A camera framing the drum
in a 1-2 Mpx photo has 0.05-0.1 mm pixels: finer, but it would change the slope only through
the quantisation, which is negligible here.
"""
from __future__ import annotations

import math
from typing import Callable, Sequence

import numpy as np

from analysis.model.angle import (PLOT_COORD, _as_points, _check_drum_radius, _check_inside, check_axis,
                                  free_surface_angle, project, segment_half_angle_rad, to_3d, to_plot)
from analysis.errors import InputError
from analysis.study.frames import PHASES, Frames, frame_spheres
from analysis.model.steady_state import standard_error

DEFAULT_PIXELS_ACROSS = 400
DEPTH_IN_RADII = 4.0        # default end-wall depth, in largest sphere radii (see end_wall_angle)
_CHUNK = 2048               # spheres rendered at a time (bounds the memory of the stamp arrays)
_MIN_COLUMNS = 5
MIN_REGION_SHARE = 0.9      # an image whose largest solid region holds less is not read (fragmented bed)


# --------------------------------------------------------------------------- image
def default_pixel(drum_radius: float) -> float:
    """Camera pixel (m): DEFAULT_PIXELS_ACROSS pixels across the drum diameter."""
    return 2.0 * float(drum_radius) / DEFAULT_PIXELS_ACROSS


def _check_pixel(pixel: float | None, big_r: float) -> float:
    px = default_pixel(big_r) if pixel is None else float(pixel)
    if not (math.isfinite(px) and 0.0 < px <= 0.1 * big_r):
        raise InputError(f"pixel {pixel!r} out of range (expected 0 < pixel <= drum radius / 10, m)")
    return px


def _check_fraction(central_fraction: float) -> float:
    cf = float(central_fraction)
    if not (0.0 < cf <= 1.0):
        raise InputError(f"central_fraction {central_fraction!r} out of range (allowed 0 < f <= 1)")
    return cf


def grid_size(big_r: float, pixel: float) -> tuple[int, float]:
    """(n, lo): a square n x n image covering the drum, pixel i's centre at lo + (i + 0.5) pixel (m)."""
    n = int(math.ceil(2.0 * big_r / pixel)) + 2
    return n, -0.5 * n * pixel


def render_discs(sz: np.ndarray, radii: np.ndarray, n: int, lo: float, pixel: float) -> np.ndarray:
    """Binary image (n, n), index [i_s, i_z]: True where a pixel centre lies within a disc
    (centre ``sz`` (N, 2) m, radius ``radii`` m); the grid is that of :func:`grid_size`."""
    img = np.zeros((n, n), dtype=bool)
    if len(radii) == 0:
        return img
    k = int(math.ceil(float(radii.max()) / pixel)) + 1
    off = np.arange(-k, k + 1)
    for start in range(0, len(radii), _CHUNK):
        c, r = sz[start:start + _CHUNK], radii[start:start + _CHUNK]
        ic = np.floor((c - lo) / pixel).astype(np.int64)
        i = ic[:, 0, None, None] + off[None, :, None]
        j = ic[:, 1, None, None] + off[None, None, :]
        ds = lo + (i + 0.5) * pixel - c[:, 0, None, None]
        dz = lo + (j + 0.5) * pixel - c[:, 1, None, None]
        hit = (ds * ds + dz * dz <= (r * r)[:, None, None]) & (i >= 0) & (i < n) & (j >= 0) & (j < n)
        ii, jj = np.broadcast_to(i, hit.shape)[hit], np.broadcast_to(j, hit.shape)[hit]
        img[ii, jj] = True
    return img


def close_image(img: np.ndarray, radius_px: float) -> np.ndarray:
    """Morphological closing of ``img`` by a disc of ``radius_px`` pixels (dilation then
    erosion, by Euclidean distance transforms on an image padded so the border erodes nothing).
    It keeps every solid pixel, closes straight slits narrower than 2 ``radius_px`` and joins
    two discs of radius r = ``radius_px`` whose gap is below 1.46 r; 0 returns ``img``."""
    from scipy import ndimage

    if radius_px <= 0:
        return img
    pad = int(math.ceil(radius_px)) + 1
    big = np.pad(img, pad)
    grown = ndimage.distance_transform_edt(~big) <= radius_px
    return (ndimage.distance_transform_edt(grown) > radius_px)[pad:-pad, pad:-pad]


def bed_region(img: np.ndarray) -> np.ndarray:
    """The largest 8-connected True region of ``img`` (particles in flight, apart, are dropped)."""
    from scipy import ndimage

    labels, nlab = ndimage.label(img, structure=np.ones((3, 3), dtype=bool))
    if nlab == 0:
        return np.zeros_like(img)
    sizes = np.bincount(labels.ravel(), minlength=nlab + 1)
    sizes[0] = 0
    return labels == int(np.argmax(sizes))


def top_edge(region: np.ndarray, lo: float, pixel: float) -> tuple[np.ndarray, np.ndarray]:
    """Free-surface edge of ``region``: (column centres s, top boundary z of the highest pixel), m,
    for the columns holding any pixel of the region."""
    n = region.shape[1]
    has = region.any(axis=1)
    top = n - 1 - np.argmax(region[:, ::-1], axis=1)
    cols = np.flatnonzero(has)
    return lo + (cols + 0.5) * pixel, lo + (top[cols] + 1.0) * pixel


# --------------------------------------------------------------------------- line fit
def line_fit(x: np.ndarray, y: np.ndarray) -> tuple[float, float]:
    """Ordinary least-squares line y = a + b x; returns (a, b)."""
    xc = x - x.mean()
    b = float((xc * (y - y.mean())).sum() / (xc * xc).sum())
    return float(y.mean() - b * x.mean()), b


def chord_window(a: float, b: float, big_r: float, central_fraction: float) -> tuple[float, float]:
    """s-range (m) of the central ``central_fraction`` of the chord that the line z = a + b s
    cuts from the drum circle (centred on the chord's midpoint)."""
    q = 1.0 + b * b
    disc = (a * b) ** 2 - q * (a * a - big_r ** 2)
    if disc <= 0.0:
        raise InputError(f"image: fitted surface z = {a:.4g} + {b:.4g} s misses the drum circle "
                         f"(radius {big_r:.4g} m)")
    mid, half = -a * b / q, math.sqrt(disc) / q
    return mid - central_fraction * half, mid + central_fraction * half


def initial_line(region: np.ndarray, lo: float, pixel: float, big_r: float) -> tuple[float, float]:
    """Start line z = a + b s: the flat surface of a circular segment with the region's area
    (holes filled), tilted to the angle of the region's centroid about the axis."""
    from scipy import ndimage

    full = ndimage.binary_fill_holes(region)
    i, j = np.nonzero(full)
    s_c, z_c = lo + (i.mean() + 0.5) * pixel, lo + (j.mean() + 0.5) * pixel
    theta = math.atan2(s_c, -z_c)
    if abs(theta) > math.radians(80.0):
        raise InputError(f"image: bed centroid at {math.degrees(theta):.1f} deg from the downward vertical "
                         "(expected a bed in the lower drum, surface angle < 80 deg)")
    fill = min(max(i.size * pixel * pixel / (math.pi * big_r ** 2), 0.01), 0.9)
    level = -big_r * math.cos(segment_half_angle_rad(fill))
    return level / math.cos(theta), math.tan(theta)


def fit_edge(s: np.ndarray, z: np.ndarray, start: tuple[float, float], big_r: float,
             central_fraction: float, max_iter: int = 30) -> tuple[float, float, np.ndarray]:
    """Least-squares line through the edge points in the central chord window, the window
    following the line until it selects the same columns twice; returns (a, b, mask used)."""
    a, b = start
    used = None
    for _ in range(max_iter):
        s_lo, s_hi = chord_window(a, b, big_r, central_fraction)
        sel = (s >= s_lo) & (s <= s_hi)
        if sel.sum() < _MIN_COLUMNS:
            raise InputError(f"image: only {int(sel.sum())} surface columns in the fit window "
                             f"(need >= {_MIN_COLUMNS})")
        if used is not None and np.array_equal(sel, used):
            break
        used = sel
        a, b = line_fit(s[sel], z[sel])
    return a, b, used


# --------------------------------------------------------------------------- results
def _line_result(a: float, b: float, big_r: float, central_fraction: float, axis: str, axial: float) -> dict:
    """Angle, line, chord and window of z = a + b s in the conventions of free_surface_angle."""
    theta = math.atan(b)
    t = np.array([math.cos(theta), math.sin(theta)])
    n = np.array([-math.sin(theta), math.cos(theta)])
    level = a * math.cos(theta)                       # signed distance of the line from the axis along n
    foot = level * n
    half = math.sqrt(max(big_r ** 2 - level ** 2, 0.0))
    ends = np.array([foot - half * t, foot + half * t])
    cends = np.array([foot - central_fraction * half * t, foot + central_fraction * half * t])
    up = t if theta >= 0 else -t
    signed = math.degrees(theta)
    return {
        "angle_deg": abs(signed),
        "angle_signed_deg": signed,
        "line": {"point": to_3d(foot[None, :], axis, axial)[0].tolist(),
                 "direction": to_3d(up[None, :], axis, 0.0)[0].tolist()},
        "line_plot": {"coords": [PLOT_COORD[axis], "z"], "point": to_plot(foot[None, :], axis)[0].tolist(),
                      "direction": to_plot(up[None, :], axis)[0].tolist()},
        "chord": {"endpoints": to_3d(ends, axis, axial).tolist(), "endpoints_plot": to_plot(ends, axis).tolist(),
                  "length_m": 2.0 * half},
        "central": {"endpoints": to_3d(cends, axis, axial).tolist(),
                    "endpoints_plot": to_plot(cends, axis).tolist(), "fraction": float(central_fraction)},
        "surface_offset_m": level,
        "axis": axis,
        "drum_radius_m": big_r,
    }


def image_angle(img: np.ndarray, lo: float, pixel: float, big_r: float, central_fraction: float,
                axis: str, axial: float = 0.0, closing_px: float = 0.0) -> dict:
    """Free-surface angle of a binary cross-section image (grid of :func:`grid_size`, closed by a
    disc of ``closing_px`` pixels first): bed region, top edge, central-chord least-squares line
    (module docstring).  Returns the keys of ``free_surface_angle`` (``angle_deg``,
    ``angle_signed_deg``, ``line``, ``line_plot``, ``chord``, ``central``, ``surface_offset_m``)
    plus ``n_columns``, ``residual_rms_m``, ``pixel_m``, ``n_pixels`` and ``region_share`` (of
    the solid pixels in the bed region); InputError when the image cannot be read."""
    solid = close_image(img, closing_px)
    region = bed_region(solid)
    if not region.any():
        raise InputError("image: no solid pixel (expected spheres in the drum)")
    share = float(region.sum()) / float(solid.sum())
    if share < MIN_REGION_SHARE:
        raise InputError(f"image: fragmented, the largest solid region holds {100 * share:.0f} % of the solid "
                         f"pixels (need >= {100 * MIN_REGION_SHARE:.0f} %)")
    s, z = top_edge(region, lo, pixel)
    a, b, used = fit_edge(s, z, initial_line(region, lo, pixel, big_r), big_r, central_fraction)
    res = z[used] - (a + b * s[used])
    out = _line_result(a, b, big_r, central_fraction, axis, axial)
    out.update(n_columns=int(used.sum()), residual_rms_m=float(np.sqrt(np.mean(res ** 2))), pixel_m=pixel,
               n_pixels=int(region.sum()), region_share=share)
    return out


# --------------------------------------------------------------------------- estimators
def _prepare(points, radii, drum_radius: float, axis: str, pixel: float | None,
             central_fraction: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, float, float, float]:
    """Validated (points, radii, sz, drum radius, pixel, central fraction)."""
    p, r = _as_points(points, radii)
    big_r = _check_drum_radius(drum_radius)
    check_axis(axis)
    sz = project(p, axis)
    _check_inside(sz, big_r)
    return p, r, sz, big_r, _check_pixel(pixel, big_r), _check_fraction(central_fraction)


def projected_image_angle(points, radii, drum_radius: float, axis: str = "y", pixel: float | None = None,
                          central_fraction: float = 0.6) -> dict:
    """Image-analysis angle (deg) of the bed projected along the whole drum length.

    Every sphere's disc is rendered on the cross-section at ``pixel`` (m; default: module
    docstring), and the image method of the module docstring fits the central chord.
    Returns ``angle_deg`` (>= 0), ``angle_signed_deg``, ``n_columns`` (edge columns fitted),
    ``residual_rms_m`` (rms vertical residual of the fitted edge), ``line``/``line_plot``,
    ``chord``, ``central``, ``surface_offset_m``, ``pixel_m``, ``n_pixels`` (bed region).
    """
    p, r, sz, big_r, px, cf = _prepare(points, radii, drum_radius, axis, pixel, central_fraction)
    n, lo = grid_size(big_r, px)
    axial = float(p[:, "xy".index(axis)].mean())
    return image_angle(render_discs(sz, r, n, lo, px), lo, px, big_r, cf, axis, axial)


def default_depth(radii: np.ndarray) -> float:
    """Default end-wall depth (m, wall to sphere centre): DEPTH_IN_RADII (4) largest sphere radii.

    For the paper's clumps of 2.242 mm spheres that is 8.97 mm, about one particle diameter
    (d_p = 7.83 mm): the clumps touching the wall (members up to ~5.6 mm deep) and the front
    of the next ones.  For single spheres it is two diameters: one diameter (centres r .. 2 r,
    a single layer) left the images of synthetic random packings (solid fraction ~0.35, looser
    at the walls than a DEM bed) fragmented, errors of tens of degrees; 4 r read every image,
    per-end sd 1.2 deg (6 r: 0.9, 8 r: 0.7 deg; 20 images each).
    """
    return DEPTH_IN_RADII * float(np.max(radii))


def _wall_selection(p: np.ndarray, axis: str, drum_length: float, depth: float) -> dict[str, tuple[float, np.ndarray]]:
    """Per end wall ('near' at -L/2, 'far' at +L/2): its axial position and the mask of the
    spheres whose centres lie within ``depth`` of it (m); InputError for a sphere beyond the walls."""
    ax = p[:, "xy".index(axis)]
    worst = int(np.argmax(np.abs(ax)))
    if abs(ax[worst]) > 0.5 * drum_length * (1.0 + 1e-6):
        raise InputError(f"points: row {worst}, axial coordinate {ax[worst]:.6g} m is beyond the end walls "
                         f"(allowed |{axis}| <= drum_length / 2 = {0.5 * drum_length:.6g} m)")
    half = 0.5 * drum_length
    return {"near": (-half, ax <= -half + depth), "far": (half, ax >= half - depth)}


def _positive(value, name: str, allow_zero: bool = False) -> float:
    v = float(value)
    if not (math.isfinite(v) and (v >= 0.0 if allow_zero else v > 0.0)):
        raise InputError(f"{name} {value!r} out of range (expected {'>=' if allow_zero else '>'} 0 m)")
    return v


def end_wall_angle(points, radii, drum_radius: float, drum_length: float, axis: str = "y",
                   depth: float | None = None, pixel: float | None = None, central_fraction: float = 0.6,
                   closing: float | None = None) -> dict:
    """Image-analysis angle (deg) of the bed seen through the end walls.

    At each end wall (axial coordinate -L/2 and +L/2, L = ``drum_length``, m) the spheres whose
    centres lie within ``depth`` of the wall (m; default :func:`default_depth`, 4 largest radii)
    are rendered as an orthographic camera looking along the axis sees them, both images in
    the common (s, z) frame (the far end's is not mirrored).  Each image is closed
    morphologically by a disc of radius ``closing`` (m; default: the largest sphere radius), as
    a photo shows deeper particles through gaps narrower than about a particle, then read by
    the image method of the module docstring.  The two ends are combined by the mean of their
    signed angles (the reported line: mean angle, mean offset from the axis); when one end's
    image cannot be read (no bed, fragmented, too few columns) the other alone is used.
    Noise: the edge comes from the few particles at each wall; on synthetic beds of 5.5 mm
    spheres in a 0.1 m drum the sd is ~1.2 deg per end, ~0.9 deg for the mean of the two.

    Returns the keys of :func:`projected_image_angle` (``n_columns``: both ends' sum;
    ``residual_rms_m``: their rms) plus ``ends`` (per end: its own result with ``n_spheres``,
    or ``{"error": message}``), ``n_ends`` (1 or 2), ``depth_m``, ``closing_m``, ``n_spheres``
    (rendered, both ends) and ``end_difference_deg`` (far minus near; NaN with one end).
    """
    p, r, sz, big_r, px, cf = _prepare(points, radii, drum_radius, axis, pixel, central_fraction)
    length = _positive(drum_length, "drum_length")
    dep = default_depth(r) if depth is None else _positive(depth, "depth")
    close = float(np.max(r)) if closing is None else _positive(closing, "closing", allow_zero=True)
    n, lo = grid_size(big_r, px)
    ends, read = {}, []
    for name, (wall, sel) in _wall_selection(p, axis, length, dep).items():
        try:
            res = image_angle(render_discs(sz[sel], r[sel], n, lo, px), lo, px, big_r, cf, axis, wall,
                              closing_px=close / px)
        except InputError as exc:
            ends[name] = {"error": str(exc), "n_spheres": int(sel.sum())}
            continue
        res["n_spheres"] = int(sel.sum())
        ends[name] = res
        read.append(res)
    if not read:
        raise InputError(f"end walls: neither image readable (near: {ends['near']['error']}; "
                         f"far: {ends['far']['error']})")
    theta = math.radians(float(np.mean([x["angle_signed_deg"] for x in read])))
    level = float(np.mean([x["surface_offset_m"] for x in read]))
    out = _line_result(level / math.cos(theta), math.tan(theta), big_r, cf, axis, 0.0)
    out.update(n_columns=int(sum(x["n_columns"] for x in read)),
               residual_rms_m=float(np.sqrt(np.mean([x["residual_rms_m"] ** 2 for x in read]))),
               pixel_m=px, ends=ends, n_ends=len(read), depth_m=dep, closing_m=close,
               n_spheres=int(sum(x["n_spheres"] for x in ends.values())),
               end_difference_deg=(ends["far"]["angle_signed_deg"] - ends["near"]["angle_signed_deg"]
                                   if len(read) == 2 else math.nan))
    return out


def time_averaged_interface_angle(frames_of_points: Sequence, radii, drum_radius: float, axis: str = "y",
                                  pixel: float | None = None, central_fraction: float = 0.6) -> dict:
    """Angle (deg) of the time-averaged free surface: the 0.5 contour of the mean occupancy.

    Occupancy of a pixel in one frame: 1 when its centre lies in a projected disc of the
    whole drum length (the binary image of :func:`projected_image_angle`; at the default
    pixel this equals the covered share of the pixel's area but for the edge pixels), else 0.
    Its mean over the frames (``frames_of_points``: a sequence of (N, 3) centre arrays, m,
    sharing ``radii``) is the share of frames in which the pixel is covered; the pixels with
    mean >= 0.5 (the median surface position) form the image fitted by the image method of
    the module docstring (largest connected region, top edge per column, central chord).
    Returns the keys of :func:`projected_image_angle` plus ``n_frames``.
    """
    frames = list(frames_of_points)
    if not frames:
        raise InputError("frames_of_points: no frame (expected a sequence of (N, 3) arrays)")
    _, r, _, big_r, px, cf = _prepare(frames[0], radii, drum_radius, axis, pixel, central_fraction)
    n, lo = grid_size(big_r, px)
    total = np.zeros((n, n), dtype=np.int32)
    axial = 0.0
    for k, pts in enumerate(frames):
        p, _ = _as_points(pts, r, who=f"frame {k}")
        sz = project(p, axis)
        _check_inside(sz, big_r, who=f"frame {k}")
        total += render_discs(sz, r, n, lo, px)
        axial += float(p[:, "xy".index(axis)].mean()) / len(frames)
    out = image_angle(2 * total >= len(frames), lo, px, big_r, cf, axis, axial)
    out["n_frames"] = len(frames)
    return out


# --------------------------------------------------------------------------- a run's frames
PER_FRAME_ESTIMATORS = ("free_surface", "end_wall", "projected_image")


def _per_frame_functions(drum_radius: float, drum_length: float, depth: float | None,
                         pixel: float | None) -> dict[str, Callable[[np.ndarray, np.ndarray], dict]]:
    return {
        "free_surface": lambda p, r: free_surface_angle(p, r, drum_radius),
        "end_wall": lambda p, r: end_wall_angle(p, r, drum_radius, drum_length, depth=depth, pixel=pixel),
        "projected_image": lambda p, r: projected_image_angle(p, r, drum_radius, pixel=pixel),
    }


def _summary(values: np.ndarray) -> dict:
    """Mean, standard error (lag-1 autocorrelation corrected) and counts of a per-frame series (deg)."""
    ok = np.isfinite(values)
    mean = float(values[ok].mean()) if ok.any() else math.nan
    return {"signed_deg": values, "mean_signed_deg": mean, "mean_deg": abs(mean),
            "se_deg": standard_error(values), "n_valid": int(ok.sum()), "n_failed": int((~ok).sum())}


def angles_from_frames(frames: Frames, drum_radius: float, drum_length: float, phase: str = "measure",
                       depth: float | None = None, pixel: float | None = None) -> dict:
    """All four angle estimators on the frames of ``phase`` of a run (:class:`analysis.study.frames.Frames`;
    drum axis 'y', member sphere centres rebuilt by :func:`analysis.study.frames.frame_spheres`).

    Returns ``phase``, ``frame_index`` and ``time`` (s) of the frames used, and ``estimators``:
    for each of PER_FRAME_ESTIMATORS (``free_surface`` = :func:`analysis.model.angle.free_surface_angle`)
    ``signed_deg`` (per frame; NaN where the estimator raised InputError), ``mean_signed_deg``,
    ``mean_deg`` (its absolute value), ``se_deg`` (:func:`analysis.model.steady_state.standard_error`)
    and ``n_valid``/``n_failed``; and ``time_averaged`` (:func:`time_averaged_interface_angle`
    over all those frames): ``signed_deg``, ``angle_deg``, ``n_frames`` (NaN and ``error`` if unreadable).
    """
    if phase not in PHASES:
        raise InputError(f"phase {phase!r}: unknown (allowed {', '.join(PHASES)})")
    idx = frames.in_phase(phase)
    if idx.size == 0:
        raise InputError(f"frames: none in phase {phase!r}")
    funcs = _per_frame_functions(drum_radius, drum_length, depth, pixel)
    per = {name: np.full(idx.size, math.nan) for name in funcs}
    centres, radii = [], None
    for j, k in enumerate(idx):
        pts, radii = frame_spheres(frames, int(k))
        centres.append(pts)
        for name, fn in funcs.items():
            try:
                per[name][j] = fn(pts, radii)["angle_signed_deg"]
            except InputError:
                pass
    try:
        ta = time_averaged_interface_angle(centres, radii, drum_radius, pixel=pixel)
        avg = {"signed_deg": ta["angle_signed_deg"], "angle_deg": ta["angle_deg"], "n_frames": ta["n_frames"]}
    except InputError as exc:
        avg = {"signed_deg": math.nan, "angle_deg": math.nan, "n_frames": int(idx.size), "error": str(exc)}
    return {"phase": phase, "frame_index": idx, "time": np.asarray(frames.time)[idx],
            "estimators": {name: _summary(v) for name, v in per.items()}, "time_averaged": avg}
