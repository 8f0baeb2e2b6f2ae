"""Finite-volume grids: 1D depth grid, 2D Cartesian (x, z) and axisymmetric (r, z).

Every grid exposes the same face-based description used by the solvers:

* ``volumes`` ``(N_cells,)``: cell volumes (per unit area in 1D, per unit width in 2D
  Cartesian, per radian in axisymmetric grids, i.e. :math:`\\int r\\,dr\\,dz`);
* ``face_left``, ``face_right`` ``(N_faces,)``: the two cells of each interior face; the face
  normal points from ``left`` to ``right`` and along ``face_axis``;
* ``face_area`` ``(N_faces,)`` and ``face_dist`` ``(N_faces,)`` (centre-to-centre distance);
* ``gradient(values)`` ``(N_cells, ndim)``: a cell-centred gradient (second order).

Cells are numbered C-order over ``shape`` (last axis fastest), so ``values.reshape(shape)``
gives the field on the grid. Lengths are in whatever unit the caller uses (m or grain
diameters); the solvers are unit-agnostic as long as the set is consistent.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from continuum.errors import ParameterError

FloatArray = NDArray[np.float64]


def _uniform_faces(name: str, lo: float, hi: float, n: int) -> FloatArray:
    if not (np.isfinite(lo) and np.isfinite(hi) and hi > lo):
        raise ParameterError(name, (lo, hi), "the interval must have hi > lo")
    if int(n) < 2:
        raise ParameterError(f"n ({name})", n, "need at least 2 cells")
    return np.linspace(lo, hi, int(n) + 1)


@dataclass
class _FaceGrid:
    shape: tuple[int, ...]
    axes: tuple[str, ...]
    faces: tuple[FloatArray, ...]
    volumes: FloatArray = field(init=False)
    face_left: NDArray[np.int64] = field(init=False)
    face_right: NDArray[np.int64] = field(init=False)
    face_area: FloatArray = field(init=False)
    face_dist: FloatArray = field(init=False)
    face_axis: NDArray[np.int64] = field(init=False)
    face_pos: FloatArray = field(init=False)

    @property
    def centres(self) -> tuple[FloatArray, ...]:
        """Cell-centre coordinates along each axis."""
        return tuple(0.5 * (f[1:] + f[:-1]) for f in self.faces)

    @property
    def spacing(self) -> tuple[FloatArray, ...]:
        return tuple(np.diff(f) for f in self.faces)

    @property
    def n_cells(self) -> int:
        return math.prod(self.shape)

    @property
    def ndim(self) -> int:
        return len(self.shape)

    def mesh(self) -> tuple[FloatArray, ...]:
        """Cell-centre coordinate arrays broadcast to ``shape`` (``indexing='ij'``)."""
        return tuple(np.meshgrid(*self.centres, indexing="ij"))

    def _metric(self, axis: int, face_coords: tuple[FloatArray, ...]) -> FloatArray:
        """Face area factor for faces normal to ``axis`` (1 for Cartesian)."""
        return np.ones(1)

    def _volume_factor(self) -> FloatArray:
        vol = np.ones(self.shape)
        for ax, h in enumerate(self.spacing):
            sh = [1] * self.ndim
            sh[ax] = -1
            vol = vol * h.reshape(sh)
        return vol

    def _build(self) -> None:
        idx = np.arange(self.n_cells).reshape(self.shape)
        self.volumes = self._volume_factor().ravel()
        left, right, area, dist, axis, pos = [], [], [], [], [], []
        cen = self.centres
        sp = self.spacing
        for ax in range(self.ndim):
            sl_l = [slice(None)] * self.ndim
            sl_r = [slice(None)] * self.ndim
            sl_l[ax] = slice(0, -1)
            sl_r[ax] = slice(1, None)
            L = idx[tuple(sl_l)].ravel()
            R = idx[tuple(sl_r)].ravel()
            a = self._face_area(ax)[tuple(sl_l)].ravel()
            d = np.diff(cen[ax])
            dshape = [1] * self.ndim
            dshape[ax] = -1
            dd = np.broadcast_to(d.reshape(dshape), idx[tuple(sl_l)].shape).ravel()
            p = np.broadcast_to(
                self.faces[ax][1:-1].reshape(dshape), idx[tuple(sl_l)].shape
            ).ravel()
            left.append(L)
            right.append(R)
            area.append(a)
            dist.append(dd)
            axis.append(np.full(L.size, ax))
            pos.append(p)
        del sp
        self.face_left = np.concatenate(left)
        self.face_right = np.concatenate(right)
        self.face_area = np.concatenate(area)
        self.face_dist = np.concatenate(dist)
        self.face_axis = np.concatenate(axis)
        self.face_pos = np.concatenate(pos)

    def _face_area(self, ax: int) -> FloatArray:
        """Area of the faces normal to axis ``ax`` for each cell (face on its high side)."""
        area = np.ones(self.shape)
        for other, h in enumerate(self.spacing):
            if other == ax:
                continue
            sh = [1] * self.ndim
            sh[other] = -1
            area = area * h.reshape(sh)
        return area

    def gradient(self, values: FloatArray) -> FloatArray:
        """Cell-centred gradient ``(N_cells, ndim)`` (central inside, one-sided at walls)."""
        v = np.asarray(values, dtype=float).reshape(self.shape)
        grads = (
            np.gradient(v, *self.centres, edge_order=2)
            if self.ndim > 1
            else [np.gradient(v, self.centres[0], edge_order=2)]
        )
        return np.stack([g.ravel() for g in grads], axis=-1)

    def to_faces(self, values: FloatArray) -> FloatArray:
        """Interpolate cell values to interior faces (linear in position)."""
        v = np.asarray(values, dtype=float).ravel()
        # weights from distances (uniform grids: arithmetic mean)
        return 0.5 * (v[self.face_left] + v[self.face_right])

    def face_gradient(self, values: FloatArray) -> FloatArray:
        """Normal derivative at interior faces (left -> right)."""
        v = np.asarray(values, dtype=float).ravel()
        return (v[self.face_right] - v[self.face_left]) / self.face_dist


class Grid1D(_FaceGrid):
    """Uniform 1D grid through the depth, ``z`` upward from the base.

    Parameters
    ----------
    z0, z1
        Base and top of the layer (length units).
    n
        Number of cells.
    """

    def __init__(self, *, z0: float, z1: float, n: int) -> None:
        super().__init__(shape=(int(n),), axes=("z",), faces=(_uniform_faces("z", z0, z1, n),))
        self._build()

    @classmethod
    def from_centres(cls, z: FloatArray) -> Grid1D:
        """Grid whose cell centres are the uniformly spaced ``z`` (e.g. DEM bin centres)."""
        z = np.asarray(z, dtype=float)
        if z.ndim != 1 or z.size < 2:
            raise ParameterError("z", f"shape {z.shape}", "need a 1D array of >= 2 cell centres")
        h = np.diff(z)
        if np.any(h <= 0) or np.ptp(h) > 1e-6 * abs(h.mean()):
            raise ParameterError(
                "z",
                "non-uniform or decreasing",
                "cell centres must be uniformly spaced and increasing",
            )
        dz = h.mean()
        return cls(z0=z[0] - 0.5 * dz, z1=z[-1] + 0.5 * dz, n=z.size)

    @property
    def z(self) -> FloatArray:
        return self.centres[0]

    @property
    def dz(self) -> float:
        return float(self.spacing[0][0])


class CartesianGrid2D(_FaceGrid):
    """Uniform 2D grid in (x, z): x downstream, z upward; unit width in y."""

    def __init__(self, *, x: tuple[float, float], z: tuple[float, float], nx: int, nz: int) -> None:
        super().__init__(
            shape=(int(nx), int(nz)),
            axes=("x", "z"),
            faces=(_uniform_faces("x", *x, nx), _uniform_faces("z", *z, nz)),
        )
        self._build()


class AxisymmetricGrid(_FaceGrid):
    """Uniform grid in (r, z) for axisymmetric fields; volumes and areas per radian.

    ``r0`` may be 0 (the axis), in which case the axis face has zero area.
    """

    def __init__(self, *, r: tuple[float, float], z: tuple[float, float], nr: int, nz: int) -> None:
        if r[0] < 0:
            raise ParameterError("r", r, "radii must be >= 0")
        super().__init__(
            shape=(int(nr), int(nz)),
            axes=("r", "z"),
            faces=(_uniform_faces("r", *r, nr), _uniform_faces("z", *z, nz)),
        )
        self._build()

    def _volume_factor(self) -> FloatArray:
        rf = self.faces[0]
        dz = self.spacing[1]
        vr = 0.5 * (rf[1:] ** 2 - rf[:-1] ** 2)
        return vr[:, None] * dz[None, :]

    def _face_area(self, ax: int) -> FloatArray:
        rf = self.faces[0]
        rc = self.centres[0]
        dr = self.spacing[0]
        dz = self.spacing[1]
        if ax == 0:  # faces at r = rf[i+1], area r dz
            return np.broadcast_to(rf[1:, None] * dz[None, :], self.shape).copy()
        vr = 0.5 * (rf[1:] ** 2 - rf[:-1] ** 2)
        del rc, dr
        return np.broadcast_to(vr[:, None], self.shape).copy()
