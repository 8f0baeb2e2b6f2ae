"""Validation rows: the verdict logic on synthetic inputs, the claim builders on constructed
records with known answers, and the contact-class stress of one hand-built frame."""

import math

import numpy as np
import pytest

from postprocess import Box, Contacts, Frame, contact_class_stress
from postprocess import validation as V

INFO = V.RunInfo("synthetic", 1000, 200.0, "t/sqrt(d/g)", True)


# --------------------------------------------------------------------------- verdict logic
@pytest.mark.parametrize("value, err", [
    (0.17, 0.01),          # on the published value
    (0.20, 0.02),          # 0.03 / hypot(0.02, 0.03) = 0.83 sigma: agrees
    (0.25, 0.02),          # 0.08 / 0.036 = 2.2 sigma: disagrees
])
def test_value_claim_within_combined_error_agrees(value, err):
    pub = V.Published("value", 0.17, 0.03)
    z = abs(value - 0.17) / math.hypot(err, 0.03)
    got, reason = V.verdict(pub, value, err)
    assert got == (V.AGREES if z <= 2 else V.DISAGREES)
    assert (reason == "") == (got == V.AGREES)


def test_value_claim_beyond_two_sigma_disagrees_and_says_how_far():
    pub = V.Published("value", 0.17, 0.03)
    got, reason = V.verdict(pub, 0.30, 0.02)      # 0.13 / 0.036 = 3.6 sigma
    assert got == V.DISAGREES and "3.6 sigma" in reason
    # just inside / just outside 2 sigma of the combined error
    comb = math.hypot(0.01, 0.03)
    assert V.verdict(pub, 0.17 + 1.99 * comb, 0.01)[0] == V.AGREES
    assert V.verdict(pub, 0.17 - 2.01 * comb, 0.01)[0] == V.DISAGREES


def test_error_wider_than_published_band_is_unresolved():
    pub = V.Published("value", 0.17, 0.03)
    got, reason = V.verdict(pub, 0.9, 0.05)        # far off, but the error bar is wider
    assert got == V.UNRESOLVED and "wider than the published band" in reason
    rng = V.Published("range", lo=11.0, hi=19.0)
    assert V.verdict(rng, 15.0, 4.5)[0] == V.UNRESOLVED     # 2 s = 9 > 8
    assert V.verdict(rng, 15.0, 3.9)[0] == V.AGREES


def test_not_steady_is_unresolved_whatever_the_numbers():
    pub = V.Published("value", 0.17, 0.03)
    got, reason = V.verdict(pub, 0.17, 0.01, steady=False, steady_note="KE still falling")
    assert got == V.UNRESOLVED and "not steady" in reason and "KE still falling" in reason
    assert V.verdict(pub, 0.17, 0.01, steady=None)[0] == V.AGREES   # not assessed


def test_nonfinite_is_unresolved():
    pub = V.Published("above", 0.0)
    for v, e in ((math.nan, 0.1), (1.0, math.nan), (1.0, math.inf)):
        assert V.verdict(pub, v, e)[0] == V.UNRESOLVED


def test_bounds_need_two_sigma_margin():
    above = V.Published("above", 0.5)
    assert V.verdict(above, 0.7, 0.09)[0] == V.AGREES            # 2.2 sigma above
    assert V.verdict(above, 0.6, 0.09)[0] == V.UNRESOLVED        # 1.1 sigma
    assert V.verdict(above, 0.2, 0.1)[0] == V.DISAGREES          # 3 sigma below
    below = V.Published("below", 1.0)
    assert V.verdict(below, 0.5, 0.1)[0] == V.AGREES
    assert V.verdict(below, 1.5, 0.1)[0] == V.DISAGREES
    assert V.verdict(below, 0.5, 0.0)[0] == V.AGREES             # exact value, no error


def test_range_claim():
    rng = V.Published("range", lo=11.0, hi=19.0)
    assert V.verdict(rng, 12.0, 1.0)[0] == V.AGREES
    assert V.verdict(rng, 9.5, 1.0)[0] == V.AGREES               # 1.5 sigma below 11
    got, reason = V.verdict(rng, -2.0, 1.0)
    assert got == V.DISAGREES and "below" in reason


def test_published_checks_its_input():
    with pytest.raises(ValueError, match="kind"):
        V.Published("maybe", 1.0)
    with pytest.raises(ValueError, match="lo < hi"):
        V.Published("range", lo=2.0, hi=1.0)


# --------------------------------------------------------------------------- fits
def test_power_law_fit_recovers_exponent_and_error_covers_it():
    rng = np.random.default_rng(7)
    x = np.geomspace(0.03, 0.4, 6)
    hits = 0
    for _ in range(200):
        y = 0.17 * x**1.74 * (1 + 0.05 * rng.standard_normal(x.size))
        n, ne, _, _ = V.fit_power_law(x, y, 0.05 * y)
        hits += abs(n - 1.74) <= ne
    # a 1-sigma interval covers the truth ~68 % of the time (binomial sd 3.3 % at n = 200)
    assert 0.58 < hits / 200 < 0.78


def test_s_profile_fit_recovers_peclet():
    from continuum import exact

    z = np.linspace(0.03, 0.97, 16)
    for pe in (4.0, 12.0):
        c = exact.s_profile(z, S=pe, D=1.0, c_mean=0.4)
        got, err = V.fit_s_profile(z, c, c_mean=0.4)
        assert got == pytest.approx(pe, rel=1e-3) and err < 1e-2
    inverted = 1 - exact.s_profile(z, S=8.0, D=1.0, c_mean=0.5)     # large below
    assert V.fit_s_profile(z, inverted, c_mean=0.5)[0] == pytest.approx(-8.0, rel=1e-3)


