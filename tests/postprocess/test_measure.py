"""Measurements on synthetic tracks with known drift, diffusivity, segregation and rheology."""

from __future__ import annotations

import h5py
import numpy as np
import pytest
from pp_synth import make_case, make_frame

import postprocess as pp
from postprocess.frame import Box, Contacts, Species, WallContacts
from segflow.provenance import provenance

L = 20.0


def _box():
    return Box(lo=np.zeros(3), lengths=np.full(3, L), periodic=(True, True, True))


def _walk_case(b=0.02, gdot=0.5):
    species = [Species(1, "small", 1.0, 1.0, rising=False), Species(2, "large", 1.0, 1.0,
                                                                     rising=True)]
    raw = {"derived": {"buoyancy_acceleration": {"large": b, "small": -b}}}
    return make_case(species, shear_rate=gdot, raw=raw, timestep=0.01)


def _random_walk(rng, *, n=3000, t_frames=200, dt=1.0, d_y=0.05, d_z=0.08, w=0.01, kT=0.2):
    """Frames of a random walk in y, z with drift +w (large) / -w (small) along z."""
    case = _walk_case()
    types = np.r_[np.ones(n // 2, int), np.full(n - n // 2, 2)]
    drift = np.where(types == 2, w, -w)
    xu = rng.uniform(0, L, (n, 3))
    frames = []
    for k in range(t_frames):
        if k:
            xu = xu.copy()
            xu[:, 1] += rng.normal(0, np.sqrt(2 * d_y * dt), n)
            xu[:, 2] += rng.normal(0, np.sqrt(2 * d_z * dt), n) + drift * dt
        v = rng.normal(0, np.sqrt(kT / (np.pi / 6)), (n, 3))
        fr = make_frame(case, _box().wrap(xu), types, _box(), v=v, xu=xu, step=k,
                        time=k * dt)
        frames.append(fr)
    return case, frames


def test_random_walk_gives_imposed_drift_and_diffusivity(rng):
    # the walkers' mean is itself a random walk (D/1500): its block-slope noise is ~1.6 % of w
    d_y, d_z, w, kT = 0.05, 0.08, 0.05, 0.2
    case, frames = _random_walk(rng, d_y=d_y, d_z=d_z, w=w, kT=kT)
    D = pp.diffusivity(case=case, frames_iter=frames, n_blocks=4)
    for name, exact in (("D_y", d_y), ("D_z", d_z)):
        assert D[name] == pytest.approx(exact, rel=0.03)
        assert abs(D[name] - exact) < 4 * D[name + "_err"] + 1e-3 * exact
        assert 0 < D[name + "_err"] < 0.05 * exact
    P = pp.percolation_and_drag(case=case, frames_iter=frames, n_blocks=5)
    assert P["w_p"] == pytest.approx(w, rel=0.05)
    assert abs(P["w_p"] - w) < 4 * P["w_p_err"] + 1e-3 * w
    assert P["w_p_falling"] == pytest.approx(-w, rel=0.05)
    assert abs(P["flux_balance"]) < 1e-12                       # equal volumes, COM frame
    # kinetic pressure of the synthetic gas: p = n kT (no contacts), I and kappa from eq. 3.9
    p_exact = 3000 / L**3 * kT
    assert P["p"] == pytest.approx(p_exact, rel=0.02)
    i_exact = 0.5 * 1.0 / np.sqrt(p_exact / 1.0)
    assert P["I"] == pytest.approx(i_exact, rel=0.01)
    kappa_exact = w * 0.5 / (0.02 * i_exact**1.75)
    assert P["kappa"] == pytest.approx(kappa_exact, rel=0.07)
    assert P["B"] == pytest.approx(0.02 / (1.0 * 0.25), rel=1e-12)


def test_drag_on_the_steady_window_with_automatic_blocks(tmp_path, rng):
    """A shear-stress transient (v_x correlated with v_z, decaying over 10 frames) in the first
    frames: the window starts after it, w_p is unchanged, the blocks follow tau_int."""
    w = 0.05
    case, frames = _random_walk(rng, n=2000, t_frames=200, w=w)
    for k, fr in enumerate(frames):
        fr.v[:, 0] += 5.0 * np.exp(-k / 10.0) * fr.v[:, 2]
    P = pp.percolation_and_drag(case=case, frames_iter=frames, n_blocks=None, steady=True)
    st = P["steady_state"]
    assert st["verdict"] == "steady" and st["observable"] == "shear_stress"
    # the transient's stress 5 e^{-k/10} rho kT falls below its frame noise near k ~ 40
    assert 15 <= P["first_frame"] <= 70
    assert P["t_start"] == pytest.approx(frames[P["first_frame"]].time)
    assert P["n_frames"] == 200 - P["first_frame"] and P["n_frames_run"] == 200
    # uncorrelated increments: tau ~ 1 -> blocks of 4 frames
    assert P["n_blocks"] == pytest.approx(P["n_frames"] // 4, abs=P["n_frames"] // 8)
    assert abs(P["w_p"] - w) < 4 * P["w_p_err"]
    path = pp.write_measurements(tmp_path / "m.h5", {"drag": P}, provenance(stage="fields"))
    with h5py.File(path) as fh:
        g = fh["drag/steady_state"]
        assert g["verdict"][()].decode() == "steady"
        assert g["t_start"].attrs["units"] == "tau"
        assert g["mean"].attrs["units"] == "m_lj sigma-1 tau-2"


def test_diffusivity_lag_validation(rng):
    case, frames = _random_walk(rng, n=50, t_frames=20)
    with pytest.raises(ValueError, match="max_lag"):
        pp.diffusivity(case=case, frames_iter=frames, n_blocks=2, max_lag=15)
    with pytest.raises(ValueError, match="n_blocks=11"):
        pp.diffusivity(case=case, frames_iter=frames, n_blocks=11)


def test_degree_of_segregation_from_known_centres(rng):
    case = make_case([Species(1, "small", 1.0, 1.0), Species(2, "large", 1.5, 1.0)])
    n = 400
    types = np.r_[np.ones(n // 2, int), np.full(n // 2, 2)]
    frames = []
    for k in range(7):
        t = float(k)
        z = np.where(types == 1, 8 - 0.5 * t, 2 + 0.5 * t)
        noise = rng.normal(0, 0.3, n)
        for s in (1, 2):
            noise[types == s] -= noise[types == s].mean()
        x = np.c_[rng.uniform(0, L, (n, 2)), z + noise]
        frames.append(make_frame(case, x, types, _box(), time=t, step=k))
    seg = pp.degree_of_segregation(frames)
    np.testing.assert_allclose(seg.t, np.arange(7.0))
    np.testing.assert_allclose(seg.alpha, np.arange(7.0) / 12, atol=1e-12)
    np.testing.assert_allclose(seg.rise_large, 0.5 * np.arange(7.0), atol=1e-12)
    _, _, zl, zs = seg
    np.testing.assert_allclose(zs - zl, 6 - np.arange(7.0), atol=1e-12)
    # coinciding initial centres: alpha is undefined
    same = [make_frame(case, np.c_[rng.uniform(0, L, (n, 2)), np.full(n, 5.0)], types, _box())]
    with pytest.raises(ValueError, match="coincide"):
        pp.degree_of_segregation(same)


def test_fit_mu_I_recovers_parameters(rng):
    mu_s, mu_2, i0 = 0.38, 0.64, 0.28
    I = np.logspace(-3, 0.3, 60)
    mu = mu_s + (mu_2 - mu_s) / (i0 / I + 1) + rng.normal(0, 0.002, I.size)
    fit = pp.fit_mu_I(I, mu)
    a, b, c = fit["mu_s"], fit["mu_2"], fit["I_0"]
    err = (fit["mu_s_err"], fit["mu_2_err"], fit["I_0_err"])
    assert fit["fixed"] == []
    for got, exact, e in zip((a, b, c), (mu_s, mu_2, i0), err, strict=True):
        assert abs(got - exact) < 4 * e
    assert a == pytest.approx(mu_s, abs=0.005)
    assert b == pytest.approx(mu_2, abs=0.02)
    assert c == pytest.approx(i0, rel=0.1)
    # 2D large-grains-friction chute paper affine form
    I2 = np.linspace(0.05, 0.4, 30)
    s0, slope, cov2 = pp.fit_mu_I_affine(I2, 0.295 + 0.4 * I2 + rng.normal(0, 0.002, 30))
    assert s0 == pytest.approx(0.295, abs=0.004)
    assert slope == pytest.approx(0.4, abs=0.02)
    assert cov2.shape == (2, 2) and cov2[0, 0] > 0
    with pytest.raises(ValueError, match="I has shape"):
        pp.fit_mu_I(I, mu[:-1])


def test_contact_counts_on_a_chain():
    case = make_case([Species(1, "small", 1.0, 1.0), Species(2, "large", 1.0, 1.0)])
    x = np.array([[1.0, 1, 1], [1.95, 1, 1], [2.9, 1, 1], [8, 8, 8]])
    c = Contacts(i=np.array([0, 1]), j=np.array([1, 2]), fn=np.array([[-1.0, 0, 0]] * 2),
                 ft=np.zeros((2, 3)), b=np.array([[-0.95, 0, 0]] * 2))
    fr = make_frame(case, x, [1, 2, 1, 2], _box(), contacts=c)
    fr.walls = {"bottom": WallContacts("bottom", np.array([2]), np.array([[0, 0, 1.0]]),
                                       np.array([[2.9, 1, 0.5]]))}
    out = pp.contact_counts(None, [1, 2, 3, 4], case=case, frames_iter=[fr, fr])
    np.testing.assert_array_equal(out["counts"], [[1, 2, 2, 0]] * 2)
    np.testing.assert_allclose(out["depth"][0], x[:, 2])
    with pytest.raises(ValueError, match=r"ids \[99\]"):
        pp.contact_counts(None, [99], case=case, frames_iter=[fr])


def test_write_measurements(tmp_path, rng):
    case, frames = _random_walk(rng, n=200, t_frames=40)
    res = pp.percolation_and_drag(case=case, frames_iter=frames, n_blocks=4)
    path = pp.write_measurements(tmp_path / "m.h5", {"drag": res}, provenance(stage="fields"))
    with h5py.File(path) as fh:
        assert fh.attrs["kind"] == "measurements"
        g = fh["drag"]
        assert g["kappa"][()] == pytest.approx(res["kappa"])
        assert g["w_p"].attrs["units"] == "sigma tau-1"
        assert "standard error" in g["w_p_err"].attrs["description"]
    with pytest.raises(TypeError, match="mystery"):
        pp.write_measurements(tmp_path / "x.h5", {"mystery": 1.0}, provenance())
    assert not (tmp_path / "x.h5").exists()


def test_block_values_give_mean_and_standard_error():
    """Per-block estimates (one value a block): mean and ``std(ddof=1)/sqrt(n)``."""
    from postprocess.uncertainty import independent_mean

    m, e = independent_mean(np.array([1.0, 3.0, 2.0]))
    assert m == 2.0
    assert e == pytest.approx(1.0 / np.sqrt(3))
    with pytest.raises(ValueError, match="at least 2"):
        independent_mean([1.0])


def test_rheology_points_drop_surface_and_base():
    from postprocess.fields import ProfileFields
    from postprocess.kernels import Kernel

    case = make_case([Species(1, "small", 1.0, 1.0), Species(2, "large", 1.5, 1.0)])
    edges = np.linspace(0, 20, 21)
    z = 0.5 * (edges[1:] + edges[:-1])
    phi = np.where(z < 15, 0.58, 0.05)[None]           # material up to z = 15
    I = (0.01 + 0.01 * z)[None]
    mu = 0.4 + 0.5 * I
    f = ProfileFields(case=case, axis=2, kernel=Kernel("gaussian", 1.0), edges=edges,
                      window=1, data={"phi": phi, "inertial_number": I, "mu": mu},
                      t=np.zeros(1), settings={"periodic": False})
    i_pts, mu_pts = pp.rheology_points(f)
    # bins from z = 0.5 + 3 to 14.5 - 3 survive (3w from the base and from the surface)
    np.testing.assert_allclose(i_pts, 0.01 + 0.01 * z[(z >= 3.5) & (z <= 11.5)])
    np.testing.assert_allclose(mu_pts, 0.4 + 0.5 * i_pts)
    f.settings["periodic"] = True
    assert pp.rheology_points(f)[0].size == 15


def test_rheology_points_on_the_sheared_fixture():
    from pp_synth import DATA

    f = pp.profile_fields(DATA / "shear_cell", nbins=12, width=1.2, window=3)
    i_pts, mu_pts = pp.rheology_points(f)
    assert i_pts.size == 24                        # periodic: every bin of both windows
    assert np.all((i_pts > 0.15) & (i_pts < 0.35)) and np.all((mu_pts > 0.3) & (mu_pts < 0.7))
