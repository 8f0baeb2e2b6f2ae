"""Regenerate ``chute_settled.data``: the reduced seed-003-like chute poured on LAMMPS.

The chute of ``chute-dem-segregation-reduced`` (seed 3003, Hertz E = 5 MPa, nu = 0.45, e = 0.4,
mu = 0.4, tangential damping 0, timestep t_c / 25) is rendered, its pour stage (0.5 s under
untilted gravity) is run on LAMMPS and the settled bed is written with ``write_data``. Both
engines start the chute comparison of ``tests/test_liggghts_cells.py`` from this file.

    PYTHONPATH=. .venv/bin/python tests/data/liggghts/make_chute_settled.py
"""

from __future__ import annotations

import subprocess
import tempfile
from pathlib import Path

from segflow.case import derive, load_case
from segflow.engines.lammps import engine_command, engine_env
from segflow.presets import preset
from segflow.render import render_case


def main() -> None:
    spec = preset("chute-dem-segregation-reduced", contact={"tangential_damping": 0.0},
                  run={"seed": 3003, "duration": 2.0})
    spec["run"]["timestep"] = derive(load_case(spec)).contact_time / 25.0
    case = load_case(spec)
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        render_case(case, work)
        script = (work / "in.segflow").read_text().split("# ---- stage 2")[0]
        (work / "in.segflow").write_text(script + "write_data settled.data nocoeff\n")
        subprocess.run(engine_command(1), cwd=work, env=engine_env(), check=True)
        target = Path(__file__).with_name("chute_settled.data")
        target.write_text((work / "settled.data").read_text())
        print("wrote", target)


if __name__ == "__main__":
    main()
