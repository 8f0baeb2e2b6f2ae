"""Conservative finite-volume transport of the large-grain concentration.

Structure (py-pde style):

* physics: :class:`SegregationPDE` (flux law + grid + optional bulk velocity and flow fields)
  evaluates the discrete residual and its sparse Jacobian;
* solver: :class:`ImplicitSolver` (backward Euler or variable-step BDF2, Newton per step,
  banded solve in 1D, sparse LU otherwise) and :class:`ExplicitSolver` (forward Euler with a
  stability check);
* controller: :func:`run` (time loop, output times, steady-state stop);
* drivers: :func:`solve_segregation_1d`, :func:`solve_polydisperse_1d`,
  :func:`solve_segregation_2d`, :func:`steady_chute`.

Discretisation. For each interior face with cells L (low side) and R (high side)

.. math::

    F_f = \\sum_k \\Big[u_k^+\\big(q_k^+(c_L)+q_k^-(c_R)\\big)
          + u_k^-\\big(q_k^-(c_L)+q_k^+(c_R)\\big)\\Big]
          - D_f\\,\\frac{c_R-c_L}{\\delta_f},

the Engquist-Osher splitting of :math:`u_k q_k(c)` with :math:`q^+(c)=q(\\min(c,c^*))`,
:math:`q^-(c)=q(\\max(c,c^*))-q(c^*)` (monotone, so the implicit scheme keeps :math:`c\\in[0,1]`).
With ``scheme="hybrid"`` (default) faces whose Péclet number
:math:`|u_k|\\,\\max|q_k'|\\,\\delta_f/D_f\\le 2` use the central flux :math:`u_k q_k((c_L+c_R)/2)`
instead (second order, still monotone there). Walls are no-flux. Because every face flux enters
two cells with opposite signs, :math:`\\sum_i V_i c_i` is conserved to round-off by every Newton
iterate, not only at convergence.
"""

from __future__ import annotations

import copy
import time as _time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from numpy.typing import ArrayLike, NDArray
from scipy.linalg import solve_banded

from continuum.errors import ConvergenceError, ParameterError, check_concentration, check_positive
from continuum.fluxes import FaceTerms, FlowFields, FluxLaw, PolydisperseFlux
from continuum.grids import CartesianGrid2D, Grid1D, _FaceGrid
from continuum.results import SegregationResult

FloatArray = NDArray[np.float64]


# ----------------------------------------------------------------------------------------------
# physics
# ----------------------------------------------------------------------------------------------
def _eo_flux(
    u: FloatArray, shape: Any, cL: FloatArray, cR: FloatArray, central: NDArray[np.bool_] | None
):
    """Face flux and its derivatives with respect to cL and cR for one term ``u q(c)``."""
    cs = shape.cstar
    qs = shape.q(np.asarray(cs))
    up = np.maximum(u, 0.0)
    um = np.minimum(u, 0.0)
    qpL = shape.q(np.minimum(cL, cs))
    qmL = shape.q(np.maximum(cL, cs)) - qs
    qpR = shape.q(np.minimum(cR, cs))
    qmR = shape.q(np.maximum(cR, cs)) - qs
    dqL = shape.dq(cL)
    dqR = shape.dq(cR)
    F = up * (qpL + qmR) + um * (qmL + qpR)
    lowL = cL < cs
    lowR = cR < cs
    dFL = up * np.where(lowL, dqL, 0.0) + um * np.where(lowL, 0.0, dqL)
    dFR = up * np.where(lowR, 0.0, dqR) + um * np.where(lowR, dqR, 0.0)
    if central is not None and np.any(central):
        cm = 0.5 * (cL + cR)
        Fc = u * shape.q(cm)
        dFc = 0.5 * u * shape.dq(cm)
        F = np.where(central, Fc, F)
        dFL = np.where(central, dFc, dFL)
        dFR = np.where(central, dFc, dFR)
    return F, dFL, dFR


