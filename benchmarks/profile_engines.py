"""Where a step's time goes in LAMMPS and in LIGGGHTS on the same dense annular cell, 1 rank.

Run:  nice -n 10 .venv/bin/python benchmarks/profile_engines.py [--steps 1000]

The annular cell of ``bench_engines.py`` (Hertz-Mindlin, R_i = 6 d, R_o = 12 d, H = 5 d,
rough walls) is poured and turned on LAMMPS; both engines then run ``--steps`` turning steps
from that state on one rank. LAMMPS runs with ``timer full`` (its loop-time breakdown with
the CPU time of each section); LIGGGHTS prints its own breakdown. Printed: each engine's
sections (Pair, Neigh, Comm, Modify = the fixes, walls included, Output, Other) in seconds
and in % of its loop, the loop's CPU seconds (loop time x % CPU use), and the ratio of the
two engines per section. The machine's load average is printed with it.
"""

from __future__ import annotations

import argparse
import os
import re
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_engines import _case, annular_spec, dense_state, run

from segflow.engines import lammps, liggghts
from segflow.render import render_case

SECTION = re.compile(r"^(Pair|Neigh|Comm|Modify|Output|Other)\s*\|(.*)$", re.MULTILINE)
CPU_USE = re.compile(r"([\d.]+)% CPU use")


def breakdown(log: str) -> dict[str, float]:
    """Section -> average seconds of the last run's breakdown table in an engine log (the
    column headed "avg time": ``timer full`` adds CPU-time columns)."""
    last = log[log.rfind("Loop time"):]
    head = next(ln for ln in last.splitlines() if ln.startswith("Section"))
    col = [c.strip() for c in head.split("|")].index("avg time") - 1
    out = {}
    for name, rest in SECTION.findall(last):
        out[name] = float([c.strip() for c in rest.split("|")][col])
    return out


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=1000)
    args = ap.parse_args(argv)
    if not 100 <= args.steps <= 100_000:
        raise SystemExit(f"--steps: {args.steps}: must be 100 .. 100000")
    if not liggghts.available():
        raise SystemExit("LIGGGHTS missing: " + liggghts.INSTALL_HINT)
    print(f"{lammps.lammps_version()} | {liggghts.version()} | load average "
          f"{os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    spec = annular_spec()
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        state = dense_state(work / "annular", spec, None)
        tables = {}
        for engine in ("lammps", "liggghts"):
            folder = work / engine
            render_case(_case(spec, engine, args.steps), folder)
            (folder / "data.init").write_text(state)
            if engine == "lammps":
                script = (folder / "in.segflow").read_text()
                (folder / "in.segflow").write_text("timer full\n" + script)
            sec, steps, atoms, cpu = run(engine, folder, 1)
            log = (folder / "log.lammps").read_text(errors="replace")
            pct = CPU_USE.findall(log)
            tables[engine] = breakdown(log)
            loop_cpu = sec * float(pct[-1]) / 100 if pct else float("nan")
            print(f"{engine:9s} {atoms} atoms, {steps} steps: loop {sec:.2f} s, loop CPU "
                  f"{loop_cpu:.2f} s, process CPU {cpu:.2f} s")
        print(f"{'section':8s} {'LAMMPS s':>9s} {'%':>5s} {'LIGGGHTS s':>10s} {'%':>5s} "
              f"{'LAMMPS / LIGGGHTS':>18s}")
        tl, tg = (sum(tables[e].values()) for e in ("lammps", "liggghts"))
        for name in ("Pair", "Neigh", "Comm", "Modify", "Output", "Other"):
            a, b = tables["lammps"].get(name, 0.0), tables["liggghts"].get(name, 0.0)
            ratio = f"{a / b:18.2f}" if b > 0 else f"{'-':>18s}"
            print(f"{name:8s} {a:9.3f} {100 * a / tl:5.1f} {b:10.3f} {100 * b / tg:5.1f} {ratio}")


if __name__ == "__main__":
    main(sys.argv[1:])
