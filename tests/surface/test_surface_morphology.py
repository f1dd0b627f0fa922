"""The partition method's own grid morphology and volume solve against scipy's (the reference tool)."""

import numpy as np
import pytest
from scipy import ndimage, sparse
from scipy.sparse.linalg import spsolve

from mpfluids.surface.methods.partition import smoothing
from mpfluids.surface.methods.partition.morphology import dilate_box, label_regions
from mpfluids.surface.methods.partition.multilabel import KUHN_CONNECTIVITY

_ALONG_X_ONLY = np.zeros((3, 3, 3), dtype=bool)
_ALONG_X_ONLY[:, 1, 1] = True  # no (0, 0, -1) offset: the run shortcut must stay off

STRUCTURES = {"kuhn": KUHN_CONNECTIVITY, "faces": ndimage.generate_binary_structure(3, 1),
              "edges": ndimage.generate_binary_structure(3, 2), "corners": ndimage.generate_binary_structure(3, 3),
              "x only": _ALONG_X_ONLY}


@pytest.mark.parametrize("name", STRUCTURES)
@pytest.mark.parametrize("shape, fill", [((9, 7, 11), 0.3), ((16, 16, 16), 0.5), ((1, 6, 5), 0.6), ((5, 1, 1), 0.5),
                                         ((24, 13, 19), 0.45)])
def test_label_regions_equals_scipy(name, shape, fill, rng):
    structure = STRUCTURES[name]
    for _ in range(3):
        mask = rng.random(shape) < fill
        want, n_want = ndimage.label(mask, structure=structure)
        got, n_got = label_regions(mask, structure=structure)
        assert n_got == n_want and got.dtype == np.int32
        np.testing.assert_array_equal(got, want)  # the same regions, numbered in the same order


def test_label_regions_of_two_balls_and_a_diagonal_chain():
    g = np.indices((40, 40, 40))
    ball = lambda c, r: ((g - np.reshape(c, (3, 1, 1, 1))) ** 2).sum(axis=0) < r * r  # noqa: E731
    mask = ball((12, 12, 12), 8) | ball((30, 28, 27), 7)
    labels, n = label_regions(mask, structure=KUHN_CONNECTIVITY)
    assert n == 2 and labels[12, 12, 12] == 1 and labels[30, 28, 27] == 2 and (labels[~mask] == 0).all()
    # Samples touching at a corner along +(1, 1, 1) connect under Kuhn's offsets, not along (1, 1, -1).
    chain = np.zeros((4, 4, 4), dtype=bool)
    chain[0, 0, 0] = chain[1, 1, 1] = chain[2, 2, 2] = True
    assert label_regions(chain, structure=KUHN_CONNECTIVITY)[1] == 1
    chain[:] = False
    chain[0, 0, 2] = chain[1, 1, 1] = True
    assert label_regions(chain, structure=KUHN_CONNECTIVITY)[1] == 2


def test_label_regions_refuses_bad_input():
    with pytest.raises(ValueError, match="point reflection"):
        one_sided = np.zeros((3, 3, 3), dtype=bool)
        one_sided[1, 1, 1] = one_sided[2, 1, 1] = True
        label_regions(np.ones((3, 3, 3), dtype=bool), structure=one_sided)
    with pytest.raises(ValueError, match="3-d mask"):
        label_regions(np.ones((3, 3), dtype=bool), structure=KUHN_CONNECTIVITY)


@pytest.mark.parametrize("shape", [(9, 7, 11), (1, 1, 1), (1, 5, 2), (12, 12, 12)])
def test_dilate_box_equals_scipy(shape, rng):
    for fill in (0.02, 0.2, 0.7):
        mask = rng.random(shape) < fill
        want = ndimage.binary_dilation(mask, structure=np.ones((3, 3, 3), dtype=bool))
        np.testing.assert_array_equal(dilate_box(mask), want)


def _regions_graph(rng, n_regions, n_triangles):
    """Triangle areas between random regions (air = n_regions), about a third of them coupling two regions."""
    ra = rng.integers(0, n_regions, n_triangles)
    rb = np.where(rng.random(n_triangles) < 0.35, rng.integers(0, n_regions, n_triangles), n_regions)
    return rng.random(n_triangles) + 0.01, ra, rb


