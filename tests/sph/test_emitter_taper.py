"""The emitter's ramped end (``taper``): layer sizes, sites nearest the centre, exact totals."""

import math

import numpy as np
import pytest

from mpfluids.scene import SceneError, scene_from_dict
from mpfluids.sph.emitter import Emitter, disc_sites
from mpfluids.sph.simulate import Simulator

from scene_cases import box_scene


def emitter(taper, max_particles=200, radius=0.26, d=0.1):
    sc = scene_from_dict(box_scene(
        particle_diameter=d,
        container={"shape": "box", "min": [0, 0, 0], "max": [0.6, 0.6, 0.6]},
        phases=[{"name": "oil", "rest_density": 300.0}], fluid=[],
        emitters=[{"phase": "oil", "center": [0.3, 0.3, 0.5], "normal": [0, 0, -1], "radius": radius,
                   "speed": 2.0, "start": 0.0, "max_particles": max_particles, "taper": taper}],
        time={"end": 1.0, "frame_interval": 0.05}), source="taper")
    return sc, Emitter.from_spec(sc.emitters[0], particle_diameter=sc.particle_diameter)


def layers(e):
    """Emit every layer into scratch arrays; each layer's positions."""
    cap = e.spec.max_particles
    x, v = np.zeros((cap, 3)), np.zeros((cap, 3))
    ph, ids = np.zeros(cap, np.int32), np.zeros(cap, np.int64)
    out, n, t = [], 0, 0.0
    while n < cap:
        k = e.emit_into(t, x, v, ph, ids, n, n)
        out.append(x[n:n + k].copy())
        n += k
        t += e.interval
    return out


def test_taper_narrows_the_last_layers_about_the_centre():
    _, e = emitter(taper=100)
    n_sites = len(e.sites)
    assert n_sites == 13  # within 2.6 d - d/2 of the centre: the centre, 4 at d, 4 at d sqrt 2, 4 at 2 d
    got = layers(e)
    sizes = [len(g) for g in got]
    assert sum(sizes) == 200
    # full layers while 100 or more remain: 200 -> 109 after 7 layers; then ceil(13 sqrt(N / 100))
    expected, remaining = [], 200
    while remaining > 0:
        k = n_sites if remaining >= 100 else max(math.ceil(n_sites * math.sqrt(remaining / 100)), 1)
        k = min(k, remaining)
        expected.append(k)
        remaining -= k
    assert sizes == expected
    # by hand: 96 left after 8 layers, ceil(13 sqrt(0.96)) = 13, 83 left -> ceil(11.84) = 12, 71 -> 11, ...
    assert expected == [13] * 8 + [13, 12, 11, 11, 10, 9, 8, 7, 6, 4, 3, 2]
    centre = np.array([0.3, 0.3, 0.5])
    for g in got:
        r = np.linalg.norm(g - centre, axis=1)
        # a tapered layer holds the sites nearest the centre: none left out is nearer than one taken
        all_r = np.sort(np.linalg.norm(e.sites - centre, axis=1))
        assert np.all(r <= all_r[len(g) - 1] + 1e-12)
    # the flow falls about linearly in time: the tapered layers' count is about 2 T / (sites a layer)
    assert len(expected) - 8 == pytest.approx(2 * 100 / n_sites, rel=0.3)  # 12 against 15.4 (the ceil)


def test_no_taper_is_the_untapered_emitter():
    _, e = emitter(taper=0)
    sizes = [len(g) for g in layers(e)]
    assert sizes == [13] * 15 + [5]
    assert np.array_equal(layers(emitter(taper=0)[1])[-1], disc_sites([0.3, 0.3, 0.5], [0, 0, -1], 0.26,
                                                                      particle_diameter=0.1)[:5])


def test_tapered_run_emits_the_exact_total():
    sc, _ = emitter(taper=60, max_particles=100, radius=0.12, d=0.05)  # 9 sites a layer
    sim = Simulator(sc)
    sim.run(end_time=0.5)
    assert sim.n == 100


def test_taper_needs_max_particles_and_no_more():
    with pytest.raises(SceneError, match="taper"):
        emitter(taper=300, max_particles=200)
