"""Nonlocal granular fluidity (NGF) flow solvers.

Geometries
----------
* :func:`inclined_plane` -- 1D layer of depth ``h`` on a slope ``theta`` (stress ratio
  :math:`\\mu=\\tan\\theta`, :math:`P=\\phi\\rho_s G\\cos\\theta(h-z)` are statically determined).
* :func:`planar_shear` -- 1D layer between a fixed base and a plate moving at ``V`` under a
  normal load ``P0`` (optionally with gravity); the uniform shear stress is found so that the
  wall velocity is met; optional Navier slip at both plates.
* :func:`annular` -- annular Couette cell with gravity, axisymmetric (r, z), azimuthal velocity.
* :func:`split_bottom` -- split-bottom cell (Fenistein & van Hecke 2003), axisymmetric.

The drivers are thin. The 1D ones build an immutable problem on a
:class:`~continuum.grids.Grid1D` (:class:`InclinedPlane`, :class:`PlanarShear`: the grid, the
grain size, the shared :class:`Material` block, the fluidity BCs) and hand it to a
:class:`FluiditySolver1D` (options; the problem gives its stress state, the solver the
fluidity, the problem its velocity). The axisymmetric ones build the problem (an immutable
:class:`~continuum.ngf_cell.AxisymmetricCell`: grid, lithostatic pressure, grain size, rheology,
walls with their slip lengths and the regularised wall junction) and hand it to a
:class:`~continuum.ngf_solver.NewtonSolver` (options, Newton with analytic Jacobian, fallback,
momentum projection). The result carries the cell and the Newton ``state``
(:class:`~continuum.ngf_solver.NGFState`) for a warm start. The rheology is any
:class:`~continuum.rheology.NGFParams` subclass (e.g. :class:`~continuum.rheology.KamrinKoval2012`).

Momentum balance (no inertia, per radian):

.. math:: \\frac{\\partial}{\\partial r}\\big(r^3\\eta\\,\\partial_r\\omega\\big)
          + r^3\\frac{\\partial}{\\partial z}\\big(\\eta\\,\\partial_z\\omega\\big) = 0,
          \\qquad \\eta = P/g,\\qquad \\dot\\gamma = r|\\nabla\\omega|,
          \\qquad \\mu = \\dot\\gamma/g,

with a lithostatic pressure :math:`P=\\phi\\rho_s G(H-z)` (the usual NGF assumption for these
cells).
Nested iteration: the same problem on a grid coarser by 2 gives the initial state when
``min(nr, nz) >= solver.nest_min`` (40); a failed coarse solve falls back to a cold start.
Regularisations (stated, small): the viscosity uses :math:`\\eta=P/(g+g_f)` with
:math:`g_f = 10^{-10}\\Omega` (rigid zones); :math:`\\mu` is capped just below :math:`\\mu_2`
inside the residual (a converged field that reaches the cap is refused). The default tolerance is
1e-6 on the residual relative to each row's Jacobian scale.

Boundary conditions for g (all geometries) are selectable per boundary as ``"neumann"``
(:math:`\\partial g/\\partial n = 0`, default, Henann & Kamrin 2013) or ``("dirichlet", value)``.
Units: any consistent set (SI by default: ``G = 9.81`` m/s^2, ``rho_s = 2500`` kg/m^3).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any, ClassVar

import numpy as np
import scipy.sparse.linalg as spla
from numpy.typing import ArrayLike, NDArray
from scipy.linalg import solve_banded
from scipy.optimize import brentq

from continuum.errors import ConvergenceError, ParameterError, check_concentration, check_positive
from continuum.grids import AxisymmetricGrid, Grid1D
from continuum.ngf_cell import AxisymmetricCell, Wall, corner_ramp
from continuum.ngf_solver import NewtonSolver, NGFState, as_vector
from continuum.results import FlowResult
from continuum.rheology import DEFAULT_PARAMS, KamrinKoval2012, NGFParams

FloatArray = NDArray[np.float64]
BC = str | tuple[str, float]

__all__ = [
    "AxisymmetricCell",
    "AxisymmetricFlowResult",
    "AxisymmetricGrid",
    "FluiditySolver1D",
    "InclinedPlane",
    "KamrinKoval2012",
    "Material",
    "NGFParams",
    "NGFState",
    "NewtonSolver",
    "PlanarShear",
    "Wall",
    "annular",
    "annular_transient",
    "inclined_plane",
    "planar_shear",
    "split_bottom",
]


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


def _scaled_operator(lap: FloatArray, a: FloatArray, diag: FloatArray) -> FloatArray:
    """The banded matrix ``a_i Lap_ij + diag_i delta_ij`` (``lap`` in the 3 x n layout of
    :func:`scipy.linalg.solve_banded`): the Jacobian of :math:`a g'' + f(g)` with
    :math:`f'(g)` = ``diag``, the one matrix every 1D fluidity solve inverts."""
    ab = np.zeros_like(lap)
    ab[1] = a * lap[1] + diag
    ab[0, 1:] = a[:-1] * lap[0, 1:]
    ab[2, :-1] = a[1:] * lap[2, :-1]
    return ab


def _banded_matvec(ab: FloatArray, x: FloatArray) -> FloatArray:
    y = ab[1] * x
    y[:-1] += ab[0, 1:] * x[1:]
    y[1:] += ab[2, :-1] * x[:-1]
    return y


def _cell_mean_pressure(P: FloatArray, P_faces: FloatArray | None) -> FloatArray:
    """The pressure whose :math:`P^{-1/2}` is the cell average of :math:`P^{-1/2}` for P linear
    between the faces ``P_faces`` ``(n+1,)`` (``P`` itself if no faces are given)."""
    if P_faces is None:
        return P
    lo, hi = np.asarray(P_faces[:-1], float), np.asarray(P_faces[1:], float)
    lo, hi = np.maximum(lo, 0.0), np.maximum(hi, 0.0)
    dp = lo - hi
    with np.errstate(divide="ignore", invalid="ignore"):
        m = np.where(
            np.abs(dp) > 1e-9 * np.maximum(lo, hi),
            2.0 * (np.sqrt(lo) - np.sqrt(hi)) / dp,
            1.0 / np.sqrt(P),
        )
    return 1.0 / m**2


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
    P_faces: FloatArray | None = None,
) -> tuple[FloatArray, dict[str, Any]]:
    """Steady fluidity for a given stress-ratio field (1D), linear or dynamic form.

    In the dynamic form the coefficient :math:`Q\\propto P^{-1/2}` is singular at a free surface
    (:math:`P\\to0`); sampled at the top cell's centre its cell integral is wrong by O(1) there,
    an O(h^{1/2}) error in the flux balance that limited the surface velocity to order 0.5. With
    ``P_faces`` ``(n+1,)`` the cell average of :math:`P^{-1/2}` is used (exact for P linear in a
    cell, as the lithostatic pressure is)."""
    n = mu.size
    params.check_mu(mu)
    gloc = params.g_loc(mu, P, dbar, rho_s)
    a = params.A**2 * dbar**2
    lap, src = _lap1d(n, h, bc_lo, bc_hi)
    if form == "linear":
        K = params.K(mu)
        if params.A == 0:
            return gloc.copy(), {"iterations": 0}
        g = solve_banded((1, 1), _scaled_operator(lap, a, -K), -K * gloc - a * src)
        return g, {"iterations": 1}
    if form != "dynamic":
        raise ParameterError("form", form, "'linear' or 'dynamic'")
    Kd = params.K_signed(mu)
    Q = params.dynamic_Q(mu, _cell_mean_pressure(P, P_faces), dbar, rho_s)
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
            dg = solve_banded((1, 1), _scaled_operator(lap, a, Kd - 2 * Q * g - t0 / dtau), -R)
            g = g + dg
            if np.max(np.abs(dg)) <= 1e-13 * max(1e-300, np.max(np.abs(g))) + 1e-300:
                break
        # residual relative to the largest term of each row (the Laplacian's a |L_ii| max g
        # dominates on fine grids): round-off then stays ~1e-16 of the scale at any n
        gmax = float(np.max(np.abs(g)))
        rows = a * np.abs(lap[1]) * gmax + np.abs(Kd) * np.abs(g) + np.abs(Q) * g * g
        floor = 1e-300 + 1e-30 * scale
        r = float(np.max(np.abs(resid(g)) / np.maximum(rows, floor))) if gmax > 0 else 0.0
        hist.append(r)
        if r < tol and dtau > 1e6 * float(np.max(t0)):
            return g, {"iterations": len(hist), "residuals": hist}
        dtau *= 2.0
    raise ConvergenceError("dynamic NGF fluidity (pseudo-transient Newton)", hist, tol)


@dataclass(frozen=True)
class Material:
    """The parameter block the NGF problems share: rheology and bulk material.

    ``params`` (:class:`~continuum.rheology.NGFParams`), gravity ``G`` (length/time^2; >= 0),
    grain density ``rho_s`` and solid fraction ``phi`` (> 0).
    """

    params: NGFParams = DEFAULT_PARAMS
    G: float = 9.81
    rho_s: float = 2500.0
    phi: float = 0.6

    def __post_init__(self) -> None:
        check_positive("G", self.G, strict=False)
        check_positive("rho_s", self.rho_s)
        check_positive("phi", self.phi)

    def lithostatic(self, depth: FloatArray, cos_theta: float = 1.0) -> FloatArray:
        """:math:`\\phi\\rho_s G\\cos\\theta\\,d` at the depths ``d`` below a free surface."""
        return self.phi * self.rho_s * self.G * cos_theta * depth


def _gravity_material(params: NGFParams, G: float, rho_s: float, phi: float) -> Material:
    """The :class:`Material` of a problem whose pressure gravity sets (``G > 0``)."""
    check_positive("G", G)
    return Material(params, G, rho_s, phi)


@dataclass(frozen=True)
class FluiditySolver1D:
    """Options of the steady 1D fluidity solve for a given stress ratio: one banded solve
    (linear form) or pseudo-transient Newton to ``tol`` in at most ``max_steps`` pseudo-steps
    (dynamic form). :meth:`solve` takes a 1D problem (:class:`InclinedPlane`,
    :class:`PlanarShear`): its stress state, then the fluidity, then its velocity."""

    tol: float = 1e-10
    max_steps: int = 400

    def fluidity(self, problem: Any, mu: FloatArray, P: FloatArray, P_faces: FloatArray
                 ) -> tuple[FloatArray, dict[str, Any]]:
        """The steady fluidity ``g`` ``(n,)`` of ``problem`` at the stress ratio ``mu``."""
        m = problem.material
        return _fluidity_1d(mu, P, problem.dbar, _cell_size(problem.grid), m.params, m.rho_s,
                            problem.bc_lo, problem.bc_hi, problem.form, tol=self.tol,
                            max_steps=self.max_steps, P_faces=P_faces)

    def solve(self, problem: Any) -> FlowResult:
        mu, P, P_faces, info = problem.stress(self)
        g, it = self.fluidity(problem, mu, P, P_faces)
        return problem.result(g, mu, P, info | {k: v for k, v in it.items()
                                                 if k == "iterations"})


def _cell_size(grid: Grid1D) -> float:
    """The uniform cell size, (z1 - z0) / n."""
    zf = grid.faces[0]
    return float(zf[-1] - zf[0]) / grid.n_cells


def _faces_and_centres(grid: Grid1D) -> tuple[FloatArray, FloatArray]:
    zf = grid.faces[0]
    return zf, 0.5 * (zf[1:] + zf[:-1])


def _flow_fields(z: FloatArray, zf: FloatArray, vf: FloatArray, g: FloatArray,
                 mu: FloatArray, P: FloatArray, db: FloatArray, what: str
                 ) -> dict[str, tuple[FloatArray, str, str]]:
    return {
        "velocity": (0.5 * (vf[1:] + vf[:-1]), "m/s", f"{what} at cell centres"),
        "velocity_faces": (vf, "m/s", f"{what} at cell faces"),
        "z_faces": (zf, "m", "cell faces"),
        "fluidity": (g, "1/s", "granular fluidity g"),
        "shear_rate": (mu * g, "1/s", "shear rate gamma_dot = mu g"),
        "pressure": (P, "Pa", "pressure"),
        "mu": (mu, "1", "stress ratio"),
        "dbar": (db, "m", "mean grain diameter"),
    }


class _FluidityBCs:
    """The parsed fluidity BCs of a 1D problem: ``bc_lo`` at ``z0``, ``bc_hi`` at ``z1``, read
    from the problem's two BC fields named by ``bc_fields``."""

    bc_fields: ClassVar[tuple[str, str]]

    def _bc(self, end: int) -> tuple[str, float]:
        name = self.bc_fields[end]
        return _parse_bc(name, getattr(self, name))

    def check_bcs(self) -> None:
        """Refuse a malformed BC (one line naming the field) before any solve."""
        for end in (0, 1):
            self._bc(end)

    @property
    def bc_lo(self) -> tuple[str, float]:
        return self._bc(0)

    @property
    def bc_hi(self) -> tuple[str, float]:
        return self._bc(1)


