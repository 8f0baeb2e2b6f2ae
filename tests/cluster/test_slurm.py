"""The campaign through a real SLURM scheduler (one node on this machine) with the project's
profile: 1-rank and 2-rank DEM jobs, a non-MPI job, the parallel-layout guard under
``MpiDefault=none``, and a DEM job resubmitted after its time limit.

Skipped, with the reason, where SLURM and munge are not installed or the test is not root
(``.ci/run`` installs ``slurm-wlm`` and ``munge`` when apt can).
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from segflow.case import load_case
from segflow.parallel import read_layout
from segflow.presets import preset
from segflow.run import run_case, thermo_table

from .onenode import OneNodeSlurm, unavailable_reason

ROOT = Path(__file__).resolve().parents[2]
CAMPAIGN = Path(__file__).with_name("campaign.yaml")
PROFILE = ROOT / "profiles" / "slurm"
SNAKEMAKE = Path(sys.executable).with_name("snakemake")

pytestmark = [pytest.mark.cluster, pytest.mark.dem]


def _skip_reason() -> str | None:
    reason = unavailable_reason()
    if reason is None:
        try:
            import snakemake_executor_plugin_slurm  # noqa: F401
        except ImportError:
            reason = "snakemake-executor-plugin-slurm is not installed (pip install -e .[cluster])"
    return reason


@pytest.fixture(scope="module")
def cluster(tmp_path_factory):
    """A running one-node cluster with MpiDefault=pmi2 and the profile's partition name."""
    reason = _skip_reason()
    if reason:
        pytest.skip(f"cluster test skipped: {reason}")
    partition = yaml.safe_load((PROFILE / "config.yaml").read_text())[
        "default-resources"]["slurm_partition"]
    with OneNodeSlurm(tmp_path_factory.mktemp("slurm"), mpi_default="pmi2",
                      partition=partition) as c:
        yield c


def run_snakemake(cluster, workdir, *args, campaign=CAMPAIGN, timeout=600):
    """snakemake --executor slurm (the project's profile) on ``campaign`` in ``workdir``."""
    cmd = [str(SNAKEMAKE), "-s", str(ROOT / "Snakefile"), "--directory", str(workdir),
           "--workflow-profile", str(PROFILE), "--configfile", str(campaign),
           "--latency-wait", "5", "--slurm-init-seconds-before-status-checks", "1",
           "--seconds-between-status-checks", "2", *map(str, args)]
    try:
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout,
                              cwd=workdir, env=cluster.env)
    except subprocess.TimeoutExpired as err:
        pytest.fail(f"snakemake on SLURM did not finish in {timeout} s:\n"
                    f"{(err.stderr or b'')[-3000:]!r}\n{cluster.log_tail()}")
    return proc


def submitted_jobs(text: str) -> dict[str, str]:
    """SLURM job id -> rule, from Snakemake's log of a SLURM run."""
    rule_of = {}  # Snakemake job id -> rule
    rule = None
    for line in text.splitlines():
        m = re.match(r"\s*(?:local)?rule (\w+):", line)
        if m:
            rule = m.group(1)
        m = re.match(r"\s+jobid: (\d+)", line)
        if m and rule:
            rule_of[m.group(1)] = rule
    return {slurm: rule_of[job] for job, slurm in
            re.findall(r"Job (\d+) has been submitted with SLURM jobid (\d+)", text)}


