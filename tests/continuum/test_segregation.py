"""Segregation transport: exact solutions, convergence order, conservation, bounds, bad input."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

import continuum as C
from continuum import exact
from continuum.fluxes import FlowFields, simple_shear_N


def _z(n: int, H: float = 1.0) -> np.ndarray:
    return (np.arange(n) + 0.5) * H / n


def test_s_profile_steady_second_order():
    S, D = 1.0, 0.1
    errs = []
    for n in (50, 100, 200):
        z = _z(n)
        r = C.solve_segregation_1d(
            z,
            np.full(n, 0.5),
            flux=C.QuadraticFlux(S=S, D=D),
            t_end=40.0,
            t_out=[40.0],
            dt=0.01,
            dt_growth=1.2,
            steady_tol=1e-13,
        )
        errs.append(np.abs(r.c[-1] - exact.s_profile(z, S=S, D=D)).max())
    order = np.log2(np.array(errs[:-1]) / errs[1:])
    assert np.all(order > 1.9), order
    assert errs[-1] < 3e-5


def test_cole_hopf_time_dependent_order():
    S, D, T = 1.0, 0.05, 0.5
    kw = {"S": S, "D": D, "a": 1.0, "b": 30.0, "modes": [40.0, 20.0]}
    errs = []
    for n in (40, 80, 160):
        z = _z(n)
        c0 = exact.cole_hopf(z, 0.0, **kw)
        r = C.solve_segregation_1d(
            z, c0, flux=C.QuadraticFlux(S=S, D=D), t_end=T, t_out=[T], dt=2 * T / n, order=2
        )
        errs.append(np.abs(r.c[-1] - exact.cole_hopf(z, T, **kw)).max())
    order = np.log2(np.array(errs[:-1]) / errs[1:])
    assert np.all(order > 1.9), order
    assert errs[-1] < 1e-4


def test_three_shock_limit():
    """Steady chute (u = 1) approaches Gray & Thornton's three-shock solution as D -> 0."""
    S, c0, n = 1.0, 0.3, 400
    z = _z(n)
    x = np.array([0.3, 0.6, 1.5, 2.0])
    ex = exact.three_shock(x, z, S=S, c0=c0)
    errs = []
    for D in (1e-2, 3e-3, 1e-3):
        r = C.steady_chute(
            z, np.full(n, c0), flux=C.QuadraticFlux(S=S, D=D), u=1.0, x=x, substeps=100
        )
        errs.append(np.mean(np.abs(r.c - ex)))
    assert errs[0] > errs[1] > errs[2]
    assert errs[-1] < 0.01


def test_chute_2d_time_dependent_reaches_marching_solution():
    S, D, c0 = 1.0, 0.01, 0.4
    nx, nz = 30, 40
    g = C.CartesianGrid2D(x=(0.0, 1.5), z=(0.0, 1.0), nx=nx, nz=nz)
    u = lambda x, z: np.ones_like(z)  # noqa: E731
    r2 = C.solve_segregation_2d(
        g,
        np.full((nx, nz), c0),
        flux=C.QuadraticFlux(S=S, D=D),
        u=u,
        t_end=20.0,
        t_out=[20.0],
        c_in=np.full(nz, c0),
        dt=0.05,
        dt_growth=1.3,
        scheme="upwind",
    )
    xs = g.centres[0]
    r1 = C.steady_chute(
        g.centres[1],
        np.full(nz, c0),
        flux=C.QuadraticFlux(S=S, D=D),
        u=1.0,
        x=np.concatenate([[0.0], xs + 0.5 * (xs[1] - xs[0])]),
        scheme="upwind",
    )
    # the 2D implicit upwind steady state equals x-marching with backward Euler in x (same scheme)
    assert_allclose(r2.c[-1], r1.c[1:], atol=1e-8)
    assert r2.c.min() >= -1e-12 and r2.c.max() <= 1 + 1e-12


def _flow(n):
    z = _z(n, 50.0)
    P = 0.6 * 9.81 * np.cos(0.45) * (50.0 - z)
    gd = 0.3 * np.sqrt(P)
    return FlowFields(
        gamma_dot=gd, pressure=P, N=simple_shear_N(n, flow=0, gradient=2), axes3d=(2,)
    )


