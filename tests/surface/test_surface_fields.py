"""Field evaluation against a naive O(N^2) numpy reference, and determinism of the kernels."""

import numba
import numpy as np
import pytest

from mpfluids.surface.methods.yu_turk2013 import anisotropic_kernels, default_k_s
from mpfluids.surface.methods.wang2019 import binary_tree_fields
from mpfluids.grid import bounding_box
from mpfluids.neighbours import REACH, CellGrid, assign_cells, counting_sort, kernel_sum, point_cell
from mpfluids.surface.colour_field import number_density, particle_volumes
from mpfluids.surface.colour_field import isotropic_kernels, symmetric_colour_field
from mpfluids.surface.splat import splat, splat_corners
from mpfluids.grid import Grid
from reference_surface import naive_field, naive_kernels, naive_w

D, H = 0.1, 0.2


@pytest.fixture(scope="module")
def blob():
    """~400 particles: a jittered 8^3 block minus a corner, two phases split by a tilted plane."""
    rng = np.random.default_rng(7)
    idx = np.stack(np.meshgrid(*(np.arange(8),) * 3, indexing="ij"), -1).reshape(-1, 3)
    idx = idx[~np.all(idx >= 5, axis=1)]
    x = (idx + 0.5) * D + rng.uniform(-0.15 * D, 0.15 * D, idx.shape)
    phase = (x[:, 0] + 0.5 * x[:, 2] > 0.55).astype(np.int64)
    grid = Grid.covering(x.min(0), x.max(0), D / 4, 1.5 * H)
    pts_idx = rng.integers(0, grid.n_cells, 4000)
    pts = grid.points().reshape(-1, 3)[pts_idx]
    return x, phase, grid, pts_idx, pts


def test_number_density_matches_dense_sum(blob):
    x = blob[0]
    ref = naive_w(np.linalg.norm(x[:, None] - x[None], axis=2), H).sum(1)
    np.testing.assert_allclose(number_density(x, H), ref, rtol=1e-12)


def test_symmetric_field_matches_naive(blob):
    x, phase, grid, pts_idx, pts = blob
    vol = 1.0 / number_density(x, H)
    sel = phase == 0
    f = symmetric_colour_field(grid, x[sel], vol[sel], H)
    ref = naive_field(pts, x[sel], np.broadcast_to(np.eye(3) / H, (sel.sum(), 3, 3)), vol[sel])
    assert ref.max() > 0.5
    np.testing.assert_allclose(f.reshape(-1)[pts_idx], ref, rtol=1e-5, atol=1e-6)


@pytest.mark.parametrize("neighbours", ["same_phase", "all_phases"])
def test_anisotropic_kernels_and_field_match_naive(blob, neighbours):
    x, phase, grid, pts_idx, pts = blob
    k_s = default_k_s(D, H)
    ak = anisotropic_kernels(x, phase, support_radius=H, particle_diameter=D, neighbours=neighbours)
    c_ref, g_ref = naive_kernels(x, phase, same_phase=neighbours == "same_phase", h=H, k_s=k_s)
    np.testing.assert_allclose(ak.centres, c_ref, rtol=0, atol=1e-12)
    np.testing.assert_allclose(ak.G, g_ref, rtol=1e-9, atol=1e-9 / H)
    np.testing.assert_allclose(ak.det, np.linalg.det(g_ref), rtol=1e-9)
    # The support bounding box really bounds the ellipsoid |G r| <= 1.
    ginv = np.linalg.inv(g_ref)
    np.testing.assert_allclose(ak.extent, np.linalg.norm(ginv, axis=2), rtol=1e-9)
    vol = 1.0 / number_density(x, H)
    f = splat(grid, ak.centres, ak.metric, ak.det, ak.extent, vol)
    ref = naive_field(pts, c_ref, g_ref, vol)
    np.testing.assert_allclose(f.reshape(-1)[pts_idx], ref, rtol=1e-5, atol=1e-6)