def test_bagnold_exponent_fit():
    z = np.linspace(0.05, 0.95, 12)
    v = 0.2 + 3.0 * (1 - (1 - z) ** 1.5)
    n, ne = V.fit_bagnold_exponent(z, v)
    assert n == pytest.approx(1.5, abs=1e-6) and ne < 1e-6


def test_phi_critical_table():
    """One Phi_c (the shear cell's): table 2 interpolated, symmetric in s and 1/s, refused
    outside the table; the validation name is the same function."""
    from segflow.cells.shear_cell import critical_fraction

    assert V.phi_critical is critical_fraction
    assert V.phi_critical(1.0) == 0.587 and V.phi_critical(2.0) == 0.612
    assert V.phi_critical(1.5) == pytest.approx(0.596 + (0.603 - 0.596) * 0.07 / 0.24)
    assert V.phi_critical(0.5) == V.phi_critical(2.0)
    with pytest.raises(ValueError, match=r"size ratio 3: .* 1 <= s <= 2"):
        V.phi_critical(3.0)


def test_shear_cell_beyond_table_2_is_refused_naming_the_field():
    """The one Phi_c raises beyond s = 2, so the shear cell refuses such a case at validation
    (one line naming grains.size_ratio) instead of clamping Phi_c; s = 2 still derives B~."""
    from segflow.case import CaseError, derive, load_case
    from segflow.presets import preset

    with pytest.raises(CaseError, match=r"'grains.size_ratio' = 2.5: .*1 <= s <= 2"):
        derive(load_case(preset("shear-bancroft-johnson-2021", grains={"size_ratio": 2.0 + 0.5})))
    d = derive(load_case(preset("shear-bancroft-johnson-2021", grains={"size_ratio": 2.0})))
    assert d.extra["critical_fraction"] == 0.612
    assert d.extra["buoyancy_B_tilde"] == pytest.approx(
        d.extra["buoyancy_B"] * (0.612 - 0.56) ** 1.75, rel=1e-12)


# --------------------------------------------------------------------------- claim builders
def _shear(phi, b_tilde, I, kappa, phi_r=0.5, dz=0.05, rng=None):
    """A shear-cell record obeying Bancroft & Johnson's laws exactly (w_p/b ~ kappa I^1.75)."""
    B = b_tilde / (0.587 - phi) ** 1.75
    wps = kappa * I**1.75 * B                      # w_p/(d gdot) = kappa I^{7/4} B
    p_scaled = 1.0 / (0.587 - phi) ** 2
    return {"info": V.RunInfo(f"phi{phi}-b{b_tilde}", 366, 80.0, "strains", True),
            "kappa": kappa, "kappa_err": 0.01, "I": I, "I_err": 0.005, "B": B,
            "B_tilde": b_tilde, "phi": phi, "phi_rising": phi_r, "size_ratio": 1.0,
            "w_p_scaled": wps, "w_p_scaled_err": 0.03 * wps, "p_scaled": p_scaled,
            "p_scaled_err": 0.02 * p_scaled, "Dz_scaled": dz, "Dz_scaled_err": 0.005,
            "Dy_scaled": 0.6 * dz, "Dy_scaled_err": 0.005}


def test_shear_cell_claims_on_exact_records():
    runs = []
    for phi, I in ((0.45, 0.42), (0.52, 0.2), (0.565, 0.03)):
        for bt in (1.5e-3, 6e-3):
            runs.append(_shear(phi, bt, I, 0.17))
    runs.append(_shear(0.52, 3e-3, 0.2, 0.17, phi_r=0.25))
    rows = {c.id: c for c in V.shear_cell_claims(runs)}
    assert rows["bj-kappa"].verdict == V.AGREES and rows["bj-kappa"].value == pytest.approx(0.17)
    assert rows["bj-kappa-rising"].value == pytest.approx(0.0, abs=1e-12)
    assert rows["bj-linear-B"].value == pytest.approx(1.0, abs=1e-9)
    assert rows["bj-drag-exponent"].value == pytest.approx(1.75, abs=1e-9)
    assert rows["bj-drag-exponent"].verdict == V.AGREES          # I spans a factor 14
    assert rows["bj-pressure"].value == pytest.approx(-2.0, abs=1e-9)
    assert rows["bj-Dy"].verdict == V.AGREES and rows["bj-Dz"].verdict == V.AGREES
    assert rows["bj-kappa"].grains == "366" and rows["bj-kappa"].duration == "80 strains"


def test_shear_cell_claims_short_I_range_and_wrong_kappa():
    runs = [_shear(0.54, 2e-3, 0.12, 0.40), _shear(0.56, 2e-3, 0.07, 0.40)]
    rows = {c.id: c for c in V.shear_cell_claims(runs)}
    assert rows["bj-kappa"].verdict == V.DISAGREES                 # 0.40 +- 0.007 vs 0.17
    drag = rows["bj-drag-exponent"]
    assert drag.verdict == V.UNRESOLVED and "less than the decade" in drag.reason
    assert rows["bj-kappa-rising"].verdict == V.UNRESOLVED
    assert all(r.verdict == V.UNRESOLVED and "no run" in r.reason
               for r in V.shear_cell_claims([]))


def _alpha(t, tau, final):
    return final * (1 - np.exp(-t / tau))


