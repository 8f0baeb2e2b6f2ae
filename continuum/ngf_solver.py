"""Newton solver for the axisymmetric NGF problem (:class:`~continuum.ngf_cell.AxisymmetricCell`).

The solver holds the options; the problem (cell) is immutable; the state (:class:`NGFState`) is
returned with every solution and accepted as the warm start of the next solve.

Strategy: full Newton on ``[omega, ln g]`` with the cell's analytic sparse Jacobian (unknowns
interleaved per cell, minimum-degree ordering on :math:`J+J^T` with diagonal pivots, checked and
replaced by partially pivoted SuperLU if inaccurate) and a backtracking line search; if Newton
fails and ``fallback`` is on, a Picard stage (exact momentum solve for the current g / Newton on
g for the current velocity) followed by Newton with nonlinear elimination of omega and a final
plain-Newton polish. With ``project_momentum`` the converged angular velocity is replaced by the
exact solution of the (linear) momentum balance for the converged fluidity, so that the wall
torques balance to round-off (inner = outer + bottom) whatever the stopping tolerance; the
fluidity residual after the projection is reported. A failure raises
:class:`~continuum.errors.ConvergenceError` with the residual history.

The stopping test is the residual relative to each row's largest Jacobian entry (``tol``), or an
update test (a full Newton step that moves omega by < 1e-10 of the cell's angular-velocity scale
and ln g by < 1e-8 wherever g exceeds 1e-8 of its maximum; below that, g enters only through the
viscosity floor), which guards against residual noise in near-rigid zones.
"""

from __future__ import annotations

import time as _time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from numpy.typing import NDArray

from continuum.errors import ConvergenceError, ParameterError, check_positive
from continuum.ngf_cell import AxisymmetricCell, Transient

FloatArray = NDArray[np.float64]
#: ``jacobian(cell, x, R, transient) -> csc`` in the blocked ordering (a replacement Jacobian,
#: e.g. a finite-difference reference in the tests)
JacobianFn = Callable[[AxisymmetricCell, FloatArray, FloatArray, Any], sp.spmatrix]


@dataclass(frozen=True)
class NGFState:
    """Newton state of an axisymmetric NGF solution: ``omega`` and ``log_g``, both ``(nr, nz)``;
    pass it as ``x0`` to warm-start the next solve (same grid)."""

    omega: FloatArray
    log_g: FloatArray

    @property
    def x(self) -> FloatArray:
        return np.concatenate([self.omega.ravel(), self.log_g.ravel()])

    @property
    def shape(self) -> tuple[int, int]:
        return self.omega.shape  # type: ignore[return-value]

    @classmethod
    def from_x(cls, x: FloatArray, shape: tuple[int, int]) -> NGFState:
        n = shape[0] * shape[1]
        return cls(omega=x[:n].reshape(shape).copy(), log_g=x[n:].reshape(shape).copy())


def as_vector(x0: NGFState | FloatArray | None, shape: tuple[int, int]) -> FloatArray | None:
    """A warm start as the solver's vector (``None`` stays ``None``); checks the shape."""
    if x0 is None:
        return None
    x = x0.x if isinstance(x0, NGFState) else np.asarray(x0, dtype=float)
    if x.shape != (2 * shape[0] * shape[1],):
        raise ParameterError("x0", f"shape {x.shape}", f"warm start for a {shape} grid")
    return x.copy()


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


