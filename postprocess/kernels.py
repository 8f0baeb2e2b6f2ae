"""One-dimensional coarse-graining kernels and their first two antiderivatives.

A kernel ``psi(x)`` with compact support ``|x| <= c`` and unit integral is given through

* ``cdf(x)  = F(x) = int_{-inf}^x psi``  (0 below ``-c``, 1 above ``c``);
* ``cdf2(x) = G(x) = int_{-inf}^x F``     (0 below ``-c``, ``x`` above ``c``).

Bin-integrated weights (the mass fraction of a point ``z`` inside ``[e0, e1]``) are
``F(e1 - z) - F(e0 - z)``; for a segment ``z - s a`` (``s`` in 0..1, the branch line integral of
Goldhirsch 2010 / Weinhart et al. 2012) they are exactly

.. math::  \\int_0^1 [F(e_1 - z + s a) - F(e_0 - z + s a)] ds
           = \\frac{G(e_1 - z + a) - G(e_1 - z) - G(e_0 - z + a) + G(e_0 - z)}{a}.

Weights therefore sum to one over any grid that covers the support: mass (and the
integral of the contact stress) is conserved to round-off. A grid bounded by a wall does not
cover it; there :func:`postprocess.coarse.band_dense` folds the part beyond the wall back
(mirror kernel), which restores the sum.

Kernels (width ``w``):

* ``gaussian``: :math:`\\psi = e^{-x^2/2w^2} / (\\sqrt{2\\pi} w\\,\\mathrm{erf}(3/\\sqrt2))`,
  cut off at ``c = 3w`` and renormalised (Weinhart, Thornton, Luding & Bokhove 2012);
* ``lucy``: :math:`\\psi = \\frac{5}{4c}(1 + 3|u|)(1 - |u|)^3`, ``u = x/c``, with cut-off
  ``c = 3w`` (same support as the Gaussian; standard deviation ``0.926 w``)
  (Lucy 1977; used by Weinhart et al. 2013).
"""

from __future__ import annotations

import math

import numpy as np
from scipy.special import erf

__all__ = ["Kernel", "make_kernel"]

KERNELS = ("gaussian", "lucy")


class Kernel:
    """A 1D kernel of width ``w`` (see the module docstring)."""

    def __init__(self, name: str, width: float) -> None:
        if name not in KERNELS:
            raise ValueError(f"kernel={name!r}; allowed {KERNELS}")
        if not (np.isfinite(width) and width > 0):
            raise ValueError(f"kernel width={width!r}; must be a positive length")
        self.name = name
        self.width = float(width)
        self.cutoff = 3.0 * self.width
        if name == "gaussian":
            self._s = math.sqrt(2.0) * self.width
            self._a = math.erf(self.cutoff / self._s)
            self._ec = math.exp(-((self.cutoff / self._s) ** 2))

    def __repr__(self) -> str:
        return f"Kernel({self.name!r}, width={self.width:g})"

    def pdf(self, x: np.ndarray) -> np.ndarray:
        x = np.asarray(x, dtype=float)
        inside = np.abs(x) < self.cutoff
        if self.name == "gaussian":
            val = np.exp(-0.5 * (x / self.width) ** 2) / (math.sqrt(2 * math.pi) * self.width
                                                          * self._a)
        else:
            u = np.abs(x) / self.cutoff
            val = 1.25 / self.cutoff * (1 + 3 * u) * (1 - u) ** 3
        return np.where(inside, val, 0.0)

    def cdf(self, x: np.ndarray) -> np.ndarray:
        x = np.clip(np.asarray(x, dtype=float), -self.cutoff, self.cutoff)
        if self.name == "gaussian":
            return 0.5 * (1.0 + erf(x / self._s) / self._a)
        u = np.abs(x) / self.cutoff
        odd = 1.25 * (u - 2 * u**3 + 2 * u**4 - 0.6 * u**5)
        return 0.5 + np.sign(x) * odd

    def cdf2(self, x: np.ndarray) -> np.ndarray:
        """``G(x)`` from its closed form (``erf`` for the Gaussian)."""
        x = np.asarray(x, dtype=float)
        c = self.cutoff
        xc = np.clip(x, -c, c)
        if self.name == "gaussian":
            s = self._s
            t = xc * (1.0 / s)
            inner = xc * erf(t)
            inner += (s / math.sqrt(math.pi)) * (np.exp(-(t * t)) - self._ec)
            g = 0.5 * xc + (0.5 / self._a) * inner
        else:
            u = np.abs(xc) / c
            h = u**2 / 2 - u**4 / 2 + 0.4 * u**5 - u**6 / 10
            g = 0.5 * (xc + c) + 1.25 * c * (h - 0.3)
        # beyond the support G grows like x (F = 1) and vanishes below it: g(c) = c, g(-c) = 0
        g += np.maximum(x - xc, 0.0)
        return g

    def segment_cdf(self, x: np.ndarray, a: np.ndarray) -> np.ndarray:
        """``int_0^1 F(x + s a) ds`` elementwise (``a`` broadcasts against ``x``).

        Uses ``(G(x+a) - G(x)) / a``; for ``|a| < 1e-6 w`` the midpoint value ``F(x + a/2)``
        (error below ``1e-12``).
        """
        x = np.asarray(x, dtype=float)
        a = np.broadcast_to(np.asarray(a, dtype=float), x.shape)
        small = np.abs(a) < 1e-6 * self.width
        safe = np.where(small, 1.0, a)
        val = (self.cdf2(x + a) - self.cdf2(x)) / safe
        if np.any(small):
            val = np.where(small, self.cdf(x + 0.5 * a), val)
        return val


def make_kernel(kernel: str | Kernel, width: float | None) -> Kernel:
    if isinstance(kernel, Kernel):
        return kernel
    if width is None:
        raise ValueError("kernel width is required")
    return Kernel(str(kernel).lower(), float(width))
