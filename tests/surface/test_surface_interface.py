"""Gap, overlap and free-surface position of the three methods on jittered lattices of known geometry.

"Inside the fluid" is the symmetric reconstruction of all particles as one phase. The gap
is counted farther than one support radius h from that fluid's surface, so that it
measures the liquid-liquid interfaces; the free-surface offset is measured on its own.
"""

import numpy as np
import pytest

import surface_cases as sc
from mpfluids.metrics.defects import fluid_inside, interface_area_from_meshes, interface_defects, phase_volumes
from surface_heights import surface_heights
from mpfluids.surface import extract_surfaces, is_watertight, mesh_volume
from mpfluids.surface.marching import march

pytestmark = pytest.mark.slow  # one shared fixture: nine extractions, ~6 s

METHODS = ["symmetric", "anisotropic", "multiphase"]
CASES = {"flat": sc.flat_interface, "droplet": sc.droplet, "three_layer": sc.three_layer}


def measure(case, method):
    res = extract_surfaces(case.positions, case.phase, case.rest_density, method=method,
                           particle_diameter=case.d, support_radius=case.h)
    fluid = fluid_inside(case.positions, res.grid, particle_diameter=case.d, support_radius=case.h)
    margin = case.h
    defects = interface_defects(res.inside, fluid, res.grid, free_surface_margin=margin)
    area = case.core_interface_area(margin)
    w = 2 * case.h + case.d
    z = surface_heights(res.inside[case.top_phase], res.grid, xy_min=(w, w),
                        xy_max=(case.size[0] - w, case.size[1] - w))
    return dict(res=res, fluid=fluid, gap=defects.gap_volume / area / case.d,
                overlap=defects.overlap_volume / area / case.d, free_surface=(np.nanmean(z) - case.top) / case.d)


@pytest.fixture(scope="module")
def results():
    out = {}
    for name, make in CASES.items():
        case = make()
        out[name] = (case, {m: measure(case, m) for m in METHODS})
    return out


@pytest.mark.parametrize("name", list(CASES))
def test_multiphase_has_no_gap_and_no_overlap(results, name):
    _, r = results[name]
    assert r["multiphase"]["gap"] < 0.05, r["multiphase"]
    assert r["multiphase"]["overlap"] < 0.05, r["multiphase"]


def test_anisotropic_leaves_a_larger_gap_than_multiphase_on_the_flat_interface(results):
    """The paper's claim (section 7, Figure 7b vs 7c)."""
    _, r = results["flat"]
    assert r["anisotropic"]["gap"] > r["multiphase"]["gap"]
    assert r["anisotropic"]["gap"] > 0.5  # the voids are large, not marginal


def test_symmetric_free_surface_sits_where_the_particle_volume_ends(results):
    for name in ("flat", "three_layer", "droplet"):
        _, r = results[name]
        assert abs(r["symmetric"]["free_surface"]) < 0.05, name


@pytest.mark.parametrize("name", list(CASES))
def test_meshes_closed_and_per_phase_volumes(results, name):
    case, r = results[name]
    for method in METHODS:
        for k, m in enumerate(r[method]["res"].meshes):
            assert is_watertight(m), (method, k)
            assert mesh_volume(m) > 0, (method, k)
    # The symmetric baseline at its calibrated iso holds each phase's particle volume
    # (a lattice particle's volume is d^3: mass rho0 d^3).
    counts = np.bincount(case.phase, minlength=case.n_phases)
    rest = np.asarray(case.rest_density, float)
    vol = phase_volumes(r["symmetric"]["res"].meshes, counts, rest * case.d ** 3, rest)
    assert np.all(np.abs(vol["volume_error"]) < 0.12), vol["volume_error"]


def test_phases_share_one_grid_and_fields_are_float32(results):
    _, r = results["three_layer"]
    for method in METHODS:
        res = r[method]["res"]
        assert res.inside.dtype == np.float32 and res.inside.shape == (3,) + res.grid.shape


def test_interface_area_estimate_from_meshes(results):
    """Phase meshes and fluid mesh from the same field and iso (symmetric), so free surfaces cancel."""
    for name in ("flat", "droplet", "three_layer"):
        case, r = results[name]
        res = r["symmetric"]["res"]
        est = interface_area_from_meshes(res.meshes, march(r["symmetric"]["fluid"], res.grid))
        assert est == pytest.approx(case.interface_area, rel=0.15), name


def test_literal_gap_counts_the_free_surface_shell(results):
    """Without the margin the anisotropic free-surface shrinkage shows up as gap."""
    case, r = results["flat"]
    res = r["multiphase"]["res"]
    lit = interface_defects(res.inside, r["multiphase"]["fluid"], res.grid)
    assert lit.gap_volume / case.interface_area / case.d > r["multiphase"]["gap"]
