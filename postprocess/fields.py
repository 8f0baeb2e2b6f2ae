"""Coarse-grained continuum fields of a DEM case, and their self-describing HDF5 files.

:func:`profile_fields` gives depth profiles (chute, shear cell); :func:`annular_fields` gives
axisymmetric (r, z) fields of the annular cell; :func:`box_fields` Cartesian 3D fields
(:mod:`postprocess.grid`). All stream the frames (memory ~ one frame plus the window
sums). See :mod:`postprocess.coarse` for the definitions.

Derived quantities, per bin (compressive stress positive; ``f`` flow axis, ``g`` depth /
gradient axis, ``D`` dimension):

* volume fraction ``phi = sum_s phi_s``, concentrations ``c_s = phi_s / phi`` (so
  ``c_large + c_small = 1``), volume-weighted mean diameter ``d_bar = sum V_i d_i / sum V_i``;
* velocity ``V = p / rho`` and per-species ``V_s = p_s / rho_s``; shear rate
  ``gdot = dV_f / dz_g`` (central differences on the grid, Lees-Edwards jump included);
* ``sigma = sigma^k + sigma^c + sigma^w``; pressure ``P = tr(sigma) / D`` (in-plane trace in
  2D); shear stress ``tau = -(sigma_fg + sigma_gf) / 2`` (positive when ``gdot > 0``);
  ``mu = |tau| / P``; inertial number ``I = |gdot| d_bar / sqrt(P / rho_p)`` with the
  intrinsic density ``rho_p = rho / phi`` (GDR MiDi 2004; mixture-mean diameter as in
  2D large-grains-friction chute paper and Bancroft & Johnson 2021 eq. 3.14);
* partial stresses ``sigma_s = sigma^k_s + sigma^c_s + sigma^w_s`` with ``sum_s sigma_s =
  sigma``;
* 2D large-grains-friction chute paper intrinsic stresses: contacts involving at least one grain of
  species ``s``
  (mixed contacts counted in both), divided by the species volume fraction,
  ``sigma^int_s = [sum_{contacts with s} f (x) b phi] / phi_s``; eigenvalues ``l1 >= l2`` of
  its symmetric (flow, depth) block give ``p_s = (l1 + l2)/2``, ``q_s = (l1 - l2)/2`` and
  ``q_s / p_s`` (2D large-grains-friction chute paper eq. 2).

Time averaging: extensive sums (mass, momentum, kinetic and contact stress) are averaged over
the frames of a window first; velocities follow from the averaged sums. The kinetic stress of
each frame is that of the fluctuations about the frame's coarse-grained velocity at each
grain's position (:mod:`postprocess.coarse`), so neither the mean shear across the kernel
nor the change of the mean flow within a window counts as agitation.

Walls: grid ends that are walls use the mirror kernel (``walls=`` of each function,
:mod:`postprocess.coarse`), so wall-bounded grids conserve mass and keep the bulk ``phi`` up
to the wall.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from postprocess.coarse import Axis, ProfileDeposit, make_axis
from postprocess.frame import CaseData, Frame, axis_index
from postprocess.grid import AnnularDeposit, GridDeposit
from postprocess.kernels import Kernel, make_kernel
from postprocess.reader import iter_frames, read_case
from segflow.h5io import unit_table
from segflow.quantities import PROFILES

__all__ = ["MAX_WORK", "AnnularFields", "BoxFields", "FieldsWork", "FlowRegion", "ProfileFields",
           "WorkTooLarge", "annular_fields", "bed_top", "box_fields", "case_fields",
           "fields_provenance", "flow_region", "profile_fields", "read_fields", "track_frames",
           "unit_table"]

SPECIES_KEYS = ("phi_species", "concentration", "velocity_species", "stress_partial",
                "stress_partial_kinetic", "stress_partial_contact", "stress_partial_wall",
                "stress_intrinsic", "intrinsic_pressure", "intrinsic_q", "intrinsic_q_over_p")
_EXT = ("mass", "volume", "number", "vol_diam", "momentum", "kinetic", "contact")


def _dims(arr: np.ndarray, space: tuple[str, ...], species: bool) -> tuple[str, ...]:
    """netCDF dimension names of a field array: ``([species,] t, *space, [component |
    row, column])``."""
    lead = ("species", "t") if species else ("t",)
    extra = arr.ndim - len(lead) - len(space)
    tail = {0: (), 1: ("component",), 2: ("row", "column")}.get(extra)
    if tail is None:
        raise ValueError(f"field of shape {arr.shape} does not fit dims {lead + space}")
    return lead + space + tail


def _label_coords(components: list[str], species: list[str]) -> dict[str, Any]:
    from segflow.h5io import Dataset

    comp = np.array(components)
    return {
        "component": Dataset(comp, "1", "vector component", dims=("component",)),
        "row": Dataset(comp, "1", "tensor row", dims=("row",)),
        "column": Dataset(comp, "1", "tensor column", dims=("column",)),
        "species": Dataset(np.array(species), "1", "flowing species", dims=("species",)),
    }


def read_fields(path: str | Path, names: Iterable[str] | None = None) -> dict[str, np.ndarray]:
    """The datasets of a field file's ``fields`` group, plus ``"depth"``: the profile axis.

    Profiles name their coordinate after the axis it runs along (``z``; ``y`` in 2D, where
    files written before the layout's version 2 called it ``z``); ``"depth"`` is that
    coordinate in either case, so old and new files read alike.
    """
    import h5py

    with h5py.File(path, "r") as fh:
        grp = fh["fields"]
        keys = list(grp) if names is None else [k for k in names if k in grp]
        out = {k: grp[k][()] for k in keys if isinstance(grp[k], h5py.Dataset)}
        axis = fh.attrs.get("depth_axis")
        if axis is None:
            import json

            axis = json.loads(fh.attrs.get("settings", "{}")).get("axis")
        if axis is not None and "edges" in grp and "r" not in grp:
            name = axis if axis in grp else "z"
            out["depth"] = grp[name][()]
    return out


def fields_provenance(case: CaseData, settings: dict[str, Any]) -> dict[str, Any]:
    """The provenance record of a field file of ``case``
    (:func:`segflow.provenance.provenance`): the case description (``case.json``'s
    ``case``, or the foreign-data spec), the engine and its version, segflow's and the
    scientific packages' versions, host, user and time, and as ``inputs`` the case folder,
    the dumps read and the coarse-graining ``settings``."""
    from segflow.provenance import provenance

    inputs = {"case_dir": str(case.path), "particles": str(case.particles_path),
              "contacts": None if case.contacts_path is None else str(case.contacts_path),
              "settings": settings}
    return provenance(case=case.description or None, engine=case.engine, stage="fields",
                      inputs=inputs)


def _check_width(case: CaseData, width: float | None) -> float:
    dmin = min(s.diameter for s in case.flowing)
    if width is None:
        return case.mean_diameter
    if not (np.isfinite(width) and width >= dmin):
        raise ValueError(f"width={width!r}: the kernel width must not be below the grain size "
                         f"(smallest flowing diameter {dmin:g} in {case.source})")
    return float(width)


def _frame_selection(frames: slice | None) -> tuple[int, int | None, int]:
    if frames is None:
        return 0, None, 1
    if not isinstance(frames, slice):
        raise TypeError(f"frames={frames!r}: give a slice, e.g. slice(10, None, 2)")
    return (frames.start or 0, frames.stop, frames.step or 1)



def _frame_stream(case: Any, frames: slice | None, frames_iter: Any
                  ) -> tuple[Any, tuple[int, int | None, int]]:
    """The frames an accumulation reads (``frames_iter`` when given, else the case's dump
    frames in the ``frames`` slice) and the selection ``(start, stop, step)`` it records."""
    sel = _frame_selection(frames)
    return (frames_iter if frames_iter is not None else iter_frames(case, *sel)), sel

@dataclass
class _Sums:
    n: int = 0
    t: float = 0.0
    data: dict[str, np.ndarray] = field(default_factory=dict)

    def add(self, dep: Any, time: float) -> None:
        for k in getattr(dep, "extensive", _EXT):
            arr = getattr(dep, k)
            if k in self.data:
                self.data[k] += arr
            else:
                self.data[k] = arr.copy()
        self.n += 1
        self.t += time

    def mean(self) -> dict[str, np.ndarray]:
        return {k: v / self.n for k, v in self.data.items()}


@dataclass
class _Windows:
    """Time windows of ``size`` consecutive frames, as every field accumulation averages them:
    per window the mean of the deposits' extensive sums (``means``) and the mean frame time
    (``times``); a trailing incomplete window is dropped."""

    size: int
    means: list[dict[str, np.ndarray]] = field(default_factory=list)
    times: list[float] = field(default_factory=list)
    current: _Sums = field(default_factory=_Sums)

    def add(self, dep: Any, time: float) -> None:
        self.current.add(dep, time)
        if self.current.n == self.size:
            self.means.append(self.current.mean())
            self.times.append(self.current.t / self.current.n)
            self.current = _Sums()

    def fields(self, case: CaseData, *, dim: int, f: int, g: int) -> dict[str, np.ndarray]:
        """:func:`derive` of every window, stacked: arrays ``(n_windows, ...)``, per-species
        ones ``(S, n_windows, ...)``; plus ``c_large`` and ``c_small``."""
        per = [derive(e, dim=dim, f=f, g=g) for e in self.means]
        data: dict[str, np.ndarray] = {}
        for key in per[0]:
            arr = np.stack([p[key] for p in per])
            data[key] = np.moveaxis(arr, 1, 0) if key in SPECIES_KEYS else arr
        data["c_large"] = data["concentration"][case.large]
        data["c_small"] = data["concentration"][case.small]
        return data


def _tensor_invariants(sig: np.ndarray, f: int, g: int, dim: int
                       ) -> tuple[np.ndarray, np.ndarray]:
    """Pressure ``tr/D`` and shear stress ``-(s_fg + s_gf)/2`` of ``(..., 3, 3)`` tensors."""
    if dim == 2:
        p = 0.5 * (sig[..., 0, 0] + sig[..., 1, 1])
    else:
        p = np.trace(sig, axis1=-2, axis2=-1) / 3.0
    tau = -0.5 * (sig[..., f, g] + sig[..., g, f])
    return p, tau


def _pq(sig: np.ndarray, f: int, g: int) -> tuple[np.ndarray, np.ndarray]:
    """2D large-grains-friction chute paper, eq. 2: ``p = (l1 + l2)/2``, ``q = (l1 - l2)/2``
    of the (f, g) block."""
    a = sig[..., f, f]
    d = sig[..., g, g]
    b = 0.5 * (sig[..., f, g] + sig[..., g, f])
    p = 0.5 * (a + d)
    q = np.sqrt(0.25 * (a - d) ** 2 + b**2)
    return p, q


def _safe_div(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(b > 0, a / np.where(b > 0, b, 1.0), np.nan)


def derive(ext: dict[str, np.ndarray], *, dim: int, f: int, g: int) -> dict[str, np.ndarray]:
    """Fields from (time-averaged) extensive sums of one window; shapes as in ProfileDeposit.

    Returns per-bin arrays (``...`` = the grid shape): ``phi (...)``, ``phi_species
    (S, ...)``, ``concentration (S, ...)``, ``density``, ``mean_diameter``, ``velocity
    (..., 3)``, ``velocity_species (S, ..., 3)``, ``stress_kinetic|contact|wall|total
    (..., 3, 3)``, ``stress_partial (S, ..., 3, 3)`` (+ ``_kinetic``/``_contact``/``_wall``),
    ``stress_intrinsic (S, ..., 3, 3)``, ``pressure``, ``shear_stress``, ``mu``,
    ``intrinsic_pressure (S, ...)``, ``intrinsic_q (S, ...)``, ``intrinsic_q_over_p``.
    """
    mass_s, vol_s = ext["mass"], ext["volume"]
    nsp = mass_s.shape[0]
    rho = mass_s.sum(0)
    phi = vol_s.sum(0)
    mom_s = ext["momentum"]
    mom = mom_s.sum(0)
    vel = _safe_div(mom, rho[..., None])
    vel_s = _safe_div(mom_s, mass_s[..., None])
    # partial kinetic stress: fluctuations about the mixture velocity at each grain, deposited
    # per frame (postprocess.coarse), so the partials add up to the total
    kin_s = ext["kinetic"]
    contact = ext["contact"]                           # (S, S+1, ..., 3, 3)
    con_s = contact[:, :nsp].sum(1)
    wall_s = contact[:, nsp]
    partial = kin_s + con_s + wall_s
    kin, con, wall = kin_s.sum(0), con_s.sum(0), wall_s.sum(0)
    total = kin + con + wall
    p, tau = _tensor_invariants(total, f, g, dim)
    intr = np.empty_like(con_s)
    for s in range(nsp):
        # halves of grains of s (any partner, walls included) + the other halves of mixed
        others = [o for o in range(nsp) if o != s]
        intr[s] = contact[s].sum(0) + sum((contact[o, s] for o in others),
                                          np.zeros_like(con_s[0]))
    intr = _safe_div(intr, vol_s[..., None, None])
    ip, iq = _pq(intr, f, g)
    return {
        "phi": phi, "phi_species": vol_s, "concentration": _safe_div(vol_s, phi[None]),
        "density": rho, "number_density": ext["number"].sum(0),
        "mean_diameter": _safe_div(ext["vol_diam"].sum(0), phi),
        "velocity": vel, "velocity_species": vel_s,
        "stress_kinetic": kin, "stress_contact": con, "stress_wall": wall,
        "stress_total": total, "stress_partial": partial, "stress_partial_kinetic": kin_s,
        "stress_partial_contact": con_s, "stress_partial_wall": wall_s,
        "stress_intrinsic": intr, "intrinsic_pressure": ip, "intrinsic_q": iq,
        "intrinsic_q_over_p": _safe_div(iq, np.abs(ip)) * np.sign(ip),
        "pressure": p, "shear_stress": tau, "mu": _safe_div(np.abs(tau), p),
    }


# --------------------------------------------------------------------------- profiles


class ProfileFields:
    """Depth profiles of one case; all field arrays are ``(n_windows, n_bins)`` scalars,
    ``(n_windows, n_bins, 3)`` vectors or ``(n_windows, n_bins, 3, 3)`` tensors; per-species
    arrays have a leading species axis ``(S, n_windows, n_bins, ...)`` in the order of
    ``species`` (the flowing species sorted by type).

    Attributes: ``z (n_bins,)`` bin centres, ``edges (n_bins + 1,)``, ``t (n_windows,)``,
    ``species`` (names), ``large``/``small`` (indices), and every key of :func:`derive`
    plus ``c_large``, ``c_small``, ``shear_rate``, ``inertial_number``.
    """

    def __init__(self, *, case: CaseData, axis: int, kernel: Kernel, edges: np.ndarray,
                 window: int, data: dict[str, np.ndarray], t: np.ndarray,
                 settings: dict[str, Any]) -> None:
        self.case = case
        self.axis = axis
        self.kernel = kernel
        self.edges = edges
        self.z = 0.5 * (edges[1:] + edges[:-1])
        self.window = window
        self.t = t
        self.settings = settings
        self.species = [s.name for s in case.flowing]
        self.large = case.large
        self.small = case.small
        self._data = data

    def __getattr__(self, name: str) -> np.ndarray:
        data = self.__dict__.get("_data", {})
        if name in data:
            return data[name]
        raise AttributeError(f"ProfileFields has no field {name!r}; fields: {sorted(data)}")

    @property
    def names(self) -> list[str]:
        return sorted(self._data)

    def to_hdf5(self, path: str | Path, provenance: dict[str, Any] | None = None) -> Path:
        """Write all fields (units, descriptions, dimension scales) atomically.

        ``provenance`` is the record stored as the file's root attribute ``provenance``
        (:func:`segflow.provenance.provenance`); by default :func:`fields_provenance` builds
        it from the case: its description, the engine and its version, the software
        versions, the dumps read and the coarse-graining settings.
        The profile coordinate is named after its axis (``z``; ``y`` for a 2D chute), also
        recorded as the group attribute ``depth_axis``; :func:`read_fields` reads it (and
        files of layout version 1, where it was always called ``z``) as ``"depth"``.
        """
        from segflow.h5io import Dataset, write_h5

        if provenance is None:
            provenance = fields_provenance(self.case, self.settings)

        dim = self.case.dimension
        u = unit_table(self.case.units, dim)
        axis_name = "xyz"[self.axis]
        ds: dict[str, Any] = {
            axis_name: Dataset(self.z, u["length"], f"bin centres along the {axis_name} axis",
                               dims=(axis_name,)),
            "edges": Dataset(self.edges, u["length"], "bin edges", dims=("edges",)),
            "t": Dataset(self.t, u["time"], "mean time of each window", dims=("t",)),
            **_label_coords(list("xyz"), self.species),
        }
        for name, arr in self._data.items():
            unit, desc = PROFILES.get(name, ("1", name))
            ds[name] = Dataset(arr, u.get(unit, unit), desc,
                               dims=_dims(arr, (axis_name,), name in SPECIES_KEYS))
        return write_h5(path, {"fields": ds}, kind="fields", provenance=provenance,
                        units_system=self.case.units, dimension=dim, attrs={
                            "species": self.species, "settings": self.settings,
                            "case_dir": str(self.case.path), "depth_axis": axis_name})


def profile_fields(
    case_dir: str | Path | CaseData | None = None,
    *,
    frames_iter: Iterable[Frame] | None = None,
    case: CaseData | None = None,
    axis: str | int | None = None,
    nbins: int | None = None,
    bin_edges: np.ndarray | None = None,
    kernel: str = "gaussian",
    width: float | None = None,
    frames: slice | None = None,
    window: int = 1,
    walls: tuple[bool, bool] | None = None,
) -> ProfileFields:
    """Coarse-grained depth profiles, averaged over windows of ``window`` frames.

    Parameters
    ----------
    case_dir
        A case folder (``case.json`` + dumps); alternatively pass ``case`` (a
        :class:`CaseData`, for its species table and axes) and ``frames_iter`` (any iterable of
        :class:`Frame`, e.g. synthetic systems).
    axis
        Profile axis, default the case's ``depth_axis``.
    nbins, bin_edges
        Uniform bins over the box (periodic) or explicit edges (non-periodic: inside the box).
    kernel, width
        ``"gaussian"`` (std ``width``, cut-off ``3 width``) or ``"lucy"`` (cut-off ``3 width``);
        ``width`` defaults to the unweighted mean of the flowing species' diameters
        (:attr:`CaseData.mean_diameter`) and may not be below the smallest.
    frames, window
        Frame slice of the dump, and the number of consecutive frames per time window
        (a trailing incomplete window is dropped).
    walls
        ``(lower, upper)``: which ends of a non-periodic grid are walls. At a wall the mirror
        kernel folds the kernel's part beyond it back into the grid (Weinhart, Thornton,
        Luding & Bokhove 2012, "From discrete particles to continuum fields near a
        boundary"), so mass is conserved and a uniform packing keeps its bulk phi up to the
        wall; put the wall end where the wall is (a flat wall's face, a rough base's mean
        top). At an open end (a grid that cuts through the bed, a free surface) the kernel's
        part beyond it is lost. Default: an end is a wall when it lies on a non-periodic face
        of the box.
    """
    if case_dir is not None:
        case = case_dir if isinstance(case_dir, CaseData) else read_case(case_dir)
    if case is None:
        raise ValueError("profile_fields: give case_dir, or case= together with frames_iter=")
    ax = case.depth_axis if axis is None else axis_index(axis, name="axis")
    w = _check_width(case, width)
    kern = make_kernel(kernel, w)
    if int(window) < 1:
        raise ValueError(f"window={window!r}: need at least one frame per window")
    window = int(window)
    stream, (start, stop, step) = _frame_stream(case, frames, frames_iter)
    grid: Axis | None = None
    wins = _Windows(window)
    dep = None
    jump = None
    for fr in stream:
        if grid is None:
            grid = make_axis(fr.box, ax, nbins=nbins, bin_edges=bin_edges, walls=walls)
            dep = ProfileDeposit(grid, ax, kern, len(case.flowing))
        assert dep is not None
        wins.add(dep.compute(fr), fr.time)
        jump = fr.box.image_velocity[ax]
    if grid is None or not wins.means:
        raise ValueError(f"profile_fields: no complete window of {window} frames in "
                         f"{getattr(case, 'path', 'the frame stream')} (frames={frames})")
    f = case.flow_axis
    data = wins.fields(case, dim=case.dimension, f=f, g=ax)
    vf = data["velocity"][..., f]
    data["shear_rate"] = np.stack([_gradient(v, grid, float(jump[f])) for v in vf])
    rho_p = _safe_div(data["density"], data["phi"])
    with np.errstate(invalid="ignore", divide="ignore"):
        data["inertial_number"] = (np.abs(data["shear_rate"]) * data["mean_diameter"]
                                   / np.sqrt(data["pressure"] / rho_p))
    settings = {"axis": "xyz"[ax], "kernel": kern.name, "width": kern.width,
                "cutoff": kern.cutoff, "window": window, "frames": [start, stop, step],
                "n_bins": grid.n, "periodic": grid.period is not None,
                "walls": list(grid.walls)}
    return ProfileFields(case=case, axis=ax, kernel=kern, edges=grid.edges, window=window,
                         data=data, t=np.asarray(wins.times), settings=settings)


def _gradient(v: np.ndarray, grid: Axis, jump: float) -> np.ndarray:
    """d v / d z on the bin centres; periodic grids use the image values ``v -+ jump``."""
    z = grid.centers
    if grid.period is None:
        if v.size < 2:
            return np.full_like(v, np.nan)
        return np.gradient(v, z)
    L = grid.period
    vv = np.concatenate([[v[-1] - jump], v, [v[0] + jump]])
    zz = np.concatenate([[z[-1] - L], z, [z[0] + L]])
    return (vv[2:] - vv[:-2]) / (zz[2:] - zz[:-2])


# --------------------------------------------------------------------------- grid fields
class _GridFields:
    """What the (r, z) and 3D field sets share: fields as attributes, the HDF5 layout."""

    case: CaseData
    t: np.ndarray
    settings: dict[str, Any]
    _data: dict[str, np.ndarray]

    def __getattr__(self, name: str) -> np.ndarray:
        data = self.__dict__.get("_data", {})
        if name in data:
            return data[name]
        raise AttributeError(f"{type(self).__name__} has no field {name!r}; "
                             f"fields: {sorted(data)}")

    def _coordinates(self) -> dict[str, tuple[np.ndarray, str]]:
        raise NotImplementedError

    def _describe(self, name: str, unit: str, desc: str) -> tuple[str, str]:
        return unit, desc

    def _components(self) -> list[str]:
        return list("xyz")

    def _edges(self) -> list[np.ndarray]:
        raise NotImplementedError

    def to_hdf5(self, path: str | Path, provenance: dict[str, Any] | None = None, *,
                xdmf: bool = True) -> Path:
        """Write all fields (units, descriptions, dimension scales) atomically, and beside
        the file an XDMF description (``.xmf``, :func:`segflow.h5io.write_xdmf`) of the cell
        fields on the grid of ``mesh_nodes`` (the cell corners' Cartesian coordinates, for
        the (r, z) grid ``(r, z)`` pairs), which ParaView opens. ``provenance`` defaults to
        :func:`fields_provenance` of the case (see :meth:`ProfileFields.to_hdf5`)."""
        from segflow.h5io import Dataset, write_h5, write_xdmf

        if provenance is None:
            provenance = fields_provenance(self.case, self.settings)

        u = unit_table(self.case.units, self.case.dimension)
        coords = self._coordinates()
        space = tuple(coords)
        ds: dict[str, Any] = {name: Dataset(c, u["length"], desc, dims=(name,))
                              for name, (c, desc) in coords.items()}
        for name, e in zip(space, self._edges(), strict=True):
            ds[f"{name}_edges"] = Dataset(e, u["length"], f"cell edges along {name}",
                                          dims=(f"{name}_edges",))
        nodes = np.stack(np.meshgrid(*self._edges(), indexing="ij"), axis=-1)
        ds["mesh_nodes"] = Dataset(nodes, u["length"], "cell corner coordinates "
                                   f"({', '.join(space)}) of the XDMF mesh",
                                   dims=(*(f"{n}_edges" for n in space), "mesh_axis"))
        ds["mesh_axis"] = Dataset(np.array(space), "1", "coordinate of mesh_nodes",
                                  dims=("mesh_axis",))
        ds["t"] = Dataset(self.t, u["time"], "mean time of each window", dims=("t",))
        ds.update(_label_coords(self._components(), [s.name for s in self.case.flowing]))
        for name, arr in self._data.items():
            unit, desc = self._describe(name, *PROFILES.get(name, ("1", name)))
            ds[name] = Dataset(arr, u.get(unit, unit), desc,
                               dims=_dims(arr, space, name in SPECIES_KEYS))
        out = write_h5(path, {"fields": ds}, kind="fields", provenance=provenance,
                       units_system=self.case.units, dimension=self.case.dimension,
                       attrs={"settings": self.settings})
        if xdmf:
            write_xdmf(out, group="fields")
        return out


# --------------------------------------------------------------------------- annular (r, z)
class AnnularFields(_GridFields):
    """Axisymmetric ``(r, z)`` fields of the annular cell.

    Arrays are ``(n_windows, n_r, n_z)`` scalars, ``(n_windows, n_r, n_z, 3)`` vectors in the
    cylindrical basis ``(e_r, e_theta, e_z)`` and ``(n_windows, n_r, n_z, 3, 3)`` tensors in
    that basis; per-species arrays lead with the species axis. Coordinates ``r (n_r,)``,
    ``z (n_z,)``. Keys as in :func:`derive` plus ``omega``, ``c_large``, ``c_small``.
    """

    def __init__(self, case: CaseData, r_edges: np.ndarray, z_edges: np.ndarray,
                 t: np.ndarray, data: dict[str, np.ndarray], settings: dict[str, Any]) -> None:
        self.case = case
        self.r_edges, self.z_edges = r_edges, z_edges
        self.r = 0.5 * (r_edges[1:] + r_edges[:-1])
        self.z = 0.5 * (z_edges[1:] + z_edges[:-1])
        self.t = t
        self.settings = settings
        self._data = data

    def _coordinates(self) -> dict[str, tuple[np.ndarray, str]]:
        return {"r": (self.r, "radial bin centres"), "z": (self.z, "vertical bin centres")}

    def _edges(self) -> list[np.ndarray]:
        return [self.r_edges, self.z_edges]

    def _components(self) -> list[str]:
        return ["r", "theta", "z"]

    def _describe(self, name: str, unit: str, desc: str) -> tuple[str, str]:
        if name == "omega":
            unit, desc = "rate", "angular velocity sum m r v_theta / sum m r^2"
            return unit, desc
        return unit, desc + " (cylindrical basis r, theta, z)"


def annular_fields(
    case_dir: str | Path | CaseData | None = None,
    *,
    frames_iter: Iterable[Frame] | None = None,
    case: CaseData | None = None,
    nr: int = 20,
    nz: int = 20,
    r_range: tuple[float, float] | None = None,
    z_range: tuple[float, float] | None = None,
    center: tuple[float, float] | None = None,
    kernel: str = "gaussian",
    width: float | None = None,
    frames: slice | None = None,
    window: int = 1,
    n_quad: int = 3,
    walls: dict[str, tuple[bool, bool]] | None = None,
) -> AnnularFields:
    """Axisymmetric (r, z) fields of an annular cell (rotation axis along z).

    The kernel is the product ``psi(r - r_i) psi(z - z_i)`` of 1D kernels in the radial and
    vertical coordinates, integrated over each annular cell, divided by the cell volume
    ``pi (r_1^2 - r_0^2) (z_1 - z_0)``; with walls at the grid ends (the default, below) mass
    is conserved to round-off. The contact
    branch line integral uses ``n_quad`` Gauss-Legendre points on each half-contact arm
    (the integral of the contact stress over the grid stays exact). Vectors and tensors are
    rotated into the local cylindrical basis of each grain / quadrature point.
    ``center`` defaults to the middle of the box in x-y; ``r_range`` to
    ``(0, min(Lx, Ly)/2)``; ``z_range`` to the box. Wall contacts (``*_fx``... columns) enter
    the boundary term.

    ``walls = {"r": (inner, outer), "z": (bottom, top)}`` marks the grid ends that are walls,
    where the kernel is mirrored back into the grid (:func:`profile_fields`); default: both
    radial ends (``r_range`` should be the walls' faces; ``r = 0`` is always a mirror) and the
    z ends that lie on the box faces. The radial mirror is exact for mass; for a uniform
    packing at a curved wall of radius ``R`` it leaves a relative bias of about
    ``w^2 / (2 R dr)`` in the wall cell (``w`` the kernel width, ``dr`` the cell width).
    """
    if case_dir is not None:
        case = case_dir if isinstance(case_dir, CaseData) else read_case(case_dir)
    if case is None:
        raise ValueError("annular_fields: give case_dir, or case= together with frames_iter=")
    if case.dimension != 3:
        raise ValueError(f"annular_fields needs a 3D case; {case.path} has dimension "
                         f"{case.dimension}")
    kern = make_kernel(kernel, _check_width(case, width))
    stream, _ = _frame_stream(case, frames, frames_iter)
    raxis = zaxis = None
    wins = _Windows(window)
    ctr = None
    dep = None
    for fr in stream:
        if dep is None:
            box = fr.box
            ctr = (box.lo + 0.5 * box.lengths)[:2] if center is None else np.asarray(center)
            r0, r1 = r_range if r_range is not None else (0.0, 0.5 * min(box.lengths[:2]))
            if r0 < 0 or r1 <= r0:
                raise ValueError(f"r_range={r_range!r}: need 0 <= r0 < r1")
            wall = dict(walls or {})
            unknown = sorted(set(wall) - {"r", "z"})
            if unknown:
                raise ValueError(f"walls: unknown keys {unknown}; allowed 'r', 'z'")
            rw = tuple(wall.get("r", (True, True)))
            raxis = Axis(edges=np.linspace(r0, r1, int(nr) + 1),
                         walls=(bool(rw[0]) or r0 == 0.0, bool(rw[1])))
            zr = z_range if z_range is not None else (box.lo[2], box.hi[2])
            zaxis = make_axis(box, 2, nbins=nz, lo=zr[0], hi=zr[1], name="z_range",
                              walls=wall.get("z"))
            dep = AnnularDeposit(raxis, zaxis, kern, len(case.flowing), ctr, n_quad=n_quad)
        wins.add(dep.compute(fr), fr.time)
    if not wins.means or raxis is None or zaxis is None:
        raise ValueError(f"annular_fields: no complete window of {window} frames")
    data = wins.fields(case, dim=3, f=1, g=0)   # shear stress tau_r_theta
    ang = np.stack([e["angular_momentum"].sum(0) for e in wins.means])
    mom_inertia = np.stack([e["inertia"].sum(0) for e in wins.means])
    data["omega"] = _safe_div(ang, mom_inertia)
    settings = {"kernel": kern.name, "width": kern.width, "window": window, "nr": int(nr),
                "nz": int(nz), "center": list(map(float, ctr)), "n_quad": int(n_quad),
                "walls": {"r": list(raxis.walls), "z": list(zaxis.walls)}}
    return AnnularFields(case, raxis.edges, zaxis.edges, np.asarray(wins.times), data, settings)


# --------------------------------------------------------------------------- 3D boxes
class BoxFields(_GridFields):
    """Cartesian 3D fields: arrays ``(n_windows, n_x, n_y, n_z)`` (+ ``(3,)`` / ``(3, 3)``),
    per-species arrays lead with the species axis; coordinates ``x, y, z`` (bin centres)
    and ``edges`` (three arrays). Keys as in :func:`derive` plus ``c_large``, ``c_small``.
    """

    def __init__(self, case: CaseData, edges: list[np.ndarray], t: np.ndarray,
                 data: dict[str, np.ndarray], settings: dict[str, Any]) -> None:
        self.case = case
        self.edges = edges
        self.x, self.y, self.z = (0.5 * (e[1:] + e[:-1]) for e in edges)
        self.t = t
        self.settings = settings
        self._data = data

    def _coordinates(self) -> dict[str, tuple[np.ndarray, str]]:
        return {name: (c, f"bin centres along {name}")
                for name, c in (("x", self.x), ("y", self.y), ("z", self.z))}

    def _edges(self) -> list[np.ndarray]:
        return list(self.edges)


def box_fields(
    case_dir: str | Path | CaseData | None = None,
    *,
    frames_iter: Iterable[Frame] | None = None,
    case: CaseData | None = None,
    nbins: tuple[int, int, int] = (8, 8, 8),
    kernel: str = "gaussian",
    width: float | None = None,
    frames: slice | None = None,
    window: int = 1,
    n_quad: int = 3,
    walls: tuple[tuple[bool, bool], tuple[bool, bool], tuple[bool, bool]] | None = None,
) -> BoxFields:
    """Cartesian 3D fields on ``nbins`` uniform cells spanning an orthogonal box.

    Product kernel of 1D kernels in x, y, z (exact cell integrals; periodic axes wrap),
    branch line integral by ``n_quad`` Gauss-Legendre points per half-contact arm.
    Tilted (Lees-Edwards) boxes are refused: their fields are uniform along the flow and
    :func:`profile_fields` handles them exactly. ``walls`` gives ``(lower, upper)`` flags per
    axis (mirror kernel, see :func:`profile_fields`); default: the non-periodic box faces.
    """
    if case_dir is not None:
        case = case_dir if isinstance(case_dir, CaseData) else read_case(case_dir)
    if case is None:
        raise ValueError("box_fields: give case_dir, or case= together with frames_iter=")
    if len(tuple(nbins)) != 3:
        raise ValueError(f"nbins={nbins!r}: need three bin counts (n_x, n_y, n_z)")
    kern = make_kernel(kernel, _check_width(case, width))
    stream, _ = _frame_stream(case, frames, frames_iter)
    wins = _Windows(window)
    dep = None
    axes: list[Axis] = []
    for fr in stream:
        if fr.box.is_triclinic:
            raise ValueError(f"box_fields: step {fr.step} has a tilted box (tilt "
                             f"{fr.box.tilt.tolist()}); use profile_fields for Lees-Edwards "
                             "cells")
        if dep is None:
            axes = [make_axis(fr.box, d, nbins=int(n), name=f"nbins[{d}]",
                              walls=None if walls is None else walls[d])
                    for d, n in enumerate(nbins)]
            vol = np.einsum("i,j,k->ijk", *(a.widths for a in axes))
            dep = GridDeposit(axes, kern, len(case.flowing), lambda x: (x, None), vol,
                              n_quad=n_quad)
        wins.add(dep.compute(fr), fr.time)
    if not wins.means:
        raise ValueError(f"box_fields: no complete window of {window} frames")
    data = wins.fields(case, dim=case.dimension, f=case.flow_axis, g=case.depth_axis)
    settings = {"kernel": kern.name, "width": kern.width, "window": window,
                "nbins": [int(n) for n in nbins], "n_quad": int(n_quad),
                "walls": [list(a.walls) for a in axes]}
    return BoxFields(case, [a.edges for a in axes], np.asarray(wins.times), data, settings)


# --------------------------------------------------------------------------- work, progress
#: kernel weights a coarse-graining may evaluate before it asks for confirmation: about
#: five minutes at the ~1e7 weights per second measured on one loaded core
MAX_WORK = 3e9
_RATE = 1e7


class WorkTooLarge(ValueError):
    """The expected work of a coarse-graining is above the bound; confirm to run it."""


@dataclass(frozen=True)
class FieldsWork:
    """What a coarse-graining will cost, from the first frame, before any of it runs.

    ``frames`` to read (``exact`` False: estimated from the file size), ``grains`` flowing
    grains and ``contacts`` contacts per frame, ``cells`` grid cells, ``per_grain`` and
    ``per_contact`` the cells one kernel (one half-contact segment) reaches. ``weights`` is
    the number of kernel weights evaluated: two passes over the grains (mass and momentum,
    then the fluctuations) and two halves per contact, ``n_quad`` points each on N-D grids.
    """

    frames: int
    exact: bool
    grains: int
    contacts: int
    cells: int
    per_grain: int
    per_contact: int
    n_quad: int = 1
    columns: int = 16

    @property
    def weights(self) -> float:
        return float(self.frames) * (2.0 * self.grains * self.per_grain
                                     + 2.0 * self.n_quad * self.contacts * self.per_contact)

    @property
    def memory(self) -> float:
        """Peak memory estimate [bytes]: one frame's arrays, the deposition chunks (bounded
        by :data:`postprocess.coarse._ENTRIES`), and the per-window fields."""
        from postprocess.coarse import _ENTRIES

        frame = 8.0 * (self.grains * (self.columns + 30) + self.contacts * 40)
        band = 8.0 * 12 * min(_ENTRIES, 8192 * max(self.per_grain, self.per_contact))
        fields = 8.0 * self.cells * 400 * max(self.frames, 1)
        return frame + band + fields

    def line(self) -> str:
        about = "" if self.exact else "about "
        secs = self.weights / _RATE
        took = f"{secs:.2g} s" if secs < 60 else f"{secs / 60:.2g} min"
        return (f"expected work: {about}{self.frames} frames x {self.grains} grains"
                + (f" (+ {self.contacts} contacts)" if self.contacts else "")
                + f" x {self.per_grain} weights per grain on a grid of {self.cells} "
                f"cells = {self.weights:.3g} kernel weights (about {took} at "
                f"{_RATE:.0e}/s), peak memory about {self.memory / 2**20:.0f} MB")

    def check(self, max_work: float = MAX_WORK, confirm: bool = False) -> None:
        """Raise :class:`WorkTooLarge` above ``max_work`` kernel weights unless ``confirm``."""
        if confirm or self.weights <= max_work:
            return
        raise WorkTooLarge(
            f"{self.line()}; that is above the bound of {max_work:.3g} kernel weights: "
            "rerun with --yes (or a larger --max-work), or read fewer frames, use fewer "
            "bins or a narrower kernel")


def _reach(span: float, widths: np.ndarray) -> int:
    """Cells of the given widths that a support of length ``span`` overlaps (at most)."""
    return int(np.ceil(span / float(np.min(widths)))) + 1


def estimate_work(case: CaseData, first: Frame, axes: list[Axis], kernel: Kernel, *,
                  frames: int, exact: bool, contacts: int, n_quad: int = 1) -> FieldsWork:
    """:class:`FieldsWork` of coarse-graining ``frames`` frames like ``first`` on ``axes``."""
    flow = first.species >= 0
    dmax = float(2.0 * first.radius[flow].max()) if np.any(flow) else 0.0
    c = kernel.cutoff
    per_grain = int(np.prod([_reach(2 * c, a.widths) for a in axes]))
    per_contact = int(np.prod([_reach(2 * c + dmax, a.widths) for a in axes]))
    return FieldsWork(frames=frames, exact=exact, grains=int(flow.sum()), contacts=contacts,
                      cells=int(np.prod([a.n for a in axes])), per_grain=per_grain,
                      per_contact=per_contact, n_quad=n_quad)


def track_frames(frames: Iterable[Frame], total: int, report: Any, *,
                 interval: float = 10.0, exact: bool = True) -> Iterable[Frame]:
    """Pass ``frames`` through, calling ``report(line)`` at most every ``interval`` seconds
    with the frames done, the time taken and the time left (a progress tracker)."""
    import time

    t0 = last = time.monotonic()
    k = 0
    for k, fr in enumerate(frames, 1):
        yield fr
        now = time.monotonic()
        if report is not None and now - last >= interval:
            last = now
            done = now - t0
            of = f" of {'' if exact else 'about '}{total}" if total else ""
            left = (f", about {done * max(total - k, 0) / k:.0f} s left"
                    if total and k < total else "")
            report(f"fields: frame {k}{of} done in {done:.0f} s{left}")
    if report is not None and time.monotonic() - t0 >= interval:
        report(f"fields: {k} frames in {time.monotonic() - t0:.0f} s")


# --------------------------------------------------------------------------- case folders
@dataclass(frozen=True)
class FlowRegion:
    """The part of a cell that the grains flow in: the default grid of its fields.

    ``grid`` is ``"profile"`` (bins along ``axis`` over ``[lo, hi]``, or the whole periodic
    box when ``periodic``) or ``"annular"`` (``r_range`` x ``[lo, hi]`` in z);
    ``walls`` the (lower, upper) wall flags along ``axis`` / z (mirror kernel), the radial
    ends are walls. ``why`` says in words where the region comes from.
    """

    grid: str
    axis: int
    lo: float
    hi: float
    walls: tuple[bool, bool]
    periodic: bool = False
    r_range: tuple[float, float] | None = None
    why: str = ""

    @property
    def length(self) -> float:
        return self.hi - self.lo


#: a slab one mean diameter thick belongs to the bed when its solid fraction exceeds this
#: fraction of the densest slab's (grains flying above the bed do not move its surface)
SURFACE_FRACTION = 0.05


def _top(first: Frame, axis: int, lo: float, d: float, margin: float, box_hi: float) -> float:
    """The bed's free surface along ``axis`` plus ``margin``, capped at the box: the top of
    the highest slab (one diameter ``d`` thick, from ``lo`` up) whose solid fraction exceeds
    :data:`SURFACE_FRACTION` of the densest slab's, and never above the highest grain's top."""
    flow = first.species >= 0
    x = first.x[flow, axis]
    top = float(np.max(x + first.radius[flow]))
    n = max(1, int(np.ceil((top - lo) / d)))
    edges = lo + d * np.arange(n + 1)
    solid, _ = np.histogram(x, bins=edges, weights=first.volume[flow])
    dense = np.flatnonzero(solid > SURFACE_FRACTION * solid.max())
    surface = min(float(edges[dense[-1] + 1]), top) if dense.size else top
    return min(surface + margin, box_hi)


def bed_top(case: CaseData, axis: int, *, nbins: int, kernel: str = "gaussian",
            fraction: float = 0.5) -> float:
    """The top of the bed along ``axis`` from a coarse pass over the whole box in the first
    frame: the upper edge of the highest of ``nbins`` bins whose solid fraction exceeds
    ``fraction`` of the densest bin's (the kernel smooths a loose or thin deposit)."""
    coarse = profile_fields(case, nbins=nbins, axis=axis, kernel=kernel, window=1,
                            frames=slice(0, 1))
    phi = np.nan_to_num(coarse.phi[0])
    inside = np.flatnonzero(phi > fraction * phi.max())
    return float(coarse.edges[inside[-1] + 1])


def flow_region(case: CaseData, first: Frame, cutoff: float, *,
                surface: Callable[[int], float] | None = None) -> FlowRegion:
    """Where the grains of a segflow case flow, from its cell and its first frame.

    The cell says where the flow is bounded (:meth:`segflow.cells.CellType.flow_bounds`):

    * chute: along the bed normal from the rough base's mean top (``1.25 d_base``: the base
      grains' centres lie in ``[d_base/2, d_base]``), a wall, up to the free surface of the
      first frame plus ``cutoff`` (open), so the bed's kernels lie on the grid (the surface:
      ``surface(axis)`` when given, e.g. :func:`bed_top`, else :func:`_top`; a grain flying
      higher loses the part of its kernel beyond the open top);
    * shear cell: the whole periodic depth of the Lees-Edwards box;
    * annular cell: the gap between the cylinders' faces (the wall grains' fronts), walls
      both; split-bottom cell: from the axis to the outer wall; both in z from the bottom
      (the rough base's mean top, or the flat floor) to the free surface plus ``cutoff``;
    * any other folder (no cell, or no case description or geometry record): the whole box
      along the depth axis.
    """
    box = first.box
    cell = case.cell
    bounds = cell.flow_bounds(case.case, case.geometry) if cell is not None else None
    if bounds is None:
        ax = case.depth_axis
        periodic = bool(box.periodic[ax])
        return FlowRegion("profile", ax, float(box.lo[ax]), float(box.hi[ax]),
                          (not periodic, not periodic), periodic=periodic, why="the whole box")
    ax = axis_index(bounds.axis)
    if bounds.periodic or bounds.floor is None:
        return FlowRegion(bounds.grid, ax, float(box.lo[ax]), float(box.hi[ax]),
                          (False, False), periodic=bounds.periodic, why=bounds.why)
    lo = bounds.floor
    box_hi = float(box.hi[ax])
    if not bounds.free_surface:
        hi = box_hi
    elif surface is not None:
        hi = min(surface(ax) + cutoff, box_hi)
    else:
        hi = _top(first, ax, lo, case.mean_diameter, cutoff, box_hi)
    top = "the free surface plus the kernel cut-off" if cutoff else "the free surface"
    if bounds.r_range is None:
        why = f"the bed: from {bounds.why} {lo:g} to {top}, {hi:g}"
    else:
        r0, r1 = bounds.r_range
        why = f"the gap r in [{r0:g}, {r1:g}] from {bounds.why} {lo:g} to {top} {hi:g}"
    return FlowRegion(bounds.grid, ax, lo, hi, (True, False), r_range=bounds.r_range, why=why)


def _default_bins(length: float, d: float) -> int:
    """One bin per mean grain diameter, 4 to 100 bins."""
    return int(np.clip(round(length / d), 4, 100))


def case_fields(
    case_dir: str | Path | CaseData,
    *,
    nbins: int | tuple[int, int] | None = None,
    kernel: str = "gaussian",
    width: float | None = None,
    window: int = 1,
    frames: slice | None = None,
    max_work: float = MAX_WORK,
    confirm: bool = False,
    report: Any = None,
) -> ProfileFields | AnnularFields:
    """Fields of a segflow case folder (what ``segflow run`` writes) on the default grid of
    its cell (:func:`flow_region`): depth profiles of chutes and shear cells, (r, z) fields of
    annular and split-bottom cells (``segflow fields CASE_DIR``).

    ``nbins`` defaults to one bin per mean diameter over the region (4 to 100; a pair
    ``(nr, nz)`` for (r, z) grids); ``width`` to :attr:`CaseData.mean_diameter`. Before
    reading more than the first frame the width is checked against the region (its cut-off
    ``3 width`` must fit in it) and the expected work (:class:`FieldsWork`) is passed to
    ``report`` and refused above ``max_work`` unless ``confirm``; ``report`` then gets a
    progress line every 10 s.
    """
    from postprocess.reader import count_frames, first_entries

    case = case_dir if isinstance(case_dir, CaseData) else read_case(case_dir)
    start, stop, step = _frame_selection(frames)
    w = _check_width(case, width)
    kern = make_kernel(kernel, w)
    first = next(iter_frames(case, start, stop, step, contacts=False), None)
    if first is None:
        raise ValueError(f"{case.particles_path}: no frames to coarse-grain")
    region = flow_region(case, first, kern.cutoff)
    spans = {"xyz"[region.axis]: region.length}
    if region.r_range is not None:
        spans = {"r": region.r_range[1] - region.r_range[0], "z": region.length}
    check_width_fits(kern, spans, case)
    d = case.mean_diameter
    n_all, exact = count_frames(case.particles_path)
    n_frames = len(range(start, n_all if stop is None else min(stop, n_all), step))
    contacts = 0 if case.contacts_path is None else first_entries(case.contacts_path)
    if region.grid == "annular":
        assert region.r_range is not None
        r0, r1 = region.r_range
        nr, nz = ((nbins, nbins) if isinstance(nbins, int) else nbins) if nbins else (
            _default_bins(r1 - r0, d), _default_bins(region.length, d))
        axes = [Axis(edges=np.linspace(r0, r1, int(nr) + 1)),
                Axis(edges=np.linspace(region.lo, region.hi, int(nz) + 1))]
        work = estimate_work(case, first, axes, kern, frames=n_frames, exact=exact,
                             contacts=contacts, n_quad=3)
    else:
        if nbins is not None and not isinstance(nbins, int):
            raise ValueError(f"nbins={nbins!r}: a profile takes one bin count")
        nb = int(nbins) if nbins else _default_bins(region.length, d)
        axes = [Axis(edges=np.linspace(region.lo, region.hi, nb + 1))]
        work = estimate_work(case, first, axes, kern, frames=n_frames, exact=exact,
                             contacts=contacts)
    work.check(max_work, confirm)
    if report is not None:
        report(f"fields of {case.path}: {region.why}")
        report(work.line())
    stream = track_frames(iter_frames(case, start, stop, step), n_frames, report,
                          exact=exact)
    if region.grid == "annular":
        return annular_fields(case=case, frames_iter=stream, nr=len(axes[0].widths),
                              nz=len(axes[1].widths), r_range=region.r_range,
                              z_range=(region.lo, region.hi), kernel=kern, width=w,
                              window=window, walls={"r": (True, True), "z": region.walls})
    edges = None if region.periodic else axes[0].edges
    return profile_fields(case=case, frames_iter=stream, axis=region.axis,
                          nbins=len(axes[0].widths) if region.periodic else None,
                          bin_edges=edges, kernel=kern, width=w, window=window,
                          walls=None if region.periodic else region.walls, frames=frames)


def check_width_fits(kernel: Kernel, lengths: dict[str, float], case: CaseData) -> None:
    """Refuse a kernel whose cut-off ``3 width`` exceeds the grid along an axis: every bin
    would average over the whole region (and the kernel wrap around it many times)."""
    for name, length in lengths.items():
        if kernel.cutoff > length:
            raise ValueError(
                f"kernel width {kernel.width:g} (cut-off {kernel.cutoff:g}) does not fit the "
                f"grid along {name} (length {length:g}): it must be at most {length / 3:.3g}; "
                f"choose a width near the grain diameter ({case.mean_diameter:g}, the mean "
                f"flowing diameter of {case.source})")
