"""A private single-node SLURM (munged + slurmctld + slurmd) in a temporary folder, for the tests.

Everything lives in one folder: a generated munge key (1024 random bytes, mode 0400), munged's
socket, pid, log and seed files, a minimal slurm.conf (this host, NodeAddr 127.0.0.1, this machine's
CPUs and memory, one default partition, free TCP ports, no cgroups, no accounting), the state and
spool folders and the daemons' logs. The daemons run in the foreground as children of the test
process (``-F`` / ``-D``), so they are stopped by pid. Client commands reach this cluster only
through ``SLURM_CONF`` in :meth:`SlurmCluster.env`.

    c = SlurmCluster(Path(tempfile.mkdtemp(prefix="slurm-")))
    c.start()            # raises SlurmUnavailable(reason) when SLURM cannot start here
    ...                  # subprocess.run(["sbatch", ...], env=c.env())
    left = c.stop()      # pids of this cluster's processes still alive afterwards (should be [])
"""
from __future__ import annotations

import os
import pwd
import shutil
import signal
import socket
import subprocess
from pathlib import Path

from analysis.study.processes import signal_each
from conftest import cmdline, wait_for

DAEMONS = ("munged", "slurmctld", "slurmd")
CLIENTS = ("sbatch", "squeue", "sinfo", "scontrol", "scancel")


class SlurmUnavailable(RuntimeError):
    """SLURM cannot start on this machine; the message says why (from the daemon logs)."""


def free_port() -> int:
    """A TCP port nothing listens on right now (the kernel's pick)."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def real_memory_mb() -> int:
    """MemTotal from /proc/meminfo in MiB, less 5 % (slurmd refuses a node claiming more than it has)."""
    with open("/proc/meminfo", encoding="ascii") as f:
        for line in f:
            if line.startswith("MemTotal:"):
                return int(int(line.split()[1]) / 1024 * 0.95)
    raise SlurmUnavailable("no MemTotal in /proc/meminfo")


def _tail(path: Path, n: int = 6) -> str:
    try:
        lines = [ln for ln in path.read_text(errors="replace").splitlines() if ln.strip()]
    except OSError:
        return f"({path.name}: no log)"
    return " | ".join(lines[-n:])


def _environ_has(pid: int, needle: bytes) -> bool:
    try:
        with open(f"/proc/{pid}/environ", "rb") as f:
            return needle in f.read().split(b"\0")
    except OSError:
        return False


def _environ_key(pid: int, key: bytes) -> bool:
    try:
        with open(f"/proc/{pid}/environ", "rb") as f:
            return any(v.startswith(key + b"=") for v in f.read().split(b"\0"))
    except OSError:
        return False


def _alive(pid: int) -> bool:
    """True unless ``pid`` is gone or a zombie."""
    try:
        with open(f"/proc/{pid}/stat", encoding="utf-8", errors="replace") as f:
            return f.read().rsplit(")", 1)[1].split()[0] != "Z"
    except (OSError, IndexError):
        return False


class SlurmCluster:
    """One-node SLURM whose every file is under ``base``."""

    def __init__(self, base: Path, partition: str = "ccdtest"):
        self.base = Path(base)
        self.host = socket.gethostname().split(".")[0]
        self.partition = partition
        self.conf = self.base / "slurm.conf"
        self.procs: dict[str, subprocess.Popen] = {}
        self.cpus = os.cpu_count() or 1
        self.user = pwd.getpwuid(os.getuid()).pw_name     # root here; another user runs its own jobs only

    # ------------------------------------------------------------------ set-up
    def env(self) -> dict:
        """Environment for client commands (sbatch, squeue, ...) of this cluster."""
        e = dict(os.environ)
        e["SLURM_CONF"] = str(self.conf)
        for k in [k for k in e if k.startswith(("SBATCH_", "SLURM_")) and k != "SLURM_CONF"]:
            del e[k]                       # a caller's SBATCH_PARTITION etc. would point elsewhere
        return e

    def write_files(self) -> None:
        b = self.base
        b.chmod(0o755)                     # munged wants its socket's folders searchable by all
        for d in ("state", "spool", "log"):
            (b / d).mkdir(parents=True, exist_ok=True)
        key = b / "munge.key"
        subprocess.run(["dd", "if=/dev/urandom", f"of={key}", "bs=1024", "count=1", "status=none"], check=True)
        key.chmod(0o400)
        (b / "plugstack.conf").write_text("")
        self.ctl_port, self.slurmd_port = free_port(), free_port()
        while self.slurmd_port == self.ctl_port:
            self.slurmd_port = free_port()
        self.conf.write_text(f"""# private single-node SLURM of the tests (tests/integration/slurm_cluster.py)