@dataclass(frozen=True)
class NewtonSolver:
    """Options of the NGF Newton solver.

    Parameters
    ----------
    tol
        Stopping tolerance on the residual relative to each row's Jacobian scale.
    max_iter
        Newton iterations per stage.
    max_log_step
        Largest change of ln g in one step (the step is scaled down to it).
    fallback
        Picard + eliminated Newton when plain Newton fails.
    project_momentum
        Replace the converged omega by the exact momentum solve for the converged g (torque
        balance to round-off).
    nested, nest_min
        The drivers warm-start a cold solve from the same problem on a grid coarser by 2 when
        ``min(nr, nz) >= nest_min``.
    jacobian
        Replacement Jacobian ``jacobian(cell, x, R, transient)`` (blocked ordering, solved with
        SuperLU); ``None`` uses the cell's analytic Jacobian with the interleaved fast LU.
    """

    tol: float = 1e-6
    max_iter: int = 60
    max_log_step: float = 5.0
    fallback: bool = True
    project_momentum: bool = True
    nested: bool = True
    nest_min: int = 40
    jacobian: JacobianFn | None = None

    def __post_init__(self) -> None:
        check_positive("tol", self.tol)
        check_positive("max_iter", self.max_iter)
        check_positive("max_log_step", self.max_log_step)

    # -- plain Newton
    def newton(
        self,
        cell: AxisymmetricCell,
        x0: FloatArray,
        *,
        transient: Transient | None = None,
        tol: float | None = None,
        max_iter: int | None = None,
        eliminate: bool = False,
    ) -> tuple[FloatArray, dict[str, Any]]:
        """Newton with line search from ``x0``; returns ``(x, info)`` with ``iterations``,
        ``residuals``, ``wall_s`` (and ``stop="update"`` for the update test)."""
        tol = self.tol if tol is None else tol
        max_iter = self.max_iter if max_iter is None else max_iter
        nr, nz = cell.shape
        n = nr * nz
        Om = max(abs(cell.omega_scale), 1e-300)
        x = x0.copy()
        R = cell.residual(x, transient)
        hist: list[float] = []
        t0 = _time.perf_counter()
        for it in range(max_iter):
            if self.jacobian is None:
                J, rmax = cell.jacobian(x, transient, interleaved=True, row_max=True)
                scale = 1.0 / np.maximum(rmax.reshape(n, 2).T.ravel(), 1e-300)
            else:
                J = sp.csc_matrix(self.jacobian(cell, x, R, transient))
                scale = 1.0 / np.maximum(abs(J).max(axis=1).toarray().ravel(), 1e-300)
            norm = float(np.max(np.abs(scale * R)))
            hist.append(norm)
            if norm < tol:
                return x, {"iterations": it, "residuals": hist, "wall_s": _time.perf_counter() - t0}
            try:
                dx = _solve_interleaved(J, -R) if self.jacobian is None else spla.spsolve(J, -R)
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
                xt[n:] = np.maximum(xt[n:], cell.s_min)
                # nonlinear elimination: omega exactly balanced for the trial fluidity, so that
                # rigid zones never see an unbalanced (noisy) strain rate
                if eliminate:
                    M, b = cell.omega_system(np.exp(xt[n:]).reshape(nr, nz))
                    xt[:n] = spla.spsolve(M.tocsc(), b)
                Rt = cell.residual(xt, transient)
                mt = float(np.linalg.norm(scale * Rt))
                if np.isfinite(mt) and mt < (1 - 1e-4 * alpha) * merit:
                    break
                alpha *= 0.5
            step = alpha * dx
            x, R = xt, Rt
            gx = x[n:]
            live = gx > gx.max() + np.log(1e-8)
            if (
                alpha == 1.0
                and np.max(np.abs(step[:n])) < 1e-10 * Om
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

    # -- Picard stage
    def picard(
        self, cell: AxisymmetricCell, x: FloatArray, *, sweeps: int = 60, tol: float = 1e-6
    ) -> tuple[FloatArray, list[float]]:
        """Alternate an exact momentum solve (omega | g) with a Newton solve of the fluidity
        equation (g | omega) until ln g changes by less than ``tol``."""
        nr, nz = cell.shape
        n = nr * nz
        x = x.copy()
        hist = []
        for _ in range(sweeps):
            M, b = cell.omega_system(np.exp(x[n:]).reshape(nr, nz))
            x[:n] = spla.spsolve(M.tocsc(), b)
            s_old = x[n:].copy()
            for _ in range(30):
                R = cell.residual(x)[n:]
                Jg = sp.csc_matrix(cell.jacobian(x)[n:, n:])
                ds = spla.spsolve(Jg, -R)
                big = float(np.max(np.abs(ds)))
                if big > self.max_log_step:
                    ds *= self.max_log_step / big
                x[n:] = np.maximum(x[n:] + ds, cell.s_min)
                if big < 1e-8:
                    break
            change = float(np.max(np.abs(x[n:] - s_old)))
            hist.append(change)
            if change < tol:
                break
        return x, hist

    # -- robust solve
    def solve(
        self,
        cell: AxisymmetricCell,
        x0: FloatArray | None = None,
        *,
        transient: Transient | None = None,
    ) -> tuple[FloatArray, dict[str, Any]]:
        """Solve from ``x0`` (default: :meth:`AxisymmetricCell.initial_guess`); Newton, then the
        fallback if enabled; then the momentum projection if enabled. ``info`` has
        ``iterations``, ``residuals``, ``fallback`` (if used), ``residual_projected``."""
        x0 = cell.initial_guess() if x0 is None else x0
        try:
            x, info = self.newton(cell, x0, transient=transient)
        except ConvergenceError as first:
            if not self.fallback or transient is not None:
                raise
            xp, ph = self.picard(cell, x0, sweeps=8, tol=1e-3)
            try:
                x, info = self.newton(cell, xp, eliminate=True)
            except ConvergenceError as second:
                raise ConvergenceError(
                    "NGF Newton, then Picard + Newton with elimination",
                    first.residuals + ph + second.residuals,
                    self.tol,
                ) from second
            info["fallback"] = "picard+elimination"
            # polish with plain Newton: the eliminated solve meets the tolerance with an omega
            # residual (~1e-7 of the row scale) that still moves the torque by ~1e-4
            try:
                x, pol = self.newton(cell, x, tol=1e-3 * self.tol, max_iter=10)
                info["residuals"] = info["residuals"] + pol["residuals"]
                info["iterations"] += pol["iterations"]
                info["fallback"] = "picard+elimination, Newton polish"
            except ConvergenceError:
                pass
        if self.project_momentum:
            x = self.project(cell, x)
            R = cell.residual(x, transient)
            n = R.size // 2
            _J, rmax = cell.jacobian(x, transient, interleaved=True, row_max=True)
            scale = 1.0 / np.maximum(rmax.reshape(n, 2).T.ravel(), 1e-300)
            info["residual_projected"] = float(np.max(np.abs(scale * R)))
        return x, info

    @staticmethod
    def project(cell: AxisymmetricCell, x: FloatArray) -> FloatArray:
        """``x`` with omega replaced by the exact momentum solution for its fluidity."""
        nr, nz = cell.shape
        n = nr * nz
        M, b = cell.omega_system(np.exp(x[n:]).reshape(nr, nz))
        out = x.copy()
        out[:n] = spla.splu(M.tocsc()).solve(b)
        return out
