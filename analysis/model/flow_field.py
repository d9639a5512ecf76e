"""Time-averaged flow of a drum bed from a run's raw frames (no YADE): velocity field, flowing layer,
surface velocity, wall slip.

Conventions (those of :mod:`analysis.study.frames` and :mod:`analysis.model.angle`): SI units; the drum axis is +y
through the origin, gravity -z, the drum turns at +omega about +y (seen with x to the right and z up, i.e.
from -y, it turns clockwise: the bed rises on the -x side and its surface flows down towards +x).

* **Cross-section**: the x-z plane, the whole drum length projected onto it.  Only clump *centres* and
  clump velocities enter (not member spheres).
* **Free surface**: a straight line, :class:`SurfaceLine` (signed angle in deg with the sign of
  :mod:`analysis.model.angle`, positive when the surface is higher at -x; offset in m along its upward normal,
  negative when the surface is below the axis).  Give it, or let :func:`mean_free_surface` take the mean
  of the project's own per-frame fit (:func:`analysis.model.angle.free_surface_angle`, the line the run's
  angle is measured on: the top of the bed's silhouette) over the frames analysed.
* **Surface frame**: downhill tangent ``t_down = (cos a, -sin a)`` (its opposite if a < 0) and upward
  normal ``n = (sin a, cos a)`` in (x, z) for signed angle a; for a point p, ``u = p . t_down`` (along the
  surface, 0 on the mid-chord line, positive downhill) and depth ``xi = offset - p . n`` (m below the free
  surface, positive into the bed).  **Streamwise velocity** ``v_s = v . t_down`` (m/s, positive downhill).
* **Mid-chord line**: the line through the drum axis perpendicular to the surface (u = 0).  On it a bed
  turning rigidly with the drum has ``v_s = omega (offset - xi)``: negative (uphill) everywhere below an
  axis-lower surface, so the downhill flowing layer is where v_s > 0 and its depth is where v_s changes
  sign.  This reading needs the surface below the axis (fill < 50 %; the study's beds fill ~35 %).

Defaults: grid cell 5 mm (chosen for a particle of a few mm: small enough to resolve a layer a few particles deep,
large enough for a few hundred samples per cell over a 1-2 s measuring phase of several hundred particles).
The particle the numbers are expressed in (depths in its diameter d_p, the top layer one d_p thick, the solid
fraction from its volume) is the study's: :class:`Particle`, :func:`particle_of_study`.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from analysis.errors import InputError
from analysis.study.frames import Frames, frame_spheres, quat_to_matrix
from analysis.model.angle import free_surface_angle

CELL = 5.0e-3            # default grid cell [m]
WALL_LAYER_RADII = 2.5   # wall layer: clump centres within this many member radii of the wall (as drum_run)


@dataclass(frozen=True)
class Particle:
    """The particle the flow numbers are expressed in: ``diameter`` d_p [m] (depths in d_p, the top layer one d_p
    thick) and ``volume`` [m^3] (a cell's solid fraction)."""
    diameter: float
    volume: float


def particle_of_study(study, template: dict | None = None) -> Particle:
    """The study's particle: [material] particle_diameter, and [material] particle_volume, else the clump
    template's union volume, else the sphere of that diameter."""
    d = float(study.material["particle_diameter"])
    v = study.material.get("particle_volume")
    if v is None and template is not None and isinstance(template.get("union_volume"), (int, float)):
        v = template["union_volume"]
    return Particle(d, float(v) if v is not None else math.pi / 6.0 * d ** 3)


def particle_of_run(run_dir: str) -> Particle:
    """The particle of a finished run folder ``<study>/runs/<preset>/<run>``: its study's, with the clump template
    its preset ran with (summary.json preset_settings); InputError when the folder is not in a study."""
    import json
    import os
    from analysis.study.definition import load_study
    from analysis.study.presets import load_template
    study_dir = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(run_dir))))
    if not os.path.isfile(os.path.join(study_dir, "study.toml")):
        raise InputError(f"{run_dir}: not in a study's runs/<preset>/ folder (no {study_dir}/study.toml): "
                         "the particle's size is unknown")
    study = load_study(study_dir)
    try:
        with open(os.path.join(run_dir, "summary.json"), encoding="utf-8") as fh:
            name = (json.load(fh).get("preset_settings") or {}).get("template", "clump_template.json")
    except (OSError, ValueError):
        name = "clump_template.json"
    path = os.path.join(study_dir, name)
    return particle_of_study(study, load_template(path) if os.path.isfile(path) else None)


