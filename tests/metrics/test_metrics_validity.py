"""Mesh validity counts against known answers and against MeshLab's checker (tests/mesh_check.py)."""

import numpy as np
import pytest

from mesh_check import mesh_defects
from mpfluids.metrics.validity import mesh_validity, self_intersecting_faces
from mpfluids.surface import Mesh, extract_surfaces

TET_V = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], dtype=float)
TET_F = np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]])


def test_a_closed_tetrahedron_is_valid():
    assert mesh_validity(Mesh(TET_V, TET_F)) == dict(faces=4, self_intersecting_faces=0, open_edges=0,
                                                    non_manifold_edges=0, degenerate_faces=0)


def test_a_missing_face_opens_three_edges_and_a_fin_is_non_manifold():
    assert mesh_validity(Mesh(TET_V, TET_F[:3]))["open_edges"] == 3
    fin = Mesh(np.vstack([TET_V, [[0.5, -1.0, 0.0]]]), np.vstack([TET_F, [[0, 1, 4]]]))
    assert mesh_validity(fin)["non_manifold_edges"] == 1


def test_interpenetrating_tetrahedra_cross_and_apart_they_do_not():
    for shift, crossing in ((0.25, True), (1.5, False)):
        two = Mesh(np.vstack([TET_V, TET_V + shift]), np.vstack([TET_F, TET_F + 4]))
        hit = self_intersecting_faces(two.vertices, two.faces)
        assert hit.any() == crossing
        assert mesh_defects(two)["self_intersecting_faces"] > 0 if crossing else True


def test_two_triangles_crossing_like_an_x_and_touching_ones():
    # Two triangles through each other at right angles, and one lying a hair above the other's plane.
    v = np.array([[0, -1, 0], [0, 1, 0], [0, 0, 2], [-1, 0, 1], [1, 0, 1], [0, 0.2, -1]], dtype=float)
    assert self_intersecting_faces(v, np.array([[0, 1, 2], [3, 4, 5]])).all()
    w = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1e-3], [1, 0, 1e-3], [0, 1, 1e-3]], dtype=float)
    assert not self_intersecting_faces(w, np.array([[0, 1, 2], [3, 4, 5]])).any()
    # Two faces meeting at one point through two vertices at that position (marching cubes
    # writes such a pair where a sample lies exactly on the level): touching, not crossing.
    t = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 0], [-1, 0, 0.5], [0, -1, -0.5]], dtype=float)
    assert not self_intersecting_faces(t, np.array([[0, 1, 2], [3, 4, 5]])).any()


@pytest.mark.slow
@pytest.mark.parametrize("keep_to_grid", [False, True])
def test_counts_agree_with_meshlab_on_a_splashing_frame(keep_to_grid):
    """Zero where MeshLab finds none; otherwise 80-100% of MeshLab's count (MeshLab also tests
    faces that share a vertex, which this count leaves out)."""
    import realistic_frames as realistic

    fr, _ = realistic.frame("dam_break_2phase")
    res = extract_surfaces(fr.positions, fr.phase, fr.rest_density, method="partition",
                           particle_diameter=fr.particle_diameter, support_radius=fr.support_radius,
                           keep_to_grid=keep_to_grid)
    for mesh in res.meshes:
        ours, theirs = mesh_validity(mesh), mesh_defects(mesh)
        assert ours["open_edges"] == theirs["open_edges"] and ours["non_manifold_edges"] == theirs["non_manifold_edges"]
        if theirs["self_intersecting_faces"] == 0:
            assert ours["self_intersecting_faces"] == 0
        else:
            assert 0.8 * theirs["self_intersecting_faces"] <= ours["self_intersecting_faces"] \
                <= theirs["self_intersecting_faces"], (ours, theirs)
