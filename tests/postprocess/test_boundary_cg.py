"""Coarse-graining at walls (mirror kernel) and the kinetic stress of fluctuations.

Mirror kernel: Weinhart, Thornton, Luding & Bokhove 2012, "From discrete particles to continuum
fields near a boundary". Kinetic stress: fluctuations about the coarse-grained velocity at each
grain's position (postprocess.coarse).
"""

from __future__ import annotations

import numpy as np
import pytest
from pp_synth import make_case, make_frame

import postprocess as pp
from postprocess.coarse import Axis, band_dense
from postprocess.frame import Box, Contacts, Species
from postprocess.kernels import Kernel


def _box(L, periodic, lo=(0.0, 0.0, 0.0)):
    return Box(lo=np.asarray(lo, float), lengths=np.asarray(L, float), periodic=periodic)


def _jittered_lattice(rng, n, nz, jitter=0.05):
    g, gz = np.arange(n) + 0.5, np.arange(nz) + 0.5
    x = np.stack(np.meshgrid(g, g, gz, indexing="ij"), -1).reshape(-1, 3)
    return x + rng.uniform(-jitter, jitter, x.shape)


def _equal_species(d):
    return make_case([Species(1, "small", d, 1.0), Species(2, "large", d, 1.0)])


# --------------------------------------------------------------------------- mirror kernel
@pytest.mark.parametrize("kernel", ["gaussian", "lucy"])
@pytest.mark.parametrize("walls", [(True, False), (False, True), (True, True)])
def test_folded_weights_sum_to_one(kernel, walls, rng):
    """Every grain (and every branch segment) deposits exactly its whole weight."""
    edges = np.array([0.0, 0.3, 1.0, 2.5, 4.0, 7.0, 10.0])     # non-uniform bins
    ax = Axis(edges=edges, walls=walls)
    k = Kernel(kernel, 0.8)
    x = rng.uniform(-0.4, 10.4, 4000)           # some centres beyond a wall: mirrored in
    near_open = (x > 10 - 3 * k.cutoff) if not walls[1] else (x < 3 * k.cutoff)
    keep = ~near_open if not all(walls) else np.ones(x.size, bool)
    _, _, w = band_dense(ax, k, x)
    np.testing.assert_allclose(w.sum(1)[keep], 1.0, atol=1e-13)
    arm = rng.uniform(-0.6, 0.6, x.size)
    _, _, w = band_dense(ax, k, np.clip(x, 0.61, 9.39), arm)
    np.testing.assert_allclose(w.sum(1)[keep], 1.0, atol=1e-10)
    # a grid shorter than the kernel support (images of images) still sums to one
    short = Axis(edges=np.linspace(0.0, 1.5, 4), walls=(True, True))
    _, _, w = band_dense(short, k, rng.uniform(0, 1.5, 500))
    np.testing.assert_allclose(w.sum(1), 1.0, atol=1e-13)


def test_uniform_packing_is_flat_to_a_flat_wall(rng):
    """A jittered lattice between two flat walls: phi in every bin within 2 % of the bulk.

    Without the mirror (open ends) the wall bins lose the kernel's part beyond the wall:
    29 % low here.
    """
    case = _equal_species(0.9)
    n, nz = 8, 20
    x = _jittered_lattice(rng, n, nz)
    fr = make_frame(case, x, rng.integers(1, 3, x.shape[0]),
                    _box([n, n, nz], (True, True, False)))
    phi0 = fr.volume.sum() / (n * n * nz)
    for kernel in ("gaussian", "lucy"):
        F = pp.profile_fields(case=case, frames_iter=[fr], nbins=20, width=0.9, kernel=kernel)
        assert F.settings["walls"] == [True, True]
        np.testing.assert_allclose(F.phi[0], phi0, rtol=0.02)
        assert np.sum(F.density[0]) * n * n == pytest.approx(fr.mass.sum(), rel=1e-12)
    old = pp.profile_fields(case=case, frames_iter=[fr], nbins=20, width=0.9,
                            walls=(False, False))
    assert old.phi[0, 0] < 0.8 * phi0 and old.phi[0, -1] < 0.8 * phi0
    # the 3D grid with walls at both z faces: flat to the wall as well
    B = pp.box_fields(case=case, frames_iter=[fr], nbins=(2, 2, 10), width=0.9)
    assert B.settings["walls"] == [[False, False], [False, False], [True, True]]
    np.testing.assert_allclose(B.phi[0], phi0, rtol=0.02)


