"""The protocol every DEM engine module follows, and how validation asks it.

An engine is one module in :mod:`segflow.engines` (``lammps.py``, ``liggghts.py``) that
provides, at module level:

* ``NAME`` (the ``engine:`` value of a case), ``LABEL`` (how messages name it),
  ``INSTALL_HINT`` (what to do when missing);
* ``CELLS`` and ``CONTACT_MODELS``: the cell kinds and contact laws it runs *correctly*
  (the capabilities table of the README);
* discovery and start-up: ``available()``, ``binary()``, ``env()`` (the subprocess
  environment), ``version()``, ``command(nprocs, script, launcher)``;
* ``refusal(case)``: ``None`` when it can run the case, else ``(field, reason, value,
  alternative)`` — checked during validation (:func:`check_engine`), before anything is
  rendered or started;
* rendering: ``template_name(case)`` and ``template_context(case, base)`` (the
  engine-specific part added to the engine-independent context);
* outputs: ``finish_outputs(folder, case, base)`` brings a finished run folder to the
  case-folder contract (dumps, thermo table) that :mod:`postprocess` reads;
* ``log_errors(folder)``: the error lines and tail of a failed run's log;
* continuation: ``CHECKPOINTS`` (its scripts write ``restart.a``/``restart.b`` that
  ``verify_command(name)`` reads back in a separate process, printing ``SEGFLOW_STEP <step>``
  from the script :data:`VERIFY_SCRIPT` on its standard input) and ``CONTINUES`` (a finished
  run continues from ``final.restart``, which ``run.steady`` needs).

The run driver (:mod:`segflow.run`) asks the engine module for all of these and names no
engine itself.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Protocol

from segflow.schema import CaseError

#: what a restart check feeds the engine on standard input (``f``: the file, set by
#: ``-var f``): read the file and print the step it holds
VERIFY_SCRIPT = "read_restart ${f}\nprint \"SEGFLOW_STEP $(step)\"\n"


class EngineError(RuntimeError):
    """An engine is missing, failed to start, or failed during a run."""


class Engine(Protocol):
    NAME: str
    LABEL: str
    INSTALL_HINT: str
    CHECKPOINTS: bool
    CONTINUES: bool
    CELLS: tuple[str, ...]
    CONTACT_MODELS: tuple[str, ...]

    def available(self) -> bool: ...

    def binary(self) -> Path: ...

    def env(self) -> dict[str, str]: ...

    def version(self) -> str: ...

    def command(self, nprocs: int, script: str = ..., launcher: str = ...) -> list[str]: ...

    def refusal(self, case: Any) -> tuple[str, str, Any, str] | None: ...

    def template_name(self, case: Any) -> str: ...

    def template_context(self, case: Any, base: dict[str, Any]) -> dict[str, Any]: ...

    def finish_outputs(self, folder: Path, case: Any, base: dict[str, Any]) -> None: ...

    def verify_command(self, name: str) -> list[str]: ...

    def log_errors(self, folder: Path, n: int = ...) -> str: ...


def check_engine(engine: Any, case: Any) -> None:
    """Raise :class:`CaseError` when ``engine`` cannot run ``case`` correctly.

    The message names the field, its value, the reason and the alternative.
    """
    got = engine.refusal(case)
    if got is None:
        return
    field, reason, value, alternative = got
    raise CaseError(f"invalid case description: field '{field}' = {value!r}: engine "
                    f"'{engine.NAME}' cannot run this case correctly: {reason}; {alternative}")


def log_tail(folder: Path, n: int = 25) -> str:
    """The last ``ERROR`` lines and the tail of a run's ``log.lammps`` (else its stdout):
    both engines write their log under that name."""
    for name in ("log.lammps", "engine.stdout"):
        p = folder / name
        if p.exists():
            lines = p.read_text(errors="replace").splitlines()
            errs = [ln for ln in lines if "ERROR" in ln]
            return "\n".join((errs[-3:] if errs else []) + lines[-n:])
    return "(no log written)"


def generic_refusal(engine: Any, case: Any) -> tuple[str, str, Any, str] | None:
    """The capability-table part of a refusal: cell kind and contact law."""
    kind = case.cell.kind
    if kind not in engine.CELLS:
        return ("cell.kind", f"no {engine.NAME} template for this cell; it runs "
                + ", ".join(engine.CELLS), kind, "choose another engine or cell kind")
    if case.contact.model not in engine.CONTACT_MODELS:
        return ("contact.model", f"{engine.NAME} runs contact laws "
                + ", ".join(engine.CONTACT_MODELS), case.contact.model,
                "choose another engine or contact law")
    return None
