"""The one exception type for bad user input.

Raise ``InputError("file.csv: row 3, column 'x1': 'abc' is not a number (expected a float)")``
anywhere in the analysis layer; the CLI prints that single line on stderr and
exits with status 2, without a traceback.
"""


class InputError(ValueError):
    """Bad input from a user: a study file, a job table, a data CSV, a CLI flag."""


def require_counts(**counts: object) -> None:
    """Each CLI count (``jobs=2, threads=1``: reported as ``--jobs``, ``--threads``) must be an integer >= 1;
    the first that is not raises one InputError line."""
    for name, v in counts.items():
        if isinstance(v, bool) or not isinstance(v, int) or v < 1:
            raise InputError(f"--{name} {v!r}: must be an integer >= 1")
