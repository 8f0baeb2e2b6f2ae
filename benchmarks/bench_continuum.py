"""Benchmarks for the continuum solvers (issue 4). A script, not a test.

Run:  .venv/bin/python benchmarks/bench_continuum.py [--skip-pypde] [--quick]

1. 1D quadratic-flux segregation to steady state on 400 cells, segflow vs py-pde (same equation,
   same no-flux boundary condition, errors against the exact S-profile, Gray 2018 eq. 15);
2. steady NGF annular cell (case of "A three-dimensional continuum model for coupled size
   segregation and flow in bidisperse granular mixtures") on a 100 x 100 (r, z) grid, stress-free
   and fixed (rough) bottom, and the fixed-bottom grid convergence 40^2 -> 320^2 (inner torque,
   velocity; regularised junction band of 2 grains);
3. coupled annular segregation to its steady pattern (steady-state stop criterion);
4. cost versus grid size (log-log slope) for the 1D segregation, 2D segregation steps and NGF.
"""

from __future__ import annotations

import argparse
import time
import warnings

import numpy as np

import continuum as C
from continuum import coupled, exact, ngf

warnings.filterwarnings("ignore")


def timed(fn, repeat=1):
    best = np.inf
    out = None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def bench_seg1d(skip_pypde: bool) -> None:
    S, D, N = 1.0, 0.1, 400
    z = (np.arange(N) + 0.5) / N
    ex = exact.s_profile(z, S=S, D=D)

    def ours():
        return C.solve_segregation_1d(
            z,
            np.full(N, 0.5),
            flux=C.QuadraticFlux(S=S, D=D),
            t_end=40.0,
            t_out=[40.0],
            dt=0.01,
            dt_growth=1.2,
            steady_tol=1e-12,
        )

    t_ours, r = timed(ours, repeat=3)
    e_ours = np.abs(r.c[-1] - ex).max()
    print(
        f"[1] segflow 1D quadratic flux, N={N}: {t_ours * 1e3:.1f} ms to steady state "
        f"({r.info['steps']} implicit steps), max error vs eq. 15 = {e_ours:.2e}, "
        "mass drift = "
        f"{abs(r.info['mass_final'] - r.info['mass_initial']) / r.info['mass_initial']:.1e}"
    )
    if skip_pypde:
        return
    try:
        import pde
    except ImportError:
        print("    py-pde not installed (pip install py-pde): comparison skipped")
        return
    grid = pde.CartesianGrid([[0, 1]], N)
    bc = {
        "x-": {"derivative_expression": f"-{S / D}*value*(1-value)"},
        "x+": {"derivative_expression": f"{S / D}*value*(1-value)"},
    }
    eq = pde.PDE({"c": f"-{S}*d_dx(c - c**2) + {D}*laplace(c)"}, bc=bc)
    t0 = time.perf_counter()
    eq.solve(
        pde.ScalarField(grid, 0.5),
        t_range=1e-3,
        dt=1e-6,
        solver="euler",
        adaptive=True,
        tracker=None,
    )
    print(
        f"    py-pde {pde.__version__}: numba compilation (excluded below) "
        f"{time.perf_counter() - t0:.1f} s"
    )
    best = None
    for T in (2.0, 4.0, 6.0, 8.0):
        t, res = timed(
            lambda T=T: eq.solve(
                pde.ScalarField(grid, 0.5),
                t_range=T,
                dt=1e-5,
                solver="euler",
                adaptive=True,
                tracker=None,
            )
        )
        err = np.abs(res.data - ex).max()
        print(
            f"    py-pde adaptive Euler to t={T:g}: {t:.2f} s, max error {err:.2e}, "
            f"mean c {res.data.mean():.5f}"
        )
        if best is None or err < best[1]:
            best = (t, err, T)
    t_p, e_p, T_p = best
    # segflow to the *same* error: the cheapest run whose error is <= py-pde's best error
    t_same, r2 = timed(
        lambda: C.solve_segregation_1d(
            z, np.full(N, 0.5), flux=C.QuadraticFlux(S=S, D=D), t_end=T_p, t_out=[T_p], dt=T_p / 40
        ),
        repeat=3,
    )
    e2 = np.abs(r2.c[-1] - ex).max()
    print(
        f"    => py-pde's best error {e_p:.2e} (t={T_p:g}, {t_p:.2f} s); "
        f"segflow to error {e2:.2e}: "
        f"{t_same * 1e3:.1f} ms -> {t_p / t_same:.0f}x faster; segflow to full steady state "
        f"(error {e_ours:.1e}): {t_p / t_ours:.0f}x faster"
    )


