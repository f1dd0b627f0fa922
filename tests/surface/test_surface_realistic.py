"""Every surface method on realistic frames of this project's own scenes (issue 11, part 4).

resources/frames/: the two-phase dam break at t = 1.5 s (4928 particles) and the
three-phase cylinder at t = 1.0 s (4104 particles), written by ``mpfluids simulate``
(resources/frames/make_frames.py), with splash: 19% and 29% of the particles have fewer
than 10 neighbours. "Inside the fluid" is the hull of all particles (the symmetric field of
all particles as one phase, :func:`mpfluids.metrics.defects.fluid_inside`); gap, overlap,
free surface and volume error are the report's measures
(:func:`mpfluids.metrics.extraction.measure_extraction`, thickness = volume / reference
interface area, gap counted deeper than h below the fluid's surface), the particle volume
of phase k is n_k m_k / rho0_k from the file's masses.

Known answers: the particles' volumes and the hull. ``partition`` is held to the issue's
acceptance; the baselines to what their construction implies (loose bounds that fail if a
method changes character), and their figures are printed for the report
(``pytest -s tests/surface/test_surface_realistic.py``).
"""

import functools

import numpy as np
import pytest
from scipy.ndimage import map_coordinates
from scipy.spatial import cKDTree

from mpfluids.metrics.extraction import measure_extraction
from mpfluids.surface import METHODS, is_watertight, march, mesh_volume
from realistic_frames import ALL, NAMES, container, extraction, frame


def mesh_free_surface_offset(meshes, fluid, grid, d):
    """Median signed distance [d] of the meshes' free-surface vertices from the hull's surface
    (negative: inside the hull).

    Free-surface vertices: those of one mesh only (``partition``'s interface vertices belong
    to two) within 1.5 d of the hull's mesh. Measured on the meshes, not on the fields: the
    ``partition`` meshes are smoothed and their pieces' volumes restored after contouring.
    """
    ref = march(fluid, grid).vertices
    pts = np.concatenate([m.vertices for m in meshes if m.n_triangles])
    uniq, count = np.unique(pts, axis=0, return_counts=True)
    pts = uniq[count == 1]
    dist, _ = cKDTree(ref).query(pts)
    near = dist < 1.5 * d
    inside = map_coordinates(fluid, ((pts[near] - grid.origin) / grid.spacing).T, order=1) > 0
    return float(np.median(np.where(inside, -dist[near], dist[near]))) / d


@functools.lru_cache(maxsize=None)
def measured(name, method):
    fr, mass = frame(name)
    res = extraction(name, method)
    m = measure_extraction(fr, res.inside, res.grid, res.meshes, method=method, mass=mass)
    s = m["surface"]
    out = dict(gap=s["gap_thickness_d"], overlap=s["overlap_thickness_d"],
               free_surface_fields=s["free_surface_median_d"],
               free_surface_mesh=mesh_free_surface_offset(res.meshes, m["fluid"], res.grid, fr.particle_diameter),
               volume_error=[p["volume_error"] for p in m["phases"]],
               watertight=[is_watertight(mesh) for mesh in res.meshes],
               volume=[mesh_volume(mesh) for mesh in res.meshes], seconds=res.timings["total"])
    print(f"\n{name} {method}: gap {out['gap']:.4f} d, overlap {out['overlap']:.4f} d, free surface "
          f"{out['free_surface_fields']:+.3f} d (fields) {out['free_surface_mesh']:+.3f} d (meshes), volume error "
          + ", ".join(f"{e:+.3f}" for e in out["volume_error"]) + f", watertight {out['watertight']}, "
          f"{out['seconds']:.1f} s")
    return out


@pytest.mark.slow
@pytest.mark.parametrize("name", NAMES)
def test_frames_have_splash_and_no_lost_particles(name):
    """The frames are what the tests claim: several phases, splash (many particles with few neighbours)."""
    fr, mass = frame(name)
    assert fr.n_phases == (2 if "2phase" in name else 3)
    counts = [len(a) for a in cKDTree(fr.positions).query_ball_point(fr.positions, 2 * fr.particle_diameter)]
    assert np.mean(np.asarray(counts) - 1 < 10) > 0.15
    assert np.allclose(mass / fr.rest_density, fr.particle_diameter**3, rtol=1e-3)


@pytest.mark.slow
@pytest.mark.parametrize("name", NAMES)
def test_partition_no_gap_no_overlap_and_every_phase_keeps_its_volume(name):
    m = measured(name, "partition")
    assert m["gap"] + m["overlap"] <= 0.005, m
    assert all(m["watertight"]), m
    # Outward: each closed mesh encloses a positive volume, within 5% of its particles'.
    assert all(v > 0 for v in m["volume"]), m
    assert np.all(np.abs(m["volume_error"]) <= 0.05), m