@pytest.mark.parametrize("n_regions", [1, 7, 60])
def test_volume_pressures_solve_the_grounded_laplacian_as_scipy_does(n_regions, rng, monkeypatch):
    a, ra, rb = _regions_graph(rng, n_regions, 40 * n_regions)
    rhs = rng.normal(size=n_regions)
    dense = smoothing._volume_pressures(a, ra, rb, n_regions, rhs)
    # The equations themselves: sum_l a_kl (p_k - p_l) = rhs_k, p_air = 0 (the tiny diagonal term aside).
    p = np.append(dense, 0.0)
    lhs = (np.bincount(ra, weights=a * (p[ra] - p[rb]), minlength=n_regions + 1)
           + np.bincount(rb, weights=a * (p[rb] - p[ra]), minlength=n_regions + 1))[:n_regions]
    np.testing.assert_allclose(lhs, rhs, rtol=1e-9, atol=1e-9)
    both = (ra < n_regions) & (rb < n_regions)
    diag = (np.bincount(ra, weights=a, minlength=n_regions + 1) + np.bincount(rb, weights=a, minlength=n_regions + 1))
    diag = diag[:n_regions] + 1e-12 * diag[:n_regions].max()
    off = sparse.coo_matrix((-a[both], (ra[both], rb[both])), shape=(n_regions, n_regions))
    reference = np.atleast_1d(spsolve((off + off.T + sparse.diags(diag)).tocsc(), rhs))
    np.testing.assert_allclose(dense, reference, rtol=1e-10, atol=1e-12)
    monkeypatch.setattr(smoothing, "DENSE_SOLVE_MAX", 0)  # the sparse path for large coupled systems
    np.testing.assert_allclose(smoothing._volume_pressures(a, ra, rb, n_regions, rhs), reference, rtol=1e-12, atol=1e-14)


def _sphere_mesh(rng, n, centre, radius):
    """A closed triangulated sphere (the convex hull of n random points on it), faces facing out."""
    from scipy.spatial import ConvexHull

    p = rng.normal(size=(n, 3))
    p = centre + radius * p / np.linalg.norm(p, axis=1, keepdims=True)
    f = ConvexHull(p).simplices.astype(np.int64)
    a, b, c = p[f[:, 0]], p[f[:, 1]], p[f[:, 2]]
    out = np.einsum("ij,ij->i", np.cross(b - a, c - a), a - centre) > 0
    f[~out] = f[~out][:, [0, 2, 1]]
    return p, f


def _enclosed(x, faces, regions, n_regions):
    """Each region's volume by the divergence theorem from the origin (signed tetrahedra), in numpy."""
    a, b, c = x[faces[:, 0]], x[faces[:, 1]], x[faces[:, 2]]
    v = np.einsum("ij,ij->i", a, np.cross(b, c)) / 6.0
    return (np.bincount(regions[:, 0], weights=v, minlength=n_regions + 1)
            - np.bincount(regions[:, 1], weights=v, minlength=n_regions + 1))[:n_regions]


@pytest.mark.parametrize("patch", [True, False])
def test_volume_rounds_give_every_region_its_volume_also_when_only_the_rest_moves(patch, rng, monkeypatch):
    """A pool (a shell) holding a drop, and a far droplet that a capped step brings to its volume
    in several rounds: each region ends at its target; moving only the regions still off (their
    patch of the mesh, or the whole mesh with the others held) gives the same mesh to rounding."""
    meshes = [_sphere_mesh(rng, 3000, np.zeros(3), 1.0), _sphere_mesh(rng, 1500, np.zeros(3), 0.3),
              _sphere_mesh(rng, 60, np.array([3.0, 0.0, 0.0]), 0.05)]
    # (pool | air, drop | pool, droplet | air): normals out of the first region.
    sides = [(0, 3), (1, 0), (2, 3)]
    xs, fs, rs, off = [], [], [], 0
    for (p, f), s in zip(meshes, sides):
        xs.append(p)
        fs.append(f + off)
        rs.append(np.tile(s, (f.shape[0], 1)))
        off += p.shape[0]
    x0, faces, regions = np.concatenate(xs), np.concatenate(fs), np.concatenate(rs).astype(np.int64)
    target = _enclosed(x0, faces, regions, 3) * np.array([1.001, 1.02, 1.6])
    if not patch:
        monkeypatch.setattr(smoothing, "PATCH_FRACTION", 0.0)
    used, step = [], smoothing._Patch.step
    monkeypatch.setattr(smoothing._Patch, "step", lambda self, *a: used.append(1) or step(self, *a))
    x = smoothing._restore(x0.copy(), faces, regions, 3, target, 12, 0.004, None)
    assert bool(used) == patch
    np.testing.assert_allclose(_enclosed(x, faces, regions, 3), target, rtol=1e-4)
    if patch:
        monkeypatch.setattr(smoothing, "PATCH_FRACTION", 0.0)
        full = smoothing._restore(x0.copy(), faces, regions, 3, target, 12, 0.004, None)
        np.testing.assert_allclose(x, full, rtol=0, atol=1e-12)
