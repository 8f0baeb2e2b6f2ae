"""Continuum models of segregation and dense granular flow (see issue 4)."""
