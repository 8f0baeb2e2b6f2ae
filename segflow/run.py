"""Run a rendered case with LAMMPS (serial or MPI) into a case folder, with progress.

A case folder, once finished, holds:

* ``in.segflow``, ``data.init``, ``case.json`` — the rendered input and its description;
* ``log.lammps`` — the engine log; ``thermo.tsv`` — thermo output as a tab-separated table;
* ``particles.dump``, ``contacts.dump`` — particle and contact dumps at the output cadence;
* ``final.restart`` (and ``restart.a``/``restart.b`` checkpoints when enabled);
* ``run.json`` — provenance (case, engine and version, segflow version), timings, status.

The run happens in ``<folder>.running/`` and the folder is renamed to its final name only when
LAMMPS finished cleanly, so a failed or killed run never leaves a folder that a later stage
could mistake for a finished one. A rerun refuses to overwrite a finished folder unless asked,
and ``overwrite`` only ever replaces a folder that segflow wrote.

While running, ``<folder>.running/`` holds ``segflow.lock`` (the driver: pid, host, start time,
the engine's process group) and ``segflow-state.json`` (the case hash, case and engine version
the folder is bound to, and ``state``: ``running``, ``interrupted`` or ``failed`` with what,
when and the likely cause). LAMMPS runs in its own process group; the driver forwards
SIGTERM/SIGINT/SIGHUP to it and waits for it, and physics watchdogs
(:mod:`segflow.watchdog`) stop a run that blows up.
"""

from __future__ import annotations

import contextlib
import ctypes
import hashlib
import json
import math
import os
import re
import shutil
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any, TextIO

from segflow import __version__
from segflow.case import OBSERVABLES, Case, Derived, case_to_dict, derive
from segflow.engine import (
    LAUNCHERS,
    EngineError,
    engine_env,
    lammps_binary,
    split_launcher,
)
from segflow.h5io import write_text_atomic
from segflow.lock import LOCK, RunLock, read_state, stop_group, write_state
from segflow.parallel import LayoutGuard, ParallelLayoutError
from segflow.provenance import provenance, to_json
from segflow.render import render_case, render_script
from segflow.watchdog import Limits, ThermoWatch, WatchdogTrip

ProgressFn = Callable[[dict[str, Any]], None]


def _total_steps(derived: Derived, case: Case) -> int:
    """Steps of all stages of the script (the cell owns its stages and their counts)."""
    return derived.total_steps


def _read_progress(thermo: Path) -> tuple[int, int] | None:
    """(lines, last step) of the thermo table written so far, or None."""
    try:
        with open(thermo, "rb") as fh:
            fh.seek(0, 2)
            size = fh.tell()
            fh.seek(max(size - 4096, 0))
            tail = fh.read().decode(errors="replace").strip().splitlines()
    except OSError:
        return None
    for line in reversed(tail):
        if line and not line.startswith("#") and line.split("\t")[0].isdigit():
            return 0, int(line.split("\t")[0])
    return None


def print_progress(stream: TextIO = sys.stderr) -> ProgressFn:
    """A progress reporter printing steps done, rate and ETA."""

    def report(p: dict[str, Any]) -> None:
        eta = p["eta_s"]
        eta_s = f"{eta:7.0f} s" if eta is not None else "      ?"
        stream.write(
            f"[segflow] {p['name']}: {p['stage']:<10} step {p['done']:>10}/{p['total']} "
            f"({100 * p['fraction']:5.1f} %)  {p['rate']:9.0f} steps/s  ETA {eta_s}\n"
        )
        stream.flush()

    return report


# --------------------------------------------------------------------------- errors
class RunRefused(EngineError):
    """The run was refused before the engine started (folder, case or arguments)."""


class RunInterrupted(EngineError):
    """A signal stopped the run; the engine was stopped and the folder is resumable."""

    def __init__(self, message: str, signum: int) -> None:
        super().__init__(message)
        self.signum = signum


class PhysicsFailure(EngineError):
    """A physics watchdog stopped the run (``detail``: what, when, likely cause)."""

    def __init__(self, message: str, detail: dict[str, Any]) -> None:
        super().__init__(message)
        self.detail = detail


