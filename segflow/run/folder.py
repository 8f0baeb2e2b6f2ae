"""The case folder of a run: arguments and output path checked, the ``.running`` folder
bound to its case, and the decision between a fresh start, a resume and a refusal.

A ``.running`` folder is bound to the validated case and the engine version that started it
(:func:`fingerprint`). Run again with a *different* case, the driver either refuses, naming the
fields that differ (the command line: the user decides), or, with ``changed_case="set-aside"``
(the workflow, where a changed case is the normal reason to rerun), renames the old partial
run to ``<folder>.running.stale-<hash>`` (the first 12 hex digits of the old case's hash) and
starts afresh: nothing of the old run is spliced into the new one, and nothing is deleted.
"""

from __future__ import annotations

import hashlib
import json
import math
import shutil
from collections.abc import Callable
from pathlib import Path
from typing import Any

from segflow.case import Case, Derived, case_to_dict, derive
from segflow.engines.base import EngineError
from segflow.engines.lammps import LAUNCHERS, split_launcher
from segflow.lock import LOCK, RunLock, read_state
from segflow.render import render_case
from segflow.run.checkpoints import CHECKPOINTS, latest_checkpoint
from segflow.run.errors import RunRefused

#: what a rerun does with a ``.running`` folder of a different case
CHANGED_CASE = ("refuse", "set-aside")


def check_run_args(nprocs: Any, launcher: Any, timeout: Any = None,
                   progress_interval: Any = 10.0, verify_timeout: Any = None,
                   changed_case: Any = "refuse") -> None:
    """Refuse bad driver arguments (before anything is written)."""
    if changed_case not in CHANGED_CASE:
        raise RunRefused(f"changed_case = {changed_case!r}: allowed "
                         + ", ".join(repr(c) for c in CHANGED_CASE))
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
        if value is None and name in ("timeout", "verify_timeout"):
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
    if "case_hash" not in state:  # bound through its case.json (no state file): the trees
        return diffs
    return diffs or ["(the recorded case hash differs)"]



def clear(work: Path) -> None:
    """Empty a ``.running`` folder, keeping its lock file."""
    for p in work.iterdir():
        if p.name == LOCK:
            continue
        if p.is_dir() and not p.is_symlink():
            shutil.rmtree(p)
        else:
            p.unlink()



def _old_state(work: Path, fp: dict[str, Any]) -> dict[str, Any] | None:
    """The binding of a ``.running`` folder; from its ``case.json`` when it has no state file."""
    state = read_state(work)
    if state is None and (work / "case.json").exists():  # no state file: bound by its case.json
        try:
            cj = json.loads((work / "case.json").read_text())
        except (OSError, ValueError):
            cj = None
        old_case = cj.get("case") if isinstance(cj, dict) else None
        state = {"case": old_case, "engine": fp["engine"]}
    return state


def stale_name(work: Path, state: dict[str, Any] | None) -> Path:
    """Where a changed case's old partial run is kept: ``<work>.stale-<hash>`` (a new one)."""
    digest = str((state or {}).get("case_hash") or "")[:12]
    if not digest or not all(c in "0123456789abcdef" for c in digest):
        digest = "unknown"
    target = work.with_name(f"{work.name}.stale-{digest}")
    n = 2
    while target.exists() or target.is_symlink():
        target = work.with_name(f"{work.name}.stale-{digest}-{n}")
        n += 1
    return target


def set_aside(work: Path, lock: RunLock, state: dict[str, Any] | None) -> Path:
    """Rename the locked ``work`` folder aside (:func:`stale_name`) and lock a fresh one."""
    target = stale_name(work, state)
    work.rename(target)  # the lock file moves with it, still held
    lock.release(remove=False)
    (target / LOCK).unlink(missing_ok=True)
    lock.acquire()
    return target


def prepare(work: Path, case: Case, derived: Derived, fp: dict[str, Any], existed: bool,
            lock: RunLock, *, resume: bool, restart_fresh: bool, changed_case: str,
            verify_timeout: float | None, engine: Any, notice: Callable[[str], None],
            check: Callable[[], None]) -> tuple[str, int] | None:
    """Decide between a fresh start and a resume (the checkpoint to resume from, or None);
    refuse, or set aside, a folder of another case (module doc)."""
    ckpts = [n for n in CHECKPOINTS if (work / n).exists()]
    if existed and not restart_fresh:
        state = _old_state(work, fp)
        diffs = binding_differences(state, fp) if state is not None else []
        if state is None and ckpts:
            diffs = ["(the folder records no case)"]
        if diffs and changed_case == "set-aside":
            target = set_aside(work, lock, state)
            notice(f"{work} held a partial run of a different case ("
                   + "; ".join(diffs[:3]) + ("; ..." if len(diffs) > 3 else "")
                   + f"); kept aside as {target.name}, starting afresh")
            render_case(case, work)
            return None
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
        # a run.steady case may have been killed in a later chunk: up to its longest run
        longest = derived if case.run.steady is None else derive(case.model_copy(update={
            "run": case.run.model_copy(update={"duration": case.run.steady.max_duration})}))
        checkpoint = latest_checkpoint(work, verify_timeout, notice, max_step=longest.run_steps,
                                       engine=engine, check=check)
        if checkpoint is None:
            notice(f"{work}: no readable checkpoint; starting afresh")
    if checkpoint is None:
        if existed:
            clear(work)
        render_case(case, work)
    return checkpoint


__all__ = ["CHANGED_CASE", "binding_differences", "check_output_folder", "check_run_args",
           "clear", "fingerprint", "is_case_folder", "prepare", "set_aside", "stale_name"]