@dataclass
class SegregationPDE:
    """Physics of :math:`\\partial_t(\\kappa c) + \\nabla\\cdot(\\mathbf v c)
    + \\nabla\\cdot\\mathbf w^{\\rm l} = 0`.

    Parameters
    ----------
    grid
        A grid from :mod:`continuum.grids`.
    flux
        A :class:`~continuum.fluxes.FluxLaw`.
    flow
        :class:`~continuum.fluxes.FlowFields` for flow-dependent laws (drag, generalised).
    capacity
        :math:`\\kappa` per cell (default 1). The steady chute uses :math:`\\kappa=u(z)` with ``x``
        as the marching variable.
    bulk_velocity
        Normal bulk velocity on the interior faces ``(N_faces,)`` (discretely divergence-free;
        first-order upwind), or ``None``.
    boundary
        Inflow/outflow boundary faces: dict with ``cells`` (int array), ``area``, ``vn`` (outward
        normal velocity) and ``c_in`` (inflow concentration where ``vn < 0``).
    scheme
        ``"hybrid"`` (default), ``"upwind"`` or ``"central"`` (see module docstring).
    """

    grid: _FaceGrid
    flux: FluxLaw
    flow: FlowFields | None = None
    capacity: ArrayLike | None = None
    bulk_velocity: FloatArray | None = None
    boundary: dict[str, FloatArray] | None = None
    scheme: str = "hybrid"
    _terms: FaceTerms | None = field(default=None, init=False, repr=False)
    _central: list[Any] = field(default_factory=list, init=False, repr=False)

    def __post_init__(self) -> None:
        if self.scheme not in ("hybrid", "upwind", "central"):
            raise ParameterError("scheme", self.scheme, "one of 'hybrid', 'upwind', 'central'")
        cap = (
            np.ones(self.grid.n_cells)
            if self.capacity is None
            else np.asarray(self.capacity, float).ravel()
        )
        if cap.size != self.grid.n_cells or np.any(cap <= 0):
            raise ParameterError(
                "capacity", "shape or sign", f"need ({self.grid.n_cells},) values > 0"
            )
        self.cap_vol = cap * self.grid.volumes

    def update_coefficients(self, c: FloatArray) -> FaceTerms:
        """Evaluate (lag) the flux-law coefficients at state ``c``."""
        t = self.flux.face_terms(c, self.grid, self.flow)
        if np.any(t.diffusivity < 0):
            raise ParameterError("D", f"min {t.diffusivity.min():.3g}", "diffusivity must be >= 0")
        self._terms = t
        self._central = []
        for u, s in zip(t.velocities, t.shapes, strict=True):
            if self.scheme == "upwind":
                self._central.append(None)
            elif self.scheme == "central":
                self._central.append(np.ones(u.size, bool))
            else:
                with np.errstate(divide="ignore", invalid="ignore"):
                    pe = np.abs(u) * s.max_slope * self.grid.face_dist / t.diffusivity
                self._central.append(np.nan_to_num(pe, nan=0.0, posinf=np.inf) <= 2.0)
        return t

    def flux_divergence(
        self, c: FloatArray
    ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """Integrated net outflow per cell and the face-flux derivatives (dF/dcL, dF/dcR, F)."""
        g = self.grid
        t = self._terms if self._terms is not None else self.update_coefficients(c)
        L, R = g.face_left, g.face_right
        cL, cR = c[L], c[R]
        F = -t.diffusivity * (cR - cL) / g.face_dist
        dFL = t.diffusivity / g.face_dist
        dFR = -dFL.copy()
        for u, s, cen in zip(t.velocities, t.shapes, self._central, strict=True):
            f, a, b = _eo_flux(u, s, cL, cR, cen)
            F = F + f
            dFL = dFL + a
            dFR = dFR + b
        if self.bulk_velocity is not None:
            vn = self.bulk_velocity
            F = F + np.maximum(vn, 0) * cL + np.minimum(vn, 0) * cR
            dFL = dFL + np.maximum(vn, 0)
            dFR = dFR + np.minimum(vn, 0)
        A = g.face_area
        div = np.bincount(L, A * F, minlength=g.n_cells) - np.bincount(
            R, A * F, minlength=g.n_cells
        )
        return div, A * dFL, A * dFR, F

    def boundary_terms(self, c: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Net boundary outflow per cell and its diagonal derivative."""
        n = self.grid.n_cells
        if self.boundary is None:
            return np.zeros(n), np.zeros(n)
        b = self.boundary
        cells, area, vn = b["cells"], b["area"], b["vn"]
        out = np.where(vn > 0, vn * c[cells], vn * b["c_in"]) * area
        dout = np.where(vn > 0, vn, 0.0) * area
        return np.bincount(cells, out, minlength=n), np.bincount(cells, dout, minlength=n)

    def rhs(self, c: FloatArray) -> FloatArray:
        """:math:`dc/dt` (per cell)."""
        div, *_ = self.flux_divergence(c)
        bd, _ = self.boundary_terms(c)
        return -(div + bd) / self.cap_vol

    def jacobian_of_divergence(self, c: FloatArray) -> tuple[FloatArray, sp.csr_matrix]:
        g = self.grid
        div, aL, aR, _ = self.flux_divergence(c)
        bd, dbd = self.boundary_terms(c)
        L, R = g.face_left, g.face_right
        rows = np.concatenate([L, L, R, R, np.arange(g.n_cells)])
        cols = np.concatenate([L, R, L, R, np.arange(g.n_cells)])
        vals = np.concatenate([aL, aR, -aL, -aR, dbd])
        J = sp.csr_matrix((vals, (rows, cols)), shape=(g.n_cells, g.n_cells))
        return div + bd, J

    def banded_jacobian_of_divergence(self, c: FloatArray) -> tuple[FloatArray, FloatArray]:
        """:meth:`jacobian_of_divergence` of a 1D grid without open boundaries, as the
        ``(3, N)`` banded matrix of :func:`scipy.linalg.solve_banded` (``ab[1 + i - j, j] =
        J[i, j]``), built without a sparse matrix: face ``f`` joins cells ``f`` and ``f + 1``."""
        n = self.grid.n_cells
        div, aL, aR, _ = self.flux_divergence(c)
        ab = np.zeros((3, n))
        ab[0, 1:] = aR                    # J[f, f+1]
        ab[1, :-1] += aL                  # J[f, f]
        ab[1, 1:] -= aR                   # J[f+1, f+1]
        ab[2, :-1] = -aL                  # J[f+1, f]
        return div, ab


# ----------------------------------------------------------------------------------------------
# solvers
# ----------------------------------------------------------------------------------------------
#: the state before the current one and the step that led from it (BDF2's history); ``None``
#: at the first step
Previous = tuple[FloatArray, float] | None


@dataclass
class ImplicitSolver:
    """Backward Euler (``order=1``, bounded) or variable-step BDF2 (``order=2``) with Newton.

    Coefficients of the flux law are lagged (evaluated at the start of each step), so each step
    is a nonlinear problem only through the shapes :math:`q_k(c)`; Newton stops when the
    max-norm of the update is below ``tol``.
    """

    order: int = 1
    tol: float = 1e-12
    max_iter: int = 30

    def __post_init__(self) -> None:
        if self.order not in (1, 2):
            raise ParameterError("order", self.order, "1 (backward Euler) or 2 (BDF2)")

    def step(self, pde: SegregationPDE, c: FloatArray, dt: float,
             prev: Previous = None) -> FloatArray:
        pde.update_coefficients(c)
        V = pde.cap_vol
        if self.order == 2 and prev is not None and prev[1]:
            c_prev, dt_prev = prev
            w = dt / dt_prev
            a0, a1, a2 = (1 + 2 * w) / (1 + w), -(1 + w), w * w / (1 + w)
            hist = a1 * c + a2 * c_prev
        else:
            a0, hist = 1.0, -c
        x = c.copy()
        banded = pde.grid.ndim == 1 and pde.boundary is None
        hist_res = []
        for _ in range(self.max_iter):
            if banded:  # tridiagonal: no sparse matrix (it cost 3/4 of a 1D step)
                div, ab = pde.banded_jacobian_of_divergence(x)
                res = V * (a0 * x + hist) / dt + div
                ab[1] += V * a0 / dt
                dx = solve_banded((1, 1), ab, -res, overwrite_ab=True)
            else:
                div, J = pde.jacobian_of_divergence(x)
                res = V * (a0 * x + hist) / dt + div
                dx = spla.spsolve((J + sp.diags(V * a0 / dt)).tocsc(), -res)
            x = x + dx
            err = float(np.max(np.abs(dx)))
            hist_res.append(err)
            if err < self.tol or not np.isfinite(err):
                break
        if not (hist_res[-1] < max(self.tol, 1e-10)):
            raise ConvergenceError("implicit segregation step (Newton)", hist_res, self.tol)
        return x


@dataclass
class ExplicitSolver:
    """Forward Euler; refuses a time step beyond the stability limit

    .. math:: \\Delta t \\le \\Big[\\max_i \\frac{1}{V_i}\\sum_{f\\ni i}
              A_f\\Big(\\frac{2D_f}{\\delta_f}
              + \\sum_k|u_k|\\max|q_k'|\\Big)\\Big]^{-1}.
    """

    def stable_dt(self, pde: SegregationPDE, c: FloatArray) -> float:
        t = pde.update_coefficients(c)
        g = pde.grid
        rate = 2.0 * t.diffusivity / g.face_dist
        for u, s in zip(t.velocities, t.shapes, strict=True):
            rate = rate + np.abs(u) * s.max_slope
        if pde.bulk_velocity is not None:
            rate = rate + np.abs(pde.bulk_velocity)
        a = g.face_area * rate
        tot = np.bincount(g.face_left, a, minlength=g.n_cells) + np.bincount(
            g.face_right, a, minlength=g.n_cells
        )
        m = np.max(tot / pde.cap_vol)
        return float(np.inf if m == 0 else 1.0 / m)

    def step(self, pde: SegregationPDE, c: FloatArray, dt: float,
             prev: Previous = None) -> FloatArray:
        lim = self.stable_dt(pde, c)
        if dt > lim * (1 + 1e-12):
            raise ParameterError("dt", dt, f"explicit scheme is stable only for dt <= {lim:.4g}")
        return c + dt * pde.rhs(c)


# ----------------------------------------------------------------------------------------------
# controller
# ----------------------------------------------------------------------------------------------
def output_times(t_out: ArrayLike | int, t_end: float) -> FloatArray:
    """The output times of a driver: ``t_out`` equally spaced times in ``[0, t_end]`` when it is
    a number, else the times given."""
    return np.linspace(0.0, t_end, int(t_out)) if np.ndim(t_out) == 0 else np.asarray(t_out, float)


def _checked_times(t_out: FloatArray) -> FloatArray:
    t_out = np.asarray(t_out, dtype=float)
    if t_out.ndim != 1 or np.any(np.diff(t_out) < 0) or t_out[0] < 0:
        raise ParameterError("t_out", t_out, "output times must be non-negative and increasing")
    return t_out


@dataclass
class _Progress:
    """What both controllers (:func:`run`, :func:`run_adaptive`) keep of a run: time, accepted
    steps, the rate :math:`\\max|\\Delta c|/\\Delta t` after each, the steady stop, the initial
    mass and the wall clock."""

    mass0: float
    steady_tol: float | None
    t: float = 0.0
    steps: int = 0
    steady_at: float | None = None
    change: float = np.nan
    history: list[tuple[float, float]] = field(default_factory=list)
    t_start: float = field(default_factory=_time.perf_counter)

    def short_of(self, tk: float) -> bool:
        """Whether the run goes on toward the output time ``tk`` (not there, not steady)."""
        return self.t < tk - 1e-12 * max(1.0, abs(tk)) and self.steady_at is None

    def accept(self, h: float, change: float) -> None:
        """Count an accepted step of length ``h`` whose rate was ``change``."""
        self.t += h
        self.steps += 1
        self.change = change
        self.history.append((self.t, change))
        if self.steady_tol is not None and change < self.steady_tol:
            self.steady_at = self.t

    def info(self, pde: SegregationPDE, c: FloatArray, **counts: int) -> dict[str, Any]:
        """The ``info`` of a controller run (see :func:`run`); ``counts`` follow ``steps``."""
        return {
            "steps": self.steps,
            **counts,
            "wall_s": _time.perf_counter() - self.t_start,
            "steady_at": self.steady_at,
            "stopped_by": "t_end" if self.steady_at is None else "steady_tol",
            "rate_final": self.change,
            "rate_history": np.asarray(self.history, dtype=float).reshape(-1, 2),
            "mass_initial": self.mass0,
            "mass_final": float(np.sum(pde.cap_vol * c)),
        }


def run(
    pde: SegregationPDE,
    c0: FloatArray,
    *,
    t_out: FloatArray,
    dt: float,
    solver: ImplicitSolver | ExplicitSolver | None = None,
    update_flow: Callable[[FloatArray, float], FlowFields | None] | None = None,
    steady_tol: float | None = None,
    dt_growth: float = 1.0,
    dt_max: float | None = None,
) -> tuple[FloatArray, FloatArray, dict[str, Any]]:
    """Integrate from ``t=0`` and store the state at every ``t_out``.

    ``update_flow(c, t)`` (optional) returns new :class:`FlowFields` before each step (coupling).
    With ``steady_tol`` the run stops once :math:`\\max|\\Delta c|/\\Delta t <` ``steady_tol``; the
    last state is then stored for all remaining output times. ``dt_growth > 1`` multiplies the step
    after each step up to ``dt_max`` (useful to reach steady states).

    ``info`` holds ``steps``, ``wall_s``, ``steady_at`` (time of the steady stop, or ``None``),
    ``stopped_by`` (``"steady_tol"`` or ``"t_end"``), ``rate_final`` (the last step's
    :math:`\\max|\\Delta c|/\\Delta t`; for backward Euler this is the steady residual
    :math:`\\max|\\partial_t c|` at the new state), ``rate_history`` ``(steps, 2)`` = (t, rate)
    after every step, and the initial / final mass.
    """
    solver = solver or ImplicitSolver()
    t_out = _checked_times(t_out)
    check_positive("dt", dt)
    c = np.asarray(c0, dtype=float).ravel().copy()
    out = np.empty((t_out.size, c.size))
    prev: Previous = None
    progress = _Progress(float(np.sum(pde.cap_vol * c)), steady_tol)
    for k, tk in enumerate(t_out):
        while progress.short_of(tk):
            h = min(dt, tk - progress.t)
            if update_flow is not None:
                pde.flow = update_flow(c, progress.t)
            cn = solver.step(pde, c, h, prev)
            progress.accept(h, float(np.max(np.abs(cn - c))) / h)
            prev, c = (c, h), cn
            if h == dt and dt_growth != 1.0:
                dt = min(dt * dt_growth, dt_max or np.inf)
        out[k] = c
    return t_out, out, progress.info(pde, c)


def run_adaptive(
    pde: SegregationPDE,
    c0: FloatArray,
    *,
    t_out: FloatArray,
    tol: float,
    dt0: float | None = None,
    dt_max: float | None = None,
    steady_tol: float | None = None,
    max_steps: int = 200000,
) -> tuple[FloatArray, FloatArray, dict[str, Any]]:
    """Variable-step BDF2 with local error control (the controller behind the default time step
    of :func:`solve_segregation_1d`).

    Local error estimate (Milne's device): the quadratic extrapolation :math:`c^{\\rm p}`
    through the last three states has a local error :math:`h^3 c^{(3)}` and BDF2 one of
    :math:`-\\tfrac29 h^3 c^{(3)}` (constant steps), so
    :math:`e \\approx \\tfrac{2}{11}\\max|c^{n+1}-c^{\\rm p}|`. A step is accepted when
    :math:`e \\le` ``tol`` :math:`\\cdot h / t_{\\rm end}` (error per unit step, so that the global
    time error stays near ``tol``) and when it keeps :math:`c` in :math:`[-10^{-10}, 1+10^{-10}]`
    (BDF2 is not monotone); the next step is :math:`h\\,\\min(2, \\max(0.2, 0.9 (\\ldots)^{1/3}))`.
    The first two steps (backward Euler, then BDF2) use ``dt0`` (default :math:`10^{-4}
    t_{\\rm end}`). ``info`` as :func:`run`, plus ``rejected``.
    """
    t_out = _checked_times(t_out)
    check_positive("tol", tol)
    t_end = float(t_out[-1]) if t_out[-1] > 0 else 1.0
    solver = ImplicitSolver(order=2)
    c = np.asarray(c0, dtype=float).ravel().copy()
    out = np.empty((t_out.size, c.size))
    h = float(dt0 or 1e-4 * t_end)
    hmax = float(dt_max or t_end / 10)
    hist_c: list[FloatArray] = []  # previous states (newest last)
    hist_h: list[float] = []
    rejected = 0
    progress = _Progress(float(np.sum(pde.cap_vol * c)), steady_tol)
    for k, tk in enumerate(t_out):
        while progress.short_of(tk):
            if progress.steps + rejected > max_steps:
                raise ConvergenceError("adaptive BDF2 (step limit)", [h], tol)
            hs = min(h, tk - progress.t)
            cn = solver.step(pde, c, hs, (hist_c[-1], hist_h[-1]) if hist_c else None)
            bounded = cn.min() >= -1e-10 and cn.max() <= 1 + 1e-10
            fac = 1.0
            err, allowed = 0.0, 1.0
            if len(hist_c) >= 2:
                # quadratic extrapolation through the states at -(h1 + h2), -h1, 0 to hs
                c1, c2 = hist_c[-1], hist_c[-2]
                h1, h2 = hist_h[-1], hist_h[-2]
                a, b, x = -(h1 + h2), -h1, hs
                w2 = (x - b) * x / ((a - b) * a)
                w1 = (x - a) * x / ((b - a) * b)
                w0 = (x - a) * (x - b) / (a * b)
                pred = w2 * c2 + w1 * c1 + w0 * c
                err = 2.0 / 11.0 * float(np.max(np.abs(cn - pred)))
                allowed = tol * hs / t_end
                fac = 0.9 * (allowed / max(err, 1e-300)) ** (1.0 / 3.0)
            if (err > allowed or not bounded) and hs > 1e-14 * t_end:
                rejected += 1
                h = hs * (0.5 if not bounded else min(0.9, max(0.2, fac)))
                continue
            progress.accept(hs, float(np.max(np.abs(cn - c))) / hs)
            hist_c = [*hist_c[-1:], c]
            hist_h = [*hist_h[-1:], hs]
            c = cn
            if hs == h or fac < 1.0:
                h = min(hmax, hs * min(2.0, max(0.2, fac)))
        out[k] = c
    info = progress.info(pde, c, rejected=rejected)
    return t_out, out, info


def result_on_grid(grid: _FaceGrid, t: FloatArray, c: FloatArray, *, meta: dict[str, Any],
                   info: dict[str, Any] | None = None, length: str = "m",
                   t_units: str | None = None,
                   extra: dict[str, tuple[FloatArray, str, str]] | None = None
                   ) -> SegregationResult:
    """The result of a run on ``grid``: the cell centres named by the grid's axes (in
    ``length``), ``c`` as ``(n_t, *grid.shape)`` (a controller's ``(n_t, n_cells)`` reshaped;
    a per-species ``(n_t, n, N)`` kept), ``t_units`` where ``t`` is not a time."""
    c = np.asarray(c)
    units = dict.fromkeys(grid.axes, length) | ({} if t_units is None else {"t": t_units})
    return SegregationResult(
        coords=dict(zip(grid.axes, grid.centres, strict=True)), t=t,
        c=c.reshape(c.shape[0], *grid.shape) if c.ndim == 2 else c, units=units,
        info={} if info is None else info, meta=meta, extra={} if extra is None else extra,
    )  # fmt: skip


# ----------------------------------------------------------------------------------------------
# drivers
# ----------------------------------------------------------------------------------------------
def solve_segregation_1d(
    z: ArrayLike,
    c0: ArrayLike,
    *,
    flux: FluxLaw,
    t_end: float,
    t_out: ArrayLike | int = 11,
    diffusivity: ArrayLike | None = None,
    flow: FlowFields | None = None,
    dt: float | None = None,
    order: int = 1,
    scheme: str = "hybrid",
    explicit: bool = False,
    steady_tol: float | None = None,
    dt_growth: float = 1.0,
    units: str = "m",
    time_tol: float | None = None,
) -> SegregationResult:
    """Time-dependent 1D segregation through the depth with no-flux base and surface.

    .. math::

        \\frac{\\partial c}{\\partial t}
        + \\frac{\\partial}{\\partial z}\\Big[\\sum_k u_k q_k(c)\\Big]
        = \\frac{\\partial}{\\partial z}\\Big(D\\frac{\\partial c}{\\partial z}\\Big),\\qquad
        w^{\\rm l}=0 \\text{ at both walls}.

    Parameters
    ----------
    z
        Cell centres ``(N,)``, uniformly spaced, increasing upward (length units ``units``).
    c0
        Initial large-grain concentration ``(N,)`` in [0, 1] (e.g. a DEM profile).
    flux
        A flux-law object, e.g. ``QuadraticFlux(S=..., D=...)``; S and D may be arrays over z.
    t_end
        Final time (time units consistent with S and D).
    t_out
        Output times (array) or a number of equally spaced outputs in [0, t_end].
    diffusivity
        If given, overrides the law's ``D`` (kept for the campaign-stage interface).
    flow
        Flow fields for flow-dependent laws.
    dt
        Time step. Default (implicit): chosen from the error by :func:`run_adaptive`
        (variable-step BDF2, local error control, ``time_tol``), so that the time error stays
        below the spatial one; explicit: 0.9 of the stability limit.
    order
        With a given ``dt``: 1 backward Euler (bounded); 2 BDF2 (second order, not guaranteed
        bounded).
    time_tol
        Target of the default adaptive step (the global time error comes out near 0.15 of it,
        max-norm in c); default :math:`10\\,(\\Delta z/H)^2`, so that the time error is about
        :math:`1.5(\\Delta z/H)^2`, the size of the second-order spatial error (Pe = 60 on 200
        cells: time error 4e-5 against a spatial error 3e-4, where ``t_end/400``
        backward-Euler steps give 1.2e-3).
    explicit
        Forward Euler; a ``dt`` beyond the stability limit raises :class:`ParameterError`.
    steady_tol, dt_growth
        Stop at steady state / grow the step geometrically (see :func:`run`).
    """
    grid = Grid1D.from_centres(np.asarray(z, dtype=float))
    c0 = np.asarray(c0, dtype=float)
    if c0.shape != (grid.n_cells,):
        raise ParameterError("c0", f"shape {c0.shape}", f"must have shape ({grid.n_cells},) like z")
    check_concentration("c0", c0)
    check_positive("t_end", t_end)
    if diffusivity is not None:
        flux = copy.copy(flux)
        check_positive("diffusivity", diffusivity, strict=False)
        flux.D = diffusivity  # type: ignore[attr-defined]
    times = output_times(t_out, t_end)
    pde = SegregationPDE(grid=grid, flux=flux, flow=flow, scheme=scheme)
    solver: ImplicitSolver | ExplicitSolver | None = None
    if explicit:
        solver = ExplicitSolver()
        if dt is None:
            dt = 0.9 * solver.stable_dt(pde, c0)
    elif dt is not None:
        solver = ImplicitSolver(order=order)
    label: int | str = order
    if solver is None:  # implicit, step chosen from the error
        H = float(grid.faces[0][-1] - grid.faces[0][0])
        tol = 10.0 * (grid.dz / H) ** 2 if time_tol is None else time_tol
        t, c, info = run_adaptive(
            pde, c0, t_out=times, tol=tol, dt_max=t_end / 10, steady_tol=steady_tol
        )
        info["time_tol"] = tol
        label = "adaptive BDF2"
    else:
        assert dt is not None
        t, c, info = run(
            pde,
            c0,
            t_out=times,
            dt=dt,
            solver=solver,
            steady_tol=steady_tol,
            dt_growth=dt_growth,
            dt_max=t_end / 10,
        )
    return result_on_grid(grid, t, c, info=info, length=units,
                          meta={"flux": type(flux).__name__, "scheme": scheme, "order": label})


# deliberate: public keyword signature of a driver, as solve_segregation_1d (callers use names)
def solve_polydisperse_1d(
    z: ArrayLike,
    phi0: ArrayLike,
    *,
    flux: PolydisperseFlux,
    t_end: float,
    t_out: ArrayLike | int = 11,
    dt: float | None = None,
    tol: float = 1e-12,
    max_iter: int = 30,
    scheme: str = "hybrid",
) -> SegregationResult:
    """n-class segregation (Gray 2018; Gray & Ancey 2011 additive form) with backward Euler
    and Newton.

    Face flux of class :math:`\\nu` with the pair :math:`\\mu` (``scheme="upwind"``):
    :math:`S_{\\nu\\mu}\\phi^\\nu_L\\phi^\\mu_R` if :math:`S_{\\nu\\mu}>0` (rising class taken
    from below), :math:`S_{\\nu\\mu}\\phi^\\nu_R\\phi^\\mu_L` otherwise; this is antisymmetric in
    :math:`(\\nu,\\mu)` so :math:`\\sum_\\nu F^\\nu=0` exactly, and monotone, so every
    :math:`\\phi^\\nu` stays in [0, 1], but first order in space. With ``scheme="hybrid"``
    (default) the faces are central, :math:`S_{\\nu\\mu}\\bar\\phi^\\nu\\bar\\phi^\\mu` with
    :math:`\\bar\\phi = (\\phi_L+\\phi_R)/2` (second order, still antisymmetric), wherever the cell
    Péclet number :math:`\\max|S_{\\nu\\mu}|\\,\\Delta z/D \\le 2` (the same switch as the
    bidisperse scheme), and upwind elsewhere.
    ``phi0`` has shape ``(n, N)``; the result's ``c`` has shape ``(n_t, n, N)``.
    """
    grid = Grid1D.from_centres(np.asarray(z, dtype=float))
    phi = np.asarray(phi0, dtype=float)
    n = flux.n_species
    N = grid.n_cells
    if phi.shape != (n, N):
        raise ParameterError("phi0", f"shape {phi.shape}", f"must have shape ({n}, {N})")
    check_concentration("phi0", phi)
    if not np.allclose(phi.sum(axis=0), 1.0, atol=1e-12):
        raise ParameterError(
            "phi0", "sum over classes != 1", "volume fractions must sum to 1 (Gray 2018)"
        )
    if scheme not in ("hybrid", "upwind"):
        raise ParameterError("scheme", scheme, "'hybrid' or 'upwind'")
    S = np.asarray(flux.S)
    h = grid.dz
    central = scheme == "hybrid" and float(np.abs(S).max()) * h <= 2.0 * flux.D
    times = output_times(t_out, t_end)
    dt = dt or t_end / 400.0
    out = np.empty((times.size, n, N))
    t = 0.0

    def face_flux(x: FloatArray):
        L, R = x[:, :-1], x[:, 1:]
        F = np.zeros((n, N - 1))
        dL = np.zeros((n, n, N - 1))  # dF_nu / dphi^m_L
        dR = np.zeros((n, n, N - 1))
        if central:
            m = 0.5 * (L + R)
            Sm = np.einsum("ab,bf->af", S, m)  # sum_b S_ab m_b
            F += m * Sm
            for a in range(n):
                dL[a, a] += 0.5 * Sm[a]
                dL[a] += 0.5 * S[a][:, None] * m[a][None, :]
            dR += dL
        for a in range(n):
            for b in range(n):
                s = 0.0 if central else S[a, b]
                if s > 0:
                    F[a] += s * L[a] * R[b]
                    dL[a, a] += s * R[b]
                    dR[a, b] += s * L[a]
                elif s < 0:
                    F[a] += s * R[a] * L[b]
                    dR[a, a] += s * L[b]
                    dL[a, b] += s * R[a]
            F[a] -= flux.D * (R[a] - L[a]) / h
            dL[a, a] += flux.D / h
            dR[a, a] -= flux.D / h
        return F, dL, dR

    idx = np.arange(n * N).reshape(n, N)
    for k, tk in enumerate(times):
        while t < tk - 1e-12 * max(1.0, tk):
            st = min(dt, tk - t)
            x = phi.copy()
            hist = []
            for _ in range(max_iter):
                F, dL, dR = face_flux(x)
                res = (x - phi) * h / st
                res[:, :-1] += F
                res[:, 1:] -= F
                rows, cols, vals = [idx.ravel()], [idx.ravel()], [np.full(n * N, h / st)]
                for a in range(n):
                    for b in range(n):
                        for sign, rsl in ((1.0, slice(0, -1)), (-1.0, slice(1, None))):
                            rows += [idx[a, rsl], idx[a, rsl]]
                            cols += [idx[b, :-1], idx[b, 1:]]
                            vals += [sign * dL[a, b], sign * dR[a, b]]
                J = sp.csc_matrix(
                    (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                    shape=(n * N, n * N),
                )
                dx = spla.spsolve(J, -res.ravel()).reshape(n, N)
                x += dx
                hist.append(float(np.abs(dx).max()))
                if hist[-1] < tol:
                    break
            if hist[-1] >= max(tol, 1e-10):
                raise ConvergenceError("polydisperse implicit step (Newton)", hist, tol)
            phi = x
            t += st
        out[k] = phi
    return result_on_grid(grid, times, out, meta={"flux": "PolydisperseFlux", "n_species": n})


def _chute_boundary(grid: CartesianGrid2D, u_in: FloatArray, u_out: FloatArray, c_in: FloatArray):
    nx, nz = grid.shape
    idx = np.arange(grid.n_cells).reshape(nx, nz)
    dz = grid.spacing[1]
    cells = np.concatenate([idx[0], idx[-1]])
    area = np.concatenate([dz, dz])
    vn = np.concatenate([-u_in, u_out])
    cin = np.concatenate([c_in, np.zeros(nz)])
    return {"cells": cells, "area": area, "vn": vn, "c_in": cin}


def solve_segregation_2d(
    grid: CartesianGrid2D,
    c0: ArrayLike,
    *,
    flux: FluxLaw,
    u: Callable[[FloatArray, FloatArray], FloatArray],
    t_end: float,
    t_out: ArrayLike | int = 11,
    c_in: ArrayLike | None = None,
    dt: float | None = None,
    steady_tol: float | None = None,
    dt_growth: float = 1.0,
    scheme: str = "hybrid",
) -> SegregationResult:
    """Time-dependent segregation in (x, z) with a prescribed downslope velocity ``u(x, z)``.

    The bulk flow is :math:`(u(z), 0)` evaluated on the x-faces (so discretely divergence-free);
    inflow at ``x = x0`` carries ``c_in(z)`` ``(nz,)``, the outflow at ``x = x1`` is free; the base
    and surface are no-flux. Segregation and diffusion act along z (Gray 2018, eq. 7).
    ``c`` in the result has shape ``(n_t, nx, nz)``.
    """
    c0 = np.asarray(c0, dtype=float).reshape(grid.shape)
    check_concentration("c0", c0)
    nz = grid.shape[1]
    zc = grid.centres[1]
    zmask = grid.face_axis == 0
    un = np.zeros(grid.face_left.size)
    un[zmask] = u(grid.face_pos[zmask], zc[grid.face_right[zmask] % nz])
    if np.any(un < 0):
        raise ParameterError(
            "u", "negative values", "the downslope velocity must be >= 0 (inflow at x0)"
        )
    x0, x1 = grid.faces[0][0], grid.faces[0][-1]
    u_in = u(np.full(nz, x0), zc)
    u_out = u(np.full(nz, x1), zc)
    cin = np.asarray(c_in if c_in is not None else c0[0], dtype=float)
    check_concentration("c_in", cin)
    bnd = _chute_boundary(grid, u_in, u_out, cin)
    pde = SegregationPDE(grid=grid, flux=flux, bulk_velocity=un, boundary=bnd, scheme=scheme)
    times = output_times(t_out, t_end)
    t, c, info = run(
        pde,
        c0.ravel(),
        t_out=times,
        dt=dt or t_end / 200.0,
        steady_tol=steady_tol,
        dt_growth=dt_growth,
        dt_max=t_end / 5,
    )
    return result_on_grid(grid, t, c, info=info, meta={"flux": type(flux).__name__})


def steady_chute(
    z: ArrayLike,
    c_in: ArrayLike,
    *,
    flux: FluxLaw,
    u: ArrayLike,
    x: ArrayLike,
    scheme: str = "hybrid",
    substeps: int = 1,
) -> SegregationResult:
    """Steady chute with inflow:
    :math:`u(z)\\,\\partial_x c + \\partial_z F = \\partial_z(D\\partial_z c)`.

    For a bulk velocity :math:`(u(z), 0)` the steady problem is parabolic in x, so it is marched
    downstream with backward Euler in x (capacity :math:`u(z)`); ``x`` are the stations where the
    profile is stored (``c`` of shape ``(n_x, N)``, stored in the result's ``t`` slot as ``x``).
    """
    grid = Grid1D.from_centres(np.asarray(z, dtype=float))
    uu = np.broadcast_to(np.asarray(u, dtype=float), (grid.n_cells,)).copy()
    check_positive("u", uu)
    c_in = np.asarray(c_in, dtype=float)
    check_concentration("c_in", c_in)
    pde = SegregationPDE(grid=grid, flux=flux, capacity=uu, scheme=scheme)
    xs = np.asarray(x, dtype=float)
    dx = float(np.min(np.diff(xs))) / max(1, int(substeps)) if xs.size > 1 else float(xs[0])
    xo, c, info = run(pde, c_in, t_out=xs, dt=dx)
    return result_on_grid(grid, xo, c, info=info, t_units="m (x station)",
                          meta={"flux": type(flux).__name__, "kind": "steady chute, x-marching"})


def mass(result: SegregationResult, volumes: Sequence[float] | None = None) -> FloatArray:
    """Total large-grain volume per output (sum over cells, uniform cells)."""
    c = result.c.reshape(result.c.shape[0], -1)
    return c.sum(axis=1) if volumes is None else c @ np.asarray(volumes)