# --------------------------------------------------------------------------- arguments
def check_run_args(nprocs: Any, launcher: Any, timeout: Any = None,
                   progress_interval: Any = 10.0, verify_timeout: Any = 60.0) -> None:
    """Refuse bad driver arguments (before anything is written)."""
    if isinstance(nprocs, bool) or not isinstance(nprocs, int) or not 1 <= nprocs <= 100_000:
        raise RunRefused(f"nprocs = {nprocs!r}: must be an integer from 1 to 100000")
    try:
        split_launcher(launcher)  # a name from LAUNCHERS, then options (e.g. --mpi=pmi2)
    except EngineError:
        raise RunRefused(f"launcher = {launcher!r}: allowed {', '.join(LAUNCHERS)}, "
                         "optionally followed by options such as --mpi=pmi2") from None
    for name, value, lo, hi in (("timeout", timeout, 0.0, 1e8),
                                ("progress_interval", progress_interval, 0.01, 1e6),
                                ("verify_timeout", verify_timeout, 0.1, 1e5)):
        if value is None and name == "timeout":
            continue
        ok = (isinstance(value, int | float) and not isinstance(value, bool)
              and math.isfinite(value) and lo < value <= hi)
        if not ok:
            raise RunRefused(f"{name} = {value!r}: must be a number of seconds in ({lo:g}, {hi:g}]")


def is_case_folder(path: Path) -> bool:
    """Whether ``path`` is a folder written by segflow (render or run), safe to replace."""
    if not path.is_dir() or path.is_symlink():
        return False
    try:
        cj = json.loads((path / "case.json").read_text())
    except (OSError, ValueError):
        return False
    return (isinstance(cj, dict) and "case" in cj and "segflow_version" in cj
            and (path / "in.segflow").is_file())


def check_output_folder(final: Path, overwrite: bool) -> None:
    """Refuse output folders that are not a case folder path (before anything is written)."""
    here = Path.cwd().resolve()
    target = final.resolve()
    if final.name in ("", ".", "..") or target == here or target in here.parents \
            or target == Path.home().resolve() or target == Path(target.anchor):
        raise RunRefused(f"output folder {str(final)!r} is the current directory, one above it, "
                         "the home or the root folder; give a case folder such as "
                         "results/dem/chute")
    if final.exists() or final.is_symlink():
        if not final.is_dir() or final.is_symlink():
            raise RunRefused(f"output folder {str(final)!r} exists and is not a folder")
        if not overwrite:
            raise FileExistsError(f"case folder {final} exists; pass overwrite=True "
                                  "(--overwrite) to replace it")
        if not is_case_folder(final):
            raise RunRefused(f"refusing to replace {str(final)!r}: it is not a segflow case "
                             "folder (no case.json and in.segflow written by segflow)")


# --------------------------------------------------------------------------- case binding
def fingerprint(case: Case, engine_version: str) -> dict[str, Any]:
    """What a ``.running`` folder is bound to: the validated case and the engine version."""
    record = {"case": case_to_dict(case),
              "engine": {"name": case.engine, "version": engine_version}}
    digest = hashlib.sha256(json.dumps(record, sort_keys=True).encode()).hexdigest()
    return {"case_hash": digest, **record}


def _diff(old: Any, new: Any, prefix: str = "") -> list[str]:
    """Dotted paths (as in the case file) where two JSON trees differ, with both values."""
    if isinstance(old, dict) and isinstance(new, dict):
        out = []
        for k in sorted(set(old) | set(new), key=str):
            path = f"{prefix}.{k}" if prefix else str(k)
            if k not in old:
                out.append(f"{path}: (absent) -> {json.dumps(new[k])}")
            elif k not in new:
                out.append(f"{path}: {json.dumps(old[k])} -> (absent)")
            else:
                out.extend(_diff(old[k], new[k], path))
        return out
    if old != new:
        return [f"{prefix}: {json.dumps(old)} -> {json.dumps(new)}"]
    return []


def binding_differences(state: dict[str, Any], fp: dict[str, Any]) -> list[str]:
    """Fields where the case (and engine) of a ``.running`` folder differ from ``fp``."""
    if state.get("case_hash") == fp["case_hash"]:
        return []
    diffs = _diff(state.get("case"), fp["case"])
    diffs += _diff(state.get("engine"), fp["engine"], "engine")
    return diffs or ["(the recorded case hash differs)"]


# --------------------------------------------------------------------------- checkpoints
_VERIFY_SCRIPT = "read_restart ${f}\nprint \"SEGFLOW_STEP $(step)\"\n"