LAWS = {
    "quadratic": lambda rng, n: C.QuadraticFlux(
        S=rng.uniform(0.5, 2.0, n), D=rng.uniform(0.01, 0.05, n)
    ),
    "cubic": lambda rng, n: C.CubicFlux(S=1.5, D=0.01),
    "gajjar_gray": lambda rng, n: C.GajjarGrayFlux(
        S=rng.uniform(0.5, 2, n + 1), D=0.004, gamma=0.8
    ),
    "drag": lambda rng, n: C.DragFlux(force=rng.uniform(-1.0, 5.0, n), d_large=1.5, d_small=1.0),
    "generalized": lambda rng, n: C.GeneralizedFlux(C_sr=0.2, d_large=1.5, d_small=1.0),
}


@pytest.mark.parametrize("law", sorted(LAWS))
def test_mass_and_bounds_every_law(law, rng):
    n = 60
    H = 50.0 if law in ("drag", "generalized") else 1.0
    z = _z(n, H)
    c0 = np.clip(rng.uniform(0, 1, n), 0, 1)
    c0[:5] = 0.0
    c0[-5:] = 1.0
    flow = _flow(n) if law in ("drag", "generalized") else None
    r = C.solve_segregation_1d(
        z, c0, flux=LAWS[law](rng, n), t_end=5.0, t_out=6, dt=0.05, flow=flow
    )
    m = r.c.sum(axis=1)
    assert_allclose(m, m[0], rtol=1e-12, atol=0)
    assert r.c.min() >= -1e-12 and r.c.max() <= 1 + 1e-12


@pytest.mark.parametrize("law", sorted(LAWS))
def test_banded_jacobian_is_the_sparse_jacobian_every_law(law, rng):
    """The 1D solver's tridiagonal Jacobian (built without a sparse matrix) is entry for entry
    the general sparse one, on a random state with both central and upwinded faces; and it is
    the derivative of the divergence (central differences, every column)."""
    from continuum.segregation import SegregationPDE

    n = 24
    H = 50.0 if law in ("drag", "generalized") else 1.0
    grid = C.Grid1D(z0=0.0, z1=H, n=n)
    flow = _flow(n) if law in ("drag", "generalized") else None
    pde = SegregationPDE(grid=grid, flux=LAWS[law](rng, n), flow=flow)
    c = rng.uniform(0.05, 0.95, n)
    pde.update_coefficients(c)
    div_s, J = pde.jacobian_of_divergence(c)
    div_b, ab = pde.banded_jacobian_of_divergence(c)
    dense = np.zeros((n, n))
    for i in range(n):
        for j in range(max(0, i - 1), min(n, i + 2)):
            dense[i, j] = ab[1 + i - j, j]
    assert_allclose(div_b, div_s, rtol=0, atol=0)
    assert_allclose(dense, J.toarray(), rtol=1e-14, atol=1e-14 * np.abs(dense).max())
    h = 1e-6
    fd = np.column_stack([(pde.flux_divergence(c + h * e)[0] - pde.flux_divergence(c - h * e)[0])
                          / (2 * h) for e in np.eye(n)])
    assert_allclose(dense, fd, rtol=0, atol=1e-6 * max(1.0, np.abs(dense).max()))


def test_polydisperse_conservation_bounds_and_order(rng):
    S = np.array(
        [[0, 1.0, 0.125], [-1.0, 0, 0.375], [-0.125, -0.375, 0]]
    )  # l, m, s (Gray 2018 fig 8)
    n = 80
    phi = rng.dirichlet([2, 2, 2], size=n).T
    r = C.solve_polydisperse_1d(
        _z(n), phi, flux=C.PolydisperseFlux(S=S, D=1e-3), t_end=8.0, t_out=5, dt=0.02
    )
    assert_allclose(r.c.sum(axis=2), np.broadcast_to(phi.sum(axis=1), (5, 3)), rtol=1e-12)
    assert_allclose(r.c.sum(axis=1), 1.0, atol=1e-12)
    assert r.c.min() >= -1e-12
    # classes order by rise rate: large on top, small at the bottom
    fin = r.c[-1]
    assert fin[0, -5:].mean() > 0.9 and fin[2, :5].mean() > 0.9


