"""A real one-node SLURM cluster on this machine, for the cluster tests (and by hand).

Brings up ``munged``, ``slurmctld`` and ``slurmd`` (Debian ``slurm-wlm`` 22.05 + ``munge``)
with their key, configuration, state, spool, logs and sockets in one temporary folder, one node
= this host with the CPUs and memory ``slurmd -C`` reports, and stops exactly the daemons it
started (by their process ids). Needs root (slurmd starts job steps as the submitting user).

Two facts of the real stack shape it:

* the Snakemake jobstep plugin removes every ``SLURM_*`` variable (``SLURM_CONF`` too) before it
  runs a job, so an ``srun`` inside a job only finds the configuration at the default path
  ``/etc/slurm/slurm.conf``: the cluster writes its file there when none exists and removes it
  on stop (a machine with its own ``/etc/slurm/slurm.conf`` is not touched: start() refuses);
* ``MpiDefault`` is a parameter: ``pmi2`` (what the mpich wheel needs) or ``none`` (SLURM's
  default, under which ``srun -n 2`` starts two serial copies).

Without accounting (no slurmdbd) job records come from the job-completion log
(``JobCompType=jobcomp/filetxt``) and the slurmctld log; Snakemake must query states with
``squeue`` (``--slurm-status-command squeue``).

By hand::

    python tests/cluster/onenode.py up /tmp/slurm1      # prints the SLURM_CONF to export
    python tests/cluster/onenode.py down /tmp/slurm1
"""

from __future__ import annotations

import contextlib
import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

DAEMONS = ("munged", "slurmctld", "slurmd")
ETC_CONF = Path("/etc/slurm/slurm.conf")
MARK = "# written by segflow tests/cluster/onenode.py"


class ClusterUnavailable(RuntimeError):
    """SLURM or munge is not installed here, or this machine cannot host the test cluster."""


def missing_tools() -> list[str]:
    """Programs the cluster needs that are not on PATH."""
    need = (*DAEMONS, "sbatch", "squeue", "srun", "scontrol", "sinfo")
    return [t for t in need if shutil.which(t) is None]


def unavailable_reason() -> str | None:
    """Why a one-node cluster cannot run here (for a pytest skip), or None."""
    missing = missing_tools()
    if missing:
        return ("SLURM/munge not installed (missing " + ", ".join(missing)
                + "; apt-get install slurm-wlm munge)")
    if os.geteuid() != 0:
        return "the one-node SLURM cluster needs root (slurmd starts steps as the job's user)"
    if ETC_CONF.exists() and MARK not in ETC_CONF.read_text(errors="replace"):
        return f"{ETC_CONF} belongs to a real SLURM installation; not touching it"
    return None


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def node_resources() -> tuple[int, int]:
    """(CPUs, RealMemory MB) of this host as ``slurmd -C`` reports them."""
    out = subprocess.run(["slurmd", "-C"], capture_output=True, text=True, timeout=30,
                         check=True).stdout
    cpus = int(re.search(r"CPUs=(\d+)", out).group(1))
    mem = int(re.search(r"RealMemory=(\d+)", out).group(1))
    return cpus, mem


