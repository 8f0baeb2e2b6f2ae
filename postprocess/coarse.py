"""The coarse-graining engine (Goldhirsch 2010; Weinhart, Thornton, Luding & Bokhove 2012,
2013; per-species split of Tunuguntla, Thornton & Weinhart 2016).

Conventions (compressive stress positive, as in granular mechanics):

.. math::

   \\rho(\\mathbf r) = \\sum_i m_i \\phi(\\mathbf r - \\mathbf r_i), \\qquad
   \\mathbf p(\\mathbf r) = \\sum_i m_i \\mathbf v_i \\phi(\\mathbf r - \\mathbf r_i), \\qquad
   \\mathbf V = \\mathbf p / \\rho,

   \\sigma^k = \\sum_i m_i \\mathbf v_i' \\otimes \\mathbf v_i' \\phi(\\mathbf r - \\mathbf r_i),
   \\quad \\mathbf v_i' = \\mathbf v_i - \\mathbf V(\\mathbf r_i),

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

Kinetic stress: ``v_i'`` is the fluctuation about the coarse-grained mixture velocity *at the
grain's position*, ``V(r_i)``, interpolated from the frame's own velocity field (two passes
over the grains: the first deposits mass, momentum and ``sum m x phi``, the second
``m v' v'``; see :func:`velocity_at_1d` and :func:`postprocess.grid.velocity_at_grid`). A
velocity field linear in space therefore has no kinetic stress: the mean shear across the
kernel is not counted as agitation (fluctuations about the bin-mean velocity instead add
about ``rho |grad V|^2 (w^2 + dz^2/12)``). The partial kinetic stress of species ``s`` is
taken about the *mixture* velocity, ``sum_{i in s} m_i v_i' v_i' phi``, so the partials add
up to the total.

Fields are bin averages of the kernel-smoothed fields (exact bin integrals of the kernel).
On a periodic axis, or a grid that holds the kernels whole, mass and the volume integral of
the contact stress are conserved to round-off. **Walls** (``Axis.walls``): at a grid end that
is a wall the kernel's part beyond the wall is folded back into the grid by reflection (the
mirror kernel; on the boundary problem see Weinhart, Thornton, Luding & Bokhove 2012, "From
discrete particles to continuum fields near a boundary"):

.. math::  \\phi_w(x; x_i) = \\psi(x - x_i) + \\psi(x - (2 e_w - x_i)),
           \\qquad x \\text{ inside the grid}

(between two walls, all images of the reflecting strip, ``2 e_0 - x_i + 2kL`` and
``x_i + 2kL``). Each grain's weights then sum to one, so mass, momentum and the contact-stress
integral are conserved on wall-bounded grids as well, and a uniform packing (centres uniform
up to the wall, e.g. a lattice whose first layer sits half a spacing from it) keeps its bulk
``phi`` in the wall bins, where the truncated kernel loses up to half of it. A grain whose
centre lies beyond a wall (in a rough base's dimples) enters as its mirror image. At an
*open* end (a grid that cuts through the bed) the kernel's part beyond it is lost.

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
    then span exactly one period), else ``None``. ``walls = (lower, upper)`` marks the grid
    ends of a non-periodic axis that are walls: there the kernel is folded back into the grid
    (the mirror kernel, see the module docstring), so every grain deposits its whole mass.
    """

    edges: np.ndarray
    period: float | None = None
    walls: tuple[bool, bool] = (False, False)

    def __post_init__(self) -> None:
        walls = tuple(bool(w) for w in self.walls)
        if len(walls) != 2:
            raise ValueError(f"walls={self.walls!r}: need two flags (lower end, upper end)")
        if self.period is not None and any(walls):
            raise ValueError("walls: a periodic axis has no walls")
        object.__setattr__(self, "walls", walls)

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
              hi: float | None = None, name: str = "bin_edges",
              walls: tuple[bool, bool] | None = None) -> Axis:
    """Build and validate bins along Cartesian ``axis`` of ``box``.

    ``nbins`` gives uniform bins over ``[lo, hi]`` (default the box); ``bin_edges`` gives
    them explicitly. A periodic axis needs edges spanning exactly one box length; a
    non-periodic axis needs edges inside the box. ``walls`` (lower, upper) marks the grid ends
    that are walls (mirror kernel); ``None``: an end is a wall when it lies on a non-periodic
    face of the box. Raises ``ValueError`` naming the parameter.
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
        if walls is not None and any(walls):
            raise ValueError(f"walls={tuple(walls)!r}: the box is periodic along axis {axis}, "
                             "so its grid ends are not walls")
        return Axis(edges=edges, period=length)
    if edges[0] < blo - tol or edges[-1] > bhi + tol:
        raise ValueError(f"{name}: bins [{edges[0]:g}, {edges[-1]:g}] do not fit the box "
                         f"[{blo:g}, {bhi:g}] along axis {axis}")
    if walls is None:
        walls = (abs(edges[0] - blo) <= tol, abs(edges[-1] - bhi) <= tol)
    return Axis(edges=edges, period=None, walls=(bool(walls[0]), bool(walls[1])))


def band_dense(axis: Axis, kernel: Kernel, x: np.ndarray, arm: np.ndarray | None = None
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Bin-integrated kernel weights of points (``arm=None``) or segments ``x - s*arm``.

    Every item touches at most ``K`` consecutive bins (``K`` from the kernel support, the
    longest arm and the narrowest bin). Returns ``(bin (M, K), image (M, K), weight (M, K))``:
    item ``m`` puts the fraction ``weight[m, k]`` of itself into bin ``bin[m, k]``;
    ``image`` is the index of the periodic image that does so (0: the item itself; +1: its
    copy displaced by one period in the + direction). At a wall end of a non-periodic grid
    (``axis.walls``) the kernel's part beyond the wall is folded back (:func:`_fold_walls`),
    so the weights of every item sum to one; at an open end it is lost (weight 0, bin
    clipped). Memory ``O(M K)``.
    """
    x = np.asarray(x, dtype=float)
    m = x.size
    c = kernel.cutoff
    fold = axis.period is None and (axis.walls[0] or axis.walls[1])
    if fold and m:
        x, arm = _reflect_inside(axis, x, arm)
    if arm is None:
        smin = smax = x
    else:
        arm = np.asarray(arm, dtype=float)
        smin, smax = np.minimum(x, x - arm), np.maximum(x, x - arm)
    lo, hi = smin - c, smax + c
    if fold:
        # the window must also hold the in-grid part of the mirrored item (only differs for
        # segments that cross a wall)
        if axis.walls[0]:
            hi = np.maximum(hi, 2 * axis.edges[0] - smin + c)
        if axis.walls[1]:
            lo = np.minimum(lo, 2 * axis.edges[-1] - smax - c)
    span = float(np.max(hi - lo)) if m else 2 * c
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
        if fold:
            _fold_walls(axis, kernel, x, arm, smin, smax, e, w)
        out = (gb < 0) | (gb >= axis.n)
        w[out] = 0.0
        return np.clip(gb, 0, axis.n - 1), np.zeros_like(gb), w
    q, b = np.divmod(gb, axis.n)
    # kernel mass that lands q periods away is the contribution of the image displaced by -q
    return b, -q, w