def test_campaign_jobs_run_through_slurm_and_match_a_local_run(cluster, tmp_path):
    work = tmp_path / "campaign"
    work.mkdir()
    targets = ["results/dem/one", "results/dem/two", "results/fields/one.h5"]
    proc = run_snakemake(cluster, work, "--", *targets)
    text = proc.stdout + proc.stderr
    assert proc.returncode == 0, text[-5000:] + "\n" + cluster.log_tail()

    # every job Snakemake submitted is in the scheduler's records, COMPLETED, and the
    # 2-rank DEM job was allocated two CPUs (--ntasks=2 --cpus-per-task=1)
    jobs = submitted_jobs(text)
    assert sorted(jobs.values()) == ["dem", "dem", "fields"], text[-3000:]
    records = {r["JobId"]: r for r in cluster.records()}
    for jid, rule in jobs.items():
        assert records[jid]["JobState"] == "COMPLETED", (rule, records[jid])
        assert re.search(rf"sched: Allocate JobId={jid}\b", cluster.controller_log())
    procs = sorted(int(records[j]["ProcCnt"]) for j, r in jobs.items() if r == "dem")
    assert procs == [1, 2]

    # LAMMPS ran on the planned ranks with one OpenMP thread each; results equal a local run
    for case, nprocs in (("one", 1), ("two", 2)):
        folder = work / "results" / "dem" / case
        lay = read_layout((folder / "log.lammps").read_text())
        assert lay.grids and set(lay.ranks) == {nprocs} and set(lay.tasks) == {nprocs}
        assert set(lay.threads) == {1}
        run = json.loads((folder / "run.json").read_text())
        assert run["engine"]["nprocs"] == nprocs
        cmd = run["engine"]["command"]  # the profile's launcher; 1 rank: LAMMPS directly
        assert cmd[:2] == ["srun", "--mpi=pmi2"] if nprocs > 1 else cmd[0].endswith("lmp")
        local = run_case(load_case(work / "results" / "cases" / f"{case}.yaml"),
                         tmp_path / f"local-{case}", nprocs=nprocs, launcher="mpirun")
        t_slurm, t_local = thermo_table(folder), thermo_table(local)
        assert t_slurm.keys() == t_local.keys()
        for col in t_slurm:  # the same binary, inputs and decomposition: bitwise equal
            assert np.array_equal(t_slurm[col], t_local[col]), (case, col)
        assert (folder / "particles.dump").read_bytes() == (local / "particles.dump").read_bytes()


@pytest.fixture(scope="module")
def cluster_mpi_none(tmp_path_factory):
    """A one-node cluster with SLURM's default MpiDefault=none (no PMI for bare srun)."""
    reason = _skip_reason()
    if reason:
        pytest.skip(f"cluster test skipped: {reason}")
    with OneNodeSlurm(tmp_path_factory.mktemp("slurm-none"), mpi_default="none") as c:
        yield c


def test_srun_without_pmi_is_refused_and_nothing_is_marked_done(cluster_mpi_none, tmp_path):
    """Bare srun under MpiDefault=none starts serial copies: the driver must refuse the job."""
    work = tmp_path / "campaign"
    work.mkdir()
    # a --config replaces the profile's config entry: srun without --mpi=pmi2
    proc = run_snakemake(cluster_mpi_none, work, "--retries", "0", "--config",
                         "mpi={launcher: srun, launcher_args: []}", "--", "results/dem/two")
    text = proc.stdout + proc.stderr
    assert proc.returncode != 0, text[-3000:]
    assert not (work / "results" / "dem" / "two").exists()  # nothing marked done
    log = (work / "results" / "logs" / "dem" / "two.log").read_text()
    assert "ParallelLayoutError" in log and "2 were requested" in log, log[-3000:]
    assert "1 by 1 by 1" in log and "MpiDefault" in log and "--mpi=pmi2" in log
    jobs = submitted_jobs(text)
    assert list(jobs.values()) == ["dem"]
    (jid,) = jobs
    rec = {r["JobId"]: r for r in cluster_mpi_none.records()}[jid]
    assert rec["JobState"] == "FAILED" and rec["ProcCnt"] == "2"


def _dump_steps(path: Path) -> list[int]:
    lines = path.read_text().splitlines()
    return [int(lines[i + 1]) for i, ln in enumerate(lines) if ln.startswith("ITEM: TIMESTEP")]


