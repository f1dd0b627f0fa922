"""The ``partition`` method on jittered lattices of known geometry (issue 11, part 1).

Known answers: the interface and free-surface geometry each case is built from (flat,
tilted, wavy, droplet, three layers), each phase's particle volume n_k d^3, a lone
particle's volume d^3. Gap and overlap use the project's metric
(:func:`mpfluids.metrics.defects.interface_defects`, "inside the fluid" = the symmetric
reconstruction of all particles, gap counted farther than h from its surface); the normal
error compares mesh normals with the analytic interface normal, against ``symmetric``'s.
"""

import numpy as np
import pytest

import surface_cases as sc
from mpfluids.metrics.defects import fluid_inside, interface_defects
from surface_heights import surface_heights
from mpfluids.surface import extract_surfaces, is_watertight, mesh_volume
from mpfluids.surface.methods.partition import partition_surfaces

D, H = sc.D, sc.H
def normal_error(case, mesh) -> float:
    """Area-weighted RMS angle [deg] between phase 0's triangle normals and the true interface
    normal, over the triangles within d of the interface and away from the walls and free surface."""
    v, f = mesh.vertices, mesh.faces
    a, b, c = v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]
    cr = np.cross(b - a, c - a)
    area = 0.5 * np.linalg.norm(cr, axis=1)
    ok = area > 0
    cen = (a + b + c)[ok] / 3.0
    nrm = cr[ok] / (2 * area[ok])[:, None]
    off, truth = sc.true_interface(case, cen)
    sel = np.abs(off) < case.d
    if case.name != "droplet":
        w = 2 * case.h + case.d
        sel &= np.all((cen[:, :2] > w) & (cen[:, :2] < case.size[:2] - w), axis=1)
    ang = np.arccos(np.clip(np.einsum("ij,ij->i", nrm[sel], truth[sel]), -1.0, 1.0))
    return float(np.degrees(np.sqrt(np.average(ang**2, weights=area[ok][sel]))))


def defects(case, res):
    """Gap and overlap thickness [d] by the project's metric, top free-surface offset [d]."""
    fluid = fluid_inside(case.positions, res.grid, particle_diameter=case.d, support_radius=case.h)
    margin = case.h
    w = 2 * case.h + case.d
    if case.name in ("tilted", "wavy"):
        core = case.interface_area * (1 - 2 * margin / case.size[0]) * (1 - 2 * margin / case.size[1])
    else:
        core = case.core_interface_area(margin)
    d = interface_defects(res.inside, fluid, res.grid, free_surface_margin=margin)
    z = surface_heights(res.inside[case.top_phase], res.grid, xy_min=(w, w),
                        xy_max=(case.size[0] - w, case.size[1] - w))
    return dict(gap=d.gap_volume / core / case.d, overlap=d.overlap_volume / core / case.d,
                free_surface=(np.nanmean(z) - case.top) / case.d)


def partition(case, **kw):
    """The extraction through the library's entry point, as the CLI and the pipeline run it."""
    return extract_surfaces(case.positions, case.phase, case.rest_density, method="partition",
                            particle_diameter=case.d, support_radius=case.h, **kw)


CASES = {"flat": sc.flat_interface, "tilted": sc.tilted, "wavy": sc.wavy, "droplet": sc.droplet,
         "three_layer": sc.three_layer}


@pytest.fixture(scope="module")
def results():
    out = {}
    for name, make in CASES.items():
        case = make()
        out[name] = (case, partition(case))
    return out


def _vertex_set(mesh):
    return {tuple(p) for p in mesh.vertices}


@pytest.mark.slow
@pytest.mark.parametrize("name", list(CASES))
def test_no_gap_no_overlap_and_free_surface_where_the_particles_end(results, name):
    case, res = results[name]
    m = defects(case, res)
    assert m["gap"] + m["overlap"] <= 0.005, m
    if name in ("flat", "three_layer", "tilted", "wavy"):
        # The top layer is a flat lattice plane: outermost centres + d/2.
        assert abs(m["free_surface"]) <= 0.1, m


@pytest.mark.slow
@pytest.mark.parametrize("name", list(CASES))
def test_closed_outward_meshes_keep_each_phase_volume(results, name):
    case, res = results[name]
    assert len(res.meshes) == case.n_phases
    for k, mesh in enumerate(res.meshes):
        assert is_watertight(mesh), k
        assert mesh_volume(mesh) == pytest.approx(case.particle_volume(k), rel=0.03), k


