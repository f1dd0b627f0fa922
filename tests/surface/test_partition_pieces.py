"""The union mesh's bookkeeping of ``partition`` (its shells and its per-phase meshes) against
slow, obviously correct twins: a breadth-first search over each phase's triangles, and a
selection of each phase's triangles by boolean masks."""

from collections import deque

import numpy as np
import pytest

from mpfluids.parallel import set_threads
from mpfluids.surface.methods.partition import phase_meshes
from mpfluids.surface.methods.partition.smoothing import phase_pieces


def random_union_mesh(n_vertices, n_triangles, n_phases, seed):
    """Triangles on random vertices (some unused), each separating two different labels
    (air = n_phases): many shells per phase, shells sharing vertices across phases."""
    rng = np.random.default_rng(seed)
    faces = np.stack([rng.choice(n_vertices - 5, 3, replace=False) for _ in range(n_triangles)])
    pairs = np.stack([rng.choice(n_phases + 1, 2, replace=False) for _ in range(n_triangles)])
    return faces.astype(np.int64), pairs.astype(np.int64)


def naive_pieces(faces, pairs, n_vertices, n_phases):
    """Shells by breadth-first search: per phase, the vertices its triangles join, numbered
    by phase and then by their lowest vertex; each triangle side the shell of its first vertex."""
    vertex_piece = np.full((n_phases, n_vertices), -1, dtype=np.int64)
    piece_phase = []
    for k in range(n_phases):
        mine = [t for t in range(len(faces)) if k in pairs[t]]
        links = {v: set() for t in mine for v in faces[t]}
        for t in mine:
            a, b, c = faces[t]
            links[a] |= {b, c}
            links[b] |= {a, c}
            links[c] |= {a, b}
        for v in sorted(links):  # lowest unvisited vertex first: shells in order of their lowest vertex
            if vertex_piece[k, v] >= 0:
                continue
            vertex_piece[k, v] = len(piece_phase)
            queue = deque([v])
            while queue:
                u = queue.popleft()
                for w in links[u]:
                    if vertex_piece[k, w] < 0:
                        vertex_piece[k, w] = len(piece_phase)
                        queue.append(w)
            piece_phase.append(k)
    n_pieces = len(piece_phase)
    regions = np.full(pairs.shape, n_pieces, dtype=np.int64)
    for t in range(len(faces)):
        for c in range(2):
            if pairs[t, c] < n_phases:
                regions[t, c] = vertex_piece[pairs[t, c], faces[t, 0]]
    return regions, np.array(piece_phase, dtype=np.int64), vertex_piece


def naive_phase_meshes(vertices, faces, pairs, n_phases):
    """Each phase's triangles by a boolean mask, flipped where the phase is on their back,
    numbered by the vertices they use."""
    out = []
    for k in range(n_phases):
        sel = (pairs[:, 0] == k) | (pairs[:, 1] == k)
        f = faces[sel].copy()
        flip = pairs[sel, 1] == k
        f[flip] = f[flip][:, [0, 2, 1]]
        used = np.unique(f)
        new = np.full(len(vertices), -1)
        new[used] = np.arange(used.size)
        out.append((vertices[used], new[f]))
    return out


@pytest.mark.parametrize("threads", [1, 2])
@pytest.mark.parametrize("n_phases,seed", [(1, 0), (2, 1), (3, 2), (4, 3)])
def test_phase_pieces_are_the_connected_shells_of_every_phase(n_phases, seed, threads):
    faces, pairs = random_union_mesh(400, 150, n_phases, seed)
    before = set_threads(None)
    try:
        set_threads(threads)
        regions, piece_phase, vertex_piece = phase_pieces(faces, pairs, 400, n_phases)
    finally:
        set_threads(before)
    want_regions, want_phase, want_vertex = naive_pieces(faces, pairs, 400, n_phases)
    assert piece_phase.shape[0] > 3 * n_phases  # many shells: the case tests the numbering
    np.testing.assert_array_equal(piece_phase, want_phase)
    np.testing.assert_array_equal(vertex_piece, want_vertex)
    np.testing.assert_array_equal(regions, want_regions)


@pytest.mark.parametrize("n_phases,seed", [(1, 4), (3, 5)])
def test_phase_meshes_select_flip_and_number_each_phases_triangles(n_phases, seed):
    faces, pairs = random_union_mesh(300, 200, n_phases, seed)
    vertices = np.random.default_rng(seed).random((300, 3))
    got = phase_meshes(vertices, faces, pairs, n_phases)
    for mesh, (v, f) in zip(got, naive_phase_meshes(vertices, faces, pairs, n_phases), strict=True):
        np.testing.assert_array_equal(mesh.vertices, v)
        np.testing.assert_array_equal(mesh.faces, f)


