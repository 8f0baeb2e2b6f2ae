"""Glue shared by the comparison and plot scripts: field reading and a centre of mass.

The model itself (the DEM-driven 1D segregation flux and its solve) lives in
``continuum.fluxes.ShearRateFlux`` and ``continuum.calibration``.
"""

from continuum.calibration import fill_nan, read_profile_fields

read_fields = read_profile_fields
__all__ = ["com", "fill_nan", "read_fields"]


def com(z, c, phi):
    """Height of the large-grain centre of mass from concentration profiles (n_t, n_z)."""
    w = c * phi
    return (w * z).sum(-1) / w.sum(-1)
