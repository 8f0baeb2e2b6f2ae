"""Post-processing of DEM output into coarse-grained fields and segregation measurements.

Modules

* :mod:`postprocess.frame` — data types: :class:`Species`, :class:`Box` (triclinic,
  Lees-Edwards image velocities), :class:`Contacts`, :class:`WallContacts`, :class:`Frame`,
  :class:`CaseData`;
* :mod:`postprocess.reader` — ``case.json`` and streaming LAMMPS dump reading (native fast
  parser, or MDAnalysis), :func:`read_case`, :func:`iter_frames`;
* :mod:`postprocess.kernels` — Gaussian and Lucy kernels with exact bin / branch integrals;
* :mod:`postprocess.coarse` — the coarse-graining engine (half contacts, banded deposition);
* :mod:`postprocess.grid` — the N-D (annular r-z, Cartesian 3D) grid engine;
* :mod:`postprocess.fields` — :func:`profile_fields`, :func:`annular_fields`,
  :func:`box_fields`, HDF5 output;
* :mod:`postprocess.foreign` — plain LAMMPS / LIGGGHTS dumps described by a YAML spec
  instead of ``case.json``: :func:`fields_from_spec` (``segflow fields``);
* :mod:`postprocess.measure` — segregation, percolation/drag, diffusivity, mu(I) fits,
  steady state, contact counts, :func:`write_measurements`;
* :mod:`postprocess.uncertainty` — autocorrelation time, block averaging and block bootstrap,
  Birge-ratio combination of runs, fits with correlated residuals, significant-digit printing.
"""

from postprocess.fields import (
    AnnularFields,
    BoxFields,
    ProfileFields,
    annular_fields,
    box_fields,
    profile_fields,
    read_fields,
)
from postprocess.foreign import fields_from_spec
from postprocess.frame import Box, CaseData, Contacts, Frame, Species, WallContacts
from postprocess.measure import (
    Segregation,
    block_average,
    contact_class_stress,
    contact_counts,
    degree_of_segregation,
    detect_steady_state,
    diffusivity,
    fit_mu_I,
    fit_mu_I_affine,
    global_stress,
    kinetic_energy,
    measurement_units,
    percolation_and_drag,
    rheology_points,
    steady_state,
    write_measurements,
)
from postprocess.reader import (
    DumpFormatError,
    TruncatedFrameWarning,
    iter_dump_blocks,
    iter_frames,
    read_case,
)
from postprocess.uncertainty import (
    combine_runs,
    fit_correlated,
    format_value,
    integrated_autocorr_time,
)

__all__ = [
    "AnnularFields", "Box", "BoxFields", "CaseData", "Contacts", "DumpFormatError", "Frame",
    "ProfileFields", "Segregation", "Species", "TruncatedFrameWarning", "WallContacts",
    "annular_fields", "block_average", "box_fields", "combine_runs", "contact_class_stress",
    "contact_counts",
    "degree_of_segregation", "detect_steady_state", "diffusivity", "fields_from_spec",
    "fit_correlated", "fit_mu_I",
    "fit_mu_I_affine", "format_value", "global_stress", "integrated_autocorr_time",
    "iter_dump_blocks", "iter_frames", "kinetic_energy", "measurement_units",
    "percolation_and_drag",
    "profile_fields", "read_case", "read_fields", "rheology_points", "steady_state",
    "write_measurements",
]
