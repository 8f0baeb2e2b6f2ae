"""Shared test helpers: a real part that is missing skips locally and fails under CI.

LIGGGHTS, a one-node SLURM (slurm-wlm + munge) and Chromium are real parts the suite runs
when they are installed. On a developer's machine a missing one skips its tests with the
reason and the install hint; under ``CI=true`` (``.ci/run`` sets it) the same absence is a
failure with the hint, so a green CI run proves that every real part ran.

Use ``@pytest.mark.requires("liggghts")`` (or ``"chromium"``) on a test or module, or the
``require_tool`` fixture where the reason is known only at run time (the SLURM cluster).
"""

from __future__ import annotations

import os
import shutil
from collections.abc import Callable

import pytest

#: how to install each real part (the message of a skip or a CI failure)
HINTS = {
    "liggghts": "apt-get install liggghts (Debian/Ubuntu, LIGGGHTS-PUBLIC 3.8.0)",
    "slurm": "apt-get install slurm-wlm munge, as root",
    "chromium": "apt-get install chromium",
}


def _liggghts_missing() -> str | None:
    from segflow.engines import liggghts

    return None if liggghts.available() else "no liggghts executable (PATH, /usr/bin)"


def _chromium_missing() -> str | None:
    names = ("chromium", "chromium-browser", "google-chrome")
    return None if any(shutil.which(n) for n in names) else "no chromium on PATH"


#: the tools a ``requires`` mark can name, each with its check (None: present)
CHECKS: dict[str, Callable[[], str | None]] = {
    "liggghts": _liggghts_missing,
    "chromium": _chromium_missing,
}


def in_ci() -> bool:
    """True under a CI run (``CI`` set to true, 1 or yes, as CI services and .ci/run do)."""
    return os.environ.get("CI", "").strip().lower() in ("true", "1", "yes")


def require_tool(name: str, reason: str | None, hint: str | None = None) -> None:
    """Nothing when ``reason`` is None (the tool is there); else skip the test with the reason
    and the install hint, or fail it under CI."""
    if reason is None:
        return
    msg = f"{name} missing: {reason}; install: {hint or HINTS.get(name, '?')}"
    if in_ci():
        pytest.fail(f"CI=true and a real part is missing ({msg})", pytrace=False)
    pytest.skip(msg)


@pytest.fixture(scope="session", name="require_tool")
def _require_tool_fixture() -> Callable[..., None]:
    """:func:`require_tool` for tests whose reason is known only when they run."""
    return require_tool


def pytest_configure(config: pytest.Config) -> None:
    config.addinivalue_line(
        "markers", "requires(name): needs the real tool NAME (liggghts, chromium): skipped "
        "without it, failed without it under CI=true")


def pytest_runtest_setup(item: pytest.Item) -> None:
    for mark in item.iter_markers("requires"):
        name = mark.args[0]
        require_tool(name, CHECKS[name]())
