"""Steady-state detector on seeded synthetic series with known answers (postprocess.steady)."""

from __future__ import annotations

import numpy as np
import pytest
from pp_synth import ar1

from postprocess.steady import detect_steady, mser_truncation, read_thermo, steady_window

N = 2000
T = np.arange(N) * 0.1                     # 200 time units, dt = 0.1
SIGMA = 1.0 / np.sqrt(1 - 0.8**2)          # sd of the AR(1, phi = 0.8) noise; tau_int = 9


def test_stationary_ar1_is_steady_with_honest_mean():
    rng = np.random.default_rng(101)
    res = [detect_steady(T, ar1(rng, 0.8, N, mu=3.0), observable="ke") for _ in range(100)]
    verdicts = [r.verdict for r in res]
    assert verdicts.count("steady") >= 97          # n_sigma = 3: false alarms ~ 1 %
    hits = np.mean([abs(r.mean - 3.0) < r.mean_err for r in res])
    assert 0.55 <= hits <= 0.80                    # 100 series: binomial sd 0.047
    r = res[0]
    assert r.steady and r.t_start <= 0.5 * T[-1]
    assert r.tau == pytest.approx(9.0, rel=0.35)
    assert r.n_independent == pytest.approx(r.n_window / r.tau)
    d = r.to_dict()
    assert d["steady"] is True and d["observable"] == "ke" and "MSER-5" in d["criterion"]


def test_linear_drift_is_not_steady():
    """A drift of 0.02 per time (2.4 noise sd over the run) is resolved in >= 95 % of runs."""
    rng = np.random.default_rng(103)
    res = [detect_steady(T, ar1(rng, 0.8, N) + 0.02 * T) for _ in range(100)]
    verdicts = [r.verdict for r in res]
    assert verdicts.count("steady") <= 5
    assert verdicts.count("accelerating") <= 5      # a straight drift does not accelerate
    slopes = np.array([r.slope for r in res])
    assert np.median(slopes) == pytest.approx(0.02, rel=0.15)
    # a drift within a relative tolerance of the mean passes when asked to
    r = detect_steady(T, 100 + ar1(rng, 0.8, N) + 0.02 * T, rel_tol=0.05)
    assert r.steady and "drift <= 0.05 |mean|" in r.criterion


def test_relaxation_start_found_near_the_decay_time():
    """y = A exp(-t/tau_r) + noise: the transient falls to the noise level at
    t* = tau_r ln(A/sigma) = 17.9; MSER's start lies within one tau_r of it in 90 % of runs."""
    rng = np.random.default_rng(107)
    tau_r, amp = 10.0, 10.0
    t_star = tau_r * np.log(amp / SIGMA)
    res = [detect_steady(T, amp * np.exp(-T / tau_r) + ar1(rng, 0.8, N)) for _ in range(100)]
    starts = np.array([r.t_start for r in res])
    assert np.median(starts) == pytest.approx(t_star, abs=0.3 * tau_r)
    assert np.mean(np.abs(starts - t_star) < tau_r) >= 0.9
    assert sum(r.steady for r in res) >= 90
    # MSER trades bias for variance: the tail of the transient left in the window biases the
    # mean by up to ~1 error here (A tau_r e^{-t*/tau_r} / window = 0.09 against err 0.12),
    # so 2-error coverage is ~87 % instead of 95 %, 3-error coverage stays >= 95 %
    z = np.array([abs(r.mean - 1.0) / r.mean_err for r in res if r.steady])
    assert np.mean(z < 2) >= 0.8 and np.mean(z < 3) >= 0.95


@pytest.mark.parametrize("growth", ["exponential", "quadratic"])
def test_unbounded_growth_is_accelerating(growth):
    rng = np.random.default_rng(109)
    trend = np.exp(T / 50) if growth == "exponential" else 0.05 * T**2
    res = [detect_steady(T, ar1(rng, 0.8, N) + trend) for _ in range(30)]
    assert all(r.verdict == "accelerating" for r in res)
    assert all(r.slope > 0 and not r.steady for r in res)
    assert "accelerating" in res[0].criterion


def test_a_collapse_is_not_acceleration():
    """A kinetic energy that decays ever faster (a flow arresting) is 'not steady', never
    'accelerating': growth without bound needs a rising observable."""
    rng = np.random.default_rng(110)
    res = [detect_steady(T, ar1(rng, 0.8, N) - np.exp(T / 50)) for _ in range(30)]
    assert all(r.verdict == "not steady" for r in res)
    assert all(r.slope < 0 for r in res)


def test_short_window_is_not_steady_and_noise_free_limits():
    # 40 samples of strongly correlated noise span < 10 correlation times
    rng = np.random.default_rng(113)
    r = detect_steady(np.arange(40.0), ar1(rng, 0.98, 40))
    assert not r.steady and "too short" in r.criterion
    assert detect_steady(T, np.full(N, 5.0)).steady
    assert detect_steady(T, np.exp(-T / 30)).verdict == "not steady"


def test_mser_on_a_step():
    y = np.r_[np.full(100, 10.0), np.zeros(400)] + np.random.default_rng(1).normal(0, 0.1, 500)
    assert mser_truncation(y) == 100


def test_bad_input_is_refused():
    with pytest.raises(ValueError, match="t has 3 samples but the series 4"):
        detect_steady([0, 1, 2], [0, 1, 2, 3])
    with pytest.raises(ValueError, match="need at least 25"):
        detect_steady(np.arange(10.0), np.arange(10.0))
    y = np.ones(30)
    y[7] = np.nan
    with pytest.raises(ValueError, match=r"1 non-finite samples \(first at index 7"):
        detect_steady(np.arange(30.0), y)
    with pytest.raises(ValueError, match="t must increase"):
        detect_steady(np.r_[np.arange(29.0), 3.0], np.ones(30))


def test_read_thermo_picks_the_production_stage_and_the_last_row_of_a_resumed_step(tmp_path):
    (tmp_path / "thermo.tsv").write_text(
        "step\ttime\tatoms\tke\n0\t0.0\t10\t0.0\n50\t0.5\t10\t9.0\n"       # pouring
        "0\t0.0\t10\t1.0\n100\t0.1\t10\t2.0\n"                                # production
        "100\t0.1\t10\t2.5\n200\t0.2\t10\t3.0\n")                             # resumed
    t, ke = read_thermo(tmp_path)
    assert t.tolist() == [0.0, 0.1, 0.2] and ke.tolist() == [1.0, 2.5, 3.0]
    t0, ke0 = read_thermo(tmp_path, stage=0)
    assert t0.tolist() == [0.0, 0.5] and ke0.tolist() == [0.0, 9.0]
    with pytest.raises(KeyError, match="column 'flow' not in the header"):
        read_thermo(tmp_path, "flow")
    with pytest.raises(ValueError, match="stage 2 requested, the table has 2"):
        read_thermo(tmp_path, stage=2)


def test_steady_window_flags_a_short_run_instead_of_refusing_it():
    rng = np.random.default_rng(127)
    y = ar1(rng, 0.0, 16, mu=2.0)
    r = steady_window(np.arange(16.0), y, observable="shear_stress")
    assert r.verdict == "not steady" and "too few to test" in r.criterion
    assert (r.t_start, r.n_window) == (0.0, 16)
    assert r.mean == pytest.approx(y.mean()) and r.mean_err > 0
    long = steady_window(T, ar1(rng, 0.8, N))
    assert long.steady
