"""Converged NGF with walls: the regularised wall-junction band gives grid convergence at order
>= 1 (torque, velocity) for the fixed-bottom annular and the split-bottom cells; torques balance;
the rheology is swappable (Kamrin & Koval 2012 cooperativity length)."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from numpy.testing import assert_allclose

from continuum import ngf
from continuum.ngf_solver import NewtonSolver
from continuum.rheology import KamrinKoval2012, NGFParams


def _restrict(a, k):
    nr, nz = a.shape
    return a.reshape(nr // k, k, nz // k, k).mean(axis=(1, 3))


def _orders(results, torque):
    """Observed orders from three nested grids: torque differences and the velocity difference
    (fine restricted onto coarse: mean and max over cells, relative to the wall speed)."""
    ns = sorted(results)
    T = np.array([torque(results[n]) for n in ns])
    dT = np.abs(np.diff(T))
    ev1, evm = [], []
    for a, b in itertools.pairwise(ns):
        dv = np.abs(_restrict(results[b].velocity, b // a) - results[a].velocity)
        ev1.append(dv.mean())
        evm.append(dv.max())
    lg = lambda e: float(np.log2(e[0] / e[1]))  # noqa: E731
    return lg(dT), lg(ev1), lg(evm), T


def test_fixed_bottom_annular_converges_with_junction_band():
    """R_i = 10 d, R_o = 16 d, H = 10 d, fixed rough bottom, 12^2 / 24^2 / 48^2 (cells 0.5 d to
    0.125 d): inner torque order >= 1 (measured 1.18), mean velocity error order >= 1.5 (1.79)
    (a one-grain band gives 0.46 on these grids, see ``ngf.annular``). Torques balance to
    round-off; no Newton fallback."""
    kw = {"G": 1.0, "rho_s": 1.0, "bottom": "fixed", "_check": False}
    res = {n: ngf.annular(10, 16, 10, 0.1, 1.0, nr=n, nz=n, **kw) for n in (12, 24, 48)}
    oT, ov1, _ovm, T = _orders(res, lambda r: r.info["torque_inner"])
    assert oT >= 1.0 and ov1 >= 1.5, (oT, ov1)
    assert np.all(np.diff(T) < 0)  # monotone from above
    assert "fallback" not in res[48].info
    for r in res.values():
        assert "fallback" not in r.info
        assert r.info["corner_band"] == 2.0
        tq = r.info["torques"]
        # inner = outer + bottom (torques transmitted to the walls at rest), to round-off
        assert_allclose(tq["inner"], -(tq["outer"] + tq["bottom"]), rtol=1e-12)
        assert r.info["torque_balance"] < 1e-12


@pytest.mark.slow
def test_split_bottom_converges_with_split_band():
    """Split-bottom R = 12 d, R_s = 8 d, H = 6 d, 16x8 / 32x16 / 64x32: outer-wall torque order
    >= 1 (measured 1.79), mean velocity error order >= 1.5 (2.09); torques balance."""
    kw = {"G": 1.0, "rho_s": 1.0, "_check": False}
    res = {n: ngf.split_bottom(12, 8, 6, 1 / 12, 1.0, nr=n, nz=n // 2, **kw) for n in (16, 32, 64)}
    oT, ov1, _ovm, _T = _orders(res, lambda r: r.info["torques"]["outer"])
    assert oT >= 1.0 and ov1 >= 1.5, (oT, ov1)
    for r in res.values():
        tq = r.info["torques"]
        assert tq["outer"] > 0 and tq["bottom"] < 0  # the turning wall drives, the disc holds
        assert r.info["torque_balance"] < 1e-10


def test_torque_balance_without_projection_is_the_tolerance():
    """Without the momentum projection the torque imbalance is set by the Newton tolerance;
    with it (default) it is round-off whatever the tolerance."""
    kw = {"G": 1.0, "rho_s": 1.0, "nr": 24, "nz": 24, "bottom": "fixed", "_check": False}
    loose = ngf.annular(
        10, 16, 10, 0.1, 1.0, solver=NewtonSolver(tol=1e-3, project_momentum=False), **kw
    )
    proj = ngf.annular(10, 16, 10, 0.1, 1.0, solver=NewtonSolver(tol=1e-3), **kw)
    assert proj.info["torque_balance"] < 1e-12
    assert proj.info["torque_balance"] < loose.info["torque_balance"]
    assert proj.info["residual_projected"] < 1e-3


def test_kamrin_koval_cooperativity_length_and_solver():
    """The Kamrin & Koval 2012 law is one subclass: its xi exceeds the default form's by
    sqrt((mu_2 - mu_s)/(mu_2 - mu)); the same cell solves it (analytic Jacobian from the law's
    derivatives, checked against central differences)."""
    a, b = NGFParams(), KamrinKoval2012()
    mu = np.linspace(0.2, 0.9, 15)
    mu = mu[np.abs(mu - a.mu_s) > 1e-3]
    assert_allclose(b.xi(mu, 1.0) / a.xi(mu, 1.0), np.sqrt((a.mu_2 - a.mu_s) / (a.mu_2 - mu)),
                    rtol=1e-12)  # fmt: skip
    h = 1e-6
    for law in (a, b):
        assert_allclose(law.dK(mu, 1e-3), (law.K(mu + h, 1e-3) - law.K(mu - h, 1e-3)) / (2 * h),
                        rtol=1e-6)  # fmt: skip
        m = mu[mu > 0.4]
        fd = (law.g_loc(m + h, 10.0, 1.0) - law.g_loc(m - h, 10.0, 1.0)) / (2 * h)
        assert_allclose(law.dg_loc(m, 10.0, 1.0), fd, rtol=1e-6)
    kw = {"G": 1.0, "rho_s": 1.0, "nr": 12, "nz": 20}
    ra = ngf.annular(10.0, 16.0, 10.0, 0.1, 1.0, **kw)
    rb = ngf.annular(10.0, 16.0, 10.0, 0.1, 1.0, params=b, **kw)
    assert rb.info["rheology"] == "KamrinKoval2012"
    x = rb.state.x.copy()
    n = x.size // 2
    rng = np.random.default_rng(11)
    x[n:] += 0.1 * rng.standard_normal(n)
    J = rb.cell.jacobian(x)
    for _ in range(3):
        v = rng.standard_normal(2 * n)
        v[:n] *= 1e-6 * np.abs(x[:n]) + 1e-30
        v[n:] *= 1e-6
        fd = (rb.cell.residual(x + v) - rb.cell.residual(x - v)) / 2
        an = J @ v
        assert np.all(np.abs(fd - an) <= 1e-6 * (np.abs(fd) + 1e-3 * np.abs(an).max()))
    assert rb.info["torque_inner"] != ra.info["torque_inner"]
    # far from the wall mu < mu_s, where the factor is < 1: the Kamrin & Koval xi is the shorter
    # one there, so the creep decays faster
    assert ra.mu[-3:, 10].max() < a.mu_s
    assert rb.omega[-3:, 10].mean() < ra.omega[-3:, 10].mean()


def test_warm_start_state_and_bad_wall_parameters():
    """The result's ``state`` warm-starts the same problem (converged at iteration 0, same
    torque); bad slip lengths, band widths, solvers and warm starts are refused by name."""
    from continuum import ParameterError

    kw = {"G": 1.0, "rho_s": 1.0, "nr": 12, "nz": 20, "bottom": "fixed"}
    r = ngf.annular(10.0, 16.0, 10.0, 0.1, 1.0, tol=1e-9, **kw)
    w = ngf.annular(10.0, 16.0, 10.0, 0.1, 1.0, x0=r.state, tol=1e-9, **kw)
    assert w.info["iterations"] <= 1
    assert_allclose(w.info["torque_inner"], r.info["torque_inner"], rtol=1e-9)
    with pytest.raises(ParameterError, match="slip_length"):
        ngf.annular(10.0, 16.0, 10.0, 0.1, 1.0, slip_length=-0.1, **kw)
    with pytest.raises(ParameterError, match="slip_length"):
        ngf.annular(10.0, 16.0, 10.0, 0.1, 1.0, slip_length={"top": 1.0}, **kw)
    with pytest.raises(ParameterError, match="corner_band"):
        ngf.annular(10.0, 16.0, 10.0, 0.1, 1.0, corner_band=-1.0, **kw)
    with pytest.raises(ParameterError, match="solver"):
        ngf.annular(10.0, 16.0, 10.0, 0.1, 1.0, solver="newton", **kw)
    with pytest.raises(ParameterError, match="x0"):
        ngf.annular(10.0, 16.0, 10.0, 0.1, 1.0, x0=np.zeros(7), **kw)
