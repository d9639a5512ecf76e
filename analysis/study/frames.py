"""Raw frames of a drum run: every particle's pose and velocities at each sample (no YADE).

A run keeps one frame per sample (every ``sample_interval`` of simulated time, all phases), so any
estimator, animation or velocity field can be computed later from the committed run without simulating
it again. Conventions: SI units; the drum axis is +y through the origin, gravity -z (as the scene);
quaternions are (w, x, y, z), unit, rotating a clump's body frame into the lab frame.

``frames.npz`` (written by :func:`pack_frames`, compressed; F frames, n clumps, m members per clump):

==================  ===========  =====================================================================
``time``            (F,) f8      simulated time [s]
``iter``            (F,) i8      YADE iteration
``phase``           (F,) i1      index into ``PHASES`` (settle, spinup, measure)
``drum_quat``       (F, 4) f8    orientation of the drum's facets (w, x, y, z)
``pos_um``          (F, n, 3) i4 clump centre of mass [integer micrometres]
``quat_i16``        (F, n, 4) i2 clump orientation (w, x, y, z) x 32767
``vel_f2``          (F, n, 3) f2 clump velocity [m/s]
``angvel_f2``       (F, n, 3) f2 clump angular velocity [rad/s], lab frame
``member_offsets``  (n, m, 3) f8 member sphere centres in the clump's body frame [m]
``member_radii``    (n, m) f8    member sphere radii [m]
==================  ===========  =====================================================================

Older runs store ``pos``, ``quat``, ``vel``, ``angvel`` as float32 (f4) instead; :func:`read_frames` reads
both and gives float32 arrays. The compact form is 42 % smaller (a paper run's 80 frames: 2.53 -> 1.47 MB) and moves
no number read from it by more than 0.009 deg (four angle estimators) or 0.14 % (flowing-layer depth, surface
velocity, wall ratio) on five committed runs (bench/validation/frames_compact.json).

While a run is under way each frame is its own small file in ``<run>.partial/frames/`` (so a crash loses
at most the sample being written, and a resume drops the frames after its checkpoint); the run packs them
into ``frames.npz`` before it publishes, and the summary's checksums cover that file like the others.
"""
from __future__ import annotations

import os
import zipfile
from dataclasses import dataclass

import numpy as np

from analysis.errors import InputError

FRAMES_FILE = "frames.npz"
FRAME_DIR = "frames"
PHASES = ("settle", "spinup", "measure")
_PER_FRAME = ("pos", "quat", "vel", "angvel")


@dataclass(frozen=True)
class Frames:
    """A run's frames (see the module docstring for shapes and units)."""
    time: np.ndarray
    iter: np.ndarray
    phase: np.ndarray
    drum_quat: np.ndarray
    pos: np.ndarray
    quat: np.ndarray
    vel: np.ndarray
    angvel: np.ndarray
    member_offsets: np.ndarray
    member_radii: np.ndarray

    @property
    def n_frames(self) -> int:
        return len(self.time)

    def in_phase(self, phase: str) -> np.ndarray:
        """Indices of the frames taken in ``phase`` ('settle', 'spinup' or 'measure')."""
        return np.flatnonzero(self.phase == PHASES.index(phase))


def quat_to_matrix(q: np.ndarray) -> np.ndarray:
    """Rotation matrices (..., 3, 3) of quaternions (..., 4) in (w, x, y, z) order (normalised first)."""
    q = np.asarray(q, dtype=float)
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], axis=-1),
        np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], axis=-1),
        np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], axis=-1),
    ], axis=-2)


def sphere_centres(pos: np.ndarray, quat: np.ndarray, member_offsets: np.ndarray) -> np.ndarray:
    """Member sphere centres (n*m, 3) [m] of clumps at ``pos`` (n, 3) with orientation ``quat`` (n, 4),
    members at ``member_offsets`` (n, m, 3) in each clump's body frame; clump-major order."""
    rot = quat_to_matrix(quat)                                   # (n, 3, 3)
    world = np.einsum("nij,nmj->nmi", rot, np.asarray(member_offsets, dtype=float))
    return (world + np.asarray(pos, dtype=float)[:, None, :]).reshape(-1, 3)


def frame_spheres(frames: Frames, k: int) -> tuple[np.ndarray, np.ndarray]:
    """Sphere centres (n*m, 3) [m] and radii (n*m,) [m] of frame ``k``."""
    return sphere_centres(frames.pos[k], frames.quat[k], frames.member_offsets), frames.member_radii.reshape(-1)


# --------------------------------------------------------------------------- writing (during a run)
def write_frame(work: str, iteration: int, time: float, phase: str, drum_quat, pos, quat, vel, angvel) -> str:
    """One frame as ``<work>/frames/frame-<iteration>.npz`` (float32 per-particle arrays); returns its path."""
    folder = os.path.join(work, FRAME_DIR)
    os.makedirs(folder, exist_ok=True)
    path = os.path.join(folder, f"frame-{int(iteration):010d}.npz")
    tmp = path + ".tmp.npz"
    np.savez(tmp, time=np.float64(time), iter=np.int64(iteration), phase=np.int8(PHASES.index(phase)),
             drum_quat=np.asarray(drum_quat, dtype=float),
             **{k: np.asarray(v, dtype=np.float32) for k, v in zip(_PER_FRAME, (pos, quat, vel, angvel))})
    os.replace(tmp, path)
    return path