def test_wall_bounded_grids_conserve_mass_and_contact_stress(rng):
    """1D, 3D and (r, z) grids bounded by walls: the particles' mass to 1e-10."""
    case = make_case([Species(1, "small", 0.5, 1.0), Species(2, "large", 0.75, 2.0)])
    L, H, n = 6.0, 8.0, 3000
    box = _box([L, L, H], (True, True, False))
    x = np.c_[rng.uniform(0, L, (n, 2)), rng.uniform(0.25, H - 0.25, n)]   # touching walls
    types = rng.integers(1, 3, n)
    i, j = rng.integers(0, n, 6000), rng.integers(0, n, 6000)
    b = box.minimum_image(x[i] - x[j])
    near = (i != j) & (np.linalg.norm(b, axis=1) < 1.0)
    i, j, b = i[near], j[near], b[near]
    c = Contacts(i=i, j=j, fn=rng.normal(size=b.shape), ft=rng.normal(size=b.shape), b=b)
    fr = make_frame(case, x, types, box, v=rng.normal(size=(n, 3)), contacts=c)
    mass = fr.mass.sum()
    for kernel in ("gaussian", "lucy"):
        F = pp.profile_fields(case=case, frames_iter=[fr], bin_edges=np.linspace(0, H, 17),
                              kernel=kernel, width=1.0)
        dz = np.diff(F.edges)
        assert np.sum(F.density[0] * dz) * L * L == pytest.approx(mass, rel=1e-10)
        assert np.sum(F.phi[0] * dz) * L * L == pytest.approx(fr.volume.sum(), rel=1e-10)
        integral = np.einsum("bij,b->ij", F.stress_contact[0], dz) * L * L
        np.testing.assert_allclose(integral, np.einsum("ni,nj->ij", c.force, b),
                                   atol=1e-10 * np.abs(integral).max())
        mom = np.einsum("bi,b->i", F.velocity[0] * F.density[0][:, None], dz) * L * L
        np.testing.assert_allclose(mom, (fr.mass[:, None] * fr.v).sum(0), atol=1e-10 * n)
    B = pp.box_fields(case=case, frames_iter=[fr], nbins=(3, 3, 8), width=1.0)
    cell = (L / 3) ** 2 * (H / 8)
    assert np.sum(B.density[0]) * cell == pytest.approx(mass, rel=1e-10)

    # annulus between two cylinders, flat bottom and top: every grain within a kernel
    # width of a wall somewhere
    Ri, Ro, Hz, m = 4.0, 9.0, 5.0, 8000
    r = np.sqrt(rng.uniform((Ri + 0.25) ** 2, (Ro - 0.25) ** 2, m))
    th = rng.uniform(0, 2 * np.pi, m)
    xa = np.c_[10 + r * np.cos(th), 10 + r * np.sin(th), rng.uniform(0.25, Hz - 0.25, m)]
    fa = make_frame(case, xa, rng.integers(1, 3, m), _box([20, 20, Hz], (False,) * 3))
    A = pp.annular_fields(case=case, frames_iter=[fa], nr=5, nz=5, r_range=(Ri, Ro),
                          z_range=(0.0, Hz), width=1.0)
    assert A.settings["walls"] == {"r": [True, True], "z": [True, True]}
    vol = np.pi * np.diff(A.r_edges**2)[:, None] * np.diff(A.z_edges)[None, :]
    assert np.sum(A.density[0] * vol) == pytest.approx(fa.mass.sum(), rel=1e-10)
    # the same grid without walls loses a fifth of the mass (the 80 %)
    A0 = pp.annular_fields(case=case, frames_iter=[fa], nr=5, nz=5, r_range=(Ri, Ro),
                           z_range=(0.0, Hz), width=1.0,
                           walls={"r": (False, False), "z": (False, False)})
    assert np.sum(A0.density[0] * vol) < 0.9 * fa.mass.sum()


