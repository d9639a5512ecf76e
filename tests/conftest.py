"""Shared pytest set-up: the repository root on sys.path, and YADE's module path."""
import os
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
YADE_PY = "/usr/lib/x86_64-linux-gnu/yade-double/py"
for p in (ROOT, YADE_PY):
    if p not in sys.path:
        sys.path.insert(0, p)


_STAGE_MARKS = ("analysis", "physics", "integration")


def pytest_collection_modifyitems(config, items):
    """Mark each test by its folder (tests/analysis, tests/physics, tests/integration): ``pytest -m analysis``."""
    import pytest
    for item in items:
        parts = item.path.parts
        for mark in _STAGE_MARKS:
            if mark in parts:
                item.add_marker(getattr(pytest.mark, mark))
