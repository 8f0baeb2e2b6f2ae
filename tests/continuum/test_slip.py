"""Navier wall slip in NGF: exact plane-shear and circular-Couette solutions with slip, the slip
length calibration round trip and the wall/bulk velocity comparison."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

from continuum import ParameterError, ngf
from continuum.ngf_cell import Wall
from continuum.rheology import NGFParams
from continuum.slip import calibrate_slip_length, velocity_comparison, wall_distance_annular

D = 1e-3


def _mu_of_I(I):
    p = NGFParams()
    return (p.mu_s * p.I_0 + p.mu_2 * I) / (p.I_0 + I)  # inverse of I = I0 (mu-mu_s)/(mu_2-mu)


@pytest.mark.parametrize(("lb", "lt"), [(0.0, 3 * D), (2 * D, 0.0), (1.5 * D, 4 * D)])
def test_plane_shear_with_slip_is_exact_couette(lb, lt):
    """No gravity: uniform stress ratio and shear rate; with slip lengths l_b, l_t the exact
    solution is gamma_dot = V / (H + l_b + l_t), v(z) = l_b gamma_dot + gamma_dot z."""
    H, V, P0, rho = 20 * D, 0.02, 1000.0, 2500.0
    r = ngf.planar_shear(H, V, P0, D, n=100, rho_s=rho, slip_base=lb, slip_top=lt)
    gd = V / (H + lb + lt)
    assert_allclose(r.shear_rate, gd, rtol=1e-9)
    assert_allclose(r.velocity_faces, lb * gd + gd * r.z_faces, rtol=1e-9, atol=1e-12 * V)
    assert_allclose(r.mu, _mu_of_I(gd * D / np.sqrt(P0 / rho)), rtol=1e-9)
    assert_allclose([r.info["slip_velocity_base"], r.info["slip_velocity_top"]],
                    [lb * gd, lt * gd], rtol=1e-9, atol=1e-15)  # fmt: skip


def _couette_cell(nr, ell, nz=6):
    """Annulus R_i = 10, R_o = 16, stress-free bottom, uniform fluidity: eta = P(z)/g depends on
    z only, so omega(r) = a + b / r^2 at every height."""
    g = ngf.AxisymmetricGrid(r=(10.0, 16.0), z=(0.0, 6.0), nr=nr, nz=nz)
    return ngf._axisym_cell(
        g, 6.0, 0.1, material=ngf.Material(NGFParams(), G=1.0, rho_s=1.0, phi=0.6), c=None,
        d=1.0, d_large=None, d_small=None, g_bc={}, check=False,
        walls={"inner": Wall(np.full(nz, 0.1), ell), "outer": np.zeros(nz), "bottom": None},
    )  # fmt: skip


def test_circular_couette_with_inner_slip_converges_to_exact():
    """omega = a + b/r^2, omega(R_o) = 0, Navier slip at R_i:
    Omega - omega(R_i) = l |d omega/dr| = 2 l b / R_i^3, so
    b = Omega / (1/R_i^2 - 1/R_o^2 + 2 l /R_i^3).
    Second-order convergence of omega and of the inner torque (per radian 2 b sum eta dz)."""
    Ri, Ro, Om, ell = 10.0, 16.0, 0.1, 0.7
    b = Om / (1 / Ri**2 - 1 / Ro**2 + 2 * ell / Ri**3)
    errs, terr = [], []
    for nr in (12, 24, 48):
        cell = _couette_cell(nr, ell)
        g = np.full(cell.shape, 0.3)
        M, rhs = cell.omega_system(g)
        import scipy.sparse.linalg as spla

        w = spla.spsolve(M.tocsc(), rhs).reshape(cell.shape)
        r = cell.grid.centres[0]
        exact = b / r**2 - b / Ro**2
        assert np.ptp(w, axis=1).max() < 1e-12 * Om  # no z dependence
        errs.append(np.abs(w[:, 0] - exact).max() / Om)
        eta = cell.P[0] / (0.3 + cell.g_floor)
        T = cell.wall_torques(w, g)
        T_exact = 2 * b * np.sum(eta * 1.0)  # dz = 1
        terr.append(abs(T["inner"] - T_exact) / T_exact)
        assert_allclose(T["inner"], -T["outer"], rtol=1e-10)  # torque balance
        # the material slips past the inner wall by l * gamma_dot_w = l * 2 b / R_i^2
        assert_allclose(cell.slip_velocity(w, "inner"), ell * 2 * b / Ri**2, rtol=0.05)
    order = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    torder = np.log2(np.array(terr[:-1]) / np.array(terr[1:]))
    assert np.all(order > 1.8), order
    assert np.all(torder > 1.8), torder
    assert errs[-1] < 1e-3


def test_annular_slip_lowers_torque_and_calibration_round_trip():
    """NGF annular cell (R_i = 10 d, R_o = 16 d, H = 10 d): a slip length at the inner wall lowers
    the torque monotonically; calibrating from the model's own first cell (its velocity, shear
    rate and distance from the wall) recovers the slip length to 8 % (biased high by 5-6 % because
    the first cell's shear rate, a centred difference, underestimates the wall value in the
    wall's shear band; the DEM's first-layer shear rate has the same first-order bias)."""
    kw = {"G": 1.0, "rho_s": 1.0, "nr": 24, "nz": 20}
    T, rec = [], []
    for ell in (0.0, 0.5, 2.0):
        r = ngf.annular(10.0, 16.0, 10.0, 0.1, 1.0, slip_length={"inner": ell}, **kw)
        T.append(r.info["torque_inner"])
        assert r.info["torque_balance"] < 1e-10
        if ell > 0:
            r0, dr = r.r[0], r.r[1] - r.r[0]
            k = slice(4, 16)  # away from the bottom and the free surface
            cal = calibrate_slip_length(r0 * 0.1, r0 * r.omega[0, k], shear_rate=r.shear_rate[0, k],
                                        d=1.0, y_first=dr / 2)  # fmt: skip
            rec.append(cal.slip_length / ell)
    assert T[0] > T[1] > T[2] > 0
    assert_allclose(rec, 1.0, rtol=0.08)


def test_calibration_from_wall_stress_recovers_exact_slip():
    """Plane shear with slip l = 2 d at the moving plate: the first layer (y = d/2 below the plate)
    velocity with the wall shear stress and pressure recovers l through the local mu(I) law."""
    H, V, P0, rho, ell = 20 * D, 0.02, 1000.0, 2500.0, 2 * D
    r = ngf.planar_shear(H, V, P0, D, n=100, rho_s=rho, slip_top=ell)
    v1 = np.interp(H - D / 2, r.z_faces, r.velocity_faces)
    cal = calibrate_slip_length(V, v1, tau_w=r.info["tau"], pressure=P0, d=D, rho_s=rho)
    assert_allclose(cal.slip_length, ell, rtol=1e-8)
    with pytest.raises(ParameterError, match="tau_w/pressure"):
        calibrate_slip_length(V, v1, tau_w=0.3 * P0, pressure=P0, d=D, rho_s=rho)
    with pytest.raises(ParameterError, match="negative slip"):
        calibrate_slip_length(V, V * 1.01, shear_rate=1.0, d=D)


def test_velocity_comparison_separates_wall_and_bulk():
    r = np.linspace(10.25, 15.75, 12)
    z = np.linspace(0.25, 9.75, 20)
    dist = wall_distance_annular(r[:, None], z[None, :], R_i=10.0, R_o=16.0)
    assert dist.min() == 0.25 and dist.shape == (12, 20)
    v = np.zeros((12, 20))
    vm = np.where(dist < 1.0, 0.1, 0.01)
    out = velocity_comparison(v, vm, dist, d=1.0, v_scale=0.5)
    assert_allclose([out["rms_wall"], out["rms_bulk"]], [0.2, 0.02], rtol=1e-12)
    assert out["n_wall"] + out["n_bulk"] == v.size
    assert out["n_wall"] == int(np.sum(dist < 1.0))


def _dem_chute(params, *, slip, theta, H=20.0, nz=10, nt=6, noise=0.01,
               seed=5):
    """Synthetic coarse-grained chute fields: the NGF profile with Navier base slip ``slip``
    (length) on ``nz`` bins, ``nt`` steady windows with ``noise`` x the surface speed."""
    from continuum.slip import ngf_chute_velocity

    edges = np.linspace(0.0, H, nz + 1)
    z = 0.5 * (edges[1:] + edges[:-1])
    v, _ = ngf_chute_velocity(H, theta, 1.0, params=params, slip_length=slip, G=1.0,
                              rho_s=1.0, phi=0.58, z=z)
    rng = np.random.default_rng(seed)
    vx = v + rng.normal(0, noise * v[-1], (nt, nz))
    return {"t": np.arange(nt) * 5.0, "z": z, "edges": edges,
            "velocity": np.stack([vx, 0 * vx, 0 * vx], axis=-1), "phi": np.full((nt, nz), 0.58)}


def test_ngf_flow_check_recovers_base_slip_and_sits_in_the_dem_band():
    """A DEM profile that is the NGF flow with a base slip of 2 d (noise 1 % of the surface
    speed per window): the base slip read from the two lowest bins is within 5 % of the
    model's, the NGF velocity with that slip lies inside the DEM's window band in >= 80 % of
    the bins with rms error < 2 %; without the slip (the flow the DEM slides past) the rms
    error is the slip's share, and another mu_s (0.30 -> 0.34) misses the band."""
    from continuum.slip import base_slip, dem_velocity_profile, ngf_flow_check

    p = NGFParams(mu_s=0.30, mu_2=0.80, I_0=0.40, A=0.43)
    theta = np.radians(22.0)
    dem = dem_velocity_profile(_dem_chute(p, slip=2.0, theta=theta), 5.0)
    assert dem["n_windows"] == 5 and dem["z"].size == 10
    bed = {"depth": 20.0, "theta": theta, "d": 1.0, "G": 1.0, "rho_s": 1.0, "phi": 0.58}
    exact = ngf.inclined_plane(20.0, theta, 1.0, params=p, n=200, G=1.0, rho_s=1.0, phi=0.58)
    vb_true = 2.0 * exact.fields["shear_rate"][0][0]
    vb, gd, ell = base_slip(dem["z"], dem["v"])
    assert vb == pytest.approx(vb_true, rel=0.05) and gd > 0
    own = ngf_flow_check(dem, params=p, **bed)
    assert own["inside_band"] >= 0.8 and own["velocity_err"] < 0.02
    assert own["slip_from"].startswith("this run")
    assert own["slip_length"] == pytest.approx(2.0, rel=0.05) and ell > 0
    held = ngf_flow_check(dem, params=p, slip_length=own["slip_length"], **bed)
    assert held["v_ngf"] == pytest.approx(own["v_ngf"], rel=1e-12)
    no_slip = ngf_flow_check(dem, params=p, slip_length=0.0, **bed)
    share = vb_true / dem["v"][-1]
    assert no_slip["velocity_err"] == pytest.approx(share, rel=0.15)
    wrong = ngf_flow_check(dem, params=NGFParams(mu_s=0.34, mu_2=0.80, I_0=0.40, A=0.43),
                           **bed)
    assert wrong["inside_band"] < 0.3 and wrong["velocity_err"] > 5 * own["velocity_err"]
