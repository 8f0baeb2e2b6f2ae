"""Cost of the campaign's annular continuum job (continuum.coupled_dem). A script, not a test.

Run:  .venv/bin/python benchmarks/bench_coupled_dem.py

Fields like the default campaign's annular case (config/config.yaml: 5 x 6 (r, z) bins between
the wall grains' faces, R = 5.5 ... 9.5 d, bed 5 d deep, wall speed sqrt(g d), 21 windows over
40 sqrt(d/g)) made by a coupled_annular run with C_sr = 0.1 (plus seeded noise 0.02 in c); then
coupled_comparison with the C_sr fit, on one core (CPU seconds), against one coupled run on the
same grid in the same process (the baseline). Target: <= 60 s. Also the fit with a rheology that
differs from the fields' (A = 0.3 against 0.43): the stated C_sr error does not include that.
"""

from __future__ import annotations

import time

import numpy as np

from continuum.coupled import coupled_annular
from continuum.coupled_dem import coupled_comparison
from continuum.fluxes import GeneralizedFlux
from continuum.rheology import NGFParams


def main() -> None:
    nr, nz = 5, 6
    R_i, R_o, H, Om = 5.5, 9.5, 5.0, 0.2
    t = np.arange(0.0, 40.1, 2.0)
    law = GeneralizedFlux(C_sr=0.1, d_large=1.5, d_small=1.0)
    kw = dict(R_i=R_i, R_o=R_o, H=H, Omega=Om, G=1.0, rho_s=1.0, bottom="fixed",  # noqa: C408
              params=NGFParams(A=0.43))
    res = coupled_annular(np.full((2 * nr, 2 * nz), 0.5), flux=law, t_end=t[-1], t_out=t,
                          dt=1.0, flow_every=2, slip_length=1.0, **kw)
    cm = res.c.reshape(t.size, nr, 2, nz, 2).mean((2, 4))
    vm = res.extra["velocity"][0].reshape(nr, 2, nz, 2).mean((1, 3))
    re = np.linspace(R_i, R_o, nr + 1)
    rc = 0.5 * (re[1:] + re[:-1])
    rng = np.random.default_rng(0)
    f = {"t": t, "r_edges": re, "z_edges": np.linspace(1.25, 1.25 + H, nz + 1),
         "c_large": np.clip(cm + 0.02 * rng.normal(size=cm.shape), 0, 1),
         "omega": np.broadcast_to(vm / rc[:, None], cm.shape)}
    c0 = time.process_time()
    coupled_annular(cm[0], flux=law, t_end=t[-1], t_out=t, dt=t[-1] / 40, flow_every=2,
                    slip_length=1.0, **kw)
    base = time.process_time() - c0
    print(f"baseline: one coupled run on {nr} x {nz}: {base:.2f} s CPU")
    for A in (0.43, 0.3):
        c0 = time.process_time()
        out = coupled_comparison(f, Omega=Om, d_large=1.5, d_small=1.0, params=NGFParams(A=A))
        cpu = time.process_time() - c0
        print(f"A = {A}: {cpu:.1f} s CPU ({cpu / base:.1f}x the baseline), {out.info['runs']} "
              f"runs on {out.info['grid']}; C_sr = {out.fit.C_sr:.4g} +- {out.fit.C_sr_err:.2g} "
              f"(fields: 0.1); slip {out.slip_length}; {out.fit.reason}")


if __name__ == "__main__":
    main()
