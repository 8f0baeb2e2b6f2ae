"""Nonlocal granular fluidity (NGF) flow solvers.

Geometries
----------
* :func:`inclined_plane` -- 1D layer of depth ``h`` on a slope ``theta`` (stress ratio
  :math:`\\mu=\\tan\\theta`, :math:`P=\\phi\\rho_s G\\cos\\theta(h-z)` are statically determined).
* :func:`planar_shear` -- 1D layer between a fixed base and a plate moving at ``V`` under a
  normal load ``P0`` (optionally with gravity); the uniform shear stress is found so that the
  wall velocity is met.
* :func:`annular` -- annular Couette cell with gravity, axisymmetric (r, z), azimuthal velocity.
* :func:`split_bottom` -- split-bottom cell (Fenistein & van Hecke 2003), axisymmetric.

The axisymmetric solvers solve the azimuthal momentum balance together with the fluidity
equation with one Newton iteration on both unknowns (angular velocity :math:`\\omega=v_\\theta/r`
and :math:`s=\\ln g`), an analytic sparse Jacobian (vectorised, fixed 5-point pattern per block),
sparse LU (unknowns interleaved per cell, minimum-degree ordering on :math:`J+J^T`, diagonal
pivots, checked and replaced by partially pivoted SuperLU if inaccurate) and a backtracking line
search. ``annular(..., _reference=True)`` runs the original solver (colour-grouped
finite-difference Jacobian, default SuperLU), kept as a check: the finite-difference Jacobian is
badly wrong in near-rigid cells, where a step of 1e-7 Omega in omega exceeds the local gradient.

Momentum balance (no inertia, per radian):

.. math:: \\frac{\\partial}{\\partial r}\\big(r^3\\eta\\,\\partial_r\\omega\\big) + r^3\\frac{\\partial}{\\partial z}\\big(\\eta\\,\\partial_z\\omega\\big) = 0,
          \\qquad \\eta = P/g,\\qquad \\dot\\gamma = r|\\nabla\\omega|,\\qquad \\mu = \\dot\\gamma/g,

with a lithostatic pressure :math:`P=\\phi\\rho_s G(H-z)` (the usual NGF assumption for these cells).

Solver strategy (axisymmetric): nested iteration (the same problem on a grid coarser by 2 gives
the initial state when ``min(nr, nz) >= 40``; a failed coarse solve falls back to a cold start),
full Newton with line search, and, if Newton fails, a Picard stage (exact momentum solve for the
current g / Newton on g for the current velocity) followed by Newton with nonlinear elimination of
omega and a final plain-Newton polish (the eliminated iteration alone stops with torques off by
~1e-4). A failure raises :class:`~continuum.errors.ConvergenceError` with the residual history.
Regularisations (stated, small): the viscosity uses :math:`\\eta=P/(g+g_f)` with
:math:`g_f = 10^{-10}\\Omega` (rigid zones); :math:`\\mu` is capped just below :math:`\\mu_2`
inside the residual (a converged field that reaches the cap is refused). The default tolerance is
1e-6 on the residual relative to each row's Jacobian scale; with the analytic Jacobian Newton
converges quadratically (seed 000 case, 100^2: 3 fine-grid iterations, torque within 1e-8 of a
1e-11 solve). The original finite-difference solver (``_reference=True``) stalled near 1e-6 on
grids of 60^2 and finer (its Jacobian is wrong in near-rigid cells where g is 1e-9 of its maximum).

Boundary conditions for g (all geometries) are selectable per boundary as ``"neumann"``
(:math:`\\partial g/\\partial n = 0`, default, Henann & Kamrin 2013) or ``("dirichlet", value)``.
Units: any consistent set (SI by default: ``G = 9.81`` m/s^2, ``rho_s = 2500`` kg/m^3).
"""

from __future__ import annotations

import time as _time
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from numpy.typing import ArrayLike, NDArray
from scipy.linalg import solve_banded
from scipy.optimize import brentq

from continuum.errors import ConvergenceError, ParameterError, check_concentration, check_positive
from continuum.grids import AxisymmetricGrid
from continuum.results import FlowResult
from continuum.rheology import DEFAULT_PARAMS, NGFParams

FloatArray = NDArray[np.float64]
BC = str | tuple[str, float]
#: fluidity floor in the viscosity, relative to the wall angular velocity (see AxisymmetricNGF.g_floor)
G_FLOOR = 1e-10
#: nested iteration (coarse grid n//2 as the initial state) when min(nr, nz) >= _NEST_MIN
_NEST_MIN = 40

__all__ = ["NGFParams", "annular", "annular_transient", "inclined_plane", "planar_shear", "split_bottom"]


def _parse_bc(name: str, bc: BC) -> tuple[str, float]:
    if bc == "neumann":
        return ("neumann", 0.0)
    if isinstance(bc, tuple) and len(bc) == 2 and bc[0] == "dirichlet" and float(bc[1]) >= 0:
        return ("dirichlet", float(bc[1]))
    raise ParameterError(name, bc, "use 'neumann' or ('dirichlet', value >= 0)")


def _mean_diameter(
    c: ArrayLike | None,
    d: float | None,
    d_large: float | None,
    d_small: float | None,
    shape: tuple[int, ...],
) -> FloatArray:
    if c is None:
        if d is None:
            raise ParameterError("d", None, "give the grain diameter d or c with d_large, d_small")
        check_positive("d", d)
        return np.full(shape, float(d))
    if d_large is None or d_small is None:
        raise ParameterError(
            "d_large/d_small", (d_large, d_small), "needed when a concentration c is given"
        )
    check_positive("d_large", d_large)
    check_positive("d_small", d_small)
    c = np.broadcast_to(np.asarray(c, dtype=float), shape)
    check_concentration("c", c)
    return c * d_large + (1.0 - c) * d_small


# ----------------------------------------------------------------------------------------------
# 1D
# ----------------------------------------------------------------------------------------------
def _lap1d(n: int, h: float, bc_lo: tuple[str, float], bc_hi: tuple[str, float]):
    """Tridiagonal second-difference operator (banded, 3 x n) and the BC source vector."""
    ab = np.zeros((3, n))
    ab[0, 1:] = 1.0 / h**2
    ab[2, :-1] = 1.0 / h**2
    ab[1, :] = -2.0 / h**2
    src = np.zeros(n)
    for end, (kind, val) in ((0, bc_lo), (n - 1, bc_hi)):
        if kind == "neumann":
            ab[1, end] += 1.0 / h**2
        else:
            ab[1, end] -= 1.0 / h**2
            src[end] += 2.0 * val / h**2
    return ab, src


def _banded_matvec(ab: FloatArray, x: FloatArray) -> FloatArray:
    y = ab[1] * x
    y[:-1] += ab[0, 1:] * x[1:]
    y[1:] += ab[2, :-1] * x[:-1]
    return y


def _fluidity_1d(
    mu: FloatArray,
    P: FloatArray,
    dbar: FloatArray,
    h: float,
    params: NGFParams,
    rho_s: float,
    bc_lo: tuple[str, float],
    bc_hi: tuple[str, float],
    form: str,
    g_init: FloatArray | None = None,
    tol: float = 1e-10,
    max_steps: int = 400,
) -> tuple[FloatArray, dict[str, Any]]:
    """Steady fluidity for a given stress-ratio field (1D), linear or dynamic form."""
    n = mu.size
    params.check_mu(mu)
    gloc = params.g_loc(mu, P, dbar, rho_s)
    a = params.A**2 * dbar**2
    lap, src = _lap1d(n, h, bc_lo, bc_hi)
    if form == "linear":
        K = params.K(mu)
        if params.A == 0:
            return gloc.copy(), {"iterations": 0}
        ab = lap * a[None, :]  # row scaling: a_i * Lap_ij  (banded layout: row i entries)
        ab = np.zeros_like(lap)
        ab[1] = a * lap[1] - K
        ab[0, 1:] = a[:-1] * lap[0, 1:]
        ab[2, :-1] = a[1:] * lap[2, :-1]
        g = solve_banded((1, 1), ab, -K * gloc - a * src)
        return g, {"iterations": 1}
    if form != "dynamic":
        raise ParameterError("form", form, "'linear' or 'dynamic'")
    Kd = (params.mu_2 - params.mu_s) * (mu - params.mu_s) / (params.mu_2 - mu)
    Q = (params.mu_2 - params.mu_s) * mu / params.I_0 * np.sqrt(rho_s / P) * dbar
    t0 = dbar * np.sqrt(rho_s / P)
    g = np.maximum(gloc, 0.0).copy() if g_init is None else g_init.copy()
    if np.all(g == 0):
        g = np.full(n, 1e-3) * np.sqrt(P.max() / rho_s) / dbar.max()
    scale = max(float(np.max(np.abs(Kd) * np.maximum(gloc, 1e-300))), 1e-300)
    if not np.any(gloc > 0):
        scale = float(np.max(np.abs(Kd) * g))
    dtau = 0.1 * float(np.min(t0 / np.maximum(np.abs(Kd), 1e-12)))
    hist = []

    def resid(gg):
        return a * (_banded_matvec(lap, gg) + src) + Kd * gg - Q * gg**2

    for _ in range(max_steps):
        gold = g.copy()
        for _ in range(20):
            R = resid(g) - t0 * (g - gold) / dtau
            ab = np.zeros_like(lap)
            ab[1] = a * lap[1] + Kd - 2 * Q * g - t0 / dtau
            ab[0, 1:] = a[:-1] * lap[0, 1:]
            ab[2, :-1] = a[1:] * lap[2, :-1]
            dg = solve_banded((1, 1), ab, -R)
            g = g + dg
            if np.max(np.abs(dg)) <= 1e-13 * max(1e-300, np.max(np.abs(g))) + 1e-300:
                break
        r = float(np.max(np.abs(resid(g)))) / scale
        hist.append(r)
        if r < tol and dtau > 1e6 * float(np.max(t0)):
            return g, {"iterations": len(hist), "residuals": hist}
        dtau *= 2.0
    raise ConvergenceError("dynamic NGF fluidity (pseudo-transient Newton)", hist, tol)


