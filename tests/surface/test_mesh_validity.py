"""Valid meshes on splashing frames (issue 22, part 2), checked by MeshLab (tests/mesh_check.py).

Known answer: a closed 2-manifold that does not cross itself. The realistic frames of
resources/frames/ (spray, thin sheets) are where the partition method's free smoothing
folds: there its volume step shrinks every splash piece by 12-33% along its normals and
turns sheets thinner than that inside out. ``keep_to_grid`` keeps every vertex on its grid
edge, between the two samples whose labels it separates, so the contour's embedding is
kept through smoothing and volume rounds.

Measured at this commit (``pytest -s``; self-intersecting faces of phase meshes by MeshLab):
dam break 11,690 and 6,203 of 183,680 and 104,948 faces with free vertices (the default),
0 and 0 kept to the grid; cylinder 17,241, 21,482 and 5,432 free, 0, 0 and 0 kept to the
grid (phase volumes +0.9% and -1.4%; +4.5%, +4.2% and -3.7%); the baselines 0 on both
frames. Kept to the grid, a vertex cannot leave its cell, so lattice terraces one cell high
stay: normal error on the jittered-lattice droplet 12.1 deg (free vertices 6.7, symmetric
14.9, anisotropic 17.6), on the wavy interface 10.0 deg (free 9.5, symmetric 15.4): it is
not yet the default.
"""

import numpy as np
import pytest

import realistic_frames as realistic
from mesh_check import is_valid, mesh_defects
from mpfluids.metrics.extraction import measure_extraction
from mpfluids.surface import extract_surfaces, mesh_volume


def extraction(name, method, **kw):
    fr, mass = realistic.frame(name)
    return fr, mass, extract_surfaces(fr.positions, fr.phase, fr.rest_density, method=method,
                                      particle_diameter=fr.particle_diameter, support_radius=fr.support_radius,
                                      **kw)


@pytest.mark.slow
@pytest.mark.parametrize("name", realistic.NAMES)
@pytest.mark.parametrize("method", ["symmetric", "anisotropic", "multiphase"])
def test_baselines_give_valid_meshes_on_splashing_frames(name, method):
    _, _, res = extraction(name, method)
    for k, mesh in enumerate(res.meshes):
        d = mesh_defects(mesh)
        print(f"\n{name} {method} phase {k}: {d}")
        assert is_valid(d), (k, d)


@pytest.mark.slow
@pytest.mark.parametrize("name", realistic.NAMES)
def test_partition_kept_to_the_grid_is_valid_and_gap_free(name):
    fr, mass, res = extraction(name, "partition", keep_to_grid=True)
    for k, mesh in enumerate(res.meshes):
        defects = mesh_defects(mesh)
        print(f"\n{name} partition keep_to_grid phase {k}: {defects}")
        assert is_valid(defects), (k, defects)
    s = measure_extraction(fr, res.inside, res.grid, res.meshes, method="partition", mass=mass)["surface"]
    assert s["gap_thickness_d"] + s["overlap_thickness_d"] <= 0.005, s


@pytest.mark.slow
@pytest.mark.parametrize("name", realistic.NAMES)
def test_partition_kept_to_the_grid_keeps_each_phase_volume(name):
    fr, _, res = extraction(name, "partition", keep_to_grid=True)
    d = fr.particle_diameter
    counts = np.bincount(fr.phase, minlength=fr.n_phases)
    for k, mesh in enumerate(res.meshes):
        print(f"\n{name} partition keep_to_grid phase {k}: volume {mesh_volume(mesh) / (counts[k] * d ** 3) - 1:+.4f}")
        assert mesh_volume(mesh) == pytest.approx(counts[k] * d ** 3, rel=0.05), k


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
