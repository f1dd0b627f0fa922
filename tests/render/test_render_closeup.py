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


def test_the_clipped_patch_is_the_surface_inside_the_box():
    """Known answer: the flat interface of a two-layer lattice cut by a box 0.4 m square is a
    0.4 x 0.4 m patch (area 0.16 m^2 to 1%), every vertex in the box, and the mesh's own
    vertices that lie strictly inside the box are kept where they were."""
    case = sc.flat_interface((10, 10, 12))
    mesh = extract_surfaces(case.positions, case.phase, case.rest_density, method="symmetric",
                            particle_diameter=case.d, support_radius=case.h).meshes[0]
    heavy_top = case.positions[case.phase == 0, 2].max()
    lo = np.array([0.2, 0.2, heavy_top - case.d])
    hi = np.array([0.6, 0.6, heavy_top + 2 * case.d])
    part = clip_to_box(mesh, lo, hi)
    assert part.n_triangles > 0
    assert np.all(part.vertices >= lo - 1e-9) and np.all(part.vertices <= hi + 1e-9)
    t = part.vertices[part.faces]
    area = 0.5 * np.linalg.norm(np.cross(t[:, 1] - t[:, 0], t[:, 2] - t[:, 0]), axis=1).sum()
    assert abs(area - 0.16) <= 0.01 * 0.16, area
    inner = mesh.vertices[np.all((mesh.vertices > lo + 1e-6) & (mesh.vertices < hi - 1e-6), axis=1)]
    kept = {tuple(v) for v in part.vertices}
    assert inner.shape[0] > 0 and all(tuple(v) in kept for v in inner)
    assert clip_to_box(mesh, hi + 1.0, hi + 2.0).n_triangles == 0


def _colour_shares(image, colours):
    """Share of the fluid's pixels nearest in hue to each colour (a pixel's RGB normalised)."""
    px = image.reshape(-1, 3).astype(np.float64)
    norm = np.linalg.norm(px, axis=1)
    c = np.asarray(colours, dtype=np.float64)
    c = c / np.linalg.norm(c, axis=1)[:, None]
    cos = (px / np.maximum(norm, 1e-9)[:, None]) @ c.T
    fluid = cos.max(axis=1) > 0.97  # the grey floor and the white background are far from both
    nearest = np.argmax(cos[fluid], axis=1)
    return np.bincount(nearest, minlength=len(c)) / max(int(fluid.sum()), 1)


def test_an_interface_both_phases_share_shows_one_colour_through_a_cut():
    """Known answer: partition's two layers share their interface faces (one in each mesh,
    opposite orientations). A box that cuts the upper layer open shows, from above, the lower
    layer's top, in its colour alone. Drawn two-sided, the coincident faces fight in the depth
    test: most pixels take the upper layer's colour (its inner side), speckled with the lower's."""
    from mpfluids.render.scene import PanelRenderer, scene_view

    case = sc.flat_interface((12, 12, 10))
    meshes = extract_surfaces(case.positions, case.phase, case.rest_density, method="partition",
                              particle_diameter=case.d, support_radius=case.h).meshes
    z_if = case.positions[case.phase == 0, 2].max() + 0.5 * case.d
    lo = np.array([2 * case.d, 2 * case.d, z_if - 2 * case.d])
    hi = np.array([10 * case.d, 10 * case.d, z_if + 2 * case.d])  # below the upper layer's top
    shown = [clip_to_box(m, lo, hi) for m in meshes]
    colours = [(0.9, 0.1, 0.1), (0.1, 0.3, 0.9)]
    with PanelRenderer(scene_view(lower=lo, upper=hi, window_size=(200, 200)), colours) as renderer:
        culled = _colour_shares(renderer.render(shown, cull_back_faces=True), colours)
        two_sided = _colour_shares(renderer.render(shown), colours)
    assert culled[0] >= 0.99, culled
    assert two_sided[1] >= 0.5 and two_sided[0] > 0.001, two_sided  # what the culling removes
