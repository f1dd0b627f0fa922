"""Partition's grid-kept mesh against known answers: re-labelling samples from a smoothed
surface, placing edge points on a surface's tangent planes, settling them on the margins.

A slab of phase 0 under air on a small grid whose fields are written by hand: the labels
the contouring reads are known at every sample, so is which samples a surface moved by a
known distance has passed, and where each grid edge meets a given plane.
"""

import numpy as np

from mpfluids.grid import Grid
from mpfluids.surface.methods.partition.multilabel import EDGE_MARGIN, grid_constraints, multilabel_triangles, weld
from mpfluids.surface.methods.partition.relabel import relabelled, sample_labels, sample_values, swept_samples
from mpfluids.surface.sparse import SparseField

ISO = 0.586
SHAPE = (10, 10, 12)
GRID = Grid(np.zeros(3), 0.05, SHAPE)
AIR = 2


def slab_fields(top: float = 5.4):
    """phi_0 = 1 below z = top samples (a linear ramp over one sample), 0 above; phi_1 = 0."""
    z = np.arange(SHAPE[2], dtype=np.float64)
    ramp = np.clip(ISO + (top - z) * (1.0 - ISO), 0.0, 1.0)
    phi0 = np.broadcast_to(ramp, SHAPE).copy()
    phi1 = np.zeros(SHAPE)
    return [SparseField.from_dense(phi0, GRID), SparseField.from_dense(phi1, GRID)]


def all_samples():
    return np.arange(np.prod(SHAPE), dtype=np.int64)


def test_sample_labels_read_as_the_contouring_does():
    phi = slab_fields(top=5.4)
    labels = sample_labels(sample_values(phi, all_samples())[0], ISO).reshape(SHAPE)
    assert np.all(labels[:, :, :6] == 0) and np.all(labels[:, :, 6:] == AIR)


def test_relabelled_samples_read_back_with_their_new_labels_and_no_others_change():
    phi = slab_fields()
    samples = np.ravel_multi_index(([2, 3, 4], [2, 3, 4], [5, 7, 3]), SHAPE).astype(np.int64)
    wanted = np.array([AIR, 0, 1])  # fluid -> air, air -> phase 0, phase 0 -> phase 1
    new, changed = relabelled(phi, ISO, samples, wanted)
    assert np.array_equal(changed, np.sort(samples))
    before = sample_labels(sample_values(phi, all_samples())[0], ISO)
    after = sample_labels(sample_values(new, all_samples())[0], ISO)
    assert np.array_equal(after[samples], wanted)
    rest = np.setdiff1d(all_samples(), samples)
    assert np.array_equal(after[rest], before[rest])
    # The inputs are untouched (the contour of the first round stays valid).
    assert np.array_equal(sample_labels(sample_values(phi, samples)[0], ISO), [0, AIR, 0])


def test_a_surface_moved_past_a_layer_of_samples_relabels_exactly_that_layer():
    """The slab's top lies between sample layers 5 and 6 (at 5.4). Lowered by 0.7 spacings, to
    4.7, it has passed layer 5 (and no other): those samples, and only those, turn to air,
    except where the grid's side walls cut the slab (edges there have other directions)."""
    phi = slab_fields(top=5.4)
    keys, coords, pairs = multilabel_triangles(phi, iso=ISO)
    vertices, faces, vertex_keys = weld(keys, coords, return_keys=True)
    top = vertices[:, 2] > 5.0 * GRID.spacing
    assert np.allclose(vertices[top, 2], 5.4 * GRID.spacing, atol=1e-6)
    moved = vertices.copy()
    moved[top, 2] -= 0.7 * GRID.spacing
    samples, labels = swept_samples(phi, ISO, vertex_keys, moved, GRID)
    ijk = np.stack(np.unravel_index(samples, SHAPE), axis=1)
    assert np.all(labels == AIR)
    assert np.all(ijk[:, 2] == 5)
    interior = np.all((ijk[:, :2] > 0) & (ijk[:, :2] < np.array(SHAPE[:2]) - 1), axis=1)
    assert interior.sum() == (SHAPE[0] - 2) * (SHAPE[1] - 2)


def test_a_surface_moved_within_its_cells_relabels_nothing():
    phi = slab_fields(top=5.4)
    keys, coords, _ = multilabel_triangles(phi, iso=ISO)
    vertices, _, vertex_keys = weld(keys, coords, return_keys=True)
    moved = vertices.copy()
    moved[vertices[:, 2] > 5.0 * GRID.spacing, 2] -= 0.3 * GRID.spacing  # 5.4 -> 5.1: still above layer 5
    samples, _ = swept_samples(phi, ISO, vertex_keys, moved, GRID)
    assert samples.size == 0


def _contour(phi):
    keys, coords, _ = multilabel_triangles(phi, iso=ISO)
    vertices, _, vertex_keys = weld(keys, coords, return_keys=True)
    return vertices, vertex_keys


def _edge_parameters(cons, x):
    on = cons.on_edge
    return np.einsum("ij,ij->i", x[on] - cons.start[on], cons.edge[on]) / np.einsum(
        "ij,ij->i", cons.edge[on], cons.edge[on])


