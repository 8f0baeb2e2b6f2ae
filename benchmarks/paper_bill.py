"""The bill of the paper-scale campaign under the SLURM profile: every DEM job's ranks, memory,
time limit and restart chain, its core-hours and wall time, and the dump volume.

Run:  .venv/bin/python benchmarks/paper_bill.py [--configfile config/paper.yaml]
      [--profile profiles/slurm] [--render DIR] [--json]

1. Snakemake's dry run of the campaign under the profile (``snakemake -n --workflow-profile
   profiles/slurm --configfile config/paper.yaml``; it submits nothing and needs no running
   SLURM) at attempts 1 and 2 gives each DEM job's resources as the executor would pass them
   to sbatch (tasks, mem_mb, runtime) and the campaign's own cost lines;
2. each case is rebuilt from the campaign file the way the workflow builds it (preset, then
   overrides, then the sweep row) and, with ``--render DIR``, rendered to an engine script;
   its grains and steps must be those of the dry run's cost line;
3. per job: :func:`segflow.cost.estimate` on 1 rank (what ``segflow presets`` and
   ``segflow validate`` print) and on the job's ranks with the halo of its processor grid
   (step 4; :data:`segflow.cost.GHOST_COST` a ghost grain), the wall time there, and the restart
   chain: how many attempts (``retries`` + 1 at most) the time limits of attempts 1, 2, ...
   need to cover the run at ``COST_FACTOR`` x its estimate, each resubmission losing up to
   one checkpoint interval of work;
4. per job the halo model of its decomposition (:func:`segflow.cost.ghost_fraction`): ghost
   grains per owned grain on the processor grid LAMMPS picks for its ranks, and the rank count
   where that reaches 50 % (``useful``; docs/performance.md). The wall time assumes the work
   shared evenly between the ranks.
"""

from __future__ import annotations

import argparse
import json
import math
import re
import subprocess
import sys
import tempfile
import warnings
from pathlib import Path
from typing import Any

import yaml

from segflow.campaign import read_sweep_table, sweep_rows
from segflow.case import CaseWarning, derive, load_case
from segflow.cost import (
    COST_FACTOR,
    decomposition,
    estimate,
    ghost_fraction,
    max_useful_ranks,
    processor_grid,
)
from segflow.presets import merge, preset, resolve

ROOT = Path(__file__).resolve().parents[1]
COST_LINE = re.compile(r"^\s+(\S+): ([\d,]+) grains x ([\d,]+) steps = .*?~([\d.eE+-]+) "
                       r"core-hours", re.MULTILINE)
TOTAL_LINE = re.compile(r"^\s+total: (\d+) DEM runs, ([\d.eE+-]+) atom-steps, ~([\d.eE+-]+) "
                        r"core-hours, ~([\d.eE+-]+) GB of dumps", re.MULTILINE)
#: how many attempts a job's restart chain may have at most (beyond: the bill says so)
MAX_CHAIN = 50


def dry_run(configfile: Path, profile: Path, attempt: int = 1) -> str:
    """The text (stdout + stderr) of Snakemake's dry run of the campaign under ``profile``."""
    exe = Path(sys.executable).with_name("snakemake")
    with tempfile.TemporaryDirectory() as work:
        proc = subprocess.run(
            [str(exe), "-s", str(ROOT / "Snakefile"), "--directory", work, "-n",
             "--workflow-profile", str(profile), "--configfile", str(configfile),
             "--attempt", str(attempt)],
            capture_output=True, text=True, timeout=600, cwd=work, check=False)
    text = proc.stdout + proc.stderr
    if proc.returncode != 0:
        raise SystemExit(f"the dry run failed (exit {proc.returncode}):\n{text[-3000:]}")
    return text


def dem_jobs(text: str) -> dict[str, dict[str, Any]]:
    """Case id -> the resources of its ``rule dem`` job in a dry run's text."""
    jobs = {}
    for block in text.split("\nrule dem:")[1:]:
        block = block.split("\n\n")[0]
        case = re.search(r"wildcards: case=(\S+)", block).group(1)
        res = dict(re.findall(r"\b(\w+)=([^,\n]+)", block.split("resources:")[1]))
        threads = re.search(r"threads: (\d+)", block)  # not printed for one thread
        jobs[case] = {"tasks": int(res["tasks"]), "mem_mb": int(res["mem_mb"]),
                      "runtime_min": int(res["runtime"]),
                      "mpi": res.get("mpi", "").strip() or None,
                      "threads": int(threads.group(1)) if threads else 1}
    return jobs


