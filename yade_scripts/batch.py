#!/usr/bin/python3
"""``yade-batch`` with its HTTP status page bound to 127.0.0.1 instead of all interfaces.

Stock yade-batch 2023.02a serves the page with ``HTTPServer(('', port), ...)`` (every
interface). This wrapper replaces http.server.HTTPServer by a subclass that binds loopback,
then runs /usr/bin/yade-batch unchanged with the same arguments. Jobs should be started with
``--executable yade_scripts/yade_job.py`` so that they open no port at all.

yade-batch itself evaluates the cells of ``!AFFINITY`` and ``!COUNT`` columns, and every job's
``readParamsFromTable`` evaluates all cells: so the table yade-batch reads is first checked by
analysis.study.jobtable.read_jobtable (numbers and plain quoted names only, no ``!`` column but
``!OMP_NUM_THREADS``); a refused table stops yade-batch with one line and status 2, before any job.
"""
import builtins
import http.server
import os
import sys

YADE_BATCH = "/usr/bin/yade-batch"


class LoopbackHTTPServer(http.server.HTTPServer):
    """HTTPServer that ignores the requested host and listens on 127.0.0.1 only."""

    def __init__(self, server_address, handler, *args, **kwargs):
        super().__init__(("127.0.0.1", server_address[1]), handler, *args, **kwargs)


http.server.HTTPServer = LoopbackHTTPServer


def _guard_table_reader() -> None:
    """Make yade.utils.TableParamReader refuse (exit 2) a table analysis.study.jobtable does not accept."""
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    if root not in sys.path:
        sys.path.insert(0, root)
    from analysis.paths import YADE_PY
    if YADE_PY not in sys.path:
        sys.path.insert(0, YADE_PY)
    import yade.utils
    from analysis.errors import InputError
    from analysis.study.jobtable import read_jobtable

    stock = yade.utils.TableParamReader

    class CheckedTableParamReader(stock):
        def __init__(self, file):
            try:
                read_jobtable(file)
            except InputError as exc:
                print(f"batch: refused job table: {exc}", file=sys.__stderr__, flush=True)
                sys.exit(2)
            super().__init__(file)

    yade.utils.TableParamReader = CheckedTableParamReader


if __name__ == "__main__":
    _guard_table_reader()
    sys.argv = [YADE_BATCH] + sys.argv[1:]
    with open(YADE_BATCH, encoding="utf-8") as f:
        code = compile(f.read(), YADE_BATCH, "exec")
    # YADE's engine labels assign to __builtins__.<label>: the globals need the builtins *module*
    exec(code, {"__name__": "__main__", "__file__": YADE_BATCH, "__builtins__": builtins})
