"""The continuum-against-DEM errors of :mod:`continuum.compare`, on profiles with known answers."""

import numpy as np
import pytest

from continuum.compare import (
    centre_of_mass,
    concentration_errors,
    velocity_error_annular,
    velocity_error_profile,
)

Z = (np.arange(10) + 0.5) / 10


def _profiles(nt=5):
    """A bed that segregates linearly in time: c(z, t) = 0.5 + s(t) (z - 0.5), s = t."""
    t = np.linspace(0.0, 1.0, nt)
    c = 0.5 + t[:, None] * (Z[None, :] - 0.5)
    phi = np.full_like(c, 0.6)
    return t, c, phi


def test_perfect_model_has_zero_error_and_baseline_the_exact_drift():
    t, c, phi = _profiles()
    e = concentration_errors(c, c, phi)
    assert e.rms_c == 0.0
    # baseline c(z,0) = 0.5: error at time t is t * rms(z - 0.5) over the later samples
    rms_z = np.sqrt(np.mean((Z - 0.5) ** 2))
    expected = rms_z * np.sqrt(np.mean(t[1:] ** 2))
    assert e.rms_c_static == pytest.approx(expected, rel=1e-12)
    assert e.n_compared == 4 * 10
    assert e.baseline_ratio == 0.0


def test_uniform_offset_gives_that_offset_and_ratio():
    _t, c, phi = _profiles()
    e = concentration_errors(c + 0.03, c, phi)
    assert e.rms_c == pytest.approx(0.03, rel=1e-12)
    assert e.baseline_ratio == pytest.approx(0.03 / e.rms_c_static, rel=1e-12)


def test_empty_bins_are_not_compared_and_the_initial_sample_is_skipped():
    _t, c, phi = _profiles()
    c_dem = c.copy()
    c_dem[:, -3:] = np.nan          # above the free surface: no grains
    phi = phi.copy()
    phi[:, -3:] = 0.0
    model = c.copy()
    model[:, -3:] = 1.0             # whatever the model says there does not count
    model[0] += 0.5                 # nor at the shared initial time
    e = concentration_errors(model, c_dem, phi)
    assert e.rms_c == 0.0
    assert e.n_compared == 4 * 7


def test_baseline_fills_initially_empty_bins_as_the_continuum_start_does():
    # the bed dilates: bin 7 is empty at t = 0 and filled later; the baseline's initial
    # profile is linearly extended there (constant beyond the last finite bin)
    _t, c, phi = _profiles(3)
    c_dem = c.copy()
    c_dem[0, 7:] = np.nan
    e = concentration_errors(c, c_dem, phi)
    base0 = np.full(10, 0.5)
    diff = base0[None, :] - c[1:]
    assert e.rms_c_static == pytest.approx(np.sqrt(np.mean(diff ** 2)), rel=1e-12)


def test_bad_shapes_and_samples_are_refused():
    _t, c, phi = _profiles()
    with pytest.raises(ValueError, match="shapes differ"):
        concentration_errors(c[:, :5], c, phi)
    with pytest.raises(ValueError, match="at least two samples"):
        concentration_errors(c[:1], c[:1], phi[:1])
    with pytest.raises(ValueError, match="not finite"):
        concentration_errors(np.full_like(c, np.nan), c, phi)
    with pytest.raises(ValueError, match="holds grains"):
        concentration_errors(c, c, np.zeros_like(phi))


def test_centre_of_mass_profile_and_field():
    t, c, phi = _profiles()
    com = centre_of_mass(Z, c, phi)
    # sum((0.5 + s (z-0.5)) z) / sum(0.5 + s (z-0.5)) with sum(z - 0.5) = 0
    expected = 0.5 + t * np.mean((Z - 0.5) * Z) / 0.5
    assert com == pytest.approx(expected, rel=1e-12)
    # an (r, z) field with the same profile in every ring has the same centre of mass
    field = np.repeat(c[:, None, :], 4, axis=1)
    assert centre_of_mass(Z, field, np.ones_like(field)) == pytest.approx(expected, rel=1e-12)


def test_velocity_errors():
    v = np.linspace(0.0, 2.0, 10)
    assert velocity_error_profile(v * 1.1, v) == pytest.approx(
        0.1 * np.sqrt(np.mean(v ** 2)) / 2.0, rel=1e-12)
    assert np.isnan(velocity_error_profile(np.full(10, np.nan), v))
    r = np.array([1.0, 2.0])
    om_dem = np.array([[1.0, 1.0], [0.5, 0.5]])
    phi = np.array([[0.6, 0.1], [0.6, 0.6]])   # bin (0, 1) is outside the bed
    om_model = om_dem + 0.1
    err = velocity_error_annular(r, om_model, om_dem, phi, wall_speed=2.0)
    assert err == pytest.approx(np.sqrt((0.1 ** 2 + 0.2 ** 2 + 0.2 ** 2) / 3) / 2.0, rel=1e-12)
