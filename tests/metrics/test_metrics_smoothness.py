"""Smoothness metrics against known geometry (issue 11, part 3).

Known answers: analytic planes and spheres (normal noise 0 on a plane, about h / (2R) rad
on a sphere of radius R; errors against the exact normals and distances ~0), the same
meshes with random vertex noise (the noise metric grows with it), and on the lattice
cases of known interface geometry (flat, wavy, droplet) the ranking of the four surface
methods by the error of their normals against the true interface normal: the
particle-scale normal noise, which needs no truth, must rank them the same way.
"""

import numpy as np
import pytest
import pyvista as pv

import surface_cases as sc
from mpfluids.metrics.smoothness import combined_rms, normal_noise, truth_errors, vertex_normals
from mpfluids.surface import METHODS, Mesh, extract_surfaces
from surface_cases import true_interface, wavy

R = 1.0


def sphere_mesh(radius=R, subdivisions=5):
    s = pv.Icosphere(radius=radius, nsub=subdivisions)
    return Mesh(np.asarray(s.points, dtype=np.float64), np.asarray(s.faces.reshape(-1, 4)[:, 1:], dtype=np.int64))


def plane_mesh(n=60, size=2.0):
    x = np.linspace(0, size, n)
    xx, yy = np.meshgrid(x, x, indexing="ij")
    v = np.column_stack([xx.ravel(), yy.ravel(), np.zeros(n * n)])
    i = np.arange(n - 1)
    a = (i[:, None] * n + i[None, :]).ravel()
    f = np.concatenate([np.column_stack([a, a + n, a + 1]), np.column_stack([a + 1, a + n, a + n + 1])])
    return Mesh(v, f)


def sphere_truth(p):
    r = np.linalg.norm(p, axis=1)
    return r - R, p / r[:, None]


def jiggle(mesh, sigma, seed=0):
    rng = np.random.default_rng(seed)
    return Mesh(mesh.vertices + rng.normal(0.0, sigma, mesh.vertices.shape), mesh.faces)


def test_plane_has_no_normal_noise_and_upward_normals():
    m = plane_mesh()
    noise, area = normal_noise(m, radius=0.2)
    assert noise == pytest.approx(0.0, abs=1e-6)
    assert area == pytest.approx(4.0, rel=1e-9)
    vn, _ = vertex_normals(m)
    assert np.allclose(vn, [0, 0, 1])


def test_a_sheet_thinner_than_the_radius_is_as_smooth_as_a_plane():
    """A flat slab 0.1 thick (a sheet of fluid) seen with radius 0.2: both faces are planes, so
    0 away from the rim; the other face lies inside every ball but is not the same sheet."""
    slab = pv.Box(bounds=(0.0, 2.0, 0.0, 2.0, 0.0, 0.1), level=40, quads=False).triangulate().clean()
    m = Mesh(np.asarray(slab.points, dtype=np.float64), np.asarray(slab.faces.reshape(-1, 4)[:, 1:], dtype=np.int64))
    inner = lambda p: np.all((p[:, :2] > 0.3) & (p[:, :2] < 1.7), axis=1)
    noise, area = normal_noise(m, radius=0.2, select=inner)
    assert area > 2 * 1.3**2
    assert noise == pytest.approx(0.0, abs=1e-6)


def test_sphere_noise_is_the_curvature_term_and_truth_errors_vanish():
    m = sphere_mesh()
    h = 0.1
    noise, _ = normal_noise(m, radius=h)
    # The mean normal over a cap of radius h deviates from the vertex normal by 0 at the cap's
    # centre; the RMS over the sphere is the residual of the cap's discretisation: well under
    # the angle the cap spans (h / R rad).
    assert noise < np.degrees(h / R) / 4
    e = truth_errors(m, sphere_truth)
    assert e["normal_rms_deg"] < 0.5
    assert e["distance_rms"] < 2e-3 * R  # chords of an icosphere of 20 480 triangles
    assert e["area"] == pytest.approx(4 * np.pi * R**2, rel=0.01)


def test_noise_and_truth_errors_grow_with_vertex_noise():
    m = sphere_mesh(subdivisions=4)
    h = 0.15
    sigmas = [0.0, 0.003, 0.01, 0.03]
    noise = [normal_noise(jiggle(m, s), radius=h)[0] for s in sigmas]
    err = [truth_errors(jiggle(m, s), sphere_truth) for s in sigmas]
    assert all(a < b for a, b in zip(noise, noise[1:])), noise
    assert all(a["normal_rms_deg"] < b["normal_rms_deg"] for a, b in zip(err, err[1:]))
    assert err[-1]["distance_rms"] == pytest.approx(0.03, rel=0.2)  # the radial part of an isotropic sigma