def verify_checkpoint(path: Path, timeout: float = 60.0) -> tuple[int | None, str]:
    """Read a restart file in a separate LAMMPS process, killed after ``timeout`` s.

    Returns ``(step, "")`` or ``(None, reason)``. A garbled file can make ``read_restart``
    loop forever; in its own process group it is stopped in bounded time.
    """
    if not path.is_file() or path.stat().st_size == 0:
        return None, "missing or empty"
    cmd = [str(lammps_binary()), "-log", "none", "-nocite", "-var", "f", path.name]
    try:
        proc = subprocess.Popen(cmd, cwd=path.parent, env=engine_env(), stdin=subprocess.PIPE,
                                stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                start_new_session=True)
    except OSError as exc:
        return None, f"could not start LAMMPS: {exc}"
    try:
        out, _ = proc.communicate(_VERIFY_SCRIPT.encode(), timeout=timeout)
    except subprocess.TimeoutExpired:
        stop_group(proc.pid, grace=1.0)
        proc.communicate()
        return None, f"reading it did not finish within {timeout:g} s (garbled file)"
    text = out.decode(errors="replace")
    m = re.search(r"^SEGFLOW_STEP (\d+)\s*$", text, re.M)
    if proc.returncode != 0 or m is None:
        err = [ln for ln in text.splitlines() if "ERROR" in ln]
        return None, (err[-1].strip() if err else f"LAMMPS exit code {proc.returncode}")
    return int(m.group(1)), ""


SUMS = "checkpoints.json"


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
    """SHA-256 of each checkpoint once LAMMPS has finished writing it, kept in ``checkpoints.json``.

    LAMMPS alternates ``restart.a`` and ``restart.b``, so a checkpoint is complete once the other
    one was written after it (and both are when the engine exited cleanly). A checksum is only
    recorded if the file did not change while it was hashed. At resume, a checkpoint whose size
    and modification time still match its record must also match its checksum: corruption on
    disk that ``read_restart`` would accept silently (garbled atom data) is caught.
    """

    def __init__(self, work: Path) -> None:
        self.work = work
        self.path = work / SUMS
        try:
            self.sums: dict[str, Any] = json.loads(self.path.read_text())
        except (OSError, ValueError):
            self.sums = {}

    def poll(self, finished: bool = False) -> None:
        names = ("restart.a", "restart.b")
        stats = {n: _stat(self.work / n) for n in names}
        changed = False
        for n, other in (names, names[::-1]):
            st, st_other = stats[n], stats[other]
            if st is None or (not finished and (st_other is None or st_other[1] <= st[1])):
                continue
            rec = self.sums.get(n)
            if rec is not None and (rec["size"], rec["mtime_ns"]) == st:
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
        if rec is None or st is None or (rec["size"], rec["mtime_ns"]) != st:
            return ""
        if _sha256(self.work / name) != rec["sha256"]:
            return "its SHA-256 differs from the one recorded when LAMMPS wrote it (corrupted)"
        return ""


def restart_step(path: Path, timeout: float = 60.0) -> int | None:
    """The timestep stored in a LAMMPS restart file, or None if it cannot be read in time."""
    return verify_checkpoint(Path(path), timeout)[0]


def latest_checkpoint(work: Path, timeout: float = 60.0, notice: Callable[[str], None] | None
                      = None, max_step: int | None = None) -> tuple[str, int] | None:
    """The newest readable checkpoint (``restart.a`` / ``restart.b``) of a partial run.

    Each is checked against the checksum recorded when it was written (:class:`CheckpointSums`)
    and read in its own process with a ``timeout``; a bad one is skipped with a notice and the
    other one used.
    """
    found = []
    sums = CheckpointSums(work)
    for name in ("restart.a", "restart.b"):
        p = work / name
        if not p.exists():
            continue
        why = sums.check(name)
        step, why = (None, why) if why else verify_checkpoint(p, timeout)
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


# --------------------------------------------------------------------------- trimming
def _frame_end(fh: Any) -> tuple[int | None, bool]:
    """Read one dump frame from ``fh`` (after its ITEM: TIMESTEP line): (step, complete)."""
    def line() -> bytes | None:
        ln = fh.readline()
        return ln if ln.endswith(b"\n") else None

    step_line = line()
    try:
        step = int(step_line) if step_line is not None else None
    except ValueError:
        step = None
    if step is None:
        return None, False
    item, count = line(), line()
    if item is None or count is None or not item.startswith(b"ITEM: NUMBER OF"):
        return step, False
    try:
        n = int(count)
    except ValueError:
        return step, False
    box = line()
    if box is None or not box.startswith(b"ITEM: BOX"):
        return step, False
    for _ in range(3):
        if line() is None:
            return step, False
    cols = line()
    if cols is None or not cols.startswith(b"ITEM:"):
        return step, False
    for _ in range(n):
        row = line()
        if row is None or row.startswith(b"ITEM:"):
            return step, False
    return step, True


def _trim_dump(path: Path, first_bad_step: int) -> None:
    """Cut a text dump before the first frame whose step is >= ``first_bad_step``.

    A frame cut anywhere by a kill (its step line, header or atom block incomplete) is cut
    too, so the resumed run appends to whole frames only.
    """
    if not path.exists():
        return
    with open(path, "rb+") as fh:
        cut = None
        while True:
            start = fh.tell()
            first = fh.readline()
            if not first:
                break
            if first != b"ITEM: TIMESTEP\n":
                cut = start
                break
            step, complete = _frame_end(fh)
            if step is None or not complete or step >= first_bad_step:
                cut = start
                break
        if cut is not None:
            fh.truncate(cut)


