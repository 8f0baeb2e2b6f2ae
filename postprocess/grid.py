"""Coarse-graining on multi-dimensional grids: axisymmetric (r, z) and Cartesian 3D boxes.

The kernel is a product of the 1D kernels of :mod:`postprocess.kernels` in the grid
coordinates, integrated exactly over each cell (so mass is conserved to round-off), divided
by the cell volume. The contact (and wall) branch line integral of Weinhart et al. (2012)
uses ``n_quad`` Gauss-Legendre points on each half-contact arm; the volume integral of the
contact stress stays exact. Vectors and tensors can be rotated into a local basis per grain
/ quadrature point (the cylindrical basis for the annular cell). Definitions and the
half-contact split follow :mod:`postprocess.coarse`.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from postprocess.coarse import _SYM, Axis, _matrix, band_dense, half_contacts
from postprocess.frame import Frame
from postprocess.kernels import Kernel

__all__ = ["GridDeposit"]

Coords = Callable[[np.ndarray], tuple[np.ndarray, np.ndarray | None]]
_ENTRIES = 1 << 20


def nd_weights(axes: list[Axis], kernel: Kernel, coords: np.ndarray
               ) -> tuple[np.ndarray, np.ndarray, list[np.ndarray]]:
    """Product-kernel cell weights: ``rows (M, P)``, ``weight (M, P)``, images per axis."""
    m = coords.shape[0]
    rows = w = None
    imgs: list[np.ndarray] = []
    for d, ax in enumerate(axes):
        b, img, wd = band_dense(ax, kernel, coords[:, d])
        shape = (m,) + (1,) * d + (b.shape[1],)
        if rows is None:
            rows, w = b, wd
        else:
            rows = rows[..., None] * ax.n + b.reshape(shape)
            w = w[..., None] * wd.reshape(shape)
            imgs = [i[..., None] for i in imgs]
        imgs.append(img.reshape(shape))
    assert rows is not None and w is not None
    full = rows.shape
    return (rows.reshape(m, -1), w.reshape(m, -1),
            [np.broadcast_to(i, full).reshape(m, -1) for i in imgs])


class GridDeposit:
    """Per-frame extensive fields on an N-D grid (attributes as in ``ProfileDeposit`` with
    the bin axis replaced by the grid shape ``(n_1, ..., n_D)``).

    ``coords(x (M, 3)) -> (grid coordinates (M, D), basis (M, 3, 3) | None)``; the basis rows
    are the local unit vectors that vectors are projected on. ``cell_volume`` has the grid
    shape. ``image_velocity[d]`` is the velocity offset of the image one period along grid
    axis ``d`` (Cartesian Lees-Edwards boxes).
    """

    def __init__(self, axes: list[Axis], kernel: Kernel, n_species: int, coords: Coords,
                 cell_volume: np.ndarray, *, n_quad: int = 3,
                 image_velocity: np.ndarray | None = None) -> None:
        self.axes = axes
        self.kernel = kernel
        self.n_species = n_species
        self.coords = coords
        self.shape = tuple(a.n for a in axes)
        self.inv_volume = 1.0 / np.asarray(cell_volume, dtype=float).ravel()
        s, w = np.polynomial.legendre.leggauss(int(n_quad))
        self.quad = (0.5 * (s + 1.0), 0.5 * w)
        self.image_velocity = image_velocity

    def _acc(self, coords: np.ndarray, row0: np.ndarray, values: np.ndarray, n_rows: int,
             extra: Callable[[slice, np.ndarray, np.ndarray, list[np.ndarray]], None] | None
             = None) -> np.ndarray:
        out = np.zeros((n_rows, values.shape[1]))
        m = coords.shape[0]
        if m == 0:
            return out
        probe_rows, _, _ = nd_weights(self.axes, self.kernel, coords[:1])
        chunk = max(1, _ENTRIES // probe_rows.shape[1])
        for start in range(0, m, chunk):
            sl = slice(start, start + chunk)
            rows, w, imgs = nd_weights(self.axes, self.kernel, coords[sl])
            rows = rows + row0[sl, None]
            out += _matrix(rows, w, n_rows) @ values[sl]
            if extra is not None:
                extra(sl, rows, w, imgs)
        return out

    def compute(self, frame: Frame) -> GridDeposit:
        nsp = self.n_species
        ncell = int(np.prod(self.shape))
        inv = self.inv_volume
        flow = np.flatnonzero(frame.species >= 0)
        sp = frame.species[flow]
        xg, q = self.coords(frame.x[flow])
        v = frame.v[flow] if q is None else np.einsum("nab,nb->na", q, frame.v[flow])
        m = frame.mass[flow]
        vol = frame.volume[flow]
        cols = [m, vol, np.ones_like(m), vol * 2 * frame.radius[flow]]
        cols += [m * v[:, a] for a in range(3)]
        cols += [m * v[:, a] * v[:, b] for a, b in _SYM]
        size = nsp * ncell
        iv = self.image_velocity
        corr1 = np.zeros((size, 4))
        corr2 = np.zeros(size)
        le_axes = [] if iv is None else [d for d in range(len(self.axes)) if np.any(iv[d])]
        if len(le_axes) > 1:
            raise ValueError("only one Lees-Edwards axis is supported")
        mv = np.column_stack([m, m[:, None] * v])

        def le(sl: slice, rows: np.ndarray, w: np.ndarray, imgs: list[np.ndarray]) -> None:
            img = imgs[le_axes[0]]
            if np.any(img):
                corr1[:] += _matrix(rows, w * img, size) @ mv[sl]
                corr2[:] += _matrix(rows, w * img * img, size) @ m[sl]

        dep = self._acc(xg, sp * ncell, np.column_stack(cols), size, le if le_axes else None)
        dep = dep.reshape(nsp, ncell, -1) * inv[None, :, None]
        mom, sec = dep[..., 4:7].copy(), dep[..., 7:].copy()
        if le_axes:
            dv = iv[le_axes[0]]
            c1 = corr1.reshape(nsp, ncell, 4) * inv[None, :, None]
            c2 = corr2.reshape(nsp, ncell) * inv[None, :]
            mom += c1[..., :1] * dv
            for n_c, (a, b) in enumerate(_SYM):
                sec[..., n_c] += dv[b] * c1[..., 1 + a] + dv[a] * c1[..., 1 + b] \
                    + dv[a] * dv[b] * c2
        shp = (nsp, *self.shape)
        self.mass = dep[..., 0].reshape(shp)
        self.volume = dep[..., 1].reshape(shp)
        self.number = dep[..., 2].reshape(shp)
        self.vol_diam = dep[..., 3].reshape(shp)
        self.momentum = mom.reshape(*shp, 3)
        second = np.empty((nsp, ncell, 3, 3))
        for n_c, (a, b) in enumerate(_SYM):
            second[..., a, b] = second[..., b, a] = sec[..., n_c]
        self.second = second.reshape(*shp, 3, 3)
        self._extra_particle(frame, flow, xg, q, sp, ncell)

        hc = half_contacts(frame, nsp)
        ng = nsp * (nsp + 1)
        contact = np.zeros((ng * ncell, 9))
        if hc.center.shape[0]:
            group = hc.species * (nsp + 1) + hc.partner
            for s_q, w_q in zip(*self.quad, strict=True):
                pts, qq = self.coords(hc.center - s_q * hc.arm)
                f, a = hc.force, hc.arm
                if qq is not None:
                    f = np.einsum("nab,nb->na", qq, f)
                    a = np.einsum("nab,nb->na", qq, a)
                fa = (f[:, :, None] * a[:, None, :]).reshape(-1, 9)
                contact += w_q * self._acc(pts, group * ncell, fa, ng * ncell)
        contact = contact.reshape(nsp, nsp + 1, ncell, 9) * inv[None, None, :, None]
        self.contact = contact.reshape(nsp, nsp + 1, *self.shape, 3, 3)
        return self

    def _extra_particle(self, frame: Frame, flow: np.ndarray, xg: np.ndarray,
                        q: np.ndarray | None, sp: np.ndarray, ncell: int) -> None:
        """Hook for subclasses (annular: angular momentum and moment of inertia)."""


class AnnularDeposit(GridDeposit):
    """(r, z) deposit; adds ``angular_momentum`` ``sum m r v_theta phi`` and ``inertia``
    ``sum m r^2 phi`` (both ``(S, n_r, n_z)``)."""

    def __init__(self, raxis: Axis, zaxis: Axis, kernel: Kernel, n_species: int,
                 center: np.ndarray, *, n_quad: int = 3) -> None:
        self.center = np.asarray(center, dtype=float)
        vol = (np.pi * np.diff(raxis.edges**2))[:, None] * zaxis.widths[None, :]
        super().__init__([raxis, zaxis], kernel, n_species, self._cyl, vol, n_quad=n_quad)
        self.extensive = ("mass", "volume", "number", "vol_diam", "momentum", "second",
                          "contact", "angular_momentum", "inertia")

    def _cyl(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        d = x[:, :2] - self.center[None, :2]
        r = np.hypot(d[:, 0], d[:, 1])
        rs = np.where(r > 0, r, 1.0)
        cs, sn = d[:, 0] / rs, d[:, 1] / rs
        q = np.zeros((x.shape[0], 3, 3))      # rows: e_r, e_theta, e_z
        q[:, 0, 0], q[:, 0, 1] = cs, sn
        q[:, 1, 0], q[:, 1, 1] = -sn, cs
        q[:, 2, 2] = 1.0
        return np.column_stack([r, x[:, 2]]), q

    def _extra_particle(self, frame: Frame, flow: np.ndarray, xg: np.ndarray,
                        q: np.ndarray | None, sp: np.ndarray, ncell: int) -> None:
        assert q is not None
        r = xg[:, 0]
        m = frame.mass[flow]
        vt = np.einsum("nb,nb->n", q[:, 1], frame.v[flow])
        nsp = self.n_species
        out = self._acc(xg, sp * ncell, np.column_stack([m * r * vt, m * r * r]), nsp * ncell)
        out = out.reshape(nsp, ncell, 2) * self.inv_volume[None, :, None]
        self.angular_momentum = out[..., 0].reshape(nsp, *self.shape)
        self.inertia = out[..., 1].reshape(nsp, *self.shape)