def test_sampled_noise_estimates_the_full_rms_and_slow_twin_agrees():
    m = jiggle(sphere_mesh(subdivisions=5), 0.004, seed=3)  # 10 242 vertices
    h = 0.12
    full, area = normal_noise(m, radius=h)
    # Slow twin: every vertex's angle to the area-weighted mean normal within h, by brute force.
    vn, va = vertex_normals(m)
    x = m.vertices
    ang = np.empty(len(x))
    for i in range(len(x)):
        near = np.sum((x - x[i]) ** 2, axis=1) <= h * h
        mean = (va[near, None] * vn[near]).sum(axis=0)
        ang[i] = np.arccos(np.clip(vn[i] @ mean / np.linalg.norm(mean), -1, 1))
    assert full == pytest.approx(np.degrees(np.sqrt(np.average(ang**2, weights=va))), rel=1e-9)
    # 2 000 of 10 242 vertices: the RMS to within a few 1/sqrt(2000) of itself, the same area.
    sampled, sampled_area = normal_noise(m, radius=h, samples=2000)
    assert sampled == pytest.approx(full, rel=0.05) and sampled != full
    assert sampled_area == pytest.approx(area, rel=1e-12)
    assert normal_noise(m, radius=h, samples=len(x)) == (full, area)
    with pytest.raises(ValueError, match="samples"):
        normal_noise(m, radius=h, samples=0)


def test_select_and_combined_rms():
    m = plane_mesh()
    n, a = normal_noise(m, radius=0.2, select=lambda p: p[:, 0] < 1.0)
    assert n == pytest.approx(0.0, abs=1e-6) and a == pytest.approx(2.0, rel=0.05)
    assert combined_rms([(3.0, 1.0), (4.0, 0.0), (float("nan"), 2.0)]) == pytest.approx(3.0)
    assert np.isnan(combined_rms([]))
    with pytest.raises(ValueError, match="radius"):
        normal_noise(m, radius=0.0)
    with pytest.raises(ValueError, match="select"):
        truth_errors(m, sphere_truth, select=np.ones(3, dtype=bool))


CASES = {"flat": sc.flat_interface, "wavy": wavy, "droplet": sc.droplet}


def interface_vertices(case):
    """Vertices of phase 0's mesh within d of the true interface, away from the walls and free surface."""
    def select(p):
        off, _ = true_interface(case, p)
        sel = np.abs(off) < case.d
        if case.name != "droplet":
            w = 2 * case.h + case.d
            sel &= np.all((p[:, :2] > w) & (p[:, :2] < case.size[:2] - w), axis=1)
        return sel
    return select


@pytest.fixture(scope="module")
def smoothness():
    out = {}
    for name, make in CASES.items():
        case = make()
        truth = lambda p, case=case: true_interface(case, p)  # noqa: E731
        for m in METHODS:
            res = extract_surfaces(case.positions, case.phase, case.rest_density, method=m,
                                   particle_diameter=case.d, support_radius=case.h)
            mesh = res.meshes[0]
            sel = interface_vertices(case)
            out[(name, m)] = dict(truth=truth_errors(mesh, truth, select=sel)["normal_rms_deg"],
                                  noise=normal_noise(mesh, radius=case.h, select=sel)[0])
    return out


#: Two methods are ranked by the truth when their normal errors differ by more than this factor;
#: closer errors (e.g. symmetric 15.0, multiphase 14.8, anisotropic 15.5 deg on the wavy case)
#: are ties the truth does not order.
DISTINCT = 1.2


@pytest.mark.slow
@pytest.mark.parametrize("name", list(CASES))
def test_particle_scale_noise_ranks_the_methods_as_the_truth_does(smoothness, name):
    """Criterion (can fail): for every pair of methods whose truth-based normal errors differ by
    more than DISTINCT x, the normal noise (no truth needed) orders the pair the same way; and
    at least two of the six pairs are ordered by the truth (the test is not vacuous)."""
    methods = list(METHODS)
    truth = {m: smoothness[(name, m)]["truth"] for m in methods}
    noise = {m: smoothness[(name, m)]["noise"] for m in methods}
    assert all(np.isfinite(v) for v in (*truth.values(), *noise.values())), (truth, noise)
    judged = 0
    for i, a in enumerate(methods):
        for b in methods[i + 1:]:
            lo, hi = sorted((truth[a], truth[b]))
            if hi > DISTINCT * lo:
                judged += 1
                assert (truth[a] < truth[b]) == (noise[a] < noise[b]), (a, b, truth, noise)
    assert judged >= 2, (truth, noise)


