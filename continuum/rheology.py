"""Nonlocal granular fluidity (NGF) constitutive functions.

Kamrin & Koval (PRL 2012), Henann & Kamrin (PNAS 2013), in the form of the poster
"A three-dimensional continuum model for coupled size segregation and flow in bidisperse
granular mixtures", with :math:`\\mu_2`:

.. math::

    g = g_{\\rm loc}(\\mu,P) + \\xi(\\mu)^2\\nabla^2 g,\\qquad \\dot\\gamma = g\\mu,

    g_{\\rm loc} = I_0\\sqrt{\\frac{P}{\\rho_s\\bar d^2}}\\,\\frac{\\mu-\\mu_s}{\\mu(\\mu_2-\\mu)}
        \\ (\\mu>\\mu_s),\\ 0\\ \\text{otherwise},
    \\qquad \\xi = A\\bar d\\sqrt{\\frac{\\mu_2-\\mu}{(\\mu_2-\\mu_s)|\\mu-\\mu_s|}}.

The solvers use the equivalent regular form (multiply by :math:`1/\\xi^2`)

.. math:: A^2\\bar d^2\\nabla^2 g - K(\\mu)\\,(g - g_{\\rm loc}) = 0,\\qquad
          K(\\mu) = \\frac{(\\mu_2-\\mu_s)|\\mu-\\mu_s|}{\\mu_2-\\mu},

(``form="linear"``), or the *dynamic* form (Henann & Kamrin, IJP 2014; Kamrin & Henann, Soft
Matter 2015, generalised here to :math:`\\mu_2`), which admits the static solution :math:`g=0`
and so a flow threshold:

.. math:: t_0\\,\\partial_t g = A^2\\bar d^2\\nabla^2 g
          + \\frac{\\mu_2-\\mu_s}{\\mu_2-\\mu}\\Big[(\\mu-\\mu_s)g
          - \\frac{\\mu(\\mu_2-\\mu)}{I_0}\\sqrt{\\frac{\\rho_s\\bar d^2}{P}}\\,g^2\\Big],\\qquad
          t_0 = \\bar d\\sqrt{\\rho_s/P}.

Both have the same homogeneous flowing root :math:`g=g_{\\rm loc}` and the same linearisation for
:math:`\\mu<\\mu_s`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from continuum.errors import ParameterError

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class NGFParams:
    """Nonlocal rheology: the local :math:`\\mu(I)` law with :math:`\\mu_2` and a cooperativity
    length, immutable. This class is the form used by the poster "A three-dimensional continuum
    model for coupled size segregation and flow in bidisperse granular mixtures" (Singh, Liu &
    Henann), defaults :math:`\\mu_s=0.37`, :math:`\\mu_2=0.95`, :math:`I_0=0.58`, :math:`A=0.43`
    (frictional spheres), with

    .. math:: \\xi(\\mu) = A\\bar d\\,\\sqrt{\\frac{\\mu_2-\\mu}{(\\mu_2-\\mu_s)|\\mu-\\mu_s|}}.

    A new cooperativity law is one subclass that overrides :meth:`k` and :meth:`dk`, the factor in

    .. math:: K(\\mu) = \\frac{A^2\\bar d^2}{\\xi^2} = k(\\mu)\\,|\\mu-\\mu_s|
              \\qquad(\\text{here } k = (\\mu_2-\\mu_s)/(\\mu_2-\\mu));

    the solvers (and their analytic Jacobians) only use :meth:`K`, :meth:`dK`, :meth:`g_loc` and
    :meth:`dg_loc`, so nothing else changes (see :class:`KamrinKoval2012`).
    """

    mu_s: float = 0.37
    mu_2: float = 0.95
    I_0: float = 0.58
    A: float = 0.43

    def __post_init__(self) -> None:
        if not (np.isfinite(self.mu_s) and self.mu_s > 0):
            raise ParameterError("mu_s", self.mu_s, "must be finite and > 0")
        if not (np.isfinite(self.mu_2) and self.mu_2 > self.mu_s):
            raise ParameterError("mu_2", self.mu_2, f"must exceed mu_s = {self.mu_s}")
        if not (np.isfinite(self.I_0) and self.I_0 > 0):
            raise ParameterError("I_0", self.I_0, "must be finite and > 0")
        if not (np.isfinite(self.A) and self.A >= 0):
            raise ParameterError("A", self.A, "nonlocal amplitude must be finite and >= 0")

    # -- the cooperativity law (override these two in a subclass)
    def k(self, mu: ArrayLike) -> FloatArray:
        """:math:`k(\\mu) = K(\\mu)/|\\mu-\\mu_s|` (dimensionless)."""
        mu = np.asarray(mu, dtype=float)
        return (self.mu_2 - self.mu_s) / (self.mu_2 - mu)

    def dk(self, mu: ArrayLike) -> FloatArray:
        """:math:`dk/d\\mu`."""
        mu = np.asarray(mu, dtype=float)
        return (self.mu_2 - self.mu_s) / (self.mu_2 - mu) ** 2

    # -- derived (shared by every law)
    def K(self, mu: ArrayLike, kink_eps: float = 0.0) -> FloatArray:
        """:math:`K = k(\\mu)\\sqrt{(\\mu-\\mu_s)^2+\\epsilon^2}` (``kink_eps`` = :math:`\\epsilon`
        smooths the kink at :math:`\\mu_s`; 0 gives :math:`k|\\mu-\\mu_s|`)."""
        mu = np.asarray(mu, dtype=float)
        dm = mu - self.mu_s
        return self.k(mu) * np.sqrt(dm * dm + kink_eps**2)

    def dK(self, mu: ArrayLike, kink_eps: float = 0.0) -> FloatArray:
        """:math:`dK/d\\mu` of :meth:`K` (one-sided 0 for the kink term at :math:`\\mu_s` when
        ``kink_eps = 0``)."""
        mu = np.asarray(mu, dtype=float)
        dm = mu - self.mu_s
        sq = np.sqrt(dm * dm + kink_eps**2)
        with np.errstate(divide="ignore", invalid="ignore"):
            sgn = np.where(sq > 0, dm / sq, 0.0)
        return self.dk(mu) * sq + self.k(mu) * sgn

    def K_signed(self, mu: ArrayLike) -> FloatArray:
        """:math:`k(\\mu)(\\mu-\\mu_s)`, the linear coefficient of the dynamic form."""
        mu = np.asarray(mu, dtype=float)
        return self.k(mu) * (mu - self.mu_s)

    def dynamic_Q(
        self, mu: ArrayLike, P: ArrayLike, d: ArrayLike, rho_s: float = 1.0
    ) -> FloatArray:
        """Quadratic coefficient of the dynamic form, :math:`Q = k(\\mu)(\\mu-\\mu_s)/g_{\\rm loc}
        = k(\\mu)\\,\\mu(\\mu_2-\\mu)\\,\\bar d\\sqrt{\\rho_s/P}/I_0`."""
        mu = np.asarray(mu, dtype=float)
        P = np.asarray(P, dtype=float)
        return self.k(mu) * mu * (self.mu_2 - mu) / self.I_0 * np.sqrt(rho_s / P) * d

    def g_loc(self, mu: ArrayLike, P: ArrayLike, d: ArrayLike, rho_s: float = 1.0) -> FloatArray:
        """Local fluidity :math:`I_0\\sqrt{P/(\\rho_s\\bar d^2)}(\\mu-\\mu_s)/(\\mu(\\mu_2-\\mu))`
        for :math:`\\mu>\\mu_s`, 0 otherwise."""
        mu = np.asarray(mu, dtype=float)
        P = np.asarray(P, dtype=float)
        with np.errstate(divide="ignore", invalid="ignore"):
            val = (
                self.I_0
                * np.sqrt(np.maximum(P, 0.0) / rho_s)
                / d
                * (mu - self.mu_s)
                / (mu * (self.mu_2 - mu))
            )
        return np.where(mu > self.mu_s, val, 0.0)

    def dg_loc(self, mu: ArrayLike, P: ArrayLike, d: ArrayLike, rho_s: float = 1.0) -> FloatArray:
        """:math:`\\partial g_{\\rm loc}/\\partial\\mu` (0 for :math:`\\mu\\le\\mu_s`)."""
        mu = np.asarray(mu, dtype=float)
        P = np.asarray(P, dtype=float)
        Cl = self.I_0 * np.sqrt(np.maximum(P, 0.0) / rho_s) / d
        dm = mu - self.mu_s
        den = self.mu_2 - mu
        with np.errstate(divide="ignore", invalid="ignore"):
            val = Cl * (mu * den - dm * (self.mu_2 - 2 * mu)) / (mu * den) ** 2
        return np.where(mu > self.mu_s, val, 0.0)

    def xi(self, mu: ArrayLike, d: ArrayLike) -> FloatArray:
        """Cooperativity length :math:`\\xi(\\mu)=A\\bar d/\\sqrt{K(\\mu)}` (diverges at
        :math:`\\mu_s`)."""
        with np.errstate(divide="ignore"):
            return self.A * np.asarray(d, dtype=float) / np.sqrt(self.K(mu))

    def check_mu(self, mu: ArrayLike, what: str = "mu") -> None:
        m = float(np.max(mu))
        if m >= self.mu_2:
            raise ParameterError(
                what,
                m,
                f"the stress ratio must stay below mu_2 = {self.mu_2} (no steady dense flow)",
            )

    def check_resolution(self, h: float, d_min: float, name: str) -> None:
        """The cell size must resolve the cooperativity length:
        :math:`\\Delta \\le 2A\\bar d_{\\min}` (:math:`\\xi(\\mu)\\approx 2.4A\\bar d` at
        :math:`\\mu=0.5` with the default parameters)."""
        if self.A > 0 and h > 2.0 * self.A * d_min:
            raise ParameterError(
                name,
                f"cell size {h:.4g}",
                f"must be <= 2*A*d_min = {2 * self.A * d_min:.4g} "
                "to resolve the cooperativity length",
            )


@dataclass(frozen=True)
class KamrinKoval2012(NGFParams):
    """The cooperativity length of Kamrin & Koval (PRL 2012),
    :math:`\\xi = A\\bar d/\\sqrt{|\\mu-\\mu_s|}` (:math:`K = |\\mu-\\mu_s|`, :math:`k = 1`), with
    the same local law. It is longer than the :class:`NGFParams` form by the factor
    :math:`\\sqrt{(\\mu_2-\\mu_s)/(\\mu_2-\\mu)}`."""

    def k(self, mu: ArrayLike) -> FloatArray:
        return np.ones_like(np.asarray(mu, dtype=float))

    def dk(self, mu: ArrayLike) -> FloatArray:
        return np.zeros_like(np.asarray(mu, dtype=float))


#: rheology base type accepted by every NGF solver
Rheology = NGFParams

#: the default parameter set (immutable), used as the default of every NGF solver
DEFAULT_PARAMS = NGFParams()
