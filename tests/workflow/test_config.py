"""Dry runs of the default and paper campaigns; config errors caught at start-up."""

import re
from pathlib import Path

import pytest
import yaml

from .conftest import ROOT, snakemake

ALL_RULES = {"render_case", "dem", "fields", "calibrate", "continuum", "compare",
             "comparison_table", "plots", "calibration_plots", "report_html",
             "report_screenshot", "validate", "prediction_figure", "all"}


def job_counts(stdout):
    counts = {}
    block = stdout.split("Job stats:")[1].split("\n\n")[0]
    for line in block.splitlines()[3:]:
        m = re.match(r"(\w+)\s+(\d+)$", line.strip())
        if m:
            counts[m.group(1)] = int(m.group(2))
    return counts


def n_cases(cfg_path):
    cfg = yaml.safe_load(Path(cfg_path).read_text())
    n = len(cfg.get("cases", {}))
    for sw in cfg.get("sweeps", {}).values():
        table = sw.get("table")
        n += (len(sw["rows"]) if "rows" in sw
              else len((ROOT / table).read_text().strip().splitlines()) - 1)
    return n


@pytest.mark.parametrize("cfg", ["config/config.yaml", "config/paper.yaml",
                                 "config/validation.yaml"])
def test_dry_run_resolves_every_rule(tmp_path, cfg):
    proc = snakemake(tmp_path, "--configfile", ROOT / cfg, "-n", "--cores", "2")
    assert proc.returncode == 0, proc.stderr[-3000:] + proc.stdout[-3000:]
    counts = job_counts(proc.stdout)
    # calibrate_without: one job per calibration chute with replicas (leave-one-out);
    # fit_radial: one per rotating cell (annular, split-bottom)
    optional = {"total", "calibrate_without", "fit_radial"}
    assert ALL_RULES | {"total"} <= set(counts) <= ALL_RULES | optional
    if cfg == "config/config.yaml":
        assert counts["calibrate_without"] == 2     # chute and chute_replica
    if cfg == "config/validation.yaml":
        # two seeds of each of the three 3D calibration slopes and of the 2D calibration
        # set-up (an integer 'seed' column of a sweep reaches the case as an integer:
        # run.seed refuses 11.0)
        assert counts["calibrate_without"] == 8
        # the three split-bottom heights are predicted from the other rotating runs' fits
        # (the annular cell and the other heights), which the annular cell's own fit joins
        assert counts["fit_radial"] == 4
    n = n_cases(ROOT / cfg)
    assert counts["dem"] == counts["fields"] == counts["plots"] == n
    assert counts["calibrate"] == counts["report_html"] == counts["validate"] == 1
    # one continuum solve and one comparison per chute / annular case (not the shear sweep)
    cfg_d = yaml.safe_load((ROOT / cfg).read_text())
    n_shear = n - counts["continuum"]
    assert counts["continuum"] == counts["compare"] and 0 < n_shear < n
    # the report's figure of each chute comparison (not the annular cell's)
    assert 0 < counts["prediction_figure"] < counts["compare"]
    assert "shear" in cfg_d["sweeps"]


def _jobs(stdout):
    """(rule, resources) of every job of a dry run's output."""
    found = re.findall(r"^(?:local)?rule (\w+):\n(?:    .*\n)*?    resources: (.*)$", stdout,
                       re.MULTILINE)
    return [(rule, dict(kv.split("=", 1) for kv in res.split(", "))) for rule, res in found]


def test_paper_cases_request_mpi_tasks_runtime_and_memory(tmp_path):
    """DEM jobs of the paper presets are sized from the case: several tasks, long runtimes;
    only multi-rank DEM jobs are MPI jobs, started by the campaign's launcher."""
    proc = snakemake(tmp_path, "--configfile", ROOT / "config/paper.yaml", "-n", "--cores", "64")
    assert proc.returncode == 0, proc.stderr[-3000:]
    jobs = _jobs(proc.stdout)
    dem = [r for rule, r in jobs if rule == "dem"]
    assert len(dem) == n_cases(ROOT / "config/paper.yaml"), proc.stdout[-3000:]
    tasks = [int(r["tasks"]) for r in dem]
    runtime = [int(r["runtime"]) for r in dem]
    assert max(tasks) > 1 and min(tasks) >= 1
    assert max(runtime) > 60  # paper-scale runs take hours, not the 60 min default
    for r, n in zip(dem, tasks, strict=True):
        assert r.get("mpi") == ("srun --mpi=pmi2" if n > 1 else None), r
        assert int(r["mem_mb"]) >= 600 + 80 * n  # the job's own Snakemake processes + LAMMPS ranks
    assert not [r for rule, r in jobs if rule != "dem" and "mpi" in r]