def campaign_cases(cfg: dict[str, Any]) -> dict[str, dict[str, Any]]:
    """Case id -> case description, built as workflow/rules/common.smk builds them."""
    engine = cfg.get("engine", "lammps")
    out = {}

    def base(spec):
        return merge(merge(preset(resolve(spec["preset"])), {"engine": engine}),
                     spec.get("overrides", {}))

    for cid, spec in (cfg.get("cases") or {}).items():
        out[cid] = {"data": base(spec), "preset": resolve(spec["preset"])}
    for sid, spec in (cfg.get("sweeps") or {}).items():
        if spec.get("table"):
            _, rows = read_sweep_table(ROOT / spec["table"], f"sweeps.{sid}.table")
        else:
            rows = sweep_rows(spec["rows"], f"sweeps.{sid}.rows")
        for row in rows:
            data = base(spec)
            for col, dotted in spec["columns"].items():
                node = data
                keys = dotted.split(".")
                for k in keys[:-1]:
                    node = node.setdefault(k, {})
                node[keys[-1]] = row[col]
            pattern = "_".join(f"{col}~{row[col]}" for col in spec["columns"])
            out[f"{sid}/{pattern}"] = {"data": data, "preset": resolve(spec["preset"])}
    for cid, rec in out.items():
        rec["data"]["name"] = re.sub(r"[~/]", "-", cid)[:64]
    return out


def chain(limits: list[int], need_min: float, checkpoint_min: float) -> int | None:
    """Attempts whose time limits (minutes; the last one repeats) cover ``need_min`` minutes
    of work when each resubmission repeats up to ``checkpoint_min`` minutes (the work since
    the last checkpoint); None if :data:`MAX_CHAIN` attempts do not."""
    done = 0.0
    for k in range(1, MAX_CHAIN + 1):
        limit = limits[min(k, len(limits)) - 1]
        done += limit if k == 1 else max(limit - checkpoint_min, 0.0)
        if done >= need_min:
            return k
    return None


def bill(configfile: Path, profile: Path, render: Path | None = None) -> dict[str, Any]:
    cfg = yaml.safe_load(configfile.read_text())
    prof = yaml.safe_load((profile / "config.yaml").read_text())
    retries = int(prof.get("retries", 0))
    text1 = dry_run(configfile, profile, 1)
    text2 = dry_run(configfile, profile, 2)
    jobs1, jobs2 = dem_jobs(text1), dem_jobs(text2)
    lines = {m[0]: (int(m[1].replace(",", "")), int(m[2].replace(",", "")), float(m[3]))
             for m in COST_LINE.findall(text1) if m[0] != "total"}
    total = TOTAL_LINE.search(text1)
    cases = campaign_cases(cfg)
    rows = []
    for cid, rec in cases.items():
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", CaseWarning)
            case = load_case(rec["data"])
            paper = estimate(load_case(preset(rec["preset"])))
        d = derive(case)
        c = estimate(case, d)
        if render is not None:
            from segflow.render import render_case

            render_case(case, render / cid)
        job = jobs1[cid]
        p = job["tasks"]
        box, pattern, width = decomposition(case, d)
        grid = processor_grid(box, p, pattern)
        ghosts = ghost_fraction(box, grid, width)
        wall_min = c.wall_hours_at(p, ghosts) * 60.0
        step_min = wall_min / max(c.steps, 1)
        ckpt_min = d.restart_every * step_min if d.restart_every else math.inf
        limits = [job["runtime_min"], jobs2[cid]["runtime_min"]]
        k = chain(limits, COST_FACTOR * wall_min, ckpt_min)
        rows.append({
            "case": cid, "preset": rec["preset"], "kind": d.cell.kind,
            "dimension": int(d.dimension), "pair_style": c.pair_style, "grains": c.grains,
            "steps": c.steps, "dry_run_line": lines.get(cid),
            "core_hours_1rank": c.core_hours, "preset_core_hours": paper.core_hours,
            "same_as_preset": (paper.grains, paper.steps) == (c.grains, c.steps),
            "tasks": p, "threads": job["threads"], "mpi": job["mpi"],
            "mem_mb": job["mem_mb"], "runtime_min": job["runtime_min"],
            "runtime_min_attempt2": jobs2[cid]["runtime_min"],
            "core_hours": c.core_hours_at(p, ghosts), "wall_hours": wall_min / 60.0,
            "checkpoint_every_steps": d.restart_every, "attempts": k,
            "dump_gb": c.dump_gb, "grid": list(grid),
            "ghost_fraction": ghosts,
            "useful_ranks": max_useful_ranks(box, width, pattern, max_ranks=1024),
        })
    return {
        "configfile": str(configfile.relative_to(ROOT) if configfile.is_relative_to(ROOT)
                          else configfile.name),
        "profile": str(profile.relative_to(ROOT) if profile.is_relative_to(ROOT)
                       else profile.name),
        "retries": retries, "cost_factor": COST_FACTOR,
        "max_runtime_min": (cfg.get("mpi") or {}).get("max_runtime"),
        "dem_jobs_in_dry_run": sorted(jobs1), "jobs": rows,
        "dry_run_total": None if total is None else {
            "runs": int(total[1]), "atom_steps": float(total[2]),
            "core_hours": float(total[3]), "dump_gb": float(total[4])},
        "totals": {
            "runs": len(rows),
            "core_hours_1rank": sum(r["core_hours_1rank"] for r in rows),
            "core_hours": sum(r["core_hours"] for r in rows),
            "peak_ranks": sum(r["tasks"] for r in rows),
            "longest_wall_hours": max(r["wall_hours"] for r in rows),
            "dump_gb": sum(r["dump_gb"] for r in rows),
            "beyond_retries": [r["case"] for r in rows
                               if r["attempts"] is None or r["attempts"] > retries + 1],
        },
    }