def inclined_plane(
    h: float,
    theta: float,
    d: float | None = None,
    *,
    params: NGFParams = DEFAULT_PARAMS,
    n: int = 200,
    c: ArrayLike | None = None,
    d_large: float | None = None,
    d_small: float | None = None,
    G: float = 9.81,
    rho_s: float = 2500.0,
    phi: float = 0.6,
    bc_base: BC = "neumann",
    bc_surface: BC = "neumann",
    form: str = "linear",
) -> FlowResult:
    """Steady NGF flow down an inclined plane (no-slip base at ``z=0``, free surface at ``z=h``).

    .. math::

        \\mu = \\tan\\theta,\\qquad P = \\phi\\rho_s G\\cos\\theta\\,(h-z),\\qquad
        A^2\\bar d^2 g'' - K(\\mu)(g-g_{\\rm loc}) = 0,\\qquad v(z) = \\int_0^z \\mu g\\,dz'.

    Parameters
    ----------
    h
        Layer depth (length).
    theta
        Slope angle (rad); :math:`\\tan\\theta<\\mu_2` is required.
    d
        Grain diameter (length), or give ``c`` (large-grain concentration on the cells, scalar or
        ``(n,)``) with ``d_large``, ``d_small`` for :math:`\\bar d=c d^{\\rm l}+(1-c)d^{\\rm s}`.
    params
        :class:`~continuum.rheology.NGFParams`.
    n
        Number of cells; the cell size must be <= :math:`A\\bar d_{\\min}`.
    G, rho_s, phi
        Gravity (length/time^2), grain density, solid fraction.
    bc_base, bc_surface
        Fluidity BCs (``"neumann"`` or ``("dirichlet", g_w)``); ``("dirichlet", 0)`` at the base
        gives the flow threshold :math:`h_{\\rm stop}` with ``form="dynamic"``.
    form
        ``"linear"`` (seed 000 steady form) or ``"dynamic"`` (admits :math:`g=0`, see
        :mod:`continuum.rheology`).

    Returns
    -------
    FlowResult
        ``z`` ``(n,)``; fields ``velocity``, ``fluidity``, ``shear_rate``, ``pressure``, ``mu``,
        ``dbar`` (all ``(n,)``), and ``z_faces``/``velocity_faces`` ``(n+1,)``.
    """
    check_positive("h", h)
    check_positive("n", n)
    check_positive("G", G)
    check_positive("rho_s", rho_s)
    check_positive("phi", phi)
    if not 0 < theta < np.pi / 2:
        raise ParameterError("theta", theta, "slope angle must lie in (0, pi/2) rad")
    n = int(n)
    hz = h / n
    zf = np.linspace(0.0, h, n + 1)
    z = 0.5 * (zf[1:] + zf[:-1])
    db = _mean_diameter(c, d, d_large, d_small, (n,))
    params.check_resolution(hz, float(db.min()), "n")
    mu = np.full(n, np.tan(theta))
    params.check_mu(mu, "theta (tan theta)")
    P = phi * rho_s * G * np.cos(theta) * (h - z)
    g, info = _fluidity_1d(
        mu,
        P,
        db,
        hz,
        params,
        rho_s,
        _parse_bc("bc_base", bc_base),
        _parse_bc("bc_surface", bc_surface),
        form,
    )
    gd = mu * g
    vf = np.concatenate([[0.0], np.cumsum(gd * hz)])
    v = 0.5 * (vf[1:] + vf[:-1])
    return FlowResult(
        coords={"z": z},
        fields={
            "velocity": (v, "m/s", "downslope velocity at cell centres"),
            "velocity_faces": (vf, "m/s", "downslope velocity at cell faces"),
            "z_faces": (zf, "m", "cell faces"),
            "fluidity": (g, "1/s", "granular fluidity g"),
            "shear_rate": (gd, "1/s", "shear rate gamma_dot = mu g"),
            "pressure": (P, "Pa", "pressure"),
            "mu": (mu, "1", "stress ratio"),
            "dbar": (db, "m", "mean grain diameter"),
        },
        info={
            "geometry": "inclined_plane",
            "form": form,
            **{k: v for k, v in info.items() if k == "iterations"},
        },
    )


def inclined_plane_transient(
    h: float,
    theta: float,
    d: float,
    *,
    t_out: ArrayLike,
    dt: float,
    g0: ArrayLike | None = None,
    params: NGFParams = DEFAULT_PARAMS,
    n: int = 200,
    G: float = 9.81,
    rho_s: float = 2500.0,
    phi: float = 0.6,
    bc_base: BC = "neumann",
    bc_surface: BC = "neumann",
    form: str = "linear",
) -> FlowResult:
    """Time-dependent NGF on an inclined plane (quasi-static momentum, dynamic fluidity).

    .. math::

        t_0\\,\\partial_t g = A^2 d^2 g'' - K(\\mu)(g-g_{\\rm loc})\\quad(\\text{linear form}),\\qquad
        t_0 = d\\sqrt{\\rho_s/P},

    or the dynamic form of :mod:`continuum.rheology`; backward Euler with Newton (banded).
    ``g0`` ``(n,)`` is the initial fluidity (default: a uniform small value). Returns ``z``,
    ``t`` and fields ``fluidity`` / ``velocity_faces`` of shape ``(n_t, n)`` / ``(n_t, n+1)``.
    """
    check_positive("dt", dt)
    t_out = np.asarray(t_out, dtype=float)
    steady = inclined_plane(
        h,
        theta,
        d,
        params=params,
        n=n,
        G=G,
        rho_s=rho_s,
        phi=phi,
        bc_base=bc_base,
        bc_surface=bc_surface,
        form=form,
    )
    z, hz = steady.z, h / n
    mu = steady.mu
    P = steady.pressure
    db = steady.dbar
    gloc = params.g_loc(mu, P, db, rho_s)
    a = params.A**2 * db**2
    lap, src = _lap1d(n, hz, _parse_bc("bc_base", bc_base), _parse_bc("bc_surface", bc_surface))
    t0 = db * np.sqrt(rho_s / P)
    if form == "linear":
        lin, Q, shift = -params.K(mu), np.zeros(n), params.K(mu) * gloc
    elif form == "dynamic":
        lin = (params.mu_2 - params.mu_s) * (mu - params.mu_s) / (params.mu_2 - mu)
        Q = (params.mu_2 - params.mu_s) * mu / params.I_0 * np.sqrt(rho_s / P) * db
        shift = np.zeros(n)
    else:
        raise ParameterError("form", form, "'linear' or 'dynamic'")
    g = (
        np.full(n, 1e-3 * float(np.max(gloc) or 1.0))
        if g0 is None
        else np.asarray(g0, float).copy()
    )
    out_g = np.empty((t_out.size, n))
    t = 0.0
    for k, tk in enumerate(t_out):
        while t < tk - 1e-12 * max(1.0, tk):
            st = min(dt, tk - t)
            gold = g.copy()
            for _ in range(30):
                R = (
                    a * (_banded_matvec(lap, g) + src)
                    + lin * g
                    - Q * g**2
                    + shift
                    - t0 * (g - gold) / st
                )
                ab = np.zeros_like(lap)
                ab[1] = a * lap[1] + lin - 2 * Q * g - t0 / st
                ab[0, 1:] = a[:-1] * lap[0, 1:]
                ab[2, :-1] = a[1:] * lap[2, :-1]
                dg = solve_banded((1, 1), ab, -R)
                g = g + dg
                if np.max(np.abs(dg)) <= 1e-12 * max(np.max(np.abs(g)), 1e-300):
                    break
            t += st
        out_g[k] = g
    gd = mu[None, :] * out_g
    vf = np.concatenate([np.zeros((t_out.size, 1)), np.cumsum(gd * hz, axis=1)], axis=1)
    return FlowResult(
        coords={"z": z, "t": t_out},
        fields={
            "fluidity": (out_g, "1/s", "granular fluidity g(t, z)"),
            "velocity_faces": (vf, "m/s", "downslope velocity at faces, (n_t, n+1)"),
            "steady_fluidity": (steady.fluidity, "1/s", "steady fluidity"),
        },
        units={"t": "s"},
        info={"geometry": "inclined_plane_transient", "form": form},
    )


