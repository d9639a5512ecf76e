"""Locks and child-process ties of the drivers (Linux): the YADE drum's and the LIGGGHTS driver's per-run
lock, the batch runner's pipeline lock, and how a started process dies with, and yields to, its starter.

A lock is an exclusive, non-blocking ``flock`` on a file; the kernel releases it however the process ends
(analysis.runs.batch_runner.run_lock_held reads it from /proc/locks without taking it).
"""
from __future__ import annotations

import ctypes
import fcntl
import os

PR_SET_PDEATHSIG = 1


def try_lock(path: str) -> int | None:
    """Take the exclusive flock on ``path`` (created if missing): its descriptor, or None when another process
    holds it. The lock lasts until :func:`unlock` or the process ends."""
    fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        os.close(fd)
        return None
    return fd


def unlock(fd: int) -> None:
    """Release a lock of :func:`try_lock` and close its descriptor."""
    fcntl.flock(fd, fcntl.LOCK_UN)
    os.close(fd)


def die_with_parent(sig: int) -> None:
    """Ask Linux to send ``sig`` to this process when its parent dies (prctl PR_SET_PDEATHSIG; 0 clears it).
    In a child before exec it survives the exec, so a started program never outlives an interrupted starter."""
    try:
        ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, int(sig), 0, 0, 0)
    except (OSError, AttributeError):
        pass


def nice_autogroup(pid: int, nice: int) -> None:
    """With the kernel's autogroup scheduling (``/proc/sys/kernel/sched_autogroup_enabled`` = 1), ``nice`` only
    orders processes within one session: a process in its own session gets a whole session's share of the CPU
    whatever its nice level. Giving the session's autogroup of ``pid`` the same nice level makes it take only
    what the other sessions leave."""
    try:
        with open(f"/proc/{pid}/autogroup", "w", encoding="ascii") as f:
            f.write(str(int(nice)))
    except OSError:
        pass


def signal_each(pids, sig: int) -> None:
    """Send ``sig`` to each of ``pids``; one that has already exited is skipped."""
    for pid in pids:
        try:
            os.kill(pid, sig)
        except ProcessLookupError:
            pass
