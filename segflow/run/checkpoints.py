"""Restart checkpoints of a partial run: checksums while the engine writes them, and a
bounded check, in a separate supervised process, of each one before a resume uses it."""

from __future__ import annotations

import contextlib
import hashlib
import json
import re
import subprocess
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from segflow.engines import ENGINES
from segflow.engines.base import VERIFY_SCRIPT
from segflow.h5io import write_text_atomic
from segflow.run.supervision import start_supervised, stop_process

CHECKPOINTS = ("restart.a", "restart.b")
SUMS = "checkpoints.json"

#: The verifier's time limit is ``VERIFY_BASE_S + VERIFY_S_PER_MB * size``. Measured with
#: the wheel's LAMMPS (22 Jul 2025) on a 2-core machine at load 5: a 73 kB restart reads in
#: 0.21-0.25 s (start-up), an 8.8 MB restart of 50,000 grains in 0.25-0.29 s, i.e. about
#: 0.006 s per MB beyond the start-up. The limits leave a margin of 20 on the start-up and
#: about 80 on the reading rate, for a loaded machine or a slow file system; a garbled file
#: of a few MB (``read_restart`` can loop forever on one) is refused in 5-7 s.
VERIFY_BASE_S = 5.0
VERIFY_S_PER_MB = 0.5


def verify_timeout(path: Path) -> float:
    """The time allowed to read the restart file at ``path`` (see :data:`VERIFY_BASE_S`)."""
    try:
        size = Path(path).stat().st_size
    except OSError:
        size = 0
    return VERIFY_BASE_S + VERIFY_S_PER_MB * size / 1e6


def verify_checkpoint(path: Path, timeout: float | None = None, engine: Any = None,
                      check: Callable[[], None] | None = None) -> tuple[int | None, str]:
    """Read a restart file in a separate engine process; ``(step, "")`` or ``(None, reason)``.

    A garbled file can make ``read_restart`` loop forever, so the reader is stopped after
    ``timeout`` s (default :func:`verify_timeout` of the file's size). It runs supervised like
    the engine (:func:`segflow.run.supervision.start_supervised`): it dies with the driver.
    ``check`` is called every 0.05 s while it reads (the driver's signal check); whatever it
    raises stops the reader first. ``engine``: the engine module (default: the first of
    :data:`segflow.engines.ENGINES` whose scripts write checkpoints).
    """
    if engine is None:
        engine = next(mod for mod in ENGINES.values() if mod.CHECKPOINTS)
    if not path.is_file() or path.stat().st_size == 0:
        return None, "missing or empty"
    limit = verify_timeout(path) if timeout is None else timeout
    # the output goes to an unnamed file, not a pipe: a reader printing more than a pipe
    # holds would block on it and look like a hang
    with tempfile.TemporaryFile() as out:
        try:
            proc = start_supervised(engine.verify_command(path.name), path.parent,
                                    engine.env(), stdin=subprocess.PIPE, stdout=out,
                                    stderr=subprocess.STDOUT)
        except OSError as exc:
            return None, f"could not start {engine.LABEL}: {exc}"
        assert proc.stdin is not None
        try:
            with contextlib.suppress(BrokenPipeError):
                proc.stdin.write(VERIFY_SCRIPT.encode())
                proc.stdin.close()
            deadline = time.monotonic() + limit
            while proc.poll() is None:
                if check is not None:
                    check()
                if time.monotonic() > deadline:
                    stop_process(proc, grace=1.0)
                    return None, (f"reading it did not finish within {limit:.3g} s "
                                  "(garbled file)")
                time.sleep(0.05)
        except BaseException:
            stop_process(proc, grace=1.0)
            raise
        out.seek(0)
        text = out.read().decode(errors="replace")
    m = re.search(r"^SEGFLOW_STEP (\d+)\s*$", text, re.M)
    if proc.returncode != 0 or m is None:
        err = [ln for ln in text.splitlines() if "ERROR" in ln]
        return None, (err[-1].strip() if err else f"{engine.LABEL} exit code {proc.returncode}")
    return int(m.group(1)), ""


def restart_step(path: Path, timeout: float | None = None) -> int | None:
    """The timestep stored in a LAMMPS restart file, or None if it cannot be read in time."""
    return verify_checkpoint(Path(path), timeout)[0]


