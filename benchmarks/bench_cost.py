"""CPU time per DEM step of every cell, at a few sizes, per pair style and rank count: the data
that :mod:`segflow.cost` is fitted to and tested against (``benchmarks/data/cost_runs.csv``).

Run:  nice -n 10 .venv/bin/python benchmarks/bench_cost.py [--out benchmarks/data/cost_runs.csv]
      [--cells chute3d,chute2d,shear,annular,split_bottom] [--sizes 600,1500,4000]
      [--pair-styles gran/hooke/history,granular] [--ranks 1] [--steps 2000] [--settle STEPS]

Each row is one short real LAMMPS run through segflow's driver (``segflow.run.run_case``): the
cell's reduced preset scaled by its geometry to about ``--sizes`` flowing grains, with the
contact law's LAMMPS implementation forced to each ``--pair-styles`` entry (same linear
springs and restitution; ``hertz`` rows use the Hertz chute preset). The grains settle for
``--settle`` steps, by default the preset's own settling time (a pour is mostly free fall, a
cheaper workload than the dense flow that a paper run spends its steps on), then the
production stage runs ``--steps`` steps; only that stage is measured, from LAMMPS's own
``Loop time`` line and its ``% CPU use`` line:

    cpu_s = loop time x ranks x (% CPU use / 100)

the CPU seconds the ranks spent on those steps. On a machine shared with other work the loop
(wall) time grows with the load, the CPU time much less, so the CPU figure is the one fitted;
the load average at the start of each run is recorded next to it, and the machine is *not*
claimed to be idle. Rows are appended (atomically) to ``--out``; ``command`` in each row
re-measures exactly that row. Runs go one at a time.
"""

from __future__ import annotations

import argparse
import csv
import datetime as dt
import os
import re
import shlex
import sys
import tempfile
import warnings
from pathlib import Path

from segflow.case import CaseWarning, derive, load_case
from segflow.presets import preset
from segflow.run import run_case

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_OUT = ROOT / "benchmarks" / "data" / "cost_runs.csv"
LOOP = re.compile(r"Loop time of ([\d.eE+-]+) on (\d+) procs for (\d+) steps with (\d+) atoms")
CPU_USE = re.compile(r"([\d.]+)% CPU use with (\d+) MPI tasks x (\d+) OpenMP threads")
VERSION = re.compile(r"^LAMMPS \((.+)\)\s*$", re.MULTILINE)

#: cell -> (reduced preset, geometry overrides at scale s, exponent of grains in s)
CELLS = {
    "chute3d": ("chute-coupled-ngf-reduced",
                lambda s: {"length_d": 8.0 * s, "width_d": 6.0 * s}, 2),
    "chute2d": ("chute2d-large-grains-friction-reduced",
                lambda s: {"length_d": 30.0 * s}, 1),
    "shear": ("shear-bancroft-johnson-2021-reduced", lambda s: {"box_d": 7.0 * s}, 3),
    "annular": ("annular-coupled-ngf-reduced",
                lambda s: {"inner_radius_d": 5.0 * s, "outer_radius_d": 10.0 * s}, 2),
    "split_bottom": ("split-bottom-reduced",
                     lambda s: {"radius_d": 11.0 * s, "split_radius_d": 7.5 * s}, 2),
}
#: the Hertz chute (SI units) for ``hertz`` rows
HERTZ_CHUTE = ("chute-dem-segregation-reduced",
               lambda s: {"length_d": 8.0 * s, "width_d": 6.0 * s}, 2)
#: settling steps when ``--settle`` is not given: the reduced presets' own settling brings a
#: chute bed from its loose lattice to ~4 neighbours per grain (44,000 steps); 2,000 steps
#: leave it in free fall, ~5x cheaper per step than the dense flow
MAX_SETTLE_STEPS = 45_000
PAIR_STYLES = ("gran/hooke/history", "granular", "hertz")
FIELDS = ["cell", "kind", "dimension", "pair_style", "contact_model", "grains", "atoms", "steps",
          "ranks", "cpu_s", "wall_s", "cpu_use_pct", "cpu_s_per_step", "load1", "load5",
          "load15", "cores", "date", "lammps_version", "command"]


def _load(spec: dict):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", CaseWarning)
        return load_case(spec)


def sized_case(cell: str, grains: int, pair_style: str, steps: int, settle: int | None):
    """The cell's reduced preset scaled to about ``grains`` flowing grains, with
    ``pair_style`` forced, ``settle`` steps of settling (None: the preset's own settling
    time, at most :data:`MAX_SETTLE_STEPS` steps) and ``steps`` production steps."""
    name, geom, power = HERTZ_CHUTE if pair_style == "hertz" else CELLS[cell]
    if pair_style == "hertz" and cell != "chute3d":
        raise SystemExit(f"--pair-styles hertz: only the cell chute3d has a Hertz preset, "
                         f"not {cell!r}")
    contact = {} if pair_style == "hertz" else {"pair_style": pair_style}
    s = 1.0
    for _ in range(10):
        spec = preset(name, cell=geom(s), contact=contact)
        n = derive(_load(spec)).n_flowing
        if abs(n / grains - 1) < 0.08:
            break
        s *= (grains / n) ** (1.0 / power)
    d = derive(_load(spec))
    step = d.timestep
    if settle is None:
        settle = min(d.settle_steps, MAX_SETTLE_STEPS)
    duration = steps * step
    spec = preset(name, cell=geom(s), contact=contact,
                  run={"settle_time": settle * step, "duration": duration,
                       "restart_interval": 0.0},
                  output={"dump_interval": duration, "thermo_interval": duration / 4})
    return _load(spec)


