"""Cost of the physics watchdog's thermo column ``dmin`` (compute pair/local + reduce min).

Run:  .venv/bin/python benchmarks/bench_watchdog.py [--thermo-every 0]

Renders a reduced chute and a small shear cell, then runs each rendered script twice with the
bare ``lmp`` binary on 1 rank, side by side in this one process: as rendered, and with the
``dmin`` computes taken out (the column printed as 0), interleaved, the minimum of
``--repeat`` runs each. Prints the engine's CPU time (user + system) of each and their
ratio (target: the watchdog costs <= 3 % at the presets' thermo cadence).
``--thermo-every N`` forces a thermo line every N steps to show the worst case.

Measured on the shared 2-core machine (noise about +-8 %): at the presets' cadence 0.99
(chute) and 0.92 (shear cell), i.e. no measurable cost; a thermo line every 20 steps costs
1.20 and 1.12.
"""

from __future__ import annotations

import argparse
import re
import resource
import subprocess
import tempfile
import warnings
from pathlib import Path

from segflow.case import CaseWarning, load_case
from segflow.engines.lammps import engine_env, lammps_binary
from segflow.presets import preset
from segflow.render import render_case


def _without_dmin(script: str) -> str:
    out = []
    for line in script.splitlines():
        if re.match(r"^(group\s+th_flowing|compute\s+th_pairs|compute\s+th_dmin)\b", line):
            continue
        if re.match(r"^variable\s+th_dmin\b", line):
            line = "variable        th_dmin equal 0"
        out.append(line)
    return "\n".join(out) + "\n"


def _run(folder: Path, script: str) -> float:
    """CPU seconds (user + system) of one engine run: less sensitive to other load than wall."""
    (folder / "in.bench").write_text(script)
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    subprocess.run([str(lammps_binary()), "-in", "in.bench", "-log", "log.bench", "-screen",
                    "none", "-nocite"], cwd=folder, env=engine_env(), check=True)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--thermo-every", type=int, default=0,
                    help="force a thermo line every N steps (0: the preset's cadence)")
    ap.add_argument("--repeat", type=int, default=3, help="interleaved repeats (minimum kept)")
    args = ap.parse_args()
    cases = {
        "chute-coupled-ngf-reduced": preset("chute-coupled-ngf-reduced",
                                        run={"settle_time": 4.0, "duration": 4.0}),
        "shear-bancroft-johnson-2021-reduced": preset("shear-bancroft-johnson-2021-reduced",
                                        run={"settle_time": 1.0, "duration": 2.0}),
    }
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", CaseWarning)
        for name, spec in cases.items():
            with tempfile.TemporaryDirectory() as tmp:
                folder = Path(tmp)
                render_case(load_case(spec), folder)
                script = (folder / "in.segflow").read_text()
                if args.thermo_every:
                    script = re.sub(r"(fix\s+thermo_table all print )\d+",
                                    rf"\g<1>{args.thermo_every}", script)
                with_dmin, without = [], []
                for _ in range(args.repeat):  # interleaved, minimum of each
                    with_dmin.append(_run(folder, script))
                    without.append(_run(folder, _without_dmin(script)))
                print(f"{name}: CPU with dmin {min(with_dmin):.2f} s, without "
                      f"{min(without):.2f} s, ratio {min(with_dmin) / min(without):.3f}")


if __name__ == "__main__":
    main()