def _sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def _stat(path: Path) -> tuple[int, int] | None:
    try:
        st = path.stat()
    except OSError:
        return None
    return st.st_size, st.st_mtime_ns


class CheckpointSums:
    """SHA-256 of each checkpoint once the engine has finished writing it (``checkpoints.json``).

    The engine alternates ``restart.a`` and ``restart.b``, so a checkpoint is complete once the
    other one was written after it (and both are when the engine exited cleanly). A checksum
    is only recorded if the file did not change while it was hashed. At resume, a checkpoint
    whose size and modification time still match its record must also match its checksum:
    corruption on disk that ``read_restart`` would accept silently (garbled atom data) is
    caught.
    """

    def __init__(self, work: Path) -> None:
        self.work = work
        self.path = work / SUMS
        try:
            self.sums: dict[str, Any] = json.loads(self.path.read_text())
        except (OSError, ValueError):
            self.sums = {}
        if not isinstance(self.sums, dict):  # a damaged record holds no checksum
            self.sums = {}

    def poll(self, finished: bool = False) -> None:
        stats = {n: _stat(self.work / n) for n in CHECKPOINTS}
        changed = False
        for n, other in (CHECKPOINTS, CHECKPOINTS[::-1]):
            st, st_other = stats[n], stats[other]
            if st is None or (not finished and (st_other is None or st_other[1] <= st[1])):
                continue
            rec = self.sums.get(n)
            if isinstance(rec, dict) and (rec.get("size"), rec.get("mtime_ns")) == st:
                continue
            digest = _sha256(self.work / n)
            if _stat(self.work / n) != st:
                continue  # rewritten while hashed: try again at the next poll
            self.sums[n] = {"size": st[0], "mtime_ns": st[1], "sha256": digest}
            changed = True
        if changed:
            write_text_atomic(self.path, json.dumps(self.sums, indent=2, sort_keys=True))

    def check(self, name: str) -> str:
        """'' if ``name`` matches its record (or has none that applies), else the reason."""
        rec = self.sums.get(name)
        st = _stat(self.work / name)
        if not isinstance(rec, dict) or st is None \
                or (rec.get("size"), rec.get("mtime_ns")) != st:
            return ""
        if _sha256(self.work / name) != rec.get("sha256"):
            return "its SHA-256 differs from the one recorded when it was written (corrupted)"
        return ""


def latest_checkpoint(work: Path, timeout: float | None = None,
                      notice: Callable[[str], None] | None = None,
                      max_step: int | None = None, engine: Any = None,
                      check: Callable[[], None] | None = None) -> tuple[str, int] | None:
    """The newest readable checkpoint (``restart.a`` / ``restart.b``) of a partial run.

    Each is checked against the checksum recorded when it was written (:class:`CheckpointSums`)
    and read in its own supervised process (:func:`verify_checkpoint`, ``timeout`` s or the
    size-scaled default); a bad one is skipped with a notice and the other one used.
    """
    found = []
    sums = CheckpointSums(work)
    for name in CHECKPOINTS:
        p = work / name
        if not p.exists():
            continue
        why = sums.check(name)
        step, why = (None, why) if why else verify_checkpoint(p, timeout, engine, check)
        if step is not None and max_step is not None and not 0 < step <= max_step:
            step, why = None, f"its step {step} is outside the production run (1..{max_step})"
        if step is None:
            if notice is not None:
                notice(f"checkpoint {p} skipped: {why}")
            continue
        found.append((step, name))
    if not found:
        return None
    step, name = max(found)
    return name, step


class ChecksumTracker:
    """Tracker: records each checkpoint's checksum once the engine finished writing it."""

    def __init__(self, work: Path) -> None:
        self.sums = CheckpointSums(work)

    def start(self, segment: Any) -> None:
        pass

    def poll(self, segment: Any) -> None:
        self.sums.poll()

    def end(self, segment: Any, returncode: int) -> None:
        pass


__all__ = ["CHECKPOINTS", "SUMS", "VERIFY_BASE_S", "VERIFY_S_PER_MB", "CheckpointSums",
           "ChecksumTracker", "latest_checkpoint", "restart_step", "verify_checkpoint",
           "verify_timeout"]