def planar_shear(
    H: float,
    V: float,
    P0: float,
    d: float | None = None,
    *,
    params: NGFParams = DEFAULT_PARAMS,
    n: int = 200,
    c: ArrayLike | None = None,
    d_large: float | None = None,
    d_small: float | None = None,
    G: float = 0.0,
    rho_s: float = 2500.0,
    phi: float = 0.6,
    bc_base: BC = "neumann",
    bc_top: BC = "neumann",
    form: str = "linear",
) -> FlowResult:
    """Steady planar shear between a fixed base (``z=0``) and a plate at ``z=H`` moving at ``V``
    under normal stress ``P0``; optional gravity ``G`` normal to the plates.

    The shear stress :math:`\\tau` is uniform; :math:`\\mu(z)=\\tau/P(z)` with
    :math:`P = P_0 + \\phi\\rho_s G(H-z)`, and :math:`\\tau` is found (Brent) such that
    :math:`\\int_0^H \\mu g\\,dz = V`. Returns the fields of :func:`inclined_plane` plus ``tau`` in
    ``info``.
    """
    check_positive("H", H)
    check_positive("V", V)
    check_positive("P0", P0)
    check_positive("G", G, strict=False)
    n = int(n)
    hz = H / n
    zf = np.linspace(0.0, H, n + 1)
    z = 0.5 * (zf[1:] + zf[:-1])
    db = _mean_diameter(c, d, d_large, d_small, (n,))
    params.check_resolution(hz, float(db.min()), "n")
    P = P0 + phi * rho_s * G * (H - z)
    bl, bh = _parse_bc("bc_base", bc_base), _parse_bc("bc_top", bc_top)

    def wall_velocity(tau: float) -> float:
        mu = tau / P
        g, _ = _fluidity_1d(mu, P, db, hz, params, rho_s, bl, bh, form)
        return float(np.sum(mu * g) * hz)

    lo = params.mu_s * P.min() * 0.5
    hi = params.mu_2 * P.min() * (1 - 1e-9)
    f_hi = wall_velocity(hi) - V
    if f_hi < 0:
        raise ParameterError(
            "V", V, f"exceeds the largest steady wall velocity {f_hi + V:.4g} (mu -> mu_2)"
        )
    tau = brentq(lambda t: wall_velocity(t) - V, lo, hi, xtol=1e-14 * hi, rtol=1e-13, maxiter=200)
    mu = tau / P
    g, _ = _fluidity_1d(mu, P, db, hz, params, rho_s, bl, bh, form)
    gd = mu * g
    vf = np.concatenate([[0.0], np.cumsum(gd * hz)])
    return FlowResult(
        coords={"z": z},
        fields={
            "velocity": (0.5 * (vf[1:] + vf[:-1]), "m/s", "velocity at cell centres"),
            "velocity_faces": (vf, "m/s", "velocity at faces"),
            "z_faces": (zf, "m", "cell faces"),
            "fluidity": (g, "1/s", "granular fluidity"),
            "shear_rate": (gd, "1/s", "shear rate"),
            "pressure": (P, "Pa", "pressure"),
            "mu": (mu, "1", "stress ratio"),
            "dbar": (db, "m", "mean grain diameter"),
        },
        info={"geometry": "planar_shear", "tau": float(tau), "form": form},
    )