def _frame_files(work: str) -> list[tuple[int, str]]:
    folder = os.path.join(work, FRAME_DIR)
    if not os.path.isdir(folder):
        return []
    out = []
    for name in os.listdir(folder):
        if name.startswith("frame-") and name.endswith(".npz") and not name.endswith(".tmp.npz"):
            out.append((int(name[6:-4]), os.path.join(folder, name)))
    return sorted(out)


def drop_frames_after(work: str, iteration: int) -> int:
    """Remove the frames taken after ``iteration`` (a resume goes back to its checkpoint); returns how many."""
    n = 0
    for it, path in _frame_files(work):
        if it > iteration:
            os.remove(path)
            n += 1
    folder = os.path.join(work, FRAME_DIR)
    if os.path.isdir(folder):
        for name in os.listdir(folder):
            if name.endswith(".tmp.npz"):
                os.remove(os.path.join(folder, name))
    return n


def pack_frames(work: str, member_offsets, member_radii) -> str | None:
    """Pack ``<work>/frames/*`` into ``<work>/frames.npz`` (compressed) and remove the folder; returns the
    packed file, or None when the run took no frame."""
    files = _frame_files(work)
    if not files:
        return None
    parts = [dict(np.load(path)) for _, path in files]
    out = os.path.join(work, FRAMES_FILE)
    tmp = out + ".tmp.npz"
    np.savez_compressed(
        tmp, time=np.array([p["time"] for p in parts], dtype=float),
        iter=np.array([p["iter"] for p in parts], dtype=np.int64),
        phase=np.array([p["phase"] for p in parts], dtype=np.int8),
        drum_quat=np.array([p["drum_quat"] for p in parts], dtype=float),
        member_offsets=np.asarray(member_offsets, dtype=float), member_radii=np.asarray(member_radii, dtype=float),
        **encode_compact({k: np.stack([p[k] for p in parts]) for k in _PER_FRAME}))
    os.replace(tmp, out)
    for _, path in files:
        os.remove(path)
    os.rmdir(os.path.join(work, FRAME_DIR))
    return out


# --------------------------------------------------------------------------- the compact encoding (its error: above)
POS_STEP = 1e-6            # m: positions as integer micrometres (a clump is ~8 mm; the angle fit's scatter ~1 mm)
QUAT_SCALE = 32767         # unit quaternions as int16 (1/32767 ~ 3e-5 of a unit)


def encode_compact(a: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """pos -> int32 micrometres ``pos_um``, quat -> int16 ``quat_i16``, vel and angvel -> float16 (``*_f2``)."""
    return {"pos_um": np.round(np.asarray(a["pos"], float) / POS_STEP).astype(np.int32),
            "quat_i16": np.round(np.clip(np.asarray(a["quat"], float), -1.0, 1.0) * QUAT_SCALE).astype(np.int16),
            "vel_f2": np.asarray(a["vel"], np.float32).astype(np.float16),
            "angvel_f2": np.asarray(a["angvel"], np.float32).astype(np.float16)}


def decode_compact(z) -> dict[str, np.ndarray]:
    """The per-frame arrays of a compact file as float32 (the quaternions renormalised)."""
    q = z["quat_i16"].astype(np.float32) / QUAT_SCALE
    q /= np.maximum(np.linalg.norm(q, axis=-1, keepdims=True), 1e-12)
    return {"pos": (z["pos_um"].astype(np.float64) * POS_STEP).astype(np.float32), "quat": q.astype(np.float32),
            "vel": z["vel_f2"].astype(np.float32), "angvel": z["angvel_f2"].astype(np.float32)}


# --------------------------------------------------------------------------- reading
def read_frames(path: str) -> Frames:
    """Load ``frames.npz`` (a run folder or the file itself); InputError if missing or malformed."""
    if os.path.isdir(path):
        path = os.path.join(path, FRAMES_FILE)
    try:
        with np.load(path) as z:
            compact = "pos_um" in z.files        # written by encode_compact; older runs: float32
            per = decode_compact(z) if compact else {}
            data = {k: per[k] if k in per else z[k] for k in Frames.__dataclass_fields__}
    except FileNotFoundError:
        raise InputError(f"{path}: no frames (runs made before frames were stored have none)") from None
    except (OSError, ValueError, KeyError, zipfile.BadZipFile, EOFError) as exc:
        raise InputError(f"{path}: not a readable frames file ({exc})") from None
    f = Frames(**data)
    n_f, n = len(f.time), f.member_offsets.shape[0]
    shapes = {"pos": (n_f, n, 3), "quat": (n_f, n, 4), "vel": (n_f, n, 3), "angvel": (n_f, n, 3),
              "iter": (n_f,), "phase": (n_f,), "drum_quat": (n_f, 4), "member_radii": f.member_offsets.shape[:2]}
    for key, shape in shapes.items():
        if getattr(f, key).shape != shape:
            raise InputError(f"{path}: '{key}' has shape {getattr(f, key).shape}, expected {shape}")
    return f
