#!/usr/bin/python3
"""Safe YADE job launcher: runs a YADE script with YADE imported as a Python module.

Why: the ``yade`` launcher of YADE 2023.02a opens a TCP Python prompt and an XMLRPC server on
0.0.0.0 for every process (see README, "Security"). Importing YADE's module from a plain
interpreter opens none. This launcher accepts the command line ``yade-batch`` gives its
``--executable`` (``[--threads=N|--cores=LIST] [--nice=N] -x SCRIPT [args]``) and the
``YADE_BATCH=table:line`` environment, so ``yade.utils.readParamsFromTable`` works unchanged.
Before YADE evaluates a table line, the table is parsed without eval and refused if any cell is
not a number or a plain quoted name (analysis.study.jobtable).

Usage: yade_scripts/yade_job.py [--threads=N] [--nice=N] -x SCRIPT.py [script args]
Exit status: the script's; 2 for a bad command line or a refused job table.
"""
from __future__ import annotations

import os
import runpy
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
if ROOT not in sys.path:  # the project folder, so that analysis.paths (where YADE is) can be read
    sys.path.insert(0, ROOT)
from analysis.paths import YADE_PY  # noqa: E402


def parse_command_line(argv: list[str]) -> tuple[int, str | None, int | None, str, list[str]]:
    """Return (threads, cores, nice, script, script_args) from a yade-like command line."""
    threads, cores, nice, script = 1, None, None, None
    rest: list[str] = []
    i = 0
    while i < len(argv):
        a = argv[i]
        if script is not None:
            rest.append(a)
        elif a.startswith("--threads="):
            threads = int(a.split("=", 1)[1])
        elif a.startswith("--cores="):
            cores = a.split("=", 1)[1]
            threads = len(cores.split(","))
        elif a.startswith("--nice="):
            nice = int(a.split("=", 1)[1])
        elif a in ("-x", "-n", "--nogui"):
            pass
        elif a.endswith(".py"):
            script = a
        else:
            raise ValueError(f"unknown option {a!r}")
        i += 1
    if script is None:
        raise ValueError("no script given (expected SCRIPT.py)")
    if threads < 1:
        raise ValueError(f"--threads={threads} must be >= 1")
    return threads, cores, nice, script, rest


def main(argv: list[str]) -> int:
    try:
        threads, cores, nice, script, rest = parse_command_line(argv)
    except (ValueError, IndexError) as exc:
        print(f"yade_job: {exc}", file=sys.stderr)
        return 2
    for p in (YADE_PY, ROOT):
        if p not in sys.path:
            sys.path.insert(0, p)
    batch = os.environ.get("YADE_BATCH", "")
    if batch:
        from analysis.errors import InputError
        from analysis.study.jobtable import read_jobtable
        table = batch.rsplit(":", 1)[0]
        try:
            read_jobtable(table)
        except InputError as exc:
            print(f"yade_job: refused job table: {exc}", file=sys.stderr)
            return 2
    os.environ["OMP_NUM_THREADS"] = str(threads)
    if cores:
        os.environ["GOMP_CPU_AFFINITY"] = " ".join(cores.split(","))
    if nice:
        os.nice(nice)
    import yade  # noqa: F401  (module import: no network servers)
    import builtins
    namespace: dict = {"__builtins__": builtins}  # YADE's engine labels assign to __builtins__.<label>
    exec("from yade import *", namespace)
    namespace["__builtins__"] = builtins
    sys.argv = [script] + rest
    try:
        runpy.run_path(script, init_globals=namespace, run_name="__main__")
    except SystemExit as exc:
        code = exc.code
        return code if isinstance(code, int) else (0 if code is None else 1)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