def test_annular_uniform_packing_keeps_bulk_phi_in_wall_cells(rng):
    """Uniform random centres in an annulus: every cell's phi, the wall cells' included,
    within 3.5 % of the bulk; without the mirror the corner cells read 18 % low.

    The radial mirror conserves mass exactly but, at a curved wall of radius R, leaves a
    cell bias of about +-w^2 / (2 R dr) (0.5 % here; + at the inner, - at the outer wall).
    """
    case = _equal_species(0.5)
    Ri, Ro, Hz, m = 12.0, 20.0, 4.0, 80000
    r = np.sqrt(rng.uniform(Ri**2, Ro**2, m))
    th = rng.uniform(0, 2 * np.pi, m)
    x = np.c_[25 + r * np.cos(th), 25 + r * np.sin(th), rng.uniform(0, Hz, m)]
    fr = make_frame(case, x, np.ones(m, int), _box([50, 50, Hz], (False,) * 3))
    phi0 = fr.volume.sum() / (np.pi * (Ro**2 - Ri**2) * Hz)
    A = pp.annular_fields(case=case, frames_iter=[fr], nr=4, nz=2, r_range=(Ri, Ro),
                          z_range=(0.0, Hz), width=0.5)
    # >= 8,000 grains a cell: sampling noise <= 1.1 % (3 sigma 3.4 %)
    np.testing.assert_allclose(A.phi[0], phi0, rtol=0.035)
    A0 = pp.annular_fields(case=case, frames_iter=[fr], nr=4, nz=2, r_range=(Ri, Ro),
                           z_range=(0.0, Hz), width=0.5,
                           walls={"r": (False, False), "z": (False, False)})
    assert A0.phi[0, 0, 0] < 0.9 * phi0 and A0.phi[0, -1, -1] < 0.9 * phi0


# --------------------------------------------------------------------------- kinetic stress
def _shear_box(rng, n, gdot, L, sigma_v=0.0, lees_edwards=True):
    case = _equal_species(0.5)
    x = rng.uniform(0, L, (n, 3))
    v = np.zeros((n, 3))
    v[:, 0] = gdot * (x[:, 2] - 0.5 * L)
    v += rng.normal(0.0, sigma_v, (n, 3)) if sigma_v else 0.0
    box = _box([L] * 3, (True, True, True))
    if lees_edwards:
        box.image_velocity[2] = [gdot * L, 0.0, 0.0]
    return case, make_frame(case, x, np.ones(n, int), box, v=v)