def _is_row(line: str) -> bool:
    return bool(line) and line.split("\t")[0].isdigit()


def _trim_thermo(path: Path, resume_step: int) -> None:
    """Drop thermo rows of the production stage at or after ``resume_step`` (the checkpoint's).

    The resumed run's ``fix print`` writes the row of the checkpoint's own step again at its
    set-up when that step is a multiple of its interval, as ``dump`` rewrites that frame (cut
    by ``_trim_dump`` for the same reason), so keeping it would leave it twice. A last line cut
    by the kill (no newline) goes too, and header rows after the first.
    """
    if not path.exists():
        return
    lines = path.read_text(errors="replace").splitlines(keepends=True)
    if lines and not lines[-1].endswith("\n"):
        lines.pop()
    steps = [int(ln.split("\t")[0]) if _is_row(ln) else None for ln in lines]
    start = 0  # first row of the last stage (the step counter restarts at each stage)
    prev = -1
    for i, st in enumerate(steps):
        if st is not None:
            if st < prev:
                start = i
            prev = st
    keep = [ln for i, (ln, st) in enumerate(zip(lines, steps, strict=True))
            if (i < start or st is None or st < resume_step)
            and (st is not None or i == 0 or ln != lines[0])]
    write_text_atomic(path, "".join(keep))


def _dedupe_thermo_header(path: Path) -> None:
    """A resumed run's ``fix print ... append`` repeats the title line: keep the first only."""
    if not path.exists():
        return
    lines = path.read_text(errors="replace").splitlines(keepends=True)
    if not lines:
        return
    keep = [lines[0]] + [ln for ln in lines[1:] if ln != lines[0]]
    if len(keep) != len(lines):
        write_text_atomic(path, "".join(keep))


# --------------------------------------------------------------------------- signals
_FORWARDED = (signal.SIGTERM, signal.SIGINT, signal.SIGHUP)


class _Signals:
    """While active, SIGTERM/SIGINT/SIGHUP are recorded and forwarded to the engine's group."""

    def __init__(self) -> None:
        self.received: int | None = None
        self.pgid: int | None = None
        self._old: dict[int, Any] = {}

    def __enter__(self) -> _Signals:
        if threading.current_thread() is threading.main_thread():
            for sig in _FORWARDED:
                self._old[sig] = signal.signal(sig, self._handle)
        return self

    def _handle(self, signum: int, frame: Any) -> None:
        if self.received is None:
            self.received = signum
        if self.pgid is not None:
            with contextlib.suppress(ProcessLookupError, PermissionError):
                os.killpg(self.pgid, signum)

    def check(self) -> None:
        if self.received is not None:
            raise _Stop(self.received)

    def __exit__(self, *exc: Any) -> None:
        for sig, old in self._old.items():
            signal.signal(sig, old)


class _Stop(Exception):
    def __init__(self, signum: int) -> None:
        self.signum = signum


def _die_with_parent() -> None:  # pragma: no cover - runs in the child between fork and exec
    """The engine gets SIGTERM if the driver dies without forwarding (e.g. SIGKILL)."""
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass


def _notice(text: str) -> None:
    sys.stderr.write(f"[segflow] {text}\n")
    sys.stderr.flush()


def _clear(work: Path) -> None:
    """Empty a ``.running`` folder, keeping its lock file."""
    for p in work.iterdir():
        if p.name == LOCK:
            continue
        if p.is_dir() and not p.is_symlink():
            shutil.rmtree(p)
        else:
            p.unlink()


# --------------------------------------------------------------------------- the run
_ENGINE_NAMES = {"lammps": "LAMMPS", "liggghts": "LIGGGHTS"}


def _engine(case: Case) -> Any:
    from segflow.engines import engine_for

    return engine_for(case)


