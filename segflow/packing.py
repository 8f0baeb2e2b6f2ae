"""Initial grain placement for pouring: loose jittered lattices, seeded and overlap-free.

LAMMPS's ``create_atoms random ... overlap`` tests a single distance against every atom, which
wastes most of the space in a bidisperse mixture, and random sequential addition jams near a
solid fraction of 0.3. Here grains are laid in horizontal layers of a square (3D) or linear
(2D) lattice whose spacing ``a = d_max (v / phi_pour)^{1/dim}`` gives the requested loose
solid fraction; each grain is jittered inside its lattice cell by up to ``(a - d) / 2``, so no
two grains can overlap whatever their sizes. The engine then pours (settles) the deposit under
gravity.

* ``layered``: all large layers below all small layers (the set-up of the DEM chute segregation
  paper);
* ``mixed``: layers of either class interleaved in proportion to their volumes, so the two
  species are mixed at the scale of a grain layer and uniformly over the bed.

Coordinates are in the engine's length units. The generator is an injected
:class:`numpy.random.Generator`, so a seed reproduces a packing exactly.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Footprint:
    """The horizontal extent of a deposit.

    ``lo``/``hi``: bounds of the horizontal coordinates, shape (dim - 1,); ``periodic``: the
    lattice spacing is adjusted so that it tiles a periodic axis exactly; ``mask``: optional
    test on candidate centres (shape (n, dim - 1)) and radii, e.g. an annulus;
    ``jitter_inside``: a deposit grain whose jitter would take it out of the mask stays on its
    lattice site (else it may start up to the jitter beyond the mask, into a wall's grains).
    """

    lo: tuple[float, ...]
    hi: tuple[float, ...]
    periodic: bool = True
    mask: Callable[[np.ndarray, float], np.ndarray] | None = None
    jitter_inside: bool = False


def draw_diameters(rng: np.random.Generator, d: float, spread: float, n: int) -> np.ndarray:
    """``n`` diameters uniform on ``[d (1 - spread), d (1 + spread)]``."""
    if spread == 0.0:
        return np.full(n, float(d))
    return rng.uniform(d * (1.0 - spread), d * (1.0 + spread), size=n)


def lattice_spacing(d_max: float, pour_fraction: float, dim: int) -> float:
    """Lattice spacing that gives solid fraction ``pour_fraction`` for grains of ``d_max``."""
    unit = math.pi / 6.0 if dim == 3 else math.pi / 4.0
    return max(d_max * (unit / pour_fraction) ** (1.0 / dim), 1.001 * d_max)


def layer_sites(fp: Footprint, a: float, r_max: float) -> np.ndarray:
    """Lattice sites of one layer, shape (n_sites, dim - 1), and the spacing actually used."""
    axes = []
    for lo, hi in zip(fp.lo, fp.hi, strict=True):
        span = hi - lo
        if fp.periodic:
            n = max(int(span // a), 1)
            step = span / n
            axes.append(lo + step * (np.arange(n) + 0.5))
        else:
            n = max(int((span - 2 * r_max) // a), 1)
            start = lo + 0.5 * (span - n * a) + 0.5 * a
            axes.append(start + a * np.arange(n))
    grids = np.meshgrid(*axes, indexing="ij")
    sites = np.stack([g.ravel() for g in grids], axis=1)
    if fp.mask is not None:
        sites = sites[fp.mask(sites, r_max)]
    return sites


def _cell_size(fp: Footprint, a: float) -> np.ndarray:
    if not fp.periodic:
        return np.full(len(fp.lo), a)
    return np.array([(hi - lo) / max(int((hi - lo) // a), 1)
                     for lo, hi in zip(fp.lo, fp.hi, strict=True)])


def pour_deposit(
    rng: np.random.Generator,
    classes: list[np.ndarray],
    footprint: Footprint,
    *,
    z0: float,
    pour_fraction: float,
    arrangement: str,
    dim: int,
) -> tuple[np.ndarray, np.ndarray, float]:
    """Lay grains of several classes as a loose jittered deposit above ``z0``.

    ``classes``: per class, the diameters of its grains (class index = position in the list;
    in ``layered`` order the first class is lowest). Returns ``(positions (N, dim), class
    index (N,), top)``, where ``top`` is the height of the deposit's upper edge.
    """
    if arrangement not in ("layered", "mixed"):
        raise ValueError(f"arrangement = {arrangement!r}: allowed 'layered' or 'mixed'")
    queues = [rng.permutation(np.asarray(c, float)) for c in classes]
    used = [0] * len(classes)
    vol = [float(np.sum(c**3)) for c in queues]
    total_vol = sum(vol) or 1.0
    positions, labels = [], []
    z = z0
    while any(used[k] < len(queues[k]) for k in range(len(queues))):
        remaining = [k for k in range(len(queues)) if used[k] < len(queues[k])]
        if arrangement == "layered":
            k = remaining[0]
        else:
            # the class that lags most behind its volume share goes next
            placed = [float(np.sum(queues[j][: used[j]] ** 3)) / total_vol for j in remaining]
            share = [vol[j] / total_vol for j in remaining]
            k = remaining[int(np.argmin([p / s for p, s in zip(placed, share, strict=True)]))]
        d_class = queues[k]
        d_max = float(d_class.max())
        a = lattice_spacing(d_max, pour_fraction, dim)
        sites = layer_sites(footprint, a, 0.5 * d_max)
        if len(sites) == 0:
            raise ValueError(
                f"the footprint lo={footprint.lo} hi={footprint.hi} holds no lattice site of "
                f"spacing {a:.4g}; the cell is too small for grains of diameter {d_max:.4g}"
            )
        n = min(len(sites), len(d_class) - used[k])
        take = rng.permutation(len(sites))[:n]
        d = d_class[used[k]: used[k] + n]
        cell = _cell_size(footprint, a)
        room = np.clip(0.5 * (cell[None, :] - d[:, None]), 0.0, None) * 0.98
        horiz = sites[take] + rng.uniform(-1.0, 1.0, size=(n, dim - 1)) * room
        if footprint.mask is not None and footprint.jitter_inside:
            out = ~footprint.mask(horiz, 0.5 * d_max)
            horiz[out] = sites[take][out]
        vroom = np.clip(0.5 * (a - d), 0.0, None) * 0.98
        vert = z + 0.5 * a + rng.uniform(-1.0, 1.0, size=n) * vroom
        positions.append(np.column_stack([horiz, vert]))
        labels.append(np.full(n, k))
        used[k] += n
        z += a
    pos = np.vstack(positions)
    lab = np.concatenate(labels)
    return pos, lab, z


def cubic_lattice(
    rng: np.random.Generator, diameters: np.ndarray, *, dim: int = 3
) -> tuple[np.ndarray, float]:
    """Grains on a periodic simple-cubic lattice of spacing ``1.02 d_max``, randomly assigned.

    Returns ``(positions (N, dim), box side)``: the box is the smallest cube with enough
    sites; the engine compresses it to the target solid fraction.
    """
    diameters = np.asarray(diameters, float)
    n = len(diameters)
    a = 1.02 * float(diameters.max())
    side_sites = math.ceil(n ** (1.0 / dim) - 1e-9)
    grid = np.stack(
        np.meshgrid(*[np.arange(side_sites)] * dim, indexing="ij"), axis=-1
    ).reshape(-1, dim)
    take = rng.permutation(len(grid))[:n]
    room = np.clip(0.5 * (a - diameters), 0.0, None)[:, None] * 0.98
    pos = (grid[take] + 0.5) * a + rng.uniform(-1.0, 1.0, size=(n, dim)) * room
    return pos, side_sites * a


def base_layer(rng: np.random.Generator, fp: Footprint, d: float, *, dim: int) -> np.ndarray:
    """A rough base: one jittered lattice layer of grains of diameter ``d`` on the floor.

    Spacing ``1.1 d``; centres jittered horizontally by up to ``0.049 d`` and vertically in
    ``[d/2, d]``, so the base is a random, bumpy monolayer through which no grain of diameter
    ``>= 0.3 d`` can fall. Returns centres, shape (n, dim).
    """
    a = 1.1 * d
    sites = layer_sites(fp, a, 0.5 * d)
    cell = _cell_size(fp, a)
    jitter = rng.uniform(-1.0, 1.0, size=sites.shape) * 0.49 * (cell[None, :] - d)
    z = 0.5 * d + rng.uniform(0.0, 0.5 * d, size=len(sites))
    return np.column_stack([sites + jitter, z])


def cylinder_layer(rng: np.random.Generator, radius: float, d: float, z_lo: float, z_hi: float
                   ) -> np.ndarray:
    """Wall grains of diameter ``d`` centred on a cylinder of ``radius`` about the z axis.

    A (theta, z) lattice of spacing ``1.1 d`` along the arc and ``d`` in height, each grain
    jittered by up to ``0.049 d`` along the arc and radially by up to ``0.1 d``: a rough,
    bumpy wall reaching at most ``0.6 d`` from the cylinder. Returns centres, shape (n, 3).
    """
    n_theta = max(int(2.0 * np.pi * radius // (1.1 * d)), 3)
    n_z = max(int((z_hi - z_lo) // d), 1)
    theta = (np.arange(n_theta) + 0.5) * 2.0 * np.pi / n_theta
    z = z_lo + 0.5 * d + d * np.arange(n_z)
    tt, zz = np.meshgrid(theta, z, indexing="ij")
    tt = tt.ravel() + rng.uniform(-1, 1, tt.size) * 0.049 * d / radius
    # alternate rows are offset by half a spacing, as in a brick wall
    tt += np.repeat((np.arange(n_z) % 2)[None, :], n_theta, axis=0).ravel() * np.pi / n_theta
    rr = radius + rng.uniform(-0.1, 0.1, tt.size) * d
    return np.column_stack([rr * np.cos(tt), rr * np.sin(tt), zz.ravel()])