def test_uniform_simple_shear_has_no_kinetic_stress(rng):
    """v_x = gdot z at random positions, no fluctuations: sigma^k = 0 to round-off.

    A kinetic stress about the bin-mean velocity would count the mean shear across the
    kernel, sigma^k_xx ~ rho gdot^2 (w^2 + dz^2/12); here it vanishes to 1e-12 of that scale.
    """
    gdot, L, w = 0.8, 10.0, 1.0
    case, fr = _shear_box(rng, 20000, gdot, L)
    F = pp.profile_fields(case=case, frames_iter=[fr], nbins=10, width=w)
    rho = fr.mass.sum() / L**3
    scale = rho * (gdot * w) ** 2
    assert np.max(np.abs(F.stress_kinetic)) < 1e-12 * scale
    # the same shear between two walls (no Lees-Edwards images), non-uniform bins
    box = _box([L] * 3, (True, True, False))
    fw = make_frame(case, fr.x, fr.types, box, v=fr.v)
    G = pp.profile_fields(case=case, frames_iter=[fw], bin_edges=np.r_[0, 0.7, 2, 4, 7, 8.5, L],
                          width=w)
    assert np.max(np.abs(G.stress_kinetic)) < 1e-12 * scale
    # grids at random positions, wall-bounded: a 3D box with v linear in z
    B = pp.box_fields(case=case, frames_iter=[fw], nbins=(2, 4, 8), width=w)
    assert np.max(np.abs(B.stress_kinetic)) < 1e-12 * scale
    v2 = fw.v.copy()
    v2[:, 1] = 0.3 * gdot * fr.x[:, 2]
    v2[:, 2] = -0.2 * gdot * fr.x[:, 2]
    f2 = make_frame(case, fw.x, fw.types, box, v=v2)
    B = pp.box_fields(case=case, frames_iter=[f2], nbins=(2, 4, 8), width=w)
    assert np.max(np.abs(B.stress_kinetic)) < 1e-12 * scale
    # ... and an annulus turning rigidly (v_theta = omega r) with v_z = omega (r - 8)
    Ri, Ro, m, om = 4.0, 12.0, 20000, 0.1
    r = np.sqrt(rng.uniform(Ri**2, Ro**2, m))
    th = rng.uniform(0, 2 * np.pi, m)
    xa = np.c_[15 + r * np.cos(th), 15 + r * np.sin(th), rng.uniform(0, 6.0, m)]
    va = np.c_[-om * r * np.sin(th), om * r * np.cos(th), om * (r - 8.0)]
    fa = make_frame(case, xa, np.ones(m, int), _box([30, 30, 6.0], (False,) * 3), v=va)
    A = pp.annular_fields(case=case, frames_iter=[fa], nr=8, nz=4, r_range=(Ri, Ro),
                          z_range=(0.0, 6.0), width=w)
    rho_a = fa.mass.sum() / (np.pi * (Ro**2 - Ri**2) * 6.0)
    assert np.max(np.abs(A.stress_kinetic)) < 1e-12 * rho_a * (om * w) ** 2 * 1e2


def test_kinetic_stress_recovers_the_fluctuation_variance(rng):
    """Shear + seeded Gaussian fluctuations of std s: sigma^k = rho s^2 I within 4 %.

    Each of the 10 bins holds 4,000 grains: the variance estimate has a relative noise of
    about 2.2 % per component and bin; the bias from subtracting a noisy local mean is
    ~1/N_eff (below 0.1 %). With the mean shear counted (velocity about the bin mean) sigma^k_xx
    would exceed rho s^2 by rho gdot^2 (w^2 + dz^2/12) = 56 % here.
    """
    gdot, L, s = 0.6, 10.0, 0.4
    case, fr = _shear_box(rng, 40000, gdot, L, sigma_v=s)
    F = pp.profile_fields(case=case, frames_iter=[fr], nbins=10, width=1.0)
    rho = fr.mass.sum() / L**3
    diag = np.diagonal(F.stress_kinetic[0], axis1=1, axis2=2)
    np.testing.assert_allclose(diag, rho * s**2, rtol=0.08)
    assert np.mean(diag) == pytest.approx(rho * s**2, rel=0.04)
    off = F.stress_kinetic[0][:, [0, 0, 1], [1, 2, 2]]
    assert np.all(np.abs(off) < 0.08 * rho * s**2)
    # partial kinetic stresses (about the mixture velocity) add up to the total
    np.testing.assert_allclose(F.stress_partial_kinetic.sum(0), F.stress_kinetic,
                               atol=1e-12 * rho * s**2)
    # the inertial number uses the pressure with this kinetic part
    p = np.trace(F.stress_total[0], axis1=1, axis2=2) / 3
    np.testing.assert_allclose(F.pressure[0], p, rtol=1e-12)
    rho_p = F.density[0] / F.phi[0]
    np.testing.assert_allclose(F.inertial_number[0],
                               np.abs(F.shear_rate[0]) * F.mean_diameter[0]
                               / np.sqrt(F.pressure[0] / rho_p), rtol=1e-12)