# ----------------------------------------------------------------------------------------------
# axisymmetric (r, z)
# ----------------------------------------------------------------------------------------------
@dataclass
class AxisymmetricNGF:
    """Physics of the coupled azimuthal momentum / fluidity problem on an (r, z) grid.

    ``omega_bc`` gives, for the sides ``"inner"`` (r = r0 > 0), ``"outer"``, ``"bottom"``, either
    ``None`` (stress-free) or an array of prescribed angular velocities along that side; the top
    is a free surface; ``r0 = 0`` is the axis. ``g_bc`` holds the fluidity BC of each side
    (``"inner", "outer", "bottom", "top"``).
    """

    grid: AxisymmetricGrid
    P: FloatArray
    dbar: FloatArray
    params: NGFParams
    rho_s: float
    omega_bc: dict[str, FloatArray | None]
    g_bc: dict[str, tuple[str, float]]
    max_log_step: float = 5.0
    #: fluidity floor in the viscosity eta = P / (g + g_floor) (set by the drivers to 1e-10 Omega):
    #: regularises rigid zones; its effect on velocities is O(g_floor * length)
    g_floor: float = 0.0
    g_ref: float = 1.0
    #: |mu - mu_s| in K is smoothed as sqrt((mu - mu_s)^2 + kink_eps^2) so that Newton sees a C^1
    #: residual; this caps the cooperativity length at A d sqrt((mu_2-mu_s)/kink_eps)/(mu_2-mu_s)...
    #: only within |mu - mu_s| < kink_eps of the yield point
    kink_eps: float = 0.0
    eliminate: bool = False
    analytic: bool = True
    s_min: float = -700.0
    #: backward-Euler fluidity term for the time-dependent solve: ``(t0, dt, g_old)`` adds
    #: ``-t0 (g - g_old) / dt`` to the fluidity equation (``None``: steady)
    transient: tuple[FloatArray, float, FloatArray] | None = None

    def __post_init__(self) -> None:
        g = self.grid
        _nr, nz = g.shape
        rf, zf = g.faces
        dr, dz = float(rf[1] - rf[0]), float(zf[1] - zf[0])
        self.dr, self.dz = dr, dz
        self.rc = g.centres[0][:, None] * np.ones((1, nz))
        # torque conductances (per radian)
        self.wr = (rf[1:-1] ** 3 * dz / dr)[:, None] * np.ones((1, nz))  # (nr-1, nz)
        ring4 = (rf[1:] ** 4 - rf[:-1] ** 4) / 4.0
        self.wz = (ring4 / dz)[:, None] * np.ones((1, nz - 1))  # (nr, nz-1)
        self.w_in = rf[0] ** 3 * dz / (dr / 2)
        self.w_out = rf[-1] ** 3 * dz / (dr / 2)
        self.w_bot = ring4 / (dz / 2)
        # scalar Laplacian areas (per radian)
        ring2 = (rf[1:] ** 2 - rf[:-1] ** 2) / 2.0
        self.vol = ring2[:, None] * dz * np.ones((1, nz))
        self.ar = (rf[1:-1] * dz / dr)[:, None] * np.ones((1, nz))
        self.az = (ring2 / dz)[:, None] * np.ones((1, nz - 1))
        self.a_in, self.a_out = rf[0] * dz / (dr / 2), rf[-1] * dz / (dr / 2)
        self.a_bz = ring2 / (dz / 2)
        self.mu_cap = self.params.mu_2 - 1e-6 * (self.params.mu_2 - self.params.mu_s)

    # -- helpers
    def _ghost_grad(self, w: FloatArray) -> tuple[FloatArray, FloatArray]:
        nr, nz = w.shape
        gr = np.empty((nr + 2, nz))
        gr[1:-1] = w
        inner = self.omega_bc.get("inner")
        outer = self.omega_bc.get("outer")
        gr[0] = w[0] if inner is None else 2 * inner - w[0]
        gr[-1] = w[-1] if outer is None else 2 * outer - w[-1]
        gz = np.empty((nr, nz + 2))
        gz[:, 1:-1] = w
        bot = self.omega_bc.get("bottom")
        gz[:, 0] = w[:, 0] if bot is None else 2 * bot - w[:, 0]
        gz[:, -1] = w[:, -1]
        return (gr[2:] - gr[:-2]) / (2 * self.dr), (gz[:, 2:] - gz[:, :-2]) / (2 * self.dz)

    def shear_rate(self, w: FloatArray) -> FloatArray:
        wr, wz = self._ghost_grad(w)
        return self.rc * np.sqrt(wr**2 + wz**2)

    def strain_rate_tensor(self, w: FloatArray) -> FloatArray:
        """:math:`D_{ij}` in the (r, theta, z) frame, shape ``(N_cells, 3, 3)``."""
        wr, wz = self._ghost_grad(w)
        D = np.zeros((w.size, 3, 3))
        D[:, 0, 1] = D[:, 1, 0] = 0.5 * (self.rc * wr).ravel()
        D[:, 2, 1] = D[:, 1, 2] = 0.5 * (self.rc * wz).ravel()
        return D

    def laplacian(self, g: FloatArray) -> FloatArray:
        out = np.zeros_like(g)
        fr = self.ar * (g[1:] - g[:-1])
        out[:-1] += fr
        out[1:] -= fr
        fz = self.az * (g[:, 1:] - g[:, :-1])
        out[:, :-1] += fz
        out[:, 1:] -= fz
        for side, sl, area in (
            ("inner", (0, slice(None)), self.a_in),
            ("outer", (-1, slice(None)), self.a_out),
            ("bottom", (slice(None), 0), self.a_bz),
            ("top", (slice(None), -1), self.a_bz),
        ):
            kind, val = self.g_bc[side]
            if kind == "dirichlet" and not (side == "inner" and self.grid.faces[0][0] == 0):
                out[sl] += area * (val - g[sl])
        return out / self.vol

    def residual(self, x: FloatArray) -> FloatArray:
        nr, nz = self.grid.shape
        n = nr * nz
        w = x[:n].reshape(nr, nz)
        s = np.clip(x[n:], -700, 700).reshape(nr, nz)
        g = np.exp(s)
        P = self.P
        gr = g + self.g_floor
        fl = gr / P  # 1/eta
        Rw = np.zeros((nr, nz))
        eta_r = 2.0 / (fl[1:] + fl[:-1])
        fr = self.wr * eta_r * (w[1:] - w[:-1])
        Rw[:-1] += fr
        Rw[1:] -= fr
        eta_z = 2.0 / (fl[:, 1:] + fl[:, :-1])
        fz = self.wz * eta_z * (w[:, 1:] - w[:, :-1])
        Rw[:, :-1] += fz
        Rw[:, 1:] -= fz
        eta = 1.0 / fl
        if self.omega_bc.get("inner") is not None and self.w_in > 0:
            Rw[0] += self.w_in * eta[0] * (self.omega_bc["inner"] - w[0])
        if self.omega_bc.get("outer") is not None:
            Rw[-1] += self.w_out * eta[-1] * (self.omega_bc["outer"] - w[-1])
        if self.omega_bc.get("bottom") is not None:
            Rw[:, 0] += self.w_bot * eta[:, 0] * (self.omega_bc["bottom"] - w[:, 0])
        gd = self.shear_rate(w)
        mu = np.minimum(gd / gr, self.mu_cap)
        p = self.params
        dm = mu - p.mu_s
        K = (p.mu_2 - p.mu_s) * np.sqrt(dm * dm + self.kink_eps**2) / (p.mu_2 - mu)
        gloc = p.g_loc(mu, P, self.dbar, self.rho_s)
        # scaled by 1/(g + g_ref): same roots, linear in g where g << g_ref, O(1) rows where g >> g_ref
        Ng = p.A**2 * self.dbar**2 * self.laplacian(g) - K * (g - gloc)
        if self.transient is not None:
            t0, dt, g_old = self.transient
            Ng = Ng - t0 * (g - g_old) / dt
        Rg = Ng / (g + self.g_ref)
        return np.concatenate([Rw.ravel(), Rg.ravel()])

    # -- Jacobian by colour groups (5-point stencil: colour = (i + 2 j) mod 5)
    def jacobian(self, x: FloatArray, R0: FloatArray, typ: FloatArray) -> sp.csc_matrix:
        nr, nz = self.grid.shape
        n = nr * nz
        I, Jx = np.meshgrid(np.arange(nr), np.arange(nz), indexing="ij")
        colour = ((I + 2 * Jx) % 5).ravel()
        hstep = 1e-7 * np.maximum(np.abs(x), typ)
        dR = {}
        for vb in range(2):
            for col in range(5):
                e = np.zeros(2 * n)
                sel = np.flatnonzero(colour == col) + vb * n
                e[sel] = hstep[sel]
                dR[vb, col] = self.residual(x + e) - R0
        rows, cols, vals = [], [], []
        cell = np.arange(n).reshape(nr, nz)
        for di, dj in ((0, 0), (1, 0), (-1, 0), (0, 1), (0, -1)):
            i0, i1 = max(0, -di), nr - max(0, di)
            j0, j1 = max(0, -dj), nz - max(0, dj)
            rc = cell[i0:i1, j0:j1].ravel()
            nb = cell[i0 + di : i1 + di, j0 + dj : j1 + dj].ravel()
            for vb in range(2):
                colnb = colour[nb]
                for rb in range(2):
                    v = np.empty(rc.size)
                    for col in range(5):
                        m = colnb == col
                        v[m] = dR[vb, col][rb * n + rc[m]]
                    rows.append(rb * n + rc)
                    cols.append(vb * n + nb)
                    vals.append(v / hstep[vb * n + nb])
        return sp.csc_matrix(
            (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
            shape=(2 * n, 2 * n),
        )

    # -- analytic Jacobian (same residual, exact derivatives, fixed 5-point sparsity pattern)
    def _pattern(self, interleaved: bool):
        """COO -> CSC map of the 4-block 5-point pattern (cached). Unknown k of field f (0: omega,
        1: ln g) is ``f * n + k`` (blocked) or ``2 k + f`` (interleaved, for a low-fill LU)."""
        key = ("_pat", interleaved)
        cache = self.__dict__.setdefault("_cache", {})
        if key in cache:
            return cache[key]
        nr, nz = self.grid.shape
        n = nr * nz
        cell = np.arange(n).reshape(nr, nz)
        rows, cols = [], []
        for di, dj in self._OFFSETS:
            i0, i1 = max(0, -di), nr - max(0, di)
            j0, j1 = max(0, -dj), nz - max(0, dj)
            rc = cell[i0:i1, j0:j1].ravel()
            nb = cell[i0 + di : i1 + di, j0 + dj : j1 + dj].ravel()
            for rb in range(2):
                for vb in range(2):
                    if interleaved:
                        rows.append(2 * rc + rb)
                        cols.append(2 * nb + vb)
                    else:
                        rows.append(rb * n + rc)
                        cols.append(vb * n + nb)
        rows, cols = np.concatenate(rows), np.concatenate(cols)
        order = np.lexsort((rows, cols))
        indptr = np.searchsorted(cols[order], np.arange(2 * n + 1)).astype(np.int32)
        rorder = np.lexsort((cols, rows))
        rptr = np.searchsorted(rows[rorder], np.arange(2 * n)).astype(np.int64)
        cache[key] = (order, rows[order].astype(np.int32), indptr, rorder, rptr)
        return cache[key]

    _OFFSETS = ((0, 0), (1, 0), (-1, 0), (0, 1), (0, -1))

    def jacobian_analytic(
        self, x: FloatArray, *, interleaved: bool = False, row_max: bool = False
    ) -> sp.csc_matrix | tuple[sp.csc_matrix, FloatArray]:
        """Exact Jacobian of :meth:`residual` (blocked ``[omega, ln g]`` ordering, or interleaved
        per cell), optionally with the largest |entry| of each row. Where the residual is not
        differentiable (mu exactly at mu_s with ``kink_eps = 0``, zero strain rate, mu at the cap)
        the one-sided value is used."""
        nr, nz = self.grid.shape
        n = nr * nz
        p = self.params
        w = x[:n].reshape(nr, nz)
        sraw = x[n:].reshape(nr, nz)
        s = np.clip(sraw, -700, 700)
        g = np.exp(s)
        dg = np.where((sraw > -700) & (sraw < 700), g, 0.0)  # d g / d s
        P = self.P
        gr = g + self.g_floor
        fl = gr / P
        q = dg / P  # d fl / d s
        eta = 1.0 / fl
        # blocks: D[(rb, vb)][offset] with offsets 0: self, 1: i+1, 2: i-1, 3: j+1, 4: j-1
        z = lambda: np.zeros((nr, nz))  # noqa: E731
        D = {key: [z() for _ in range(5)] for key in ((0, 0), (0, 1), (1, 0), (1, 1))}
        ww, ws, sw, ss = D[0, 0], D[0, 1], D[1, 0], D[1, 1]
        # momentum: r faces
        eta_r = 2.0 / (fl[1:] + fl[:-1])
        cr = self.wr * eta_r
        dw = w[1:] - w[:-1]
        h = -self.wr * dw * 0.5 * eta_r**2
        Fa, Fb = h * q[:-1], h * q[1:]  # d flux / d s_i, d s_{i+1}
        ww[1][:-1] += cr
        ww[0][:-1] -= cr
        ww[2][1:] += cr
        ww[0][1:] -= cr
        ws[0][:-1] += Fa
        ws[1][:-1] += Fb
        ws[2][1:] -= Fa
        ws[0][1:] -= Fb
        # z faces
        eta_z = 2.0 / (fl[:, 1:] + fl[:, :-1])
        cz = self.wz * eta_z
        dw = w[:, 1:] - w[:, :-1]
        h = -self.wz * dw * 0.5 * eta_z**2
        Fa, Fb = h * q[:, :-1], h * q[:, 1:]
        ww[3][:, :-1] += cz
        ww[0][:, :-1] -= cz
        ww[4][:, 1:] += cz
        ww[0][:, 1:] -= cz
        ws[0][:, :-1] += Fa
        ws[3][:, :-1] += Fb
        ws[4][:, 1:] -= Fa
        ws[0][:, 1:] -= Fb
        deta = -eta * dg / gr
        for side, sl, wgt, cond in (
            ("inner", (0, slice(None)), self.w_in, self.w_in > 0),
            ("outer", (-1, slice(None)), self.w_out, True),
            ("bottom", (slice(None), 0), self.w_bot, True),
        ):
            val = self.omega_bc.get(side)
            if val is None or not cond:
                continue
            ww[0][sl] -= wgt * eta[sl]
            ws[0][sl] += wgt * deta[sl] * (val - w[sl])
        # fluidity rows
        wr_, wz_ = self._ghost_grad(w)
        m = np.sqrt(wr_**2 + wz_**2)
        gd = self.rc * m
        with np.errstate(divide="ignore", invalid="ignore"):
            ur = np.where(m > 0, self.rc * wr_ / m, 0.0)  # d gd / d (d omega/dr)
            uz = np.where(m > 0, self.rc * wz_ / m, 0.0)
        mu_raw = gd / gr
        free = mu_raw < self.mu_cap
        mu = np.minimum(mu_raw, self.mu_cap)
        dmu_dgd = np.where(free, 1.0 / gr, 0.0)
        dmu_ds = np.where(free, -mu_raw * dg / gr, 0.0)
        c2 = p.mu_2 - p.mu_s
        dm = mu - p.mu_s
        sq = np.sqrt(dm * dm + self.kink_eps**2)
        den = p.mu_2 - mu
        K = c2 * sq / den
        with np.errstate(divide="ignore", invalid="ignore"):
            dK = c2 * (np.where(sq > 0, dm / sq, 0.0) / den + sq / den**2)
        Cl = p.I_0 * np.sqrt(np.maximum(P, 0.0) / self.rho_s) / self.dbar
        flow = mu > p.mu_s
        with np.errstate(divide="ignore", invalid="ignore"):  # mu = 0 only where flow is False
            gloc = np.where(flow, Cl * dm / (mu * den), 0.0)
            dgloc = np.where(flow, Cl * (mu * den - dm * (p.mu_2 - 2 * mu)) / (mu * den) ** 2, 0.0)
        a = p.A**2 * self.dbar**2
        Gs = g + self.g_ref
        N = a * self.laplacian(g) - K * (g - gloc)
        t = dK * (g - gloc) - K * dgloc  # d [K (g - gloc)] / d mu
        cw = -t * dmu_dgd / Gs  # d Rg / d gd
        er, ez = cw * ur / (2 * self.dr), cw * uz / (2 * self.dz)
        sw[1][:-1] += er[:-1]
        sw[2][1:] -= er[1:]
        sw[3][:, :-1] += ez[:, :-1]
        sw[4][:, 1:] -= ez[:, 1:]
        # ghost cells: the boundary value enters d omega/dr at the first/last cell
        sgn = lambda bc: -1.0 if bc is None else 1.0  # noqa: E731
        sw[0][0] += sgn(self.omega_bc.get("inner")) * er[0]
        sw[0][-1] -= sgn(self.omega_bc.get("outer")) * er[-1]
        sw[0][:, 0] += sgn(self.omega_bc.get("bottom")) * ez[:, 0]
        sw[0][:, -1] += ez[:, -1]  # free surface: mirror ghost
        # Laplacian coefficients (same as self.laplacian)
        vol = self.vol
        lr, lz = self.ar, self.az
        ld = z()
        ld[:-1] -= lr
        ld[1:] -= lr
        ld[:, :-1] -= lz
        ld[:, 1:] -= lz
        for side, sl, area in (
            ("inner", (0, slice(None)), self.a_in),
            ("outer", (-1, slice(None)), self.a_out),
            ("bottom", (slice(None), 0), self.a_bz),
            ("top", (slice(None), -1), self.a_bz),
        ):
            kind, _ = self.g_bc[side]
            if kind == "dirichlet" and not (side == "inner" and self.grid.faces[0][0] == 0):
                ld[sl] -= area
        fa = a / (vol * Gs)
        if self.transient is not None:
            t0, dt_, g_old = self.transient
            N = N - t0 * (g - g_old) / dt_
            ss[0] -= t0 / dt_ * dg / Gs
        ss[0] += fa * ld * dg - (t * dmu_ds + K * dg) / Gs - N * dg / Gs**2
        ss[1][:-1] += fa[:-1] * lr * dg[1:]
        ss[2][1:] += fa[1:] * lr * dg[:-1]
        ss[3][:, :-1] += fa[:, :-1] * lz * dg[:, 1:]
        ss[4][:, 1:] += fa[:, 1:] * lz * dg[:, :-1]
        vals = []
        for k, (di, dj) in enumerate(self._OFFSETS):
            i0, i1 = max(0, -di), nr - max(0, di)
            j0, j1 = max(0, -dj), nz - max(0, dj)
            for rb in range(2):
                for vb in range(2):
                    vals.append(D[rb, vb][k][i0:i1, j0:j1].ravel())
        order, indices, indptr, rorder, rptr = self._pattern(interleaved)
        coo = np.concatenate(vals)
        J = sp.csc_matrix((coo[order], indices, indptr), shape=(2 * n, 2 * n))
        if not row_max:
            return J
        return J, np.maximum.reduceat(np.abs(coo[rorder]), rptr)

    def omega_system(self, g: FloatArray) -> tuple[sp.csr_matrix, FloatArray]:
        """Linear momentum balance ``M omega = b`` for a given fluidity field ``g`` ``(nr, nz)``."""
        nr, nz = self.grid.shape
        n = nr * nz
        idx = np.arange(n).reshape(nr, nz)
        fl = (g + self.g_floor) / self.P
        eta = 1.0 / fl
        cr = self.wr * 2.0 / (fl[1:] + fl[:-1])
        cz = self.wz * 2.0 / (fl[:, 1:] + fl[:, :-1])
        diag = np.zeros((nr, nz))
        b = np.zeros((nr, nz))
        diag[:-1] -= cr
        diag[1:] -= cr
        diag[:, :-1] -= cz
        diag[:, 1:] -= cz
        for side, sl, w in (
            ("inner", (0, slice(None)), self.w_in),
            ("outer", (-1, slice(None)), self.w_out),
            ("bottom", (slice(None), 0), self.w_bot),
        ):
            val = self.omega_bc.get(side)
            if val is None or np.all(np.asarray(w) == 0):
                continue
            c = w * eta[sl]
            diag[sl] -= c
            b[sl] -= c * val
        rows = np.concatenate(
            [
                idx.ravel(),
                idx[:-1].ravel(),
                idx[1:].ravel(),
                idx[:, :-1].ravel(),
                idx[:, 1:].ravel(),
            ]
        )
        cols = np.concatenate(
            [
                idx.ravel(),
                idx[1:].ravel(),
                idx[:-1].ravel(),
                idx[:, 1:].ravel(),
                idx[:, :-1].ravel(),
            ]
        )
        vals = np.concatenate([diag.ravel(), cr.ravel(), cr.ravel(), cz.ravel(), cz.ravel()])
        return sp.csr_matrix((vals, (rows, cols)), shape=(n, n)), b.ravel()

    def picard(
        self, x: FloatArray, Omega: float, *, sweeps: int = 60, tol: float = 1e-6
    ) -> tuple[FloatArray, list[float]]:
        """Robust stage: alternate an exact momentum solve (omega | g) with a Newton solve of the
        fluidity equation (g | omega) until the fluidity changes by less than ``tol`` (in ln g)."""
        nr, nz = self.grid.shape
        n = nr * nz
        x = x.copy()
        hist = []
        I, Jx = np.meshgrid(np.arange(nr), np.arange(nz), indexing="ij")
        colour = ((I + 2 * Jx) % 5).ravel()
        cell = np.arange(n).reshape(nr, nz)
        for _ in range(sweeps):
            M, b = self.omega_system(np.exp(x[n:]).reshape(nr, nz))
            x[:n] = spla.spsolve(M.tocsc(), b)
            s_old = x[n:].copy()
            for _ in range(30):
                R = self.residual(x)[n:]
                hstep = 1e-7 * np.maximum(np.abs(x[n:]), 1.0)
                dR = []
                for col in range(5):
                    e = np.zeros(2 * n)
                    sel = np.flatnonzero(colour == col)
                    e[n + sel] = hstep[sel]
                    dR.append(self.residual(x + e)[n:] - R)
                rows, cols, vals = [], [], []
                for di, dj in ((0, 0), (1, 0), (-1, 0), (0, 1), (0, -1)):
                    i0, i1 = max(0, -di), nr - max(0, di)
                    j0, j1 = max(0, -dj), nz - max(0, dj)
                    rc = cell[i0:i1, j0:j1].ravel()
                    nb = cell[i0 + di : i1 + di, j0 + dj : j1 + dj].ravel()
                    v = np.empty(rc.size)
                    for col in range(5):
                        m = colour[nb] == col
                        v[m] = dR[col][rc[m]]
                    rows.append(rc)
                    cols.append(nb)
                    vals.append(v / hstep[nb])
                Jg = sp.csc_matrix(
                    (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                    shape=(n, n),
                )
                ds = spla.spsolve(Jg, -R)
                big = float(np.max(np.abs(ds)))
                if big > self.max_log_step:
                    ds *= self.max_log_step / big
                x[n:] = np.maximum(x[n:] + ds, self.s_min)
                if big < 1e-8:
                    break
            change = float(np.max(np.abs(x[n:] - s_old)))
            hist.append(change)
            if change < tol:
                break
        return x, hist

    def initial_guess(self, Omega: float) -> FloatArray:
        """Momentum balance with uniform fluidity (eta = P) for omega; g from a mid-range mu."""
        nr, nz = self.grid.shape
        n = nr * nz
        p = self.params
        g0 = np.full(n, 1.0)
        x = np.concatenate([np.zeros(n), np.log(g0)])
        R0 = self.residual(x)
        typ = np.concatenate([np.full(n, max(Omega, 1e-30)), np.ones(n)])
        J = self.jacobian_analytic(x) if self.analytic else self.jacobian(x, R0, typ)
        Jw = J[:n, :n]
        w = spla.spsolve(Jw.tocsc(), -R0[:n])
        gd = self.shear_rate(w.reshape(nr, nz)).ravel()
        mu0 = 0.5 * (p.mu_s + p.mu_2)
        gfloor = 1e-6 * max(float(gd.max()), 1e-300) / mu0
        g = np.maximum(gd / mu0, gfloor)
        return np.concatenate([w, np.log(g)])

    @staticmethod
    def _solve_interleaved(J: sp.csc_matrix, b: FloatArray) -> FloatArray:
        """Solve ``J y = b`` for an interleaved-ordered Jacobian; ``b`` and the result are in the
        blocked ordering. Fast path: minimum-degree ordering on the structure of ``J + J^T`` with
        diagonal pivots (fill ~1.4 M at 100^2 against ~3.6 M for COLAMD with partial pivoting);
        accepted only if the relative residual is < 1e-9, else SuperLU with partial pivoting."""
        n = b.size // 2
        bi = b.reshape(2, n).T.ravel()
        y = None
        try:
            lu = spla.splu(J, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0)
            y = lu.solve(bi)
            bn = np.linalg.norm(bi)
            if not (np.all(np.isfinite(y)) and np.linalg.norm(J @ y - bi) <= 1e-9 * bn):
                y = None
        except RuntimeError:
            y = None
        if y is None:
            y = spla.spsolve(J, bi)
        return y.reshape(n, 2).T.ravel()

    def solve(
        self, x0: FloatArray, Omega: float, *, tol: float = 1e-9, max_iter: int = 60
    ) -> tuple[FloatArray, dict[str, Any]]:
        nr, nz = self.grid.shape
        n = nr * nz
        typ = np.concatenate([np.full(n, max(abs(Omega), 1e-30)), np.ones(n)])
        x = x0.copy()
        R = self.residual(x)
        hist: list[float] = []
        t0 = _time.perf_counter()
        for it in range(max_iter):
            if self.analytic:
                J, rmax = self.jacobian_analytic(x, interleaved=True, row_max=True)
                scale = 1.0 / np.maximum(rmax.reshape(n, 2).T.ravel(), 1e-300)
            else:
                J = self.jacobian(x, R, typ)
                scale = 1.0 / np.maximum(abs(J).max(axis=1).toarray().ravel(), 1e-300)
            norm = float(np.max(np.abs(scale * R)))
            hist.append(norm)
            if norm < tol:
                return x, {"iterations": it, "residuals": hist, "wall_s": _time.perf_counter() - t0}
            try:
                dx = self._solve_interleaved(J, -R) if self.analytic else spla.spsolve(J, -R)
            except RuntimeError as exc:  # singular factor
                raise ConvergenceError(
                    f"NGF Newton (linear solve failed: {exc})", hist, tol
                ) from exc
            if not np.all(np.isfinite(dx)):
                raise ConvergenceError("NGF Newton (non-finite update)", hist, tol)
            big = float(np.max(np.abs(dx[n:])))
            if big > self.max_log_step:
                dx *= self.max_log_step / big
            merit = float(np.linalg.norm(scale * R))
            alpha = 1.0
            for _ in range(14):
                xt = x + alpha * dx
                xt[n:] = np.maximum(xt[n:], self.s_min)
                # nonlinear elimination: omega exactly balanced for the trial fluidity, so that
                # rigid zones never see an unbalanced (noisy) strain rate
                if self.eliminate:
                    M, b = self.omega_system(np.exp(xt[n:]).reshape(nr, nz))
                    xt[:n] = spla.spsolve(M.tocsc(), b)
                Rt = self.residual(xt)
                mt = float(np.linalg.norm(scale * Rt))
                if np.isfinite(mt) and mt < (1 - 1e-4 * alpha) * merit:
                    break
                alpha *= 0.5
            step = alpha * dx
            x, R = xt, Rt
            # update-based stop: a full Newton step that moves omega by < 1e-10 Omega and ln g by
            # < 1e-8 wherever g exceeds 1e-8 of its maximum (below that, g only enters through the
            # viscosity floor and cannot change the flow); guards against residual noise in
            # near-rigid zones, where the scaled residual stalls near 1e-6
            gx = x[n:]
            live = gx > gx.max() + np.log(1e-8)
            if (
                alpha == 1.0
                and np.max(np.abs(step[:n])) < 1e-10 * abs(Omega)
                and np.max(np.abs(step[n:][live])) < 1e-8
            ):
                hist.append(float(np.max(np.abs(scale * R))))
                return x, {
                    "iterations": it + 1,
                    "residuals": hist,
                    "wall_s": _time.perf_counter() - t0,
                    "stop": "update",
                }
        raise ConvergenceError("NGF momentum-fluidity Newton", hist, tol)

    def solve_robust(
        self, x0: FloatArray, Omega: float, *, tol: float = 1e-6
    ) -> tuple[FloatArray, dict[str, Any]]:
        """Newton; if it fails, a Picard stage (exact momentum solve / Newton on the fluidity)
        followed by Newton with nonlinear elimination of omega. Raises with both histories."""
        try:
            return self.solve(x0, Omega, tol=tol)
        except ConvergenceError as first:
            xp, ph = self.picard(x0, Omega, sweeps=8, tol=1e-3)
            self.eliminate = True
            try:
                x, info = self.solve(xp, Omega, tol=tol)
            except ConvergenceError as second:
                raise ConvergenceError(
                    "NGF Newton, then Picard + Newton with elimination",
                    first.residuals + ph + second.residuals,
                    tol,
                ) from second
            finally:
                self.eliminate = False
            info["fallback"] = "picard+elimination"
            if self.analytic:
                # polish with plain Newton: the eliminated solve meets the tolerance with an
                # omega residual (~1e-7 of the row scale) that still moves the torque by ~1e-4
                try:
                    xn, pol = self.solve(x, Omega, tol=1e-3 * tol, max_iter=10)
                    x = xn
                    info["residuals"] = info["residuals"] + pol["residuals"]
                    info["iterations"] += pol["iterations"]
                    info["fallback"] = "picard+elimination, Newton polish"
                except ConvergenceError:
                    pass
            return x, info

    def fields(self, x: FloatArray) -> dict[str, FloatArray]:
        nr, nz = self.grid.shape
        n = nr * nz
        w = x[:n].reshape(nr, nz)
        g = np.exp(x[n:]).reshape(nr, nz)
        gd = self.shear_rate(w)
        return {
            "omega": w,
            "velocity": self.rc * w,
            "fluidity": g,
            "shear_rate": gd,
            "mu": gd / (g + self.g_floor),
        }


def _axisym_result(
    phys: AxisymmetricNGF, x: FloatArray, info: dict[str, Any], geometry: str
) -> FlowResult:
    f = phys.fields(x)
    params = phys.params
    mu_max = float(f["mu"].max())
    if mu_max >= phys.mu_cap:
        raise ConvergenceError(
            f"NGF {geometry}: stress ratio reached mu_2 ({mu_max:.4g}); no steady dense flow",
            info.get("residuals", []),
            0.0,
        )
    r, z = phys.grid.centres
    info = {**info, "geometry": geometry, "mu_2": params.mu_2}
    res = FlowResult(
        coords={"r": r, "z": z},
        fields={
            "velocity": (f["velocity"], "m/s", "azimuthal velocity v_theta(r, z)"),
            "omega": (f["omega"], "1/s", "angular velocity v_theta / r"),
            "fluidity": (f["fluidity"], "1/s", "granular fluidity g"),
            "shear_rate": (f["shear_rate"], "1/s", "shear rate r |grad omega|"),
            "pressure": (phys.P, "Pa", "lithostatic pressure"),
            "mu": (f["mu"], "1", "stress ratio gamma_dot / g"),
            "dbar": (phys.dbar, "m", "mean grain diameter"),
        },
        info=info,
    )
    res.info["state"] = x
    res.info["physics"] = phys
    return res


def _axisym_setup(
    grid: AxisymmetricGrid,
    H: float,
    *,
    params: NGFParams,
    c,
    d,
    d_large,
    d_small,
    G,
    rho_s,
    phi,
    omega_bc,
    g_bc,
    check: bool = True,
    surcharge: float | None = None,
) -> AxisymmetricNGF:
    check_positive("G", G)
    check_positive("rho_s", rho_s)
    check_positive("phi", phi)
    db = _mean_diameter(c, d, d_large, d_small, grid.shape)
    h = max(float(grid.spacing[0][0]), float(grid.spacing[1][0]))
    if check:
        params.check_resolution(h, float(db.min()), "nr/nz")
    zc = grid.centres[1]
    # lithostatic pressure, optionally with a surcharge on the free surface
    Ps = 0.0 if surcharge is None else float(surcharge)
    check_positive("surcharge", Ps, strict=False)
    P = Ps + phi * rho_s * G * (H - zc)[None, :] * np.ones((grid.shape[0], 1))
    gbc = {
        side: _parse_bc(f"g_bc[{side!r}]", g_bc.get(side, "neumann"))
        for side in ("inner", "outer", "bottom", "top")
    }
    return AxisymmetricNGF(
        grid=grid, P=P, dbar=db, params=params, rho_s=rho_s, omega_bc=omega_bc, g_bc=gbc
    )


def _coarsen(c: FloatArray, nr: int, nz: int) -> FloatArray:
    from scipy.ndimage import zoom

    return np.clip(zoom(c, (nr / c.shape[0], nz / c.shape[1]), order=1), 0.0, 1.0)


def _interp_state(src: FlowResult, grid: AxisymmetricGrid) -> FloatArray:
    """Bilinear interpolation of a coarse solution (omega, ln g) onto ``grid`` (nested iteration)."""
    from scipy.interpolate import RegularGridInterpolator

    pts = np.stack(np.meshgrid(*grid.centres, indexing="ij"), axis=-1).reshape(-1, 2)
    out = []
    for arr in (src.omega, np.log(src.fluidity)):
        f = RegularGridInterpolator((src.r, src.z), arr, bounds_error=False, fill_value=None)
        out.append(f(pts))
    return np.concatenate(out)


def _nested_solve(phys, grid, Omega, *, x0, tol, nr, nz, c, reference, coarse):
    """Set the fluidity floors, warm-start from a 2x coarser grid (nested iteration), solve.

    ``coarse(nr, nz, c)`` solves the same problem on the coarser grid; a coarse failure (an
    under-resolved grid may fail) falls back to a cold start. Returns ``(x, info)``.
    """
    phys.analytic = not reference
    phys.g_floor, phys.g_ref, phys.s_min = (
        G_FLOOR * Omega,
        1e-3 * Omega,
        float(np.log(1e-60 * Omega)),
    )
    if x0 is None and min(nr, nz) >= (60 if reference else _NEST_MIN):
        cc = c if c is None or np.ndim(c) == 0 else _coarsen(np.asarray(c, float), nr // 2, nz // 2)
        try:
            x0 = _interp_state(coarse(nr // 2, nz // 2, cc), grid)
        except ConvergenceError:
            x0 = None
    x0 = phys.initial_guess(Omega) if x0 is None else x0
    return phys.solve_robust(x0, Omega, tol=tol)


def _inner_torque(phys: AxisymmetricNGF, omega: FloatArray, fluidity: FloatArray,
                  Omega: float) -> float:
    """Torque on the inner cylinder per radian: sum over its wall faces of r^2 tau_r_theta dz."""
    eta = phys.P[0] / (fluidity[0] + phys.g_floor)
    return float(np.sum(phys.w_in * eta * (Omega - omega[0])))


def annular(
    R_i: float,
    R_o: float,
    H: float,
    Omega: float,
    d: float | None = None,
    *,
    params: NGFParams = DEFAULT_PARAMS,
    nr: int = 100,
    nz: int = 100,
    c: ArrayLike | None = None,
    d_large: float | None = None,
    d_small: float | None = None,
    G: float = 9.81,
    rho_s: float = 2500.0,
    phi: float = 0.6,
    bottom: str = "stress_free",
    g_bc: dict[str, BC] | None = None,
    x0: FloatArray | None = None,
    tol: float = 1e-6,
    _check: bool = True,
    _reference: bool = False,
) -> FlowResult:
    """Steady NGF flow in an annular Couette cell with gravity (axisymmetric r-z).

    The inner cylinder (radius ``R_i``) turns at ``Omega`` (rad/time), the outer one (``R_o``) is
    fixed, the layer has depth ``H`` with a free surface; ``bottom`` is ``"stress_free"``
    (default), ``"fixed"`` or ``"rotating"`` (with the inner cylinder). Seed 000 case:
    :math:`R_i=20d`, :math:`R_o=40d`, :math:`H=30d`, :math:`R_i\\Omega/\\sqrt{Gd}=1`.

    ``c`` (scalar or ``(nr, nz)``) sets :math:`\\bar d`; ``x0`` warm-starts Newton (``info["state"]`` of a
    previous result). Returns fields ``velocity``, ``omega``, ``fluidity``, ``shear_rate``,
    ``pressure``, ``mu``, ``dbar`` of shape ``(nr, nz)``. Raises :class:`ConvergenceError` with the
    residual history if Newton fails.
    """
    for name, v in (("R_i", R_i), ("H", H), ("Omega", Omega)):
        check_positive(name, v)
    if not R_o > R_i:
        raise ParameterError("R_o", R_o, f"must exceed R_i = {R_i}")
    grid = AxisymmetricGrid(r=(R_i, R_o), z=(0.0, H), nr=nr, nz=nz)
    bot = {"stress_free": None, "fixed": np.zeros(nr), "rotating": np.full(nr, Omega)}
    if bottom not in bot:
        raise ParameterError("bottom", bottom, "one of 'stress_free', 'fixed', 'rotating'")
    omega_bc = {"inner": np.full(nz, Omega), "outer": np.zeros(nz), "bottom": bot[bottom]}
    phys = _axisym_setup(
        grid,
        H,
        params=params,
        c=c,
        d=d,
        d_large=d_large,
        d_small=d_small,
        G=G,
        rho_s=rho_s,
        phi=phi,
        omega_bc=omega_bc,
        g_bc=g_bc or {},
        check=_check,
    )
    # _reference: the original solver (colour-grouped finite-difference Jacobian, default SuperLU),
    # kept to check the analytic-Jacobian fast path against
    x, info = _nested_solve(
        phys, grid, Omega, x0=x0, tol=tol, nr=nr, nz=nz, c=c, reference=_reference,
        coarse=lambda n_r, n_z, cc: annular(
            R_i, R_o, H, Omega, d, params=params, nr=n_r, nz=n_z, c=cc, d_large=d_large,
            d_small=d_small, G=G, rho_s=rho_s, phi=phi, bottom=bottom, g_bc=g_bc, tol=1e-7,
            _check=False, _reference=_reference,
        ),
    )
    res = _axisym_result(phys, x, info, "annular")
    res.info["torque_inner"] = _inner_torque(phys, res.omega, res.fluidity, Omega)
    return res


def annular_transient(
    R_i: float,
    R_o: float,
    H: float,
    Omega: float,
    d: float | None = None,
    *,
    t_out: ArrayLike,
    dt: float,
    dt_growth: float = 1.0,
    dt_max: float | None = None,
    g0: ArrayLike | float | None = None,
    nr: int = 40,
    nz: int = 40,
    tol: float = 1e-8,
    **kwargs: Any,
) -> FlowResult:
    """Time-dependent NGF in the annular cell: quasi-static momentum balance, dynamic fluidity

    .. math::

        t_0\\,\\partial_t g = A^2 \\bar d^2 \\nabla^2 g - K(\\mu)(g - g_{\\rm loc}),\\qquad
        t_0 = \\bar d\\sqrt{\\rho_s/P},

    (the linear form whose steady state :func:`annular` solves), backward Euler in time; each step
    is the steady solver's Newton (same residual and analytic Jacobian, plus the
    :math:`-t_0 (g - g^{n})/\\Delta t` term) warm-started from the previous step. The inner wall
    turns at ``Omega`` from ``t = 0`` (spin-up): ``g0`` is the initial fluidity (scalar or
    ``(nr, nz)``; default ``1e-3`` of the steady maximum, a nearly rigid bed), omega follows from
    the momentum balance. ``dt`` grows by ``dt_growth`` per step up to ``dt_max``. ``kwargs`` go to
    :func:`annular` (``params``, ``c``, ``G``, ``rho_s``, ``bottom``, ...).

    Returns coords ``r``, ``z``, ``t`` and fields ``omega``, ``velocity``, ``fluidity``
    ``(n_t, nr, nz)``, ``steady_velocity`` / ``steady_fluidity`` ``(nr, nz)``; ``info`` has
    ``torque_inner`` ``(n_t,)`` (per radian), ``steps``, ``newton_iterations``, ``steady`` (the
    steady :class:`FlowResult`).
    """
    check_positive("dt", dt)
    t_out = np.asarray(t_out, dtype=float)
    if t_out.ndim != 1 or np.any(np.diff(t_out) < 0) or t_out[0] < 0:
        raise ParameterError("t_out", t_out, "output times must be non-negative and increasing")
    steady = annular(R_i, R_o, H, Omega, d, nr=nr, nz=nz, **kwargs)
    phys: AxisymmetricNGF = steady.info["physics"]
    n = nr * nz
    g = (
        np.full((nr, nz), 1e-3 * float(steady.fluidity.max()))
        if g0 is None
        else np.broadcast_to(np.asarray(g0, float), (nr, nz)).copy()
    )
    check_positive("g0", g)
    M, b = phys.omega_system(g)
    x = np.concatenate([spla.spsolve(M.tocsc(), b), np.log(g.ravel())])
    t0 = phys.dbar * np.sqrt(phys.rho_s / phys.P)

    out = np.empty((t_out.size, 2 * n))
    tq = np.empty(t_out.size)
    t, steps, its = 0.0, 0, 0
    try:
        for k, tk in enumerate(t_out):
            while t < tk - 1e-12 * max(1.0, tk):
                h = min(dt, tk - t)
                phys.transient = (t0, h, np.exp(x[n:]).reshape(nr, nz))
                x, inf = phys.solve(x, Omega, tol=tol)
                its += inf["iterations"]
                t += h
                steps += 1
                if h == dt:
                    dt = min(dt * dt_growth, dt_max or np.inf)
            out[k] = x
            tq[k] = _inner_torque(phys, x[:n].reshape(nr, nz), np.exp(x[n:]).reshape(nr, nz),
                                  Omega)
    finally:
        phys.transient = None
    w = out[:, :n].reshape(-1, nr, nz)
    r, z = phys.grid.centres
    return FlowResult(
        coords={"r": r, "z": z, "t": t_out},
        fields={
            "omega": (w, "1/s", "angular velocity omega(t, r, z)"),
            "velocity": (phys.rc[None] * w, "m/s", "azimuthal velocity v_theta(t, r, z)"),
            "fluidity": (np.exp(out[:, n:]).reshape(-1, nr, nz), "1/s", "fluidity g(t, r, z)"),
            "steady_velocity": (steady.velocity, "m/s", "steady azimuthal velocity"),
            "steady_fluidity": (steady.fluidity, "1/s", "steady fluidity"),
        },
        units={"t": "s"},
        info={
            "geometry": "annular_transient",
            "torque_inner": tq,
            "torque_inner_steady": steady.info["torque_inner"],
            "steps": steps,
            "newton_iterations": its,
            "steady": steady,
        },
    )


def split_bottom(
    R: float,
    R_s: float,
    H: float,
    Omega: float,
    d: float | None = None,
    *,
    params: NGFParams = DEFAULT_PARAMS,
    nr: int = 100,
    nz: int = 60,
    c: ArrayLike | None = None,
    d_large: float | None = None,
    d_small: float | None = None,
    G: float = 9.81,
    rho_s: float = 2500.0,
    phi: float = 0.6,
    g_bc: dict[str, BC] | None = None,
    x0: FloatArray | None = None,
    tol: float = 1e-6,
    _check: bool = True,
    _reference: bool = False,
) -> FlowResult:
    """Steady NGF flow in a split-bottom cell (Fenistein & van Hecke 2003), axisymmetric r-z.

    A cylinder of radius ``R`` filled to depth ``H``; the outer wall and the bottom ring
    ``r > R_s`` turn at ``Omega``, the central disc ``r < R_s`` is fixed; free surface on top,
    ``r = 0`` is the axis. Fields as in :func:`annular`.
    """
    for name, v in (("R", R), ("H", H), ("Omega", Omega), ("R_s", R_s)):
        check_positive(name, v)
    if not R_s < R:
        raise ParameterError("R_s", R_s, f"must be smaller than R = {R}")
    grid = AxisymmetricGrid(r=(0.0, R), z=(0.0, H), nr=nr, nz=nz)
    rc = grid.centres[0]
    omega_bc = {
        "inner": None,
        "outer": np.full(nz, Omega),
        "bottom": np.where(rc > R_s, Omega, 0.0),
    }
    phys = _axisym_setup(
        grid,
        H,
        params=params,
        c=c,
        d=d,
        d_large=d_large,
        d_small=d_small,
        G=G,
        rho_s=rho_s,
        phi=phi,
        omega_bc=omega_bc,
        g_bc=g_bc or {},
        check=_check,
    )
    x, info = _nested_solve(
        phys, grid, Omega, x0=x0, tol=tol, nr=nr, nz=nz, c=c, reference=_reference,
        coarse=lambda n_r, n_z, cc: split_bottom(
            R, R_s, H, Omega, d, params=params, nr=n_r, nz=n_z, c=cc, d_large=d_large,
            d_small=d_small, G=G, rho_s=rho_s, phi=phi, g_bc=g_bc, tol=1e-7, _check=False,
            _reference=_reference,
        ),
    )
    return _axisym_result(phys, x, info, "split_bottom")