def test_cli_config_values_are_coerced_to_the_schema_types(tmp_path):
    # Snakemake reads nested --config values as strings ('8'); the schema wants integers
    tiny = ROOT / "tests/workflow/tiny.yaml"
    proc = snakemake(tmp_path, "--configfile", tiny, "-n", "--config",
                     "mpi={max_tasks: 3, atoms_per_task: 100, runtime_safety: 2.5}")
    assert proc.returncode == 0, proc.stderr[-3000:]
    tasks = {int(r["tasks"]) for rule, r in _jobs(proc.stdout) if rule == "dem"}
    assert max(tasks) == 3 and min(tasks) >= 2  # ceil(n / 100) capped at 3
    proc = snakemake(tmp_path, "--configfile", tiny, "-n", "--config", "mpi={max_tasks: x8}")
    assert proc.returncode != 0
    text = proc.stdout + proc.stderr
    assert "mpi.max_tasks" in text and "'x8' is not of type 'integer'" in text, text[-2000:]


def test_slurm_profile_dry_run(tmp_path):
    pytest.importorskip("snakemake_executor_plugin_slurm")
    proc = snakemake(tmp_path, "--configfile", ROOT / "config/config.yaml", "-n",
                     "--workflow-profile", ROOT / "profiles/slurm")
    assert proc.returncode == 0, proc.stderr[-3000:]
    jobs = _jobs(proc.stdout)
    assert {rule for rule, _ in jobs} >= {"dem", "fields", "continuum"}
    # the default campaign's DEM jobs are 1-rank: no job is an MPI job for the scheduler
    assert not [r for _, r in jobs if "mpi" in r]
    proc = snakemake(tmp_path, "--configfile", ROOT / "config/paper.yaml", "-n",
                     "--workflow-profile", ROOT / "profiles/slurm")
    assert proc.returncode == 0, proc.stderr[-3000:]
    dem = [r for rule, r in _jobs(proc.stdout) if rule == "dem"]
    assert any(r.get("mpi") == "srun --mpi=pmi2" for r in dem)
    assert all(("mpi" in r) == (int(r["tasks"]) > 1) for r in dem)


def write_bad(tmp_path, mutate):
    cfg = yaml.safe_load((ROOT / "tests/workflow/tiny.yaml").read_text())
    mutate(cfg)
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(cfg))
    return path


BAD = {
    "unknown key": (lambda c: c["postprocess"].update(nbinz=3), ["postprocess", "nbinz"]),
    "wrong type": (lambda c: c["mpi"].update(max_tasks="two") if "mpi" in c
                   else c.update(mpi={"max_tasks": "two"}),
                   ["mpi.max_tasks", "'two' is not of type 'integer'"]),
    "out of range": (lambda c: c["postprocess"].update(nbins=2),
                     ["postprocess.nbins", "minimum of 4"]),
    "bad enum": (lambda c: c.update(parameters="guess"), ["parameters", "'guess' is not one of"]),
    "sweep missing column": (lambda c: c["sweeps"]["shear"].update(
        rows=[{"buoyancy": 1.0}]), ["sweeps.shear", "missing column(s) ['solid_fraction']"]),
    "bad case value": (lambda c: c["cases"]["chute"]["overrides"]["cell"].update(angle_deg=75.0),
                       ["case 'chute'", "angle_deg", "75", "less than 60"]),
    "unknown preset": (lambda c: c["cases"]["chute"].update(preset="chute-nowhere"),
                       ["case 'chute'", "unknown preset 'chute-nowhere'"]),
    "internal preset name": (lambda c: c["cases"]["chute"].update(preset="chute-seed000-reduced"),
                             ["case 'chute'", "preset 'chute-seed000-reduced' is named "
                              "'chute-coupled-ngf-reduced'"]),
    # sections of the wrong shape: the schema names the key before any code walks them
    "cases as a list": (lambda c: c.update(cases=[{"preset": "chute-coupled-ngf-reduced"}]),
                        ["config key 'cases'", "is not of type 'object'"]),
    "sweeps as a list": (lambda c: c.update(sweeps=[c["sweeps"]["shear"]]),
                         ["config key 'sweeps'", "is not of type 'object'"]),
    "overrides as a list": (lambda c: c["cases"]["chute"].update(overrides=[1, 2]),
                            ["config key 'cases.chute.overrides'", "not of type 'object'"]),
    "case as a string": (lambda c: c["cases"].update(chute="chute-coupled-ngf-reduced"),
                         ["config key 'cases.chute'", "not of type 'object'"]),
    "rows as a mapping": (lambda c: c["sweeps"]["shear"].update(rows={"buoyancy": 1.0}),
                          ["config key 'sweeps.shear.rows'", "not of type 'array'"]),
}


@pytest.mark.parametrize("name", sorted(BAD))
def test_bad_config_fails_at_start_with_key_and_reason(tmp_path, name):
    mutate, needles = BAD[name]
    proc = snakemake(tmp_path, "--configfile", write_bad(tmp_path, mutate), "-n")
    assert proc.returncode != 0
    text = proc.stdout + proc.stderr
    for needle in needles:
        assert needle in text, f"{needle!r} not in:\n{text[-2000:]}"
    assert "Job stats" not in text  # failed before any job was planned
    assert "Traceback" not in text and "AttributeError" not in text
    assert not (tmp_path / "results").exists()