ClusterName=ccdtest
SlurmctldHost={self.host}(127.0.0.1)
SlurmUser={self.user}
SlurmdUser={self.user}
SlurmctldPort={self.ctl_port}
SlurmdPort={self.slurmd_port}
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket={b}/munge.socket
StateSaveLocation={b}/state
SlurmdSpoolDir={b}/spool
SlurmctldPidFile={b}/slurmctld.pid
SlurmdPidFile={b}/slurmd.pid
SlurmctldLogFile={b}/log/slurmctld.log
SlurmdLogFile={b}/log/slurmd.log
SlurmctldDebug=info
SlurmdDebug=info
PlugStackConfig={b}/plugstack.conf
MailProg=/bin/true
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
SchedulerType=sched/backfill
MpiDefault=none
ReturnToService=2
SlurmctldTimeout=10
SlurmdTimeout=10
MessageTimeout=10
KillWait=2
MinJobAge=600
InactiveLimit=0
Waittime=0
NodeName={self.host} NodeAddr=127.0.0.1 CPUs={self.cpus} RealMemory={real_memory_mb()} State=UNKNOWN
PartitionName={self.partition} Nodes={self.host} Default=YES MaxTime=INFINITE State=UP
""")

    def _spawn(self, name: str, cmd: list[str]) -> None:
        log = open(self.base / "log" / f"{name}.stderr", "w")
        self.procs[name] = subprocess.Popen(cmd, env=self.env(), stdin=subprocess.DEVNULL, stdout=log,
                                            stderr=subprocess.STDOUT, cwd=self.base, start_new_session=True)
        log.close()

    def _why(self) -> str:
        logs = self.base / "log"
        parts = [f"{n}: {_tail(logs / f'{n}.stderr')}" for n in DAEMONS]
        parts += [f"{n}.log: {_tail(logs / f'{n}.log')}" for n in ("slurmctld", "slurmd")]
        return "; ".join(parts)

    def start(self, timeout: float = 60.0) -> None:
        """Start munged, slurmctld, slurmd; return once ``sinfo`` shows the node idle."""
        missing = [p for p in DAEMONS + CLIENTS if shutil.which(p) is None
                   and not os.path.exists(f"/usr/sbin/{p}")]
        if missing:
            raise SlurmUnavailable(f"not installed: {', '.join(missing)} (apt-get install slurm-wlm munge)")
        self.write_files()
        b = self.base
        sbin = lambda p: shutil.which(p) or f"/usr/sbin/{p}"  # noqa: E731
        self._spawn("munged", [sbin("munged"), "-F", "--force", f"--socket={b}/munge.socket",
                               f"--key-file={b}/munge.key", f"--pid-file={b}/munged.pid",
                               f"--log-file={b}/log/munged.log", f"--seed-file={b}/munged.seed"])
        if not self._wait(lambda: (b / "munge.socket").exists(), 10):
            self.stop()
            raise SlurmUnavailable(f"munged did not start: {self._why()}")
        self._spawn("slurmctld", [sbin("slurmctld"), "-D", "-i", "-f", str(self.conf)])
        self._spawn("slurmd", [sbin("slurmd"), "-D", "-f", str(self.conf), "-N", self.host])
        try:
            if not self._wait(self.node_idle, timeout, step=0.5):
                raise SlurmUnavailable(f"the SLURM node did not become idle in {timeout:.0f} s: {self._why()}")
        except BaseException:
            self.stop()
            raise

    _wait = staticmethod(wait_for)

    def node_idle(self) -> bool:
        for name, p in self.procs.items():
            if p.poll() is not None:
                raise SlurmUnavailable(f"{name} exited with status {p.returncode}: {self._why()}")
        r = subprocess.run(["sinfo", "-h", "-N", "-o", "%N %t"], env=self.env(), capture_output=True,
                           text=True, timeout=20)
        return r.returncode == 0 and f"{self.host} idle" in r.stdout

    # ------------------------------------------------------------------ jobs
    def run(self, *cmd: str, timeout: float = 30) -> subprocess.CompletedProcess:
        """A client command (``squeue``, ``scancel``, ...) against this cluster."""
        return subprocess.run(list(cmd), env=self.env(), capture_output=True, text=True, timeout=timeout)

    def jobs(self) -> list[str]:
        """squeue lines 'JOBID STATE NAME' of every job still known as pending or running."""
        r = self.run("squeue", "-h", "-r", "-o", "%i %T %j")
        return [ln for ln in r.stdout.splitlines() if ln.strip()]

    # ------------------------------------------------------------------ tear-down
    def processes(self) -> list[int]:
        """Live processes of this cluster: its daemons, its slurmstepd (fds in our spool folder) and job
        processes (SLURM_JOB_ID set by slurmstepd, and our SLURM_CONF). A client command a user ran with
        this SLURM_CONF is not one of them."""
        needle = f"SLURM_CONF={self.conf}".encode()
        out = []
        for d in os.listdir("/proc"):
            if not d.isdigit() or int(d) == os.getpid() or not _alive(int(d)):
                continue
            pid = int(d)
            if pid in [p.pid for p in self.procs.values()] or \
                    (_environ_has(pid, needle) and _environ_key(pid, b"SLURM_JOB_ID")) or \
                    (cmdline(pid).startswith("slurmstepd") and str(self.base) in self._fds(pid)):
                out.append(pid)
        return out

    @staticmethod
    def _fds(pid: int) -> str:
        try:
            return " ".join(os.readlink(f"/proc/{pid}/fd/{fd}") for fd in os.listdir(f"/proc/{pid}/fd"))
        except OSError:
            return ""

    def stop(self) -> list[int]:
        """Cancel every job, stop slurmd, slurmctld, munged (TERM, then KILL), then any slurmstepd or job
        process left; return the pids still alive after all that (empty when clean)."""
        if "slurmctld" in self.procs and self.procs["slurmctld"].poll() is None:
            self.run("scancel", "--full", "-u", str(os.getuid()))
            self._wait(lambda: not self.jobs(), 20, step=0.5)
        for name in ("slurmd", "slurmctld", "munged"):
            p = self.procs.get(name)
            if p is None or p.poll() is not None:
                continue
            p.send_signal(signal.SIGTERM)
            try:
                p.wait(timeout=15)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait(timeout=5)
        left = self.processes()
        for sig in (signal.SIGTERM, signal.SIGKILL):
            signal_each(left, sig)
            self._wait(lambda: not self.processes(), 5)
            left = self.processes()
            if not left:
                break
        return left
