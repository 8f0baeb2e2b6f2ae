"""The paper-scale campaign (config/paper.yaml) resolved under the SLURM profile, end to end
short of submitting: Snakemake's dry run with profiles/slurm (the slurm executor plugin loaded;
a dry run queries no scheduler, so no running SLURM is needed) sizes every DEM job, every case
renders an engine script, and the bill (benchmarks/paper_bill.py, what docs/cluster.md quotes)
adds up to what `segflow presets` and the dry run's own cost lines say.
"""

from __future__ import annotations

import math
import re
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from benchmarks.paper_bill import bill
from segflow.cost import COST_FACTOR
from segflow.cost import GHOST_COST as COST_GHOST

ROOT = Path(__file__).resolve().parents[2]
PAPER = ROOT / "config" / "paper.yaml"
PROFILE = ROOT / "profiles" / "slurm"

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def paper_bill(tmp_path_factory):
    pytest.importorskip("snakemake_executor_plugin_slurm",
                        reason="snakemake-executor-plugin-slurm is not installed "
                        "(pip install -e .[cluster])")
    out = tmp_path_factory.mktemp("render")
    return bill(PAPER, PROFILE, render=out), out


def _presets_core_hours() -> dict[str, float]:
    """`segflow presets`' core-hours column (2 significant digits) per preset."""
    exe = Path(sys.executable).with_name("segflow")
    text = subprocess.run([str(exe), "presets"], capture_output=True, text=True, check=True,
                          timeout=120).stdout
    head, *rows = text.split("\n\n")[0].splitlines()
    end = head.index("core-h") + len("core-h")  # a right-aligned column
    return {r.split()[0]: float(r[:end].split()[-1]) for r in rows}