def test_chute_claims_slope_friction_inversion():
    t = np.linspace(0, 400, 101)
    mk = lambda name, angle, mu, tau, fin, steady=True: {  # noqa: E731
        "info": V.RunInfo(name, 2000, 400.0, "t/sqrt(d/g)", steady), "angle": angle,
        "friction": mu, "initial": "layered", "t": t, "alpha": _alpha(t, tau, fin)}
    runs = [mk("a24-m05", 24, 0.5, 80, 0.8), mk("a27-m05", 27, 0.5, 30, 0.8),
            mk("a24-m03", 24, 0.3, 80, 0.6)]
    runs[0]["contacts_small_sinking"] = np.array([4.0, 4.2, 3.9, 4.1])
    runs[0]["contacts_large_rising"] = np.array([6.0, 6.3, 5.8, 6.1])
    rows = {c.id: c for c in V.chute_claims(runs)}
    assert rows["chute-inverts"].verdict == V.AGREES and rows["chute-inverts"].value > 0.75
    assert rows["chute-slope"].verdict == V.AGREES and rows["chute-slope"].value > 0
    assert rows["chute-friction"].verdict == V.AGREES
    assert rows["chute-friction"].value == pytest.approx(0.2, abs=0.01)
    assert rows["chute-contacts"].verdict == V.AGREES
    # a run that is not steady makes every row it feeds unresolved
    runs[2]["info"] = V.RunInfo("a24-m03", 2000, 400.0, "t/sqrt(d/g)", False, "KE drifting")
    rows = {c.id: c for c in V.chute_claims(runs)}
    assert rows["chute-friction"].verdict == V.UNRESOLVED
    assert "KE drifting" in rows["chute-friction"].reason
    assert rows["chute-slope"].verdict == V.AGREES


def _chute2d(phi, angle, I, rng, *, mu_s=None):
    """A 2D chute record whose bulk flow gives exactly ``I_Phi = I`` (section 4's formula):
    V = I H sqrt(P/rho) / ((5/3) <d>)."""
    T, Z = 8, 10
    H, P, rho, d = 20.0, 9.0, 0.8, 1.0 + phi
    return {"info": V.RunInfo(f"{phi}-{angle}", 4000, 300.0, "t/sqrt(d/g)", True),
            "large_fraction": phi, "angle": angle, "c_large": np.full((T, Z), phi),
            "qp_large": 0.30 + 0.01 * rng.standard_normal((T, Z)),
            "qp_small": 0.25 + 0.01 * rng.standard_normal((T, Z)),
            "H": H, "P": P, "rho": rho, "d_mean": d,
            "V": I * H * math.sqrt(P / rho) / (5.0 / 3.0 * d),
            "qp_contacts": {"large": 0.31 + 0.01 * rng.standard_normal(40),
                            "small_small": 0.24 + 0.01 * rng.standard_normal(40)}}


def test_chute2d_claims():
    """Per-run points mu = tan(theta) on the affine mu_s(Phi) + 0.5 I: the fit through each
    fraction's three slopes recovers mu_s exactly, and dmu_s/dPhi = 0.0556."""
    rng = np.random.default_rng(3)
    runs = []
    for phi in (0.15, 0.45, 0.75):
        mu_s = 0.295 + 0.0556 * phi
        for angle in (22.0, 24.0, 26.0):
            I = (math.tan(math.radians(angle)) - mu_s) / 0.5
            runs.append(_chute2d(phi, angle, I, rng))
    assert V.run_point(runs[0]) == pytest.approx(
        ((math.tan(math.radians(22.0)) - 0.295 - 0.0556 * 0.15) / 0.5,
         math.tan(math.radians(22.0))), rel=1e-12)
    rows = {c.id: c for c in V.chute2d_claims(runs)}
    qp = rows["chute2d-qp"]
    assert qp.verdict == V.AGREES and qp.value == pytest.approx(0.05, abs=0.005)
    ss = rows["chute2d-qp-contacts"]
    assert ss.verdict == V.AGREES and ss.value == pytest.approx(0.07, abs=0.005)
    assert len(ss.runs) == 6                     # the 0.75 runs are above the 0.7 limit
    mu = rows["chute2d-mu_s"]
    assert mu.verdict == V.AGREES and mu.value == pytest.approx(0.0556, rel=1e-9)
    assert "μ_s(0.15) = 0.303" in mu.note
    two_slopes = [r for r in runs if r["angle"] != 26.0]
    mu2 = {c.id: c for c in V.chute2d_claims(two_slopes)}["chute2d-mu_s"]
    assert mu2.verdict == V.UNRESOLVED
    assert "needs ≥ 3 slopes per fraction (have 2)" in mu2.reason


def test_whole_run_rows_are_not_gated_on_a_steady_verdict():
    """q/p and the contact classes are measured over the whole run (the 2D study, section 3),
    so a run that is not steady still enters them; mu_s (steady bulk flow) is blocked."""
    rng = np.random.default_rng(5)
    runs = [_chute2d(phi, a, (math.tan(math.radians(a)) - 0.3) / 0.5, rng)
            for phi in (0.15, 0.45) for a in (22.0, 24.0, 26.0)]
    runs[0]["info"] = V.RunInfo("unsteady", 4000, 300.0, "t/sqrt(d/g)", False, "KE drifting")
    rows = {c.id: c for c in V.chute2d_claims(runs)}
    assert rows["chute2d-qp"].verdict == V.AGREES
    assert rows["chute2d-qp-contacts"].verdict == V.AGREES
    assert rows["chute2d-mu_s"].verdict == V.UNRESOLVED
    assert "KE drifting" in rows["chute2d-mu_s"].reason


def test_continuum_and_annular_claims():
    info = INFO
    rows = V.continuum_claims([{"info": info, "rms_c": 0.03, "rms_c_static": 0.12},
                               {"info": info, "rms_c": 0.10, "rms_c_static": 0.12},
                               {"info": info, "rms_c": 0.02, "rms_c_static": 0.02}])
    assert [r.verdict for r in rows] == [V.AGREES, V.DISAGREES, V.UNRESOLVED]
    assert "barely segregated" in rows[2].reason and "baseline" in rows[1].reason
    assert rows[0].verdict_text == ("agrees with segflow's bound < 0.5 (the paper gives "
                                    "none)")
    assert "no prediction band" in rows[0].note


