"""The tests' exact confirmation of MeshLab's self-intersections (tests/mesh_check.py) on
triangles whose answer is known by construction."""

import numpy as np

from mesh_check import confirmed_crossings, faces_cross

T = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])


def test_crossing_and_disjoint_triangles():
    through = np.array([[0.2, 0.2, -1.0], [0.2, 0.2, 1.0], [0.3, 0.25, 1.0]])
    assert faces_cross(T, through)
    assert not faces_cross(T, through + [2.0, 0.0, 0.0])


def test_coplanar_triangles_a_hair_apart_do_not_cross_and_overlapping_ones_do():
    # The grid-kept meshes' case: two faces on one plane of the tetrahedra, 1e-3 apart.
    beside = np.array([[1.0 + 1e-3, 0.0, 0.0], [1e-3, 1.0, 0.0], [1.0 + 1e-3, 1.0, 0.0]])
    assert not faces_cross(T, beside)
    assert faces_cross(T, beside - [2e-3, 0.0, 0.0])
    assert not faces_cross(T, np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [1.0, 1.0, 0.0]]) + [1e-3, 1e-3, 0])
    assert faces_cross(T, np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [1.0, 1.0, 0.0]]) - [1e-3, 1e-3, 0])
    assert faces_cross(T, T * 0.5 + [0.1, 0.1, 0.0])  # one inside the other


def test_a_fold_through_a_shared_vertex_counts_and_a_plain_fan_does_not():
    v = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0.2, 0.2, -1], [0.3, 0.2, 1], [-1, -1, 0], [-1, 0, 0.5]], float)
    folded = np.array([[0, 1, 2], [0, 3, 4]])
    fan = np.array([[0, 1, 2], [0, 5, 6]])
    assert confirmed_crossings(v, folded, [0]) == 1
    assert confirmed_crossings(v, fan, [0]) == 0