def test_edge_points_go_where_their_edges_meet_a_tilted_plane():
    """Target: the plane through the slab's top tilted by 10 deg about y. Every edge point whose
    edge crosses that plane within the margins lands on it; the others stop at a margin;
    none leaves its edge."""
    phi = slab_fields(top=5.4)
    vertices, vertex_keys = _contour(phi)
    cons = grid_constraints(vertices, vertex_keys, GRID)
    centre = np.array([5.0, 5.0, 5.4]) * GRID.spacing
    normal = np.array([np.sin(np.radians(10.0)), 0.0, np.cos(np.radians(10.0))])
    target = vertices - np.outer((vertices - centre) @ normal, normal)  # each vertex's foot on the plane
    x = vertices.copy()
    cons.onto_surface(x, target, np.broadcast_to(normal, x.shape))
    t = _edge_parameters(cons, x)
    assert np.all((t >= EDGE_MARGIN - 1e-12) & (t <= 1 - EDGE_MARGIN + 1e-12))
    along = np.cross(x[cons.on_edge] - cons.start[cons.on_edge], cons.edge[cons.on_edge])
    assert np.allclose(along, 0.0, atol=1e-12)
    inside = (t > EDGE_MARGIN + 1e-9) & (t < 1 - EDGE_MARGIN - 1e-9)
    assert inside.mean() > 0.5
    assert np.allclose((x[cons.on_edge][inside] - centre) @ normal, 0.0, atol=1e-9)


def test_settle_puts_points_near_a_margin_exactly_on_it():
    phi = slab_fields(top=5.4)
    vertices, vertex_keys = _contour(phi)
    cons = grid_constraints(vertices, vertex_keys, GRID)
    on = np.flatnonzero(cons.on_edge)
    x = vertices.copy()
    near, mid = on[0], on[1]
    x[near] = cons.start[near] + (EDGE_MARGIN + 1e-5) * cons.edge[near]
    x[mid] = cons.start[mid] + 0.4 * cons.edge[mid]
    cons.settle(x)
    assert np.array_equal(x[near], cons.start[near] + EDGE_MARGIN * cons.edge[near])
    assert np.allclose(x[mid], cons.start[mid] + 0.4 * cons.edge[mid], atol=1e-15)


def test_every_edge_point_is_its_edges_crossing_in_every_triangle():
    """Three phases of random smooth fields over several blocks: each triangle corner on a grid
    edge lies at that edge's crossing as the module docstring defines it (the zero of
    phi_a - phi_b between phases a and b, of F - iso at the air), computed here in numpy from
    the samples, and every triangle holding the same point holds it bit for bit."""
    from mpfluids.surface.methods.partition.multilabel import KEY_STRIDE, edge_samples

    rng = np.random.default_rng(7)
    shape = (21, 19, 23)
    grid = Grid(np.array([0.1, -0.2, 0.3]), 0.05, shape)
    ijk = np.stack(np.meshgrid(*[np.arange(n) for n in shape], indexing="ij"), axis=-1).astype(np.float64)
    phi = []
    for _ in range(3):
        f = np.zeros(shape)
        for c, w in zip(rng.uniform(0, np.array(shape), (4, 3)), rng.uniform(0.3, 0.8, 4)):
            f += w * np.exp(-np.sum((ijk - c) ** 2, axis=-1) / 30.0)
        phi.append(SparseField.from_dense(np.clip(f, 0.0, 1.0).astype(np.float32), grid))
    iso = 0.3
    keys, coords, _ = multilabel_triangles(phi, iso=iso)
    assert keys.shape[0] > 1000
    keys, coords = keys.ravel(), coords.reshape(-1, 3)
    edge = keys % KEY_STRIDE < 7
    lo, hi = edge_samples(keys[edge], shape)
    (va, _), (vb, _) = sample_values(phi, lo), sample_values(phi, hi)
    la, lb = sample_labels(va, iso), sample_labels(vb, iso)
    assert np.all(la != lb)
    cols = np.arange(la.size)
    air = (la == 3) | (lb == 3)
    pa, pb = np.minimum(la, 2), np.minimum(lb, 2)
    fa = np.where(air, va.sum(axis=0) - iso, va[pa, cols] - va[pb, cols])
    fb = np.where(air, vb.sum(axis=0) - iso, vb[pa, cols] - vb[pb, cols])
    t = np.where(fa == fb, 0.5, np.clip(fa / np.where(fa == fb, 1.0, fa - fb), 0.0, 1.0))
    a = np.stack(np.unravel_index(lo, shape), axis=1)
    b = np.stack(np.unravel_index(hi, shape), axis=1)
    want = grid.origin + (a + t[:, None] * (b - a)) * grid.spacing
    np.testing.assert_allclose(coords[edge], want, rtol=0, atol=1e-12)
    # One position per key: the first corner with each key against all the others.
    u, first, inv = np.unique(keys, return_index=True, return_inverse=True)
    assert np.array_equal(coords, coords[first][inv])