def test_annular_row_is_the_change_since_the_first_window():
    """Inner - outer at the top: 0.10 at the first window (the packing), then 0.10, 0.15,
    0.17, 0.16 with the steady part from window 2: the change is mean(0.15, 0.17, 0.16) -
    0.10 = 0.06; its error the window scatter (0.01) over sqrt(3) and once more for the
    first window: hypot(0.01/sqrt(3), 0.01)."""
    rec = {"info": INFO, "which": "DEM", "first": 2,
           "top_inner": [0.60, 0.61, 0.66, 0.68, 0.66], "top_outer": [0.5, 0.51, 0.51, 0.51, 0.5]}
    (row,) = V.annular_claims([rec])
    assert row.value == pytest.approx(0.06, abs=1e-12)
    assert row.err == pytest.approx(math.hypot(0.01 / math.sqrt(3), 0.01), rel=1e-9)
    assert row.verdict == V.AGREES                            # 0.06 > 2 x 0.0115
    # a packing difference that the flow does not change is no gathering
    flat = dict(rec, top_inner=[0.6, 0.6, 0.61, 0.59, 0.6], top_outer=[0.5] * 5)
    (row,) = V.annular_claims([flat])
    assert row.value == pytest.approx(0.0, abs=1e-12) and row.verdict == V.UNRESOLVED
    # the continuum sampled at its own times: first and last state, no noise
    cont = {"info": INFO, "which": "continuum", "first": 1, "top_inner": [0.6, 0.64],
            "top_outer": [0.5, 0.5]}
    (row,) = V.annular_claims([cont])
    assert (row.value, row.err) == (pytest.approx(0.04), 0.0)
    # fitted on this run (C_sr and the wall slip from its own DEM): a fit, never agreement;
    # a continuum predicted from other runs is judged
    assert row.verdict == V.FIT and "fitted on this run" in row.reason
    (row,) = V.annular_claims([cont | {"fitted": False}])
    assert row.verdict == V.AGREES


def test_claims_serialise_without_nan_text():
    rows = V.shear_cell_claims([]) + V.chute_claims([])
    table = V.claims_table(rows)
    assert all("nan" not in cell for row in table for cell in row)
    d = rows[0].to_dict()
    assert d["verdict"] == V.UNRESOLVED and d["published"]["text"] == "0.17 ± 0.03"


# --------------------------------------------------------------------------- contact classes
def test_contact_class_stress_of_a_hand_built_frame():
    """Three grains (large 0, small 1, 2): one L-S and one S-S contact in the x-z plane.

    Large-class stress = f (x) b of the L-S contact / V_large; small-small = the S-S contact /
    V_small; the 'small' class holds both. Each tensor is built so its eigenvalues are known.
    """
    r = np.array([1.0, 0.5, 0.5])
    x = np.array([[0, 0, 0], [1.5, 0, 0], [0, 0, 1.0]], float)
    box = Box(lo=np.array([-5.0, -5, -5]), lengths=np.array([10.0, 10, 10]),
              periodic=(True, True, True))
    # contact 0: i=0 (large), j=1: b = x_0 - x_1 = -1.5 x, repulsion on 0 along -x
    #   -> f (x) b has xx = 3 (compressive positive, as in the project's convention)
    # contact 1: i=1, j=2 (both small): f = (0, 0, 1), b = (1, 0, 0) -> xz = 1 (shear only)
    fn = np.array([[-2.0, 0, 0], [0, 0, 0]])
    ft = np.array([[0, 0, 0], [0, 0, 1.0]])
    b = np.array([[-1.5, 0, 0], [1.0, 0, 0]])
    c = Contacts(i=np.array([0, 1]), j=np.array([1, 2]), fn=fn, ft=ft, b=b)
    fr = Frame(step=0, time=0.0, box=box, ids=np.arange(1, 4), types=np.array([2, 1, 1]),
               species=np.array([1, 0, 0]), radius=r, mass=np.ones(3), x=x, xu=x,
               v=np.zeros((3, 3)), contacts=c)
    out = contact_class_stress(fr, large=1)
    vl, vs = 4 / 3 * np.pi, 2 * 4 / 3 * np.pi * 0.125
    # large: sigma = [[3, 0], [0, 0]] / V_L -> p = q = 1.5 / V_L, q/p = 1
    assert out["large"]["p"] == pytest.approx(1.5 / vl)
    assert out["large"]["q_over_p"] == pytest.approx(1.0)
    # small-small: symmetrised [[0, .5], [.5, 0]] / V_S -> eigenvalues +-0.5: p = 0, q/p nan
    assert out["small_small"]["q"] == pytest.approx(0.5 / vs)
    assert out["small_small"]["n_contacts"] == 1 and out["small"]["n_contacts"] == 2
    # small (both contacts) per V_S: [[3, .5], [.5, 0]] / V_S
    lam = np.linalg.eigvalsh(np.array([[3.0, 0.5], [0.5, 0.0]]) / vs)
    assert out["small"]["q_over_p"] == pytest.approx((lam[1] - lam[0]) / (lam[1] + lam[0]))


def test_series_steady_uses_the_detector():
    rng = np.random.default_rng(11)
    t = np.arange(200.0)
    flat = 1.0 + 0.01 * rng.standard_normal(200)
    steady, note, idx = V.series_steady(t, flat, observable="KE")
    assert steady and idx is not None and idx < 100 and "KE steady" in note
    drift = flat + 0.002 * t
    steady, note, idx = V.series_steady(t, drift, observable="KE")
    assert not steady and idx is None and "KE" in note
    steady, note, _ = V.series_steady(t[:8], flat[:8], observable="KE")
    assert not steady and "too few" in note