@pytest.mark.slow
@pytest.mark.parametrize("name", NAMES)
def test_symmetric_leaves_a_gap_and_does_not_overlap(name):
    """One field per phase from its own particles: each falls below iso before the other
    begins (a void at every interface), and two fields at iso cannot both hold."""
    m = measured(name, "symmetric")
    assert 0.005 < m["gap"] < 0.3 and m["overlap"] < 0.002, m
    assert all(m["watertight"]), m
    # Each phase's surface is the all-phase hull's where it touches air only.
    assert abs(m["free_surface_fields"]) < 0.1, m


@pytest.mark.slow
@pytest.mark.parametrize("name", NAMES)
def test_anisotropic_at_its_iso_overlaps(name):
    """Per-phase anisotropic kernels at the iso floor: the phases swell into each other and
    isolated particles become balls larger than their volume."""
    m = measured(name, "anisotropic")
    assert m["overlap"] > 0.3, m
    assert all(m["watertight"]), m
    assert max(m["volume_error"]) > 0.1, m


@pytest.mark.slow
@pytest.mark.parametrize("name", NAMES)
def test_multiphase_closes_the_interfaces(name):
    """The paper's all-phase kernels and signed colour field: neither void nor overlap worth
    a hundredth of a particle at the liquid-liquid interfaces (its claim 1)."""
    m = measured(name, "multiphase")
    assert m["gap"] + m["overlap"] < 0.01, m
    assert all(m["watertight"]), m


def test_every_method_is_covered():
    """A method added to the registry must get a test of its own here."""
    assert set(METHODS) == {"symmetric", "anisotropic", "multiphase", "partition"}


@pytest.mark.slow
def test_partition_bulk_noise_against_the_other_methods():
    """Issue 22's smoothness on the committed splashing frames, by the report's own measure
    (:func:`mpfluids.metrics.smoothness.phase_normal_noises`: bulk normal noise over the pieces
    of at least 50 d^3, away from the container's walls): partition at most every other method's
    on every frame. Measured at this commit (``pytest -s``): dam break 24.4 deg against anisotropic's
    46.7, its sheet 8.0 against 14.8, the cylinder (three phases mixed at the particle scale) 31.3
    against 50.9 (over every vertex, before the wall band: 29.2 / 42.1, 10.5 / 16.2, 44.7 / 46.3)."""
    from mpfluids.metrics.smoothness import combined_rms, phase_normal_noises

    for name in ALL:
        fr, _ = frame(name)
        bulk = {}
        for method in METHODS:
            res = extraction(name, method)
            _, b = phase_normal_noises(res.meshes, particle_diameter=fr.particle_diameter,
                                       support_radius=fr.support_radius, samples=100_000, container=container(name))
            bulk[method] = combined_rms(b)
        print(f"\n{name}: bulk normal noise [deg] " + ", ".join(f"{m} {v:.1f}" for m, v in bulk.items()))
        others = {m: v for m, v in bulk.items() if m != "partition"}
        assert bulk["partition"] <= min(others.values()), bulk


@pytest.mark.parametrize("name", ALL)
def test_partition_relabel_rounds_end_where_the_documented_rule_first_holds(name):
    """The rounds end after the first relabelling whose first-time changes are at most
    RELABEL_SETTLED of the union mesh's vertices and, besides, at most RELABEL_SHRINK of the
    round before's (the first round: no ratio) or the round before was below too
    (RELABEL_SETTLED_ROUNDS = 2); else when no sample changes, or at ``relabel_rounds``.
    The rule is evaluated here from the recorded counts, apart from the loop that applies it."""
    from mpfluids.surface import ExtractParams
    from mpfluids.surface.methods import partition as P

    assert P.RELABEL_SETTLED_ROUNDS == 2  # the rule below spells out two rounds in a row
    st = extraction(name, "partition").stats
    first, changed, n = st["relabelled_first_time"], st["relabelled"], st["relabel_vertices"]
    assert len(first) == len(changed) == len(n) >= 1
    below = [f <= P.RELABEL_SETTLED * v for f, v in zip(first, n)]
    settled = [below[r] and (r == 0 or first[r] <= P.RELABEL_SHRINK * first[r - 1] or below[r - 1])
               for r in range(len(first))]
    ends = [r for r in range(len(first)) if settled[r] or changed[r] == 0]
    expected = ends[0] + 1 if ends else ExtractParams.relabel_rounds
    assert len(first) == min(expected, ExtractParams.relabel_rounds), (first, n, changed)
