"""LIGGGHTS custom dumps of a multisphere drum -> the project's frame arrays (pure numpy; no LIGGGHTS).

A dump (``dump custom ... id type x y z vx vy vz omegax omegay omegaz radius``, sorted by id) lists every member
sphere. LIGGGHTS inserts a multisphere particle's spheres together, in template order, with consecutive ids,
so clump j of m-sphere clumps owns ids m j + 1 ... m j + m and its k-th sphere is the template's k-th. :func:`clumps_from_spheres`
turns the spheres back into rigid bodies in the format of :mod:`analysis.study.frames` (clump centre of mass,
quaternion (w, x, y, z) from the template's body frame, velocity, angular velocity), and reports how far the
spheres are from a rigid copy of the template (a wrong id order or a broken body shows there at once).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from analysis.errors import InputError

REQUIRED = ("id", "x", "y", "z", "vx", "vy", "vz", "radius")


@dataclass(frozen=True)
class Dump:
    """One dump: timestep, box bounds (3, 2) [m], and per-sphere columns sorted by id."""
    step: int
    box: np.ndarray
    columns: dict

    @property
    def n_atoms(self) -> int:
        return len(self.columns["id"])

    def xyz(self) -> np.ndarray:
        return np.column_stack([self.columns[k] for k in ("x", "y", "z")])

    def vel(self) -> np.ndarray:
        return np.column_stack([self.columns[k] for k in ("vx", "vy", "vz")])


def parse_dump(text: str, where: str = "dump") -> Dump:
    """Parse the text of one LIGGGHTS/LAMMPS custom dump (a single snapshot); InputError if malformed or cut."""
    lines = text.splitlines()
    try:
        i = lines.index("ITEM: TIMESTEP")
        step = int(lines[i + 1].split()[0])
        j = lines.index("ITEM: NUMBER OF ATOMS")
        n = int(lines[j + 1].split()[0])
        b = next(k for k, ln in enumerate(lines) if ln.startswith("ITEM: BOX BOUNDS"))
        box = np.array([[float(v) for v in lines[b + 1 + k].split()[:2]] for k in range(3)])
        a = next(k for k, ln in enumerate(lines) if ln.startswith("ITEM: ATOMS"))
    except (ValueError, IndexError, StopIteration) as exc:
        raise InputError(f"{where}: not a LIGGGHTS custom dump ({exc})") from None
    names = lines[a].split()[2:]
    missing = [c for c in REQUIRED if c not in names]
    if missing:
        raise InputError(f"{where}: dump lacks column(s) {', '.join(missing)} (has {' '.join(names)})")
    rows = [ln for ln in lines[a + 1:] if ln.strip()]
    if len(rows) != n:
        raise InputError(f"{where}: {len(rows)} atom lines for NUMBER OF ATOMS {n} (a dump cut short?)")
    try:
        data = np.array([[float(v) for v in ln.split()] for ln in rows], dtype=float).reshape(n, -1)
    except ValueError as exc:
        raise InputError(f"{where}: unreadable atom line ({exc})") from None
    if data.shape[1] != len(names):
        raise InputError(f"{where}: {data.shape[1]} values per atom line for {len(names)} columns")
    order = np.argsort(data[:, names.index("id")], kind="stable")
    cols = {name: data[order, k] for k, name in enumerate(names)}
    cols["id"] = cols["id"].astype(np.int64)
    return Dump(step=step, box=box, columns=cols)


def read_dump(path: str) -> Dump:
    """Read one dump file (see :func:`parse_dump`)."""
    try:
        with open(path, encoding="utf-8") as f:
            return parse_dump(f.read(), path)
    except OSError as exc:
        raise InputError(f"{path}: cannot read dump ({exc.strerror})") from None


def dump_is_complete(path: str) -> bool:
    """True when the file holds a whole snapshot (as many atom lines as it announces)."""
    try:
        with open(path, encoding="utf-8") as f:
            text = f.read()
        parse_dump(text, path)
        return text.endswith("\n")
    except (OSError, InputError):
        return False


def matrix_to_quat(rot: np.ndarray) -> np.ndarray:
    """Unit quaternions (..., 4), (w, x, y, z) with w >= 0, of rotation matrices (..., 3, 3)."""
    r = np.asarray(rot, dtype=float)
    m00, m11, m22 = r[..., 0, 0], r[..., 1, 1], r[..., 2, 2]
    q = np.stack([
        np.sqrt(np.maximum(0.0, 1 + m00 + m11 + m22)) / 2,
        np.sqrt(np.maximum(0.0, 1 + m00 - m11 - m22)) / 2 * np.sign(r[..., 2, 1] - r[..., 1, 2] + 1e-300),
        np.sqrt(np.maximum(0.0, 1 - m00 + m11 - m22)) / 2 * np.sign(r[..., 0, 2] - r[..., 2, 0] + 1e-300),
        np.sqrt(np.maximum(0.0, 1 - m00 - m11 + m22)) / 2 * np.sign(r[..., 1, 0] - r[..., 0, 1] + 1e-300),
    ], axis=-1)
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


@dataclass(frozen=True)
class Clumps:
    """Rigid bodies rebuilt from a dump (n clumps): as analysis.study.frames stores them, plus the fit's error."""
    pos: np.ndarray      # (n, 3) centre of mass [m] (the template's origin)
    quat: np.ndarray     # (n, 4) (w, x, y, z), body frame -> lab
    vel: np.ndarray      # (n, 3) [m/s]
    angvel: np.ndarray   # (n, 3) [rad/s], lab frame
    rms_misfit_m: float  # rms distance of the spheres from the rigid template copy [m]
    max_misfit_m: float