def test_measured_steady_reads_detector_records():
    t = np.linspace(0, 10, 11)
    rec = {"steady": {"ke": {"observable": "ke", "verdict": "steady", "t_start": 4.2},
                      "alpha": {"observable": "alpha", "verdict": "steady", "t_start": 6.0}}}
    steady, note, idx = V.measured_steady(rec, t)
    assert steady and idx == 6
    rec["steady"]["alpha"]["verdict"] = "not steady"
    steady, note, idx = V.measured_steady(rec, t)
    assert not steady and "alpha not steady" in note and idx is None
    rec["steady"]["alpha"]["t_start"] = None          # a not-steady record has no start
    steady, _, idx = V.measured_steady(rec, t, ignore=("alpha",))   # mixed start: alpha left out
    assert steady and idx == 5
    assert V.measured_steady({}, t) is None


def test_measured_steady_names_what_the_driver_tested():
    """The driver's record (``steady.run``) is labelled by the observable it tested, not as
    "run": a chute run to a steady com_large says so beside the fields stage's ke."""
    t = np.linspace(0, 10, 11)
    rec = {"steady": {"ke": {"observable": "ke", "verdict": "steady", "t_start": 2.0},
                      "run": {"observable": "com_large", "verdict": "not steady",
                              "t_start": None}}}
    steady, note, idx = V.measured_steady(rec, t)
    assert not steady and note == "run.steady com_large not steady" and idx is None
    rec["steady"]["run"] |= {"verdict": "steady", "t_start": 7.0}
    steady, note, idx = V.measured_steady(rec, t)
    assert steady and idx == 7 and note == "steady from t = 7 (ke, run.steady com_large)"


def test_run_info_reports_the_production_time_a_chunked_run_really_had():
    """A chute asked for 200 sqrt(d/g) and continued in chunks to 600 until steady: the row
    says 600 (in units of sqrt(d_s/g), g = 2 here, so 600 / sqrt(1/2)); without the steady
    record, the case's duration; a shear cell in strains gdot T."""
    from segflow.case import case_to_dict, load_case
    from segflow.presets import merge, preset

    case = load_case(merge(preset("chute-coupled-ngf-reduced"),
                           {"run": {"duration": 200.0, "gravity": 2.0}}))
    assert case.gravity == 2.0 and case.grains.d_small == 1.0
    meas = {"steady": {"run": {"duration_run": 600.0, "chunks": 3, "verdict": "steady"}}}
    tau = math.sqrt(1.0 / 2.0)
    assert V.run_info("c", case, 10, meas=meas).duration == pytest.approx(600.0 / tau)
    assert V.run_info("c", case, 10).duration == pytest.approx(200.0 / tau)
    assert V.run_info("c", case, 10, meas={"steady": {}}).duration == pytest.approx(200.0 / tau)
    shear = case_to_dict(load_case(merge(preset("shear-bancroft-johnson-2021-reduced"),
                                         {"cell": {"shear_rate": 0.5},
                                          "run": {"duration": 70.0}})))  # a mapping too
    info = V.run_info("s", shear, 10, meas={"steady": {"ke": {"verdict": "steady"}}})
    assert (info.duration, info.unit) == (35.0, "strains")


# --------------------------------------------------------------------------- the papers' estimators
def _dz_run(I, factor, *, rel=0.02, I_err=0.0, name=None):
    law = 0.0275 * I**-0.25 + 0.0275 * I**2
    r = _shear(0.52, 3e-3, I, 0.17)
    r |= {"info": V.RunInfo(name or f"I{I}", 366, 80.0, "strains", True), "I_err": I_err,
          "Dz_scaled": factor * law, "Dz_scaled_err": rel * factor * law}
    return r


def test_dz_is_a_ratio_to_eq_3_18_at_each_runs_own_I():
    """Runs at 0.9 of eq. 3.18 (each +- 2 %) at I = 0.05, 0.2, 0.4: the combined ratio is
    0.9 +- 0.018/sqrt(3) (no scatter, no Birge inflation); a run at I = 0.9, outside the
    law's 0.01-0.8, is left out; the verdict names segflow's band."""
    assert V.dz_law(0.2) == pytest.approx(0.0275 * 0.2**-0.25 + 0.0275 * 0.04, rel=1e-15)
    runs = [_dz_run(I, 0.9) for I in (0.05, 0.2, 0.4)] + [_dz_run(0.9, 2.0)]
    rows = {c.id: c for c in V.shear_cell_claims(runs)}
    dz = rows["bj-Dz"]
    assert dz.value == pytest.approx(0.9, rel=1e-12)
    assert dz.err == pytest.approx(0.018 / math.sqrt(3), rel=1e-9)
    assert len(dz.runs) == 3 and "1 run(s) outside 0.01 ≤ I ≤ 0.8" in dz.note
    assert dz.verdict == V.AGREES and dz.own_tolerance
    assert dz.verdict_text == "agrees within segflow's ±0.2 (the paper gives none)"
    # runs scattered beyond their errors: the Birge ratio inflates the combined error
    scattered = [_dz_run(0.1, 0.8, name="a"), _dz_run(0.1, 1.0, name="b")]
    dz2 = {c.id: c for c in V.shear_cell_claims(scattered)}["bj-Dz"]
    w = 1 / (0.02 * np.array([0.8, 1.0])) ** 2
    mean = float(np.sum(w * [0.8, 1.0]) / w.sum())
    birge = math.sqrt(float(np.sum(w * (np.array([0.8, 1.0]) - mean) ** 2)))
    assert dz2.value == pytest.approx(mean, rel=1e-12)
    assert dz2.err == pytest.approx(birge / math.sqrt(w.sum()), rel=1e-9)
    assert "error inflated" in dz2.note


def test_dz_ratio_propagates_the_I_error_through_the_law():
    I, eI = 0.1, 0.01
    q, e = V.dz_ratio(_dz_run(I, 1.0, rel=0.0, I_err=eI))
    law = V.dz_law
    slope = (law(I + 1e-7) - law(I - 1e-7)) / 2e-7                 # numerical derivative
    assert q == pytest.approx(1.0, rel=1e-12)
    assert e == pytest.approx(abs(slope) * eI / law(I), rel=1e-6)