# --------------------------------------------------------------------------- V at the grid
def _deposit_moments(rng, xg, v, axes):
    """rho_c, p_c and first_c of point masses on a 2D grid (plain cell sums, unit masses)."""
    shape = tuple(a.n for a in axes)
    idx = tuple(np.clip(np.searchsorted(a.edges, xg[:, d], side="right") - 1, 0, a.n - 1)
                for d, a in enumerate(axes))
    rho, mom, first = np.zeros(shape), np.zeros((*shape, 3)), np.zeros((*shape, 2))
    np.add.at(rho, idx, 1.0)
    np.add.at(mom, idx, v)
    np.add.at(first, idx, xg)
    return rho, mom, first


def test_velocity_at_grid_is_the_documented_node_value(rng):
    """velocity_at_grid rebuilds the node value at each centre as V_c + G_c (centre - X_c):
    V_c = p_c / rho_c the cell's own velocity at its mass centre X_c, G_c the slope of the
    weighted least-squares plane through the 3x3 neighbourhood (recomputed here with
    numpy's lstsq). An exact linear field is reproduced at random points to 1e-12; a
    curved field at the centres agrees with the documented form to 1e-12, and differs from
    the plane's own value there (the intercept) by far more."""
    from postprocess.grid import velocity_at_grid

    axes = [Axis(edges=np.linspace(0.0, 4.0, 5)), Axis(edges=np.linspace(0.0, 3.0, 4))]
    m = 600
    xg = np.c_[rng.uniform(0, 4, m), rng.uniform(0, 3, m)]
    grad = np.array([[0.3, -0.2, 0.1], [0.5, 0.4, -0.7]])          # dV_k / dx_d
    lin = np.array([1.0, -2.0, 0.5]) + xg @ grad
    rho, mom, first = _deposit_moments(rng, xg, lin, axes)
    probe = np.c_[rng.uniform(0, 4, 50), rng.uniform(0, 3, 50)]
    got = velocity_at_grid(axes, rho, mom, probe, first=first)
    np.testing.assert_allclose(got, np.array([1.0, -2.0, 0.5]) + probe @ grad, atol=1e-12)

    curved = np.c_[xg[:, 0] ** 2, np.sin(xg[:, 1]), xg[:, 0] * xg[:, 1]]
    rho, mom, first = _deposit_moments(rng, xg, curved, axes)
    cx, cy = np.meshgrid(axes[0].centers, axes[1].centers, indexing="ij")
    centres = np.c_[cx.ravel(), cy.ravel()]
    got = velocity_at_grid(axes, rho, mom, centres, first=first).reshape(4, 3, 3)
    V, X = mom / rho[..., None], first / rho[..., None]
    gap = 0.0
    for i in range(4):
        for j in range(3):
            nb = [(a, b) for a in range(i - 1, i + 2) for b in range(j - 1, j + 2)
                  if 0 <= a < 4 and 0 <= b < 3]
            A = np.array([[1.0, *(X[a, b] - X[i, j])] for a, b in nb])
            coef = np.linalg.lstsq(A, np.array([V[a, b] for a, b in nb]), rcond=None)[0]
            node = V[i, j] + (np.array([cx[i, j], cy[i, j]]) - X[i, j]) @ coef[1:]
            np.testing.assert_allclose(got[i, j], node, atol=1e-9)
            gap = max(gap, float(np.abs(coef[0] - V[i, j]).max()))
    assert gap > 1e-3      # the plane's intercept is not V_c: the two forms differ