def run_case(
    case: Case,
    folder: str | Path,
    *,
    nprocs: int = 1,
    launcher: str = "mpirun",
    overwrite: bool = False,
    resume: bool = False,
    restart_fresh: bool = False,
    progress: ProgressFn | None = None,
    progress_interval: float = 10.0,
    timeout: float | None = None,
    verify_timeout: float = 60.0,
    grace: float = 10.0,
) -> Path:
    """Render ``case`` and run it with LAMMPS on ``nprocs`` ranks into ``folder``.

    The run happens in ``<folder>.running/``, bound to the case: its ``segflow-state.json``
    records the hash of the validated case and the engine version, and ``segflow.lock`` the
    driver (a second run on the folder is refused while that driver lives).

    * ``resume=True`` continues a partial run from its newest checkpoint that reads in a
      separate process within ``verify_timeout`` s (outputs written after it are cut; the
      production stage runs on ``upto`` its planned last step); without a usable checkpoint
      the case starts afresh. A folder of a *different* case (or engine version) is refused,
      naming the fields that differ.
    * ``resume=False``: a folder holding checkpoints is refused (never deleted silently) unless
      ``restart_fresh=True``, which discards it and starts over.
    * SIGTERM, SIGINT and SIGHUP are forwarded to the engine's process group; the driver
      waits for it (``grace`` s, then SIGKILL), marks the folder ``interrupted`` and raises
      :class:`RunInterrupted`. The engine also gets SIGTERM if the driver dies.
    * Physics watchdogs (:mod:`segflow.watchdog`) stop a run that blows up and raise
      :class:`PhysicsFailure`; the folder is marked ``failed`` with what, when and why.

    ``launcher`` starts the MPI ranks (``mpirun``, ``srun``, ``mpiexec``; see
    :func:`segflow.engine.engine_command`). Returns the finished folder. Raises
    :class:`EngineError` (with the tail of the LAMMPS log) when the engine fails; the partial
    run is left in ``<folder>.running`` for inspection and the final folder is not created.
    """
    check_run_args(nprocs, launcher, timeout, progress_interval, verify_timeout)
    final = Path(folder)
    check_output_folder(final, overwrite)
    if resume and restart_fresh:
        raise RunRefused("resume and restart_fresh exclude each other")
    derived = derive(case)  # validation before anything is written or started
    if case.run.steady is not None and case.engine != "lammps":
        raise RunRefused(f"run.steady (continue from final.restart until steady) is "
                         f"implemented for engine 'lammps' only, not {case.engine!r}")
    work = final.with_name(final.name + ".running")
    version = _engine(case).version()
    fp = fingerprint(case, version)
    limits = Limits.from_case(case, derived)
    with _Signals() as sig:
        existed = work.is_dir() and any(p.name != LOCK for p in work.iterdir())
        lock = RunLock(work)
        lock.acquire()
        base = {**fp, "folder": str(final), "segflow": __version__}
        try:
            checkpoint = _prepare(work, case, derived, fp, existed, resume, restart_fresh,
                                  verify_timeout)
            sig.check()
            return _execute(case, derived, final, work, checkpoint, base, lock, sig, limits,
                            nprocs=nprocs, launcher=launcher, version=version,
                            overwrite=overwrite, progress=progress,
                            progress_interval=progress_interval, timeout=timeout, grace=grace)
        except _Stop as stop:
            name = signal.Signals(stop.signum).name
            with contextlib.suppress(OSError):
                CheckpointSums(work).poll()
            ckpts = [n for n in ("restart.a", "restart.b") if (work / n).exists()]
            write_state(work, "interrupted", base, signal=name, checkpoints=ckpts,
                        resume_with="segflow run --resume (or run_case(..., resume=True))")
            raise RunInterrupted(
                f"run of {case.name} stopped by {name}; the engine was stopped and {work} is "
                + ("resumable (segflow run --resume)" if ckpts else
                   "kept (no checkpoint yet: a rerun starts afresh)"), stop.signum) from None
        finally:
            lock.release(remove=lock.held and work.exists())


def _prepare(work: Path, case: Case, derived: dict[str, Any], fp: dict[str, Any],
             existed: bool, resume: bool, restart_fresh: bool, verify_timeout: float
             ) -> tuple[str, int] | None:
    """Decide between a fresh start and a resume; refuse a folder of another case."""
    ckpts = [n for n in ("restart.a", "restart.b") if (work / n).exists()]
    if existed and not restart_fresh:
        state = read_state(work)
        if state is None and (work / "case.json").exists():  # a folder of an older segflow
            try:
                old_case = json.loads((work / "case.json").read_text()).get("case")
            except (OSError, ValueError):
                old_case = None
            state = {"case": old_case, "engine": fp["engine"]}
        diffs = binding_differences(state, fp) if state is not None else []
        if state is None and ckpts:
            diffs = ["(the folder records no case)"]
        if diffs and (ckpts or resume):
            raise RunRefused(
                f"{work} holds a partial run of a different case; refusing to "
                + ("resume" if resume else "reuse") + " it. Differences (was -> now):\n  "
                + "\n  ".join(diffs)
                + "\nRun the original case to finish it, or start this one afresh with "
                "--restart-fresh (run_case(..., restart_fresh=True)), which deletes it.")
        if ckpts and not resume:
            raise RunRefused(
                f"{work} holds checkpoints ({', '.join(ckpts)}) of an unfinished run of this "
                "case; continue it with --resume (run_case(..., resume=True)) or discard it "
                "with --restart-fresh")
    checkpoint = None
    if existed and resume and ckpts:
        checkpoint = latest_checkpoint(work, verify_timeout, _notice,
                                       max_step=derived["run_steps"])
        if checkpoint is None:
            _notice(f"{work}: no readable checkpoint; starting afresh")
    if checkpoint is None:
        if existed:
            _clear(work)
        render_case(case, work)
    return checkpoint