def test_pressure_exponent_error_includes_the_phi_c_uncertainty():
    """p = (Phi_c - Phi)^-2 exactly (2 % errors) at Phi = 0.50, 0.54, 0.56: n = -2; the error
    adds in quadrature to the fit error the larger shift of refits at Phi_c +- 0.0005."""
    phis = (0.50, 0.54, 0.56)
    runs = [_shear(phi, 3e-3, 0.2, 0.17) for phi in phis]
    row = {c.id: c for c in V.shear_cell_claims(runs)}["bj-pressure"]
    lp = np.log([r["p_scaled"] for r in runs])

    def slope(phic):
        lx = np.log(phic - np.array(phis))
        return np.polyfit(lx, lp, 1)[0], lx

    n0, lx = slope(0.587)
    fit_err = 0.02 / math.sqrt(np.sum((lx - lx.mean()) ** 2))       # equal relative weights
    shift = max(abs(slope(0.587 + s)[0] - n0) for s in (-0.0005, 0.0005))
    assert row.value == pytest.approx(-2.0, abs=1e-9)
    assert row.err == pytest.approx(math.hypot(fit_err, shift), rel=1e-6)
    assert shift > 0.5 * fit_err > 0 and "Φ_c = 0.587 ± 0.0005" in row.note
    assert row.verdict_text.startswith("agrees within segflow's ±0.2")


def test_every_row_names_where_its_band_comes_from():
    """Each Published row carries its band's source and a citation; the rows whose band no
    paper states say 'segflow', and their verdict text says the paper gives none."""
    rows = V.campaign_claims()
    assert all(r.published.tolerance in V.TOLERANCES and r.published.cite for r in rows)
    assert all(r.estimator for r in rows)
    tol = {r.id: r.published.tolerance for r in rows}
    for cid in ("bj-Dz", "bj-pressure", "bj-linear-B", "poster-bagnold"):
        assert tol[cid] == V.SEGFLOW, cid
    assert tol["bj-kappa"] == tol["bj-drag-exponent"] == V.PAPER
    assert tol["gray-peclet"] == V.PAPER_DATA
    with pytest.raises(ValueError, match="tolerance"):
        V.Published("value", 1.0, 0.1, tolerance="guess")
    # a paper's own band never reads as segflow's
    k = {c.id: c for c in V.shear_cell_claims([_shear(0.52, 3e-3, 0.2, 0.17)])}["bj-kappa"]
    assert k.verdict == V.AGREES and k.verdict_text == V.AGREES and not k.own_tolerance


def _layered(name, angle, mu, tau, fin, steady=True):
    t = np.linspace(0, 400, 101)
    return {"info": V.RunInfo(name, 2000, 400.0, "t/sqrt(d/g)", steady), "angle": angle,
            "friction": mu, "initial": "layered", "t": t, "alpha": _alpha(t, tau, fin)}


def test_inversion_uses_every_run_and_friction_stays_in_the_papers_range():
    """Final alpha 0.8, 0.7 and 0.3 (each exact, block error 0 -> floor): every run enters the
    inversion row, so the run that did not invert pulls the combined value; the mu = 0.6 run
    (outside 0.1-0.5) does not enter the friction row, which says so."""
    runs = [_layered("a25-m04", 25, 0.4, 20, 0.8), _layered("a25-m02", 25, 0.2, 20, 0.7),
            _layered("a25-m06", 25, 0.6, 20, 0.9)]
    rows = {c.id: c for c in V.chute_claims(runs)}
    inv = rows["chute-inverts"]
    assert len(inv.runs) == 3 and "3 runs" in inv.note
    finals = [float(r["alpha"][-25:].mean()) for r in runs]
    assert min(finals) < inv.value < max(finals)
    fr = rows["chute-friction"]
    assert {r.case for r in fr.runs} == {"a25-m04", "a25-m02"}
    assert fr.value == pytest.approx(finals[0] - finals[1], abs=1e-9)
    assert "outside the study's μ = 0.1–0.5 left out (a25-m06)" in fr.note
    only_out = [runs[0], runs[2]]
    fr2 = {c.id: c for c in V.chute_claims(only_out)}["chute-friction"]
    assert fr2.verdict == V.UNRESOLVED and "inside μ = 0.1–0.5" in fr2.reason


def test_slope_row_is_not_gated_but_final_alpha_is():
    runs = [_layered("a24", 24, 0.4, 80, 0.8, steady=False), _layered("a27", 27, 0.4, 30, 0.8)]
    rows = {c.id: c for c in V.chute_claims(runs)}
    assert rows["chute-slope"].verdict == V.AGREES           # alpha(t) over the whole run
    assert rows["chute-inverts"].verdict == V.UNRESOLVED     # a final state needs steadiness


def test_peclet_is_not_comparable_and_gives_the_depth_independent_form():
    from continuum import exact

    z = np.linspace(0.03, 0.97, 16)
    recs = [{"info": INFO, "zeta": z, "c": exact.s_profile(z, S=6.0, D=1.0, c_mean=0.4),
             "c_err": np.full(16, 0.01), "H": 16.0, "d_mean": 1.4}]
    row = V.peclet_claim(recs)
    assert row.verdict == V.NOT_COMPARABLE and "grows with the bed depth H" in row.reason
    assert row.value == pytest.approx(6.0, rel=1e-3)
    assert f"q d̄/D = {6.0 * 1.4 / 16.0:.3g}" in row.note


