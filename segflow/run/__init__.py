"""Run a rendered case with its DEM engine (serial or MPI) into a case folder, with progress.

A case folder, once finished, holds:

* ``in.segflow``, ``data.init``, ``case.json`` — the rendered input and its description;
* ``log.lammps`` — the engine log; ``thermo.tsv`` — thermo output as a tab-separated table;
* ``particles.dump``, ``contacts.dump`` — particle and contact dumps at the output cadence;
* ``final.restart`` (and ``restart.a``/``restart.b`` checkpoints when enabled);
* ``run.json`` — provenance (case, engine and version, segflow version), timings, the
  segments run, the flow's state (``flow.state``: flowing, came to rest, driven) and status.

The run happens in ``<folder>.running/`` and the folder is renamed to its final name only when
the engine finished cleanly, so a failed or killed run never leaves a folder that a later stage
could mistake for a finished one. A rerun refuses to overwrite a finished folder unless asked,
and ``overwrite`` only ever replaces a folder that segflow wrote.

While running, ``<folder>.running/`` holds ``segflow.lock`` (the driver: pid, host, start time,
the engine's process group) and ``segflow-state.json`` (the case hash, case and engine version
the folder is bound to, and ``state``: ``running``, ``interrupted`` or ``failed`` with what,
when and the likely cause).

The package: :mod:`~segflow.run.driver` (the loop over segments), :mod:`~segflow.run.trackers`
(watchdog, layout check, deadline, progress; the rest and steady judges),
:mod:`~segflow.run.checkpoints` (checksums and the bounded verifier),
:mod:`~segflow.run.supervision` (process groups, parent death, signals),
:mod:`~segflow.run.folder` (output folder, case binding, resume or refusal) and
:mod:`~segflow.run.outputs` (thermo table, dump trimming, box, progress printing).
"""

from __future__ import annotations

from segflow.engines.base import EngineError
from segflow.run.checkpoints import (
    SUMS,
    CheckpointSums,
    latest_checkpoint,
    restart_step,
    verify_checkpoint,
    verify_timeout,
)
from segflow.run.driver import Run, Segment, run_case
from segflow.run.errors import PhysicsFailure, RunInterrupted, RunRefused
from segflow.run.folder import (
    binding_differences,
    check_output_folder,
    check_run_args,
    fingerprint,
    is_case_folder,
)
from segflow.run.outputs import (
    ProgressFn,
    dedupe_thermo_header,
    print_progress,
    read_box,
    thermo_table,
    trim_dump,
    trim_thermo,
)
from segflow.run.trackers import RUNAWAY_OBSERVABLES, rest_verdict, steady_verdict

# the names the dump-integrity tests import
_trim_dump = trim_dump
_trim_thermo = trim_thermo
_dedupe_thermo_header = dedupe_thermo_header

__all__ = ["RUNAWAY_OBSERVABLES", "SUMS", "CheckpointSums", "EngineError", "PhysicsFailure",
           "ProgressFn", "Run", "RunInterrupted", "RunRefused", "Segment",
           "binding_differences", "check_output_folder", "check_run_args",
           "dedupe_thermo_header", "fingerprint", "is_case_folder", "latest_checkpoint",
           "print_progress", "read_box", "rest_verdict", "restart_step", "run_case",
           "steady_verdict", "thermo_table", "trim_dump", "trim_thermo", "verify_checkpoint",
           "verify_timeout"]