def test_droplets_are_the_small_pieces_and_a_sphere_is_round():
    """Known answers: a sphere's sphericity 36 pi V^2 / A^3 is 1 (an icosphere a little less), a
    cube's pi / 6; a piece of 50 d^3 or more is not a droplet."""
    from mpfluids.metrics.smoothness import droplet_shapes

    d = 0.1
    small = sphere_mesh(radius=0.8 * d, subdivisions=4)
    cube = pv.Cube(center=(1.0, 0.0, 0.0), x_length=2 * d, y_length=2 * d, z_length=2 * d).triangulate()
    cube_m = Mesh(np.asarray(cube.points, float), np.asarray(cube.faces.reshape(-1, 4)[:, 1:], dtype=np.int64))
    big = sphere_mesh(radius=3.0 * d, subdivisions=4)
    big = Mesh(big.vertices + [3.0, 0.0, 0.0], big.faces)
    parts = [small, cube_m, big]
    offs = np.cumsum([0] + [m.vertices.shape[0] for m in parts])
    union = Mesh(np.concatenate([m.vertices for m in parts]),
                 np.concatenate([m.faces + o for m, o in zip(parts, offs)]))
    shapes = droplet_shapes(union, particle_diameter=d)
    assert sorted(np.round(shapes["sphericity"], 2)) == [pytest.approx(np.pi / 6, abs=0.01), pytest.approx(1.0, abs=0.01)]
    area = lambda m: 0.5 * np.linalg.norm(np.cross(m.vertices[m.faces[:, 1]] - m.vertices[m.faces[:, 0]],
                                                   m.vertices[m.faces[:, 2]] - m.vertices[m.faces[:, 0]]), axis=1).sum()
    assert shapes["droplet_area"] == pytest.approx(area(small) + area(cube_m), rel=1e-9)
    assert shapes["area"] == pytest.approx(area(union), rel=1e-9)


def test_several_selections_at_once_give_each_selection_alone():
    from mpfluids.metrics.smoothness import normal_noises

    m = jiggle(sphere_mesh(subdivisions=4), 0.01)
    upper = m.vertices[:, 2] > 0.3
    for samples in (None, 500):
        both = normal_noises(m, radius=0.2, selects=[None, upper], samples=samples)
        assert both == [normal_noise(m, radius=0.2, samples=samples),
                        normal_noise(m, radius=0.2, select=upper, samples=samples)]


def test_a_resting_pool_is_smooth_away_from_its_container_walls():
    # A pool at rest in a box: a cuboid whose faces lie d/2 inside the floor and the four walls,
    # its top the free surface. Every face is flat, so all the normal noise of the whole mesh
    # comes from its 90-degree edges; with the container given, the vertices within
    # WALL_BAND h of the walls are left out and what is left (the free surface's middle, whose
    # balls of radius h stop short of the edges) has none.
    from mpfluids.containers import Box
    from mpfluids.metrics.smoothness import WALL_BAND, phase_normal_noises

    h = 0.1
    edge = 0.4 * h  # the pool's faces d/2 = h/4 (here 0.4 h) inside the walls
    pool = pv.Box(bounds=(edge, 1 - edge, edge, 1 - edge, edge, 0.6), level=40, quads=False).clean()
    mesh = Mesh(np.asarray(pool.points, dtype=np.float64), np.asarray(pool.faces.reshape(-1, 4)[:, 1:], dtype=np.int64))
    container = Box(lower=np.zeros(3), upper=np.array([1.0, 1.0, 2.0]))
    (whole, _), (whole_bulk, _) = [x[0] for x in phase_normal_noises([mesh], particle_diameter=h / 2, support_radius=h)]
    (away, area), _ = [x[0] for x in phase_normal_noises([mesh], particle_diameter=h / 2, support_radius=h,
                                                         container=container)]
    assert whole > 10.0 and whole_bulk == pytest.approx(whole)  # the edges (one piece: bulk = whole)
    assert away == pytest.approx(0.0, abs=1e-6)
    inner = (1 - 2 * WALL_BAND * h) ** 2  # the top's middle is what counts
    assert area == pytest.approx(inner, rel=0.15)
