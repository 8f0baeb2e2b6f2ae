"""Shared glue: read field files and build the DEM-informed 1D segregation model.

Model (seed 002 eq. 10 with the seed 001 diffusivity law):
    dc/dt + d/dz[S c (1 - c)] = d/dz(D dc/dz),
    S(z) = S_r d_bar(z) |gdot(z)|            (segregation rate, large grains up),
    D(z) = (D_a I^-0.25 + D_b I^2) d_bar^2 |gdot|   (seed 001 eq. 3.18),
with gdot, I, d_bar the time-mean DEM profiles of the case.
"""

import numpy as np

import continuum
import postprocess


def read_fields(path, names=None):
    out = postprocess.read_fields(path, names)
    if "depth" in out:  # profiles: the depth coordinate is named z in 3D, y in 2D
        out.setdefault("z", out["depth"])
    return out


def fill_nan(a):
    """Fill NaN entries of a 1D array by nearest-neighbour interpolation."""
    a = np.array(a, dtype=float)
    ok = np.isfinite(a)
    if not ok.any():
        raise ValueError("profile has no finite values")
    idx = np.arange(a.size)
    a[~ok] = np.interp(idx[~ok], idx[ok], a[ok])
    return a


def flow_profiles(f, skip=1):
    """Time-mean |gdot|, I and d_bar over the windows after the first ``skip``."""
    sl = slice(skip, None) if f["t"].size > skip else slice(None)
    gd = fill_nan(np.nanmean(np.abs(f["shear_rate"][sl]), axis=0))
    inertial = fill_nan(np.nanmean(f["inertial_number"][sl], axis=0))
    dbar = fill_nan(np.nanmean(f["mean_diameter"][sl], axis=0))
    return gd, np.clip(inertial, 1e-3, None), dbar


def coefficients(gd, inertial, dbar, params):
    S = params["S_r"] * dbar * gd
    D = (params["D_a"] * inertial**-0.25 + params["D_b"] * inertial**2) * dbar**2 * gd
    return S, np.maximum(D, 1e-12)


def solve_1d(z, c0, t_out, S, D, steps=200):
    """Run continuum.solve_segregation_1d from ``c0`` and return c (n_t, n_z)."""
    t_out = np.asarray(t_out, dtype=float)
    res = continuum.solve_segregation_1d(
        z, np.clip(c0, 0.0, 1.0), flux=continuum.QuadraticFlux(S=S, D=D), t_end=float(t_out[-1]),
        t_out=t_out, dt=float(t_out[-1]) / steps, units="d")
    return res


def com(z, c, phi):
    """Height of the large-grain centre of mass from concentration profiles (n_t, n_z)."""
    w = c * phi
    return (w * z).sum(-1) / w.sum(-1)
