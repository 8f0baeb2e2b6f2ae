"""Check that LAMMPS got the parallel layout a run asked for (MPI ranks, OpenMP threads).

A launcher can start the engine the wrong way without any error: ``srun -n 2`` on a cluster
whose ``MpiDefault`` is ``none`` (no PMI plugin) starts two independent serial copies of
LAMMPS in the same folder, each printing ``1 by 1 by 1 MPI processor grid``; a job that
inherits ``OMP_NUM_THREADS`` from the scheduler runs each rank with several OpenMP threads.
The driver reads the engine's log and refuses such a run before it is marked finished.

What the log says (LAMMPS 22 Jul 2025):

* ``using T OpenMP thread(s) per MPI task`` once, at start-up;
* ``A by B by C MPI processor grid`` each time a box is created or read: the rank count is
  ``A * B * C`` (the ``Loop time ... on N procs`` line counts ranks times threads, so it is
  not used for ranks);
* ``... CPU use with R MPI tasks x T OpenMP threads`` after each ``run``.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path

from segflow.engines.base import EngineError

_GRID = re.compile(r"^\s*(\d+) by (\d+) by (\d+) MPI processor grid", re.MULTILINE)
_THREADS = re.compile(r"^\s*using (\d+) OpenMP thread\(s\) per MPI task", re.MULTILINE)
_TASKS = re.compile(r"CPU use with (\d+) MPI tasks x (\d+) OpenMP threads")


class ParallelLayoutError(EngineError):
    """LAMMPS ran on a different number of MPI ranks or OpenMP threads than planned."""


@dataclass(frozen=True)
class Layout:
    """The parallel layout a LAMMPS log reports.

    ``grids``: every processor grid ``(A, B, C)`` in the log, in order; ``threads``: every
    OpenMP thread count (start-up line and per-run summaries); ``tasks``: the MPI task counts
    of the per-run summaries; ``starts``: how many times the log's start-up banner appears
    (independent serial copies writing one log each print it once).
    """

    grids: tuple[tuple[int, int, int], ...] = ()
    threads: tuple[int, ...] = ()
    tasks: tuple[int, ...] = ()
    starts: int = 0
    ranks: tuple[int, ...] = field(init=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "ranks", tuple(a * b * c for a, b, c in self.grids))


def read_layout(text: str) -> Layout:
    """Parse the parallel layout out of the text of a LAMMPS log."""
    grids = tuple((int(a), int(b), int(c)) for a, b, c in _GRID.findall(text))
    threads = [int(t) for t in _THREADS.findall(text)]
    tasks = []
    for r, t in _TASKS.findall(text):
        tasks.append(int(r))
        threads.append(int(t))
    starts = len(re.findall(r"^LAMMPS \(", text, re.MULTILINE))
    return Layout(grids=grids, threads=tuple(threads), tasks=tuple(tasks), starts=starts)


def layout_problem(layout: Layout, nprocs: int, omp_threads: int = 1,
                   launcher: str = "mpirun") -> str | None:
    """Why ``layout`` is not ``nprocs`` ranks x ``omp_threads`` threads, or None if it is.

    A log that has not printed its processor grid yet is not a problem (yet).
    """
    bad_ranks = sorted({r for r in (*layout.ranks, *layout.tasks) if r != nprocs})
    if bad_ranks:
        got = bad_ranks[0] if bad_ranks else 1
        msg = (f"LAMMPS ran on {got} MPI rank(s) per process (log: "
               f"{' / '.join(f'{a} by {b} by {c}' for a, b, c in layout.grids) or '?'} "
               f"MPI processor grid, {layout.starts} start-up banner(s)) but {nprocs} were "
               f"requested")
        if nprocs > 1 and got == 1:
            if launcher == "srun":
                msg += (": srun started independent serial copies, i.e. it ran without a PMI "
                        "plugin the MPI library understands. The MPICH of the 'mpich' wheel "
                        "needs PMI-2: add '--mpi=pmi2' to the launcher arguments (config key "
                        "mpi.launcher_args; profiles/slurm sets it) or ask the site to set "
                        "MpiDefault=pmi2 in slurm.conf ('srun --mpi=list' shows what exists)")
            else:
                msg += (f": {launcher} started independent serial copies; it probably belongs "
                        "to a different MPI library than the one LAMMPS was linked against "
                        "(use the mpich wheel's mpirun, launcher 'mpirun')")
        return msg
    bad_threads = sorted({t for t in layout.threads if t != omp_threads})
    if bad_threads:
        return (f"LAMMPS ran with {bad_threads[0]} OpenMP thread(s) per MPI rank but "
                f"{omp_threads} were requested: OMP_NUM_THREADS reached the engine from the "
                "environment (Snakemake exports the job's threads)")
    return None


def check_layout(log: str | Path, nprocs: int, omp_threads: int = 1,
                 launcher: str = "mpirun", *, require_grid: bool = True) -> Layout:
    """Raise :class:`ParallelLayoutError` unless the LAMMPS log at ``log`` shows ``nprocs``
    ranks with ``omp_threads`` OpenMP threads each; return the layout read.

    ``require_grid``: a finished run must have printed its processor grid; while a run is
    still starting (``False``) a log without one passes.
    """
    path = Path(log)
    try:
        text = path.read_text(errors="replace")
    except FileNotFoundError:
        text = ""
    layout = read_layout(text)
    problem = layout_problem(layout, nprocs, omp_threads, launcher)
    if problem is None and require_grid and not layout.grids:
        problem = f"the LAMMPS log {path} reports no MPI processor grid: cannot verify ranks"
    if problem is not None:
        raise ParallelLayoutError(problem)
    return layout


class LayoutGuard:
    """Watch a starting LAMMPS run's log for a wrong parallel layout (the driver's check).

    :meth:`poll` is cheap to call while the engine runs: it reads the log only until the first
    processor grid has been seen and checked. :meth:`final` checks the whole log of a finished
    run. On a mismatch both remove the run's restart checkpoints (a wrongly launched run wrote
    them, possibly several copies into one file) and raise :class:`ParallelLayoutError`.
    """

    def __init__(self, work: str | Path, nprocs: int, omp_threads: int = 1,
                 launcher: str = "mpirun", log: str = "log.lammps") -> None:
        self.work = Path(work)
        self.log = self.work / log
        self.nprocs = nprocs
        self.omp_threads = omp_threads
        self.launcher = str(launcher).split()[0] if str(launcher).split() else "mpirun"
        self.verified = False

    def _check(self, require_grid: bool) -> Layout:
        try:
            layout = check_layout(self.log, self.nprocs, self.omp_threads, self.launcher,
                                  require_grid=require_grid)
        except ParallelLayoutError:
            for name in ("restart.a", "restart.b"):
                (self.work / name).unlink(missing_ok=True)
            raise
        return layout

    def poll(self) -> None:
        """Raise if the log so far shows a wrong layout; stop reading once the grid passed."""
        if not self.verified:
            self.verified = bool(self._check(require_grid=False).grids)

    def final(self, returncode: int = 0) -> Layout:
        """Check the whole log of a finished run: one that exited cleanly (``returncode``
        0) must report its processor grid; a failed one only must not show a wrong layout."""
        return self._check(require_grid=returncode == 0)


__all__ = ["Layout", "LayoutGuard", "ParallelLayoutError", "check_layout", "layout_problem",
           "read_layout"]