class OneNodeSlurm:
    """``with OneNodeSlurm(folder, mpi_default="pmi2") as c:`` -> a running cluster.

    ``c.env`` is the environment for client commands (``SLURM_CONF``); ``c.records()`` the
    job-completion records (one dict per finished job); ``c.stop()`` stops the daemons.
    """

    def __init__(self, root: str | Path, mpi_default: str = "pmi2",
                 partition: str = "compute") -> None:
        if mpi_default not in ("pmi2", "none"):
            raise ValueError(f"mpi_default = {mpi_default!r}: allowed pmi2, none")
        self.root = Path(root).resolve()
        self.mpi_default = mpi_default
        self.partition = partition
        self.host = socket.gethostname().split(".")[0]
        self.procs: dict[str, subprocess.Popen[bytes]] = {}
        self.wrote_etc = False
        self.conf = self.root / "slurm.conf"
        self.munge_socket = self.root / "munge" / "munge.socket.2"
        self.jobcomp = self.root / "jobcomp.txt"
        self.env = dict(os.environ, SLURM_CONF=str(self.conf))

    # ------------------------------------------------------------------ set-up
    def _write_munge(self) -> list[str]:
        d = self.root / "munge"
        d.mkdir(parents=True, exist_ok=True)
        os.chmod(d, 0o700)
        key = d / "munge.key"
        key.write_bytes(os.urandom(1024))
        os.chmod(key, 0o400)
        return ["munged", "--foreground", "--force", f"--socket={self.munge_socket}",
                f"--key-file={key}", f"--pid-file={d / 'munged.pid'}",
                f"--log-file={d / 'munged.log'}", f"--seed-file={d / 'munged.seed'}"]

    def _write_conf(self) -> str:
        cpus, mem = node_resources()
        for sub in ("state", "spool"):
            (self.root / sub).mkdir(parents=True, exist_ok=True)
        r = self.root
        text = f"""{MARK}
ClusterName=segflowtest
SlurmctldHost={self.host}
SlurmctldPort={_free_port()}
SlurmdPort={_free_port()}
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
AuthInfo=socket={self.munge_socket}
CredType=cred/munge
StateSaveLocation={r / 'state'}
SlurmdSpoolDir={r / 'spool'}
SlurmctldPidFile={r / 'slurmctld.pid'}
SlurmdPidFile={r / 'slurmd.pid'}
SlurmctldLogFile={r / 'slurmctld.log'}
SlurmdLogFile={r / 'slurmd.log'}
SlurmctldDebug=info
SlurmdDebug=info
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
MpiDefault={self.mpi_default}
ReturnToService=2
SchedulerType=sched/backfill
SchedulerParameters=sched_interval=2
MinJobAge=300
KillWait=5
OverTimeLimit=0
InactiveLimit=0
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/filetxt
JobCompLoc={self.jobcomp}
JobAcctGatherType=jobacct_gather/none
NodeName={self.host} CPUs={cpus} RealMemory={mem} State=UNKNOWN
PartitionName={self.partition} Nodes={self.host} Default=YES MaxTime=INFINITE State=UP
"""
        self.conf.write_text(text)
        return text

    def start(self, timeout: float = 60.0) -> OneNodeSlurm:
        reason = unavailable_reason()
        if reason:
            raise ClusterUnavailable(reason)
        self.root.mkdir(parents=True, exist_ok=True)
        munged = self._write_munge()
        text = self._write_conf()
        try:
            if not ETC_CONF.exists():
                ETC_CONF.parent.mkdir(parents=True, exist_ok=True)
                ETC_CONF.write_text(text)
                self.wrote_etc = True
            elif MARK in ETC_CONF.read_text(errors="replace"):  # a stale one of ours
                ETC_CONF.write_text(text)
                self.wrote_etc = True
            log = open(self.root / "daemons.out", "ab")  # noqa: SIM115 - kept for the daemons
            self.procs["munged"] = subprocess.Popen(munged, stdout=log, stderr=log)
            self._wait(lambda: self.munge_socket.exists(), timeout, "munged socket")
            self.procs["slurmctld"] = subprocess.Popen(
                ["slurmctld", "-D", "-i", "-f", str(self.conf)], stdout=log, stderr=log,
                env=self.env)
            self._wait(lambda: self._ok(["scontrol", "ping"], "UP"), timeout, "slurmctld")
            self.procs["slurmd"] = subprocess.Popen(
                ["slurmd", "-D", "-f", str(self.conf)], stdout=log, stderr=log, env=self.env)
            self._wait(lambda: self._ok(["sinfo", "-h", "-o", "%T"], "idle"), timeout,
                       "the node to become idle")
        except BaseException:
            self.stop()
            raise
        return self

    def _ok(self, cmd: list[str], needle: str) -> bool:
        out = subprocess.run(cmd, capture_output=True, text=True, env=self.env, timeout=30,
                             check=False)
        return needle in out.stdout

    def _wait(self, cond, timeout: float, what: str) -> None:
        t0 = time.monotonic()
        while time.monotonic() - t0 < timeout:
            for name, p in self.procs.items():
                if p.poll() is not None:
                    raise ClusterUnavailable(f"{name} exited with {p.returncode}:\n"
                                             + self.log_tail())
            if cond():
                return
            time.sleep(0.5)
        raise ClusterUnavailable(f"timed out after {timeout:.0f} s waiting for {what}:\n"
                                 + self.log_tail())

    # ------------------------------------------------------------------ use
    def log_tail(self, n: int = 15) -> str:
        out = []
        for name in ("daemons.out", "slurmctld.log", "slurmd.log", "munge/munged.log"):
            p = self.root / name
            if p.exists():
                out.append(f"--- {name}\n"
                           + "\n".join(p.read_text(errors="replace").splitlines()[-n:]))
        return "\n".join(out)

    def records(self) -> list[dict[str, str]]:
        """Finished jobs from the job-completion log: JobId, JobName, JobState, NodeCnt,
        ProcCnt (allocated CPUs), TimeLimit, ... one dict per job."""
        if not self.jobcomp.exists():
            return []
        recs = []
        for line in self.jobcomp.read_text(errors="replace").splitlines():
            recs.append(dict(re.findall(r"(\w+)=(\S*)", line)))
        return recs

    def controller_log(self) -> str:
        p = self.root / "slurmctld.log"
        return p.read_text(errors="replace") if p.exists() else ""

    # ------------------------------------------------------------------ tear-down
    def stop(self) -> None:
        """Cancel what is left, stop the daemons this object started, remove its /etc file."""
        if "slurmctld" in self.procs and self.procs["slurmctld"].poll() is None:
            with contextlib.suppress(Exception):
                subprocess.run(["scancel", "--full", "-u", "root"], env=self.env,
                               timeout=20, check=False, capture_output=True)
                # let slurmd end the cancelled steps before it stops (else they are orphaned)
                t0 = time.monotonic()
                while time.monotonic() - t0 < 30 and subprocess.run(
                        ["squeue", "-h"], env=self.env, capture_output=True, text=True,
                        timeout=20, check=False).stdout.strip():
                    time.sleep(1)
        for name in reversed(DAEMONS):  # slurmd, slurmctld, munged
            p = self.procs.pop(name, None)
            if p is None or p.poll() is not None:
                continue
            p.send_signal(signal.SIGTERM)
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait(timeout=10)
        if self.wrote_etc and ETC_CONF.exists() and MARK in ETC_CONF.read_text(errors="replace"):
            ETC_CONF.unlink()
            self.wrote_etc = False

    def __enter__(self) -> OneNodeSlurm:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()


