"""Post-processing of DEM output into coarse-grained fields and segregation measurements.

Modules: :mod:`~postprocess.frame` (data types), :mod:`~postprocess.reader` (case folder and
LAMMPS dumps), :mod:`~postprocess.kernels` (coarse-graining kernels),
:mod:`~postprocess.coarse` (the coarse-graining engine), :mod:`~postprocess.fields`
(profile / annular / box fields and their HDF5 files), :mod:`~postprocess.measure`
(segregation, percolation and drag, diffusivity, mu(I), steady state, contact counts).
"""

from postprocess.frame import Box, CaseData, Contacts, Frame, Species, WallContacts
from postprocess.reader import (
    DumpFormatError,
    TruncatedFrameWarning,
    iter_dump_blocks,
    iter_frames,
    read_case,
)

__all__ = [
    "Box", "CaseData", "Contacts", "DumpFormatError", "Frame", "Species",
    "TruncatedFrameWarning", "WallContacts", "iter_dump_blocks", "iter_frames", "read_case",
]
