"""Shared pytest set-up: each test is marked by its folder (paths: pyproject.toml)."""
import pytest

_STAGE_MARKS = ("analysis", "physics", "integration")


def pytest_collection_modifyitems(config, items):
    """Mark each test by its folder (tests/analysis, tests/physics, tests/integration): ``pytest -m analysis``."""
    for item in items:
        parts = item.path.parts
        for mark in _STAGE_MARKS:
            if mark in parts:
                item.add_marker(getattr(pytest.mark, mark))
