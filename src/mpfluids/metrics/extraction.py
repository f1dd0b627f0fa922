"""All measures of one extraction (one scene, method and frame) on its shared grid.

The definitions are those of :mod:`mpfluids.metrics.defects` (gap, overlap, thickness,
free surface, volume error), :mod:`mpfluids.metrics.smoothness` (normal noise within one
support radius, over the whole meshes and over their pieces of at least
``BULK_PIECE_VOLUME`` d^3) and :mod:`mpfluids.metrics.validity` (self-intersecting faces,
open and non-manifold edges); the report states them again.
"""

from __future__ import annotations

import itertools

import numpy as np

from ..surface import default_iso
from .defects import (free_surface_displacement, interface_defects, pair_label, phase_colour_fields, phase_volumes,
                      reference_interface_areas)
from .params import MeasureParams
from .smoothness import combined_rms, droplet_shapes, phase_normal_noises
from .validity import mesh_validity

__all__ = ["measure_extraction"]


def _thickness_d(volume: float, area: float, *, particle_diameter: float, min_area: float) -> float:
    """volume / area in particle diameters; NaN below ``min_area`` (no meaningful interface)."""
    return volume / area / particle_diameter if area > min_area else float("nan")


def measure_extraction(frame, inside, grid, meshes, *, method: str, mass,
                       params: MeasureParams = MeasureParams(), container=None) -> dict:
    """All measures of one extraction.

    Parameters
    ----------
    frame : mpfluids.io.frame.ParticleFrame
        The particles extracted (positions (n, 3) [m], phase (n,), rest_density
        (n_phases,) [kg/m^3], particle_diameter and support_radius [m], phase_names, time [s]).
    inside : ndarray, shape (n_phases, nx, ny, nz)
        The extraction's implicit functions, positive inside.
    grid : mpfluids.grid.Grid
    meshes : sequence of mpfluids.surface.Mesh
        One per phase [m].
    method : str
        The extraction's method (stored in the rows).
    mass : array_like, shape (n_phases,)
        Particle masses [kg].
    params : MeasureParams
    container : container, optional
        The scene's (:mod:`mpfluids.containers`): the normal noise leaves out the vertices
        within ``WALL_BAND`` h of its walls (:func:`~mpfluids.metrics.smoothness.phase_normal_noises`).

    Returns
    -------
    dict
        ``pairs`` (a row per phase pair), ``phases`` (a row per phase), ``surface`` (one
        row), ``fluid`` (the reference implicit function, float32 ``grid.shape``) and
        ``region`` (where a gap counts, bool ``grid.shape``).
    """
    d, h = frame.particle_diameter, frame.support_radius
    x, ph = frame.positions, frame.phase
    n_ph = frame.n_phases
    if len(meshes) != n_ph:
        raise ValueError(f"one mesh per phase: {n_ph} phases, got {len(meshes)} meshes")
    margin = params.free_surface_margin * h
    iso = default_iso("symmetric", particle_diameter=d, support_radius=h, cell_size=grid.spacing)
    fields = phase_colour_fields(x, ph, n_ph, grid, support_radius=h)
    # The all-particle field is the sum of the per-phase ones (same volumes): the
    # reference of defects.fluid_inside, without a second splat.
    fluid = sum(f for f in fields if f is not None) - np.float32(iso)
    areas = reference_interface_areas(fields, grid, iso=iso, contact_level=params.contact_level)
    del fields
    defects = interface_defects(inside, fluid, grid, free_surface_margin=margin, subsamples=params.subsamples)
    names = frame.phase_names
    min_area = params.min_interface_area * d * d
    pairs = []
    for a, b in itertools.combinations(range(n_ph), 2):
        lab = pair_label(a, b)
        area = areas[lab]
        g, o = defects.pair_gap_volume[lab], defects.pair_overlap_volume[lab]
        pairs.append(dict(pair=lab, phase_a=names[a], phase_b=names[b], interface_area=area, gap_volume=g,
                          overlap_volume=o,
                          gap_thickness_d=_thickness_d(g, area, particle_diameter=d, min_area=min_area),
                          overlap_thickness_d=_thickness_d(o, area, particle_diameter=d, min_area=min_area)))
    area_all = sum(areas[pair_label(a, b)] for a, b in itertools.combinations(range(n_ph), 2))
    counts = np.bincount(np.asarray(ph, dtype=np.int64), minlength=n_ph)[:n_ph]
    vols = phase_volumes(meshes, counts, mass, frame.rest_density)
    noise, bulk = phase_normal_noises(meshes, particle_diameter=d, support_radius=h,
                                      samples=params.normal_noise_samples, container=container)
    valid = [mesh_validity(m) for m in meshes]
    drops = [droplet_shapes(m, particle_diameter=d) for m in meshes]
    all_area = sum(dr["area"] for dr in drops)
    roundness = np.concatenate([dr["sphericity"] for dr in drops])
    phases = [dict(phase=k, phase_name=names[k], n_particles=int(counts[k]),
                   particle_volume=float(vols["particle_volume"][k]), mesh_volume=float(vols["mesh_volume"][k]),
                   volume_error=float(vols["volume_error"][k]), normal_noise_deg=noise[k][0],
                   normal_noise_bulk_deg=bulk[k][0], n_triangles=meshes[k].n_triangles,
                   self_intersecting_faces=valid[k]["self_intersecting_faces"], open_edges=valid[k]["open_edges"],
                   non_manifold_edges=valid[k]["non_manifold_edges"],
                   droplet_area_share=drops[k]["droplet_area"] / drops[k]["area"] if drops[k]["area"] else np.nan,
                   droplet_sphericity=float(drops[k]["sphericity"].mean()) if drops[k]["sphericity"].size else np.nan)
              for k in range(n_ph)]
    fs = free_surface_displacement(inside, fluid, grid)
    surface = dict(method=method, time=frame.time, n_particles=int(x.shape[0]), gap_volume=defects.gap_volume,
                   overlap_volume=defects.overlap_volume, interface_area=area_all,
                   gap_thickness_d=_thickness_d(defects.gap_volume, area_all, particle_diameter=d, min_area=min_area),
                   overlap_thickness_d=_thickness_d(defects.overlap_volume, area_all, particle_diameter=d,
                                                    min_area=min_area),
                   free_surface_median_d=fs["median"] / d, free_surface_mean_d=fs["mean"] / d,
                   fluid_area=areas["fluid"], normal_noise_deg=combined_rms(noise),
                   normal_noise_bulk_deg=combined_rms(bulk),
                   droplet_area_share=sum(dr["droplet_area"] for dr in drops) / all_area if all_area else np.nan,
                   droplet_sphericity=float(roundness.mean()) if roundness.size else np.nan,
                   self_intersecting_faces=sum(v["self_intersecting_faces"] for v in valid),
                   invalid_edges=sum(v["open_edges"] + v["non_manifold_edges"] for v in valid), cell_size=grid.spacing,
                   particle_diameter=d, support_radius=h, free_surface_margin=margin)
    return dict(pairs=pairs, phases=phases, surface=surface, fluid=fluid, region=defects.region)
