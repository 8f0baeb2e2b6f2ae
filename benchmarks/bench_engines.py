"""LAMMPS and LIGGGHTS side by side: the same dense 3D chute and annular cell, 1 and 2 ranks.

Run:  .venv/bin/python benchmarks/bench_engines.py [--steps 2000] [--tile 4]

Both engines run segflow's rendered scripts of one case (Hertz-Mindlin, E = 5 MPa,
nu = 0.45, e = 0.4, mu = 0.4, no tangential damping; 5 and 10 mm grains) from **the same
dense state** (a pour is mostly free fall, a different workload: README "Engines"):

1. chute: the settled bed of ``tests/data/liggghts/chute_settled.data`` tiled ``--tile`` x
   ``--tile`` times across the slope (LAMMPS ``replicate``), tilted to 28 deg and flowed for
   0.1 s on LAMMPS; both engines then run ``--steps`` steps from that flowing state;
2. annular cell (R_i = 6 d, R_o = 12 d, H = 5 d, rough walls): poured and turned for 0.1 s
   on LAMMPS; both engines then run ``--steps`` more turning steps from that state.

Rates are atom-steps per second of all atoms (frozen base and wall grains included) from each
engine's own "Loop time" line of the measured run (wall clock), and per CPU second of the
engine's processes (user + system time of all ranks, start-up included: on a shared machine
the wall-clock rate measures the load as much as the engine). Each figure is printed with the
ratio LIGGGHTS / LAMMPS measured in this one process, and the load average at the start.
"""

from __future__ import annotations

import argparse
import os
import re
import resource
import shutil
import subprocess
import tempfile
from pathlib import Path

from segflow.case import derive, load_case
from segflow.engines import lammps, liggghts
from segflow.presets import preset
from segflow.render import render_case

ROOT = Path(__file__).resolve().parents[1]
SETTLED = ROOT / "tests" / "data" / "liggghts" / "chute_settled.data"
LOOP = re.compile(r"Loop time of ([\d.eE+-]+) on (\d+) procs for (\d+) steps with (\d+) atoms")
HERTZ = {"model": "hertz", "youngs_modulus": 5.0e6, "poisson_ratio": 0.45,
         "restitution": 0.4, "friction": 0.4, "tangential_damping": 0.0}


def _case(spec: dict, engine: str, steps: int | None = None):
    """The case on ``engine`` at dt = t_c / 25; ``steps`` replaces the production duration."""
    dt = derive(load_case(spec)).contact_time / 25.0
    run_ = {**spec["run"], "timestep": dt}
    if steps is not None:
        run_ = {**run_, "settle_time": 0.0, "duration": steps * dt}
    every = run_["duration"]
    return load_case({**spec, "engine": engine, "run": run_,
                      "output": {"dump_interval": every, "thermo_interval": every / 4,
                                 "contacts": False}})


def chute_spec(tile: int) -> dict:
    spec = preset("chute-dem-segregation-reduced", contact=HERTZ, cell={"angle_deg": 28.0},
                  run={"settle_time": 0.0, "duration": 0.1})
    spec["cell"] = {**spec["cell"], "length_d": 8.0 * tile, "width_d": 6.0 * tile}
    return spec


def annular_spec() -> dict:
    spec = preset("annular-coupled-ngf-reduced", units="si", contact=HERTZ,
                  grains={"d_small": 0.005, "density": 2500.0},
                  cell={"inner_radius_d": 6.0, "outer_radius_d": 12.0, "height_d": 5.0},
                  run={"settle_time": 0.25, "duration": 0.1},
                  output={"dump_interval": 0.1, "thermo_interval": 0.01})
    spec["contact"].pop("kn", None)
    return spec


def run(engine: str, folder: Path, nprocs: int) -> tuple[float, int, int, float]:
    """Run ``folder``'s script; (seconds, steps, atoms) of its last run and the CPU seconds."""
    mod = liggghts if engine == "liggghts" else lammps
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    proc = subprocess.run(mod.command(nprocs), cwd=folder, env=mod.env(), capture_output=True,
                          text=True, check=False, stdin=subprocess.DEVNULL)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime + after.ru_stime) - (before.ru_utime + before.ru_stime)
    log = (folder / "log.lammps").read_text(errors="replace")
    if proc.returncode != 0:
        raise SystemExit(f"{engine} failed in {folder}:\n{log[-1500:]}")
    sec, _, steps, atoms = LOOP.findall(log)[-1]
    return float(sec), int(steps), int(atoms), cpu


def dense_state(work: Path, spec: dict, tile: int | None) -> str:
    """Run the case's script on LAMMPS (tiling the settled bed first) and return its end state
    as a data file with velocities."""
    prep = work / "prepare"
    render_case(_case(spec, "lammps"), prep)
    script = (prep / "in.segflow").read_text()
    if tile is not None:
        shutil.copy(SETTLED, prep / "data.init")
        script = script.replace("read_data       data.init",
                                f"read_data       data.init\nreplicate       {tile} {tile} 1")
    script = script.replace("write_restart   final.restart", "write_data dense.data nocoeff")
    (prep / "in.segflow").write_text(script)
    run("lammps", prep, 1)
    return (prep / "dense.data").read_text()


def bench(name: str, work: Path, spec: dict, steps: int, tile: int | None) -> None:
    state = dense_state(work / name, spec, tile)
    rates: dict[tuple[str, int], float] = {}
    per_cpu: dict[tuple[str, int], float] = {}
    for nprocs in (1, 2):
        for engine in ("lammps", "liggghts"):
            case = _case(spec, engine, steps)
            folder = work / name / f"{engine}-{nprocs}"
            render_case(case, folder)
            (folder / "data.init").write_text(state)
            sec, n_steps, atoms, cpu = run(engine, folder, nprocs)
            rates[engine, nprocs] = n_steps * atoms / sec
            per_cpu[engine, nprocs] = n_steps * atoms / cpu
            print(f"{name:8s} {engine:9s} {nprocs} rank(s): {atoms} atoms, {n_steps} steps, "
                  f"{sec:7.2f} s  {rates[engine, nprocs] / 1e6:6.3f} M atom-steps/s, "
                  f"{cpu:7.2f} CPU s  {per_cpu[engine, nprocs] / 1e6:6.3f} M atom-steps/CPU-s",
                  flush=True)
    for nprocs in (1, 2):
        r = rates["liggghts", nprocs] / rates["lammps", nprocs]
        c = per_cpu["liggghts", nprocs] / per_cpu["lammps", nprocs]
        print(f"{name:8s} {nprocs} rank(s): LIGGGHTS / LAMMPS = {r:.2f} (wall), {c:.2f} (CPU)")
    for engine in ("lammps", "liggghts"):
        print(f"{name:8s} {engine:9s} 2-rank speed-up {rates[engine, 2] / rates[engine, 1]:.2f}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--steps", type=int, default=2000)
    ap.add_argument("--tile", type=int, default=4, help="copies of the settled bed along x, y")
    ap.add_argument("--cells", nargs="+", choices=("chute", "annular"),
                    default=["chute", "annular"])
    args = ap.parse_args()
    if not liggghts.available():
        raise SystemExit("LIGGGHTS missing: " + liggghts.INSTALL_HINT)
    print(f"{lammps.lammps_version()} | {liggghts.version()} | load average "
          f"{os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    with tempfile.TemporaryDirectory() as tmp:
        if "chute" in args.cells:
            bench("chute", Path(tmp), chute_spec(args.tile), args.steps, args.tile)
        if "annular" in args.cells:
            bench("annular", Path(tmp), annular_spec(), args.steps, None)


if __name__ == "__main__":
    main()
