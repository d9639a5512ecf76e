"""The drivers' process helpers (analysis/study/processes.py) on real processes: a lock is held by one holder at a
time, and signal_each reaches every live process and skips one that has already exited."""
import signal
import subprocess
import sys

from analysis.study import processes


def test_a_lock_has_one_holder_until_it_is_released(tmp_path):
    path = str(tmp_path / "run.lock")
    fd = processes.try_lock(path)
    assert fd is not None
    other = subprocess.run([sys.executable, "-c", f"from analysis.study import processes as p; "
                            f"print(p.try_lock({path!r}) is None)"], capture_output=True, text=True, timeout=60)
    assert other.stdout.strip() == "True", other.stderr
    processes.unlock(fd)
    again = processes.try_lock(path)
    assert again is not None
    processes.unlock(again)


def test_signal_each_reaches_the_live_and_skips_the_exited():
    gone = subprocess.Popen([sys.executable, "-c", "pass"])
    gone.wait(timeout=60)
    live = [subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"]) for _ in range(2)]
    processes.signal_each([gone.pid, *(p.pid for p in live)], signal.SIGTERM)
    assert [p.wait(timeout=30) for p in live] == [-signal.SIGTERM, -signal.SIGTERM]
