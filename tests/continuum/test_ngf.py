"""NGF flow: local limit (Bagnold), grid convergence, flow threshold, annular and split-bottom
cells."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp
from numpy.testing import assert_allclose

from continuum import ConvergenceError, ParameterError, exact, ngf
from continuum.ngf_solver import NewtonSolver
from continuum.rheology import NGFParams

TH = np.deg2rad(26.0)
D = 1e-3


def test_local_limit_is_bagnold():
    h = 50 * D
    r = ngf.inclined_plane(h, TH, D, params=NGFParams(A=0.0), n=400)
    vb = exact.bagnold_velocity(r.z_faces, h=h, theta=TH, d=D)
    # A = 0: gamma_dot is the Bagnold shear rate at the cell centres to round-off ...
    I = exact.bagnold_inertial_number(TH)
    gd_exact = I / D * np.sqrt(0.6 * 9.81 * np.cos(TH) * (h - r.z))
    assert_allclose(r.shear_rate, gd_exact, rtol=1e-12)
    # ... and the velocity differs only by the midpoint quadrature of the sqrt(h - z) profile,
    # whose error is O(dz^{3/2}) at the surface: 1.1e-5 of the surface velocity for 400 cells
    assert np.max(np.abs(r.velocity_faces - vb)) / vb.max() < 2e-5
    errs = []
    for A in (0.4, 0.2, 0.1):
        r = ngf.inclined_plane(h, TH, D, params=NGFParams(A=A), n=800)
        vb = exact.bagnold_velocity(r.z_faces, h=h, theta=TH, d=D)
        errs.append(np.max(np.abs(r.velocity_faces - vb)) / vb.max())
    assert errs[0] > errs[1] > errs[2]
    assert errs[-1] < 5e-4


def test_inclined_plane_grid_convergence():
    h = 20 * D
    vs = [ngf.inclined_plane(h, TH, D, n=n).velocity_faces[-1] for n in (50, 100, 200, 400)]
    e = np.abs(np.diff(vs))
    order = np.log2(e[:-1] / e[1:])
    # the source g_loc ~ sqrt(h - z) is singular in its derivative at the free surface, which
    # limits the surface velocity to order 3/2 (observed 1.475, 1.483)
    assert np.all((order > 1.4) & (order < 1.6)), order


def test_h_stop_threshold():
    hs = exact.ngf_h_stop(TH, d=D)
    for f, flows in ((0.9, False), (1.1, True), (3.0, True)):
        h = f * hs
        r = ngf.inclined_plane(h, TH, D, n=200, bc_base=("dirichlet", 0.0), form="dynamic")
        vb = exact.bagnold_velocity(np.array([h]), h=h, theta=TH, d=D)[0]
        ratio = r.velocity_faces[-1] / vb
        if flows:
            assert ratio > 0.02
        else:
            assert ratio < 1e-12
    # thicker layers flow closer to Bagnold
    r3 = ngf.inclined_plane(10 * hs, TH, D, n=400, bc_base=("dirichlet", 0.0), form="dynamic")
    vb3 = exact.bagnold_velocity(np.array([10 * hs]), h=10 * hs, theta=TH, d=D)[0]
    assert 0.5 < r3.velocity_faces[-1] / vb3 < 1.0


def test_planar_shear_without_gravity_is_local_and_uniform():
    H, V, P0 = 20 * D, 0.02, 1000.0
    r = ngf.planar_shear(H, V, P0, D, n=100, rho_s=2500.0)
    assert_allclose(r.velocity_faces[-1], V, rtol=1e-10)
    gd = V / H
    I = gd * D / np.sqrt(P0 / 2500.0)
    p = NGFParams()
    mu_expected = (p.mu_s * p.I_0 + p.mu_2 * I) / (
        p.I_0 + I
    )  # inverse of I = I0 (mu-mu_s)/(mu_2-mu)
    assert_allclose(r.mu, mu_expected, rtol=1e-10)
    assert_allclose(r.shear_rate, gd, rtol=1e-8)


def test_bad_parameters_are_refused():
    with pytest.raises(ParameterError, match="mu_2"):
        NGFParams(mu_s=0.5, mu_2=0.4)
    with pytest.raises(ParameterError, match="'n'"):
        ngf.inclined_plane(50 * D, TH, D, n=20)  # cell 2.5 d > 2 A d
    with pytest.raises(ParameterError, match="theta"):
        ngf.inclined_plane(50 * D, np.deg2rad(50), D, n=200)  # tan > mu_2


def test_annular_grid_convergence_and_signs():
    kw = {"G": 1.0, "rho_s": 1.0}
    res = {n: ngf.annular(20, 40, 30, 1 / 20, 1.0, nr=n, nz=n, **kw) for n in (40, 80)}
    res[56] = ngf.annular(20, 40, 30, 1 / 20, 1.0, nr=56, nz=56, **kw)
    T = [res[n].info["torque_inner"] for n in (40, 56, 80)]
    # torque converges monotonically; relative change between the two finest grids < 0.2 %
    assert T[0] > T[1] > T[2]
    assert abs(T[1] - T[2]) / T[2] < 2e-3
    r = res[80]
    v = r.velocity
    assert np.all(np.diff(r.omega[:, -1]) < 0)  # angular velocity falls off from the inner wall
    assert r.mu.max() < NGFParams().mu_2
    # shear rate is localised at the inner wall and decays with depth at the wall
    assert r.shear_rate[0, -5] > 10 * r.shear_rate[-5, -5]
    assert v.min() >= -1e-12


def test_convergence_failure_reports_residuals():
    g = ngf.AxisymmetricGrid(r=(20, 40), z=(0, 30), nr=30, nz=40)
    cell = ngf._axisym_cell(
        g,
        30,
        0.05,
        material=ngf.Material(NGFParams(), G=1.0, rho_s=1.0, phi=0.6),
        c=None,
        d=1.0,
        d_large=None,
        d_small=None,
        walls={"inner": np.full(40, 0.05), "outer": np.zeros(40), "bottom": None},
        g_bc={},
    )
    assert_allclose([cell.g_floor, cell.g_ref], [5e-12, 5e-5], rtol=1e-12)
    with pytest.raises(ConvergenceError, match="residual history") as exc:
        NewtonSolver(tol=1e-12, max_iter=2).newton(cell, cell.initial_guess())
    assert len(exc.value.residuals) == 2


def test_split_bottom_band():
    r = ngf.split_bottom(40, 28, 16, 1 / 40, 1.0, nr=50, nz=40, G=1.0, rho_s=1.0)
    w = r.omega[:, -1] / (1 / 40)
    assert w[0] < 0.2 and w[-1] > 0.99  # centre nearly at rest, outside co-rotating
    # the surface shear band (max d omega/dr) sits inside the split, near R_s
    rc = r.coords["r"]
    band = rc[np.argmax(np.abs(np.gradient(w, rc)))]
    assert 15 < band < 32


def test_transient_fluidity_relaxes_to_steady_and_stops_below_h_stop():
    h = 20 * D
    r = ngf.inclined_plane_transient(h, TH, D, t_out=[0.05, 5.0], dt=0.01, n=100)
    gs = r.steady_fluidity
    err = np.abs(r.fluidity - gs).max(axis=1) / gs.max()
    assert err[0] > 1e-3 and err[1] < 1e-8
    hs = exact.ngf_h_stop(TH, d=D)
    rd = ngf.inclined_plane_transient(
        0.8 * hs,
        TH,
        D,
        t_out=[0.1, 0.5, 1.5],
        dt=0.01,
        n=40,
        g0=np.full(40, 10.0),
        bc_base=("dirichlet", 0.0),
        form="dynamic",
    )
    top = rd.velocity_faces[:, -1]
    # below h_stop the flow decays monotonically (the trivial state g = 0 is stable)
    assert np.all(np.diff(top) < 0) and top[-1] < 0.02 * top[0]


def fd_jacobian(cell, x, R0, transient=None):
    """Reference Jacobian by forward differences, colour-grouped (5-point stencil: colour =
    (i + 2 j) mod 5), step 1e-7 max(|x|, typ) with typ = omega scale / 1 for ln g. It is badly
    wrong in near-rigid cells, where a step of 1e-7 Omega exceeds the local gradient, so it is a
    check of the analytic Jacobian where both are accurate, not a solver."""
    nr, nz = cell.shape
    n = nr * nz
    typ = np.concatenate([np.full(n, cell.omega_scale), np.ones(n)])
    I, Jx = np.meshgrid(np.arange(nr), np.arange(nz), indexing="ij")
    colour = ((I + 2 * Jx) % 5).ravel()
    hstep = 1e-7 * np.maximum(np.abs(x), typ)
    dR = {}
    for vb in range(2):
        for col in range(5):
            e = np.zeros(2 * n)
            sel = np.flatnonzero(colour == col) + vb * n
            e[sel] = hstep[sel]
            dR[vb, col] = cell.residual(x + e, transient) - R0
    rows, cols, vals = [], [], []
    idx = np.arange(n).reshape(nr, nz)
    for di, dj in ((0, 0), (1, 0), (-1, 0), (0, 1), (0, -1)):
        i0, i1 = max(0, -di), nr - max(0, di)
        j0, j1 = max(0, -dj), nz - max(0, dj)
        rc = idx[i0:i1, j0:j1].ravel()
        nb = idx[i0 + di : i1 + di, j0 + dj : j1 + dj].ravel()
        for vb in range(2):
            colnb = colour[nb]
            for rb in range(2):
                v = np.empty(rc.size)
                for col in range(5):
                    m = colnb == col
                    v[m] = dR[vb, col][rb * n + rc[m]]
                rows.append(rb * n + rc)
                cols.append(vb * n + nb)
                vals.append(v / hstep[vb * n + nb])
    return sp.csc_matrix(
        (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(2 * n, 2 * n)
    )


def test_annular_fast_path_matches_reference_solver():
    """Analytic Jacobian + minimum-degree LU (default) against Newton with the finite-difference
    reference Jacobian and SuperLU, both converged far below the default tolerance (40 x 40,
    case of "A three-dimensional continuum model for coupled size segregation ...")."""
    kw = {"G": 1.0, "rho_s": 1.0, "nr": 40, "nz": 40, "tol": 1e-10}
    fast = ngf.annular(20, 40, 30, 1 / 20, 1.0, **kw)
    ref = ngf.annular(
        20, 40, 30, 1 / 20, 1.0, solver=NewtonSolver(jacobian=fd_jacobian, nest_min=60), **kw
    )
    assert "fallback" not in fast.info and "fallback" not in ref.info
    assert fast.info["residuals"][-1] < 1e-10 and ref.info["residuals"][-1] < 1e-10
    assert_allclose(fast.info["torque_inner"], ref.info["torque_inner"], rtol=1e-6)
    vmax = np.abs(ref.velocity).max()
    assert np.abs(fast.velocity - ref.velocity).max() <= 1e-6 * vmax
    live = ref.fluidity > 1e-3 * ref.fluidity.max()
    assert_allclose(fast.fluidity[live], ref.fluidity[live], rtol=1e-6)


def test_analytic_jacobian_matches_central_differences():
    r = ngf.annular(20, 40, 30, 1 / 20, 1.0, nr=24, nz=27, G=1.0, rho_s=1.0, tol=1e-4, _check=False)
    phys, x = r.cell, r.state.x.copy()
    n = x.size // 2
    rng = np.random.default_rng(3)
    x[:n] *= 1 + 1e-3 * rng.standard_normal(n)  # off the solution, all terms active
    x[n:] += 0.1 * rng.standard_normal(n)
    J = phys.jacobian(x)
    Ji, rmax = phys.jacobian(x, interleaved=True, row_max=True)
    p = np.stack([np.arange(n), np.arange(n) + n], axis=1).ravel()
    assert abs(Ji - J[p][:, p]).max() == 0
    assert_allclose(rmax, abs(Ji).max(axis=1).toarray().ravel(), rtol=0)
    for _ in range(3):
        v = rng.standard_normal(2 * n)
        v[:n] *= 1e-6 * np.abs(x[:n]) + 1e-30  # relative steps: omega spans ~10 decades
        v[n:] *= 1e-6
        fd = (phys.residual(x + v) - phys.residual(x - v)) / 2
        an = J @ v
        assert np.all(np.abs(fd - an) <= 1e-6 * (np.abs(fd) + 1e-3 * np.abs(an).max()))


def _spin_up():
    # R_i = 10 d, R_o = 16 d, H = 10 d, R_i Omega / sqrt(G d) = 1; the bed starts nearly rigid
    # (g0 = 1e-3 of the steady maximum) and the inner wall turns from t = 0
    return ngf.annular_transient(
        10.0, 16.0, 10.0, 0.1, 1.0, nr=12, nz=20, G=1.0, rho_s=1.0,
        t_out=[0.0, 1.0, 10.0, 100.0, 1e3, 1e4], dt=0.2, dt_growth=1.3, dt_max=1e3,
    )  # fmt: skip


def test_transient_annular_relaxes_to_steady_annular():
    """Backward-Euler fluidity dynamics relax to the steady solution of ``annular`` (velocity to
    1e-6 of R_i Omega, fluidity rtol 1e-5, torque rtol 1e-6 at t = 1e4 sqrt(d/g))."""
    r = _spin_up()
    v, vs = r.velocity[-1], r.steady_velocity
    assert np.abs(v - vs).max() <= 1e-6 * 10.0 * 0.1
    assert_allclose(r.fluidity[-1], r.steady_fluidity, rtol=1e-5)
    assert_allclose(r.info["torque_inner"][-1], r.info["torque_inner_steady"], rtol=1e-6)
    # still far from it early on
    assert np.abs(r.velocity[1] - vs).max() > 1e-2 * 10.0 * 0.1


def test_transient_annular_spin_up_signs():
    """Spin-up: the bed turns with the wall (0 <= omega <= Omega), the inner fluidity rises from
    its nearly rigid start, and the torque on the inner cylinder stays positive and falls
    monotonically to its steady value as the bed fluidises."""
    r = _spin_up()
    Om = 0.1
    assert r.omega.min() >= -1e-9 * Om and r.omega.max() <= Om * (1 + 1e-9)
    assert np.all(r.velocity[1:, :, :].mean(axis=(1, 2)) > 0)
    gi = r.fluidity[:, 0, :].mean(axis=1)
    assert gi[1] > 100 * gi[0]
    tq = r.info["torque_inner"]
    assert np.all(tq > 0)
    assert np.all(np.diff(tq) <= 1e-9 * tq[0])
    assert tq[0] > 10 * tq[-1]


def test_transient_term_in_analytic_jacobian():
    r = ngf.annular(10.0, 16.0, 10.0, 0.1, 1.0, nr=12, nz=20, G=1.0, rho_s=1.0, tol=1e-4)
    phys, x = r.cell, r.state.x.copy()
    n = x.size // 2
    rng = np.random.default_rng(5)
    x[n:] += 0.1 * rng.standard_normal(n)
    t0 = phys.dbar * np.sqrt(phys.rho_s / phys.P)
    tr = (t0, 0.3, 0.5 * r.fluidity)
    J = phys.jacobian(x, tr)
    for _ in range(3):
        v = rng.standard_normal(2 * n)
        v[:n] *= 1e-6 * np.abs(x[:n]) + 1e-30
        v[n:] *= 1e-6
        fd = (phys.residual(x + v, tr) - phys.residual(x - v, tr)) / 2
        an = J @ v
        assert np.all(np.abs(fd - an) <= 1e-6 * (np.abs(fd) + 1e-3 * np.abs(an).max()))


def test_1d_problem_objects_are_what_the_drivers_solve():
    """inclined_plane and planar_shear are an InclinedPlane / PlanarShear on a Grid1D with the
    shared Material block, solved by FluiditySolver1D: the same numbers to the bit; the
    problem refuses a bad slope or material naming the field."""
    from continuum.grids import Grid1D

    mat = ngf.Material(NGFParams(), G=9.81, rho_s=2500.0, phi=0.6)
    prob = ngf.InclinedPlane(Grid1D(z0=0.0, z1=30 * D, n=200), TH, np.full(200, D), mat)
    direct = ngf.FluiditySolver1D().solve(prob)
    wrapped = ngf.inclined_plane(30 * D, TH, D, n=200)
    assert np.array_equal(direct.velocity_faces, wrapped.velocity_faces)
    shear = ngf.PlanarShear(Grid1D(z0=0.0, z1=20 * D, n=100), 0.02, 1000.0, np.full(100, D),
                            ngf.Material(G=0.0))
    assert np.array_equal(ngf.FluiditySolver1D().solve(shear).mu,
                          ngf.planar_shear(20 * D, 0.02, 1000.0, D, n=100).mu)
    with pytest.raises(ParameterError, match="theta"):
        ngf.InclinedPlane(prob.grid, np.deg2rad(50), prob.dbar, mat)
    with pytest.raises(ParameterError, match="phi"):
        ngf.Material(phi=0.0)