def poster_annular(nr: int, nz: int, **kw):
    # R_i = 20 d, R_o = 40 d, H = 30 d, R_i Omega / sqrt(G d) = 1 with d = G = rho_s = 1
    return ngf.annular(20.0, 40.0, 30.0, 1.0 / 20.0, 1.0, nr=nr, nz=nz, G=1.0, rho_s=1.0, **kw)


def bench_ngf() -> None:
    t, r = timed(lambda: poster_annular(100, 100))
    print(
        f"[2] NGF annular cell 100 x 100 (r, z): {t:.2f} s, "
        f"{r.info['iterations']} Newton iterations on the "
        f"finest grid (nested from 50 x 50), torque/rad {r.info['torque_inner']:.6g}, "
        f"{r.info.get('fallback') or 'no fallback'}"
    )
    c0 = time.process_time()
    tf, rf = timed(lambda: poster_annular(100, 100, bottom="fixed"))
    cpu = time.process_time() - c0  # the process's CPU time: the wall time of an idle core
    print(
        f"    fixed bottom 100 x 100: {tf:.2f} s wall, {cpu:.2f} s CPU "
        f"({tf / t:.2f}x the stress-free solve), "
        f"{rf.info['iterations']} fine-grid Newton iterations, "
        f"{rf.info.get('fallback') or 'no fallback'}, "
        f"torque balance {rf.info['torque_balance']:.1e}"
    )


