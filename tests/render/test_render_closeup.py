"""Close-up patches against a known layout: a flat two-layer lattice (interface and top known)."""

import numpy as np

import surface_cases as sc
from mpfluids.render.closeup import CLOSEUP_HALF_WIDTH, clip_to_box, closeup_patches
from mpfluids.surface import extract_surfaces


def test_patches_sit_on_the_free_surface_and_on_the_interface():
    case = sc.flat_interface()
    patches = closeup_patches(case.positions, case.phase, case.rest_density, particle_diameter=case.d)
    free, interface = patches
    centre = lambda p: 0.5 * (p.lower + p.upper)
    # The top layer's centres lie d/2 below the top; a resting surface d/2 above them.
    assert abs(centre(free)[2] - case.top) <= 0.25 * case.d
    assert free.phases == (0, 1)
    heavy = int(np.argmax(case.rest_density))
    z_if = case.positions[case.phase == heavy, 2].max() + 0.5 * case.d
    assert abs(centre(interface)[2] - z_if) <= 0.5 * case.d
    assert interface.phases == (heavy,)
    assert np.allclose(free.upper - free.lower, 2 * CLOSEUP_HALF_WIDTH * case.d)


def test_clipped_faces_lie_in_the_box_and_keep_their_corners():
    case = sc.flat_interface((10, 10, 12))
    mesh = extract_surfaces(case.positions, case.phase, case.rest_density, method="symmetric",
                            particle_diameter=case.d, support_radius=case.h).meshes[0]
    lo, hi = np.array([0.2, 0.2, 0.0]), np.array([0.6, 0.6, 0.5])
    part = clip_to_box(mesh, lo, hi)
    c = part.vertices[part.faces].mean(axis=1)
    assert part.n_triangles > 0 and np.all((c >= lo) & (c <= hi))
    inside = np.all((mesh.vertices[mesh.faces].mean(axis=1) >= lo) & (mesh.vertices[mesh.faces].mean(axis=1) <= hi),
                    axis=1)
    assert part.n_triangles == int(inside.sum())
    assert np.array_equal(np.sort(part.vertices[part.faces].reshape(-1, 3), axis=0),
                          np.sort(mesh.vertices[mesh.faces[inside]].reshape(-1, 3), axis=0))
