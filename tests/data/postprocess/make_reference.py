"""Regenerate tests/data/postprocess/shear_cell/reference.npz from the committed fixture.

Run from the repository root after `bash tests/data/postprocess/make_fixture.sh`:

    .venv/bin/python tests/data/postprocess/make_reference.py

The regression test (tests/postprocess/test_regression.py) recomputes exactly these
quantities with the same settings and compares them with a tolerance.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

import postprocess as pp

HERE = Path(__file__).resolve().parent / "shear_cell"
SETTINGS = {"nbins": 12, "window": 3, "width": 1.2, "kernel": "gaussian"}
FIELDS = ("phi", "c_large", "velocity", "shear_rate", "stress_kinetic", "stress_contact",
          "stress_total", "pressure", "mu", "inertial_number", "stress_partial",
          "intrinsic_q_over_p", "mean_diameter")


def compute() -> dict[str, np.ndarray]:
    f = pp.profile_fields(HERE, **SETTINGS)
    out = {name: getattr(f, name) for name in FIELDS}
    out["z"] = f.z
    seg = pp.degree_of_segregation(HERE)
    out["alpha"] = seg.alpha
    out["z_com_large"] = seg.z_com_large
    drag = pp.percolation_and_drag(HERE, n_blocks=3)
    for k in ("w_p", "p", "I", "kappa", "d_bar", "phi"):
        out["drag_" + k] = np.asarray(drag[k])
    d = pp.diffusivity(HERE, n_blocks=2, max_lag=2, min_lag=1)
    out["D_y"], out["D_z"] = np.asarray(d["D_y"]), np.asarray(d["D_z"])
    out["contact_counts"] = pp.contact_counts(HERE, [1, 50, 100, 250])["counts"]
    return out


if __name__ == "__main__":
    np.savez(HERE / "reference.npz", **compute())
    print(f"wrote {HERE / 'reference.npz'}")
