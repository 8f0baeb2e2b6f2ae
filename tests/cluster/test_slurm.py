"""The campaign through a real SLURM scheduler (one node on this machine) with the project's
profile: 1-rank and 2-rank DEM jobs, a non-MPI job, the parallel-layout guard under
``MpiDefault=none``, and a DEM job resubmitted after its time limit.

One cluster serves the whole module (a second one at the same time would share
/etc/slurm/slurm.conf with it: see onenode.py); the ``MpiDefault=none`` test switches it and
switches it back. Skipped, with the reason, where SLURM and munge are not installed, the test
is not root, or another test cluster holds the machine for longer than ``LOCK_WAIT``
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

from .onenode import ClusterBusy, OneNodeSlurm, unavailable_reason

ROOT = Path(__file__).resolve().parents[2]
CAMPAIGN = Path(__file__).with_name("campaign.yaml")
PROFILE = ROOT / "profiles" / "slurm"
SNAKEMAKE = Path(sys.executable).with_name("snakemake")
LOCK_WAIT = 600.0  # s: how long to wait for another one-node test cluster to finish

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
def cluster(tmp_path_factory, require_tool):
    """The module's running one-node cluster: MpiDefault=pmi2, the profile's partition name."""
    require_tool("slurm", _skip_reason())  # skipped here, a failure under CI=true
    partition = yaml.safe_load((PROFILE / "config.yaml").read_text())[
        "default-resources"]["slurm_partition"]
    c = OneNodeSlurm(tmp_path_factory.mktemp("slurm"), mpi_default="pmi2",
                     partition=partition, lock_wait=LOCK_WAIT)
    try:
        c.start()
    except ClusterBusy as err:
        pytest.skip(f"cluster test skipped: {err}")
    try:
        yield c
    finally:
        c.stop()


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
        # started by the main scheduler or by the backfill one (a job queued behind another)
        assert re.search(rf"(sched: Allocate|sched/backfill: _start_job: Started) JobId={jid}\b",
                         cluster.controller_log()), jid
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


@pytest.fixture
def cluster_mpi_none(cluster):
    """The module's cluster switched to SLURM's default MpiDefault=none (no PMI for bare
    srun), and back to pmi2 afterwards."""
    cluster.set_mpi_default("none")
    try:
        yield cluster
    finally:
        cluster.set_mpi_default("pmi2")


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


def test_a_second_cluster_waits_and_refuses_instead_of_taking_over_the_config(cluster,
                                                                           tmp_path):
    """Two clusters at once would share /etc/slurm/slurm.conf (the in-job srun of one would
    reach the other's controller: munge "Unauthorized credential"): a second one, in this
    process or another, refuses while the first holds the lock, and leaves its file alone."""
    from .onenode import ETC_CONF, LOCK

    before = ETC_CONF.read_text()
    with pytest.raises(ClusterBusy, match="already runs a one-node cluster"):
        OneNodeSlurm(tmp_path / "same", lock_wait=0).start()
    code = ("import sys; from tests.cluster.onenode import OneNodeSlurm, ClusterBusy\n"
            "try:\n    OneNodeSlurm(sys.argv[1], lock_wait=1).start()\n"
            "except ClusterBusy as e:\n    print('BUSY', e); sys.exit(3)\n")
    proc = subprocess.run([sys.executable, "-c", code, str(tmp_path / "other")], cwd=ROOT,
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 3, proc.stdout + proc.stderr
    assert f"pid {os.getpid()}" in proc.stdout and str(LOCK) in proc.stdout, proc.stdout
    assert ETC_CONF.read_text() == before == cluster.conf.read_text()
    assert not (tmp_path / "same").exists() and not (tmp_path / "other").exists()
    assert subprocess.run(["scontrol", "ping"], env=cluster.env, capture_output=True,
                          text=True, timeout=30).stdout.count("UP") == 1


def _dump_steps(path: Path) -> list[int]:
    lines = path.read_text().splitlines()
    return [int(lines[i + 1]) for i, ln in enumerate(lines) if ln.startswith("ITEM: TIMESTEP")]


# The time-limit test. SLURM keeps limits in whole minutes and slurmctld checks them every
# 30 s, so attempt 1 (a 1-minute limit) is killed 60-90 s after it starts. The case is sized in
# CPU seconds, not wall seconds: a 1-rank, 1-thread LAMMPS cannot do C CPU-seconds of work in
# less than C wall seconds however idle the machine becomes, while its wall time per step on
# a shared machine changes with the load from one minute to the next (110-230 us/step measured
# here within minutes). CPU time per step varies less, and only upwards (a busy neighbour
# shares caches and memory bandwidth): 53 us at load 2, 56-111 us in single probes at load
# 3.5-5.5. So the probe takes the least of PROBES short runs (69.6 us at load 4-5, 1.32x the
# load-2 value). The long run's own steps can be cheaper than the short probe's: on the idle
# machine the probes took 48 us/step and the run 22.7 (2.1x; 2026-12-22), so a 150 CPU-s case
# finished inside attempt 1's window. CPU_WORK / CPU_SPREAD still exceeds the 90 s worst case
# before the job's own start-up; attempt 2 gets RETRY_FACTOR x the limit, which finishes the
# rest even at half a core.
KILL_WORST = 90.0  # s after the job starts: 1-minute limit + one 30 s check interval
CPU_WORK = 300.0  # CPU-seconds of production, at the probes' least CPU time per step
CPU_SPREAD = 2.5  # the least probe may be this much above the run's CPU time per step
PROBES = 3
RETRY_FACTOR = 8  # mpi.retry_runtime_factor: attempt 2 gets 8 minutes


def _cpu_seconds_per_step(folder: Path) -> float:
    """CPU seconds per step of the last run in ``folder``'s LAMMPS log (its Loop time x its
    "% CPU use"; the rank runs one thread, so CPU time is the work however loaded the node)."""
    log = (folder / "log.lammps").read_text()
    loops = re.findall(r"Loop time of ([\d.eE+-]+) on \d+ procs for (\d+) steps", log)
    cpu = re.findall(r"([\d.]+)% CPU use with 1 MPI tasks x 1 OpenMP threads", log)
    assert loops and len(cpu) == len(loops), log[-2000:]
    (wall, steps), pct = loops[-1], float(cpu[-1])
    return float(wall) * pct / 100.0 / int(steps)


def _seconds(rec: dict[str, str]) -> float:
    from datetime import datetime

    return (datetime.fromisoformat(rec["EndTime"])
            - datetime.fromisoformat(rec["StartTime"])).total_seconds()


@pytest.mark.slow
def test_dem_job_killed_at_its_time_limit_is_resubmitted_and_resumes(cluster, tmp_path):
    """Attempt 1 gets 1 minute (mpi.min_runtime); the case needs CPU_WORK CPU-seconds of LAMMPS,
    so SLURM kills it at its limit (TIMEOUT, 60-90 s after it started); the plugin resubmits it
    (retries) with RETRY_FACTOR minutes (mpi.retry_runtime_factor), and the driver resumes from
    its newest checkpoint: continuous frames, one thermo header."""
    from segflow.case import derive

    assert CPU_WORK / CPU_SPREAD > KILL_WORST  # the margin holds before the job's start-up
    base = yaml.safe_load(CAMPAIGN.read_text())
    spec = base["cases"]["one"]
    # this machine's CPU time per step for the case (1 rank), measured right before
    probe = load_case(preset(spec["preset"], name="probe", **dict(
        spec["overrides"], run={"settle_time": 0.1, "duration": 1.0})))  # ~14k steps
    cpu_per_step = min(_cpu_seconds_per_step(run_case(probe, tmp_path / f"probe{i}"))
                       for i in range(PROBES))
    timestep = derive(probe).timestep
    duration = round(CPU_WORK / cpu_per_step * timestep, 3)
    spec["overrides"]["run"] = {"settle_time": 0.1, "duration": duration,
                                "restart_interval": round(duration / 50, 4)}
    spec["overrides"]["output"] = {"dump_interval": round(duration / 40, 4),
                                   "thermo_interval": round(duration / 200, 4)}
    base["cases"] = {"one": spec, "chute": base["cases"]["chute"]}
    base["mpi"].update(min_runtime=1, atom_steps_per_second=1.0e12,  # the limit: 1 minute
                       retry_runtime_factor=RETRY_FACTOR)
    campaign = tmp_path / "timeout.yaml"
    campaign.write_text(yaml.safe_dump(base))
    work = tmp_path / "campaign"
    work.mkdir()
    proc = run_snakemake(cluster, work, "--retries", "2", "--", "results/dem/one",
                         campaign=campaign, timeout=60 * (2 + RETRY_FACTOR) + 120)
    text = proc.stdout + proc.stderr
    assert proc.returncode == 0, text[-4000:] + cluster.log_tail()

    recs = [r for r in cluster.records() if r["JobId"] in submitted_jobs(text)]
    sized = (f"case sized for {CPU_WORK:.0f} CPU-s at the probes' {cpu_per_step * 1e6:.1f} "
             f"us/step: {derive(load_case(work / 'results' / 'cases' / 'one.yaml')).run_steps} "
             "steps")
    assert [r["JobState"] for r in recs] == ["TIMEOUT", "COMPLETED"], (sized, recs)
    # a genuine time-limit kill: a 1-minute limit ends the job 60 s to one check interval later
    assert 60.0 <= _seconds(recs[0]) <= KILL_WORST + 30.0, (sized, recs[0])
    assert [r["TimeLimit"] for r in recs] == ["1", str(RETRY_FACTOR)], recs  # minutes
    folder = work / "results" / "dem" / "one"
    resumed = re.findall(r"resumed from restart\.[ab] at step (\d+)",
                         (folder / "resumed.log").read_text())
    assert len(resumed) == 1 and int(resumed[0]) > 0, resumed  # from a production checkpoint
    lines = (folder / "thermo.tsv").read_text().splitlines()
    headers = [ln for ln in lines if not ln.split("\t")[0].isdigit()]
    assert len(headers) == 1, headers
    d = derive(load_case(work / "results" / "cases" / "one.yaml"))
    # every production frame exactly once, in order, across the kill and the resume
    assert _dump_steps(folder / "particles.dump") == list(range(0, d.run_steps + 1, d.dump_every))
    t = thermo_table(folder)
    # the production stage starts at step 0 (reset_timestep) after the set-up stages, whose
    # rows may end below thermo_every (then no decrease marks the restart): its rows start at
    # the last step-0 row, and hold every multiple of thermo_every exactly once
    last = t["step"][np.flatnonzero(t["step"] == 0)[-1]:]
    assert np.array_equal(last, np.arange(0, d.run_steps + 1, d.thermo_every)), last
