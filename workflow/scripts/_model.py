"""Glue shared by the comparison and plot scripts: field reading.

The model itself (the DEM-driven 1D segregation flux and its solve) lives in
``continuum.fluxes.ShearRateFlux`` and ``continuum.calibration``; the comparison's errors in
``continuum.compare``.
"""

from continuum.calibration import fill_nan, read_profile_fields

read_fields = read_profile_fields
__all__ = ["fill_nan", "read_fields"]
