"""Kernels: normalisation and the exact antiderivatives behind bin and branch integrals."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import quad

from postprocess.kernels import Kernel


@pytest.mark.parametrize("name", ["gaussian", "lucy"])
def test_kernel_normalised_with_cutoff_3w(name):
    k = Kernel(name, 0.7)
    assert k.cutoff == pytest.approx(2.1, rel=1e-15)
    total, _ = quad(k.pdf, -k.cutoff, k.cutoff, points=[0.0], epsabs=1e-13, epsrel=1e-13)
    assert total == pytest.approx(1.0, abs=1e-12)
    assert k.pdf(np.array([k.cutoff * 1.0001]))[0] == 0.0


@pytest.mark.parametrize("name", ["gaussian", "lucy"])
def test_cdf_and_second_antiderivative_consistent(name):
    k = Kernel(name, 0.7)
    x = np.linspace(-3, 3, 61)
    # F is the integral of psi, G the integral of F (to 1e-10 by adaptive quadrature)
    f_quad = np.array([quad(k.pdf, -k.cutoff, xi, epsabs=1e-13)[0] for xi in x])
    np.testing.assert_allclose(k.cdf(x), f_quad, atol=1e-10)
    g_quad = np.array([quad(lambda t: float(k.cdf(np.array([t]))[0]), -k.cutoff, xi,
                            epsabs=1e-12, limit=200)[0] for xi in x])
    np.testing.assert_allclose(k.cdf2(x), g_quad, atol=1e-9)


@pytest.mark.parametrize("name", ["gaussian", "lucy"])
def test_segment_cdf_is_the_line_average(name, rng):
    k = Kernel(name, 0.5)
    x = rng.uniform(-2, 2, 20)
    a = rng.uniform(-1, 1, 20)
    a[:3] = [0.0, 1e-9, -1e-8]          # (near) horizontal branches use the midpoint limit
    exact = np.array([quad(lambda s, xi=xi, ai=ai: float(k.cdf(np.array([xi + s * ai]))[0]),
                           0, 1, epsabs=1e-13)[0] for xi, ai in zip(x, a, strict=True)])
    np.testing.assert_allclose(k.segment_cdf(x, a), exact, atol=1e-10)


def test_bad_kernel_parameters():
    with pytest.raises(ValueError, match="kernel='box'"):
        Kernel("box", 1.0)
    with pytest.raises(ValueError, match="width"):
        Kernel("gaussian", -1.0)
