"""The annular cell's rough base: laid so that no grain is ground between a turning wall grain
and a fixed base grain.

The base lies on concentric circles 1.1 d apart (:func:`segflow.cells._rotating.annulus_base`),
the innermost touching the inner wall's grains at their largest radial jitter: the turning
wall passes the base across a gap (0 to 0.2 d) that stays the same whatever its angle and that
no grain enters. The overlaps are measured on a real LAMMPS run of a small cell.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from dumpio import frames
from scipy.spatial import cKDTree

from segflow.case import derive, load_case
from segflow.presets import preset
from segflow.render import initial_grains
from segflow.run import run_case, thermo_table
from segflow.watchdog import OVERLAP_LIMIT, Limits


def _small_case(**cell):
    """R_i = 4 d, R_o = 8 d, H = 4 d (LJ units, kn = 2e4 as the reduced preset): pour for
    5 sqrt(d/g), then turn the inner wall for 4 sqrt(d/g), dumped every 0.25."""
    return load_case(preset("annular-coupled-ngf-reduced",
                            cell={"inner_radius_d": 4.0, "outer_radius_d": 8.0, "height_d": 4.0,
                                  **cell},
                            run={"settle_time": 5.0, "duration": 4.0},
                            output={"dump_interval": 0.25, "thermo_interval": 0.05,
                                    "contacts": False}))


def test_base_on_circles_clear_of_the_walls():
    case = load_case(preset("annular-coupled-ngf-reduced"))
    d = derive(case)
    g = d.geometry
    grains = initial_grains(case, d)
    r = np.hypot(grains.pos[:, 0], grains.pos[:, 1])
    on_walls = (np.abs(r - g.inner_radius) <= 0.1 + 1e-12) | (
        np.abs(r - g.outer_radius) <= 0.1 + 1e-12)
    base = (grains.type >= 3) & ~on_walls
    assert np.all(grains.type[base] == 3)  # the base is fixed; only the inner wall turns
    assert np.all(grains.pos[base, 2] >= 0.5 - 1e-12) and np.all(grains.pos[base, 2] <= 0.75)
    radii = np.unique(np.round(r[base], 9))
    # circles 1.1 d apart (0.1 d gaps), from touching the inner wall grains at their largest
    # radial jitter (0.1 d) to at most that close to the outer ones
    assert radii[0] == pytest.approx(g.inner_radius + 1.1, abs=1e-9)
    assert np.allclose(np.diff(radii), 1.1, atol=1e-9)
    assert g.outer_radius - 2.2 < radii[-1] <= g.outer_radius - 1.1
    # no base grain overlaps a wall grain
    walls = (grains.type >= 3) & on_walls
    dist = cKDTree(grains.pos[walls]).query(grains.pos[base])[0]
    assert dist.min() >= 1.0 - 1e-9
    # along each circle the grains are at least 1.1 d apart
    for rho in radii:
        ring = grains.pos[base & (np.abs(r - rho) < 1e-9), :2]
        gaps = cKDTree(ring).query(ring, k=2)[0][:, 1]
        assert gaps.min() >= 1.1 - 1e-9
    # no flowing grain starts overlapping a wall or base grain (the jitter of the deposit
    # never pushes a grain out of the annulus)
    flowing = grains.type < 3
    dist, j = cKDTree(grains.pos[~flowing]).query(grains.pos[flowing])
    assert np.min(dist - 0.5 * (grains.diam[flowing] + grains.diam[~flowing][j])) > 0.0
    # the watchdog allows the overlap used everywhere
    assert Limits.from_case(case, d).overlap == OVERLAP_LIMIT


def _max_overlaps(frame):
    """Largest overlaps (in d_small = 1) of a dump frame: flowing-flowing, flowing-fixed
    (type 3: base, outer wall), flowing-turning (type 4: the inner wall's grains)."""
    pos = np.column_stack([frame["x"], frame["y"], frame["z"]])
    rad, ty = frame["radius"], frame["type"].astype(int)
    i, j = cKDTree(pos).query_pairs(2.0 * rad.max(), output_type="ndarray").T
    ov = rad[i] + rad[j] - np.linalg.norm(pos[i] - pos[j], axis=1)
    lo, hi = np.minimum(ty[i], ty[j]), np.maximum(ty[i], ty[j])
    return {name: float(ov[(lo < 3) & sel].max(initial=0.0))
            for name, sel in (("free", hi < 3), ("fixed", hi == 3), ("turning", hi == 4))}


@pytest.mark.dem
def test_no_grain_pinched_by_the_turning_wall(tmp_path):
    """Largest overlap after the pour and while the wall turns, below 0.05 d.

    Measured on this case (seed 5000; 4 sqrt(d/g) of turning, a dump every 0.25): after the
    pour 0.007 d; while turning flowing-flowing 0.043 d, flowing-fixed (base, outer wall)
    0.040 d, flowing-turning 0.029 d, thermo ``dmin`` bound 0.017 d; seeds 5001-5003 at most
    0.031 d. With a Cartesian base cut along the walls (same case, seeds 5000-5002): after
    the pour 0.008-0.011 d, while turning 0.165-0.183 d between a grain caught next to the
    turning wall and a fixed base grain. Tolerance: 0.05 d on each (half the watchdog's
    0.10 d).
    """
    case = _small_case()
    folder = run_case(case, tmp_path / "annular")
    meta = json.loads((folder / "case.json").read_text())
    fr = frames(folder / "particles.dump")
    assert all(len(f["id"]) == meta["derived"]["n_atoms"] for f in fr)  # no grain lost
    worst = {k: max(_max_overlaps(f)[k] for f in fr[1:]) for k in ("free", "fixed", "turning")}
    settled = _max_overlaps(fr[0])  # the first production frame: the poured bed
    th = thermo_table(folder)
    dmin = th["dmin"][th["dmin"] > 0]
    bound = float(1.0 - dmin.min())  # d_min = 1 (no spread): lower bound of the overlap
    print(f"settled {settled}, turning {worst}, dmin bound {bound:.4f}")
    assert max(settled.values()) < 0.05, settled
    assert max(worst.values()) < 0.05, worst
    assert bound < 0.05
    # the wall drags the grains next to it: they turn, but slower than the wall
    f = fr[-1]
    flow = f["type"] < 3
    r = np.hypot(f["x"][flow], f["y"][flow])
    vt = (f["x"][flow] * f["vy"][flow] - f["y"][flow] * f["vx"][flow]) / r
    g = meta["derived"]["geometry"]
    near = r < g["inner_radius"] + 1.5
    assert 0.05 * g["wall_speed"] < vt[near].mean() < g["wall_speed"]