def _execute(case: Case, derived: dict[str, Any], final: Path, work: Path,
             checkpoint: tuple[str, int] | None, base: dict[str, Any], lock: RunLock,
             sig: _Signals, limits: Limits, *, nprocs: int, launcher: str, version: str,
             overwrite: bool, progress: ProgressFn | None, progress_interval: float,
             timeout: float | None, grace: float,
             segments: list[dict[str, Any]] | None = None) -> Path:
    """Run the engine on ``work`` (from ``checkpoint`` if given) and finish the case folder.

    ``segments`` collects one entry per engine invocation of this driver call: a
    ``run.steady`` case runs chunk after chunk, each resumed from ``final.restart``, and
    ``run.json`` reports the whole call (summed engine wall time, every segment), not the
    last chunk alone."""
    segments = [] if segments is None else segments
    total = _total_steps(derived, case)
    script = "in.segflow"
    if checkpoint is not None:
        name, step = checkpoint
        for dump in ("particles.dump", "contacts.dump"):
            _trim_dump(work / dump, step)
        _trim_thermo(work / "thermo.tsv", step)
        write_text_atomic(work / "in.resume", render_script(case, derived, restart_file=name))
        script = "in.resume"
        total = derived["run_steps"] - step
        with open(work / "resumed.log", "a") as fh:
            fh.write(f"resumed from {name} at step {step}\n")
    step_offset = checkpoint[1] if checkpoint is not None else 0
    cmd = _engine(case).command(nprocs, script, launcher)
    write_state(work, "running", base, driver_pid=os.getpid(),
                resumed_from=None if checkpoint is None else list(checkpoint))
    watch = ThermoWatch(work / "thermo.tsv", limits)
    guard = LayoutGuard(work, nprocs, launcher=launcher)  # the ranks/threads LAMMPS really got
    t0 = time.perf_counter()
    with open(work / "engine.stdout", "w") as out:
        proc = subprocess.Popen(cmd, cwd=work, env=_engine(case).env(), stdout=out,
                                stderr=subprocess.STDOUT, start_new_session=True,
                                preexec_fn=_die_with_parent)
        sig.pgid = proc.pid
        lock.set_engine(proc.pid)
        try:
            rc = _supervise(proc, case, work, watch, sig, progress, progress_interval,
                            timeout, grace, t0, total, step_offset, guard)
        except ParallelLayoutError as err:
            _stop_engine(proc, grace)
            write_state(work, "failed", base, failure={"what": "parallel layout",
                                                       "message": str(err)})
            raise
        except _Stop:
            _stop_engine(proc, grace)
            raise
        except WatchdogTrip as trip:
            _stop_engine(proc, grace)
            _fail(work, base, trip.detail)
        except BaseException:
            _stop_engine(proc, grace)
            raise
        finally:
            sig.pgid = None
    wall = time.perf_counter() - t0
    try:  # the whole table once more: a blow-up between two polls is caught here
        watch.poll()
    except WatchdogTrip as trip:
        _fail(work, base, trip.detail)
    segments.append({"resumed_from": None if checkpoint is None
                     else {"file": checkpoint[0], "step": checkpoint[1]},
                     "steps": total, "wall_s": wall, "duration": case.run.duration,
                     "max_ke_per_grain": watch.worst_ke,
                     "max_overlap_lower_bound_d": watch.worst_overlap})
    try:  # a wrong layout explains a failure better than the log's tail
        guard.final(rc)
    except ParallelLayoutError as err:
        write_state(work, "failed", base, failure={"what": "parallel layout", "message": str(err)})
        raise
    if rc != 0:
        tail = _log_tail(work)
        what = "lost atoms" if "Lost atoms" in tail else "engine error"
        detail = {"what": what, "exit_code": rc, "log_tail": tail.splitlines()[-5:]}
        write_state(work, "failed", base, failure=detail)
        raise EngineError(
            f"{_ENGINE_NAMES[case.engine]} failed on case {case.name} (exit code {rc}) in "
            f"{work}:\n{tail}"
        )
    _dedupe_thermo_header(work / "thermo.tsv")
    # the engine's outputs -> the case-folder contract (LIGGGHTS: dump columns, contacts)
    from segflow.render import initial_grains
    from segflow.render import template_context as _base_context

    _engine(case).finish_outputs(work, case, _base_context(
        case, derived, initial_grains(case, derived).box))
    CheckpointSums(work).poll(finished=True)
    steady = _steady_chunk(case, work)
    if steady is not None and steady["continue"]:
        longer = _next_chunk(case, steady["chunk"])
        return _execute(longer, derive(longer), final, work, ("final.restart",
                        derived["run_steps"]), base, lock, sig, limits, nprocs=nprocs,
                        launcher=launcher, version=version, overwrite=overwrite,
                        progress=progress, progress_interval=progress_interval,
                        timeout=timeout, grace=grace, segments=segments)
    resumed = segments[0]["resumed_from"]  # where this driver call began (None: step 0)
    record = provenance(
        json.loads((work / "case.json").read_text())["case"],
        engine={"name": case.engine, "version": version, "command": cmd, "nprocs": nprocs},
        stage="dem",
    )
    engine_wall = sum(seg["wall_s"] for seg in segments)
    record["run"] = {"wall_s": engine_wall, "total_steps": _total_steps(derived, case),
                     "steps_run": sum(seg["steps"] for seg in segments),
                     "segments": segments,
                     "atoms": derived["n_flowing"], "status": "finished",
                     "case_hash": base["case_hash"],
                     "watchdog": {"max_ke_per_grain": max(
                                      seg["max_ke_per_grain"] for seg in segments),
                                  "ke_per_grain_limit": limits.ke_per_grain,
                                  "max_overlap_lower_bound_d": max(
                                      seg["max_overlap_lower_bound_d"] for seg in segments),
                                  "overlap_limit_d": limits.overlap},
                     "resumed_from": resumed}
    if steady is not None:
        record["run"]["steady"] = steady["record"]
    write_text_atomic(work / "run.json", to_json(record))
    # record the engine in case.json for the post-processing
    cj = json.loads((work / "case.json").read_text())
    cj["engine"] = {"name": case.engine, "version": version}
    if steady is not None:
        cj["steady"] = steady["record"]
    write_text_atomic(work / "case.json", json.dumps(cj, indent=2))
    write_state(work, "finished", base)
    if final.exists():
        if not (overwrite and is_case_folder(final)):
            raise RunRefused(f"{final} appeared during the run and is not replaceable")
        shutil.rmtree(final)
    lock.release()
    work.rename(final)
    if progress is not None:
        progress({"name": case.name, "stage": "finished", "done": total, "total": total,
                  "fraction": 1.0, "rate": total / wall if wall > 0 else 0.0, "eta_s": 0.0})
    return final