def test_a_phase_without_triangles_gets_an_empty_mesh():
    faces = np.array([[0, 1, 2], [1, 2, 3]])
    pairs = np.array([[0, 2], [2, 0]])  # phase 1 borders nothing
    meshes = phase_meshes(np.eye(4, 3), faces, pairs, 2)
    assert meshes[1].faces.shape == (0, 3) and meshes[1].vertices.shape == (0, 3)
    np.testing.assert_array_equal(meshes[0].faces, [[0, 1, 2], [1, 3, 2]])


def test_region_volumes_of_some_regions_have_the_bits_of_all():
    """``only``: the wanted regions' volumes from their triangles alone, bit for bit those of
    the call over every triangle (same reference point, same order); the others 0."""
    from mpfluids.surface.methods.partition.smoothing import region_volumes

    faces, pairs = random_union_mesh(400, 300, 3, 6)
    vertices = np.random.default_rng(6).random((400, 3))
    regions, piece_phase, _ = phase_pieces(faces, pairs, 400, 3)
    n = piece_phase.shape[0]
    every = region_volumes(vertices, faces, regions, n)
    only = np.zeros(n, dtype=bool)
    only[::3] = True
    some = region_volumes(vertices, faces, regions, n, only=only)
    assert np.array_equal(some[only], every[only])
    assert (some[~only] == 0).all() and (every[~only] != 0).any()


@pytest.mark.parametrize("n_regions,n_triangles", [(5, 300), (600, 2000)])  # the count's path, the bit map's
def test_region_pairs_are_np_uniques_pairs(n_regions, n_triangles):
    """The pairs of regions that triangles separate (air = n_regions left out), as np.unique of
    their keys gives them: sorted pairs and each triangle's pair."""
    from mpfluids.surface.methods.partition.smoothing import _region_pairs

    rng = np.random.default_rng(7)
    ra = rng.integers(0, n_regions + 1, n_triangles)
    rb = rng.integers(0, n_regions + 1, n_triangles)
    tri_pair, first, second = _region_pairs(ra, rb, n_regions)
    both = (ra < n_regions) & (rb < n_regions)
    keys, inverse = np.unique(ra[both] * (n_regions + 1) + rb[both], return_inverse=True)
    np.testing.assert_array_equal(first, keys // (n_regions + 1))
    np.testing.assert_array_equal(second, keys % (n_regions + 1))
    np.testing.assert_array_equal(tri_pair[both], inverse)
    assert (tri_pair[~both] == -1).all()


@pytest.mark.parametrize("n_regions,n_triangles", [(5, 300), (600, 20000)])  # one chunk, several
def test_grounded_regions_and_pairs_are_those_of_the_regions_made_air(n_regions, n_triangles):
    """The volume rounds that hold some regions (made air) take the pairs of the others from
    the pairs of all: the same as np.unique of the grounded regions' keys gives."""
    from mpfluids.surface.methods.partition.smoothing import _grounded, _region_pairs

    rng = np.random.default_rng(8)
    regions = rng.integers(0, n_regions + 2, (n_triangles, 2))  # (two values of air)
    active = rng.random(n_regions) < 0.6
    g_naive = np.where(np.append(active, False)[np.minimum(regions, n_regions)], regions, n_regions)
    both = (g_naive[:, 0] < n_regions) & (g_naive[:, 1] < n_regions)
    keys, inverse = np.unique(g_naive[both, 0] * (n_regions + 1) + g_naive[both, 1], return_inverse=True)
    g, (tri_pair, first, second) = _grounded(regions, n_regions, active,
                                             _region_pairs(regions[:, 0], regions[:, 1], n_regions))
    np.testing.assert_array_equal(g, g_naive)
    np.testing.assert_array_equal(first, keys // (n_regions + 1))
    np.testing.assert_array_equal(second, keys % (n_regions + 1))
    np.testing.assert_array_equal(tri_pair[both], inverse)
    assert (tri_pair[~both] == -1).all() and 0 < both.sum() < n_triangles


@pytest.mark.parametrize("threads", [1, 2])
def test_pieces_of_shells_are_the_numpy_lookups(threads):
    """The shells' pieces on each side of every triangle and at every vertex, as numpy's
    fancy indexing and ``np.where`` give them (-1: a vertex bounding no shell of that phase)."""
    from mpfluids.surface.methods.partition import _pieces_of_shells

    rng = np.random.default_rng(7)
    n_shells, n_tri, n_vert = 40, 30000, 20000  # (more vertices than triangles, and fewer: both orders)
    lookup = rng.permutation(n_shells + 1).astype(np.int64)
    for n_t, n_v in [(n_tri, n_vert), (n_vert, n_tri), (0, 5)]:
        shells = rng.integers(0, n_shells + 1, (n_t, 2))
        vertex_shell = rng.integers(-1, n_shells, (3, n_v))
        before = set_threads(None)
        try:
            set_threads(threads)
            regions, vertex_piece = _pieces_of_shells(lookup, shells, vertex_shell)
        finally:
            set_threads(before)
        assert np.array_equal(regions, lookup[shells])
        assert np.array_equal(vertex_piece, np.where(vertex_shell >= 0, lookup[np.maximum(vertex_shell, 0)], -1))
