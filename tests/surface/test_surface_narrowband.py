"""The narrow band (mpfluids.surface.narrowband): same signs and meshes as the exact fields, exact in the band."""

import numba
import numpy as np
import pytest

import surface_cases as sc
from mpfluids.surface import Grid, extract_surfaces, is_watertight, mesh_volume
from mpfluids.surface.methods.wang2019 import SIGNED_FILL, binary_tree_fields
from mpfluids.surface.colour_field import band_levels, covering_grid, particle_volumes
from mpfluids.surface.colour_field import isotropic_kernels
from mpfluids.surface.narrowband import splat_narrow
from mpfluids.surface.splat import splat
from mpfluids.surface.methods.yu_turk2013 import anisotropic_kernels
from mpfluids.surface.marching import march

METHODS = ["symmetric", "anisotropic", "multiphase"]


def bubble_and_droplets(d=sc.D, h=sc.H):
    """A 16^3 block with a spherical cavity of radius 1.6 d in its middle, one isolated particle,
    a pair and a 4-particle cluster above it: small features the band must not fill or drop."""
    pos, idx = sc.lattice((16, 16, 16), d, 0.1, 9)
    centre = np.full(3, 8 * d)
    pos = pos[np.linalg.norm((idx + 0.5) * d - centre, axis=1) > 1.6 * d]
    extra = np.array([[0.8, 0.8, 2.4], [1.2, 0.4, 2.2], [1.2 + 0.9 * d, 0.4, 2.2],
                      [0.4, 1.2, 2.3], [0.4 + d, 1.2, 2.3], [0.4, 1.2 + d, 2.3], [0.4, 1.2, 2.3 + d]])
    x = np.concatenate([pos, extra])
    phase = (x[:, 0] > 8 * d).astype(np.int64)
    return sc.Case("bubble", x, phase, np.array([1000.0, 500.0]), d, h, 0.0, 1.6, np.full(3, 1.6))


CASES = {"flat": lambda: sc.flat_interface((16, 16, 12)), "three_layer": lambda: sc.three_layer(14, (5, 3, 4)),
         "sphere": lambda: sc.sphere(3000), "bubble": bubble_and_droplets}


def _both(case, method):
    kw = dict(method=method, particle_diameter=case.d, support_radius=case.h)
    exact = extract_surfaces(case.positions, case.phase, case.rest_density, narrow_band=False, **kw)
    band = extract_surfaces(case.positions, case.phase, case.rest_density, **kw)
    return exact, band


@pytest.fixture(scope="module")
def pairs():
    return {(name, m): _both(make(), m) for name, make in CASES.items() for m in METHODS}


@pytest.mark.parametrize("name", list(CASES))
@pytest.mark.parametrize("method", METHODS)
def test_same_signs_and_same_meshes_as_the_exact_fields(pairs, name, method):
    exact, band = pairs[(name, method)]
    assert band.stats and not exact.stats
    assert band.inside.dtype == np.float32 and band.inside.shape == exact.inside.shape
    # Every grid sample on the same side: the gap/overlap metrics count samples by sign.
    np.testing.assert_array_equal(band.inside > 0, exact.inside > 0)
    for a, b in zip(exact.meshes, band.meshes):
        np.testing.assert_array_equal(a.faces, b.faces)
        np.testing.assert_array_equal(a.vertices, b.vertices)
        assert is_watertight(b)


def test_the_band_skips_work_and_keeps_small_features(pairs):
    exact, band = pairs[("bubble", "symmetric")]
    st = band.stats["phase_0"]
    assert st["band"] < 0.6 and st["high"] > 0.05
    # The cavity is a closed inner surface and the droplets are kept: more than one component.
    assert band.meshes[0].n_triangles == exact.meshes[0].n_triangles > 0
    _, b3 = pairs[("sphere", "multiphase")]
    assert sum(v["demoted"] for v in b3.stats.values()) > 0  # the border check did demote blocks