def test_signed_binary_tree_field_matches_naive(blob):
    """Two phases: phase 0 is S - eps, phase 1 is -S - eps (section 6.2, Eq. 37)."""
    x, phase, grid, pts_idx, pts = blob
    ak = anisotropic_kernels(x, phase, support_radius=H, particle_diameter=D, neighbours="all_phases")
    vol = 1.0 / number_density(x, H)
    f = binary_tree_fields(grid, phase, ak.centres, ak.metric, ak.det, ak.extent, vol, order=[0, 1], eps=0.01)
    c = np.where(phase == 0, 1.0, -1.0)
    s_ref = naive_field(pts, ak.centres, ak.G, c * vol)
    np.testing.assert_allclose(f[0].reshape(-1)[pts_idx], s_ref - 0.01, rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose(f[1].reshape(-1)[pts_idx], -s_ref - 0.01, rtol=1e-5, atol=1e-6)


def test_three_phase_tree_intersects_child_with_parent(blob):
    x, _, grid, pts_idx, pts = blob
    phase = np.clip((x[:, 2] / 0.27).astype(np.int64), 0, 2)
    ak = anisotropic_kernels(x, phase, support_radius=H, particle_diameter=D, neighbours="all_phases")
    vol = 1.0 / number_density(x, H)
    f = binary_tree_fields(grid, phase, ak.centres, ak.metric, ak.det, ak.extent, vol, order=[2, 0, 1], eps=0.01)
    s1 = naive_field(pts, ak.centres, ak.G, np.where(phase == 2, 1.0, -1.0) * vol)
    m = phase != 2
    s2 = naive_field(pts, ak.centres[m], ak.G[m], np.where(phase[m] == 0, 1.0, -1.0) * vol[m])
    np.testing.assert_allclose(f[2].reshape(-1)[pts_idx], s1 - 0.01, rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose(f[0].reshape(-1)[pts_idx], np.minimum(s2 - 0.01, -s1 - 0.01), rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose(f[1].reshape(-1)[pts_idx], np.minimum(-s2 - 0.01, -s1 - 0.01), rtol=1e-5, atol=1e-6)


def test_splat_is_bitwise_deterministic_across_runs_and_threads(blob):
    x, phase, grid, _, _ = blob
    ak = anisotropic_kernels(x, phase, support_radius=H, particle_diameter=D, neighbours="all_phases")
    w = np.where(phase == 0, 1.0, -1.0) / number_density(x, H)
    a = splat(grid, ak.centres, ak.metric, ak.det, ak.extent, w)
    b = splat(grid, ak.centres, ak.metric, ak.det, ak.extent, w)
    before = numba.get_num_threads()
    try:
        numba.set_num_threads(1)
        c = splat(grid, ak.centres, ak.metric, ak.det, ak.extent, w)
    finally:
        numba.set_num_threads(before)
    assert a.dtype == np.float32
    assert np.array_equal(a.view(np.uint32), b.view(np.uint32))
    assert np.array_equal(a.view(np.uint32), c.view(np.uint32))


def test_grid_margin_holds_the_whole_field(blob):
    x, phase, grid, _, _ = blob
    f = symmetric_colour_field(grid, x, 1.0 / number_density(x, H), H)
    for axis in range(3):
        assert np.all(np.take(f, [0, -1], axis=axis) == 0)


def test_checked_wrappers_name_the_parameter(blob):
    x, phase, grid, _, _ = blob
    with pytest.raises(ValueError, match="support_radius"):
        number_density(x, -1.0)
    with pytest.raises(ValueError, match="lambda_"):
        anisotropic_kernels(x, phase, support_radius=H, particle_diameter=D, lambda_=1.5)
    with pytest.raises(ValueError, match="neighbours"):
        anisotropic_kernels(x, phase, support_radius=H, particle_diameter=D, neighbours="mine")
    with pytest.raises(ValueError, match="metric"):
        splat(grid, x, np.zeros((len(x), 3)), np.ones(len(x)), np.ones((len(x), 3)), np.ones(len(x)))
    with pytest.raises(ValueError, match="eps"):
        binary_tree_fields(grid, phase, x, np.zeros((len(x), 6)), np.ones(len(x)), np.ones((len(x), 3)),
                           np.ones(len(x)), order=[0, 1], eps=0.5)


@pytest.mark.parametrize("kind", ["isotropic", "anisotropic"])
def test_block_corners_match_naive(blob, kind):
    """The narrow band's block corners (tiles of the coarse grid) are the field at those points."""
    x, phase, grid, _, _ = blob
    vol = 1.0 / number_density(x, H)
    if kind == "isotropic":
        cen, met, det, ext = isotropic_kernels(x, H)
        g = np.broadcast_to(np.eye(3) / H, (x.shape[0], 3, 3))
    else:
        ak = anisotropic_kernels(x, phase, support_radius=H, particle_diameter=D, neighbours="all_phases")
        cen, met, det, ext, g = ak.centres, ak.metric, ak.det, ak.extent, ak.G
    coarse = splat_corners(grid, cen, met, vol * det, ext, block=4)
    nbs = tuple((n + 3) // 4 for n in grid.shape)
    assert coarse.shape == tuple(n + 1 for n in nbs)
    idx = np.stack(np.meshgrid(*(np.arange(n) for n in coarse.shape), indexing="ij"), -1).reshape(-1, 3)
    pts = grid.origin + 4 * grid.spacing * idx
    ref = naive_field(pts, cen, g, vol)
    assert ref.max() > 0.5 and (ref == 0).any()  # inside, at the surface and outside
    np.testing.assert_allclose(coarse.reshape(-1), ref, rtol=1e-5, atol=1e-6)


@numba.njit
def _row_search_density(xs, cell_start, origin, inv_cell, dims, h, out):
    for i in range(xs.shape[0]):
        cx, cy, cz = point_cell(xs[i, 0], xs[i, 1], xs[i, 2], origin, inv_cell, dims)
        out[i] = kernel_sum(xs[i, 0], xs[i, 1], xs[i, 2], xs, np.ones(xs.shape[0]), cell_start, dims, cx, cy, cz,
                            REACH, h)


@pytest.mark.parametrize("cloud", ["blob", "splash"])
def test_number_density_is_the_row_search_bit_for_bit(blob, cloud):
    """number_density's gathered search adds kernel_sum's terms in kernel_sum's order (its twin, the
    row search over cells of h / REACH), on a lattice and on clumps, a sheet and duplicates."""
    if cloud == "blob":
        x = blob[0]
    else:
        rng = np.random.default_rng(3)
        x = np.vstack([rng.normal(scale=0.05, size=(300, 3)) + rng.uniform(0, 1, 3) for _ in range(3)]
                      + [np.c_[rng.uniform(0, 2, (800, 2)), 0.02 * rng.normal(size=800)],
                         rng.uniform(-1, 3, (100, 3)), np.repeat(rng.uniform(0, 1, (10, 3)), 12, axis=0)])
    cg = CellGrid.covering(*bounding_box(x), H / REACH)
    order, cell_start = counting_sort(assign_cells(x, cg), cg)
    ref = np.empty(len(x))
    _row_search_density(x[order], cell_start, cg.origin, 1.0 / cg.cell_size, cg.dims, H, ref)
    got = number_density(x, H)
    assert np.array_equal(got[order], ref)
    assert np.array_equal(particle_volumes(x, H), 1.0 / got)
