"""The stored iso values are what the calibration gives (docs/method.md, "Iso values and fairness")."""

import numpy as np
import pytest

from surface_heights import surface_heights
from mpfluids.surface import extract_surfaces, iso
from mpfluids.surface.calibration import ISO_ANISOTROPIC, ISO_FLOOR, ISO_SYMMETRIC, calibrate_iso, resting_lattice


@pytest.mark.slow
def test_stored_symmetric_iso_is_the_calibrated_one():
    assert calibrate_iso("symmetric") == pytest.approx(ISO_SYMMETRIC, abs=2e-5)


@pytest.mark.slow
def test_stored_anisotropic_iso_is_the_calibrated_one():
    assert calibrate_iso("anisotropic") == pytest.approx(ISO_ANISOTROPIC, abs=2e-5)


def test_symmetric_surface_sits_half_a_spacing_beyond_the_top_layer():
    d = 0.1
    x = resting_lattice(20, 8, d)
    res = extract_surfaces(x, np.zeros(len(x), dtype=np.int32), [1000.0], method="symmetric",
                           particle_diameter=d, support_radius=2 * d, compute_meshes=False)
    z = surface_heights(res.inside[0], res.grid, xy_min=(0.5, 0.5), xy_max=(1.5, 1.5))
    assert np.nanmean(z) == pytest.approx(8 * d, abs=0.01 * d)


def test_anisotropic_target_is_out_of_reach_so_the_floor_is_used():
    """With lambda = 0.9 the anisotropic free surface stays inside z_top + d/2 for every iso."""
    assert ISO_ANISOTROPIC == ISO_FLOOR
    d = 0.1
    x = resting_lattice(20, 8, d)
    res = extract_surfaces(x, np.zeros(len(x), dtype=np.int32), [1000.0], method="anisotropic",
                           particle_diameter=d, support_radius=2 * d, compute_meshes=False)
    z = surface_heights(res.inside[0], res.grid, xy_min=(0.5, 0.5), xy_max=(1.5, 1.5))
    assert np.nanmean(z) < 8 * d - 0.5 * d


def test_non_reference_support_ratio_is_recalibrated(monkeypatch):
    calls = []
    monkeypatch.setattr(iso, "calibrate_iso", lambda method, **kw: calls.append((method, kw)) or 0.5)
    iso._calibrated_iso.cache_clear()
    assert iso.default_iso("symmetric", particle_diameter=0.1, support_radius=0.3) == 0.5
    assert calls and calls[0][1]["support_ratio"] == pytest.approx(3.0)
    iso._calibrated_iso.cache_clear()