@dataclass(frozen=True)
class InclinedPlane(_FluidityBCs):
    """Steady NGF flow down an inclined plane on ``grid`` (:class:`~continuum.grids.Grid1D`,
    no-slip base at ``z0 = 0``, free surface at ``z1 = h``); see :func:`inclined_plane`.

    ``theta`` the slope (rad), ``dbar`` ``(n,)`` the mean grain diameter of the cells,
    ``bc_base``/``bc_surface`` the fluidity BCs, ``form`` ``"linear"`` or ``"dynamic"``.
    """

    grid: Grid1D
    theta: float
    dbar: FloatArray
    material: Material = Material()
    bc_base: BC = "neumann"
    bc_surface: BC = "neumann"
    form: str = "linear"
    bc_fields = ("bc_base", "bc_surface")

    def __post_init__(self) -> None:
        if not 0 < self.theta < np.pi / 2:
            raise ParameterError("theta", self.theta, "slope angle must lie in (0, pi/2) rad")
        check_positive("G", self.material.G)
        self.material.params.check_resolution(_cell_size(self.grid), float(np.min(self.dbar)), "n")
        self.material.params.check_mu(np.full(self.grid.n_cells, np.tan(self.theta)),
                                      "theta (tan theta)")
        self.check_bcs()

    def stress(self, solver: FluiditySolver1D
               ) -> tuple[FloatArray, FloatArray, FloatArray, dict[str, Any]]:
        """Statically determined: :math:`\\mu = \\tan\\theta`, lithostatic ``P`` (cells and
        faces)."""
        zf, z = _faces_and_centres(self.grid)
        h, cos = float(zf[-1]), np.cos(self.theta)
        mu = np.full(z.size, np.tan(self.theta))
        return (mu, self.material.lithostatic(h - z, cos),
                self.material.lithostatic(h - zf, cos), {})

    def result(self, g: FloatArray, mu: FloatArray, P: FloatArray, info: dict[str, Any]
               ) -> FlowResult:
        """:math:`v(z) = \\int_0^z \\mu g\\,dz'` from the no-slip base."""
        zf, z = _faces_and_centres(self.grid)
        vf = np.concatenate([[0.0], np.cumsum(mu * g * _cell_size(self.grid))])
        return FlowResult(coords={"z": z},
                          fields=_flow_fields(z, zf, vf, g, mu, P, self.dbar,
                                              "downslope velocity"),
                          info={"geometry": "inclined_plane", "form": self.form, **info})