# --------------------------------------------------------------------------- the free surface line
@dataclass(frozen=True)
class SurfaceLine:
    """A straight free surface in the x-z plane: signed angle [deg] and offset [m] (module docstring)."""
    angle_signed_deg: float
    offset_m: float

    @property
    def downhill(self) -> np.ndarray:
        """Unit downhill tangent (x, z): towards +x for a positive angle, -x for a negative one."""
        a = math.radians(self.angle_signed_deg)
        return math.copysign(1.0, a) * np.array([math.cos(a), -math.sin(a)])

    @property
    def normal(self) -> np.ndarray:
        """Unit upward normal (x, z)."""
        a = math.radians(self.angle_signed_deg)
        return np.array([math.sin(a), math.cos(a)])

    @property
    def foot(self) -> np.ndarray:
        """Foot (x, z) [m] of the perpendicular from the drum axis: the surface's mid-chord point."""
        return self.offset_m * self.normal

    def coords(self, xz: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(u, xi) [m] of points ``xz`` (N, 2): along the surface (downhill +) and depth below it."""
        t, n = self.downhill, self.normal
        return xz[:, 0] * t[0] + xz[:, 1] * t[1], self.offset_m - (xz[:, 0] * n[0] + xz[:, 1] * n[1])

    def rigid_streamwise(self, omega: float, depth: np.ndarray) -> np.ndarray:
        """Streamwise velocity [m/s] on the mid-chord line at ``depth`` [m] of a bed turning rigidly at
        ``omega`` [rad/s] about +y: omega (offset - depth), sign flipped for a negative angle."""
        return math.copysign(1.0, self.angle_signed_deg) * omega * (self.offset_m - np.asarray(depth, float))

    def chord(self, drum_radius: float) -> np.ndarray:
        """Endpoints (2, 2) (x, z) [m] of the surface cut by the drum circle (uphill end first)."""
        half = math.sqrt(max(drum_radius ** 2 - self.offset_m ** 2, 0.0))
        return np.array([self.foot - half * self.downhill, self.foot + half * self.downhill])

    @classmethod
    def from_angle_result(cls, result: dict) -> "SurfaceLine":
        """From :func:`analysis.model.angle.free_surface_angle`'s ``line`` (point, uphill direction; axis 'y')."""
        if result.get("axis", "y") != "y":
            raise InputError(f"free surface of axis {result.get('axis')!r}: only axis 'y' (the run's) is handled")
        p, d = np.asarray(result["line"]["point"], float), np.asarray(result["line"]["direction"], float)
        a = math.atan2(d[2], -d[0])                   # uphill towards -x: positive
        a = a - math.pi if a > 0.5 * math.pi else (a + math.pi if a <= -0.5 * math.pi else a)
        n = np.array([math.sin(a), math.cos(a)])
        return cls(math.degrees(a), float(p[0] * n[0] + p[2] * n[1]))


def mean_free_surface(frames: Frames, indices: np.ndarray, drum_radius: float) -> SurfaceLine:
    """Mean of the per-frame free-surface lines of :func:`analysis.model.angle.free_surface_angle` (member
    spheres of frames ``indices``; mean signed angle [deg] and mean offset [m]); frames it cannot read
    are skipped; InputError if none can be read."""

    angles, offsets = [], []
    for k in indices:
        pts, rad = frame_spheres(frames, int(k))
        try:
            line = SurfaceLine.from_angle_result(free_surface_angle(pts, rad, drum_radius, axis="y"))
        except InputError:
            continue
        angles.append(line.angle_signed_deg)
        offsets.append(line.offset_m)
    if not angles:
        raise InputError(f"free surface: unreadable in all {len(indices)} frames")
    return SurfaceLine(float(np.mean(angles)), float(np.mean(offsets)))


# --------------------------------------------------------------------------- selection and drum speed
def measure_indices(frames: Frames, phase: str | None = "measure") -> np.ndarray:
    """Frame indices of ``phase`` (None: all frames); InputError if there are none."""
    idx = np.arange(frames.n_frames) if phase is None else frames.in_phase(phase)
    if idx.size == 0:
        raise InputError(f"frames: none in phase {phase!r} (a run that never reached it?)")
    return idx


def drum_angle_rad(frames: Frames) -> np.ndarray:
    """Drum rotation about +y [rad] at each frame, from ``drum_quat``, unwrapped (continuous)."""
    rot = quat_to_matrix(frames.drum_quat)
    return np.unwrap(np.arctan2(rot[:, 0, 2], rot[:, 0, 0]))


def drum_omega(frames: Frames, indices: np.ndarray) -> float:
    """Drum angular speed about +y [rad/s]: least-squares slope of the drum angle over ``indices``'
    times (needs >= 2 frames, < pi of rotation between samples)."""
    if len(indices) < 2:
        raise InputError("drum speed: need >= 2 frames (or give omega)")
    t, a = frames.time[indices], drum_angle_rad(frames)[indices]
    tc = t - t.mean()
    return float((tc * (a - a.mean())).sum() / (tc * tc).sum())


def _samples(frames: Frames, indices: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Clump centres (S, 2) and velocities (S, 2), (x, z) of all clumps of frames ``indices`` (float64)."""
    p = frames.pos[indices][..., [0, 2]].reshape(-1, 2).astype(float)
    v = frames.vel[indices][..., [0, 2]].reshape(-1, 2).astype(float)
    return p, v


# --------------------------------------------------------------------------- the velocity field
@dataclass(frozen=True)
class VelocityField:
    """Time-averaged clump velocity on a square x-z grid; arrays are (nz, nx), row = z (origin lower).

    ``vx``, ``vz``: mean velocity [m/s] of the clump centres in the cell over all frames (NaN if none);
    ``count``: clump-frame samples in the cell; ``solid_fraction``: mean count per frame x clump volume /
    (cell area x drum length), a solid fraction of the cell's slab through the whole drum (~0.5-0.6 in a
    dense bed; cells cut by the wall read lower)."""
    x_edges: np.ndarray
    z_edges: np.ndarray
    vx: np.ndarray
    vz: np.ndarray
    count: np.ndarray
    solid_fraction: np.ndarray
    n_frames: int
    cell: float

    @property
    def x_centres(self) -> np.ndarray:
        return 0.5 * (self.x_edges[1:] + self.x_edges[:-1])

    @property
    def z_centres(self) -> np.ndarray:
        return 0.5 * (self.z_edges[1:] + self.z_edges[:-1])


def velocity_field(frames: Frames, indices: np.ndarray, drum_radius: float, cell: float = CELL,
                   drum_length: float = 0.1, *, clump_volume: float) -> VelocityField:
    """Bin clump centres' (vx, vz) of frames ``indices`` on cells ``cell`` [m] wide covering the drum
    (edges at multiples of ``cell`` from the axis, out to >= R in x and z); each cell's mean over all its
    clump-frame samples; samples outside the grid are dropped. ``clump_volume`` [m^3]: a particle's, for the
    solid fraction."""
    if not (cell > 0 and drum_radius > 0 and drum_length > 0):
        raise InputError(f"cell {cell!r}, drum radius {drum_radius!r}, length {drum_length!r}: expected > 0 m")
    half = int(math.ceil(drum_radius / cell - 1e-9))        # the axis on a cell corner, the drum inside
    nb = 2 * half
    edges = cell * np.arange(-half, half + 1)
    p, v = _samples(frames, indices)
    ix = np.floor((p[:, 0] - edges[0]) / cell).astype(np.int64)
    iz = np.floor((p[:, 1] - edges[0]) / cell).astype(np.int64)
    ok = (ix >= 0) & (ix < nb) & (iz >= 0) & (iz < nb)
    flat = iz[ok] * nb + ix[ok]
    cnt = np.bincount(flat, minlength=nb * nb).astype(float)
    with np.errstate(invalid="ignore", divide="ignore"):
        vx = np.bincount(flat, weights=v[ok, 0], minlength=nb * nb) / cnt
        vz = np.bincount(flat, weights=v[ok, 1], minlength=nb * nb) / cnt
    frac = cnt / len(indices) * clump_volume / (cell * cell * drum_length)
    shape = (nb, nb)
    return VelocityField(edges, edges.copy(), vx.reshape(shape), vz.reshape(shape), cnt.reshape(shape),
                         frac.reshape(shape), int(len(indices)), float(cell))


# --------------------------------------------------------------------------- mid-chord profile
@dataclass(frozen=True)
class Profile:
    """Streamwise velocity along the mid-chord line, by depth below the free surface.

    ``depth``: mean depth [m] of the samples in each bin (NaN if empty); ``v_stream``: their mean
    streamwise velocity [m/s, + downhill]; ``count``: samples; ``edges``: bin edges [m] from 0 (the free
    surface) to the wall; ``band_half_width``: |u| [m] of the samples kept."""
    edges: np.ndarray
    depth: np.ndarray
    v_stream: np.ndarray
    count: np.ndarray
    band_half_width: float


def streamwise_profile(frames: Frames, indices: np.ndarray, surface: SurfaceLine, drum_radius: float,
                       bin_width: float = CELL, band_half_width: float = CELL) -> Profile:
    """Mean streamwise velocity of the clump centres within ``band_half_width`` [m] of the mid-chord
    line, in depth bins ``bin_width`` [m] from the free surface (xi = 0) to the wall (xi = R + offset).
    Samples above the surface line (xi < 0, in flight) are left out.  Bins are averaged at the samples'
    own mean depth, so a linear profile is read without bias even in partly filled bins."""
    p, v = _samples(frames, indices)
    u, xi = surface.coords(p)
    vs = v @ surface.downhill
    depth_max = drum_radius + surface.offset_m
    if depth_max <= 0:
        raise InputError(f"free surface offset {surface.offset_m:.4g} m: no bed below it in a drum of "
                         f"radius {drum_radius:.4g} m")
    nb = max(int(math.ceil(depth_max / bin_width)), 1)
    edges = np.minimum(np.arange(nb + 1) * bin_width, depth_max)
    sel = (np.abs(u) <= band_half_width) & (xi >= 0) & (xi < depth_max)
    k = np.minimum((xi[sel] / bin_width).astype(np.int64), nb - 1)
    cnt = np.bincount(k, minlength=nb).astype(float)
    with np.errstate(invalid="ignore", divide="ignore"):
        depth = np.bincount(k, weights=xi[sel], minlength=nb) / cnt
        vmean = np.bincount(k, weights=vs[sel], minlength=nb) / cnt
    return Profile(edges, depth, vmean, cnt, float(band_half_width))


@dataclass(frozen=True)
class FlowingLayer:
    """Depth of the flowing layer at mid-chord: where the streamwise velocity changes sign.

    ``status``: 'layer' (found: ``depth_m`` > 0); 'none' (no downhill flow at the top of the profile, as
    in a bed turning rigidly: ``depth_m`` = 0.0); 'no_sign_change' (downhill down to the deepest bin read,
    the whole bed slides: ``depth_m`` = NaN); 'empty' (fewer than ``min_count`` samples in every bin:
    NaN).  ``depth_dp``: the depth in particle diameters (the study's d_p)."""
    depth_m: float
    depth_dp: float
    status: str


def flowing_layer_depth(profile: Profile, d_p: float, min_count: int = 10) -> FlowingLayer:
    """First sign change (+ above, <= 0 below) of the streamwise profile from the surface down, linearly
    interpolated between the two bins' mean depths; bins with < ``min_count`` samples skipped; ``d_p`` [m]: the
    particle diameter the depth is also given in."""
    ok = profile.count >= min_count
    d, vs = profile.depth[ok], profile.v_stream[ok]
    if d.size == 0:
        return FlowingLayer(math.nan, math.nan, "empty")
    if vs[0] <= 0:
        return FlowingLayer(0.0, 0.0, "none")
    neg = np.flatnonzero(vs <= 0)
    if neg.size == 0:
        return FlowingLayer(math.nan, math.nan, "no_sign_change")
    k = int(neg[0])
    depth = float(d[k - 1] + vs[k - 1] * (d[k] - d[k - 1]) / (vs[k - 1] - vs[k]))
    return FlowingLayer(depth, depth / d_p, "layer")


def surface_velocity(frames: Frames, indices: np.ndarray, surface: SurfaceLine,
                     top_layer: float, band_half_width: float = CELL) -> tuple[float, int]:
    """Mean streamwise velocity [m/s, + downhill] of the clump centres at mid-chord (|u| <=
    ``band_half_width``) in the top layer, 0 <= xi < ``top_layer`` [m] (one particle diameter in
    :func:`analyse_flow`), and the number of samples (NaN, 0 if none)."""
    p, v = _samples(frames, indices)
    u, xi = surface.coords(p)
    sel = (np.abs(u) <= band_half_width) & (xi >= 0) & (xi < top_layer)
    n = int(sel.sum())
    return (float((v[sel] @ surface.downhill).mean()) if n else math.nan), n


# --------------------------------------------------------------------------- wall slip
def wall_rotation_ratio(frames: Frames, indices: np.ndarray, drum_radius: float, omega: float | None = None,
                        member_radius: float | None = None, layer_radii: float = WALL_LAYER_RADII) -> float:
    """Wall layer's angular speed about +y over the drum's, as the run's ``wall_rotation_ratio``: per
    frame, the mean of (vx z - vz x) / (x^2 + z^2) over clumps whose centre is farther than
    R - ``layer_radii`` x member radius from the axis (member radius: the frames' smallest by
    default), then the mean over frames having such clumps, over ``omega``
    [rad/s] (default: the drum's, :func:`drum_omega`).  1: the layer turns with the drum; < 1: it slips."""
    om = drum_omega(frames, indices) if omega is None else float(omega)
    if not (math.isfinite(om) and om != 0):
        raise InputError(f"drum speed {om!r} rad/s: the wall ratio needs a turning drum")
    r_m = float(frames.member_radii.min()) if member_radius is None else float(member_radius)
    means = []
    for k in indices:
        x, z = frames.pos[k][:, 0].astype(float), frames.pos[k][:, 2].astype(float)
        vx, vz = frames.vel[k][:, 0].astype(float), frames.vel[k][:, 2].astype(float)
        rho2 = x * x + z * z
        near = np.sqrt(rho2) > drum_radius - layer_radii * r_m
        if near.any():
            means.append(float(np.mean(((vx * z - vz * x) / np.maximum(rho2, 1e-12))[near])))
    return float(np.mean(means)) / om if means else math.nan


# --------------------------------------------------------------------------- everything at once
@dataclass(frozen=True)
class FlowAnalysis:
    """The flow of one run's measuring phase: field, surface line, profile and the scalar observables."""
    field: VelocityField
    surface: SurfaceLine
    surface_source: str          # 'given' or 'mean of per-frame free-surface fits'
    profile: Profile
    layer: FlowingLayer
    surface_velocity_m_s: float
    n_surface: int               # clump-frame samples the surface velocity is the mean of
    wall_rotation_ratio: float
    omega: float                 # drum speed [rad/s]
    drum_radius: float
    n_frames: int
    d_p: float = math.nan        # the particle diameter depths are given in [m]


def flow_summary(frames: Frames, drum_radius: float, drum_length: float, particle: Particle) -> dict:
    """The measuring phase's flow as a run summary records it: flowing-layer depth at mid-chord [m] and
    [particle diameters] with its status, surface velocity [m/s], wall-layer rotation over the drum's.
    NaN values are None (JSON)."""
    fa = analyse_flow(frames, drum_radius, particle, drum_length=drum_length)

    def num(v):
        return None if v is None or not math.isfinite(v) else float(v)
    return {"flowing_layer_depth_m": num(fa.layer.depth_m), "flowing_layer_depth_dp": num(fa.layer.depth_dp),
            "flowing_layer_status": fa.layer.status, "surface_velocity_m_s": num(fa.surface_velocity_m_s),
            "wall_rotation_ratio": num(fa.wall_rotation_ratio), "n_frames": int(fa.n_frames),
            "method": "analysis.model.flow_field: time-averaged clump velocities of the measuring phase, 5 mm cells"}


def analyse_flow(frames: Frames, drum_radius: float, particle: Particle, surface: SurfaceLine | None = None,
                 phase: str | None = "measure", cell: float = CELL, omega: float | None = None,
                 drum_length: float = 0.1, band_half_width: float = CELL) -> FlowAnalysis:
    """Velocity field, mid-chord profile, flowing layer depth, surface velocity and wall ratio of the
    frames of ``phase``, in units of ``particle`` (depths in its diameter, the top layer one diameter thick, the
    solid fraction from its volume); ``surface`` None: :func:`mean_free_surface` of those frames."""
    d_p = float(particle.diameter)
    idx = measure_indices(frames, phase)
    om = drum_omega(frames, idx) if omega is None else float(omega)
    source = "given"
    if surface is None:
        surface, source = mean_free_surface(frames, idx, drum_radius), "mean of per-frame free-surface fits"
    prof = streamwise_profile(frames, idx, surface, drum_radius, cell, band_half_width)
    vsurf, n_surf = surface_velocity(frames, idx, surface, d_p, band_half_width)
    return FlowAnalysis(
        field=velocity_field(frames, idx, drum_radius, cell, drum_length, clump_volume=float(particle.volume)),
        surface=surface, surface_source=source, profile=prof, layer=flowing_layer_depth(prof, d_p),
        surface_velocity_m_s=vsurf, n_surface=n_surf,
        wall_rotation_ratio=wall_rotation_ratio(frames, idx, drum_radius, om),
        omega=om, drum_radius=float(drum_radius), n_frames=int(len(idx)), d_p=d_p)
