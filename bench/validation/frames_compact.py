"""The compact frames encoding (analysis.study.frames.encode_compact: positions as integer micrometres, quaternions
as int16, velocities as float16) on committed runs: bytes of frames.npz before and after, and every angle estimator
and flow number read from them before and after (the encoding's bound: each must move by less than 0.05 deg, or 1 %).

    /usr/bin/python3 bench/validation/frames_compact.py RUN_FOLDER... > bench/validation/frames_compact.json
"""
import io
import json
import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", ".."))
from analysis.model.angle_methods import angles_from_frames  # noqa: E402
from analysis.model.flow_field import analyse_flow, particle_of_run  # noqa: E402
from analysis.study import frames as fr  # noqa: E402
from analysis.study import run_files  # noqa: E402


def numbers(frames, big_r, length, particle):
    ang = angles_from_frames(frames, big_r, length)
    out = {f"{k}_deg": e["mean_deg"] for k, e in ang["estimators"].items()}
    out["time_averaged_deg"] = ang["time_averaged"]["angle_deg"]
    fa = analyse_flow(frames, big_r, particle, drum_length=length)
    out.update({"flow_layer_depth_dp": fa.layer.depth_dp, "surface_velocity_m_s": fa.surface_velocity_m_s,
                "wall_rotation_ratio": fa.wall_rotation_ratio})
    return out


def main(folders):
    rows = []
    for folder in folders:
        s = run_files.read_summary(folder)
        pr = s["preset_settings"]
        big_r, length = 0.5 * float(pr["drum_diameter"]), float(pr["drum_length"])
        f = fr.read_frames(folder)
        with np.load(os.path.join(folder, fr.FRAMES_FILE)) as z:
            raw = {k: z[k] for k in z.files}
        buf = io.BytesIO()
        per = {k: raw[k] for k in ("pos", "quat", "vel", "angvel")}
        np.savez_compressed(buf, **{k: v for k, v in raw.items() if k not in per}, **fr.encode_compact(per))
        compact_bytes = buf.tell()
        buf.seek(0)
        with np.load(buf) as z:
            dec = fr.decode_compact(z)
        g = fr.Frames(**{k: dec.get(k, getattr(f, k)) for k in fr.Frames.__dataclass_fields__})
        particle = particle_of_run(folder)
        a, b = numbers(f, big_r, length, particle), numbers(g, big_r, length, particle)
        moves = {k: {"float32": a[k], "compact": b[k], "change": (b[k] - a[k]) if a[k] is not None and b[k] is not None else None}
                 for k in a}
        rows.append({"run": os.path.relpath(folder), "frames": int(f.n_frames), "clumps": int(f.pos.shape[1]),
                     "bytes_float32": os.path.getsize(os.path.join(folder, fr.FRAMES_FILE)),
                     "bytes_compact": compact_bytes, "max_pos_error_m": float(np.abs(g.pos - f.pos).max()),
                     "max_vel_error_m_s": float(np.abs(g.vel - f.vel).max()), "numbers": moves})
    return {"made": time.strftime("%Y-%m-%dT%H:%M:%S%z"), "command": "bench/validation/frames_compact.py " + " ".join(
        os.path.relpath(x) for x in folders), "runs": rows}


if __name__ == "__main__":
    json.dump(main(sys.argv[1:]), sys.stdout, indent=1, default=float)
    print()
