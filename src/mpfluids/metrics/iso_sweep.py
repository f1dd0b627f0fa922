"""Fair baselines: gap, overlap and free surface of the per-phase methods against their iso value.

The paper's point about the per-phase baselines (``symmetric``, ``anisotropic``) is that
*no* iso value closes the interface: lowering the iso turns voids into overlaps before
the voids close. :func:`iso_sweep` measures that directly: the method's per-phase fields
are computed once (exact everywhere, no narrow band) and the gap and overlap
(:func:`mpfluids.metrics.defects.interface_defects`, the project's one definition, gap
counted deeper than ``free_surface_margin`` below the all-particle free surface) and the
free-surface displacement are measured at every iso of the sweep.

The default iso of a baseline is chosen by :data:`ISO_RULE`: the iso of the sweep on the
flat lattice interface (:func:`flat_lattice`) that minimises gap + overlap
(:func:`best_iso`).
"""

from __future__ import annotations

import numpy as np

from ..lattice import lattice_indices, lattice_sites
from ..surface import default_iso, extract_surfaces
from .defects import (deep_region, free_surface_displacement, interface_defects, phase_colour_fields,
                      reference_interface_areas)

__all__ = ["SWEEP_METHODS", "ISO_RULE", "sweep_isos", "flat_lattice", "iso_sweep", "best_iso"]

#: The per-phase methods, whose surfaces sit at an iso value.
SWEEP_METHODS = ("symmetric", "anisotropic")

#: How a baseline's default iso is chosen (stated in the report).
ISO_RULE = ("the iso of the sweep that minimises gap + overlap on the flat two-layer lattice interface "
            "(the most favourable setting for the baseline's interfaces)")


def sweep_isos(n: int = 25, *, lowest: float = 0.01, highest: float = 0.95) -> np.ndarray:
    """Iso values of the sweep: ``n`` log-spaced values from ``lowest`` to ``highest`` (the bulk field is about 1).

    Parameters
    ----------
    n : int
        Number of values, >= 2.
    lowest, highest : float
        Range [1], 0 < lowest < highest < 1.

    Returns
    -------
    float64 ndarray, shape (n,)
    """
    if not (int(n) >= 2 and 0 < lowest < highest < 1):
        raise ValueError(f"need n >= 2 and 0 < lowest < highest < 1, got n={n}, lowest={lowest}, highest={highest}")
    return np.geomspace(lowest, highest, int(n))


