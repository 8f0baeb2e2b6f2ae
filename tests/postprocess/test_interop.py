"""Field and continuum files that xarray and ParaView open: dimension scales, one unit
vocabulary, honest axis names, XDMF beside the (r, z) and 3D field files."""

from __future__ import annotations

import xml.etree.ElementTree as ET

import h5py
import numpy as np
import pytest
import xarray as xr  # the [test] extras: xarray + h5netcdf
from pp_synth import make_case, make_frame

import continuum as C
import postprocess as pp
from postprocess.frame import Box, Species
from segflow.h5io import Dataset, unit_table, write_h5
from segflow.provenance import provenance


def _frame(rng, n=2000, dimension=3, L=(6.0, 6.0, 8.0)):
    case = make_case([Species(1, "small", 0.5, 1.0), Species(2, "large", 0.75, 1.0)],
                     dimension=dimension, depth_axis=2 if dimension == 3 else 1, units="si")
    x = np.c_[rng.uniform(0, L[0], n), rng.uniform(0, L[1], n), rng.uniform(0, L[2], n)]
    if dimension == 2:
        x[:, 2] = 0.0
    box = Box(lo=np.array([0.0, 0.0, -0.5 if dimension == 2 else 0.0]),
              lengths=np.array([L[0], L[1], 1.0 if dimension == 2 else L[2]]),
              periodic=(True, dimension == 3, False), dimension=dimension)
    return case, make_frame(case, x, rng.integers(1, 3, n), box, v=rng.normal(size=(n, 3)))


def test_profile_file_opens_in_xarray_with_named_coordinates_and_units(tmp_path, rng):
    case, fr = _frame(rng)
    F = pp.profile_fields(case=case, frames_iter=[fr, fr, fr], nbins=8, window=1)
    path = F.to_hdf5(tmp_path / "f.h5", provenance(stage="fields"))
    with xr.open_dataset(path, engine="h5netcdf", group="fields") as ds:
        assert {"t", "z", "species", "component", "row", "column"} <= set(ds.coords)
        assert ds["phi"].dims == ("t", "z")
        assert ds["velocity"].dims == ("t", "z", "component")
        assert ds["stress_partial"].dims == ("species", "t", "z", "row", "column")
        assert list(ds["species"].values) == ["small", "large"]
        u = unit_table("si", 3)
        assert ds["z"].attrs["units"] == "m" and ds["t"].attrs["units"] == "s"
        assert ds["pressure"].attrs["units"] == u["stress"] == "kg m-1 s-2"
        assert ds["velocity"].attrs["units"] == "m s-1"
        assert ds["density"].attrs["units"] == "kg m-3"
        np.testing.assert_array_equal(ds["z"].values, F.z)
        np.testing.assert_array_equal(ds["stress_total"].values, F.stress_total)
        # label selection works through the coordinates
        np.testing.assert_array_equal(ds["velocity"].sel(component="x").values,
                                      F.velocity[..., 0])


def test_two_dimensional_profile_names_its_depth_axis_y(tmp_path, rng):
    case, fr = _frame(rng, dimension=2, L=(8.0, 10.0, 0.0))
    F = pp.profile_fields(case=case, frames_iter=[fr], nbins=5)
    path = F.to_hdf5(tmp_path / "f2.h5", provenance(stage="fields"))
    with xr.open_dataset(path, engine="h5netcdf", group="fields") as ds:
        assert "y" in ds.coords and "z" not in ds.variables
        assert ds["phi"].dims == ("t", "y")
        assert ds["stress_total"].attrs["units"] == "kg s-2"    # force per length in 2D
        assert ds["density"].attrs["units"] == "kg m-2"
    got = pp.read_fields(path)
    np.testing.assert_array_equal(got["depth"], F.z)
    # a layout-1 file (depth coordinate called z even in 2D) reads the same way
    old = tmp_path / "old.h5"
    with h5py.File(old, "w") as fh:
        fh.attrs["settings"] = '{"axis": "y"}'
        g = fh.create_group("fields")
        g["z"], g["edges"], g["phi"] = F.z, F.edges, F.phi
    got = pp.read_fields(old)
    np.testing.assert_array_equal(got["depth"], F.z)
    np.testing.assert_array_equal(got["phi"], F.phi)


