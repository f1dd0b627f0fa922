"""extract_surfaces: argument checking, defaults, empty phases, phase order."""

import numpy as np
import pytest

import surface_cases as sc
from mpfluids.surface import METHODS, default_phase_order, extract_surfaces, iso
from mpfluids.surface.calibration import ISO_ANISOTROPIC, ISO_SYMMETRIC


@pytest.fixture(scope="module")
def case():
    return sc.flat_interface((8, 8, 6))


def call(case, **kw):
    args = dict(method="multiphase", particle_diameter=case.d, support_radius=case.h)
    args.update(kw)
    return extract_surfaces(case.positions, case.phase, case.rest_density, **args)


def test_registry_and_defaults(case):
    assert call(case, method="symmetric", compute_meshes=False).params["iso"] == ISO_SYMMETRIC
    res = call(case, method="anisotropic", compute_meshes=False)
    assert res.params["iso"] == ISO_ANISOTROPIC
    assert res.params["cell_size"] == pytest.approx(case.d / 4)
    assert res.grid.spacing == pytest.approx(case.d / 4)
    assert res.params["k_s"] == pytest.approx(0.4151 / case.d**2, rel=1e-3)
    assert default_phase_order([1000.0, 200.0, 500.0]) == [1, 2, 0]
    part = call(case, method="partition", compute_meshes=False)
    assert part.grid.spacing == pytest.approx(case.d / 2) and part.params["cell_size"] == pytest.approx(case.d / 2)


@pytest.mark.parametrize("kw, name", [
    (dict(method="marching"), "method"), (dict(particle_diameter=0.0), "particle_diameter"),
    (dict(support_radius=-1.0), "support_radius"), (dict(cell_size=0.0), "cell_size"),
    (dict(method="symmetric", iso=1.5), "iso"), (dict(eps=0.0), "eps"), (dict(lambda_=2.0), "lambda_"),
    (dict(k_r=0.5), "k_r"), (dict(k_s=-1.0), "k_s"), (dict(k_n=0.0), "k_n"), (dict(n_eps=-3), "n_eps"),
    (dict(phase_order=[0, 0]), "phase_order"),
])
def test_bad_arguments_name_the_parameter(case, kw, name):
    with pytest.raises(ValueError, match=name):
        call(case, **kw)


def test_bad_phase_array(case):
    with pytest.raises(ValueError, match="phase"):
        extract_surfaces(case.positions, case.phase + 5, case.rest_density, method="symmetric",
                         particle_diameter=case.d, support_radius=case.h)


@pytest.mark.parametrize("method", sorted(METHODS))
def test_a_phase_without_particles_gets_an_empty_mesh(case, method):
    res = extract_surfaces(case.positions, case.phase, [1000.0, 200.0, 50.0], method=method,
                           particle_diameter=case.d, support_radius=case.h)
    assert res.meshes[2].n_triangles == 0 and np.all(res.inside[2] <= 0)
    assert res.meshes[0].n_triangles > 0 and res.meshes[1].n_triangles > 0


def test_two_phase_tree_does_not_depend_on_the_order(case):
    a = call(case, phase_order=[0, 1], compute_meshes=False).inside
    b = call(case, phase_order=[1, 0], compute_meshes=False).inside
    # Two phases: S changes sign with the order, so the fields swap exactly.
    np.testing.assert_array_equal(a[0], b[0])
    np.testing.assert_array_equal(a[1], b[1])


def test_non_default_k_s_recalibrates_the_anisotropic_iso(monkeypatch):
    calls = []
    monkeypatch.setattr(iso, "calibrate_iso", lambda method, **kw: calls.append(kw) or 0.2)
    iso._calibrated_iso.cache_clear()
    assert iso.default_iso("anisotropic", particle_diameter=0.1, support_radius=0.2, k_s=50.0) == 0.2
    assert calls[0]["k_s"] == pytest.approx(0.5)  # in units of 1/d^2
    iso._calibrated_iso.cache_clear()