# deliberate: the public drivers' keyword signatures share the material block (one Material inside)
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
    """Steady NGF flow down an inclined plane (no-slip base at ``z=0``, free surface at ``z=h``):
    :class:`InclinedPlane` on a :class:`~continuum.grids.Grid1D` of ``n`` cells, solved by
    :class:`FluiditySolver1D`.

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
    params, G, rho_s, phi
        :class:`Material`: :class:`~continuum.rheology.NGFParams`, gravity (length/time^2),
        grain density, solid fraction.
    n
        Number of cells; the cell size must be <= :math:`A\\bar d_{\\min}`.
    bc_base, bc_surface
        Fluidity BCs (``"neumann"`` or ``("dirichlet", g_w)``); ``("dirichlet", 0)`` at the base
        gives the flow threshold :math:`h_{\\rm stop}` with ``form="dynamic"``.
    form
        ``"linear"`` (the steady form of "A three-dimensional continuum model for coupled size
        segregation and flow in bidisperse granular mixtures") or ``"dynamic"`` (admits
        :math:`g=0`, see :mod:`continuum.rheology`).

    Returns
    -------
    FlowResult
        ``z`` ``(n,)``; fields ``velocity``, ``fluidity``, ``shear_rate``, ``pressure``, ``mu``,
        ``dbar`` (all ``(n,)``), and ``z_faces``/``velocity_faces`` ``(n+1,)``.
    """
    check_positive("h", h)
    check_positive("n", n)
    material = _gravity_material(params, G, rho_s, phi)
    problem = InclinedPlane(Grid1D(z0=0.0, z1=h, n=int(n)), theta,
                            _mean_diameter(c, d, d_large, d_small, (int(n),)), material,
                            bc_base, bc_surface, form)
    return FluiditySolver1D().solve(problem)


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

        t_0\\,\\partial_t g = A^2 d^2 g'' - K(\\mu)(g-g_{\\rm loc})\\quad(\\text{linear form}),
        \\qquad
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
        lin = params.K_signed(mu)
        Pf = Material(params, G, rho_s, phi).lithostatic(h - steady.z_faces, np.cos(theta))
        Q = params.dynamic_Q(mu, _cell_mean_pressure(P, Pf), db, rho_s)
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
                dg = solve_banded((1, 1), _scaled_operator(lap, a, lin - 2 * Q * g - t0 / st), -R)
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