def _check_xdmf(xmf, h5):
    """Parse the XDMF; every HDF reference exists with the stated shape and number type."""
    root = ET.parse(xmf).getroot()
    assert root.tag == "Xdmf" and root.get("Version") == "3.0"
    grids = root.findall("./Domain/Grid/Grid")
    assert grids
    n_items = 0
    with h5py.File(h5, "r") as fh:
        for grid in grids:
            topo = grid.find("Topology")
            nodes = tuple(int(n) for n in topo.get("Dimensions").split())
            cells = tuple(n - 1 for n in nodes)
            for item in grid.iter("DataItem"):
                if item.get("Format") != "HDF":
                    continue
                fname, dset = item.text.strip().split(":", 1)
                assert fname == h5.name
                ds = fh[dset]
                assert tuple(int(n) for n in item.get("Dimensions").split()) == ds.shape
                assert item.get("NumberType") == "Float" and ds.dtype.kind == "f"
                assert int(item.get("Precision")) == ds.dtype.itemsize
                n_items += 1
            geo = grid.find("Geometry/DataItem")
            assert tuple(int(n) for n in geo.get("Dimensions").split())[:-1] == nodes
            for att in grid.findall("Attribute"):
                slab = att.find("DataItem")
                sel, src = slab.findall("DataItem")
                start, stride, count = np.array(sel.text.split(), int).reshape(3, -1)
                src_shape = tuple(int(n) for n in src.get("Dimensions").split())
                assert np.all(start + (count - 1) * stride < np.array(src_shape))
                out = tuple(int(n) for n in slab.get("Dimensions").split())
                assert int(np.prod(count)) == int(np.prod(out))
                want = cells if att.get("AttributeType") == "Scalar" else (*cells, 3)
                assert out == want, att.get("Name")
    return len(grids), n_items


def test_annular_and_box_files_have_an_xdmf_that_matches_the_hdf5(tmp_path, rng):
    case = make_case([Species(1, "small", 0.5, 1.0), Species(2, "large", 0.75, 1.0)])
    n = 4000
    r = np.sqrt(rng.uniform(3.0**2, 8.0**2, n))
    th = rng.uniform(0, 2 * np.pi, n)
    x = np.c_[10 + r * np.cos(th), 10 + r * np.sin(th), rng.uniform(0, 4.0, n)]
    box = Box(lo=np.zeros(3), lengths=np.array([20.0, 20.0, 4.0]), periodic=(False,) * 3)
    fr = make_frame(case, x, rng.integers(1, 3, n), box, v=rng.normal(size=(n, 3)))
    A = pp.annular_fields(case=case, frames_iter=[fr, fr], nr=5, nz=3, r_range=(3.0, 8.0),
                          z_range=(0.0, 4.0))
    path = A.to_hdf5(tmp_path / "annular.h5", provenance(stage="fields"))
    xmf = path.with_suffix(".xmf")
    n_grids, n_items = _check_xdmf(xmf, path)
    assert n_grids == 2 and n_items > 20
    with xr.open_dataset(path, engine="h5netcdf", group="fields") as ds:
        assert ds["omega"].dims == ("t", "r", "z")
        assert list(ds["component"].values) == ["r", "theta", "z"]
        assert ds["omega"].attrs["units"] == "tau-1" and ds["r"].attrs["units"] == "sigma"
        np.testing.assert_array_equal(ds["mesh_nodes"].values[-1, -1], [8.0, 4.0])
    B = pp.box_fields(case=case, frames_iter=[fr], nbins=(3, 3, 2))
    path = B.to_hdf5(tmp_path / "box.h5", provenance(stage="fields"))
    n_grids, _ = _check_xdmf(path.with_suffix(".xmf"), path)
    assert n_grids == 1
    with xr.open_dataset(path, engine="h5netcdf", group="fields") as ds:
        assert ds["phi"].dims == ("t", "x", "y", "z")


