"""The coarse-graining engine (Goldhirsch 2010; Weinhart, Thornton, Luding & Bokhove 2012,
2013; per-species split of Tunuguntla, Thornton & Weinhart 2016).

Conventions (compressive stress positive, as in granular mechanics):

.. math::

   \\rho(\\mathbf r) = \\sum_i m_i \\phi(\\mathbf r - \\mathbf r_i), \\qquad
   \\mathbf p(\\mathbf r) = \\sum_i m_i \\mathbf v_i \\phi(\\mathbf r - \\mathbf r_i), \\qquad
   \\mathbf V = \\mathbf p / \\rho,

   \\sigma^k = \\sum_i m_i \\mathbf v_i' \\otimes \\mathbf v_i' \\phi(\\mathbf r - \\mathbf r_i),
   \\quad \\mathbf v_i' = \\mathbf v_i - \\mathbf V(\\mathbf r),

   \\sigma^c = \\sum_{(i,j)} \\mathbf f_{ij} \\otimes \\mathbf b_{ij}
               \\int_0^1 \\phi(\\mathbf r - \\mathbf r_i + s\\,\\mathbf b_{ij})\\,ds,
   \\quad \\mathbf b_{ij} = \\mathbf r_i - \\mathbf r_j,

with ``f_ij`` the force on ``i`` from ``j``.  Every contact is split at its contact point
``c`` into two *half contacts*, ``(r_i, a_i = r_i - c, f_ij)`` and ``(r_j, a_j = r_j - c,
-f_ij)``; because the branch line is the union of the two arms,
``f (x) b int_{i->j} = f (x) a_i int_{i->c} + (-f) (x) a_j int_{j->c}`` exactly.  The half at
grain ``i`` is the contact stress *of i's species*, so per-species partial stresses add up to
the total exactly (Tunuguntla et al. 2016).  Contacts with frozen grains or geometric walls
keep only the flowing grain's half — the boundary (wall) term of Weinhart et al. (2012),
``sigma^w = sum f_ik (x) (r_i - c_ik) int_0^1 phi(r - r_i + s (r_i - c_ik)) ds``.

Fields are bin averages of the kernel-smoothed fields (exact bin integrals of the kernel), so
mass and the volume integral of the contact stress are conserved to round-off.

The kinetic partial stress of species ``s`` is taken about the *mixture* velocity,
``sum_{i in s} m_i (v_i - V)(v_i - V) phi``, so partial kinetic stresses add up to the total.

Lees-Edwards boxes: a periodic image displaced by edge vector ``k`` carries the velocity
offset ``box.image_velocity[k]``; kernel contributions that wrap across the gradient boundary
use the image's velocity, so a linear profile is continuous across it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import sparse

from postprocess.frame import Box, Frame
from postprocess.kernels import Kernel

__all__ = ["Axis", "HalfContacts", "ProfileDeposit", "half_contacts", "make_axis"]

# symmetric tensor components stored for the kinetic second moment
_SYM = [(0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2)]


@dataclass(frozen=True)
class Axis:
    """Bins along one Cartesian axis (or radius): ``edges (n_bins + 1,)``.

    ``period`` is the box length when the box is periodic along this axis (the edges must
    then span exactly one period), else ``None``.
    """

    edges: np.ndarray
    period: float | None = None

    @property
    def n(self) -> int:
        return self.edges.size - 1

    @property
    def centers(self) -> np.ndarray:
        return 0.5 * (self.edges[1:] + self.edges[:-1])

    @property
    def widths(self) -> np.ndarray:
        return np.diff(self.edges)

    def edge(self, g: np.ndarray) -> np.ndarray:
        """Position of global edge index ``g`` (periodic continuation when periodic)."""
        if self.period is None:
            return self.edges[np.clip(g, 0, self.n)]
        q, r = np.divmod(g, self.n)
        return self.edges[r] + q * self.period

    def global_bin(self, x: np.ndarray) -> np.ndarray:
        """Global bin index of positions ``x`` (may be out of range / another image)."""
        if self.period is None:
            return np.searchsorted(self.edges, x, side="right") - 1
        e0 = self.edges[0]
        q = np.floor((x - e0) / self.period)
        r = np.searchsorted(self.edges, e0 + (x - e0 - q * self.period), side="right") - 1
        return (q.astype(np.int64) * self.n + np.clip(r, 0, self.n - 1)).astype(np.int64)


def make_axis(box: Box, axis: int, *, nbins: int | None = None,
              bin_edges: np.ndarray | None = None, lo: float | None = None,
              hi: float | None = None, name: str = "bin_edges") -> Axis:
    """Build and validate bins along Cartesian ``axis`` of ``box``.

    ``nbins`` gives uniform bins over ``[lo, hi]`` (default the box); ``bin_edges`` gives
    them explicitly. A periodic axis needs edges spanning exactly one box length; a
    non-periodic axis needs edges inside the box. Raises ``ValueError`` naming the parameter.
    """
    periodic = bool(box.periodic[axis])
    blo, bhi = float(box.lo[axis]), float(box.hi[axis])
    length = bhi - blo
    if bin_edges is None:
        if nbins is None or int(nbins) < 1:
            raise ValueError(f"nbins={nbins!r}: give a positive number of bins or bin_edges")
        lo = blo if lo is None else float(lo)
        hi = (lo + length if periodic else bhi) if hi is None else float(hi)
        edges = np.linspace(lo, hi, int(nbins) + 1)
    else:
        edges = np.asarray(bin_edges, dtype=float)
        if edges.ndim != 1 or edges.size < 2 or np.any(np.diff(edges) <= 0):
            raise ValueError(f"{name}: need a strictly increasing 1D array of >= 2 edges, "
                             f"got {edges!r}")
    tol = 1e-9 * max(length, 1.0)
    if periodic:
        span = edges[-1] - edges[0]
        if abs(span - length) > tol:
            raise ValueError(
                f"{name}: the box is periodic along axis {axis} with length {length:g}, so "
                f"the bins must span exactly one period; they span {span:g} "
                f"([{edges[0]:g}, {edges[-1]:g}])")
        return Axis(edges=edges, period=length)
    if edges[0] < blo - tol or edges[-1] > bhi + tol:
        raise ValueError(f"{name}: bins [{edges[0]:g}, {edges[-1]:g}] do not fit the box "
                         f"[{blo:g}, {bhi:g}] along axis {axis}")
    return Axis(edges=edges, period=None)


def band_dense(axis: Axis, kernel: Kernel, x: np.ndarray, arm: np.ndarray | None = None
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Bin-integrated kernel weights of points (``arm=None``) or segments ``x - s*arm``.

    Every item touches at most ``K`` consecutive bins (``K`` from the kernel support, the
    longest arm and the narrowest bin). Returns ``(bin (M, K), image (M, K), weight (M, K))``:
    item ``m`` puts the fraction ``weight[m, k]`` of itself into bin ``bin[m, k]``;
    ``image`` is the index of the periodic image that does so (0: the item itself; +1: its
    copy displaced by one period in the + direction). Out-of-grid parts of a non-periodic
    grid get weight 0 (bin clipped). Memory ``O(M K)``.
    """
    x = np.asarray(x, dtype=float)
    m = x.size
    c = kernel.cutoff
    if arm is None:
        lo = x - c
        span = 2 * c
    else:
        arm = np.asarray(arm, dtype=float)
        lo = np.minimum(x, x - arm) - c
        span = 2 * c + (float(np.max(np.abs(arm))) if m else 0.0)
    widths = axis.widths
    k = int(np.ceil(span / widths.min())) + 1   # edge(g0) > lo - dz: K bins reach lo + span
    g0 = axis.global_bin(lo)
    g = g0[:, None] + np.arange(k + 1)[None, :]          # (M, K+1) edge indices
    uniform = np.ptp(widths) <= 1e-12 * widths[0]
    if uniform and axis.period is not None:
        e = (axis.edges[0] - x)[:, None] + g * widths[0]  # edge positions relative to x
    else:
        e = axis.edge(g) - x[:, None]
    cum = kernel.cdf(e) if arm is None else kernel.segment_cdf(e, arm[:, None])
    w = np.diff(cum, axis=1)                             # (M, K)
    gb = g[:, :-1]
    if axis.period is None:
        out = (gb < 0) | (gb >= axis.n)
        w[out] = 0.0
        return np.clip(gb, 0, axis.n - 1), np.zeros_like(gb), w
    q, b = np.divmod(gb, axis.n)
    # kernel mass that lands q periods away is the contribution of the image displaced by -q
    return b, -q, w