@pytest.mark.slow
@pytest.mark.parametrize("name", ["flat", "droplet", "three_layer"])
def test_adjacent_phases_share_their_interface_vertices(results, name):
    """Phase a's triangles made only of phase b's vertex positions cover the whole a|b interface."""
    case, res = results[name]
    pairs = [(0, 1), (1, 2)] if name == "three_layer" else [(0, 1)]
    areas = [case.interface_area / len(pairs)] * len(pairs)
    for (a, b), area in zip(pairs, areas):
        ma, vb = res.meshes[a], _vertex_set(res.meshes[b])
        on_b = np.array([tuple(p) in vb for p in ma.vertices])
        f = ma.faces[on_b[ma.faces].all(axis=1)]
        v = ma.vertices
        shared = 0.5 * np.linalg.norm(np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]]), axis=1).sum()
        assert shared == pytest.approx(area, rel=0.1), (a, b)
    if name == "three_layer":
        # Phases 0 and 2 never touch (the middle layer is 3 d thick); at the sides the
        # triple lines 0|1|air and 1|2|air are vertices of both phases' meshes and of the free surface.
        assert not (_vertex_set(res.meshes[0]) & _vertex_set(res.meshes[2]))


def _distance_from_truth(case, mesh) -> float:
    """RMS offset [d] of the vertices from the case's true interface, within d of it and away from the walls."""
    v = mesh.vertices
    off, _ = sc.true_interface(case, v)
    w = 2 * case.h + case.d
    sel = (np.abs(off) < case.d) & np.all((v[:, :2] > w) & (v[:, :2] < case.size[:2] - w), axis=1)
    return float(np.sqrt(np.mean(off[sel] ** 2)) / case.d)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["droplet", "wavy"])
def test_normals_closer_to_the_truth_than_the_kernel_methods(results, name):
    """Issue 22: at most anisotropic's normal error and 30% below symmetric's; on the wave the
    vertices no farther from the true surface than the method's meshes before that issue
    (free vertices, 12 Laplacian steps): smoothing that flattened the wave would be closer in
    angle on average but farther in place."""
    case, res = results[name]
    other = {m: extract_surfaces(case.positions, case.phase, case.rest_density, method=m,
                                 particle_diameter=case.d, support_radius=case.h).meshes[0]
             for m in ("symmetric", "anisotropic")}
    e_part = normal_error(case, res.meshes[0])
    e = {m: normal_error(case, mesh) for m, mesh in other.items()}
    print(f"\n{name}: normal error partition {e_part:.2f} deg, symmetric {e['symmetric']:.2f}, "
          f"anisotropic {e['anisotropic']:.2f}")
    assert e_part <= 0.7 * e["symmetric"], (e_part, e)
    assert e_part <= e["anisotropic"], (e_part, e)
    if name == "wavy":
        free = partition(case, keep_to_grid=False, smoothing_iterations=12).meshes[0]
        r_part, r_free = _distance_from_truth(case, res.meshes[0]), _distance_from_truth(case, free)
        print(f"wavy: RMS distance from the true surface {r_part:.4f} d (before: {r_free:.4f} d)")
        assert r_part <= r_free, (r_part, r_free)


def test_lone_particle_encloses_about_its_volume():
    res = partition_surfaces(np.array([[0.3, 0.2, 0.1]]), np.zeros(1, dtype=np.int32), [1000.0],
                             particle_diameter=D, support_radius=H)
    assert is_watertight(res.meshes[0])
    assert 0.5 * D**3 <= mesh_volume(res.meshes[0]) <= 2.0 * D**3


def test_fields_are_positive_exactly_where_the_meshes_are():
    """psi_k > 0 inside phase k's mesh only: a point deep in each layer is claimed by its phase alone."""
    case = sc.flat_interface((10, 10, 12))
    res = partition(case)
    g = res.grid
    for k, z in ((0, 3 * D), (1, 9 * D)):
        idx = tuple(int(round((p - o) / g.spacing)) for p, o in zip((0.5, 0.5, z), g.origin))
        vals = res.inside[(slice(None),) + idx]
        assert vals[k] > 0 and np.all(np.delete(vals, k) < 0)
    above = tuple(int(round((p - o) / g.spacing)) for p, o in zip((0.5, 0.5, 12 * D + 2 * D), g.origin))
    assert np.all(res.inside[(slice(None),) + above] < 0)