def _reflect_inside(axis: Axis, x: np.ndarray, arm: np.ndarray | None
                    ) -> tuple[np.ndarray, np.ndarray | None]:
    """Mirror items whose centre lies beyond a wall end into the grid (arm reversed)."""
    e0, e1 = float(axis.edges[0]), float(axis.edges[-1])
    below = (x < e0) if axis.walls[0] else np.zeros(x.shape, dtype=bool)
    above = (x > e1) if axis.walls[1] else np.zeros(x.shape, dtype=bool)
    flip = below | above
    if not np.any(flip):
        return x, arm
    x = np.where(below, 2 * e0 - x, np.where(above, 2 * e1 - x, x))
    if arm is not None:
        arm = np.where(flip, -np.asarray(arm, dtype=float), arm)
    return x, arm


def _fold_walls(axis: Axis, kernel: Kernel, x: np.ndarray, arm: np.ndarray | None,
                smin: np.ndarray, smax: np.ndarray, e: np.ndarray, w: np.ndarray) -> None:
    """Add the mirror images' bin weights to ``w`` in place (same window, edges ``e + x``).

    One wall at ``e_w``: the image ``2 e_w - x`` (arm ``-a``). Walls at both ends (length
    ``L``): the images ``2 e_0 - x + 2kL`` and ``x + 2kL`` (``k != 0``) of the reflecting
    strip, as many as reach the grid. Every image's in-grid part lies inside the item's own
    window, so the folded weights of an item sum to one.
    """
    e0, e1 = float(axis.edges[0]), float(axis.edges[-1])
    L = e1 - e0
    c = kernel.cutoff
    if axis.walls[0] and axis.walls[1]:
        n = int(np.ceil(c / (2 * L))) + 1
        images = [(-1.0, 2 * e0 + 2 * k * L) for k in range(-n, n + 1)]
        images += [(1.0, 2 * k * L) for k in range(-n, n + 1) if k]
    elif axis.walls[0]:
        images = [(-1.0, 2 * e0)]
    else:
        images = [(-1.0, 2 * e1)]
    for sign, shift in images:
        # the image occupies sign * [smin, smax] + shift
        ylo = smin + shift if sign > 0 else shift - smax
        yhi = smax + shift if sign > 0 else shift - smin
        sel = np.flatnonzero((ylo - c < e1) & (yhi + c > e0))
        if sel.size == 0:
            continue
        xs = x[sel]
        ee = e[sel] + (xs - (sign * xs + shift))[:, None]   # edges relative to the image
        cum = (kernel.cdf(ee) if arm is None
               else kernel.segment_cdf(ee, sign * arm[sel, None]))
        w[sel] += np.diff(cum, axis=1)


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
#: at most this many band entries per chunk: items reaching K bins go ``_ENTRIES // K`` at a
#: time, so a kernel much wider than the bins costs time, never unbounded memory
_ENTRIES = 1 << 20