def _wall_rates(gd: FloatArray) -> tuple[float, float]:
    """Shear rates at the two walls, extrapolated linearly from the first two cells."""
    if gd.size < 2:
        return float(gd[0]), float(gd[-1])
    return float(1.5 * gd[0] - 0.5 * gd[1]), float(1.5 * gd[-1] - 0.5 * gd[-2])


@dataclass(frozen=True)
class PlanarShear(_FluidityBCs):
    """Steady planar shear on ``grid`` between a fixed base and a plate at ``z1 = H`` moving at
    ``V`` under the normal stress ``P0``, gravity ``material.G`` normal to the plates, Navier
    slip lengths ``slip_base``, ``slip_top``; see :func:`planar_shear`."""

    grid: Grid1D
    V: float
    P0: float
    dbar: FloatArray
    material: Material = Material(G=0.0)
    bc_base: BC = "neumann"
    bc_top: BC = "neumann"
    form: str = "linear"
    slip_base: float = 0.0
    slip_top: float = 0.0
    bc_fields = ("bc_base", "bc_top")

    def __post_init__(self) -> None:
        check_positive("V", self.V)
        check_positive("P0", self.P0)
        self.material.params.check_resolution(_cell_size(self.grid), float(np.min(self.dbar)), "n")
        self.check_bcs()
        check_positive("slip_base", self.slip_base, strict=False)
        check_positive("slip_top", self.slip_top, strict=False)

    def pressure(self) -> tuple[FloatArray, FloatArray]:
        """``P = P0 + phi rho_s G (H - z)`` at the cells and the faces."""
        zf, z = _faces_and_centres(self.grid)
        H = float(zf[-1])
        return (self.P0 + self.material.lithostatic(H - z),
                self.P0 + self.material.lithostatic(H - zf))

    def wall_velocity(self, tau: float, solver: FluiditySolver1D) -> float:
        """The top plate's velocity at the uniform shear stress ``tau``, slip included."""
        P, Pf = self.pressure()
        mu = tau / P
        g, _ = solver.fluidity(self, mu, P, Pf)
        gb, gt = _wall_rates(mu * g)
        flow = float(np.sum(mu * g) * _cell_size(self.grid))
        return flow + self.slip_base * gb + self.slip_top * gt

    def stress(self, solver: FluiditySolver1D
               ) -> tuple[FloatArray, FloatArray, FloatArray, dict[str, Any]]:
        """The uniform shear stress that meets the plate's velocity ``V`` (Brent)."""
        P, Pf = self.pressure()
        p = self.material.params
        lo, hi = p.mu_s * P.min() * 0.5, p.mu_2 * P.min() * (1 - 1e-9)
        f_hi = self.wall_velocity(hi, solver) - self.V
        if f_hi < 0:
            raise ParameterError("V", self.V, f"exceeds the largest steady wall velocity "
                                 f"{f_hi + self.V:.4g} (mu -> mu_2)")
        tau = brentq(lambda t: self.wall_velocity(t, solver) - self.V, lo, hi,
                     xtol=1e-14 * hi, rtol=1e-13, maxiter=200)
        return tau / P, P, Pf, {"tau": float(tau)}

    def result(self, g: FloatArray, mu: FloatArray, P: FloatArray, info: dict[str, Any]
               ) -> FlowResult:
        """Velocity from the base's slip velocity up."""
        zf, z = _faces_and_centres(self.grid)
        gb, gt = _wall_rates(mu * g)
        steps = np.cumsum(mu * g * _cell_size(self.grid))
        vf = self.slip_base * gb + np.concatenate([[0.0], steps])
        return FlowResult(
            coords={"z": z}, fields=_flow_fields(z, zf, vf, g, mu, P, self.dbar, "velocity"),
            info={"geometry": "planar_shear", "tau": info["tau"], "form": self.form,
                  "slip_velocity_base": float(self.slip_base * gb),
                  "slip_velocity_top": float(self.slip_top * gt)})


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
    slip_base: float = 0.0,
    slip_top: float = 0.0,
) -> FlowResult:
    """Steady planar shear between a fixed base (``z=0``) and a plate at ``z=H`` moving at ``V``
    under normal stress ``P0``; optional gravity ``G`` normal to the plates:
    :class:`PlanarShear` on a :class:`~continuum.grids.Grid1D` of ``n`` cells, solved by
    :class:`FluiditySolver1D`.

    The shear stress :math:`\\tau` is uniform; :math:`\\mu(z)=\\tau/P(z)` with
    :math:`P = P_0 + \\phi\\rho_s G(H-z)`, and :math:`\\tau` is found (Brent) such that

    .. math:: \\ell_b\\dot\\gamma(0) + \\int_0^H \\mu g\\,dz + \\ell_t\\dot\\gamma(H) = V,

    with Navier slip lengths ``slip_base`` :math:`\\ell_b` and ``slip_top`` :math:`\\ell_t`
    (length, >= 0; the material slips past a wall by :math:`\\ell\\dot\\gamma_{\\rm wall}`, the
    wall shear rate extrapolated linearly from the first two cells). Returns the fields of
    :func:`inclined_plane` plus ``tau``, ``slip_velocity_base`` and ``slip_velocity_top`` in
    ``info``.
    """
    check_positive("H", H)
    check_positive("V", V)
    check_positive("P0", P0)
    problem = PlanarShear(Grid1D(z0=0.0, z1=H, n=int(n)), V, P0,
                          _mean_diameter(c, d, d_large, d_small, (int(n),)),
                          Material(params, G, rho_s, phi), bc_base, bc_top, form, slip_base,
                          slip_top)
    return FluiditySolver1D().solve(problem)


