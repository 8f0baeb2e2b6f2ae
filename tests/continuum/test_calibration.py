"""Calibration library (continuum.calibration, ShearRateFlux) on synthetic data, known answers."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.signal import lfilter

import continuum
from continuum import calibration as cal
from continuum.fluxes import ShearRateFlux
from postprocess.measure import fit_mu_I, mu_I

PAPER = {"kappa": 0.17, "D_a": 0.0275, "D_b": 0.0275, "S_r": 0.1, "mu_s": 0.37, "mu_2": 0.95,
         "I_0": 0.58, "A": 0.43}


def _correlated(rng, n, phi, sd):
    e = rng.normal(0, sd * math.sqrt(1 - phi**2), n + 50)
    return lfilter([1.0], [1.0, -phi], e)[50:]



def _calibrate_one_chute(meas, sfields, chute, *, t_start, **extra):
    """calibrate() on the shear records and one synthetic chute "chute", steady from t_start."""
    steady = {"ke": {"verdict": "steady", "t_start": t_start, "observable": "ke",
                     "criterion": "synthetic"}}
    return cal.calibrate(shear_measurements=meas, shear_fields=sfields,
                         chute_fields={"chute": chute},
                         chute_measurements={"chute": {"steady": steady}},
                         calibration_chute="chute", paper=PAPER, fit_points=4, steps=10,
                         xatol=0.05, **extra)

def test_mu_I_recovered_within_quoted_error_with_correlated_bins():
    """mu(I) points in 8 windows x 24 bins, noise correlated along the bins (phi = 0.7, tau =
    5.7): the quoted 1-sigma errors cover the true mu_s, mu_2, I_0 at ~68 %; the textbook
    errors (independent points) cover them far less often."""
    rng = np.random.default_rng(41)
    true = (0.30, 0.80, 0.40)
    I = np.tile(np.geomspace(0.01, 1.5, 24), 8)
    hits, naive, taus = [], [], []
    for _ in range(80):
        mu = mu_I(I, *true) + _correlated(rng, I.size, 0.7, 0.01)
        fit = fit_mu_I(I, mu, fixed=PAPER)
        assert fit["fixed"] == []
        v = np.array([fit["mu_s"], fit["mu_2"], fit["I_0"]])
        e = np.array([fit["mu_s_err"], fit["mu_2_err"], fit["I_0_err"]])
        hits.append(np.abs(v - true) < e)
        naive.append(np.abs(v - true) < e / math.sqrt(fit["tau_residuals"]))
        taus.append(fit["tau_residuals"])
    cover = np.mean(hits, axis=0)
    assert np.all((cover >= 0.55) & (cover <= 0.82)), cover      # 80 fits: sd 0.05
    assert np.all(np.mean(naive, axis=0) < 0.5)
    # exact tau = 5.7; the estimate from 192 residuals is biased low by about 2 M tau / N
    # (window M ~ 28): ~ 4
    assert 3.0 < np.median(taus) < 6.5
    assert fit["n_eff"] == pytest.approx(fit["n_points"] / fit["tau_residuals"])
    assert fit["I_range"] == pytest.approx([0.01, 1.5])


def test_mu_I_falls_back_to_mu_s_with_fixed_parameters():
    """A single slope (the chute's case: mu = tan(theta) everywhere) cannot fix three
    parameters: mu_s is fitted with the paper's mu_2, I_0, which are reported as fixed."""
    rng = np.random.default_rng(43)
    I = rng.uniform(0.2, 0.25, 60)
    mu = mu_I(I, 0.35, PAPER["mu_2"], PAPER["I_0"]) + rng.normal(0, 0.005, I.size)
    fit = fit_mu_I(I, mu, fixed=PAPER)
    assert fit["fixed"] == ["mu_2", "I_0"] and "fixed" in fit["method"]
    assert math.isnan(fit["mu_2_err"]) and fit["mu_2"] == PAPER["mu_2"]
    assert abs(fit["mu_s"] - 0.35) < 3 * fit["mu_s_err"] and fit["mu_s_err"] < 0.01
    from postprocess.uncertainty import format_value
    assert format_value(fit["mu_2"], fit["mu_2_err"]) == "0.95 (fixed)"


def _run(name, k, e, verdict="steady"):
    return {"file": name, "kappa": k, "kappa_err": e, "steady": {"verdict": verdict}}


def test_kappa_combination_birge_and_flags():
    rng = np.random.default_rng(47)
    # consistent runs: the combined error covers the truth at ~68 %, rarely inflated much
    hits = []
    for _ in range(300):
        err = rng.uniform(0.005, 0.02, 6)
        k = cal.combine_kappa([_run(f"r{i}", 0.17 + rng.normal(0, s), s)
                               for i, s in enumerate(err)])
        hits.append(abs(k["value"] - 0.17) < k["err"])
    assert 0.63 <= np.mean(hits) <= 0.80                 # Birge inflation only adds coverage
    # the case: one tight run (at I = 0.58) holds > 90 % of the weight, the others
    # scatter by about twice their errors
    runs = [_run("tight", 0.140, 0.0006)] + [
        _run(f"r{i}", v, 0.0045, "not steady" if i == 2 else "steady")
        for i, v in enumerate([0.150, 0.128, 0.152, 0.130, 0.149])]
    k = cal.combine_kappa(runs)
    assert k["max_weight"] > 0.9 and k["birge"] > 1.5
    assert k["err"] == pytest.approx(k["err_stat"] * k["birge"])
    assert k["not_steady"] == ["r2"] and k["units"] == "1"
    bad = cal.combine_kappa([*runs, _run("noise", -19.0, float("nan"))])
    assert bad["excluded"] == ["noise"] and bad["n_runs"] == 6
    with pytest.raises(ValueError, match="no shear run has a finite kappa"):
        cal.combine_kappa([_run("x", 0.1, 0.0)])


def test_diffusivity_law_fit_and_inflation():
    I = np.array([0.02, 0.05, 0.1, 0.2, 0.4, 0.6])
    y = 0.03 * I**-0.25 + 0.05 * I**2
    fit = cal.fit_diffusivity_law(I, y, np.full(I.size, 1e-3), paper=PAPER)
    assert fit["D_a"] == pytest.approx(0.03, rel=1e-9)
    assert fit["D_b"] == pytest.approx(0.05, rel=1e-9)
    assert fit["birge"] < 1e-6
    # scatter 10x the quoted errors: the errors grow by ~ the Birge ratio
    rng = np.random.default_rng(53)
    ys = y * (1 + 0.05 * rng.normal(size=I.size))
    tight = cal.fit_diffusivity_law(I, ys, np.full(I.size, 1e-4), paper=PAPER)
    assert tight["birge"] > 3
    A = np.stack([I**-0.25, I**2], 1) / 1e-4
    raw = np.sqrt(np.diag(np.linalg.inv(A.T @ A)))
    assert tight["D_a_err"] == pytest.approx(raw[0] * tight["birge"], rel=1e-6)
    one = cal.fit_diffusivity_law([0.1], [0.05], [0.005], paper=PAPER)
    assert one["D_b"] / one["D_a"] == pytest.approx(1.0) and "ratio" in one["method"]
    assert one["D_a"] == pytest.approx(0.05 / (0.1**-0.25 + 0.1**2))


def test_shear_rate_flux_equals_quadratic_flux_with_its_S_and_D():
    z = np.linspace(0.25, 19.75, 40)
    gd = 0.5 * (1 - z / 20) + 0.05
    inertial = 0.05 + 0.3 * z / 20
    dbar = np.full(z.size, 1.2)
    f = ShearRateFlux(gamma_dot=gd, inertial=inertial, d_bar=dbar, S_r=0.2, D_a=0.03,
                      D_b=0.04)
    np.testing.assert_allclose(f.S, 0.2 * 1.2 * gd)
    np.testing.assert_allclose(f.D, (0.03 * inertial**-0.25 + 0.04 * inertial**2) * 1.44 * gd)
    c0 = np.where(z < 10, 1.0, 0.0)
    kw = {"t_end": 20.0, "t_out": [0, 10, 20], "dt": 0.5, "units": "d"}
    a = continuum.solve_segregation_1d(z, c0, flux=f, **kw).c
    b = continuum.solve_segregation_1d(z, c0, flux=continuum.QuadraticFlux(S=f.S, D=f.D),
                                       **kw).c
    np.testing.assert_allclose(a, b, atol=1e-14)
    assert np.sum(a[-1]) == pytest.approx(np.sum(c0), rel=1e-12)   # mass conserved
    assert np.sum(z * a[-1]) > np.sum(z * c0) + 1.0                 # large grains rose
    with pytest.raises(continuum.ParameterError, match="D_a"):
        ShearRateFlux(D_a=-1.0)


def test_segregation_rate_recovered_from_a_synthetic_history():
    """c(z, t) made by the model with S_r = 0.2, plus noise correlated along z: the fit finds
    S_r within its quoted error, which counts N / tau independent residuals."""
    z = np.linspace(0.25, 9.75, 20)
    gd = np.full(z.size, 0.4)
    inertial = np.full(z.size, 0.2)
    dbar = np.ones(z.size)
    t_out = np.linspace(0, 30, 5)
    c0 = np.where(z < 5, 0.9, 0.1)
    flux = ShearRateFlux(gamma_dot=gd, inertial=inertial, d_bar=dbar, S_r=0.2)
    clean = cal.solve_1d(z, c0, t_out, flux, steps=30)
    rng = np.random.default_rng(59)
    noise = np.stack([_correlated(rng, z.size, 0.6, 0.02) for _ in t_out])
    noise[0] = 0.0
    res = cal.fit_segregation_rate(z, clean + noise, t_out, gamma_dot=gd, inertial=inertial,
                                   d_bar=dbar, D_a=0.0275, D_b=0.0275, steps=30,
                                   fit_points=5, xatol=0.01)
    assert abs(res["S_r"] - 0.2) < 3 * res["S_r_err"]
    assert 0 < res["S_r_err"] < 0.05
    assert res["tau_residuals"] > 1.2 and res["n_eff"] < res["n_points"]
    assert 0.005 < res["rms"] < 0.025                     # the noise level, not a misfit
    assert not res["at_scan_edge"]


def test_steady_windows_and_flow_profiles():
    t = np.array([0.0, 10, 20, 30, 40])
    assert cal.steady_windows(t, 15.0).tolist() == [False, False, True, True, True]
    assert cal.steady_windows(t, None).tolist() == [False, True, True, True, True]
    assert cal.steady_windows(t, 99.0).tolist() == [False, False, False, False, True]
    f = {"t": t, "shear_rate": np.stack([np.full(3, -k) for k in range(5)]),
         "inertial_number": np.full((5, 3), 0.2), "mean_diameter": np.full((5, 3), 1.1)}
    f["mean_diameter"][3:, 1] = np.nan
    gd, inertial, dbar = cal.flow_profiles(f, cal.steady_windows(t, 25.0))
    np.testing.assert_allclose(gd, 3.5)
    np.testing.assert_allclose(inertial, 0.2)
    np.testing.assert_allclose(dbar, 1.1)
    assert cal.fill_nan([np.nan, 1.0, np.nan, 3.0]).tolist() == [1.0, 1.0, 2.0, 3.0]


def test_calibrate_uses_steady_windows_and_flags_unsteady_runs():
    """The whole calibration record from synthetic sweep and chute data: mu(I) only from the
    chute windows after its kinetic energy became steady, kappa by Birge, units and flags."""
    rng = np.random.default_rng(61)
    true = (0.30, 0.80, 0.40)
    meas, sfields = {}, {}
    for k, (I_run, verdict) in enumerate([(0.05, "steady"), (0.15, "steady"),
                                          (0.4, "not steady")]):
        name = f"shear/run{k}.json"
        meas[name] = {"drag": {"I": I_run, "I_err": 0.002, "B": 0.01, "kappa": 0.17 + 0.01 * k,
                               "kappa_err": 0.01, "w_p": 0.01, "w_p_err": 0.001, "d_bar": 1.0,
                               "gdot": 0.5, "n_frames": 40, "n_blocks": 8,
                               "steady_state": {"verdict": verdict, "t_start": 5.0,
                                                "observable": "shear_stress",
                                                "criterion": "synthetic"}},
                      "diffusivity": {"D_z": 0.5 * (0.03 * I_run**-0.25 + 0.03 * I_run**2),
                                      "D_z_err": 0.002}}
        tt = np.arange(10.0)
        mu_t = np.where(tt >= 5, mu_I(I_run, *true), 2.0)   # the transient is far off
        sfields[name] = {"t": tt, "inertial_number": np.full((10, 4), I_run),
                         "mu": mu_t[:, None] + np.zeros((10, 4))}
    nz, nt = 12, 6
    z = np.arange(nz) + 0.5
    I_prof = np.geomspace(0.02, 0.8, nz)
    t = np.arange(nt) * 4.0
    mu_ch = np.where(t[:, None] >= 8.0, mu_I(I_prof, *true), 5.0)
    mu_ch = mu_ch + rng.normal(0, 0.003, (nt, nz))
    c = np.tile(np.where(z < 6, 0.8, 0.2), (nt, 1))
    chute = {"t": t, "z": z, "c_large": c, "shear_rate": np.full((nt, nz), 0.3),
             "inertial_number": np.tile(I_prof, (nt, 1)), "mean_diameter": np.ones((nt, nz)),
             "mu": mu_ch}
    out = _calibrate_one_chute(meas, sfields, chute, t_start=8.0)
    assert out["mu_I_fit"]["chute_windows"] == 4                  # t = 8, 12, 16, 20
    c_ = out["calibrated"]
    for name, v in zip(("mu_s", "mu_2", "I_0"), true, strict=True):
        assert abs(c_[name] - v) < 4 * c_[name + "_err"] + 0.01, (name, c_[name])
    assert out["not_steady"] == ["shear/run2.json"]
    assert out["uncertainty"]["kappa"]["not_steady"] == ["shear/run2.json"]
    assert out["steady"]["chute"]["t_start"] == 8.0
    assert c_["kappa"] == pytest.approx(0.18, abs=1e-12) and c_["kappa_err"] > 0
    assert out["units"]["kappa"]["units"] == "1" and set(out["units"]) >= set(PAPER)
    assert out["formatted"]["A"] == "0.43 (fixed)"
    assert "Birge ratio" in out["notes"]["kappa"] and "steady" in out["notes"]["mu_I"]
    assert out["formatted"]["kappa"].startswith("0.18")
    assert "±" in out["formatted"]["mu_s"] and "nan" not in " ".join(out["formatted"].values())


def _dem_folder(name, kind, gravity, **cell):
    """A case folder's record as postprocess.read_case gives it: the preset's validated case
    (``cell`` overrides) and the recorded gravity vector, no files."""
    from postprocess.frame import CaseData, Species
    from segflow.case import load_case
    from segflow.presets import merge, preset

    rec = CaseData.synthetic([Species(1, "small", 1.0, 1.0), Species(2, "large", 1.5, 1.0)],
                             kind=kind, gravity=gravity)
    rec.case = load_case(merge(preset(name), {"cell": cell}))
    return rec


def test_chute_prediction_uses_the_steady_windows():
    """The continuum set-up of a chute: flow profiles from the windows after t_start only (a
    transient window with 10x the shear rate would double S), mass conserved, NGF velocity
    rising from the base (Bagnold-like) on a slope inside the mu(I) range."""
    from continuum.from_dem import chute_prediction

    nz, nt = 16, 5
    edges = np.linspace(0.0, 16.0, nz + 1)
    z = 0.5 * (edges[1:] + edges[:-1])
    t = np.arange(nt) * 10.0
    gd = np.tile(0.2 * (1 - z / 16) + 0.02, (nt, 1))
    gd[0] *= 10.0                                              # start-up transient
    fields = {"t": t, "z": z, "edges": edges,
              "c_large": np.tile(np.where(z < 8, 0.9, 0.1), (nt, 1)), "shear_rate": gd,
              "inertial_number": np.full((nt, nz), 0.1), "mean_diameter": np.ones((nt, nz)),
              "phi": np.full((nt, nz), 0.58)}
    th = math.radians(24.0)                      # the slope is the gravity vector's
    record = _dem_folder("chute-coupled-ngf-reduced", "chute",
                         (math.sin(th), 0.0, -math.cos(th)), angle_deg=24.0)
    assert record.slope == pytest.approx(th, rel=1e-12)
    params = PAPER | {"S_r": 0.2}
    data, info = chute_prediction(fields, record, params, steps=20, t_start=10.0)
    assert info["flow_windows"] == 4 and info["ngf"] == "ok"
    np.testing.assert_allclose(data["S"].data, 0.2 * gd[1])
    c = data["c"].data
    assert c.shape == (nt, nz)
    np.testing.assert_allclose(c.sum(axis=1), c[0].sum(), rtol=1e-10)
    v = data["velocity"].data
    assert np.all(np.isfinite(v)) and v[-1] > v[0] >= 0 and np.all(np.diff(v) >= -1e-12)
    assert data["S"].units == "length/time" and data["c"].units == "1"


def test_annular_prediction_columns_conserve_mass_and_ngf_turns_with_the_wall():
    from continuum.from_dem import annular_prediction

    nr, nz, nt = 4, 6, 3
    r = np.linspace(21.0, 39.0, nr)
    z = np.linspace(2.5, 27.5, nz)
    omega_wall = 0.05
    omega = np.tile(omega_wall * (20.0 / r)[:, None] ** 2, (nt, 1, 1)) + np.zeros((nt, nr, nz))
    fields = {"t": np.arange(nt) * 5.0, "r": r, "z": z, "omega": omega,
              "mean_diameter": np.ones((nt, nr, nz)),
              "pressure": np.tile(0.6 * (30.0 - z), (nt, nr, 1)),
              "c_large": np.tile(np.where(z < 15, 0.8, 0.2), (nt, nr, 1))}
    from segflow.cells import AnnularGeometry

    geom = AnnularGeometry(inner_radius=20.0, outer_radius=40.0, height=30.0, omega=omega_wall,
                           wall_speed=omega_wall * 20.0, wall_grain_diameter=0.0)
    dem = _dem_folder("annular-coupled-ngf-reduced", "annular", (0.0, 0.0, -1.0),
                      packing=0.6, bottom="rough")
    dem.geometry = geom
    data, info = annular_prediction(fields, dem, PAPER | {"S_r": 0.2}, steps=10)
    c = data["c"].data
    assert c.shape == (nt, nr, nz) and info["flow_windows"] == 2
    np.testing.assert_allclose(c.sum(axis=2), c[:1].sum(axis=2).repeat(nt, 0), rtol=1e-10)
    assert data["wall_speed"].data == pytest.approx(1.0)
    assert info["ngf"] == "ok", info
    om = data["omega"].data                       # angular velocity falls away from the wall
    assert np.all(np.isfinite(om)) and om[0].mean() > om[-1].mean() >= -1e-12


def test_2d_chutes_get_their_own_segregation_rate():
    """Two chute histories made by the model, a 3D one with S_r = 0.2 and a 2D one with
    S_r = 0.05 (same D_z law as the synthetic shear sweep, D_a = D_b = 0.03): the calibration
    finds each (within 3 quoted errors and 5 %) and a 2D case solves with S_r_2d, a 3D case
    with S_r; without calibration_chute_2d there is no S_r_2d and 2D cases take S_r."""
    nz, nt = 16, 6
    z = np.linspace(0.25, 7.75, nz)
    t = np.linspace(0.0, 40.0, nt)
    gd, inertial, dbar = np.full(nz, 0.4), np.full(nz, 0.2), np.ones(nz)

    def chute(S_r):
        flux = ShearRateFlux(gamma_dot=gd, inertial=inertial, d_bar=dbar, S_r=S_r,
                             D_a=0.03, D_b=0.03)
        c = cal.solve_1d(z, np.where(z < 4, 0.9, 0.1), t - t[0], flux, steps=30)
        return {"t": t, "z": z, "c_large": c, "shear_rate": np.tile(gd, (nt, 1)),
                "inertial_number": np.tile(inertial, (nt, 1)),
                "mean_diameter": np.tile(dbar, (nt, 1)),
                "mu": np.tile(mu_I(inertial, 0.3, 0.8, 0.4), (nt, 1))}

    meas = {}
    for k, I_run in enumerate((0.05, 0.15, 0.4)):
        meas[f"shear/run{k}.json"] = {
            "drag": {"I": I_run, "I_err": 0.002, "B": 0.01, "kappa": 0.17, "kappa_err": 0.01,
                     "w_p": 0.01, "w_p_err": 0.001, "d_bar": 1.0, "gdot": 0.5, "n_frames": 40,
                     "n_blocks": 8, "steady_state": {"verdict": "steady", "t_start": 0.0,
                                                     "observable": "shear_stress",
                                                     "criterion": "synthetic"}},
            "diffusivity": {"D_z": 0.5 * (0.03 * I_run**-0.25 + 0.03 * I_run**2),
                            "D_z_err": 1e-4}}
    sfields = {n: {"t": np.arange(4.0), "inertial_number": np.full((4, 3), m["drag"]["I"]),
                   "mu": np.full((4, 3), 0.4)} for n, m in meas.items()}
    steady = {"steady": {"ke": {"verdict": "steady", "t_start": 0.0, "observable": "ke",
                                "criterion": "synthetic"}}}
    kw = {"shear_measurements": meas, "shear_fields": sfields,
          "chute_fields": {"chute": chute(0.2), "chute2d": chute(0.05)},
          "chute_measurements": {"chute": steady, "chute2d": steady},
          "calibration_chute": "chute", "paper": PAPER, "fit_points": 7, "steps": 30,
          "xatol": 0.002}
    out = cal.calibrate(**kw, calibration_chute_2d="chute2d")
    c_ = out["calibrated"]
    assert c_["D_a"] == pytest.approx(0.03, rel=0.02) and c_["D_b"] == pytest.approx(0.03, rel=0.1)
    for key, true in (("S_r", 0.2), ("S_r_2d", 0.05)):
        assert abs(c_[key] - true) < max(3 * c_[key + "_err"], 0.05 * true), (key, c_[key])
    assert "±" in out["formatted"]["S_r_2d"] and "chute2d" in out["notes"]["S_r_2d"]
    p2, src2 = cal.segregation_parameters(c_, 2)
    p3, src3 = cal.segregation_parameters(c_, 3)
    assert (src2, p2["S_r"]) == ("S_r_2d", c_["S_r_2d"]) and (src3, p3["S_r"]) == ("S_r", c_["S_r"])
    plain = cal.calibrate(**kw)["calibrated"]
    assert "S_r_2d" not in plain and cal.segregation_parameters(plain, 2)[1] == "S_r"
    with pytest.raises(KeyError, match="calibration_chute_2d='nope'"):
        cal.calibrate(**kw, calibration_chute_2d="nope")


# --------------------------------------------------------------------------- mu(I) per run
RUN_I = np.array([0.04, 0.07, 0.12, 0.2, 0.4])       # the shear cells' span at fixed Phi


def test_mu_I_from_per_run_points_recovers_known_parameters():
    """Five shear-cell points (mu ± 0.006, I ± 3 %) and two chute points (mu = tan theta
    exact, I ± 5 %) drawn from known mu_s, mu_2, I_0: over 120 draws the quoted 1-sigma
    errors (effective variance for the errors in I, Birge scaling) cover each true value
    at 68 % ± 10 % where all three are fitted, and the fits fall back rarely."""
    rng = np.random.default_rng(71)
    true = (0.36, 0.72, 0.25)
    I_ch = np.array([0.15, 0.3])
    I = np.concatenate([RUN_I, I_ch])
    s_mu = np.concatenate([np.full(RUN_I.size, 0.006), [0.0, 0.0]])
    s_I = np.concatenate([0.03 * RUN_I, 0.05 * I_ch])
    hits, fallback = [], 0
    for _ in range(120):
        mu = mu_I(I, *true) + rng.normal(0, 1, I.size) * s_mu
        points = {f"r{k}": {"I": I[k] + rng.normal(0, s_I[k]), "I_err": s_I[k], "mu": mu[k],
                            "mu_err": s_mu[k]} for k in range(I.size)}
        fit = cal.fit_mu_I_runs(points, paper=PAPER)
        if fit["fixed"]:
            fallback += 1
            continue
        assert fit["degenerate"] is None and fit["tau_residuals"] == 1.0
        hits.append([abs(fit[k] - v) < fit[k + "_err"] for k, v in
                     zip(("mu_s", "mu_2", "I_0"), true, strict=True)])
    cover = np.mean(hits, axis=0)
    assert np.all((cover >= 0.58) & (cover <= 0.80)), cover
    assert fallback < 24, fallback


def test_mu_I_per_run_degenerate_names_the_point_that_lifts_it():
    """Cells at I = 0.04-0.12 only (below I_0): the saturation mu_2 is not constrained, mu_s
    is fitted with the paper's mu_2, I_0 and the record names an added point above the range;
    adding that point (same error) lets all three be fitted within 50 % relative error and
    each within 3 sigma of the truth."""
    rng = np.random.default_rng(73)
    true = (0.36, 0.72, 0.25)
    I = np.array([0.04, 0.06, 0.08, 0.1, 0.12])
    pts = {f"r{k}": {"I": i, "I_err": 0.0, "mu": float(mu_I(i, *true)) + rng.normal(0, 0.004),
                     "mu_err": 0.004} for k, i in enumerate(I)}
    fit = cal.fit_mu_I_runs(pts, paper=PAPER)
    assert fit["fixed"] == ["mu_2", "I_0"] and fit["degenerate"].startswith("degenerate")
    lift = fit["lift"]
    assert lift["I"] > I.max() and lift["lifts"] and lift["max_rel_err"] < 0.5
    assert lift["max_rel_err_now"] > 0.5 and "above the points' range" in lift["advice"]
    pts["new"] = {"I": lift["I"], "I_err": 0.0,
                  "mu": float(mu_I(lift["I"], *true)) + rng.normal(0, 0.004), "mu_err": 0.004}
    lifted = cal.fit_mu_I_runs(pts, paper=PAPER)
    assert lifted["fixed"] == []
    for k, v in zip(("mu_s", "mu_2", "I_0"), true, strict=True):
        assert abs(lifted[k] - v) < 3 * lifted[k + "_err"] < 0.5 * v, (k, lifted[k])


def test_calibrate_takes_mu_I_from_per_run_points_of_one_material():
    """calibrate with chute cases: the chute's point is tan(theta) at the 2D chute study's
    bulk I = d_mean (5/3) V / (H sqrt(P/rho)) (exact on uniform synthetic fields), the shear
    cells of the chute's contact law enter at their drag record's I, the one of another
    contact law is left out and named, and the calibrated mu(I) is the per-run fit."""
    true = (0.30, 0.80, 0.40)
    contact = {"model": "linear", "friction": 0.5, "restitution": 0.8}
    meas, sfields, contacts = {}, {}, {}
    for k, I_run in enumerate((0.04, 0.08, 0.15, 0.3, 0.5, 0.2)):
        name = f"shear/run{k}.json"
        meas[name] = {"drag": {"I": I_run, "I_err": 0.002, "B": 0.01, "kappa": 0.17,
                               "kappa_err": 0.01, "w_p": 0.01, "w_p_err": 0.001, "d_bar": 1.0,
                               "gdot": 0.5, "n_frames": 40, "n_blocks": 8,
                               "steady_state": {"verdict": "steady", "t_start": 0.0,
                                                "observable": "shear_stress",
                                                "criterion": "synthetic"}},
                      "diffusivity": {"D_z": 0.03, "D_z_err": 0.002}}
        wiggle = 0.004 * np.array([1, -1, 1, -1, 1, -1])       # window noise, mean zero
        sfields[name] = {"t": np.arange(6.0), "inertial_number": np.full((6, 3), I_run),
                         "mu": (mu_I(I_run, *true) + wiggle)[:, None] + np.zeros((6, 3))}
        contacts[name] = contact if k < 5 else contact | {"friction": 0.2}
    nz, nt, H = 10, 5, 10.0
    edges = np.linspace(0.0, H, nz + 1)
    z = 0.5 * (edges[1:] + edges[:-1])
    t = np.arange(nt) * 4.0
    theta = 22.0
    V = 2.0 * (1 + 0.01 * np.array([1, -1, 1, -1, 1]))         # per window
    P, rho = 4.0, 0.6
    chute = {"t": t, "z": z, "edges": edges, "c_large": np.full((nt, nz), 0.5),
             "shear_rate": np.full((nt, nz), 0.3), "inertial_number": np.full((nt, nz), 0.2),
             "mean_diameter": np.full((nt, nz), 1.25), "mu": np.full((nt, nz), 0.4),
             "velocity": V[:, None, None] * np.array([1.0, 0, 0]) + np.zeros((nt, nz, 3)),
             "pressure": np.full((nt, nz), P), "density": np.full((nt, nz), rho),
             "phi": np.full((nt, nz), 0.58)}
    from segflow.case import load_case
    from segflow.presets import merge, preset

    case = load_case(merge(preset("chute-coupled-ngf-reduced"),     # linear, mu 0.5, e 0.8
                           {"cell": {"angle_deg": theta, "height_d": H}}))
    assert cal.material_of(case.contact) == cal.material_of(contact)
    pt = cal.chute_mu_point(chute, 0.0, case)
    I_bulk = 1.25 * (5 / 3) * V / (H * math.sqrt(P / rho))
    assert pt["I"] == pytest.approx(I_bulk.mean(), rel=1e-12) and pt["I_err"] > 0
    assert pt["mu"] == pytest.approx(math.tan(math.radians(theta))) and pt["mu_err"] == 0.0
    out = _calibrate_one_chute(meas, sfields, chute, t_start=0.0,
                               chute_cases={"chute": case}, shear_contacts=contacts)
    runs = out["uncertainty"]["mu_I"]
    assert sorted(runs["runs"]) == ["chute", *[f"shear/run{k}.json" for k in range(5)]]
    assert list(runs["other_material"]) == ["shear/run5.json"]
    c_ = out["calibrated"]
    assert c_["mu_s"] == runs["mu_s"] and "one point per steady run" in out["notes"]["mu_I"]
    assert "mu_I_bins" in out["uncertainty"]
    sh = runs["runs"]["shear/run1.json"]
    assert sh["I"] == 0.08 and sh["mu"] == pytest.approx(mu_I(0.08, *true), abs=1e-12)
    assert 0 < sh["mu_err"] < 0.004
    # the NGF flow check ran on the calibration chute (a plug flow here: no base shear)
    assert set(out["flow_checks"]) == {"chute"} and "slip_d" in c_
    # the other contact law gets its own mu(I) from its cell alone: one point at I = 0.2,
    # so mu_s solves mu(I) with the paper's mu_2, I_0 exactly; a case of that law takes it,
    # a case of the chutes' law keeps the chutes' (no entry)
    other = out["uncertainty"]["mu_I_materials"]["linear/0.2/0.8"]
    assert sorted(other["runs"]) == ["shear/run5.json"] and other["material"] == [
        "linear", 0.2, 0.8]
    w = 0.2 / (PAPER["I_0"] + 0.2)
    mu_s5 = (float(mu_I(0.2, *true)) - PAPER["mu_2"] * w) / (1 - w)
    got = cal.material_parameters(out, contact | {"friction": 0.2})
    assert got["mu_s"] == pytest.approx(mu_s5, abs=1e-9) and got["mu_2"] == PAPER["mu_2"]
    assert got["mu_I_from"] == ["shear/run5.json"]
    assert cal.material_parameters(out, contact) == {}


def test_mu_I_of_one_run_solves_for_mu_s_with_the_paper_saturation():
    """A single 2D calibration set-up gives one point: mu_s follows from mu(I) with the
    paper's mu_2, I_0 exactly, its error is sigma_mu / (1 - w), w = I / (I_0 + I), and the
    record says it is degenerate and that one more point cannot fix all three."""
    I, mu_s = 0.1, 0.33
    mu = float(mu_I(I, mu_s, PAPER["mu_2"], PAPER["I_0"]))
    fit = cal.fit_mu_I_runs({"a": {"I": I, "I_err": 0.0, "mu": mu, "mu_err": 0.01}},
                            paper=PAPER)
    w = I / (PAPER["I_0"] + I)
    assert fit["mu_s"] == pytest.approx(mu_s, abs=1e-12)
    assert fit["mu_s_err"] == pytest.approx(0.01 / (1 - w), rel=1e-12)
    assert fit["fixed"] == ["mu_2", "I_0"] and fit["degenerate"] == "1 point"
    assert not fit["lift"]["lifts"]


def _radial_fit(case, geometry, C, dC, outer=None, grains=None, inner=None):
    notes = {"outer": "Navier slip from 6 first-layer samples" if outer is not None else
             "no slip: no finite first-layer samples", "bottom": "no slip (rough base)"}
    if inner is not None:
        notes["inner"] = "Navier slip from 6 first-layer samples"
    return {"case": case, "geometry": geometry,
            "grains": grains or {"d_large": 1.5, "d_small": 1.0, "density": 1.0},
            "C_sr": C, "C_sr_err": dC,
            "slip_length": {"inner": inner or 0.0, "outer": outer or 0.0, "bottom": 0.0},
            "slip_notes": notes}


def test_radial_parameters_combine_other_runs_of_the_same_grains():
    """C_sr of a rotating cell from the other runs' fits: the inverse-variance mean over the
    runs of its grains (other grains left out), Birge-inflated when they disagree; the wall
    slip only from runs of its own kind, and only walls those runs fitted."""
    g = {"d_large": 1.5, "d_small": 1.0, "density": 1.0}
    fits = [_radial_fit("sb/a", "split_bottom", 0.06, 0.01, outer=8.0),
            _radial_fit("sb/b", "split_bottom", 0.04, 0.02, outer=10.0),
            _radial_fit("annular", "annular", 0.05, 0.01, outer=2.0, inner=16.0),
            _radial_fit("other", "split_bottom", 0.5, 0.001, outer=99.0,
                        grains={"d_large": 2.0, "d_small": 1.0, "density": 1.0})]
    out = cal.radial_parameters(fits, geometry="split_bottom", grains=g)
    w = np.array([1e4, 2.5e3, 1e4])
    x = np.array([0.06, 0.04, 0.05])
    mean = float(np.sum(w * x) / w.sum())
    chi2 = float(np.sum(w * (x - mean) ** 2))
    assert out["C_sr"] == pytest.approx(mean, rel=1e-12)
    assert out["C_sr_err"] == pytest.approx(max(1.0, math.sqrt(chi2 / 2)) / math.sqrt(w.sum()),
                                            rel=1e-12)
    assert out["C_sr_from"] == ["sb/a", "sb/b", "annular"]
    # the annular cell's walls are not the split-bottom's: its slips do not enter
    assert out["slip_length"] == {"inner": 0.0, "outer": 9.0, "bottom": 0.0}
    assert out["slip_from"] == ["sb/a", "sb/b"] and out["slip_notes"]["inner"].startswith("no slip")
    # runs that disagree beyond their errors: the error is their scatter (Birge ratio > 1)
    far = [_radial_fit("p", "split_bottom", 0.0, 0.001, outer=8.0),
           _radial_fit("q", "split_bottom", 0.1, 0.001, outer=8.0)]
    wide = cal.radial_parameters(far, geometry="split_bottom", grains=g)
    assert wide["C_sr"] == pytest.approx(0.05) and wide["C_sr_err"] == pytest.approx(0.05)
    # no other run of the cell's kind: nothing to take the wall slip from
    with pytest.raises(continuum.ParameterError, match="fits"):
        cal.radial_parameters(fits[2:3], geometry="split_bottom", grains=g)


def test_nonlocal_amplitude_from_the_velocity_misfit():
    """A mean square misfit exactly quadratic in log A with its least at A = 0.4 gives 0.4
    (the parabola through the best three grid values is exact); two runs whose least lie at
    0.3 and 0.5 give their mean log, and the jackknife error of the two one-run fits,
    sqrt((n - 1)/n x sum of squares) = |0.5 - 0.3| / 2 for n = 2; a misfit that only grows
    with A (a local rheology fits best) is no fit, and the record says at which end."""
    A = cal.A_GRID

    def err(a0):
        return np.sqrt(1e-4 + 1e-3 * np.log(A / a0) ** 2)

    one = cal.amplitude_from_misfit(A, err(0.4)[None])
    assert one["resolved"] and one["A"] == pytest.approx(0.4, rel=1e-9)
    assert math.isnan(one["A_err"])
    two = cal.amplitude_from_misfit(A, np.stack([err(0.3), err(0.5)]))
    # the mean of two parabolas in log A has its least at the mean log: sqrt(0.3 x 0.5)
    assert two["A"] == pytest.approx(math.sqrt(0.15), rel=1e-9)
    assert two["A_err"] == pytest.approx(0.5 * (0.5 - 0.3), rel=1e-9)
    local = cal.amplitude_from_misfit(A, np.sqrt(1e-4 + 1e-3 * A)[None])
    assert not local["resolved"] and math.isnan(local["A"]) and "lower end" in local["why"]
