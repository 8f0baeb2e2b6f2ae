"""Fixtures for the workflow tests: run snakemake in a scratch folder."""

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
SNAKEMAKE = Path(sys.executable).with_name("snakemake")
TINY = Path(__file__).with_name("tiny.yaml")


def snakemake(workdir, *args, timeout=600):
    """Run snakemake on the repository's Snakefile in ``workdir``; return the CompletedProcess."""
    exe = str(SNAKEMAKE) if SNAKEMAKE.exists() else shutil.which("snakemake")
    cmd = [exe, "-s", str(ROOT / "Snakefile"), "--directory", str(workdir), *map(str, args)]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, cwd=workdir)


@pytest.fixture(scope="session")
def tiny_campaign(tmp_path_factory):
    """The tiny campaign run for real (every stage); returns its working directory."""
    work = tmp_path_factory.mktemp("tiny")
    proc = snakemake(work, "--configfile", TINY, "--cores", "2", "-q")
    if proc.returncode != 0:
        pytest.fail(f"tiny campaign failed:\n{proc.stdout[-4000:]}\n{proc.stderr[-4000:]}")
    return work
