"""Where the project's pieces are, defined once: the repository root, the YADE launcher and drum script,
and the folder of Debian's YADE 2023.02a Python modules (the ``yade-double`` build). No YADE import."""
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
YADE_PY = "/usr/lib/x86_64-linux-gnu/yade-double/py"
LAUNCHER = ROOT / "yade_scripts" / "yade_job.py"
DRUM = ROOT / "yade_scripts" / "drum.py"
BATCH = ROOT / "yade_scripts" / "batch.py"
STUDIES = ROOT / "studies"
