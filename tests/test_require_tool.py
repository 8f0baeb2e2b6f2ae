"""The CI guard of the real parts (tests/conftest.py): a missing LIGGGHTS, SLURM or Chromium
skips a test locally with the reason and the install hint, and fails it under ``CI=true``."""

from __future__ import annotations

import importlib.util
from pathlib import Path
from types import SimpleNamespace

import pytest

# tests/conftest.py by path: several folders of the suite have a conftest.py, so the name
# "conftest" alone may be another one
_spec = importlib.util.spec_from_file_location(
    "segflow_tests_conftest", Path(__file__).with_name("conftest.py"))
conftest = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(conftest)


@pytest.mark.parametrize("ci", ["true", "1", "TRUE", "yes"])
def test_missing_tool_fails_under_ci(ci, monkeypatch, require_tool):
    monkeypatch.setenv("CI", ci)
    with pytest.raises(pytest.fail.Exception) as err:
        require_tool("liggghts", "no liggghts executable")
    msg = str(err.value)
    assert "CI=true" in msg and "no liggghts executable" in msg
    assert "apt-get install liggghts" in msg  # the install hint


@pytest.mark.parametrize("ci", [None, "", "false", "0"])
def test_missing_tool_skips_locally_with_the_reason(ci, monkeypatch, require_tool):
    if ci is None:
        monkeypatch.delenv("CI", raising=False)
    else:
        monkeypatch.setenv("CI", ci)
    with pytest.raises(pytest.skip.Exception) as err:
        require_tool("slurm", "SLURM/munge not installed")
    msg = str(err.value)
    assert "slurm missing: SLURM/munge not installed" in msg
    assert "apt-get install slurm-wlm munge" in msg


def test_present_tool_neither_skips_nor_fails(monkeypatch, require_tool):
    monkeypatch.setenv("CI", "true")
    assert require_tool("chromium", None) is None


def test_requires_mark_runs_the_check_of_the_named_tool(monkeypatch):
    """The ``requires`` mark asks the tool's own check: missing -> CI failure / local skip."""
    monkeypatch.setitem(conftest.CHECKS, "chromium", lambda: "no chromium on PATH")
    mark = pytest.mark.requires("chromium").mark
    item = SimpleNamespace(iter_markers=lambda name: [mark] if name == "requires" else [])
    monkeypatch.setenv("CI", "true")
    with pytest.raises(pytest.fail.Exception, match="no chromium on PATH"):
        conftest.pytest_runtest_setup(item)
    monkeypatch.delenv("CI")
    with pytest.raises(pytest.skip.Exception, match="apt-get install chromium"):
        conftest.pytest_runtest_setup(item)
    monkeypatch.setitem(conftest.CHECKS, "chromium", lambda: None)
    conftest.pytest_runtest_setup(item)  # present: the test runs
