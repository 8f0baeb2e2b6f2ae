"""Post-processing of DEM output into coarse-grained fields (see issue 3)."""
