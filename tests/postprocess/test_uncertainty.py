"""Error estimators on seeded synthetic data with known answers (postprocess.uncertainty)."""

from __future__ import annotations

import numpy as np
import pytest
from pp_synth import ar1

from postprocess import uncertainty as u


@pytest.mark.parametrize("phi", [0.0, 0.5, 0.9])
def test_tau_int_recovers_ar1_time(phi):
    rng = np.random.default_rng(7)
    exact = (1 + phi) / (1 - phi)
    n = 4000
    taus = np.array([u.integrated_autocorr_time(ar1(rng, phi, n)) for _ in range(40)])
    # median within 8 %; the scatter of single estimates as Sokal's variance
    # var(tau)/tau^2 ~ 2 (2M + 1) / N with the window M ~ 5 tau (within a factor 1.5)
    assert np.median(taus) == pytest.approx(exact, rel=0.08)
    rms = np.sqrt(np.mean((taus / exact - 1) ** 2))
    assert rms < 1.5 * np.sqrt(2 * (10 * exact + 1) / n)
    assert np.mean(np.abs(taus / exact - 1) < 0.2) >= (0.9 if phi < 0.9 else 0.5)


@pytest.mark.parametrize("phi", [0.0, 0.5, 0.9])
def test_block_error_covers_true_mean_at_nominal_rate(phi):
    """400 seeded AR(1) series of 4000 samples: |mean - mu| < err in 68 % +- 8 % of them."""
    rng = np.random.default_rng(11 + int(10 * phi))
    hits, ratio = [], []
    for _ in range(400):
        x = ar1(rng, phi, 4000)
        b = u.block_average(x)
        hits.append(abs(b.mean - 1.0) < b.err)
        ratio.append(b.block_len / b.tau)
    assert 0.60 <= np.mean(hits) <= 0.76, np.mean(hits)
    # the block length follows the measured correlation time (4 tau, rounded up)
    assert np.median(ratio) == pytest.approx(4.0, rel=0.3)


def test_naive_error_is_too_small_for_correlated_data():
    """The independent-sample error of a tau = 19 series covers the mean far below 68 %."""
    rng = np.random.default_rng(3)
    hits = []
    for _ in range(200):
        x = ar1(rng, 0.9, 4000)
        hits.append(abs(x.mean() - 1.0) < x.std(ddof=1) / np.sqrt(x.size))
    assert np.mean(hits) < 0.3


def test_mean_error_coverage_and_explicit_block_len():
    rng = np.random.default_rng(5)
    hits = [abs(m - 1.0) < e for m, e, _ in (u.mean_error(ar1(rng, 0.8, 3000))
                                              for _ in range(300))]
    assert 0.60 <= np.mean(hits) <= 0.76
    b = u.block_average(np.arange(8.0), block_len=2)
    assert (b.n_blocks, b.mean) == (4, 3.5)
    assert b.err == pytest.approx(np.std([0.5, 2.5, 4.5, 6.5], ddof=1) / 2)
    with pytest.raises(ValueError, match="block_len=5 leaves 1 blocks"):
        u.block_average(np.arange(8.0), block_len=5)


@pytest.mark.parametrize("method", ["moving", "stationary"])
def test_block_bootstrap_of_the_mean_matches_coverage(method):
    rng = np.random.default_rng(17)
    hits = []
    for _ in range(100):
        x = ar1(rng, 0.7, 1000)
        est, err, _ = u.block_bootstrap(x, np.mean, n_boot=100, method=method, rng=rng)
        hits.append(abs(est - 1.0) < err)
    # 100 series: binomial sd of the rate 0.047; block bootstraps run a few % low
    assert 0.55 <= np.mean(hits) <= 0.80, np.mean(hits)


def test_combine_runs_birge_ratio():
    rng = np.random.default_rng(23)
    # consistent runs: chi2/dof ~ 1 on average, no inflation beyond noise
    birges = []
    for _ in range(200):
        err = rng.uniform(0.5, 2.0, 6)
        c = u.combine_runs(0.17 + err * rng.normal(size=6) * 0.01, err * 0.01)
        birges.append(c.birge)
    assert np.mean(np.square(birges)) == pytest.approx(1.0, abs=0.12)
    # the case: one tight run dominates, the others scatter beyond their errors
    vals = np.array([0.140, 0.131, 0.150, 0.128, 0.146, 0.135])
    errs = np.array([0.0005, 0.004, 0.004, 0.004, 0.004, 0.004])
    c = u.combine_runs(vals, errs)
    assert c.max_weight > 0.9
    assert c.birge > 2 and c.inflated
    assert c.err == pytest.approx(c.err_stat * c.birge)
    assert c.err > 2 * c.err_stat and c.p_value < 1e-3
    assert c.chi2 == pytest.approx(np.sum((vals - c.mean) ** 2 / errs**2))
    one = u.combine_runs([0.2], [0.01])
    assert (one.err, one.dof) == (0.01, 0) and np.isnan(one.birge)
    with pytest.raises(ValueError, match=r"run 1 has value=0\.2, error=0\.0"):
        u.combine_runs([0.1, 0.2], [0.01, 0.0])