def test_band_samples_are_the_exact_sums_and_fills_have_the_right_sign():
    c = sc.flat_interface((16, 16, 12))
    vol = particle_volumes(c.positions, c.h)
    cen, met, det, ext = isotropic_kernels(c.positions, c.h)
    sel = c.phase == 0
    grid = covering_grid(c.positions, cen, ext, c.d / 4)
    args = (grid, cen[sel], met[sel], det[sel], ext[sel], vol[sel])
    iso = 0.58583
    exact = splat(*args)
    st = {}
    nb_ = splat_narrow(*args, stats=st, **band_levels(iso))
    filled = nb_ == np.float32(1.0)
    zero = (nb_ == 0) & (exact != 0)
    assert filled.mean() > 0.05 and zero.mean() > 0.01 and st["zero"] > 0 and st["high"] > 0
    other = ~filled & ~zero
    assert np.array_equal(nb_[other].view(np.uint32), exact[other].view(np.uint32))
    assert np.all(exact[filled] > iso) and np.all(exact[zero] < iso)
    near = np.abs(exact - iso) < 0.1
    assert near.any() and not np.any(near & (filled | zero))
    # The offset is subtracted everywhere.
    off = splat_narrow(*args, offset=np.float32(iso), **band_levels(iso))
    np.testing.assert_array_equal(off, nb_ - np.float32(iso))


def test_signed_tree_band_fills_and_signs():
    c = sc.three_layer(14, (5, 3, 4))
    vol = particle_volumes(c.positions, c.h)
    ak = anisotropic_kernels(c.positions, c.phase, support_radius=c.h, particle_diameter=c.d, neighbours="all_phases")
    grid = covering_grid(c.positions, ak.centres, ak.extent, c.d / 4)
    args = (grid, c.phase, ak.centres, ak.metric, ak.det, ak.extent, vol)
    exact = binary_tree_fields(*args, order=[2, 1, 0], eps=0.01)
    st = {}
    band = binary_tree_fields(*args, order=[2, 1, 0], eps=0.01, narrow_band=True, stats=st)
    assert set(st) == {"node_0", "node_1"}
    for k in range(3):
        np.testing.assert_array_equal(band[k] > 0, exact[k] > 0)
        # Near the surfaces (and so on every marching-cubes edge that crosses one) exact.
        near = np.abs(exact[k]) < 0.1
        assert near.any()
        np.testing.assert_array_equal(band[k][near], exact[k][near])
        # Elsewhere either exact or derived from the fill value.
        other = band[k] != exact[k]
        assert other.any() and np.all(np.isin(np.abs(band[k][other]), np.float32(SIGNED_FILL) + np.float32([-0.01, 0.01])))


def test_narrow_band_is_bitwise_deterministic_across_runs_and_threads():
    c = sc.three_layer(12, (4, 3, 4))
    kw = dict(method="multiphase", particle_diameter=c.d, support_radius=c.h, compute_meshes=False)
    a = extract_surfaces(c.positions, c.phase, c.rest_density, **kw).inside
    b = extract_surfaces(c.positions, c.phase, c.rest_density, **kw).inside
    before = numba.get_num_threads()
    try:
        numba.set_num_threads(1)
        one = extract_surfaces(c.positions, c.phase, c.rest_density, **kw).inside
        sym1 = extract_surfaces(c.positions, c.phase, c.rest_density, **{**kw, "method": "symmetric"}).inside
    finally:
        numba.set_num_threads(before)
    sym2 = extract_surfaces(c.positions, c.phase, c.rest_density, **{**kw, "method": "symmetric"}).inside
    assert np.array_equal(a.view(np.uint32), b.view(np.uint32))
    assert np.array_equal(a.view(np.uint32), one.view(np.uint32))
    assert np.array_equal(sym1.view(np.uint32), sym2.view(np.uint32))


def test_masked_marching_gives_the_same_mesh():
    c = sc.sphere(2000)
    res = extract_surfaces(c.positions, c.phase, c.rest_density, method="symmetric", particle_diameter=c.d,
                           support_radius=c.h, compute_meshes=False, narrow_band=False)
    a = march(res.inside[0], res.grid, use_mask=False)
    b = march(res.inside[0], res.grid)
    np.testing.assert_array_equal(a.faces, b.faces)
    np.testing.assert_allclose(a.vertices, b.vertices, rtol=0, atol=1e-6)  # float32 vertices from skimage
    assert is_watertight(b)
    # The cropped sub-grid starts away from the grid's origin for a phase in a corner.
    g = Grid(origin=[0.0, 0.0, 0.0], spacing=0.05, shape=(60, 50, 40))
    p = g.points()
    f = (0.3 - np.linalg.norm(p - [2.2, 0.6, 1.5], axis=-1)).astype(np.float32)
    a, b = march(f, g, use_mask=False), march(f, g)
    np.testing.assert_array_equal(a.faces, b.faces)
    np.testing.assert_allclose(a.vertices, b.vertices, rtol=0, atol=1e-6)  # float32 vertices from skimage
    assert is_watertight(b) and mesh_volume(b) == pytest.approx(4 / 3 * np.pi * 0.3**3, rel=0.02)
