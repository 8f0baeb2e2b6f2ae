"""Axisymmetric NGF cell: geometry, boundary conditions and the discretised problem.

An :class:`AxisymmetricCell` is the "PDE" of the axisymmetric NGF solvers (in the sense of
py-pde's split of PDE and solver): it holds the grid, the lithostatic pressure, the mean grain
diameter, the rheology (any :class:`~continuum.rheology.NGFParams` subclass) and the boundary
conditions, and evaluates the residual of the coupled azimuthal momentum / fluidity equations and
its exact Jacobian. It is immutable; the Newton solver with its options and state lives in
:mod:`continuum.ngf_solver`.

Unknowns: angular velocity :math:`\\omega = v_\\theta / r` and :math:`s = \\ln g` in each cell
(blocked ordering ``[omega, ln g]``, each ``(nr, nz)`` raveled C-order).

.. math::

    \\frac{\\partial}{\\partial r}\\big(r^3\\eta\\,\\partial_r\\omega\\big)
    + r^3\\frac{\\partial}{\\partial z}\\big(\\eta\\,\\partial_z\\omega\\big) = 0,\\qquad
    \\eta = \\frac{P}{g + g_f},\\qquad \\dot\\gamma = r|\\nabla\\omega|,\\qquad
    \\mu = \\frac{\\dot\\gamma}{g + g_f},

    A^2\\bar d^2\\nabla^2 g - K(\\mu)\\,(g - g_{\\rm loc}(\\mu, P)) = 0 .

Walls (:class:`Wall`) prescribe the wall's angular velocity along a side with an optional
Navier slip length :math:`\\ell`: the material's angular velocity at the wall face
:math:`\\omega_f` obeys :math:`|\\omega_{\\rm wall}-\\omega_f|\\,r = \\ell\\,\\dot\\gamma_n`, where
:math:`\\dot\\gamma_n = r|\\partial_n\\omega|` is the shear rate at the wall. With the one-sided
difference over half a cell this is a resistance in series: the wall conductance uses the
distance :math:`\\Delta/2 + \\ell` instead of :math:`\\Delta/2`, and the ghost value of the shear
rate uses :math:`\\omega_f = \\omega_0 + \\theta(\\omega_{\\rm wall} - \\omega_0)`,
:math:`\\theta = (\\Delta/2)/(\\Delta/2+\\ell)`; :math:`\\ell = 0` is no slip. A side without a
wall (``None``) is stress-free; the top is a free surface; ``r0 = 0`` is the axis.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.sparse as sp
from numpy.typing import ArrayLike, NDArray

from continuum.errors import ParameterError, check_positive
from continuum.grids import AxisymmetricGrid
from continuum.rheology import NGFParams

FloatArray = NDArray[np.float64]
Transient = tuple[FloatArray, float, FloatArray]
#: fluidity floor in the viscosity, relative to the velocity scale (angular velocity) of the cell
G_FLOOR = 1e-10
_SIDES = ("inner", "outer", "bottom")
_OFFSETS = ((0, 0), (1, 0), (-1, 0), (0, 1), (0, -1))


@dataclass(frozen=True)
class Wall:
    """A wall along one side: its angular velocity at the side's cells ``(n_side,)`` (rad/time)
    and a Navier slip length ``slip_length`` (length, >= 0; 0 = no slip)."""

    omega: FloatArray
    slip_length: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "omega", np.asarray(self.omega, dtype=float))
        check_positive("slip_length", self.slip_length, strict=False)
        if not np.all(np.isfinite(self.omega)):
            raise ParameterError("omega", "non-finite", "wall angular velocities must be finite")


def _as_wall(side: str, bc: Any) -> Wall | None:
    if bc is None or isinstance(bc, Wall):
        return bc
    return Wall(np.asarray(bc, dtype=float))


@dataclass(frozen=True, eq=False)
class AxisymmetricCell:
    """The discretised axisymmetric NGF problem on an (r, z) grid (immutable).

    Parameters
    ----------
    grid
        :class:`~continuum.grids.AxisymmetricGrid` (uniform).
    P, dbar
        Pressure and mean grain diameter at the cells ``(nr, nz)``.
    rheology
        :class:`~continuum.rheology.NGFParams` or a subclass (the cooperativity law).
    rho_s
        Grain density.
    walls
        ``{"inner", "outer", "bottom"}`` -> :class:`Wall` (or an array of wall angular
        velocities, no slip) or ``None`` (stress-free).
    g_bc
        Fluidity BC per side ``"inner", "outer", "bottom", "top"``: ``("neumann", 0.0)`` or
        ``("dirichlet", value)``.
    omega_scale
        Angular-velocity scale (the driving wall's); sets the regularisations below.
    g_floor, g_ref, s_min
        Viscosity floor :math:`g_f` (default ``1e-10 * omega_scale``: regularises rigid zones,
        effect on velocities O(g_f * length)), the fluidity-row scale :math:`g_{\\rm ref}`
        (default ``1e-3 * omega_scale``: rows are divided by :math:`g + g_{\\rm ref}`) and the
        lower bound of ln g (default ``ln(1e-60 * omega_scale)``).
    kink_eps
        Smoothing of :math:`|\\mu-\\mu_s|` in K (0: none).
    """

    grid: AxisymmetricGrid
    P: FloatArray
    dbar: FloatArray
    rheology: NGFParams
    rho_s: float
    walls: dict[str, Wall | None]
    g_bc: dict[str, tuple[str, float]]
    omega_scale: float = 1.0
    g_floor: float | None = None
    g_ref: float | None = None
    s_min: float | None = None
    kink_eps: float = 0.0
    _c: dict[Any, Any] = field(default_factory=dict, init=False, repr=False)

    def __post_init__(self) -> None:
        sa = object.__setattr__
        sa(self, "walls", {s: _as_wall(s, self.walls.get(s)) for s in _SIDES})
        sa(self, "g_bc", {s: self.g_bc.get(s, ("neumann", 0.0)) for s in (*_SIDES, "top")})
        if self.g_floor is None:
            sa(self, "g_floor", G_FLOOR * self.omega_scale)
        if self.g_ref is None:
            sa(self, "g_ref", 1e-3 * self.omega_scale)
        if self.s_min is None:
            sa(self, "s_min", float(np.log(1e-60 * self.omega_scale)))
        g = self.grid
        nr, nz = g.shape
        for side, n_side in (("inner", nz), ("outer", nz), ("bottom", nr)):
            w = self.walls[side]
            if w is not None and w.omega.shape != (n_side,):
                raise ParameterError(
                    f"walls[{side!r}].omega", f"shape {w.omega.shape}", f"must be ({n_side},)"
                )
        if self.walls["inner"] is not None and g.faces[0][0] == 0:
            raise ParameterError("walls['inner']", "a wall", "r0 = 0 is the axis: use None")
        rf, zf = g.faces
        dr, dz = float(rf[1] - rf[0]), float(zf[1] - zf[0])
        c = self._c
        c["dr"], c["dz"] = dr, dz
        c["rc"] = g.centres[0][:, None] * np.ones((1, nz))
        c["wr"] = (rf[1:-1] ** 3 * dz / dr)[:, None] * np.ones((1, nz))
        ring4 = (rf[1:] ** 4 - rf[:-1] ** 4) / 4.0
        c["wz"] = (ring4 / dz)[:, None] * np.ones((1, nz - 1))
        # wall conductances (per radian) with the slip length in series, ghost factors kappa:
        # d(ghost omega)/d(omega_0) = 1 - 2 theta (no slip -1, stress-free +1)
        geo = {
            "inner": (rf[0] ** 3 * dz, dr),
            "outer": (rf[-1] ** 3 * dz, dr),
            "bottom": (ring4, dz),
        }
        for side, (num, h) in geo.items():
            w = self.walls[side]
            if w is None:
                c["wall_w", side], c["theta", side] = 0.0, 0.0
                continue
            c["wall_w", side] = num / (h / 2 + w.slip_length)
            c["theta", side] = (h / 2) / (h / 2 + w.slip_length)
        ring2 = (rf[1:] ** 2 - rf[:-1] ** 2) / 2.0
        c["vol"] = ring2[:, None] * dz * np.ones((1, nz))
        c["ar"] = (rf[1:-1] * dz / dr)[:, None] * np.ones((1, nz))
        c["az"] = (ring2 / dz)[:, None] * np.ones((1, nz - 1))
        c["g_area"] = {
            "inner": rf[0] * dz / (dr / 2),
            "outer": rf[-1] * dz / (dr / 2),
            "bottom": ring2 / (dz / 2),
            "top": ring2 / (dz / 2),
        }
        p = self.rheology
        c["mu_cap"] = p.mu_2 - 1e-6 * (p.mu_2 - p.mu_s)

    # -- geometry
    @property
    def shape(self) -> tuple[int, int]:
        return self.grid.shape

    @property
    def rc(self) -> FloatArray:
        """Cell-centre radius broadcast to ``(nr, nz)``."""
        return self._c["rc"]

    @property
    def mu_cap(self) -> float:
        return self._c["mu_cap"]

    @property
    def volumes(self) -> FloatArray:
        return self._c["vol"]

    def _slices(self):
        return {
            "inner": (0, slice(None)),
            "outer": (-1, slice(None)),
            "bottom": (slice(None), 0),
            "top": (slice(None), -1),
        }

    def _kappa(self, side: str) -> float:
        return 1.0 if self.walls[side] is None else 1.0 - 2.0 * self._c["theta", side]

    # -- fields
    def _ghost_grad(self, w: FloatArray) -> tuple[FloatArray, FloatArray]:
        nr, nz = w.shape
        c = self._c
        gr = np.empty((nr + 2, nz))
        gr[1:-1] = w
        gz = np.empty((nr, nz + 2))
        gz[:, 1:-1] = w
        for side, dst, src in (
            ("inner", (0, slice(None)), w[0]),
            ("outer", (-1, slice(None)), w[-1]),
            ("bottom", (slice(None), 0), w[:, 0]),
        ):
            wall = self.walls[side]
            ghost = src if wall is None else src + 2.0 * c["theta", side] * (wall.omega - src)
            (gz if side == "bottom" else gr)[dst] = ghost
        gz[:, -1] = w[:, -1]
        return (gr[2:] - gr[:-2]) / (2 * c["dr"]), (gz[:, 2:] - gz[:, :-2]) / (2 * c["dz"])

    def shear_rate(self, w: FloatArray) -> FloatArray:
        """:math:`\\dot\\gamma = r|\\nabla\\omega|` at the cells ``(nr, nz)``."""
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
        c = self._c
        out = np.zeros_like(g)
        fr = c["ar"] * (g[1:] - g[:-1])
        out[:-1] += fr
        out[1:] -= fr
        fz = c["az"] * (g[:, 1:] - g[:, :-1])
        out[:, :-1] += fz
        out[:, 1:] -= fz
        for side, sl in self._slices().items():
            kind, val = self.g_bc[side]
            if kind == "dirichlet" and not (side == "inner" and self.grid.faces[0][0] == 0):
                out[sl] += c["g_area"][side] * (val - g[sl])
        return out / c["vol"]

    def split(self, x: FloatArray) -> tuple[FloatArray, FloatArray]:
        nr, nz = self.shape
        n = nr * nz
        return x[:n].reshape(nr, nz), x[n:].reshape(nr, nz)

    # -- residual
    def residual(self, x: FloatArray, transient: Transient | None = None) -> FloatArray:
        """Residual ``[R_omega, R_g]`` (``2 nr nz``). ``transient = (t0, dt, g_old)`` adds the
        backward-Euler term :math:`-t_0 (g - g^{\\rm old})/\\Delta t` to the fluidity equation."""
        c = self._c
        w, s = self.split(x)
        g = np.exp(np.clip(s, -700, 700))
        P = self.P
        gr = g + self.g_floor
        fl = gr / P  # 1/eta
        Rw = np.zeros(w.shape)
        fr = c["wr"] * (2.0 / (fl[1:] + fl[:-1])) * (w[1:] - w[:-1])
        Rw[:-1] += fr
        Rw[1:] -= fr
        fz = c["wz"] * (2.0 / (fl[:, 1:] + fl[:, :-1])) * (w[:, 1:] - w[:, :-1])
        Rw[:, :-1] += fz
        Rw[:, 1:] -= fz
        eta = 1.0 / fl
        for side, sl in self._slices().items():
            wall = self.walls.get(side)
            if wall is not None:
                Rw[sl] += c["wall_w", side] * eta[sl] * (wall.omega - w[sl])
        gd = self.shear_rate(w)
        mu = np.minimum(gd / gr, self.mu_cap)
        p = self.rheology
        K = p.K(mu, self.kink_eps)
        gloc = p.g_loc(mu, P, self.dbar, self.rho_s)
        # scaled by 1/(g + g_ref): same roots, linear in g where g << g_ref, O(1) rows where
        # g >> g_ref
        Ng = p.A**2 * self.dbar**2 * self.laplacian(g) - K * (g - gloc)
        if transient is not None:
            t0, dt, g_old = transient
            Ng = Ng - t0 * (g - g_old) / dt
        Rg = Ng / (g + self.g_ref)
        return np.concatenate([Rw.ravel(), Rg.ravel()])

    # -- analytic Jacobian (exact derivatives of residual, fixed 5-point sparsity pattern)
    def _pattern(self, interleaved: bool):
        """COO -> CSC map of the 4-block 5-point pattern (cached). Unknown k of field f (0: omega,
        1: ln g) is ``f * n + k`` (blocked) or ``2 k + f`` (interleaved, for a low-fill LU)."""
        key = ("pattern", interleaved)
        if key in self._c:
            return self._c[key]
        nr, nz = self.shape
        n = nr * nz
        cell = np.arange(n).reshape(nr, nz)
        rows, cols = [], []
        for di, dj in _OFFSETS:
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
        self._c[key] = (order, rows[order].astype(np.int32), indptr, rorder, rptr)
        return self._c[key]

    def jacobian(
        self,
        x: FloatArray,
        transient: Transient | None = None,
        *,
        interleaved: bool = False,
        row_max: bool = False,
    ) -> sp.csc_matrix | tuple[sp.csc_matrix, FloatArray]:
        """Exact Jacobian of :meth:`residual` (blocked ``[omega, ln g]`` ordering, or interleaved
        per cell), optionally with the largest |entry| of each row. The rheology enters only
        through :meth:`~continuum.rheology.NGFParams.K`, ``dK``, ``g_loc`` and ``dg_loc``. Where
        the residual is not differentiable (mu at mu_s with ``kink_eps = 0``, zero strain rate,
        mu at the cap) the one-sided value is used."""
        c = self._c
        nr, nz = self.shape
        n = nr * nz
        p = self.rheology
        w, sraw = self.split(x)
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
        cr = c["wr"] * eta_r
        h = -c["wr"] * (w[1:] - w[:-1]) * 0.5 * eta_r**2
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
        cz = c["wz"] * eta_z
        h = -c["wz"] * (w[:, 1:] - w[:, :-1]) * 0.5 * eta_z**2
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
        sl_ = self._slices()
        for side in _SIDES:
            wall = self.walls[side]
            if wall is None:
                continue
            sl, wgt = sl_[side], c["wall_w", side]
            ww[0][sl] -= wgt * eta[sl]
            ws[0][sl] += wgt * deta[sl] * (wall.omega - w[sl])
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
        K = p.K(mu, self.kink_eps)
        dK = p.dK(mu, self.kink_eps)
        gloc = p.g_loc(mu, P, self.dbar, self.rho_s)
        dgloc = p.dg_loc(mu, P, self.dbar, self.rho_s)
        a = p.A**2 * self.dbar**2
        Gs = g + self.g_ref
        N = a * self.laplacian(g) - K * (g - gloc)
        t = dK * (g - gloc) - K * dgloc  # d [K (g - gloc)] / d mu
        cw = -t * dmu_dgd / Gs  # d Rg / d gd
        er, ez = cw * ur / (2 * c["dr"]), cw * uz / (2 * c["dz"])
        sw[1][:-1] += er[:-1]
        sw[2][1:] -= er[1:]
        sw[3][:, :-1] += ez[:, :-1]
        sw[4][:, 1:] -= ez[:, 1:]
        # ghost cells: d ghost / d omega_0 = kappa (no slip -1, slip 1 - 2 theta, stress-free +1)
        sw[0][0] -= self._kappa("inner") * er[0]
        sw[0][-1] += self._kappa("outer") * er[-1]
        sw[0][:, 0] -= self._kappa("bottom") * ez[:, 0]
        sw[0][:, -1] += ez[:, -1]  # free surface: mirror ghost
        # Laplacian coefficients (same as self.laplacian)
        lr, lz = c["ar"], c["az"]
        ld = z()
        ld[:-1] -= lr
        ld[1:] -= lr
        ld[:, :-1] -= lz
        ld[:, 1:] -= lz
        for side, sl in sl_.items():
            kind, _ = self.g_bc[side]
            if kind == "dirichlet" and not (side == "inner" and self.grid.faces[0][0] == 0):
                ld[sl] -= c["g_area"][side]
        fa = a / (c["vol"] * Gs)
        if transient is not None:
            t0, dt_, g_old = transient
            N = N - t0 * (g - g_old) / dt_
            ss[0] -= t0 / dt_ * dg / Gs
        ss[0] += fa * ld * dg - (t * dmu_ds + K * dg) / Gs - N * dg / Gs**2
        ss[1][:-1] += fa[:-1] * lr * dg[1:]
        ss[2][1:] += fa[1:] * lr * dg[:-1]
        ss[3][:, :-1] += fa[:, :-1] * lz * dg[:, 1:]
        ss[4][:, 1:] += fa[:, 1:] * lz * dg[:, :-1]
        vals = []
        for k, (di, dj) in enumerate(_OFFSETS):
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

    # -- linear momentum balance for a given fluidity
    def omega_system(self, g: FloatArray) -> tuple[sp.csr_matrix, FloatArray]:
        """Linear momentum balance ``M omega = b`` for a given fluidity field ``g`` ``(nr, nz)``."""
        c = self._c
        nr, nz = self.shape
        n = nr * nz
        idx = np.arange(n).reshape(nr, nz)
        fl = (g + self.g_floor) / self.P
        eta = 1.0 / fl
        cr = c["wr"] * 2.0 / (fl[1:] + fl[:-1])
        cz = c["wz"] * 2.0 / (fl[:, 1:] + fl[:, :-1])
        diag = np.zeros((nr, nz))
        b = np.zeros((nr, nz))
        diag[:-1] -= cr
        diag[1:] -= cr
        diag[:, :-1] -= cz
        diag[:, 1:] -= cz
        sl_ = self._slices()
        for side in _SIDES:
            wall = self.walls[side]
            if wall is None:
                continue
            cc = c["wall_w", side] * eta[sl_[side]]
            diag[sl_[side]] -= cc
            b[sl_[side]] -= cc * wall.omega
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

    # -- diagnostics
    def wall_torques(self, omega: FloatArray, fluidity: FloatArray) -> dict[str, float]:
        """Torque per radian that each wall exerts on the material,
        :math:`\\sum r^2\\tau\\,dA` over its faces (positive: drives the material forward);
        at a steady state they sum to zero (the discrete momentum balance is conservative)."""
        c = self._c
        eta = self.P / (fluidity + self.g_floor)
        out = {}
        for side, sl in self._slices().items():
            wall = self.walls.get(side)
            if side == "top" or wall is None:
                continue
            out[side] = float(np.sum(c["wall_w", side] * eta[sl] * (wall.omega - omega[sl])))
        return out

    def slip_velocity(self, omega: FloatArray, side: str) -> FloatArray:
        """Wall velocity minus the material's velocity at the wall face, ``(n_side,)``
        (:math:`r(\\omega_{\\rm wall}-\\omega_f)`; zero without slip)."""
        wall = self.walls[side]
        if wall is None:
            raise ParameterError("side", side, "has no wall")
        sl = self._slices()[side]
        rf = self.grid.faces[0]
        r = {"inner": rf[0], "outer": rf[-1], "bottom": self.grid.centres[0]}[side]
        th = self._c["theta", side]
        return r * (1.0 - th) * (wall.omega - omega[sl])

    def initial_guess(self) -> FloatArray:
        """Momentum balance with uniform fluidity (eta = P) for omega; g from a mid-range mu."""
        import scipy.sparse.linalg as spla

        nr, nz = self.shape
        n = nr * nz
        p = self.rheology
        x = np.concatenate([np.zeros(n), np.zeros(n)])
        R0 = self.residual(x)
        Jw = self.jacobian(x)[:n, :n]
        w = spla.spsolve(Jw.tocsc(), -R0[:n])
        gd = self.shear_rate(w.reshape(nr, nz)).ravel()
        mu0 = 0.5 * (p.mu_s + p.mu_2)
        gfloor = 1e-6 * max(float(gd.max()), 1e-300) / mu0
        g = np.maximum(gd / mu0, gfloor)
        return np.concatenate([w, np.log(g)])

    def fields(self, x: FloatArray) -> dict[str, FloatArray]:
        w, s = self.split(x)
        g = np.exp(s)
        gd = self.shear_rate(w)
        return {
            "omega": w,
            "velocity": self.rc * w,
            "fluidity": g,
            "shear_rate": gd,
            "mu": gd / (g + self.g_floor),
        }


def corner_ramp(x: ArrayLike) -> FloatArray:
    """C^1 ramp from 1 at ``x <= 0`` to 0 at ``x >= 1``: :math:`(1+\\cos\\pi x)/2` between."""
    x = np.clip(np.asarray(x, dtype=float), 0.0, 1.0)
    return 0.5 * (1.0 + np.cos(np.pi * x))