def test_every_case_renders_and_every_dem_job_is_sized(paper_bill):
    b, out = paper_bill
    cfg = yaml.safe_load(PAPER.read_text())
    assert len(b["jobs"]) == len(cfg["cases"]) + sum(
        len(s.get("rows") or (ROOT / s["table"]).read_text().strip().splitlines()[1:])
        for s in cfg["sweeps"].values())
    # the campaign's DEM jobs are exactly the rebuilt cases, each rendered
    assert sorted(r["case"] for r in b["jobs"]) == b["dem_jobs_in_dry_run"]
    max_rt = cfg["mpi"]["max_runtime"]
    for r in b["jobs"]:
        script = (out / r["case"] / "in.segflow").read_text()
        assert "run" in script and (out / r["case"] / "data.init").stat().st_size > 0
        # its grains and steps are those of the dry run's cost line
        assert r["dry_run_line"][:2] == (r["grains"], r["steps"]), r["case"]
        # ranks: ceil(grains / atoms_per_task) up to max_tasks; an MPI launcher iff > 1
        want = min(cfg["mpi"]["max_tasks"], -(-r["grains"] // cfg["mpi"]["atoms_per_task"]))
        assert r["tasks"] == r["threads"] == max(1, want), r["case"]
        assert (r["mpi"] == "srun --mpi=pmi2") == (r["tasks"] > 1), r["case"]
        # memory: the job's overhead + per rank + per thousand grains (schema defaults)
        assert r["mem_mb"] == int(600 + 80 * r["tasks"] + 20.0 * r["grains"] / 1000)
        # a time limit within the partition's, longer on the resubmission (capped)
        assert 5 <= r["runtime_min"] <= max_rt
        assert r["runtime_min_attempt2"] == min(max_rt, 2 * r["runtime_min"])


def test_every_job_finishes_within_its_restart_chain(paper_bill):
    """At COST_FACTOR x its estimated wall time, a job fits its time limits within
    retries + 1 attempts, and every job writes checkpoints (a job killed at its limit
    resumes instead of starting over; the campaign turns them on for the DEM chute study,
    whose preset has none)."""
    b, _ = paper_bill
    assert b["retries"] >= 1
    for r in b["jobs"]:
        assert r["attempts"] is not None and r["attempts"] <= b["retries"] + 1, r
        assert r["checkpoint_every_steps"] > 0, r["case"]
        # the first limit covers the estimate itself (no job is planned to be killed)
        assert r["runtime_min"] >= 60.0 * r["wall_hours"], r["case"]


def test_the_bill_adds_up_to_the_presets_and_the_dry_run_totals(paper_bill):
    b, _ = paper_bill
    presets = _presets_core_hours()
    same = [r for r in b["jobs"] if r["same_as_preset"]]
    assert {r["preset"] for r in same} >= {"chute-dem-segregation", "chute-coupled-ngf",
                                          "annular-coupled-ngf"}
    for r in same:
        # segflow presets prints 2 significant digits
        assert float(f"{r['core_hours_1rank']:.2g}") == presets[r["preset"]], r["case"]
    for r in b["jobs"]:
        assert r["dry_run_line"][2] == pytest.approx(r["core_hours_1rank"], rel=5e-3)
    t, dry = b["totals"], b["dry_run_total"]
    assert dry["runs"] == t["runs"] == len(b["jobs"])
    assert t["core_hours_1rank"] == pytest.approx(dry["core_hours"], rel=5e-3)
    assert t["dump_gb"] == pytest.approx(dry["dump_gb"], rel=5e-3)
    # at its ranks each job pays every rank's fixed per-step cost and its halo on top of the
    # 1-rank figure
    assert t["core_hours"] >= t["core_hours_1rank"]
    for r in b["jobs"]:
        assert r["core_hours"] >= r["core_hours_1rank"] * (
            1 + COST_GHOST * r["ghost_fraction"]) * (1 - 1e-9), r["case"]
    assert t["peak_ranks"] == sum(r["tasks"] for r in b["jobs"])


def test_the_bill_command_prints_the_total_that_docs_cluster_quotes(paper_bill):
    """docs/cluster.md quotes the command and its total line; they must agree."""
    b, _ = paper_bill
    doc = (ROOT / "docs" / "cluster.md").read_text()
    assert "python benchmarks/paper_bill.py" in doc
    m = re.search(r"total: (\d+) DEM jobs, ~([\d.]+) core-hours at their ranks", doc)
    assert m and int(m[1]) == b["totals"]["runs"]
    assert float(m[2]) == pytest.approx(b["totals"]["core_hours"], rel=5e-3)


def test_a_run_longer_than_the_partition_limit_becomes_a_chain_of_attempts(tmp_path):
    """With a 4 h partition limit the annular cell (~9.7 h at its 40 ranks, ~14.5 h at
    COST_FACTOR x that) asks 240 min on every attempt and needs a chain of attempts, each
    resuming from the last checkpoint and repeating up to one checkpoint interval: more than
    the profile's retries cover, which the bill names."""
    pytest.importorskip("snakemake_executor_plugin_slurm")
    cfg = yaml.safe_load(PAPER.read_text())
    cfg["mpi"]["max_runtime"] = 240
    path = tmp_path / "paper.yaml"
    path.write_text(yaml.safe_dump(cfg))
    b = bill(path, PROFILE)
    ann = next(r for r in b["jobs"] if r["case"] == "annular")
    assert ann["runtime_min"] == ann["runtime_min_attempt2"] == 240
    need = COST_FACTOR * 60.0 * ann["wall_hours"]
    ckpt = ann["checkpoint_every_steps"] * 60.0 * ann["wall_hours"] / ann["steps"]
    assert 0 < ckpt < 240 < need
    assert ann["attempts"] == 1 + math.ceil((need - 240) / (240 - ckpt)) > b["retries"] + 1
    assert "annular" in b["totals"]["beyond_retries"]
    for r in b["jobs"]:
        assert r["runtime_min"] <= 240
        if r["case"] not in b["totals"]["beyond_retries"]:
            assert r["attempts"] <= b["retries"] + 1