#: observables whose accelerating rise means a flow with no steady state (the run stops);
#: any other observable that rises faster and faster is merely not steady yet
RUNAWAY_OBSERVABLES = frozenset({"ke"})


def _steady_chunk(case: Case, work: Path) -> dict[str, Any] | None:
    """After a production chunk of a ``run.steady`` case: test the observable of the whole
    production stage so far (:func:`postprocess.steady.steady_window`), append the verdict to
    ``steady_chunks.json`` and say whether to run another chunk (not steady, not
    accelerating, ``max_duration`` not reached). Only the kinetic energy can stop a run as
    ``accelerating`` (:data:`RUNAWAY_OBSERVABLES`). ``None`` for a case without
    ``run.steady``."""
    st = case.run.steady
    if st is None:
        return None
    from postprocess.steady import read_thermo, steady_window

    t, y = read_thermo(work, st.observable)
    res = steady_window(t, y, observable=st.observable, n_sigma=st.n_sigma,
                        min_independent=st.min_independent).to_dict()
    # the criterion names what was tested: the thermo column and what it is
    res["criterion"] = f"{st.observable} ({OBSERVABLES[st.observable]}): {res['criterion']}"
    if res["verdict"] == "accelerating" and st.observable not in RUNAWAY_OBSERVABLES:
        # a flow whose kinetic energy grows without bound has no steady state and stops; a
        # segregation observable rising faster (large grains reaching the surface) is only
        # not steady yet: the run goes on
        res["verdict"] = "not steady"
        res["criterion"] += (f"; a quickening {st.observable} is no runaway flow (only "
                             f"{', '.join(sorted(RUNAWAY_OBSERVABLES))} stops a run): going on")
    log = work / "steady_chunks.json"
    chunks = json.loads(log.read_text()) if log.exists() else []
    chunks.append({"duration": case.run.duration, "observable": st.observable,
                   "verdict": res["verdict"], "t_start": res["t_start"],
                   "criterion": res["criterion"]})
    write_text_atomic(log, json.dumps(chunks, indent=1))
    more = res["verdict"] == "not steady" and case.run.duration < st.max_duration * (1 - 1e-12)
    if res["verdict"] == "accelerating":
        _notice(f"{case.name}: {st.observable} grows without bound ({res['criterion']}); "
                "stopping")
    elif more:
        _notice(f"{case.name}: {st.observable} not steady after t = {case.run.duration:g} "
                f"({res['criterion']}); continuing from final.restart")
    hit_max = res["verdict"] == "not steady" and not more
    record = {"observable": st.observable, "verdict": res["verdict"],
              "t_start": res["t_start"] if res["verdict"] == "steady" else None,
              "window_start": res["t_start"], "duration_run": case.run.duration,
              "max_duration": st.max_duration, "hit_max_duration": hit_max,
              "chunks": len(chunks), "criterion": res["criterion"],
              "mean": res["mean"], "mean_err": res["mean_err"]}
    return {"continue": more, "record": record, "chunk": chunks[0]["duration"]}


