"""Continuum models of segregation and dense granular flow.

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
from_dem     continuum models driven by a DEM case's own fields (the 1D flux law on the DEM flow)
prediction   chute predictions from the case and parameters fitted without the run, with a band
compare      the errors of a prediction against the DEM (through the DEM's kernel)
coupled      flow-segregation coupling drivers
exact        exact solutions used in the tests
"""

from __future__ import annotations

from segflow.lazy import lazy_exports

_LAZY = {  # public name -> the submodule that defines it (imported on first use)
    "exact": "continuum",
    "ConvergenceError": "continuum.errors",
    "ParameterError": "continuum.errors",
    "CubicFlux": "continuum.fluxes",
    "CubicShape": "continuum.fluxes",
    "DragFlux": "continuum.fluxes",
    "FlowFields": "continuum.fluxes",
    "FluxLaw": "continuum.fluxes",
    "GajjarGrayFlux": "continuum.fluxes",
    "GeneralizedFlux": "continuum.fluxes",
    "PolydisperseFlux": "continuum.fluxes",
    "QuadraticFlux": "continuum.fluxes",
    "ShearRateFlux": "continuum.fluxes",
    "gajjar_gray_normalisation": "continuum.fluxes",
    "k_invariant": "continuum.fluxes",
    "simple_shear_N": "continuum.fluxes",
    "AxisymmetricGrid": "continuum.grids",
    "CartesianGrid2D": "continuum.grids",
    "Grid1D": "continuum.grids",
    "FlowResult": "continuum.results",
    "SegregationResult": "continuum.results",
    "SegregationPDE": "continuum.segregation",
    "solve_polydisperse_1d": "continuum.segregation",
    "solve_segregation_1d": "continuum.segregation",
    "solve_segregation_2d": "continuum.segregation",
    "steady_chute": "continuum.segregation",
}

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

__getattr__, __dir__ = lazy_exports(__name__, _LAZY, __all__)