def _deposit(axis: Axis, kernel: Kernel, x: np.ndarray, arm: np.ndarray | None,
             row0: np.ndarray, values: np.ndarray, n_rows: int,
             image_values: np.ndarray | None = None,
             keep: list[tuple[sparse.csc_matrix, slice]] | None = None,
             ) -> tuple[np.ndarray, np.ndarray | None]:
    """``sum_items weight * values`` into ``n_rows`` rows (row = ``row0 + bin``).

    Works through the items in chunks of ``_CHUNK`` (fewer when each reaches many bins:
    ``_ENTRIES`` band entries at most) so the band arrays stay in cache and memory stays
    bounded. With ``image_values (M, C')`` it also returns
    ``sum weight * image * image_values`` (the periodic-image position and Lees-Edwards
    velocity corrections). ``keep`` collects the chunks' deposition
    matrices (for a second pass over the same items).
    """
    out = np.zeros((n_rows, values.shape[1]))
    o1 = None
    if image_values is not None:
        o1 = np.zeros((n_rows, image_values.shape[1]))
    longest = 0.0 if arm is None or arm.size == 0 else float(np.max(np.abs(arm)))
    reach = int(np.ceil(2 * (2 * kernel.cutoff + longest) / axis.widths.min())) + 2
    chunk = max(1, min(_CHUNK, _ENTRIES // reach))
    for start in range(0, x.size, chunk):
        sl = slice(start, start + chunk)
        b, img, w = band_dense(axis, kernel, x[sl], None if arm is None else arm[sl])
        rows = row0[sl, None] + b
        mat = _matrix(rows, w, n_rows)
        out += mat @ values[sl]
        if keep is not None:
            keep.append((mat, sl))
        if image_values is not None and np.any(img):
            o1 += _matrix(rows, w * img, n_rows) @ image_values[sl]
    return out, o1


def _kinetic_columns(m: np.ndarray, vp: np.ndarray) -> np.ndarray:
    """``(M, 6)`` columns ``m v'_a v'_b`` in the order of ``_SYM``."""
    return np.column_stack([m * vp[:, a] * vp[:, b] for a, b in _SYM])


def _symmetric(sec: np.ndarray) -> np.ndarray:
    """``(..., 6)`` components in the order of ``_SYM`` -> ``(..., 3, 3)``."""
    out = np.empty((*sec.shape[:-1], 3, 3))
    for n_c, (a, b) in enumerate(_SYM):
        out[..., a, b] = out[..., b, a] = sec[..., n_c]
    return out


def velocity_at_1d(axis: Axis, rho: np.ndarray, momentum: np.ndarray, first: np.ndarray,
                   x: np.ndarray, jump: np.ndarray | None = None) -> np.ndarray:
    """The coarse-grained velocity ``V(x)`` at positions ``x (M,)`` of a 1D profile.

    Nodes: every bin with mass (above ``1e-12`` of the largest), at its mass-weighted mean
    position ``X_b = sum m x W / sum m W`` with the bin velocity ``V_b = sum m v W / sum m
    W``; ``V`` is piecewise linear
    through the nodes (linear extrapolation beyond the outer nodes; periodic axes continue
    with the image nodes ``X_b +- L`` carrying ``V_b +- jump``, the Lees-Edwards offset).
    Because ``V_b`` and ``X_b`` are averages with the same weights, a velocity field linear
    in ``x`` is reproduced exactly at any positions. ``rho (B,)``, ``momentum (B, 3)``,
    ``first (B,)`` (``sum m x W``); returns ``(M, 3)``.
    """
    ok = rho > 1e-12 * np.max(rho, initial=0.0)     # bins reached by more than round-off
    if not np.any(ok):
        return np.zeros((x.size, 3))
    V = momentum[ok] / rho[ok, None]
    X = first[ok] / rho[ok]
    if axis.period is not None:
        L = axis.period
        dv = np.zeros(3) if jump is None else np.asarray(jump, dtype=float)
        X = np.concatenate([[X[-1] - L], X, [X[0] + L]])
        V = np.vstack([V[-1] - dv, V, V[0] + dv])
    order = np.argsort(X, kind="stable")
    X, V = X[order], V[order]
    if X.size == 1:
        return np.broadcast_to(V[0], (x.size, 3)).copy()
    scale = float(axis.edges[-1] - axis.edges[0])
    if np.any(np.diff(X) <= 1e-9 * scale):     # coincident nodes: use the bin centres
        return velocity_at_1d(axis, rho, momentum, rho * axis.centers, x, jump)
    j = np.clip(np.searchsorted(X, x) - 1, 0, X.size - 2)
    t = (x - X[j]) / (X[j + 1] - X[j])
    return V[j] + t[:, None] * (V[j + 1] - V[j])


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
      ``vol_diam (S, B)`` (``sum V_i d_i phi``), ``momentum (S, B, 3)`` (image velocities
      included), ``first_moment (S, B)`` (``sum m x phi``, image positions included);
    * ``kinetic (S, B, 3, 3)``: ``sum_{i in s} m_i v'_i v'_i phi`` with ``v'_i = v_i -
      V(x_i)``, ``V`` the frame's mixture velocity at the grain (:func:`velocity_at_1d`);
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
        xk = frame.x[flow, k]
        cols = [m, vol, np.ones_like(m), vol * 2 * frame.radius[flow]]
        cols += [m * v[:, a] for a in range(3)]
        cols.append(m * xk)
        dv = box.image_velocity[k]
        le = bool(np.any(dv != 0))
        periodic = ax.period is not None
        image_values = (np.column_stack([m, m[:, None] * v]) if le
                        else m[:, None] if periodic else None)
        mats: list[tuple[sparse.csc_matrix, slice]] = []
        dep, p1 = _deposit(ax, self.kernel, xk, None, sp * nb, np.column_stack(cols), size,
                               image_values, keep=mats)
        dep = dep.reshape(nsp, nb, -1) * norm[None, :, None]
        mom = dep[..., 4:7]
        first = dep[..., 7]
        if periodic:
            # a kernel part that wraps comes from the image at x + image * L
            p1 = p1.reshape(nsp, nb, -1) * norm[None, :, None]
            first = first + ax.period * p1[..., 0]
            if le:     # ... which moves with v + image * dv
                mom = mom + p1[..., :1] * dv
        self.mass, self.volume = dep[..., 0], dep[..., 1]
        self.number, self.vol_diam = dep[..., 2], dep[..., 3]
        self.momentum = np.ascontiguousarray(mom)
        self.first_moment = np.ascontiguousarray(first)
        # second pass: fluctuations about the coarse-grained velocity at each grain
        vloc = velocity_at_1d(ax, self.mass.sum(0), mom.sum(0), first.sum(0), xk,
                              dv if le else None)
        kc = _kinetic_columns(m, v - vloc)
        kin = np.zeros((size, 6))
        for mat, sl in mats:
            kin += mat @ kc[sl]
        self.kinetic = _symmetric(kin.reshape(nsp, nb, 6) * norm[None, :, None])

        hc = half_contacts(frame, nsp)
        ng = nsp * (nsp + 1)
        if hc.center.shape[0]:
            group = hc.species * (nsp + 1) + hc.partner
            fa = (hc.force[:, :, None] * hc.arm[:, None, :]).reshape(-1, 9)
            contact, _ = _deposit(ax, self.kernel, hc.center[:, k], hc.arm[:, k],
                                     group * nb, fa, ng * nb)
            contact = contact.reshape(nsp, nsp + 1, nb, 3, 3)
        else:
            contact = np.zeros((nsp, nsp + 1, nb, 3, 3))
        self.contact = contact * norm[None, None, :, None, None]
        self._done = True
        return self