def _next_chunk(case: Case, chunk: float) -> Case:
    """The case with ``chunk`` more production time, capped at ``run.steady.max_duration``."""
    st = case.run.steady
    assert st is not None
    run = case.run.model_copy(update={"duration": min(case.run.duration + chunk,
                                                      st.max_duration)})
    return case.model_copy(update={"run": run})


def _stop_engine(proc: subprocess.Popen[Any], grace: float) -> None:
    stop_group(proc.pid, signal.SIGTERM, grace)
    with contextlib.suppress(subprocess.TimeoutExpired):
        proc.wait(timeout=5.0)


def _fail(work: Path, base: dict[str, Any], detail: dict[str, Any]) -> None:
    write_state(work, "failed", base, failure=detail)
    raise PhysicsFailure(detail["message"] + f" (folder {work} marked failed)", detail)


def _supervise(proc: subprocess.Popen[Any], case: Case, work: Path, watch: ThermoWatch,
               sig: _Signals, progress: ProgressFn | None, progress_interval: float,
               timeout: float | None, grace: float, t0: float, total: int,
               step_offset: int, guard: LayoutGuard) -> int:
    sums = CheckpointSums(work)
    last_report = t0
    stage_steps = 0
    last_step = -1
    while True:
        sig.check()
        try:
            rc = proc.wait(timeout=min(progress_interval, 0.5))
        except subprocess.TimeoutExpired:
            pass
        else:
            sig.check()  # an engine that died of the forwarded signal is an interruption
            return rc
        sig.check()
        watch.poll()
        guard.poll()
        sums.poll()
        now = time.perf_counter()
        if timeout is not None and now - t0 > timeout:
            _stop_engine(proc, grace)
            raise EngineError(f"LAMMPS run of {case.name} exceeded {timeout} s; killed")
        if progress is not None and now - last_report >= progress_interval:
            got = _read_progress(work / "thermo.tsv")
            if got is not None:
                step = got[1]
                if step < last_step:  # reset_timestep between stages
                    stage_steps += last_step
                last_step = step
                done = min(max(stage_steps + step - step_offset, 0), total)
                rate = done / (now - t0)
                progress({
                    "name": case.name, "stage": "running", "done": done, "total": total,
                    "fraction": done / total, "rate": rate,
                    "eta_s": (total - done) / rate if rate > 0 else None,
                })
            last_report = now


def _log_tail(work: Path, n: int = 25) -> str:
    for name in ("log.lammps", "engine.stdout"):
        p = work / name
        if p.exists():
            lines = p.read_text(errors="replace").splitlines()
            errs = [ln for ln in lines if "ERROR" in ln]
            return "\n".join((errs[-3:] if errs else []) + lines[-n:])
    return "(no log written)"


def thermo_table(folder: str | Path) -> dict[str, Any]:
    """The thermo table of a case folder as a dict of numpy arrays (one per column)."""
    import numpy as np

    path = Path(folder) / "thermo.tsv"
    lines = path.read_text().splitlines()
    header = lines[0].lstrip("# ").split("\t")
    rows = [ln.split("\t") for ln in lines[1:]
            if ln and not ln.startswith("#") and ln.split("\t")[0].isdigit()]
    data = np.array(rows, dtype=float) if rows else np.empty((0, len(header)))
    return {name: data[:, i] for i, name in enumerate(header)}


def _main_guard() -> None:  # pragma: no cover - helper for ``python -m segflow.run``
    raise SystemExit("use the 'segflow run' command")


if __name__ == "__main__":  # pragma: no cover
    _main_guard()

__all__ = ["EngineError", "PhysicsFailure", "RunInterrupted", "RunRefused", "print_progress",
           "run_case", "thermo_table"]