# axisymmetric (r, z)
# ----------------------------------------------------------------------------------------------
@dataclass
class AxisymmetricFlowResult(FlowResult):
    """A steady axisymmetric NGF solution: the fields of :class:`FlowResult` plus the problem it
    solves (``cell``, an immutable :class:`~continuum.ngf_cell.AxisymmetricCell`) and the Newton
    ``state`` (:class:`~continuum.ngf_solver.NGFState`, the warm start of a later solve)."""

    cell: AxisymmetricCell | None = None
    state: NGFState | None = None


def _axisym_result(
    cell: AxisymmetricCell, x: FloatArray, info: dict[str, Any], geometry: str
) -> AxisymmetricFlowResult:
    f = cell.fields(x)
    params = cell.rheology
    mu_max = float(f["mu"].max())
    if mu_max >= cell.mu_cap:
        raise ConvergenceError(
            f"NGF {geometry}: stress ratio reached mu_2 ({mu_max:.4g}); no steady dense flow",
            info.get("residuals", []),
            0.0,
        )
    r, z = cell.grid.centres
    torques = cell.wall_torques(f["omega"], f["fluidity"])
    total = sum(torques.values())
    info = {
        **info,
        "geometry": geometry,
        "mu_2": params.mu_2,
        "rheology": type(params).__name__,
        "torques": torques,
        "torque_balance": abs(total) / max(max(abs(v) for v in torques.values()), 1e-300),
    }
    if "inner" in torques:
        info["torque_inner"] = torques["inner"]
    return AxisymmetricFlowResult(
        coords={"r": r, "z": z},
        fields={
            "velocity": (f["velocity"], "m/s", "azimuthal velocity v_theta(r, z)"),
            "omega": (f["omega"], "1/s", "angular velocity v_theta / r"),
            "fluidity": (f["fluidity"], "1/s", "granular fluidity g"),
            "shear_rate": (f["shear_rate"], "1/s", "shear rate r |grad omega|"),
            "pressure": (cell.P, "Pa", "lithostatic pressure"),
            "mu": (f["mu"], "1", "stress ratio gamma_dot / g"),
            "dbar": (cell.dbar, "m", "mean grain diameter"),
        },
        info=info,
        cell=cell,
        state=NGFState.from_x(x, cell.shape),
    )