def _main(argv: list[str]) -> int:  # pragma: no cover - manual use
    if len(argv) < 3 or argv[1] not in ("up", "down"):
        print(__doc__)
        return 2
    root = Path(argv[2])
    if argv[1] == "up":
        c = OneNodeSlurm(root, mpi_default=argv[3] if len(argv) > 3 else "pmi2").start()
        pids = {n: p.pid for n, p in c.procs.items()}
        (root / "pids").write_text(" ".join(f"{n}={pid}" for n, pid in pids.items()))
        print(f"export SLURM_CONF={c.conf}   # daemons: {pids}")
        os._exit(0)  # leave the daemons running
    pids = dict(kv.split("=") for kv in (root / "pids").read_text().split())
    env = dict(os.environ, SLURM_CONF=str(root / "slurm.conf"))
    subprocess.run(["scancel", "--full", "-u", "root"], env=env, timeout=20, check=False)
    time.sleep(5)
    for name in reversed(DAEMONS):
        if name in pids:
            with contextlib.suppress(ProcessLookupError):
                os.kill(int(pids[name]), signal.SIGTERM)
    time.sleep(2)
    if ETC_CONF.exists() and MARK in ETC_CONF.read_text(errors="replace"):
        ETC_CONF.unlink()
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(_main(sys.argv))