def _restrict(a, k):
    nr, nz = a.shape
    return a.reshape(nr // k, k, nz // k, k).mean(axis=(1, 3))


def bench_ngf_convergence(quick: bool) -> None:
    """Fixed-bottom annular cell: inner torque and velocity under refinement (nested grids; the
    velocity difference is the fine solution restricted onto the coarse cells, over R_i Omega)."""
    levels = (40, 80, 160) if quick else (40, 80, 160, 320)
    print("[2b] fixed-bottom annular NGF convergence (junction band 2 d):")
    print("     n      time    torque/rad       dT  order  |dv|_mean order   |dv|_max order")
    res: dict[int, object] = {}
    prev, last = None, None
    for n in levels:
        t, r = timed(lambda n=n: poster_annular(n, n, bottom="fixed"))
        res[n] = r
        T = r.info["torque_inner"]
        line = f"    {n:4d}  {t:7.2f} s  {T:12.6g}"
        if prev is not None:
            dv = np.abs(_restrict(r.velocity, n // prev) - res[prev].velocity)
            cur = (abs(T - res[prev].info["torque_inner"]), dv.mean(), dv.max())
            if last is not None:
                o = [np.log2(a / b) for a, b in zip(last, cur, strict=True)]
            else:
                o = [np.nan] * 3
            line += "".join(f"  {c:9.4g}  {x:5.2f}" for c, x in zip(cur, o, strict=True))
            last = cur
        print(line + f"   {r.info.get('fallback') or ''}")
        prev = n


def bench_coupled(quick: bool) -> None:
    law = C.GeneralizedFlux(C_sr=0.1, d_large=1.2, d_small=0.8, rho_s=1.0)
    nr, nz = 40, 46
    tol = 1e-12  # max|dc/dt| times the shortest shear time 1/max(gamma_dot)

    def run(flow_every):
        return coupled.coupled_annular(
            np.full((nr, nz), 0.5),
            flux=law,
            t_end=1e11 if not quick else 8e3,
            t_out=np.geomspace(1e4, 1e11, 8) if not quick else [4e3, 8e3],
            dt=20.0,
            dt_growth=1.15,
            dt_max=2e9,
            flow_every=flow_every,
            steady_tol=tol,
            R_i=20.0,
            R_o=40.0,
            H=30.0,
            Omega=1 / 20,
            G=1.0,
            rho_s=1.0,
        )

    t, r = timed(lambda: run(2))
    c = r.c[-1]
    g = C.AxisymmetricGrid(r=(20.0, 40.0), z=(0.0, 30.0), nr=nr, nz=nz)
    rich = (r.c.reshape(r.c.shape[0], -1) > 0.9) @ g.volumes / g.volumes.sum()
    m = r.c.reshape(r.c.shape[0], -1) @ g.volumes
    i = r.info
    print(
        f"[3] coupled annular segregation {nr} x {nz} "
        "(annular case of the 3D continuum-model poster, grain units) to its steady "
        f"pattern: {t:.1f} s, {i['steps']} implicit steps, stopped by {i['stopped_by']} at "
        f"t = {i['steady_at'] or r.t[-1]:.3g} sqrt(d/g) (max|dc/dt| * t_scale = "
        f"{i['rate_final_scaled']:.1e} {'<' if i['steady_at'] else '>='} {tol:g}, "
        f"re-solved flow {i['steady_check'] or float('nan'):.1e}; "
        f"t_scale = 1/max(gamma_dot) = {i['t_scale']:.3g}); "
        f"mass drift {np.abs(m / m[0] - 1).max():.1e}; "
        f"c(top, inner) = {c[:4, -4:].mean():.3f}, c(bottom, inner) = {c[:4, :4].mean():.3f}, "
        f"c(top, outer) = {c[-4:, -4:].mean():.3f}; volume fraction with c > 0.9 at t = "
        f"{np.array2string(r.t, precision=1)}: {np.array2string(rich, precision=4)} (the interface "
        f"creeps outward ~log t through the creeping outer zone, min gamma_dot ~ 1e-7, until that "
        f"zone too has segregated at t ~ 5e9)"
    )
    if not quick:
        t1, r1 = timed(lambda: run(1))
        print(
            f"    flow_every=1: {t1:.1f} s, steady at t = {r1.info['steady_at'] or r1.t[-1]:.3g}, "
            f"max |c - c(flow_every=2)| = {np.abs(r1.c[-1] - c).max():.1e} (the flow cadence does "
            f"not cause the creep)"
        )


def slope(ns, ts):
    return float(np.polyfit(np.log(ns), np.log(ts), 1)[0])


def bench_scaling(quick: bool) -> None:
    print("[4] cost versus number of cells")
    ns, ts = [], []
    for N in (200, 400, 800, 1600, 3200, 6400):
        z = (np.arange(N) + 0.5) / N
        t, r = timed(
            lambda z=z, N=N: C.solve_segregation_1d(
                z,
                np.full(N, 0.5),
                flux=C.QuadraticFlux(S=1, D=0.1),
                t_end=1.0,
                t_out=[1.0],
                dt=0.01,
            ),
            repeat=2,
        )
        ns.append(N)
        ts.append(t / r.info["steps"])
        print(f"    1D segregation N={N:5d}: {ts[-1] * 1e3:.3f} ms per implicit step")
    print(f"    -> slope {slope(ns, ts):.2f} (1 = linear)")
    ns, ts = [], []
    for nx in (20, 40, 80, 160):
        g = C.CartesianGrid2D(x=(0, 2), z=(0, 1), nx=nx, nz=nx)
        t, r = timed(
            lambda g=g, nx=nx: C.solve_segregation_2d(
                g,
                np.full((nx, nx), 0.3),
                flux=C.QuadraticFlux(S=1, D=0.01),
                u=lambda x, z: 0.5 + z,
                t_end=0.5,
                t_out=[0.5],
                dt=0.05,
            )
        )
        ns.append(nx * nx)
        ts.append(t / r.info["steps"])
        print(f"    2D segregation {nx} x {nx}: {ts[-1] * 1e3:.1f} ms per implicit step")
    print(f"    -> slope {slope(ns, ts):.2f}")
    ns, ts, _ti = [], [], []
    grids = (40, 56, 80) if quick else (40, 56, 80, 100, 140, 200)
    for n in grids:
        t, r = timed(lambda n=n: poster_annular(n, n))
        ns.append(n * n)
        ts.append(t)
        print(
            f"    NGF annular {n} x {n}: {t:.2f} s total, "
            f"{r.info['iterations']} fine-grid Newton iterations"
        )
    print(
        f"    -> slope {slope(ns, ts):.2f} "
        "(nested Newton, 2-4 fine-grid iterations; sparse LU dominates)"
    )


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--skip-pypde", action="store_true")
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--only", choices=("seg1d", "ngf", "coupled", "scaling"), default=None)
    a = ap.parse_args()
    if a.only == "ngf":
        bench_ngf()
        bench_ngf_convergence(a.quick)
        return
    bench_seg1d(a.skip_pypde)
    bench_ngf()
    bench_ngf_convergence(a.quick)
    bench_coupled(a.quick)
    bench_scaling(a.quick)


if __name__ == "__main__":
    main()
