"""Run a rendered case with LAMMPS (serial or MPI) into a case folder, with progress.

A case folder, once finished, holds:

* ``in.segflow``, ``data.init``, ``case.json`` — the rendered input and its description;
* ``log.lammps`` — the engine log; ``thermo.tsv`` — thermo output as a tab-separated table;
* ``particles.dump``, ``contacts.dump`` — particle and contact dumps at the output cadence;
* ``final.restart`` (and ``restart.a``/``restart.b`` checkpoints when enabled);
* ``run.json`` — provenance (case, engine and version, segflow version), timings, status.

The run happens in ``<folder>.running/`` and the folder is renamed to its final name only when
LAMMPS finished cleanly, so a failed or killed run never leaves a folder that a later stage
could mistake for a finished one. A rerun refuses to overwrite a finished folder unless asked.
"""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any, TextIO

from segflow.case import Case, derive
from segflow.engine import EngineError, engine_command, engine_env, lammps_version
from segflow.h5io import write_text_atomic
from segflow.provenance import provenance, to_json
from segflow.render import render_case, render_script

ProgressFn = Callable[[dict[str, Any]], None]


def _total_steps(derived: dict[str, Any], case: Case) -> int:
    extra = derived["settle_steps"]
    if case.cell.kind == "shear_cell":
        extra = derived["settle_steps"] + max(derived["settle_steps"] // 2, 1)
    return extra + derived["run_steps"]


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


def restart_step(path: Path) -> int | None:
    """The timestep stored in a LAMMPS restart file, or None if it cannot be read."""
    from segflow.engine import ensure_lammps_importable

    ensure_lammps_importable()
    import lammps

    lmp = lammps.lammps(cmdargs=["-log", "none", "-screen", "none", "-nocite"])
    try:
        lmp.command(f"read_restart {path.resolve()}")
        return int(lmp.extract_global("ntimestep"))
    except Exception:
        return None
    finally:
        lmp.close()


def latest_checkpoint(work: Path) -> tuple[str, int] | None:
    """The newest readable checkpoint (``restart.a`` / ``restart.b``) of a partial run."""
    found = []
    for name in ("restart.a", "restart.b"):
        p = work / name
        if p.exists():
            step = restart_step(p)
            if step is not None:
                found.append((step, name))
    if not found:
        return None
    step, name = max(found)
    return name, step


def _trim_dump(path: Path, first_bad_step: int) -> None:
    """Cut a text dump before the first frame whose step is >= ``first_bad_step``."""
    if not path.exists():
        return
    with open(path, "rb+") as fh:
        offset = 0
        cut = None
        expect_step = False
        frame_start = 0
        for line in fh:
            if expect_step:
                if int(line) >= first_bad_step:
                    cut = frame_start
                    break
                expect_step = False
            elif line.startswith(b"ITEM: TIMESTEP"):
                frame_start = offset
                expect_step = True
            offset += len(line)
        if cut is not None:
            fh.truncate(cut)


def _trim_thermo(path: Path, last_good_step: int) -> None:
    """Drop thermo rows of the production stage written after ``last_good_step``."""
    if not path.exists():
        return
    lines = path.read_text().splitlines(keepends=True)
    steps = [int(ln.split("\t")[0]) if ln.split("\t")[0].isdigit() else None for ln in lines]
    start = 0  # first row of the last stage (the step counter restarts at each stage)
    prev = -1
    for i, st in enumerate(steps):
        if st is not None:
            if st < prev:
                start = i
            prev = st
    keep = [ln for i, (ln, st) in enumerate(zip(lines, steps, strict=True))
            if i < start or st is None or st <= last_good_step]
    write_text_atomic(path, "".join(keep))


def run_case(
    case: Case,
    folder: str | Path,
    *,
    nprocs: int = 1,
    launcher: str = "mpirun",
    overwrite: bool = False,
    resume: bool = False,
    progress: ProgressFn | None = None,
    progress_interval: float = 10.0,
    timeout: float | None = None,
) -> Path:
    """Render ``case`` and run it with LAMMPS on ``nprocs`` ranks into ``folder``.

    With ``resume=True``, a partial run left in ``<folder>.running`` by a killed job (e.g. at a
    scheduler's time limit) continues from its newest readable checkpoint: outputs written
    after the checkpoint are cut, and the production stage runs on ``upto`` its planned last
    step. Without a checkpoint the case starts afresh.

    ``launcher`` starts the MPI ranks (``mpirun``, ``srun``, ``mpiexec``; see
    :func:`segflow.engine.engine_command`).

    Returns the finished folder. Raises :class:`EngineError` (with the tail of the LAMMPS
    log) when the engine fails; the partial run is left in ``<folder>.running`` for
    inspection and the final folder is not created.
    """
    final = Path(folder)
    if final.exists() and not overwrite:
        raise FileExistsError(f"case folder {final} exists; pass overwrite=True to replace it")
    derived = derive(case)  # validation before anything is written or started
    work = final.with_name(final.name + ".running")
    checkpoint = latest_checkpoint(work) if (resume and work.exists()) else None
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
    else:
        if work.exists():
            shutil.rmtree(work)
        render_case(case, work)
    step_offset = checkpoint[1] if checkpoint is not None else 0
    version = lammps_version()
    cmd = engine_command(nprocs, script, launcher)
    t0 = time.perf_counter()
    with open(work / "engine.stdout", "w") as out:
        proc = subprocess.Popen(cmd, cwd=work, env=engine_env(), stdout=out,
                                stderr=subprocess.STDOUT)
        last_report = t0
        stage_steps = 0
        last_step = -1
        while True:
            try:
                rc = proc.wait(timeout=min(progress_interval, 1.0))
                break
            except subprocess.TimeoutExpired:
                pass
            now = time.perf_counter()
            if timeout is not None and now - t0 > timeout:
                proc.kill()
                proc.wait()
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
    wall = time.perf_counter() - t0
    if rc != 0:
        tail = _log_tail(work)
        raise EngineError(
            f"LAMMPS failed on case {case.name} (exit code {rc}) in {work}:\n{tail}"
        )
    record = provenance(
        json.loads((work / "case.json").read_text())["case"],
        engine={"name": "lammps", "version": version, "command": cmd, "nprocs": nprocs},
        stage="dem",
    )
    record["run"] = {"wall_s": wall, "total_steps": total,
                     "atoms": derived["n_flowing"], "status": "finished",
                     "resumed_from": (None if checkpoint is None
                                      else {"file": checkpoint[0], "step": checkpoint[1]})}
    write_text_atomic(work / "run.json", to_json(record))
    # record the engine in case.json for the post-processing
    cj = json.loads((work / "case.json").read_text())
    cj["engine"] = {"name": "lammps", "version": version}
    write_text_atomic(work / "case.json", json.dumps(cj, indent=2))
    if final.exists():
        shutil.rmtree(final)
    work.rename(final)
    if progress is not None:
        progress({"name": case.name, "stage": "finished", "done": total, "total": total,
                  "fraction": 1.0, "rate": total / wall, "eta_s": 0.0})
    return final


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

__all__ = ["EngineError", "print_progress", "run_case", "thermo_table"]