def test_fields_cross_zero_at_the_mesh_vertices():
    """The returned psi describes the mesh, not the last contour: along every axis-aligned grid
    edge that a vertex of the mesh lies on, psi's two samples have opposite signs, and the
    linear interpolation between them changes sign at the vertex (exactly where each sample's
    nearest vertex is this one: most edges; within a fraction of a cell where a sample's
    other edges hold a nearer vertex)."""
    case = sc.three_layer(10, (4, 3, 4))
    res = partition(case)
    g = res.grid
    inside = res.inside
    for k, mesh in enumerate(res.meshes):
        u = (mesh.vertices - g.origin) / g.spacing
        errors = []
        for axis in range(3):
            other = [a for a in range(3) if a != axis]
            on = np.all(np.abs(u[:, other] - np.rint(u[:, other])) < 1e-9, axis=1)
            on &= np.abs(u[:, axis] - np.rint(u[:, axis])) > 1e-6
            lo = np.floor(u[on]).astype(int)
            lo[:, other] = np.rint(u[on][:, other]).astype(int)
            hi = lo.copy()
            hi[:, axis] += 1
            a = inside[k][tuple(lo.T)].astype(np.float64)
            b = inside[k][tuple(hi.T)].astype(np.float64)
            assert np.all(a * b < 0), "a vertex on an edge whose samples psi does not separate"
            errors.append(np.abs(a / (a - b) - (u[on, axis] - lo[:, axis])))
        err = np.concatenate(errors)
        assert err.size > 0.2 * u.shape[0]
        assert np.median(err) < 1e-4 and np.quantile(err, 0.9) < 0.15, np.quantile(err, [0.5, 0.9, 1.0])


def test_deterministic():
    case = sc.three_layer(8, (3, 2, 3))
    a, b = partition(case), partition(case)
    for ma, mb in zip(a.meshes, b.meshes):
        assert np.array_equal(ma.vertices, mb.vertices) and np.array_equal(ma.faces, mb.faces)
    assert np.array_equal(a.inside, b.inside)