def test_continuum_files_open_in_xarray_in_the_same_vocabulary(tmp_path):
    z = (np.arange(20) + 0.5) / 20
    res = C.solve_segregation_1d(z, np.full(20, 0.5), flux=C.QuadraticFlux(S=1, D=0.1),
                                 t_end=1.0, t_out=3)
    path = res.to_hdf5(tmp_path / "seg.h5", provenance(stage="continuum"))
    with xr.open_dataset(path, engine="h5netcdf") as ds:
        assert set(ds.coords) == {"t", "z"}
        assert ds["c"].dims == ("t", "z")
        assert ds["z"].attrs["units"] == "m" and ds["t"].attrs["units"] == "s"
        np.testing.assert_array_equal(ds["c"].values, res.c)
    # unit words are written in the file's unit system, the same strings as the fields'
    path = write_h5(tmp_path / "words.h5", {
        "z": Dataset(z, "length", "depth", dims=("z",)),
        "S": Dataset(z, "length/time", "segregation rate", dims=("z",)),
        "D": Dataset(z, "length^2/time", "diffusivity", dims=("z",)),
        "p": Dataset(z, "stress", "pressure", dims=("z",))},
        kind="continuum", provenance=provenance(stage="continuum"), units_system="lj")
    u = unit_table("lj", 3)
    with xr.open_dataset(path, engine="h5netcdf") as ds:
        assert ds["S"].dims == ("z",)
        assert [ds[k].attrs["units"] for k in ("z", "S", "D", "p")] == [
            u["length"], u["velocity"], u["diffusivity"], u["stress"]]
        assert ds["p"].attrs["units"] == "m_lj sigma-1 tau-2"
    with pytest.raises(ValueError, match="units_system='cgs'"):
        write_h5(tmp_path / "bad.h5", {}, kind="x", provenance={}, units_system="cgs")


def test_measurement_units_follow_the_vocabulary():
    res = {"drag": {"w_p": 0.1, "w_p_err": 0.01, "kappa": 0.2, "I": 0.05, "p": 3.0},
           "diffusivity": {"D_z": 1e-3, "lag_times": [1, 2]},
           "segregation": {"t": [0, 1], "alpha": [0, 0.5], "z_com_large": [1, 2]},
           "role": "shear", "provenance": {"stage": "fields"}}
    u = pp.measurement_units(res, units="si", dimension=3)
    assert u == {"drag": {"w_p": "m s-1", "w_p_err": "m s-1", "kappa": "1", "I": "1",
                          "p": "kg m-1 s-2"},
                 "diffusivity": {"D_z": "m2 s-1", "lag_times": "s"},
                 "segregation": {"t": "s", "alpha": "1", "z_com_large": "m"}}
    assert pp.measurement_units({"p": 1.0}, units="lj", dimension=2) == {"p": "m_lj tau-2"}


_KILLED_WRITER = """
import os, signal, sys
import numpy as np
from segflow.h5io import Dataset, atomic_path, write_h5
target = sys.argv[1]
if sys.argv[2] == "kill":
    with atomic_path(target) as tmp:
        tmp.write_bytes(b"half a file")
        os.kill(os.getpid(), signal.SIGKILL)       # killed before the rename
else:
    write_h5(target, {"a": Dataset(np.arange(3.0), "1", "test")}, kind="test",
             provenance={"stage": "test"})
"""


def test_killed_writers_temporaries_are_removed_by_the_next_write(tmp_path):
    """Writers SIGKILLed inside atomic_path: each next writer of the same file (a new
    process) removes the leftover temporary, so three kills leave one and the next write
    none; a user's dot-file, a temporary of another target and one whose writer is still
    running stay."""
    import os
    import subprocess
    import sys
    from pathlib import Path

    root = Path(__file__).resolve().parents[2]
    env = {**os.environ, "PYTHONPATH": str(root)}
    target = tmp_path / "fields.h5"
    run = [sys.executable, "-c", _KILLED_WRITER, str(target)]
    for _ in range(3):
        r = subprocess.run([*run, "kill"], env=env, capture_output=True, timeout=60)
        assert r.returncode == -9, r.stderr
    # each killed writer removed its predecessor's leftover: one remains, not three
    left = sorted(p.name for p in tmp_path.iterdir())
    assert len(left) == 1 and left[0].startswith(".fields.h5.") and left[0].endswith(".tmp")
    keep = [tmp_path / ".fields.h5.backup", tmp_path / ".other.h5.12-abcdefgh.tmp",
            tmp_path / f".fields.h5.{os.getpid()}-abcdefgh.tmp"]      # a live writer
    for p in keep[:2]:
        p.write_bytes(b"keep me")
        os.utime(p, (1e9, 1e9))       # older than any process: only the pattern decides
    keep[2].write_bytes(b"being written")
    r = subprocess.run([*run, "write"], env=env, capture_output=True, timeout=60)
    assert r.returncode == 0, r.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(
        ["fields.h5", *(p.name for p in keep)])
    with h5py.File(target) as fh:
        assert fh["a"][()].tolist() == [0.0, 1.0, 2.0]
