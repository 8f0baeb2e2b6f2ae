"""Continuum result files carry the units the solve was made in, as CF / UDUNITS strings."""

from __future__ import annotations

import h5py
import numpy as np
import pytest
import xarray as xr

import continuum as seg
from continuum import ngf
from segflow.provenance import provenance

THETA = np.radians(26.0)


@pytest.fixture(scope="module")
def plane():
    # a dimensionless solve: d = 1, G = 1, rho_s = 1 (lengths in d, times in sqrt(d/g))
    return ngf.inclined_plane(20.0, THETA, 1.0, n=40, G=1.0, rho_s=1.0)


@pytest.mark.parametrize(("system", "want"), [
    ("si", {"z": "m", "velocity": "m s-1", "shear_rate": "s-1", "fluidity": "s-1",
            "pressure": "kg m-1 s-2", "dbar": "m", "mu": "1"}),
    ("lj", {"z": "sigma", "velocity": "sigma tau-1", "shear_rate": "tau-1",
            "pressure": "m_lj sigma-1 tau-2", "mu": "1"}),
    ("1", {"z": "1", "velocity": "1", "shear_rate": "1", "pressure": "1", "dbar": "1",
           "mu": "1"}),
])
def test_flow_file_units_follow_the_solve(plane, system, want, tmp_path):
    path = plane.to_hdf5(tmp_path / "flow.h5", provenance(stage="continuum"),
                         units_system=system)
    with h5py.File(path) as fh:
        got = {k: fh[k].attrs["units"] for k in want}
        assert got == want
        assert "m/s" not in {fh[k].attrs["units"] for k in fh}  # no non-CF label anywhere
        assert fh.attrs.get("units_system", "1") == system
        assert ("units_scaled" in fh.attrs) == (system == "1")
        np.testing.assert_array_equal(fh["velocity"][...], plane.velocity)
    ds = xr.open_dataset(path, engine="h5netcdf")
    assert ds["velocity"].attrs["units"] == want["velocity"] and "z" in ds["velocity"].dims


def test_default_is_si_the_solvers_default_constants(tmp_path):
    """Without units_system the file is SI: the solvers' defaults (G = 9.81, rho_s = 2500)."""
    r = ngf.inclined_plane(0.02, THETA, 0.001, n=30)
    with h5py.File(r.to_hdf5(tmp_path / "f.h5", provenance(stage="continuum"))) as fh:
        assert fh.attrs["units_system"] == "si"
        assert fh["velocity"].attrs["units"] == "m s-1"
        assert fh["pressure"].attrs["units"] == "kg m-1 s-2"


def test_segregation_file_dimensionless_and_bad_system(tmp_path):
    z = (np.arange(20) + 0.5) / 20
    r = seg.solve_segregation_1d(z, np.full(20, 0.5), flux=seg.QuadraticFlux(S=1, D=0.1),
                                 t_end=1.0, t_out=3)
    with h5py.File(r.to_hdf5(tmp_path / "s.h5", provenance(stage="continuum"),
                             units_system="1")) as fh:
        assert fh["z"].attrs["units"] == fh["t"].attrs["units"] == fh["c"].attrs["units"] == "1"
        assert "units_system" not in fh.attrs and "lengths in d" in fh.attrs["units_scaled"]
    with pytest.raises(ValueError, match="units_system='cgs'; allowed si, lj, 1"):
        r.to_hdf5(tmp_path / "x.h5", provenance(stage="continuum"), units_system="cgs")
    assert not (tmp_path / "x.h5").exists()