def band(axis: Axis, kernel: Kernel, x: np.ndarray, arm: np.ndarray | None = None
         ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """:func:`band_dense` as flat arrays ``(item (E,), bin (E,), image (E,), weight (E,))``
    with the zero weights dropped."""
    b, img, w = band_dense(axis, kernel, x, arm)
    keep = w != 0.0
    item = np.broadcast_to(np.arange(w.shape[0])[:, None], w.shape)[keep]
    return item, b[keep], img[keep], w[keep]


def _matrix(rows: np.ndarray, w: np.ndarray, n_rows: int) -> sparse.csc_matrix:
    """``(n_rows, M)`` sparse deposition matrix from dense ``(M, K)`` bands (no sorting)."""
    m, k = w.shape
    return sparse.csc_matrix((w.ravel(), rows.ravel(), np.arange(0, m * k + 1, k)),
                             shape=(n_rows, m))


_CHUNK = 8192


def _deposit(axis: Axis, kernel: Kernel, x: np.ndarray, arm: np.ndarray | None,
             row0: np.ndarray, values: np.ndarray, n_rows: int,
             image_values: np.ndarray | None = None
             ) -> tuple[np.ndarray, np.ndarray | None, np.ndarray | None]:
    """``sum_items weight * values`` into ``n_rows`` rows (row = ``row0 + bin``).

    Works through the items in chunks of ``_CHUNK`` so the band arrays stay in cache and
    memory stays ``O(chunk K)``. With ``image_values (M, C')`` it also returns
    ``sum weight * image * image_values`` and ``sum weight * image^2 * image_values[:, 0]``
    (the Lees-Edwards velocity corrections).
    """
    out = np.zeros((n_rows, values.shape[1]))
    o1 = o2 = None
    if image_values is not None:
        o1 = np.zeros((n_rows, image_values.shape[1]))
        o2 = np.zeros(n_rows)
    for start in range(0, x.size, _CHUNK):
        sl = slice(start, start + _CHUNK)
        b, img, w = band_dense(axis, kernel, x[sl], None if arm is None else arm[sl])
        rows = row0[sl, None] + b
        out += _matrix(rows, w, n_rows) @ values[sl]
        if image_values is not None and np.any(img):
            wi = w * img
            o1 += _matrix(rows, wi, n_rows) @ image_values[sl]
            o2 += _matrix(rows, wi * img, n_rows) @ image_values[sl, 0]
    return out, o1, o2


@dataclass
class HalfContacts:
    """Half contacts of one frame (see the module docstring).

    ``center (H, 3)`` wrapped grain centre, ``arm (H, 3)`` centre minus contact point,
    ``force (H, 3)`` force on the grain, ``species (H,)`` the grain's species,
    ``partner (H,)`` the other grain's species or ``n_species`` for a frozen grain / wall,
    ``particle (H,)`` the grain's index in the frame.
    """

    center: np.ndarray
    arm: np.ndarray
    force: np.ndarray
    species: np.ndarray
    partner: np.ndarray
    particle: np.ndarray


def half_contacts(frame: Frame, n_species: int) -> HalfContacts:
    """Split the frame's pair and wall contacts into half contacts."""
    parts: list[tuple[np.ndarray, ...]] = []
    sp = frame.species
    c = frame.contacts
    if c is not None and len(c):
        ai, aj = c.arms(frame.radius)
        f = c.force
        si, sj = sp[c.i], sp[c.j]
        bi = np.where(sj >= 0, sj, n_species)
        bj = np.where(si >= 0, si, n_species)
        mi, mj = si >= 0, sj >= 0
        parts.append((c.i[mi], ai[mi], f[mi], si[mi], bi[mi]))
        parts.append((c.j[mj], aj[mj], -f[mj], sj[mj], bj[mj]))
    for wall in frame.walls.values():
        if wall.index.size == 0:
            continue
        idx = wall.index
        ok = sp[idx] >= 0
        idx = idx[ok]
        arm = frame.box.minimum_image(frame.x[idx] - wall.point[ok])
        parts.append((idx, arm, wall.force[ok], sp[idx], np.full(idx.size, n_species)))
    if not parts:
        z3 = np.zeros((0, 3))
        zi = np.zeros(0, dtype=np.int64)
        return HalfContacts(z3, z3, z3, zi, zi, zi)
    idx = np.concatenate([p[0] for p in parts])
    return HalfContacts(
        center=frame.x[idx], arm=np.concatenate([p[1] for p in parts]),
        force=np.concatenate([p[2] for p in parts]),
        species=np.concatenate([p[3] for p in parts]).astype(np.int64),
        partner=np.concatenate([p[4] for p in parts]).astype(np.int64), particle=idx,
    )


class ProfileDeposit:
    """Per-frame extensive fields on 1D bins across ``axis`` (plane-averaged profiles).

    ``compute(frame)`` returns ``self``; after it the attributes (``S`` flowing species,
    ``B`` bins) are densities per unit volume (per unit area in 2D):

    * ``mass (S, B)``, ``volume (S, B)`` (solid volume fraction), ``number (S, B)``,
      ``vol_diam (S, B)`` (``sum V_i d_i phi``), ``momentum (S, B, 3)``,
      ``second (S, B, 3, 3)`` (``sum m v v phi``, image velocities included);
    * ``contact (S, S + 1, B, 3, 3)``: half-contact stress of species ``s`` with partner
      ``p`` (``p = S``: frozen grains and walls).

    The 1D kernel integrates the 3D kernel over the plane (Weinhart et al. 2012, eq. for
    depth profiles): ``phi(z) = psi(z) / A`` with ``A`` the box cross-section.
    """

    def __init__(self, axis: Axis, axis_index: int, kernel: Kernel, n_species: int) -> None:
        self.axis = axis
        self.axis_index = axis_index
        self.kernel = kernel
        self.n_species = n_species
        self._done = False

    def compute(self, frame: Frame) -> ProfileDeposit:
        ax, k, nsp, nb = self.axis, self.axis_index, self.n_species, self.axis.n
        box = frame.box
        if ax.period is not None and abs(box.lengths[k] - ax.period) > 1e-9 * ax.period:
            raise ValueError(f"step {frame.step}: box length {box.lengths[k]:g} along axis {k} "
                             f"differs from the grid period {ax.period:g}; choose frames with "
                             "a constant box")
        norm = 1.0 / (box.cross_section(k) * ax.widths)        # (B,)
        flow = np.flatnonzero(frame.species >= 0)
        sp = frame.species[flow]
        size = nsp * nb
        m = frame.mass[flow]
        vol = frame.volume[flow]
        v = frame.v[flow]
        cols = [m, vol, np.ones_like(m), vol * 2 * frame.radius[flow]]
        cols += [m * v[:, a] for a in range(3)]
        cols += [m * v[:, a] * v[:, b] for a, b in _SYM]
        dv = box.image_velocity[k]
        le = bool(np.any(dv != 0))
        dep, p1, p2 = _deposit(ax, self.kernel, frame.x[flow, k], None, sp * nb,
                               np.column_stack(cols), size,
                               np.column_stack([m, m[:, None] * v]) if le else None)
        dep = dep.reshape(nsp, nb, -1) * norm[None, :, None]
        mom = dep[..., 4:7]
        sec = dep[..., 7:]
        if le:
            # images across the Lees-Edwards boundary move with v + image * dv
            p1 = p1.reshape(nsp, nb, 4) * norm[None, :, None]
            p2 = p2.reshape(nsp, nb) * norm[None, :]
            mom = mom + p1[..., :1] * dv
            sec = sec.copy()
            for n_c, (a, b) in enumerate(_SYM):
                sec[..., n_c] += (dv[b] * p1[..., 1 + a] + dv[a] * p1[..., 1 + b]
                                  + dv[a] * dv[b] * p2)
        self.mass, self.volume = dep[..., 0], dep[..., 1]
        self.number, self.vol_diam = dep[..., 2], dep[..., 3]
        self.momentum = np.ascontiguousarray(mom)
        second = np.empty((nsp, nb, 3, 3))
        for n_c, (a, b) in enumerate(_SYM):
            second[..., a, b] = second[..., b, a] = sec[..., n_c]
        self.second = second

        hc = half_contacts(frame, nsp)
        ng = nsp * (nsp + 1)
        if hc.center.shape[0]:
            group = hc.species * (nsp + 1) + hc.partner
            fa = (hc.force[:, :, None] * hc.arm[:, None, :]).reshape(-1, 9)
            contact, _, _ = _deposit(ax, self.kernel, hc.center[:, k], hc.arm[:, k],
                                     group * nb, fa, ng * nb)
            contact = contact.reshape(nsp, nsp + 1, nb, 3, 3)
        else:
            contact = np.zeros((nsp, nsp + 1, nb, 3, 3))
        self.contact = contact * norm[None, None, :, None, None]
        self._done = True
        return self