def test_continuum_rows_fitted_on_a_run_are_fits_and_predictions_carry_their_band():
    fit_info = V.RunInfo("chute", 1000, 200.0, "t/sqrt(d/g)", True)
    pred_info = V.RunInfo("chute-b", 1000, 200.0, "t/sqrt(d/g)", True)
    rows = V.continuum_claims([
        {"info": fit_info, "rms_c": 0.02, "rms_c_static": 0.1, "fitted_on": ["chute"]},
        {"info": pred_info, "rms_c": 0.04, "rms_c_static": 0.1, "role": "prediction",
         "fitted_on": ["chute"], "band": 0.01, "rms_c_static_err": 0.005}])
    assert rows[0].verdict == V.FIT and "fitted on this run" in rows[0].reason
    # 0.4 +- 0.4 hypot(0.25, 0.05) = 0.102: 0.98 sigma below the bound, so not resolved
    assert rows[1].err == pytest.approx(0.4 * math.hypot(0.01 / 0.04, 0.005 / 0.1), rel=1e-12)
    assert rows[1].verdict == V.UNRESOLVED
    tight = V.continuum_claims([{"info": pred_info, "rms_c": 0.04, "rms_c_static": 0.1,
                                 "band": 0.002, "rms_c_static_err": 0.005}])
    assert tight[0].verdict == V.AGREES                  # 0.4 +- 0.028: 3.5 sigma below
    role = V.continuum_claims([{"info": pred_info, "rms_c": 0.01, "rms_c_static": 0.1,
                                "role": "calibration"}])
    assert role[0].verdict == V.FIT


def test_records_round_trip_through_json():
    import json

    rec = _layered("a25", 25, 0.4, 20, 0.8)
    rec |= {"c_err": None, "nan_value": math.nan, "grid": np.arange(6.0).reshape(2, 3)}
    back = V.record_from_json(json.loads(json.dumps(V.record_to_json(rec))))
    assert back["info"] == rec["info"] and back["c_err"] is None
    assert math.isnan(back["nan_value"]) and back["grid"].shape == (2, 3)
    np.testing.assert_array_equal(back["alpha"], rec["alpha"])
    assert V.chute_claims([back])[0].value == V.chute_claims([rec])[0].value


def test_slope_trend_takes_every_run_not_the_extreme_pair():
    """Three slopes at one friction with rise rates linear in theta (1/80, mid, 1/30 per
    sqrt(d/g)): all three runs enter, and the change across the range is 1/30 - 1/80."""
    r_lo, r_hi = 1 / 80, 1 / 30
    runs = [_layered(f"a{a}", a, 0.4, 1 / r, 0.8)
            for a, r in ((24.0, r_lo), (25.5, 0.5 * (r_lo + r_hi)), (27.0, r_hi))]
    row = {c.id: c for c in V.chute_claims(runs)}["chute-slope"]
    assert len(row.runs) == 3
    assert row.value == pytest.approx(r_hi - r_lo, rel=1e-3) and row.verdict == V.AGREES


def test_continuum_row_reads_the_comparisons_own_ratio_and_baseline():
    """A comparison that gives its ratio against its own baseline (the prediction's starting
    state held) with the error of its ensemble band and replica noise: the row takes those;
    a NaN ratio_err (one member, no band) falls back to the band fields, then to none."""
    info = V.RunInfo("chute-b", 1000, 200.0, "t/sqrt(d/g)", True)
    rec = {"info": info, "rms_c": 0.03, "rms_c_static": 0.2, "baseline_rms": 0.12,
           "ratio": 0.25, "ratio_err": 0.05, "role": "prediction", "fitted_on": ["chute"]}
    (row,) = V.continuum_claims([rec])
    assert (row.value, row.err) == (0.25, 0.05) and row.verdict == V.AGREES   # 5 sigma below
    assert "baseline 0.12" in row.note and "fitted on chute" in row.note
    (row,) = V.continuum_claims([rec | {"ratio_err": math.nan, "rms_c_band": 0.006}])
    assert row.err == pytest.approx(0.25 * 0.006 / 0.03, rel=1e-12)
    (row,) = V.continuum_claims([rec | {"ratio_err": math.nan, "rms_c_band": math.nan}])
    assert row.err == 0.0 and "no prediction band" in row.note


def test_unresolved_rows_name_the_paper_set_up_and_its_cost():
    """A row not resolved at this size says what the paper's own set-up costs (the estimate
    ``segflow presets`` prints); resolved rows and rows of no paper set-up say nothing."""
    from postprocess.validation.campaign import paper_preset, paper_scale
    from segflow.case import derive, load_case
    from segflow.cost import estimate
    from segflow.presets import preset

    pub = V.Published("value", 0.17, 0.03, text="0.17")
    spec = V.Spec("bj-kappa", V.bancroft_johnson_2021.SOURCE, "kappa", "kappa", pub)
    low = V.core.row(spec, 0.10, 0.2, [])          # error wider than the band: unresolved
    ok = V.core.row(spec, 0.17, 0.01, [])
    peclet = V.core.row(V.Spec("gray-peclet", "Gray 2018", "Pe", "Pe", pub), 1.0, 5.0, [])
    paper_scale([low, ok, peclet])
    case = load_case(preset("shear-bancroft-johnson-2021"))
    hours = estimate(case, derive(case)).core_hours
    assert low.verdict == V.UNRESOLVED and ok.verdict == V.AGREES
    assert low.needs == (f"needs paper scale: preset shear-bancroft-johnson-2021, "
                         f"~{hours:.2g} core-hours a run on one rank (config/paper.yaml)")
    assert ok.needs == "" and peclet.needs == ""
    assert paper_preset("continuum-annular") == "annular-coupled-ngf"
    assert paper_preset("chute2d-mu_s") == "chute2d-large-grains-friction"
    assert paper_preset("chute-inverts") == "chute-dem-segregation"