def _line(x, a, b):
    return a + b * x


def test_fit_errors_account_for_correlated_residuals():
    """A straight line through AR(1) noise (tau = 9): inflated errors cover the truth."""
    rng = np.random.default_rng(29)
    x = np.linspace(0, 1, 2000)
    hit_tau, hit_naive, hit_boot, taus = [], [], [], []
    for k in range(150):
        y = 0.3 + 0.5 * x + 0.02 * ar1(rng, 0.8, x.size, mu=0.0)
        fit = u.fit_correlated(_line, x, y, p0=[0, 1], names=["a", "b"])
        naive = np.polyfit(x, y, 1, cov=True)[1]
        hit_tau.append(abs(fit["b"][0] - 0.5) < fit["b"][1])
        hit_naive.append(abs(fit["b"][0] - 0.5) < np.sqrt(naive[0, 0]))
        taus.append(fit.tau)
        if k < 25:
            bt = u.fit_correlated(_line, x, y, p0=[0, 1], method="bootstrap", n_boot=60,
                                  rng=rng)
            hit_boot.append(abs(bt.params[1] - 0.5) < bt.err[1])
    assert np.median(taus) == pytest.approx(9.0, rel=0.2)
    assert 0.60 <= np.mean(hit_tau) <= 0.76, np.mean(hit_tau)
    assert np.mean(hit_naive) < 0.40
    # 25 bootstrapped fits (binomial sd 0.09); resampling a trend in blocks runs ~10 % low
    assert 0.40 <= np.mean(hit_boot) <= 0.90, np.mean(hit_boot)
    assert fit.n_eff == pytest.approx(fit.n_points / fit.tau)
    with pytest.raises(ValueError, match="2 finite points for 2 parameters"):
        u.fit_correlated(_line, [0, 1, np.nan], [0, 1, 2], p0=[0, 1])


@pytest.mark.parametrize("weights", ["none", "absolute", "relative"])
def test_closed_form_linear_fit_is_the_iterative_fit(weights):
    """``linear=True`` (closed-form least squares, used by the steady-state test) gives the
    optimum and covariance of the iterative fit, for a line and a quadratic, with no weights,
    absolute errors and relative weights; correlated residuals inflate both the same way."""
    rng = np.random.default_rng(5)
    x = np.linspace(-1.0, 3.0, 400)
    sigma = None if weights == "none" else rng.uniform(0.01, 0.05, x.size)
    absolute = weights != "relative"
    for model, p0 in ((_line, [0.0, 1.0]),
                      (lambda x, a, b, c: a + b * x + c * x**2, [0.0, 0.0, 0.0])):
        y = 0.3 + 0.5 * x - 0.1 * x**2 + 0.03 * ar1(rng, 0.7, x.size, mu=0.0)
        it = u.fit_correlated(model, x, y, p0=p0, sigma=sigma, absolute_sigma=absolute)
        cf = u.fit_correlated(model, x, y, p0=p0, sigma=sigma, absolute_sigma=absolute,
                              linear=True)
        np.testing.assert_allclose(cf.params, it.params, rtol=1e-7, atol=1e-9)
        np.testing.assert_allclose(cf.cov, it.cov, rtol=1e-6, atol=1e-14)
        assert cf.tau == pytest.approx(it.tau, rel=1e-6) and cf.tau > 1.5


@pytest.mark.parametrize(("value", "err", "text"), [
    (0.1401, 0.0047, "0.140 ± 0.005"),
    (0.1401, 0.002328, "0.1401 ± 0.0023"),
    (0.17, 0.03, "0.170 ± 0.030"),
    (0.341, 0.0123, "0.341 ± 0.012"),
    (12.345, 0.98, "12.3 ± 1.0"),
    (1234.5, 56.0, "1230 ± 60"),
    (1.234e-5, 5.6e-7, "(1.23 ± 0.06)e-05"),
    (-19.2, 18.1, "-19 ± 18"),
    (0.37, float("nan"), "0.37 (fixed)"),
    (0.37, None, "0.37 (fixed)"),
    (0.58, 0.0, "0.58 (fixed)"),
])
def test_format_value_to_significant_digits(value, err, text):
    assert u.format_value(value, err) == text


def test_format_value_units_and_round_to_error():
    assert u.format_value(0.0275, 0.004, "1") == "0.028 ± 0.004 1"
    assert u.round_to_error(0.1401, 0.002328) == (0.1401, 0.0023, 4)
    assert u.round_to_error(3.14159, 0.0996) == (3.14, 0.10, 2)
    with pytest.raises(ValueError, match="err=-1"):
        u.round_to_error(1.0, -1)