def test_three_phase_triple_line_is_shared():
    """Three columns side by side meet along two lines; a fourth, air, on top: every vertex of the
    middle phase's mesh off the free surface is a vertex of a neighbour's mesh."""
    pos, idx = sc.lattice((12, 6, 6), D, 0.1, seed=7)
    phase = np.minimum(idx[:, 0] // 4, 2).astype(np.int32)
    res = partition_surfaces(pos, phase, [1.0, 2.0, 3.0], particle_diameter=D, support_radius=H)
    assert res.method == "partition" and len(res.fields) == 3
    for m in res.meshes:
        assert is_watertight(m) and mesh_volume(m) > 0
    v0, v1, v2 = (_vertex_set(m) for m in res.meshes)
    # Triple lines (phases 0, 1 and air; 1, 2 and air) exist and are vertices of both phases.
    assert len(v0 & v1) > 0 and len(v1 & v2) > 0
    # The interfaces at x = 4 d and 8 d: mesh 1's vertices there are all shared.
    v = res.meshes[1].vertices
    for x_if, other in ((4 * D, v0), (8 * D, v2)):
        near = v[np.abs(v[:, 0] - x_if) < 0.2 * D]
        inner = near[(near[:, 1] > 1.5 * D) & (near[:, 1] < 4.5 * D) & (near[:, 2] > 1.5 * D) & (near[:, 2] < 4.5 * D)]
        assert len(inner) > 0 and all(tuple(p) in other for p in inner)


def test_bad_input_names_the_argument():
    x = np.zeros((3, 3))
    with pytest.raises(ValueError, match="phase values"):
        partition_surfaces(x, np.array([0, 1, 2]), [1.0, 2.0], particle_diameter=D, support_radius=H)
    with pytest.raises(ValueError, match="iso"):
        partition_surfaces(x, np.zeros(3, dtype=int), [1.0], particle_diameter=D, support_radius=H, iso=1.5)
    with pytest.raises(ValueError, match="iterations"):
        partition_surfaces(x, np.zeros(3, dtype=int), [1.0], particle_diameter=D, support_radius=H,
                           smoothing_iterations=-1)


@pytest.mark.slow
def test_stored_half_cell_iso_is_the_calibration():
    """F is the symmetric field of all particles at the smoothed centres: its calibrated iso at cell
    d/2 is the stored one."""
    from mpfluids.surface.calibration import calibrate_iso
    from mpfluids.surface import ExtractParams
    from mpfluids.surface.methods.partition import ISO_HALF_CELL

    assert calibrate_iso("symmetric", cell_fraction=0.5, centre_smoothing=ExtractParams.centre_smoothing) == pytest.approx(
        ISO_HALF_CELL, abs=1e-5)


@pytest.mark.slow
def test_finer_cell_keeps_the_acceptance():
    """At the other methods' cell size d/4 (smoothing iterations scaled): still no gap, flat free
    surface at the target (the mesh's and the returned fields', which cross zero at its vertices),
    volumes kept."""
    case = sc.flat_interface()
    res = partition(case, cell_size=case.d / 4)
    assert res.params["smoothing_iterations"] == 40
    m = defects(case, res)
    assert m["gap"] + m["overlap"] <= 0.005 and abs(m["free_surface"]) <= 0.1, m
    v = res.meshes[case.top_phase].vertices
    w = 2 * case.h + case.d
    top = np.all((v[:, :2] > w) & (v[:, :2] < case.size[:2] - w), axis=1) & (v[:, 2] > case.top - 2 * case.d)
    assert abs(v[top, 2].mean() - case.top) <= 0.1 * case.d, (v[top, 2].mean() - case.top) / case.d
    for k, mesh in enumerate(res.meshes):
        assert is_watertight(mesh)
        assert mesh_volume(mesh) == pytest.approx(case.particle_volume(k), rel=0.03)


def test_four_phases_meet_along_a_line_closed_and_shared():
    """Four square columns meet along the vertical axis (tetrahedra with four labels there, five
    with the air at the top): every mesh stays closed and keeps its volume."""
    pos, idx = sc.lattice((8, 8, 5), D, 0.1, seed=8)
    phase = (2 * (idx[:, 0] >= 4) + (idx[:, 1] >= 4)).astype(np.int32)
    res = partition_surfaces(pos, phase, [1.0, 2.0, 3.0, 4.0], particle_diameter=D, support_radius=H)
    sets = [_vertex_set(m) for m in res.meshes]
    for k, m in enumerate(res.meshes):
        assert is_watertight(m), k
        assert mesh_volume(m) == pytest.approx(np.count_nonzero(phase == k) * D**3, rel=0.06), k
    # Diagonal phases (0 and 3) touch only near the axis (the jitter opens short segments of
    # a 0|3 interface there): they share vertices there only.
    common = np.array(sorted(sets[0] & sets[3]))
    assert len(common) > 0 and np.allclose(common[:, :2], 4 * D, atol=0.6 * D)


def test_phase_without_particles_has_an_empty_mesh():
    pos, _ = sc.lattice((6, 6, 6), D, 0.1, seed=9)
    res = partition_surfaces(pos, np.zeros(len(pos), dtype=np.int32), [1000.0, 500.0], particle_diameter=D,
                             support_radius=H)
    assert res.meshes[1].n_triangles == 0 and is_watertight(res.meshes[0])
    assert mesh_volume(res.meshes[0]) == pytest.approx(len(pos) * D**3, rel=0.06)


def _pieces(mesh):
    """Connected pieces of a mesh: (enclosed volume [m^3], vertices) of each."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    f, n = mesh.faces, mesh.vertices.shape[0]
    g = coo_matrix((np.ones(2 * len(f)), (np.r_[f[:, 0], f[:, 1]], np.r_[f[:, 1], f[:, 2]])), shape=(n, n))
    _, lab = connected_components(g, directed=False)
    v = mesh.vertices[f]
    tet = np.einsum("ij,ij->i", v[:, 0], np.cross(v[:, 1], v[:, 2])) / 6.0
    vol = np.bincount(lab[f[:, 0]], weights=tet)
    return [(vol[c], mesh.vertices[lab == c]) for c in range(vol.size)]


def test_each_piece_keeps_its_own_volume():
    """A pool with a layer of the second phase on top and a detached 2 x 2 x 2 droplet of the
    first phase above it: the droplet and the pool each enclose their own particles' volume
    (restored per piece: the smoothing shrinks the small droplet far more than the pool, and
    restoring per phase would hand the pool's volume to it)."""
    pos, idx = sc.lattice((10, 10, 6), D, 0.1, seed=12)
    phase = (idx[:, 2] >= 4).astype(np.int32)
    drop, _ = sc.lattice((2, 2, 2), D, 0.1, seed=13)
    drop += np.array([4.0, 4.0, 10.0]) * D
    x = np.concatenate([pos, drop])
    ph = np.concatenate([phase, np.zeros(len(drop), dtype=np.int32)])
    res = partition_surfaces(x, ph, [1000.0, 500.0], particle_diameter=D, support_radius=H)
    pieces = sorted(_pieces(res.meshes[0]), key=lambda p: p[0])
    assert len(pieces) == 2
    (v_drop, p_drop), (v_pool, _) = pieces
    assert p_drop[:, 2].min() > 9 * D  # the small piece is the droplet
    assert v_drop == pytest.approx(8 * D**3, rel=0.03)
    assert v_pool == pytest.approx(400 * D**3, rel=0.03)
    assert mesh_volume(res.meshes[1]) == pytest.approx(200 * D**3, rel=0.03)
