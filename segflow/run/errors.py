"""How a run ends when it does not finish: refused, interrupted, stopped by the physics."""

from __future__ import annotations

from typing import Any

from segflow.engines.base import EngineError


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



__all__ = ["EngineError", "PhysicsFailure", "RunInterrupted", "RunRefused"]
