"""analysis.stats.intervals: run ids as ranges (the report's 'missing: 3-10' and sbatch's --array=2-4,7)."""
from analysis.stats.intervals import contiguous_ranges, run_ranges
from analysis.runs.slurm.commands import array_spec


def test_ranges_merge_consecutive_ids_sort_and_drop_duplicates():
    assert contiguous_ranges([10, 2, 3, 4, 7, 9, 3]) == ["2-4", "7", "9-10"]
    assert contiguous_ranges([]) == []
    assert contiguous_ranges([5]) == ["5"]


def test_report_and_sbatch_spellings():
    assert run_ranges([3, 4, 5, 6, 7, 8, 9, 10, 13, 14]) == "3-10, 13-14"
    assert run_ranges([7, 2, 3, 4, 9, 10]) == "2-4, 7, 9-10" and run_ranges([]) == "none"
    assert array_spec([2, 3, 4, 7, 9, 10]) == "2-4,7,9-10"