def measure(case, folder: Path, ranks: int) -> dict:
    """Run ``case`` on ``ranks`` ranks; the production stage's row (without ``command``)."""
    load = os.getloadavg()
    out = run_case(case, folder, nprocs=ranks)
    log = (out / "log.lammps").read_text(errors="replace")
    sec, _, steps, atoms = LOOP.findall(log)[-1]
    # LAMMPS's % CPU use is the ranks' mean CPU time over the loop time (a rank's OpenMP
    # threads included)
    pct, tasks, _ = CPU_USE.findall(log)[-1]
    cpu = float(sec) * int(tasks) * float(pct) / 100.0
    d = derive(case)
    return {
        "kind": d.cell.kind, "dimension": int(d.dimension),
        "pair_style": str(d.contact["pair_style"]), "contact_model": case.contact.model,
        "grains": int(d.n_flowing), "atoms": int(atoms), "steps": int(steps),
        "ranks": int(tasks), "cpu_s": round(cpu, 4), "wall_s": float(sec),
        "cpu_use_pct": float(pct), "cpu_s_per_step": cpu / int(steps),
        "load1": round(load[0], 2), "load5": round(load[1], 2), "load15": round(load[2], 2),
        "cores": os.cpu_count(),
        "date": dt.datetime.now(dt.UTC).strftime("%Y-%m-%dT%H:%M:%SZ"),
        "lammps_version": VERSION.findall(log)[0].strip(),
    }


def read_rows(path: Path) -> list[dict]:
    if not path.exists():
        return []
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def write_rows(path: Path, rows: list[dict]) -> None:
    """All rows to ``path`` through a temporary file and a rename (no half-written table)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=FIELDS, lineterminator="\n")
        w.writeheader()
        for r in rows:
            w.writerow({k: r[k] for k in FIELDS})
    os.replace(tmp, path)


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=DEFAULT_OUT)
    ap.add_argument("--cells", default=",".join(CELLS))
    ap.add_argument("--sizes", default="600,1500,4000", help="flowing grains, comma-separated")
    ap.add_argument("--pair-styles", default="gran/hooke/history,granular")
    ap.add_argument("--ranks", default="1", help="rank counts, comma-separated")
    ap.add_argument("--steps", type=int, default=2000, help="measured production steps")
    ap.add_argument("--settle", type=int, default=None,
                    help="settling steps before the measured steps (default: the preset's "
                    f"own settling time, at most {MAX_SETTLE_STEPS} steps)")
    args = ap.parse_args(argv)
    cells = args.cells.split(",")
    styles = args.pair_styles.split(",")
    for c in cells:
        if c not in CELLS:
            raise SystemExit(f"--cells: {c!r} is not one of {', '.join(CELLS)}")
    for p in styles:
        if p not in PAIR_STYLES:
            raise SystemExit(f"--pair-styles: {p!r} is not one of {', '.join(PAIR_STYLES)}")
    sizes = [int(v) for v in args.sizes.split(",")]
    ranks = [int(v) for v in args.ranks.split(",")]
    if not all(100 <= n <= 100_000 for n in sizes):
        raise SystemExit(f"--sizes: {args.sizes!r}: each must be 100 .. 100000 grains")
    if not all(1 <= r <= 16 for r in ranks):
        raise SystemExit(f"--ranks: {args.ranks!r}: each must be 1 .. 16")
    if not 100 <= args.steps <= 1_000_000:
        raise SystemExit(f"--steps: {args.steps}: must be 100 .. 1000000")
    if args.settle is not None and not 0 <= args.settle <= 1_000_000:
        raise SystemExit(f"--settle: {args.settle}: must be 0 .. 1000000 steps")
    rows = read_rows(args.out)
    with tempfile.TemporaryDirectory() as tmp:
        for cell in cells:
            for style in styles:
                if style == "hertz" and cell != "chute3d":
                    continue
                for n in sizes:
                    case = sized_case(cell, n, style, args.steps, args.settle)
                    for r in ranks:
                        folder = Path(tmp) / f"{cell}-{style.replace('/', '_')}-{n}-{r}"
                        row = measure(case, folder, r)
                        row["cell"] = cell
                        row["command"] = shlex.join([
                            "python", "benchmarks/bench_cost.py", "--cells", cell,
                            "--sizes", str(n), "--pair-styles", style, "--ranks", str(r),
                            "--steps", str(args.steps),
                            *([] if args.settle is None else ["--settle", str(args.settle)])])
                        rows.append(row)
                        write_rows(args.out, rows)
                        print(f"{cell:12s} {style:18s} {row['grains']:6d} grains {r} rank(s): "
                              f"{row['cpu_s_per_step'] * 1e3:8.4f} ms CPU/step "
                              f"({row['cpu_use_pct']:.0f}% CPU, load {row['load1']:.1f})",
                              flush=True)


if __name__ == "__main__":
    main(sys.argv[1:])