def _slip(slip_length: float | dict[str, float], side: str) -> float:
    if isinstance(slip_length, dict):
        bad = set(slip_length) - {"inner", "outer", "bottom"}
        if bad:
            raise ParameterError("slip_length", sorted(bad), "sides are 'inner', 'outer', 'bottom'")
        v = slip_length.get(side, 0.0)
    else:
        v = slip_length
    check_positive(f"slip_length[{side!r}]", v, strict=False)
    return float(v)


def _axisym_cell(
    grid: AxisymmetricGrid,
    H: float,
    Omega: float,
    *,
    material: Material,
    c: ArrayLike | None,
    d: float | None,
    d_large: float | None,
    d_small: float | None,
    walls: dict[str, Any],
    g_bc: dict[str, BC],
    check: bool = True,
) -> AxisymmetricCell:
    """The immutable problem on ``grid``: lithostatic pressure below the free surface at ``H``,
    the mean grain diameter of ``c`` (or ``d``), the ``walls`` and the fluidity BCs."""
    check_positive("G", material.G)
    db = _mean_diameter(c, d, d_large, d_small, grid.shape)
    h = max(float(grid.spacing[0][0]), float(grid.spacing[1][0]))
    if check:
        material.params.check_resolution(h, float(db.min()), "nr/nz")
    zc = grid.centres[1]
    P = material.lithostatic((H - zc)[None, :] * np.ones((grid.shape[0], 1)))
    gbc = {
        side: _parse_bc(f"g_bc[{side!r}]", g_bc.get(side, "neumann"))
        for side in ("inner", "outer", "bottom", "top")
    }
    return AxisymmetricCell(
        grid=grid, P=P, dbar=db, rheology=material.params, rho_s=material.rho_s, walls=walls,
        g_bc=gbc, omega_scale=abs(Omega),
    )  # fmt: skip


def _coarsen(c: FloatArray, nr: int, nz: int) -> FloatArray:
    from scipy.ndimage import zoom

    return np.clip(zoom(c, (nr / c.shape[0], nz / c.shape[1]), order=1), 0.0, 1.0)


def _interp_state(src: AxisymmetricFlowResult, grid: AxisymmetricGrid) -> FloatArray:
    """Bilinear interpolation of a coarse solution (omega, ln g) onto ``grid`` (nested
    iteration)."""
    from scipy.interpolate import RegularGridInterpolator

    pts = np.stack(np.meshgrid(*grid.centres, indexing="ij"), axis=-1).reshape(-1, 2)
    out = []
    for arr in (src.omega, np.log(src.fluidity)):
        f = RegularGridInterpolator((src.r, src.z), arr, bounds_error=False, fill_value=None)
        out.append(f(pts))
    return np.concatenate(out)


def _solver(solver: NewtonSolver | None, tol: float | None) -> NewtonSolver:
    s = NewtonSolver() if solver is None else solver
    if not isinstance(s, NewtonSolver):
        raise ParameterError("solver", type(s).__name__, "a continuum.ngf_solver.NewtonSolver")
    return s if tol is None else replace(s, tol=tol)


@dataclass(frozen=True)
class _SteadyAxisymmetric:
    """What :func:`annular` and :func:`split_bottom` hand the one steady solve they share: the
    ``geometry`` name, the radial span ``r``, the fill depth ``H``, the drive ``Omega``, the
    ``walls`` on a grid (a function of the radial cell centres and ``nz``) and the junction
    ``band`` (reported in ``info``)."""

    geometry: str
    r: tuple[float, float]
    H: float
    Omega: float
    walls: Callable[[FloatArray, int], dict[str, Wall | None]]
    band: float

    def solve(self, material: Material, grains: tuple[Any, Any, Any, Any], g_bc: dict[str, BC],
              nr: int, nz: int, solver: NewtonSolver, x0: NGFState | FloatArray | None = None,
              *, check: bool = True) -> AxisymmetricFlowResult:
        """The problem on an ``nr`` x ``nz`` grid (``grains`` = ``(c, d, d_large, d_small)``),
        solved by ``solver``: warm-started from ``x0``, else from the same problem solved on a
        2x coarser grid (nested iteration, when ``min(nr, nz) >= solver.nest_min``; a coarse
        failure -- an under-resolved grid may fail -- falls back to a cold start)."""
        c, d, d_large, d_small = grains
        grid = AxisymmetricGrid(r=self.r, z=(0.0, self.H), nr=nr, nz=nz)
        cell = _axisym_cell(
            grid, self.H, self.Omega, material=material, c=c, d=d, d_large=d_large,
            d_small=d_small, walls=self.walls(grid.centres[0], nz), g_bc=g_bc, check=check,
        )  # fmt: skip
        x0 = as_vector(x0, (nr, nz))
        if x0 is None and solver.nested and min(nr, nz) >= solver.nest_min:
            n_r, n_z = nr // 2, nz // 2
            cc = c if c is None or np.ndim(c) == 0 else _coarsen(np.asarray(c, float), n_r, n_z)
            try:
                coarse = self.solve(material, (cc, d, d_large, d_small), g_bc, n_r, n_z,
                                    replace(solver, tol=1e-7), check=False)
                x0 = _interp_state(coarse, grid)
            except ConvergenceError:
                x0 = None
        x, info = solver.solve(cell, x0)
        res = _axisym_result(cell, x, info, self.geometry)
        res.info["corner_band"] = self.band
        return res


