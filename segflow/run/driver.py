"""The run loop: a case run as a list of segments, each one engine invocation with trackers.

A run is a sequence of **segments**: the first one (the whole script from the settle stage, or
a resume from a checkpoint), then, for a ``run.steady`` case, one production chunk after
another, each continued from ``final.restart``, until the observable is steady, grows without
bound, the flow came to rest, or ``max_duration`` is reached. For each segment the loop starts
the engine (supervised: :mod:`segflow.run.supervision`), calls the trackers
(:mod:`segflow.run.trackers`) while it runs and after it ended, brings the outputs to the
case-folder contract and asks the judges whether another segment follows. ``run.json``
records every segment. The engine comes from the case's engine module
(:func:`segflow.engines.engine_for`); the box from the run's data file.
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import signal
import subprocess
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from segflow import __version__
from segflow.case import Case, Derived, derive
from segflow.engines import ENGINES, engine_for
from segflow.engines.base import EngineError
from segflow.h5io import write_text_atomic
from segflow.lock import LOCK, RunLock, write_state
from segflow.parallel import ParallelLayoutError
from segflow.provenance import provenance, to_json
from segflow.render import render_case, render_script, template_context
from segflow.run.checkpoints import CHECKPOINTS, CheckpointSums, ChecksumTracker
from segflow.run.errors import PhysicsFailure, RunInterrupted, RunRefused
from segflow.run.folder import (
    check_output_folder,
    check_run_args,
    clear,
    fingerprint,
    is_case_folder,
    prepare,
)
from segflow.run.outputs import ProgressFn, dedupe_thermo_header, read_box, trim_to_checkpoint
from segflow.run.supervision import Signals, Stop, start_supervised, stop_process
from segflow.run.trackers import (
    REST_KE_FRACTION,
    DeadlineTracker,
    LayoutTracker,
    ProgressTracker,
    Tracker,
    WatchdogTracker,
    chunk_cases,
    forget_chunks_from,
    next_chunk,
    notice,
    rest_verdict,
    steady_verdict,
)
from segflow.watchdog import Limits, WatchdogTrip


@dataclass
class Segment:
    """One engine invocation: the case it runs (its production ``duration``), the script, the
    checkpoint it continues from (``None``: step 0) and the steps it runs; ``record`` is what
    ``run.json`` says about it."""

    case: Case
    derived: Derived
    script: str
    resumed_from: tuple[str, int] | None
    steps: int
    command: list[str] = field(default_factory=list)
    t0: float = 0.0
    record: dict[str, Any] = field(default_factory=dict)

    @property
    def step_offset(self) -> int:
        return self.resumed_from[1] if self.resumed_from is not None else 0


@dataclass
class RunOptions:
    nprocs: int = 1
    launcher: str = "mpirun"
    overwrite: bool = False
    progress: ProgressFn | None = None
    progress_interval: float = 10.0
    timeout: float | None = None
    grace: float = 10.0


class Run:
    """The loop over the segments of one driver call on one locked ``.running`` folder."""

    def __init__(self, case: Case, derived: Derived, final: Path, work: Path,
                 base: dict[str, Any], lock: RunLock, sig: Signals, limits: Limits,
                 engine: Any, version: str, opts: RunOptions) -> None:
        self.case, self.derived, self.final, self.work = case, derived, final, work
        self.base, self.lock, self.sig, self.limits = base, lock, sig, limits
        self.engine, self.version, self.opts = engine, version, opts
        self.trackers: list[Tracker] = [
            WatchdogTracker(work, limits), LayoutTracker(work, opts.nprocs, opts.launcher),
            ChecksumTracker(work), DeadlineTracker(opts.timeout, engine.LABEL)]
        if opts.progress is not None:
            self.trackers.append(ProgressTracker(work, opts.progress, opts.progress_interval))
        self.steady: dict[str, Any] | None = None
        self.flow: dict[str, Any] = {}

    # ------------------------------------------------------------------ segments
    def first_segment(self, checkpoint: tuple[str, int] | None) -> Segment:
        """The whole script, or a resume from ``checkpoint``; afresh when the outputs
        before the checkpoint are damaged (a resume would leave a gap in them)."""
        if checkpoint is not None:
            # the inputs are functions of the case, whose hash the folder matched: written
            # again, a damaged copy cannot reach the resumed run or its record
            render_case(self.case, self.work)
            why = trim_to_checkpoint(self.work, checkpoint[1], self.derived.dump_every,
                                     self.derived.thermo_every)
            if not why:
                case, derived = self._chunk_of(checkpoint[1])
                forget_chunks_from(self.work, case.run.duration)
                return self._continued(case, derived, checkpoint)
            notice(f"{self.work}: {why}; starting afresh so that every frame is written once")
            clear(self.work)
            render_case(self.case, self.work)
        return Segment(self.case, self.derived, "in.segflow", None, self.derived.total_steps)

    def _chunk_of(self, step: int) -> tuple[Case, Derived]:
        """The production chunk (its case) a checkpoint at ``step`` belongs to: the first
        whose production stage reaches ``step`` (the case itself without ``run.steady``)."""
        for case in chunk_cases(self.case):
            derived = self.derived if case is self.case else derive(case)
            if step <= derived.run_steps:
                return case, derived
        raise RunRefused(f"checkpoint step {step} lies beyond the longest production run")

    def _continued(self, case: Case, derived: Derived, checkpoint: tuple[str, int]) -> Segment:
        """A segment continuing the production stage from ``checkpoint`` (file, step) of
        outputs already cut to it: the resume script rendered."""
        name, step = checkpoint
        write_text_atomic(self.work / "in.resume",
                          render_script(case, derived, read_box(self.work / "data.init"),
                                        restart_file=name))
        with open(self.work / "resumed.log", "a") as fh:
            fh.write(f"resumed from {name} at step {step}\n")
        return Segment(case, derived, "in.resume", checkpoint, derived.run_steps - step)

    def next_segment(self, seg: Segment) -> Segment | None:
        """After a finished segment: the judges decide whether a chunk follows."""
        self.flow = rest_verdict(seg.case, seg.derived, self.work)
        if self.flow["state"] == "came to rest":
            ke = self.flow["ke_per_grain_end"] / self.flow["ke_threshold"] * REST_KE_FRACTION
            notice(f"{seg.case.name}: came to rest at t = {self.flow['t_rest']:g} (kinetic "
                   f"energy per grain {ke:.2g} m g d, below {REST_KE_FRACTION:g} m g d of a "
                   "small grain): the flow stopped, this slope is below its flowing range")
        steady = steady_verdict(seg.case, self.work,
                                at_rest=self.flow["state"] == "came to rest")
        if steady is None:
            return None
        self.steady = steady["record"]
        if not steady["continue"]:
            return None
        longer = next_chunk(seg.case, steady["chunk"])
        end = seg.derived.run_steps
        why = trim_to_checkpoint(self.work, end, seg.derived.dump_every,
                                 seg.derived.thermo_every)
        if why:  # written by the segment that just ended: not a resume's damage
            raise EngineError(f"{self.work}: {why}")
        return self._continued(longer, derive(longer), ("final.restart", end))

    # ------------------------------------------------------------------ one segment
    def run_segment(self, seg: Segment) -> None:
        """Start the engine on ``seg`` and supervise it with the trackers to its end."""
        seg.command = self.engine.command(self.opts.nprocs, seg.script, self.opts.launcher)
        write_state(self.work, "running", self.base, driver_pid=os.getpid(),
                    resumed_from=None if seg.resumed_from is None else list(seg.resumed_from))
        for tracker in self.trackers:
            tracker.start(seg)
        seg.t0 = time.perf_counter()
        with open(self.work / "engine.stdout", "w") as out:
            proc = start_supervised(seg.command, self.work, self.engine.env(), stdout=out,
                                    stderr=subprocess.STDOUT)
            self.sig.pgid = proc.pid
            self.lock.set_engine(proc.pid)
            try:
                rc = self._supervise(proc, seg)
            except BaseException as err:
                stop_process(proc, self.opts.grace)
                self._failed(err)
                raise
            finally:
                self.sig.pgid = None
        wall = time.perf_counter() - seg.t0
        seg.record.update(resumed_from=None if seg.resumed_from is None else
                          {"file": seg.resumed_from[0], "step": seg.resumed_from[1]},
                          steps=seg.steps, wall_s=wall, duration=seg.case.run.duration)
        try:
            for tracker in self.trackers:
                tracker.end(seg, rc)
        except BaseException as err:
            self._failed(err)
            raise
        if rc != 0:
            tail = self.engine.log_errors(self.work)
            what = "lost atoms" if "Lost atoms" in tail else "engine error"
            write_state(self.work, "failed", self.base, failure={
                "what": what, "exit_code": rc, "log_tail": tail.splitlines()[-5:]})
            raise EngineError(f"{self.engine.LABEL} failed on case {seg.case.name} (exit code "
                              f"{rc}) in {self.work}:\n{tail}")
        dedupe_thermo_header(self.work / "thermo.tsv")
        # the engine's outputs -> the case-folder contract (LIGGGHTS: dump columns, contacts)
        self.engine.finish_outputs(self.work, seg.case, template_context(
            seg.case, seg.derived, read_box(self.work / "data.init")))
        CheckpointSums(self.work).poll(finished=True)

    def _supervise(self, proc: subprocess.Popen[Any], seg: Segment) -> int:
        while True:
            self.sig.check()
            try:
                rc = proc.wait(timeout=min(self.opts.progress_interval, 0.5))
            except subprocess.TimeoutExpired:
                pass
            else:
                self.sig.check()  # an engine that died of the forwarded signal: interrupted
                return rc
            self.sig.check()
            for tracker in self.trackers:
                tracker.poll(seg)

    def _failed(self, err: BaseException) -> None:
        """Mark the folder failed for a tracker's verdict (a signal is no failure)."""
        if isinstance(err, ParallelLayoutError):
            write_state(self.work, "failed", self.base,
                        failure={"what": "parallel layout", "message": str(err)})
        elif isinstance(err, WatchdogTrip):
            write_state(self.work, "failed", self.base, failure=err.detail)
            raise PhysicsFailure(err.detail["message"] + f" (folder {self.work} marked "
                                 "failed)", err.detail) from None

    # ------------------------------------------------------------------ the whole run
    def execute(self, checkpoint: tuple[str, int] | None) -> Path:
        segments: list[Segment] = []
        seg: Segment | None = self.first_segment(checkpoint)
        while seg is not None:
            self.run_segment(seg)
            segments.append(seg)
            seg = self.next_segment(seg)
        return self.finish(segments)

    def finish(self, segments: list[Segment]) -> Path:
        """Write ``run.json``, the engine into ``case.json``, and rename the folder."""
        last = segments[-1]
        records = [s.record for s in segments]
        record = provenance(
            json.loads((self.work / "case.json").read_text())["case"],
            engine={"name": self.case.engine, "version": self.version,
                    "command": last.command, "nprocs": self.opts.nprocs},
            stage="dem",
        )
        resumed = records[0]["resumed_from"]  # where this driver call began (None: step 0)
        record["run"] = {
            "wall_s": sum(r["wall_s"] for r in records),
            "total_steps": last.derived.total_steps,
            "steps_run": sum(r["steps"] for r in records),
            "segments": records, "atoms": last.derived.n_flowing, "status": "finished",
            "case_hash": self.base["case_hash"],
            "watchdog": {"max_ke_per_grain": max(r["max_ke_per_grain"] for r in records),
                         "ke_per_grain_limit": self.limits.ke_per_grain,
                         "max_overlap_lower_bound_d": max(
                             r["max_overlap_lower_bound_d"] for r in records),
                         "overlap_limit_d": self.limits.overlap},
            "resumed_from": resumed, "flow": self.flow}
        if self.steady is not None:
            record["run"]["steady"] = self.steady
        write_text_atomic(self.work / "run.json", to_json(record))
        # record the engine in case.json for the post-processing
        cj = json.loads((self.work / "case.json").read_text())
        cj["engine"] = {"name": self.case.engine, "version": self.version}
        if self.steady is not None:
            cj["steady"] = self.steady
        write_text_atomic(self.work / "case.json", json.dumps(cj, indent=2))
        write_state(self.work, "finished", self.base)
        if self.final.exists():
            if not (self.opts.overwrite and is_case_folder(self.final)):
                raise RunRefused(f"{self.final} appeared during the run and is not replaceable")
            shutil.rmtree(self.final)
        self.lock.release()
        self.work.rename(self.final)
        if self.opts.progress is not None:
            total, wall = last.steps, last.record["wall_s"]
            self.opts.progress({"name": self.case.name, "stage": "finished", "done": total,
                                "total": total, "fraction": 1.0,
                                "rate": total / wall if wall > 0 else 0.0, "eta_s": 0.0})
        return self.final