def test_gajjar_gray_normalisation():
    c = np.linspace(0, 1, 200001)
    for gamma in (0.0, 0.3, 0.6, 1.0):
        A = C.gajjar_gray_normalisation(gamma)
        phi = 1 - c
        assert_allclose(np.max(A * phi * (1 - phi) * (1 - gamma * phi)), 0.25, rtol=1e-8)
    assert_allclose(C.gajjar_gray_normalisation(1.0), 27 / 16)


def test_invariants_reduce_to_in_plane_and_anti_plane_values():
    n = 4
    ez = np.tile([0.0, 0.0, 1.0], (n, 1))
    assert_allclose(C.k_invariant(ez, simple_shear_N(n, flow=0, gradient=2)), 0.5)
    assert_allclose(C.k_invariant(ez, simple_shear_N(n, flow=0, gradient=1)), 0.0, atol=1e-15)
    law = C.GeneralizedFlux(C_sr=0.0)
    g = C.Grid1D(z0=0, z1=1, n=n)
    c = np.linspace(0.2, 0.8, n)
    P = np.linspace(4.0, 1.0, n)
    fl_in = FlowFields(gamma_dot=np.ones(n), pressure=P, N=simple_shear_N(n, flow=0, gradient=2))
    co = law.cell_coefficients(c, g, fl_in)
    assert_allclose(co["C_diff"], law.C_diff_in, rtol=1e-12)
    assert_allclose(co["C_P"], law.C_P_in, rtol=1e-12)
    fl_anti = FlowFields(gamma_dot=np.ones(n), pressure=P, N=simple_shear_N(n, flow=0, gradient=1))
    co = law.cell_coefficients(c, g, fl_anti)
    assert_allclose(co["C_diff"], law.C_diff_anti(co["I"]), rtol=1e-12)


def test_explicit_matches_implicit_and_refuses_unstable_dt():
    n = 50
    z = _z(n)
    c0 = exact.cole_hopf(z, 0.0, S=1.0, D=0.05, a=1, b=30, modes=[40, 20])
    fl = C.QuadraticFlux(S=1.0, D=0.05)
    re = C.solve_segregation_1d(z, c0, flux=fl, t_end=0.2, t_out=[0.2], explicit=True)
    ri = C.solve_segregation_1d(z, c0, flux=fl, t_end=0.2, t_out=[0.2], dt=1e-4)
    # both first order in time; explicit dt ~ 1.6e-3 -> O(dt) difference
    assert_allclose(re.c[-1], ri.c[-1], atol=1e-3)
    with pytest.raises(C.ParameterError, match="dt"):
        C.solve_segregation_1d(z, c0, flux=fl, t_end=0.2, t_out=[0.2], explicit=True, dt=0.01)


def test_bad_input_is_refused():
    z = _z(10)
    with pytest.raises(C.ParameterError, match="'D'"):
        C.QuadraticFlux(S=1.0, D=-0.1)
    with pytest.raises(C.ParameterError, match="c0"):
        C.solve_segregation_1d(z, np.full(10, 1.2), flux=C.QuadraticFlux(S=1, D=0.1), t_end=1)
    with pytest.raises(C.ParameterError, match="gamma"):
        C.GajjarGrayFlux(S=1, D=0.1, gamma=1.5)
    with pytest.raises(C.ParameterError, match="antisymmetric"):
        C.PolydisperseFlux(S=np.ones((3, 3)))
    with pytest.raises(C.ParameterError, match="diffusivity"):
        C.solve_segregation_1d(
            z, np.full(10, 0.5), flux=C.QuadraticFlux(S=1, D=0.1), t_end=1, diffusivity=-1.0
        )


def test_hdf5_round_trip(tmp_path):
    import h5py

    from segflow.provenance import provenance

    n = 20
    r = C.solve_segregation_1d(
        _z(n), np.full(n, 0.5), flux=C.QuadraticFlux(S=1, D=0.1), t_end=1.0, t_out=3
    )
    p = r.to_hdf5(tmp_path / "seg.h5", provenance(stage="continuum"))
    with h5py.File(p) as fh:
        assert fh.attrs["kind"] == "continuum"
        assert_allclose(fh["c"][...], r.c)
        assert fh["z"].attrs["units"] == "m"