#: default width of the regularised wall-junction band, in mean grain diameters
CORNER_BAND_D = 2.0


def _corner_band(band: float | None, d, d_large, d_small, c) -> float:
    """Width of the regularised junction band: default ``CORNER_BAND_D`` mean grain diameters."""
    if band is None:
        db = _mean_diameter(c, d, d_large, d_small, np.shape(c) if np.ndim(c) else (1,))
        return CORNER_BAND_D * float(np.mean(db))
    check_positive("corner_band", band, strict=False)
    return float(band)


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
    slip_length: float | dict[str, float] = 0.0,
    corner_band: float | None = None,
    x0: NGFState | FloatArray | None = None,
    tol: float | None = None,
    solver: NewtonSolver | None = None,
    _check: bool = True,
) -> AxisymmetricFlowResult:
    """Steady NGF flow in an annular Couette cell with gravity (axisymmetric r-z).

    The inner cylinder (radius ``R_i``) turns at ``Omega`` (rad/time), the outer one (``R_o``) is
    fixed, the layer has depth ``H`` with a free surface; ``bottom`` is ``"stress_free"``
    (default), ``"fixed"`` or ``"rotating"`` (with the inner cylinder). Case of "A
    three-dimensional continuum model for coupled size segregation and flow in bidisperse
    granular mixtures": :math:`R_i=20d`, :math:`R_o=40d`, :math:`H=30d`,
    :math:`R_i\\Omega/\\sqrt{Gd}=1`.

    **The wall junction.** Where a turning wall meets a wall at rest (the inner cylinder and a
    ``"fixed"`` bottom, or the outer cylinder and a ``"rotating"`` bottom), a sharp corner is a
    velocity discontinuity: the strain rate diverges there and torque and velocity do not
    converge (inner torque -1.4 % to -2.8 % per doubling, 40^2 to 160^2; velocity order 0.65).
    The DEM cell has no such corner: there is a gap of about one grain between the turning
    cylinder and the bottom, and the grains at the junction touch both, so the boundary
    velocity changes over the gap and the grain beside it. We model that as a regularised slip
    band: within ``corner_band`` (default ``CORNER_BAND_D = 2`` mean grain diameters) of the
    junction the bottom's angular velocity goes from the wall's value to its own along the C^1
    ramp :math:`(1+\\cos(\\pi x))/2` (:func:`continuum.ngf_cell.corner_ramp`). The continuum
    problem is then regular: inner torque and velocity converge at first to second order from
    40^2 (torque order 1.2 to 1.5, mean velocity error order 1.8 to 2.0, largest velocity
    error -- at the junction -- order 0.8 to 1.2; ``benchmarks/bench_continuum.py`` measures 40^2
    to 320^2), Newton needs no fallback and the torques balance to round-off. A band of one
    grain is regular too, but its asymptotic range starts only at cells below 1/8 of the band
    (torque order 0.66 from 40^2, 80^2, 160^2 and 1.04 from 80^2, 160^2, 320^2); a graded mesh
    would converge (slowly)
    to the sharp-corner limit, which the DEM does not have. ``corner_band=0`` restores the sharp
    corner.

    ``slip_length`` (length; one value for every wall or ``{"inner": ..., "outer": ...,
    "bottom": ...}``) is a Navier slip length at the walls (:class:`~continuum.ngf_cell.Wall`;
    calibrate it with :func:`continuum.slip.calibrate_slip_length`). ``c`` (scalar or
    ``(nr, nz)``) sets :math:`\\bar d`; ``x0`` warm-starts Newton (``state`` of a previous result);
    ``solver`` is a :class:`~continuum.ngf_solver.NewtonSolver` (its options; ``tol`` overrides
    its tolerance). Returns an :class:`AxisymmetricFlowResult` with fields ``velocity``,
    ``omega``, ``fluidity``, ``shear_rate``, ``pressure``, ``mu``, ``dbar`` ``(nr, nz)``, and
    ``info`` with ``torque_inner`` (per radian), ``torques`` (each wall's torque on the material)
    and ``torque_balance`` (their relative sum). Raises :class:`ConvergenceError` with the
    residual history if Newton fails.
    """
    for name, v in (("R_i", R_i), ("H", H), ("Omega", Omega)):
        check_positive(name, v)
    if not R_o > R_i:
        raise ParameterError("R_o", R_o, f"must exceed R_i = {R_i}")
    if bottom not in ("stress_free", "fixed", "rotating"):
        raise ParameterError("bottom", bottom, "one of 'stress_free', 'fixed', 'rotating'")
    slv = _solver(solver, tol)
    band = 0.0 if bottom == "stress_free" else _corner_band(corner_band, d, d_large, d_small, c)
    sides = ("inner", "outer") if bottom == "stress_free" else ("inner", "outer", "bottom")
    slips = {side: _slip(slip_length, side) for side in sides}

    def walls(rc: FloatArray, nz: int) -> dict[str, Wall | None]:
        base = None
        if bottom == "fixed":
            wb = Omega * (corner_ramp((rc - R_i) / band) if band > 0 else np.zeros(rc.size))
            base = Wall(wb, slips["bottom"])
        elif bottom == "rotating":
            wb = Omega * (1.0 - corner_ramp((R_o - rc) / band) if band > 0 else np.ones(rc.size))
            base = Wall(wb, slips["bottom"])
        return {"inner": Wall(np.full(nz, Omega), slips["inner"]),
                "outer": Wall(np.zeros(nz), slips["outer"]), "bottom": base}

    problem = _SteadyAxisymmetric("annular", (R_i, R_o), H, Omega, walls, band)
    return problem.solve(_gravity_material(params, G, rho_s, phi), (c, d, d_large, d_small),
                         g_bc or {}, nr, nz, slv, x0, check=_check)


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
    :func:`annular` (``params``, ``c``, ``G``, ``rho_s``, ``bottom``, ``solver``, ...).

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
    cell = steady.cell
    assert cell is not None
    slv = _solver(kwargs.get("solver"), tol)
    n = nr * nz
    g = (
        np.full((nr, nz), 1e-3 * float(steady.fluidity.max()))
        if g0 is None
        else np.broadcast_to(np.asarray(g0, float), (nr, nz)).copy()
    )
    check_positive("g0", g)
    M, b = cell.omega_system(g)
    x = np.concatenate([spla.spsolve(M.tocsc(), b), np.log(g.ravel())])
    t0 = cell.dbar * np.sqrt(cell.rho_s / cell.P)

    out = np.empty((t_out.size, 2 * n))
    tq = np.empty(t_out.size)
    t, steps, its = 0.0, 0, 0
    for k, tk in enumerate(t_out):
        while t < tk - 1e-12 * max(1.0, tk):
            h = min(dt, tk - t)
            x, inf = slv.newton(cell, x, transient=(t0, h, np.exp(x[n:]).reshape(nr, nz)))
            its += inf["iterations"]
            t += h
            steps += 1
            if h == dt:
                dt = min(dt * dt_growth, dt_max or np.inf)
        out[k] = x
        tq[k] = cell.wall_torques(x[:n].reshape(nr, nz), np.exp(x[n:]).reshape(nr, nz))["inner"]
    w = out[:, :n].reshape(-1, nr, nz)
    r, z = cell.grid.centres
    return FlowResult(
        coords={"r": r, "z": z, "t": t_out},
        fields={
            "omega": (w, "1/s", "angular velocity omega(t, r, z)"),
            "velocity": (cell.rc[None] * w, "m/s", "azimuthal velocity v_theta(t, r, z)"),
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
    slip_length: float | dict[str, float] = 0.0,
    corner_band: float | None = None,
    x0: NGFState | FloatArray | None = None,
    tol: float | None = None,
    solver: NewtonSolver | None = None,
    _check: bool = True,
) -> AxisymmetricFlowResult:
    """Steady NGF flow in a split-bottom cell (Fenistein & van Hecke 2003), axisymmetric r-z.

    A cylinder of radius ``R`` filled to depth ``H``; the outer wall and the bottom ring
    ``r > R_s`` turn at ``Omega``, the central disc ``r < R_s`` is fixed; free surface on top,
    ``r = 0`` is the axis. The split is a velocity jump like the corner of :func:`annular` and
    gets the same regularised band: the bottom's angular velocity rises from 0 to ``Omega``
    along the C^1 ramp over ``corner_band`` (default two mean grain diameters) centred on
    ``R_s`` (0: a sharp split). Other arguments and the result as in :func:`annular`
    (``torques`` has ``"outer"`` and ``"bottom"``).
    """
    for name, v in (("R", R), ("H", H), ("Omega", Omega), ("R_s", R_s)):
        check_positive(name, v)
    if not R_s < R:
        raise ParameterError("R_s", R_s, f"must be smaller than R = {R}")
    slv = _solver(solver, tol)
    band = _corner_band(corner_band, d, d_large, d_small, c)
    slips = {side: _slip(slip_length, side) for side in ("outer", "bottom")}

    def walls(rc: FloatArray, nz: int) -> dict[str, Wall | None]:
        if band > 0:
            ramp = 1.0 - corner_ramp((rc - (R_s - band / 2)) / band)
        else:
            ramp = (rc > R_s).astype(float)
        return {"inner": None, "outer": Wall(np.full(nz, Omega), slips["outer"]),
                "bottom": Wall(Omega * ramp, slips["bottom"])}

    problem = _SteadyAxisymmetric("split_bottom", (0.0, R), H, Omega, walls, band)
    return problem.solve(_gravity_material(params, G, rho_s, phi), (c, d, d_large, d_small),
                         g_bc or {}, nr, nz, slv, x0, check=_check)
