"""The DEM rule's scheduler requests: the time limit of a resubmitted job.

A job killed at its time limit comes back (Snakemake ``--retries``) with
``mpi.retry_runtime_factor ** (attempt - 1)`` times its first limit, rounded up to whole
minutes (what SLURM takes). Checked on the rule's real resources in a Snakemake dry run at a
given attempt; tests/cluster/test_slurm.py checks the limits a real SLURM recorded.
"""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]
CAMPAIGN = ROOT / "tests" / "cluster" / "campaign.yaml"


def _dry_run_runtimes(tmp_path: Path, attempt: int, **mpi) -> dict[str, int]:
    cfg = yaml.safe_load(CAMPAIGN.read_text())
    cfg["mpi"].update(mpi)
    (tmp_path / "campaign.yaml").write_text(yaml.safe_dump(cfg))
    exe = Path(sys.executable).with_name("snakemake")
    proc = subprocess.run(
        [str(exe), "-s", str(ROOT / "Snakefile"), "--directory", str(tmp_path),
         "--configfile", str(tmp_path / "campaign.yaml"), "-n", "--attempt", str(attempt),
         "--", "results/dem/one", "results/dem/two"],
        capture_output=True, text=True, timeout=300, cwd=tmp_path)
    text = proc.stdout + proc.stderr
    assert proc.returncode == 0, text[-3000:]
    out = {}
    for block in text.split("\nrule dem:")[1:]:
        case = re.search(r"wildcards: case=(\w+)", block).group(1)
        out[case] = int(re.search(r"\bruntime=(\d+)", block).group(1))
    return out


def test_a_resubmitted_dem_job_asks_the_factor_to_the_attempt_times_its_limit(tmp_path):
    # both tiny cases' estimates are far below min_runtime: attempt 1 asks 3 minutes; attempt 3
    # asks 3 x 2.5^2 = 18.75 -> 19 (linear growth would give 9)
    assert _dry_run_runtimes(tmp_path, 3, min_runtime=3, retry_runtime_factor=2.5) == {
        "one": 19, "two": 19}