@pytest.mark.slow
@pytest.mark.skipif(
    os.environ.get("SEGFLOW_SLURM_TIMEOUT_TEST") != "1",
    reason="opt-in (SEGFLOW_SLURM_TIMEOUT_TEST=1): the case is sized from a speed probe, so "
    "the kill at the 1-minute limit depends on the machine staying as fast as the probe saw "
    "it; on a shared machine the run finished inside the limit (no TIMEOUT) or its jobs were "
    "refused by munge, so it is not reliable as a CI gate")
def test_dem_job_killed_at_its_time_limit_is_resubmitted_and_resumes(cluster, tmp_path):
    """Attempt 1 gets 1 minute (mpi.min_runtime), the case needs ~2 min of LAMMPS here:
    SLURM kills it (TIMEOUT), the plugin resubmits it (retries) with 2 minutes, and the driver
    resumes from its newest checkpoint: continuous frames, one thermo header."""
    from segflow.case import derive

    base = yaml.safe_load(CAMPAIGN.read_text())
    spec = base["cases"]["one"]
    # this machine's speed for the case (1 rank): a short local run
    probe = load_case(preset(spec["preset"], name="probe", **dict(
        spec["overrides"], run={"settle_time": 0.1, "duration": 1.5})))  # ~20k steps
    out = run_case(probe, tmp_path / "probe")
    sec, _, steps = re.findall(r"Loop time of ([\d.eE+-]+) on (\d+) procs for (\d+) steps",
                                  (out / "log.lammps").read_text())[-1]
    s_per_time = float(sec) / (int(steps) * derive(probe).timestep)  # wall s per unit time
    duration = round(120.0 / s_per_time, 3)  # ~2 min of production here
    spec["overrides"]["run"] = {"settle_time": 0.1, "duration": duration,
                                "restart_interval": round(duration / 30, 4)}
    spec["overrides"]["output"] = {"dump_interval": round(duration / 40, 4),
                                   "thermo_interval": round(duration / 200, 4)}
    base["cases"] = {"one": spec, "chute": base["cases"]["chute"]}
    base["mpi"].update(min_runtime=1, atom_steps_per_second=1.0e12)  # 1 min x attempt
    campaign = tmp_path / "timeout.yaml"
    campaign.write_text(yaml.safe_dump(base))
    work = tmp_path / "campaign"
    work.mkdir()
    proc = run_snakemake(cluster, work, "--retries", "3", "--", "results/dem/one",
                         campaign=campaign, timeout=900)
    text = proc.stdout + proc.stderr
    assert proc.returncode == 0, text[-4000:] + cluster.log_tail()

    states = [r["JobState"] for r in cluster.records() if r["JobId"] in submitted_jobs(text)]
    assert states[0] == "TIMEOUT" and states[-1] == "COMPLETED", states
    limits = [r["TimeLimit"] for r in cluster.records() if r["JobId"] in submitted_jobs(text)]
    assert limits[:2] == ["1", "2"], limits  # minutes: attempt n asks n x the limit
    folder = work / "results" / "dem" / "one"
    resumed = (folder / "resumed.log").read_text()
    assert re.search(r"resumed from restart\.[ab] at step \d+", resumed)
    lines = (folder / "thermo.tsv").read_text().splitlines()
    headers = [ln for ln in lines if not ln.split("\t")[0].isdigit()]
    assert len(headers) == 1, headers
    d = derive(load_case(work / "results" / "cases" / "one.yaml"))
    # every production frame exactly once, in order, across the kill and the resume
    assert _dump_steps(folder / "particles.dump") == list(range(0, d.run_steps + 1, d.dump_every))
    t = thermo_table(folder)
    resets = np.flatnonzero(np.diff(t["step"]) < 0)  # the step counter restarts per stage
    last = t["step"][resets[-1] + 1:] if resets.size else t["step"]
    # the production stage's thermo rows: every multiple of thermo_every exactly once
    assert np.array_equal(last, np.arange(0, d.run_steps + 1, d.thermo_every)), last
