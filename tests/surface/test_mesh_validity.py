"""Valid meshes on splashing frames (issue 22, part 2), checked by MeshLab (tests/mesh_check.py).

Known answer: a closed 2-manifold that does not cross itself. The realistic frames of
resources/frames/ (spray, thin sheets; the third, ``dam_break_2phase_sheet``, the sheet
thrown up where the dam break's columns meet) are where the partition method's free
smoothing folds: its volume step shrinks every splash piece along its normals (their first
contour holds 1.85 to 2.24 times their particles' volume) and turns sheets thinner than the
move inside out. The default mesh follows the freely
smoothed one only through the samples' labels and keeps every vertex on its grid edge, so
it separates exactly the labels and cannot fold.

Measured at this commit (``pytest -s``; self-intersecting faces of the phase meshes by
MeshLab): ``partition`` 0 on every phase of the three frames, free vertices
(``keep_to_grid=False``) thousands (printed); the baselines 0.
"""

import numpy as np
import pytest

import realistic_frames as realistic
from mesh_check import is_valid, mesh_defects
from mpfluids.metrics.extraction import measure_extraction
from mpfluids.surface import mesh_volume


def extraction(name, method, **kw):
    fr, mass = realistic.frame(name)
    return fr, mass, realistic.extraction(name, method, tuple(sorted(kw.items())))


@pytest.mark.slow
@pytest.mark.parametrize("name", realistic.ALL)
@pytest.mark.parametrize("method", ["symmetric", "anisotropic", "multiphase", "partition"])
def test_every_method_gives_valid_meshes_on_splashing_frames(name, method):
    _, _, res = extraction(name, method)
    for k, mesh in enumerate(res.meshes):
        d = mesh_defects(mesh)
        print(f"\n{name} {method} phase {k}: {d}")
        assert is_valid(d), (k, d)


@pytest.mark.slow
def test_partition_is_gap_free_on_the_sheet():
    """(The other two frames: tests/surface/test_surface_realistic.py.)"""
    fr, mass, res = extraction(realistic.SHEET, "partition")
    s = measure_extraction(fr, res.inside, res.grid, res.meshes, method="partition", mass=mass)["surface"]
    assert s["gap_thickness_d"] + s["overlap_thickness_d"] <= 0.005, s


@pytest.mark.slow
@pytest.mark.parametrize("name", realistic.ALL)
def test_partition_keeps_each_phase_volume(name):
    fr, mass, res = extraction(name, "partition")
    d = fr.particle_diameter
    counts = np.bincount(fr.phase, minlength=fr.n_phases)
    for k, mesh in enumerate(res.meshes):
        print(f"\n{name} partition phase {k}: volume {mesh_volume(mesh) / (counts[k] * d ** 3) - 1:+.4f}")
        assert mesh_volume(mesh) == pytest.approx(counts[k] * d ** 3, rel=0.05), k


@pytest.mark.slow
def test_free_vertices_fold_where_the_default_does_not():
    """The cause, shown: the same frame with the vertices left where the free smoothing put
    them crosses itself (the default's meshes do not, above)."""
    _, _, res = extraction("dam_break_2phase", "partition", keep_to_grid=False)
    folded = [mesh_defects(m)["self_intersecting_faces"] for m in res.meshes]
    print(f"\ndam_break_2phase partition with free vertices: self-intersecting faces {folded}")
    assert min(folded) > 100, folded


def test_the_checker_finds_a_fold_and_an_open_edge():
    """The checker against known answers: a closed tetrahedron is valid; one face removed opens
    three edges; a second tetrahedron pushed through the first intersects it."""
    from mpfluids.surface import Mesh

    v = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], dtype=float)
    f = np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]])
    assert is_valid(mesh_defects(Mesh(v, f)))
    assert mesh_defects(Mesh(v, f[:3]))["open_edges"] == 3
    two = Mesh(np.concatenate([v, v + 0.25]), np.concatenate([f, f + 4]))
    assert mesh_defects(two)["self_intersecting_faces"] > 0
