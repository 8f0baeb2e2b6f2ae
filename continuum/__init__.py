"""Continuum models of segregation and dense granular flow (issue 4).

Modules
-------
grids        finite-volume grids (1D depth, 2D (x, z), axisymmetric (r, z))
fluxes       segregation flux laws (quadratic, cubic, Gajjar-Gray, drag, generalised, polydisperse)
segregation  conservative implicit FV transport (physics / solver / controller / drivers)
rheology     NGF rheology objects (NGFParams, KamrinKoval2012): local law + cooperativity length
ngf          nonlocal granular fluidity flow solvers (inclined plane, planar shear, annular incl.
             transient spin-up, split-bottom)
ngf_cell     the axisymmetric NGF problem: geometry, walls (slip), residual, analytic Jacobian
ngf_solver   Newton solver for it (options, fallback, momentum projection, warm-start state)
slip         slip-length calibration from DEM wall data, wall/bulk velocity comparison
calibration  calibration of the closures on DEM measurements (kappa, D_z law, mu(I), S_r)
from_dem     continuum predictions set up from a DEM case's fields
coupled      flow-segregation coupling drivers
exact        exact solutions used in the tests
"""

from __future__ import annotations

from continuum import exact
from continuum.errors import ConvergenceError, ParameterError
from continuum.fluxes import (
    CubicFlux,
    CubicShape,
    DragFlux,
    FlowFields,
    FluxLaw,
    GajjarGrayFlux,
    GeneralizedFlux,
    PolydisperseFlux,
    QuadraticFlux,
    ShearRateFlux,
    gajjar_gray_normalisation,
    k_invariant,
    simple_shear_N,
)
from continuum.grids import AxisymmetricGrid, CartesianGrid2D, Grid1D
from continuum.results import FlowResult, SegregationResult
from continuum.segregation import (
    SegregationPDE,
    solve_polydisperse_1d,
    solve_segregation_1d,
    solve_segregation_2d,
    steady_chute,
)

__all__ = [
    "AxisymmetricGrid",
    "CartesianGrid2D",
    "ConvergenceError",
    "CubicFlux",
    "CubicShape",
    "DragFlux",
    "FlowFields",
    "FlowResult",
    "FluxLaw",
    "GajjarGrayFlux",
    "GeneralizedFlux",
    "Grid1D",
    "ParameterError",
    "PolydisperseFlux",
    "QuadraticFlux",
    "SegregationPDE",
    "SegregationResult",
    "ShearRateFlux",
    "exact",
    "gajjar_gray_normalisation",
    "k_invariant",
    "simple_shear_N",
    "solve_polydisperse_1d",
    "solve_segregation_1d",
    "solve_segregation_2d",
    "steady_chute",
]
