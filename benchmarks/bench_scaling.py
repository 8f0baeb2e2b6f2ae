"""DEM strong scaling (1 vs 2 MPI ranks) of every cell, and the cost of the paper-scale cases.

Run:  .venv/bin/python benchmarks/bench_scaling.py [--grains 3000] [--settle 0.5] [--run 0.3]

1. For each cell (buoyancy shear cell, 3D chute, 2D chute, annular cell) a case of about
   ``--grains`` grains is run with segflow's driver on 1 rank and then on 2 ranks, side by side
   in this one process, from the same rendered input. The rate is the production stage's
   atom-steps/s from LAMMPS's own "Loop time" line (settling excluded); the speed-up is the
   2-rank rate over the 1-rank rate (strong scaling, same grains).
2. For each paper-scale preset the cost table: grains and steps (``derive``, what
   ``segflow validate`` prints), atom-steps = grains x steps, core-hours at the 1-rank rate of
   that cell measured in 1. (more ranks add communication; segflow.cost's estimate, fitted to
   benchmarks/data/cost_runs.csv, is the one segflow prints), and the dump volume
   (frames x grains x bytes per grain-line measured in 1., particles + contacts dumps).
"""

from __future__ import annotations

import argparse
import re
import tempfile
import time
from pathlib import Path

from segflow.case import derive, load_case
from segflow.presets import preset
from segflow.run import run_case

LOOP = re.compile(r"Loop time of ([\d.eE+-]+) on (\d+) procs for (\d+) steps with (\d+) atoms")

#: cell -> (reduced preset, geometry overrides scaled by s to reach the grain target, paper preset)
CELLS = {
    "shear": ("shear-bancroft-johnson-2021-reduced", lambda s: {"box_d": 6.0 * s},
              ["shear-bancroft-johnson-2021"]),
    "chute": ("chute-coupled-ngf-reduced",
              lambda s: {"length_d": 8.0 * s, "width_d": 6.0 * s, "height_d": 8.0},
              ["chute-coupled-ngf", "chute-dem-segregation"]),
    "chute2d": ("chute2d-large-grains-friction-reduced",
                lambda s: {"length_d": 20.0 * s * s, "height_d": 10.0},
                ["chute2d-large-grains-friction"]),
    "annular": ("annular-coupled-ngf-reduced",
                lambda s: {"inner_radius_d": 4.0 * s, "outer_radius_d": 7.0 * s,
                           "height_d": 4.0},
                ["annular-coupled-ngf"]),
}


def production_rate(log: Path) -> tuple[float, int]:
    """(atom-steps/s, atoms) of the last run (the production stage) in a LAMMPS log."""
    sec, _, steps, atoms = LOOP.findall(log.read_text())[-1]
    return int(steps) * int(atoms) / float(sec), int(atoms)


def sized_case(cell: str, grains: int, settle: float, run: float):
    """The cell's reduced preset scaled (by geometry) to about ``grains`` flowing grains."""
    name, geom, _ = CELLS[cell]
    s = 1.0
    for _ in range(8):  # grains grow ~ s^2 (chute, annular walls) or s^3 (shear box)
        case = load_case(preset(name, cell=geom(s), run={"settle_time": settle, "duration": run},
                                output={"dump_interval": run / 2, "thermo_interval": run / 4}))
        n = derive(case).n_flowing
        if abs(n / grains - 1) < 0.15:
            break
        s *= (grains / n) ** (1 / 3 if cell == "shear" else 1 / 2)
    return case


def dump_bytes_per_line(folder: Path, name: str) -> float:
    """Bytes per data line of a text dump (header lines excluded)."""
    path = folder / name
    lines = data = 0
    with open(path, "rb") as fh:
        skip = 0
        for line in fh:
            if line.startswith(b"ITEM:"):
                skip = 1 if b"NUMBER" in line or b"TIMESTEP" in line else (
                    3 if b"BOX" in line else 0)
                continue
            if skip:
                skip -= 1
                continue
            lines += 1
            data += len(line)
    return data / max(lines, 1), lines


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--grains", type=int, default=3000)
    ap.add_argument("--settle", type=float, default=0.5, help="settle time, sqrt(d/g)")
    ap.add_argument("--run", type=float, default=0.3, help="production time, sqrt(d/g)")
    ap.add_argument("--cells", default=",".join(CELLS))
    args = ap.parse_args()
    measured = {}
    print(f"{'cell':8} {'grains':>7} {'1 rank':>14} {'2 ranks':>14} {'speed-up':>9}  wall 1/2")
    with tempfile.TemporaryDirectory() as tmp:
        for cell in args.cells.split(","):
            case = sized_case(cell, args.grains, args.settle, args.run)
            rates, walls = [], []
            for nprocs in (1, 2):
                t0 = time.perf_counter()
                out = run_case(case, Path(tmp) / f"{cell}-{nprocs}", nprocs=nprocs)
                walls.append(time.perf_counter() - t0)
                rate, _ = production_rate(out / "log.lammps")
                rates.append(rate)
                if nprocs == 1:
                    frames = max(1, len(list(re.finditer(
                        "ITEM: TIMESTEP", (out / "particles.dump").read_text()))))
                    pb, plines = dump_bytes_per_line(out, "particles.dump")
                    cb, clines = dump_bytes_per_line(out, "contacts.dump")
                    # bytes of one frame per flowing grain (contacts: lines per grain x bytes)
                    n = derive(case).n_flowing
                    per_grain = (pb * plines + cb * clines) / frames / n
            measured[cell] = {"rate1": rates[0], "rate2": rates[1], "bytes_per_grain_frame":
                              per_grain}
            print(f"{cell:8} {derive(case).n_flowing:7d} {rates[0] / 1e6:10.2f} M/s "
                  f"{rates[1] / 1e6:10.2f} M/s {rates[1] / rates[0]:8.2f}x  "
                  f"{walls[0]:5.1f} s / {walls[1]:5.1f} s", flush=True)
    print("\npaper-scale cases (grains x steps from derive; core-hours at the measured 1-rank"
          " rate of the cell; dumps = frames x grains x measured bytes per grain and frame)")
    print(f"{'preset':18} {'grains':>7} {'steps':>11} {'atom-steps':>11} {'core-h':>8} "
          f"{'frames':>7} {'dumps':>9}")
    for cell in args.cells.split(","):
        for name in CELLS[cell][2]:
            d = derive(load_case(preset(name)))
            atom_steps = d.n_flowing * d.total_steps
            core_h = atom_steps / measured[cell]["rate1"] / 3600
            frames = d.run_steps // d.dump_every + 1
            gb = frames * d.n_flowing * measured[cell]["bytes_per_grain_frame"] / 1e9
            print(f"{name:18} {d.n_flowing:7d} {d.total_steps:11.3e} {atom_steps:11.2e} "
                  f"{core_h:8.1f} {frames:7d} {gb:7.2f} GB")


if __name__ == "__main__":
    main()