def run_case(
    case: Case,
    folder: str | Path,
    *,
    nprocs: int = 1,
    launcher: str = "mpirun",
    overwrite: bool = False,
    resume: bool = False,
    restart_fresh: bool = False,
    changed_case: str = "refuse",
    progress: ProgressFn | None = None,
    progress_interval: float = 10.0,
    timeout: float | None = None,
    verify_timeout: float | None = None,
    grace: float = 10.0,
) -> Path:
    """Render ``case`` and run it with its engine on ``nprocs`` ranks into ``folder``.

    The run happens in ``<folder>.running/``, bound to the case: its ``segflow-state.json``
    records the hash of the validated case and the engine version, and ``segflow.lock`` the
    driver (a second run on the folder is refused while that driver lives).

    * ``resume=True`` continues a partial run from its newest checkpoint that reads in a
      separate process within ``verify_timeout`` s (default: scaled with the file's size,
      :func:`segflow.run.checkpoints.verify_timeout`); outputs written after it are cut.
      Without a usable checkpoint the case starts afresh.
    * ``resume=False``: a folder holding checkpoints is refused (never deleted silently) unless
      ``restart_fresh=True``, which discards it and starts over.
    * A folder of a *different* case (or engine version) is refused, naming the fields that
      differ, or with ``changed_case="set-aside"`` renamed to
      ``<folder>.running.stale-<hash>`` before a fresh start (:mod:`segflow.run.folder`).
    * SIGTERM, SIGINT and SIGHUP are forwarded to the engine's (or the checkpoint verifier's)
      process group; the driver waits for it (``grace`` s, then SIGKILL), marks the folder
      ``interrupted`` and raises :class:`RunInterrupted`. Both die with the driver too.
    * Physics watchdogs (:mod:`segflow.watchdog`) stop a run that blows up and raise
      :class:`PhysicsFailure`; the folder is marked ``failed`` with what, when and why.

    ``launcher`` starts the MPI ranks (``mpirun``, ``srun``, ``mpiexec``; see
    :func:`segflow.engines.lammps.engine_command`). Returns the finished folder. Raises
    :class:`EngineError` (with the tail of the engine log) when the engine fails; the partial
    run is left in ``<folder>.running`` for inspection and the final folder is not created.
    """
    check_run_args(nprocs, launcher, timeout, progress_interval, verify_timeout, changed_case)
    final = Path(folder)
    check_output_folder(final, overwrite)
    if resume and restart_fresh:
        raise RunRefused("resume and restart_fresh exclude each other")
    derived = derive(case)  # validation before anything is written or started
    engine = engine_for(case)
    if case.run.steady is not None and not engine.CONTINUES:
        able = ", ".join(repr(n) for n, mod in ENGINES.items() if mod.CONTINUES)
        raise RunRefused(f"run.steady (continue from final.restart until steady) is "
                         f"implemented for engine {able} only, not {case.engine!r}")
    work = final.with_name(final.name + ".running")
    version = engine.version()
    fp = fingerprint(case, version)
    limits = Limits.from_case(case, derived)
    opts = RunOptions(nprocs=nprocs, launcher=launcher, overwrite=overwrite, progress=progress,
                      progress_interval=progress_interval, timeout=timeout, grace=grace)
    with Signals() as sig:
        existed = work.is_dir() and any(p.name != LOCK for p in work.iterdir())
        lock = RunLock(work)
        lock.acquire()
        base = {**fp, "folder": str(final), "segflow": __version__}
        try:
            checkpoint = prepare(work, case, derived, fp, existed, lock, resume=resume,
                                 restart_fresh=restart_fresh, changed_case=changed_case,
                                 verify_timeout=verify_timeout, engine=engine, notice=notice,
                                 check=sig.check)
            sig.check()
            run = Run(case, derived, final, work, base, lock, sig, limits, engine, version, opts)
            return run.execute(checkpoint)
        except Stop as stop:
            name = signal.Signals(stop.signum).name
            with contextlib.suppress(OSError):
                CheckpointSums(work).poll()
            ckpts = [n for n in CHECKPOINTS if (work / n).exists()]
            write_state(work, "interrupted", base, signal=name, checkpoints=ckpts,
                        resume_with="segflow run --resume (or run_case(..., resume=True))")
            raise RunInterrupted(
                f"run of {case.name} stopped by {name}; the engine was stopped and {work} is "
                + ("resumable (segflow run --resume)" if ckpts else
                   "kept (no checkpoint yet: a rerun starts afresh)"), stop.signum) from None
        finally:
            lock.release(remove=lock.held and work.exists())


__all__ = ["Run", "RunOptions", "Segment", "run_case"]