def print_bill(b: dict[str, Any]) -> None:
    f = b["cost_factor"]
    print(f"paper-scale campaign {b['configfile']} under {b['profile']} (retries "
          f"{b['retries']}, time limit at most {b['max_runtime_min']} min); estimates "
          f"\u00b1 \u00d7{f:g}")
    head = (f"{'case':52s} {'grains':>7s} {'ranks':>5s} {'mem MB':>6s} {'limit':>9s} "
            f"{'core-h':>7s} {'wall h':>7s} {'tries':>5s} {'dumps':>8s} {'ghosts':>6s} "
            f"{'useful':>6s}")
    print(head)
    for r in b["jobs"]:
        tries = "-" if r["attempts"] is None else str(r["attempts"])
        print(f"{r['case']:52s} {r['grains']:7d} {r['tasks']:5d} {r['mem_mb']:6d} "
              f"{r['runtime_min']:5d} min {r['core_hours']:7.3g} {r['wall_hours']:7.3g} "
              f"{tries:>5s} {r['dump_gb']:5.3g} GB {r['ghost_fraction']:6.2f} "
              f"{r['useful_ranks']:6d}")
    t = b["totals"]
    print(f"total: {t['runs']} DEM jobs, ~{t['core_hours']:.3g} core-hours at their ranks "
          f"(~{t['core_hours_1rank']:.3g} on 1 rank each), {t['peak_ranks']} ranks if all run "
          f"at once, the longest ~{t['longest_wall_hours']:.3g} h of wall time, "
          f"~{t['dump_gb']:.3g} GB of dumps")
    if t["beyond_retries"]:
        print(f"needs more attempts than retries + 1 = {b['retries'] + 1} (raise retries in "
              f"the profile, or mpi.max_runtime): {', '.join(t['beyond_retries'])}")


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--configfile", type=Path, default=ROOT / "config" / "paper.yaml")
    ap.add_argument("--profile", type=Path, default=ROOT / "profiles" / "slurm")
    ap.add_argument("--render", type=Path, default=None,
                    help="render every case's engine script into this folder")
    ap.add_argument("--json", action="store_true", help="the bill as JSON")
    args = ap.parse_args(argv)
    for what, path in (("--configfile", args.configfile),
                       ("--profile", args.profile / "config.yaml")):
        if not path.is_file():
            raise SystemExit(f"{what}: {path} is not a file")
    b = bill(args.configfile.resolve(), args.profile.resolve(), args.render)
    if args.json:
        print(json.dumps(b, indent=1))
    else:
        print_bill(b)


if __name__ == "__main__":
    main(sys.argv[1:])