def test_ngf_flow_row_gates_the_coupled_model_row():
    """A chute comparison with the NGF velocity check and the coupled model's errors: on a
    calibration run both rows are fits; on a judged run a velocity error of 0.04 ± 0.01
    (below segflow's 0.1 by 6 sigma) agrees and the coupled row is judged (ratio 0.3 ± 0.05:
    agrees); a velocity error of 0.45 (the uncalibrated flow's size) disagrees and the
    coupled row says "flow not matched" and is no agreement, however good its ratio. The
    flux-law row is named for the flow it was given."""
    fit_info = V.RunInfo("chute", 1000, 200.0, "t/sqrt(d/g)", True)
    pred_info = V.RunInfo("chute-b", 1000, 200.0, "t/sqrt(d/g)", True)
    coupled = {"rms_c": 0.03, "ratio": 0.3, "ratio_err": 0.05, "baseline_rms": 0.1}
    base = {"rms_c": 0.04, "rms_c_static": 0.1, "band": 0.002, "rms_c_static_err": 0.005,
            "flow_model": "calibration chutes", "velocity_err_steady": 0.04,
            "velocity_err_steady_err": 0.01, "velocity_inside_band": 0.9, "slip_d": 1.5,
            "coupled_ngf": coupled}
    fit = V.continuum_claims([base | {"info": fit_info, "role": "calibration"}])
    assert [r.id for r in fit] == ["continuum-chute", "ngf-flow-chute", "coupled-ngf-chute"]
    assert [r.verdict for r in fit] == [V.FIT, V.FIT, V.FIT]
    assert "1D flux law on the calibration chutes' DEM flow" in fit[0].claim
    good = V.continuum_claims([base | {"info": pred_info, "role": "prediction"}])
    assert [r.verdict for r in good] == [V.AGREES, V.AGREES, V.AGREES]
    assert good[1].value == 0.04 and "base slip 1.5" in good[1].note
    assert good[2].value == pytest.approx(0.3) and good[2].err == pytest.approx(0.05)
    bad = V.continuum_claims([base | {"info": pred_info, "role": "prediction",
                                      "velocity_err_steady": 0.45}])
    assert bad[1].verdict == V.DISAGREES
    assert bad[2].verdict == V.UNRESOLVED and "flow not matched: velocity error 0.45" in \
        bad[2].reason
    # a comparison without the velocity check (an annular cell) has the flux-law row only
    assert len(V.continuum_claims([{"info": pred_info, "rms_c": 0.03,
                                    "rms_c_static": 0.12}])) == 1


def test_flow_of_other_grains_is_not_comparable():
    """A judged chute whose contact law is not that of the grains the μ(I) was calibrated on
    (friction 0.2 against 0.4): its NGF flow and coupled rows are "not comparable", naming both
    materials, however small the velocity error; the flux-law row keeps its verdict. The same
    grains, or a record without materials, are judged as before."""
    info = V.RunInfo("chute-f02", 1000, 200.0, "t/sqrt(d/g)", True)
    rec = {"info": info, "role": "prediction", "rms_c": 0.03, "rms_c_static": 0.1,
           "ratio": 0.3, "ratio_err": 0.05, "flow_model": "calibration chutes",
           "velocity_err_steady": 0.25, "velocity_err_steady_err": 0.01, "slip_d": 1.5,
           "coupled_ngf": {"rms_c": 0.03, "ratio": 0.3, "ratio_err": 0.05,
                           "baseline_rms": 0.1},
           "material": ["hertz", 0.2, 0.4], "calibration_material": [["hertz", 0.4, 0.4]]}
    rows = V.continuum_claims([rec])
    assert [r.verdict for r in rows] == [V.AGREES, V.NOT_COMPARABLE, V.NOT_COMPARABLE]
    assert "('hertz', 0.4, 0.4)" in rows[1].reason and "('hertz', 0.2, 0.4)" in rows[1].reason
    same = V.continuum_claims([rec | {"material": ["hertz", 0.4, 0.4]}])
    assert [r.verdict for r in same] == [V.AGREES, V.DISAGREES, V.UNRESOLVED]
    bare = {k: v for k, v in rec.items() if k not in ("material", "calibration_material")}
    assert [r.verdict for r in V.continuum_claims([bare])][1] == V.DISAGREES


def test_onset_row_reads_alpha_in_seconds_and_judges_only_the_study_size():
    """α(t) = 0 until 18.5 s, then 0.02 per second: it reaches 0.05 at 21.0 s, exactly (linear
    between samples 1 s apart; error 1/√12 s). On the study's 40 × 40 d_s, 21 d_s deep bed
    that is judged against 18–20 s (disagrees: 21 − 20 > 2 × 0.29); a 16 d_s bed is not
    resolved and says why; a run that never reaches 0.05 has no onset."""
    t_s = np.arange(0.0, 40.0, 1.0)
    alpha = np.clip(0.02 * (t_s - 18.5), 0.0, None)
    unit = 0.0226                                              # sqrt(d/g) in seconds
    run = {"info": V.RunInfo("c", 22634, 40 / unit, "t/sqrt(d/g)", True), "friction": 0.4,
           "initial": "layered", "t": t_s / unit, "alpha": alpha, "time_unit_s": unit,
           "depth_d": 21.0, "width_d": 40.0}
    row = V.chute_dem_3d.onset_claim([run])
    assert row.value == pytest.approx(21.0, abs=1e-9)
    assert row.err == pytest.approx(1 / math.sqrt(12), rel=1e-9)
    assert row.verdict == V.DISAGREES
    early = dict(run, alpha=np.clip(0.02 * (t_s - 16.0), 0.0, None))   # 0.05 at 18.5 s
    assert V.chute_dem_3d.onset_claim([early]).verdict == V.AGREES
    small = V.chute_dem_3d.onset_claim([dict(run, depth_d=16.0, width_d=8.0)])
    assert small.verdict == V.UNRESOLVED and "16 d_s deep, 8 d_s wide" in small.reason
    flat = V.chute_dem_3d.onset_claim([dict(run, alpha=np.zeros_like(t_s))])
    assert flat.verdict == V.UNRESOLVED and "never reaches" in flat.reason
