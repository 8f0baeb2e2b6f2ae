"""Coupled segregation and NGF flow (the poster "A three-dimensional continuum model for
coupled size segregation and flow in bidisperse granular mixtures"): the flow sets
:math:`\\dot\\gamma`, :math:`P` and :math:`\\mathbf D` for the segregation fluxes; the
concentration sets :math:`\\bar d` in the rheology.

The flow is quasi-steady (solved to steady state for the current concentration every
``flow_every`` segregation steps, warm-started), since the flow time scale
:math:`\\sqrt{\\bar d/G}` is far below the segregation time scale; the concentration is advanced
with the implicit finite-volume scheme of :mod:`continuum.segregation` using
:class:`~continuum.fluxes.GeneralizedFlux` (any :class:`~continuum.fluxes.FluxLaw` reading
:class:`~continuum.fluxes.FlowFields` works).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from continuum import ngf
from continuum.errors import check_concentration, check_positive
from continuum.fluxes import FlowFields, FluxLaw, simple_shear_N
from continuum.grids import Grid1D
from continuum.results import SegregationResult
from continuum.rheology import DEFAULT_PARAMS, NGFParams
from continuum.segregation import (
    ImplicitSolver,
    SegregationPDE,
    output_times,
    result_on_grid,
    run,
)


def _final_flow(flow: Any, direction: str) -> dict[str, tuple[Any, str, str]]:
    """The result's ``extra`` fields: the last flow solution's velocity and shear rate."""
    return {
        "velocity": (flow.velocity, "m/s", f"final {direction} velocity"),
        "shear_rate": (flow.shear_rate, "1/s", "final shear rate"),
    }


# deliberate: c0, flux, t_end, t_out, dt are solve_segregation_1d's keywords, one convention
def coupled_inclined_plane(
    h: float,
    theta: float,
    c0: ArrayLike,
    *,
    flux: FluxLaw,
    t_end: float,
    t_out: ArrayLike | int = 11,
    dt: float | None = None,
    params: NGFParams = DEFAULT_PARAMS,
    G: float = 9.81,
    rho_s: float = 2500.0,
    phi: float = 0.6,
    anti_plane: bool = False,
) -> SegregationResult:
    """Coupled segregation on an inclined plane (validation case of the poster "A three-dimensional
    continuum model for coupled size segregation ...": H/d=50, 26 deg,
    c=0.5, d_l/d_s=1.5). The flow is the NGF inclined-plane solution for the current
    :math:`\\bar d(z)`; ``anti_plane=True`` orients the shear so that the concentration gradient is
    along the vorticity direction (k = 0, the anti-plane mode). ``c0`` ``(n,)`` on uniform cells.
    """
    c0 = np.asarray(c0, dtype=float)
    check_concentration("c0", c0)
    n = c0.size
    grid = Grid1D(z0=0.0, z1=h, n=n)
    dl, ds = flux.d_large, flux.d_small  # type: ignore[attr-defined]
    N = simple_shear_N(n, flow=0, gradient=1 if anti_plane else 2)
    flows: list[Any] = []

    def update(c, t):
        fr = ngf.inclined_plane(
            h,
            theta,
            params=params,
            n=n,
            c=np.clip(c, 0, 1),
            d_large=dl,
            d_small=ds,
            G=G,
            rho_s=rho_s,
            phi=phi,
        )
        flows.append(fr)
        return FlowFields(gamma_dot=fr.shear_rate, pressure=fr.pressure, N=N, axes3d=(2,))

    pde = SegregationPDE(grid=grid, flux=flux, flow=update(c0, 0.0))
    times = output_times(t_out, t_end)
    t, c, info = run(
        pde, c0, t_out=times, dt=dt or t_end / 200, update_flow=update, solver=ImplicitSolver()
    )
    return result_on_grid(grid, t, c, info=info, extra=_final_flow(flows[-1], "downslope"),
                          meta={"flux": type(flux).__name__, "geometry": "inclined_plane"})


# deliberate: public drivers take flux, t_end, t_out, dt by keyword as solve_segregation_1d
def coupled_axisymmetric(
    geometry: str,
    c0: ArrayLike,
    *,
    flux: FluxLaw,
    t_end: float,
    t_out: ArrayLike | int = 5,
    dt: float | None = None,
    flow_every: int = 1,
    steady_tol: float | None = None,
    t_scale: float | None = None,
    dt_growth: float = 1.0,
    dt_max: float | None = None,
    **flow_kwargs: Any,
) -> SegregationResult:
    """Coupled segregation in the annular cell (``geometry="annular"``) or the split-bottom cell
    (``"split_bottom"``); ``flow_kwargs`` go to :func:`continuum.ngf.annular` /
    :func:`continuum.ngf.split_bottom` (``d_large``, ``d_small`` are taken from ``flux``).
    ``c0`` has shape ``(nr, nz)``; the result's ``c`` is ``(n_t, nr, nz)`` = c(r, z, t).

    Steady-state stop: with ``steady_tol`` the run stops before ``t_end`` at the first step with
    :math:`\\max|\\Delta c|/\\Delta t \\cdot t_{\\rm scale} <` ``steady_tol``, i.e. the largest
    change of c per time ``t_scale`` (default: the shortest shear time
    :math:`1/\\max\\dot\\gamma` of the initial flow) is below the tolerance; for backward Euler
    :math:`\\Delta c/\\Delta t` is the
    steady residual :math:`\\partial_t c` at the new state, so large steps (``dt_growth``) do not
    fake a steady state. Later output times then hold the final state. ``info`` adds
    ``stopped_by`` (``"steady_tol"`` / ``"t_end"``), ``steady_at``, ``t_scale``,
    ``rate_final_scaled`` (last step's rate times ``t_scale``), ``steady_check`` (the same measure
    for one more step of the last size with the flow re-solved at the final state, so a stale flow
    with ``flow_every > 1`` cannot hide a drift; ``None`` unless stopped by ``steady_tol``),
    ``enriched_fraction`` (volume fraction with c > 0.9 at the end) and ``rate_history``.
    ``dt_max`` caps the growing step (default ``t_end / 5``).
    """
    solve = {"annular": ngf.annular, "split_bottom": ngf.split_bottom}[geometry]
    c0 = np.asarray(c0, dtype=float)
    check_concentration("c0", c0)
    check_positive("flow_every", flow_every)
    dl, ds = flux.d_large, flux.d_small  # type: ignore[attr-defined]
    nr, nz = c0.shape
    state: dict[str, Any] = {"x0": None, "k": 0, "flow": None, "res": None}

    def update(c, t):
        if state["flow"] is None or state["k"] % flow_every == 0:
            res = solve(
                **flow_kwargs,
                nr=nr,
                nz=nz,
                c=np.clip(c.reshape(nr, nz), 0, 1),
                d_large=dl,
                d_small=ds,
                x0=state["x0"],
            )
            state["x0"] = res.state
            cell = res.cell
            D = cell.strain_rate_tensor(res.omega)
            nD = np.sqrt(np.einsum("mij,mij->m", D, D))
            N = D / np.where(nD > 0, nD, 1.0)[:, None, None]
            state["flow"] = FlowFields(
                gamma_dot=res.shear_rate.ravel(), pressure=res.pressure.ravel(), N=N, axes3d=(0, 2)
            )
            state["res"] = res
            state["grid"] = cell.grid
        state["k"] += 1
        return state["flow"]

    flow0 = update(c0.ravel(), 0.0)
    pde = SegregationPDE(grid=state["grid"], flux=flux, flow=flow0)
    times = output_times(t_out, t_end)
    if t_scale is None:
        t_scale = 1.0 / float(np.max(flow0.gamma_dot))
    check_positive("t_scale", t_scale)
    if steady_tol is not None:
        check_positive("steady_tol", steady_tol)
    t, c, info = run(
        pde,
        c0.ravel(),
        t_out=times,
        dt=dt or t_end / 50,
        update_flow=update,
        steady_tol=None if steady_tol is None else steady_tol / t_scale,
        dt_growth=dt_growth,
        dt_max=dt_max or t_end / 5,
    )
    info["t_scale"] = t_scale
    info["steady_tol"] = steady_tol
    info["rate_final_scaled"] = info["rate_final"] * t_scale
    info["steady_check"] = None
    if info["stopped_by"] == "steady_tol":
        cf = c[-1]
        state["k"] = 0  # force a flow solve at the final state
        pde.flow = update(cf, info["steady_at"])
        th = np.concatenate([[0.0], info["rate_history"][:, 0]])
        h = float(th[-1] - th[-2])
        cn = ImplicitSolver().step(pde, cf, h)
        info["steady_check"] = float(np.max(np.abs(cn - cf))) / h * t_scale
    vol = state["grid"].volumes
    info["enriched_fraction"] = float((c[-1] > 0.9) @ vol / vol.sum())
    return result_on_grid(state["grid"], t, c, info=info,
                          extra=_final_flow(state["res"], "azimuthal"),
                          meta={"flux": type(flux).__name__, "geometry": geometry})


def coupled_annular(
    c0: ArrayLike, *, flux: FluxLaw, t_end: float, **kwargs: Any
) -> SegregationResult:
    """Coupled annular-cell segregation: c(r, z, t) (see :func:`coupled_axisymmetric`); e.g.
    ``coupled_annular(c0, flux=law, t_end=..., R_i=20, R_o=40, H=30, Omega=1/20, G=1, rho_s=1)``
    for the poster's annular case in grain units. Large grains gather at the top near the inner
    wall."""
    return coupled_axisymmetric("annular", c0, flux=flux, t_end=t_end, **kwargs)


def coupled_split_bottom(
    c0: ArrayLike, *, flux: FluxLaw, t_end: float, **kwargs: Any
) -> SegregationResult:
    """Coupled split-bottom segregation: c(r, z, t) (see :func:`coupled_axisymmetric`)."""
    return coupled_axisymmetric("split_bottom", c0, flux=flux, t_end=t_end, **kwargs)
