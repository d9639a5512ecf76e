"""The suite's hand-out order (tests/conftest.py): every file LONG_FIRST names exists, once, so a renamed long file
cannot drop silently to the end of the hand-out; the collected order puts those files first, longest first."""
from pathlib import Path

from tests import conftest

TESTS = Path(__file__).resolve().parents[1]


def test_every_long_file_named_exists_once():
    names = [p.name for p in TESTS.rglob("test_*.py")]
    assert len(set(conftest.LONG_FIRST)) == len(conftest.LONG_FIRST)
    assert [n for n in conftest.LONG_FIRST if names.count(n) != 1] == []


class _Item:
    def __init__(self, path):
        self.path = Path(path)
        self.marks = []

    def add_marker(self, mark):
        self.marks.append(mark.name)


def test_collection_puts_the_long_files_first_in_their_order_and_keeps_the_rest():
    paths = ("tests/analysis/model/test_packing.py", "tests/analysis/report/test_document.py",
             "tests/analysis/model/test_packing.py", "tests/integration/test_slurm.py",
             "tests/physics/test_scene.py", "tests/analysis/report/test_document.py")
    items = [_Item(p) for p in paths]
    first_packing, second_packing = items[0], items[2]
    conftest.pytest_collection_modifyitems(None, items)
    assert [str(it.path) for it in items] == [
        "tests/integration/test_slurm.py", "tests/analysis/report/test_document.py",
        "tests/analysis/report/test_document.py", "tests/analysis/model/test_packing.py",
        "tests/analysis/model/test_packing.py", "tests/physics/test_scene.py"]
    assert items[3] is first_packing and items[4] is second_packing        # a file's own tests keep their order
    assert items[0].marks == ["integration"] and items[3].marks == ["analysis"] and items[5].marks == ["physics"]
