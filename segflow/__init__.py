"""segflow: size segregation in dense bidisperse granular flows, DEM and continuum side by side."""

from __future__ import annotations

from importlib import metadata as _metadata

try:
    __version__ = _metadata.version("segflow")
except _metadata.PackageNotFoundError:  # running from a source tree that is not installed
    __version__ = "0.0.0+unknown"

__all__ = ["__version__"]