def clumps_from_spheres(xyz: np.ndarray, vel: np.ndarray, offsets: np.ndarray) -> Clumps:
    """Rigid bodies from member spheres: ``xyz``, ``vel`` (n*m, 3) in clump-major template order, ``offsets``
    (m, 3) the template's sphere centres in its body frame (origin = centre of mass). Orientation by the
    Kabsch fit of the template onto each clump's spheres; velocity and angular velocity by least squares on
    v_i = v + w x (x_i - x_c)."""
    off = np.asarray(offsets, dtype=float)
    m = len(off)
    xyz = np.asarray(xyz, dtype=float)
    if xyz.ndim != 2 or xyz.shape[1] != 3 or len(xyz) % m:
        raise InputError(f"{len(xyz)} spheres are not a whole number of {m}-sphere clumps")
    n = len(xyz) // m
    p = xyz.reshape(n, m, 3)
    v = np.asarray(vel, dtype=float).reshape(n, m, 3)
    o_bar = off.mean(axis=0)
    p_bar = p.mean(axis=1)
    h = np.einsum("mi,nmj->nij", off - o_bar, p - p_bar[:, None, :])      # (n, 3, 3)
    u, _, vt = np.linalg.svd(h)
    d = np.sign(np.linalg.det(np.einsum("nij,njk->nik", u, vt)))
    fix = np.ones((n, 3))
    fix[:, 2] = d
    rot = np.einsum("nji,nj,nkj->nik", vt, fix, u)                         # R = V diag(1,1,d) U^T
    pos = p_bar - np.einsum("nij,j->ni", rot, o_bar)
    fitted = pos[:, None, :] + np.einsum("nij,mj->nmi", rot, off)
    misfit = np.linalg.norm(fitted - p, axis=-1)
    # angular velocity: sum_i r_i x (v_i - v_bar) = [sum_i |r_i|^2 I - r_i r_i^T] w, r_i about the centroid
    r = p - p_bar[:, None, :]
    v_bar = v.mean(axis=1)
    b = np.cross(r, v - v_bar[:, None, :]).sum(axis=1)
    a = (np.einsum("nmi,nmi->n", r, r)[:, None, None] * np.eye(3) - np.einsum("nmi,nmj->nij", r, r))
    w = np.linalg.solve(a, b[..., None])[..., 0]
    vc = v_bar - np.cross(w, p_bar - pos)
    return Clumps(pos=pos, quat=matrix_to_quat(rot), vel=vc, angvel=w,
                  rms_misfit_m=float(np.sqrt(np.mean(misfit ** 2))), max_misfit_m=float(misfit.max()))


def dump_clumps(dump: Dump, offsets: np.ndarray) -> Clumps:
    """:func:`clumps_from_spheres` on a dump; InputError if its ids are not 1..N without gaps."""
    ids = dump.columns["id"]
    if not np.array_equal(ids, np.arange(1, len(ids) + 1)):
        raise InputError(f"dump at step {dump.step}: atom ids are not 1..{len(ids)} (a particle was lost?)")
    return clumps_from_spheres(dump.xyz(), dump.vel(), offsets)


def format_dump(step: int, box, columns: dict, names: tuple[str, ...]) -> str:
    """A custom dump's text (for fixtures and tests): ``columns`` name -> (N,) values, written in ``names`` order."""
    n = len(columns[names[0]])
    out = ["ITEM: TIMESTEP", str(int(step)), "ITEM: NUMBER OF ATOMS", str(n), "ITEM: BOX BOUNDS ff ff ff"]
    out += [f"{lo:.9g} {hi:.9g}" for lo, hi in np.asarray(box, dtype=float)]
    out.append("ITEM: ATOMS " + " ".join(names) + " ")
    for i in range(n):
        vals = [columns[c][i] for c in names]
        out.append(" ".join(str(int(x)) if c in ("id", "type") else f"{x:.9g}" for c, x in zip(names, vals)) + " ")
    return "\n".join(out) + "\n"
