"""The coupled axisymmetric model against DEM-like fields (continuum.coupled_dem).

The "DEM" fields are made by a coupled_annular run itself (known C_sr and slip lengths), on a
small annulus R_i = 10, R_o = 13.75, H = 5.25 (grain units, d_l/d_s = 1.5), 5 x 7 bins of 0.75 d,
sampled at 6 times over the radial transient (t = 0 ... 500 sqrt(d/g))."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from continuum.coupled import coupled_annular
from continuum.coupled_dem import centroid, coupled_comparison
from continuum.errors import ParameterError
from continuum.fluxes import GeneralizedFlux

NR, NZ = 5, 7
R_I, R_O, H, OMEGA = 10.0, 13.75, 5.25, 0.1
DL, DS = 1.5, 1.0
T = np.linspace(0.0, 500.0, 6)
SLIP = {"inner": 0.5, "outer": 0.2, "bottom": 0.0}
KW = {"Omega": OMEGA, "d_large": DL, "d_small": DS, "steps": 12, "flow_every": 4}


def _fields(C_sr, noise=0.0, seed=0):
    res = coupled_annular(np.full((NR, NZ), 0.5), flux=GeneralizedFlux(C_sr=C_sr, d_large=DL,
                          d_small=DS), t_end=T[-1], t_out=T, dt=T[-1] / 12, flow_every=4,
                          R_i=R_I, R_o=R_O, H=H, Omega=OMEGA, G=1.0, rho_s=1.0, bottom="fixed",
                          slip_length=SLIP)
    re = np.linspace(R_I, R_O, NR + 1)
    rc = 0.5 * (re[1:] + re[:-1])
    c = res.c + noise * np.random.default_rng(seed).normal(size=res.c.shape)
    om = np.broadcast_to(res.extra["velocity"][0] / rc[:, None], res.c.shape)
    # DEM windows start at t = 7 and the grid at the rough base's top z = 1.25
    return {"t": T + 7.0, "r_edges": re, "z_edges": np.linspace(0.0, H, NZ + 1) + 1.25,
            "c_large": np.clip(c, 0, 1), "omega": om}


@pytest.fixture(scope="module")
def fields_csr():
    return _fields(0.08)


def test_calibrated_C_sr_recovers_the_one_used(fields_csr):
    """C_sr = 0.08 in the fields: the fit from the radial centroid drift gives it back within
    three stated standard errors and 5 % (measured 0.0815 +- 0.0070); the model then matches
    the fields (rms c < 0.02, centroid errors < 0.02 d), conserves mass to 1e-12, stays in
    [0, 1]; the slip lengths fitted from the first layer are positive and the inner one within
    20 % of 0.5 (measured 0.46; finite-difference wall shear rate on 0.75 d bins)."""
    out = coupled_comparison(fields_csr, C_sr_values=(0.0, 0.1), **KW)
    fit = out.fit
    assert fit.resolved, fit.reason
    assert abs(fit.C_sr - 0.08) < max(3 * fit.C_sr_err, 0.004), (fit.C_sr, fit.C_sr_err)
    assert 0 < fit.C_sr_err < 0.02
    assert out.run.C_sr == fit.C_sr
    e = out.run.errors
    assert e["rms_c"] < 0.02 and e["rms_c"] < 0.2 * e["rms_c_static"], e
    assert e["centroid_r_err"] < 0.02 and e["centroid_z_err"] < 0.02, e
    assert out.run.mass_drift < 1e-12
    assert out.run.c.min() >= -1e-12 and out.run.c.max() <= 1 + 1e-12
    assert_allclose(out.run.c[0], fields_csr["c_large"][0], atol=1e-12)  # starts from the DEM
    assert out.dem["dr"][-1] < -0.05  # inward drift of the large grains (measured -0.104 d)
    assert abs(out.slip_length["inner"] - 0.5) < 0.1 and out.slip_length["outer"] > 0
    # the velocity with the fitted slip matches at the walls and in the bulk
    assert out.velocity["rms_wall"] < 0.03 and out.velocity["rms_bulk"] < 0.03, out.velocity
    # the sweep is monotone: more C_sr, more inward drift
    drs = [s.dr[-1] for s in out.sensitivity]
    assert drs[0] > drs[-1]
    s = out.summary()
    assert s["C_sr_used"] == out.fit.C_sr and len(s["sensitivity"]) == 2


def test_unresolved_drift_returns_the_sensitivity():
    """Fields with C_sr = 0 and a stated centroid noise of 0.2 d: the drift is within the noise,
    no C_sr is claimed, the main run is C_sr = 0 (it matches the fields: rms c < 0.02) and the
    sweep shows what 0.1 would do (inward drift > 0.1 d more than at 0)."""
    f = _fields(0.0)
    out = coupled_comparison(f, C_sr_values=(0.0, 0.1), noise_r=0.2, **KW)
    assert not out.fit.resolved and "not resolved" in out.fit.reason
    assert np.isnan(out.fit.C_sr) and out.run.C_sr == 0.0
    assert out.run.errors["rms_c"] < 0.02
    s0, s1 = out.sensitivity
    assert s1.dr[-1] < s0.dr[-1] - 0.1
    assert s1.errors["centroid_r_err"] > 5 * s0.errors["centroid_r_err"]


def test_centroid_of_a_uniform_field_is_the_volume_centroid():
    re, ze = np.linspace(2.0, 5.0, 7), np.linspace(0.0, 1.0, 3)
    rbar, zbar = centroid(np.ones((6, 2)), re, ze)
    assert_allclose(rbar, (2 / 3) * (5**3 - 2**3) / (5**2 - 2**2), rtol=1e-12)  # int r^2 / int r
    assert_allclose(zbar, 0.5, rtol=1e-12)


@pytest.mark.parametrize(
    "change, name",
    [
        (lambda f: f.update(c_large=f["c_large"][:, :-1]), "c_large"),
        (lambda f: f.update(t=f["t"][::-1].copy()), "t"),
        (lambda f: f.update(r_edges=f["r_edges"] ** 1.01), "r_edges"),
        (lambda f: f.pop("omega"), "fields"),
    ],
)
def test_bad_fields_are_named(change, name):
    f = {"t": np.arange(3.0), "r_edges": np.linspace(10, 13, 5), "z_edges": np.linspace(0, 4.5, 7),
         "c_large": np.full((3, 4, 6), 0.5), "omega": np.full((3, 4, 6), 0.05)}
    change(f)
    with pytest.raises(ParameterError, match=name):
        coupled_comparison(f, **KW)


def test_bad_options_are_named():
    f = {"t": np.arange(3.0), "r_edges": np.linspace(0, 13, 5), "z_edges": np.linspace(0, 4.5, 7),
         "c_large": np.full((3, 4, 6), 0.5), "omega": np.full((3, 4, 6), 0.05)}
    with pytest.raises(ParameterError, match="geometry"):
        coupled_comparison(f, geometry="couette", **KW)
    with pytest.raises(ParameterError, match="R_s"):
        coupled_comparison(f, geometry="split_bottom", **KW)
    with pytest.raises(ParameterError, match="C_sr_values"):
        coupled_comparison(f, C_sr_values=(0.1,), **KW)
    with pytest.raises(ParameterError, match="C_sr"):
        coupled_comparison(f, C_sr=-1.0, **KW)


def test_split_bottom_fields_reproduced_at_the_given_C_sr():
    """Split-bottom cell (R = 6, R_s = 3.5, H = 3; 8 x 4 bins from the axis): with the C_sr and
    slip of the fields given, the model reproduces them (rms c < 1e-3, wall and bulk v_theta
    errors < 1e-3 of the wall speed), conserves mass to 1e-12 and starts from the fields."""
    from continuum.coupled import coupled_split_bottom

    nr, nz, R, R_s, Hs, Om = 8, 4, 6.0, 3.5, 3.0, 1 / 6
    t = np.linspace(0.0, 300.0, 4)
    law = GeneralizedFlux(C_sr=0.1, d_large=DL, d_small=DS)
    res = coupled_split_bottom(np.full((nr, nz), 0.5), flux=law, t_end=t[-1], t_out=t,
                               dt=t[-1] / 12, flow_every=4, R=R, R_s=R_s, H=Hs, Omega=Om, G=1.0,
                               rho_s=1.0, slip_length=0.3)
    re = np.linspace(0.0, R, nr + 1)
    rc = 0.5 * (re[1:] + re[:-1])
    f = {"t": t, "r_edges": re, "z_edges": np.linspace(0.0, Hs, nz + 1),
         "c_large": res.c, "omega": np.broadcast_to(res.extra["velocity"][0] / rc[:, None],
                                                    res.c.shape)}
    out = coupled_comparison(f, geometry="split_bottom", R_s=R_s, C_sr=0.1, slip=0.3,
                             C_sr_values=(0.0, 0.1), **{**KW, "Omega": Om})
    assert out.run.C_sr == 0.1 and out.fit.reason == "C_sr given"
    assert out.run.errors["rms_c"] < 1e-3 and out.run.mass_drift < 1e-12
    assert_allclose(out.run.c[0], 0.5, atol=1e-12)
    assert out.velocity["rms_wall"] < 1e-3 and out.velocity["rms_bulk"] < 1e-3, out.velocity
    assert out.sensitivity[0].errors["rms_c"] > 10 * out.run.errors["rms_c"]