def flat_lattice(counts=(20, 20, 16), *, particle_diameter: float = 0.1, jitter: float = 0.1, seed: int = 0):
    """Two phases on a jittered cubic lattice, split at half its height: the flat interface.

    Sites ((i, j, k) + 1/2) d displaced by a uniform jitter of +-``jitter`` d per axis
    (``numpy.random.default_rng(seed)``); phase 0 below k = counts[2] // 2, phase 1 above.

    Parameters
    ----------
    counts : sequence of 3 int
        Sites along x, y, z.
    particle_diameter : float
        d [m].
    jitter : float
        [d], in [0, 0.5).
    seed : int

    Returns
    -------
    positions : float64 ndarray, shape (n, 3) [m]
    phase : int64 ndarray, shape (n,)
    interface_area : float
        counts[0] counts[1] d^2 [m^2].
    """
    if not 0 <= jitter < 0.5:
        raise ValueError(f"jitter must lie in [0, 0.5) [d], got {jitter!r}")
    idx = lattice_indices(counts)
    d = float(particle_diameter)
    rng = np.random.default_rng(seed)
    pos = lattice_sites(idx, d) + rng.uniform(-jitter * d, jitter * d, size=idx.shape)
    phase = (idx[:, 2] >= int(counts[2]) // 2).astype(np.int64)
    return pos, phase, float(counts[0] * counts[1]) * d * d


def iso_sweep(positions, phase, rest_density, *, method: str, particle_diameter: float, support_radius: float,
              isos, free_surface_margin: float, interface_area: float | None = None, cell_size: float | None = None,
              subsamples: int = 4) -> list:
    """Gap, overlap and free-surface displacement of a per-phase method at every iso of ``isos``.

    Parameters
    ----------
    positions : array_like, shape (n, 3)
        Particles [m].
    phase : array_like of int, shape (n,)
    rest_density : array_like, shape (n_phases,)
        [kg/m^3], two or more phases.
    method : {"symmetric", "anisotropic"}
    particle_diameter, support_radius : float
        d and h [m].
    isos : array_like, shape (k,)
        Iso values [1], each in (0, 1).
    free_surface_margin : float
        Gap counted only deeper than this below the all-particle free surface [m].
    interface_area : float, optional
        The liquid-liquid interface area [m^2] (known for a lattice); default the
        symmetric reference's (:func:`mpfluids.metrics.defects.reference_interface_areas`).
    cell_size : float, optional
        [m]; default the method's (d/4).
    subsamples : int
        As in :func:`mpfluids.metrics.defects.interface_defects`.

    Returns
    -------
    list of dict
        Per iso: ``iso``, ``gap_d`` and ``overlap_d`` (volume / interface area [d]),
        ``free_surface_d`` (median displacement [d]), ``interface_area`` [m^2].
    """
    if method not in SWEEP_METHODS:
        raise ValueError(f"method must be one of {SWEEP_METHODS} (an iso value), got {method!r}")
    isos = np.atleast_1d(np.asarray(isos, dtype=np.float64))
    if isos.size == 0 or np.any((isos <= 0) | (isos >= 1)):
        raise ValueError(f"isos must lie in (0, 1), got {isos}")
    rest = np.atleast_1d(np.asarray(rest_density, dtype=np.float64))
    if rest.shape[0] < 2:
        raise ValueError("an iso sweep needs two or more phases (an interface)")
    d, h = float(particle_diameter), float(support_radius)
    kw = dict(narrow_band=False) if cell_size is None else dict(narrow_band=False, cell_size=cell_size)
    # iso = 0 is refused by no method but gives the raw field everywhere: the sweep shifts it.
    res = extract_surfaces(positions, phase, rest, method=method, particle_diameter=d, support_radius=h,
                           compute_meshes=False, iso=float(isos[0]), **kw)
    grid = res.grid
    raw = res.inside + np.float32(isos[0])
    fields = phase_colour_fields(positions, phase, rest.shape[0], grid, support_radius=h)
    ref_iso = default_iso("symmetric", particle_diameter=d, support_radius=h, cell_size=grid.spacing)
    fluid = sum(f for f in fields if f is not None) - np.float32(ref_iso)
    if interface_area is None:
        areas = reference_interface_areas(fields, grid, iso=ref_iso)
        interface_area = sum(v for k, v in areas.items() if k != "fluid")
    del fields
    if not interface_area > 0:
        raise ValueError("the particles have no liquid-liquid interface to sweep")
    region = deep_region(fluid, grid, free_surface_margin=free_surface_margin)
    rows = []
    for iso in isos:
        inside = raw - np.float32(iso)
        dfx = interface_defects(inside, fluid, grid, subsamples=subsamples, region=region)
        fs = free_surface_displacement(inside, fluid, grid)
        rows.append(dict(iso=float(iso), gap_d=dfx.gap_volume / interface_area / d,
                         overlap_d=dfx.overlap_volume / interface_area / d, free_surface_d=fs["median"] / d,
                         interface_area=float(interface_area)))
    return rows


def best_iso(rows) -> dict:
    """The row of a sweep with the smallest gap + overlap (:data:`ISO_RULE`).

    Parameters
    ----------
    rows : sequence of dict
        :func:`iso_sweep` rows.

    Returns
    -------
    dict
        That row.
    """
    rows = list(rows)
    if not rows:
        raise ValueError("empty sweep")
    return min(rows, key=lambda r: r["gap_d"] + r["overlap_d"])
