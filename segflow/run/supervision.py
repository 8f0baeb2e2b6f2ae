"""Supervision of the engine processes a run starts: signals, parent death, stopping.

Every process the driver starts (the engine of a segment, the checkpoint verifier) is started
by :func:`start_supervised`: in its own process group, so that a stop reaches its MPI ranks
too, and with the parent-death signal set (``prctl(PR_SET_PDEATHSIG)``), so that it dies with
the driver even when the driver is killed without a chance to forward anything (SIGKILL).
While a run is active, :class:`Signals` records SIGTERM, SIGINT and SIGHUP and forwards them
to the group of the process running at that moment.
"""

from __future__ import annotations

import contextlib
import ctypes
import os
import signal
import subprocess
import threading
from pathlib import Path
from typing import Any

from segflow.lock import stop_group

FORWARDED = (signal.SIGTERM, signal.SIGINT, signal.SIGHUP)

#: ``prctl`` option number of ``PR_SET_PDEATHSIG`` (linux/prctl.h)
_PR_SET_PDEATHSIG = 1


class Stop(Exception):
    """A forwarded signal arrived: the loop unwinds, stopping what it started."""

    def __init__(self, signum: int) -> None:
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


class Signals:
    """While active, SIGTERM/SIGINT/SIGHUP are recorded and forwarded to ``pgid``'s group."""

    def __init__(self) -> None:
        self.received: int | None = None
        self.pgid: int | None = None
        self._old: dict[int, Any] = {}

    def __enter__(self) -> Signals:
        if threading.current_thread() is threading.main_thread():
            for sig in FORWARDED:
                self._old[sig] = signal.signal(sig, self._handle)
        return self

    def _handle(self, signum: int, frame: Any) -> None:
        if self.received is None:
            self.received = signum
        if self.pgid is not None:
            with contextlib.suppress(ProcessLookupError, PermissionError):
                os.killpg(self.pgid, signum)

    def check(self) -> None:
        """Raise :class:`Stop` once a signal was received."""
        if self.received is not None:
            raise Stop(self.received)

    def __exit__(self, *exc: Any) -> None:
        for sig, old in self._old.items():
            signal.signal(sig, old)


def _die_with_parent() -> None:  # pragma: no cover - runs in the child between fork and exec
    """The child gets SIGTERM when the driver dies without forwarding (e.g. SIGKILL)."""
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(_PR_SET_PDEATHSIG, signal.SIGTERM)
    except (OSError, AttributeError):
        pass


def start_supervised(cmd: list[str], cwd: Path, env: dict[str, str], **popen: Any
                     ) -> subprocess.Popen[Any]:
    """Start ``cmd`` in its own process group, dying with its parent (see module doc)."""
    return subprocess.Popen(cmd, cwd=cwd, env=env, start_new_session=True,
                            preexec_fn=_die_with_parent, **popen)


def stop_process(proc: subprocess.Popen[Any], grace: float) -> None:
    """SIGTERM to the process's group, SIGKILL after ``grace`` s, then reap it."""
    stop_group(proc.pid, signal.SIGTERM, grace)
    with contextlib.suppress(subprocess.TimeoutExpired):
        proc.wait(timeout=5.0)


__all__ = ["FORWARDED", "Signals", "Stop", "start_supervised", "stop_process"]
