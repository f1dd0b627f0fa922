"""Measures of one extraction (one scene, method and frame) on its shared grid.

Definitions (stated again in the report):

- **Inside the fluid**: one reconstruction of all particles as a single phase, the
  symmetric colour field (Eq. 22) at the calibrated symmetric iso value
  (:func:`mpfluids.metrics.interface.fluid_inside`), on the extraction's own grid.
- **Gap** (void): the part of the fluid deeper than ``free_surface_margin`` (the
  pipeline uses h) below the fluid's surface claimed by no phase, at sub-sample
  resolution (:func:`mpfluids.metrics.interface.defect_fractions`). A gap sample is
  attributed to the pair of the two phases whose claimed regions are nearest to it
  (Euclidean distance transform per phase).
- **Overlap**: the part claimed by two or more phases; counted for every pair (a, b)
  that both claim it.
- **Thickness** = volume / interface area, in particle diameters d. The a-b interface
  area comes from the symmetric reference surfaces on the same grid: the part of phase
  a's surface where phase b's colour field exceeds 0.2 (b is in contact), averaged with
  the same part of b's surface (:func:`reference_interface_areas`).
- **Free-surface displacement**: for every grid column, the topmost crossing of the
  method's union of phases minus that of the all-particle reference, in d (median and
  mean over the columns where both exist); negative = the method's free surface is lower.
- **Volume error** of phase k: enclosed mesh volume / (n_k V_k) - 1 with the particle
  volume V_k = m_k / rho0_k (about d^3).
- **Smoothness**: RMS angle [deg] between the area-weighted vertex normals at the two
  ends of every mesh edge, over all phase meshes (0 for a plane; grows with bumps).
"""

from __future__ import annotations

import itertools

import numpy as np

from .interface import deep_region, defect_fractions

__all__ = ["pair_label", "phase_colour_fields", "reference_interface_areas", "pair_defects", "free_surface_displacement",
           "normal_roughness", "measure_extraction", "section_labels", "LABEL_OUTSIDE", "LABEL_GAP",
           "LABEL_OVERLAP", "LABEL_FREE_SHELL"]

#: Cross-section labels: 0 outside, 1..n phases (k + 1), then these codes.
LABEL_OUTSIDE = 0
LABEL_GAP = 250
LABEL_OVERLAP = 251
LABEL_FREE_SHELL = 252  # unclaimed samples inside the fluid but within the free-surface margin


def pair_label(a: int, b: int) -> str:
    a, b = sorted((int(a), int(b)))
    return f"{a}-{b}"


def phase_colour_fields(positions, phase, n_phases: int, grid, *, support_radius: float) -> list:
    """Symmetric colour field (Eq. 22) of every phase on ``grid`` (None for an empty phase).

    The particle volumes come from all particles, so the fields sum to the all-particle field.
    """
    from ..surface.colour_field import particle_volumes, symmetric_colour_field

    vol = particle_volumes(positions, support_radius)
    fields = []
    for k in range(n_phases):
        sel = phase == k
        fields.append(symmetric_colour_field(grid, positions[sel], vol[sel], support_radius) if np.any(sel) else None)
    return fields


def reference_interface_areas(fields, grid, *, iso: float, contact: float = 0.2) -> dict:
    """Liquid-liquid interface area of every phase pair from symmetric colour fields [m^2].

    Each phase's symmetric surface (its field at ``iso``) is marched; a triangle of phase
    a's surface belongs to the a-b interface where phase b's field at its centroid exceeds
    ``contact`` (at a resting interface b's field there is about 1 - iso = 0.41; at a free
    surface it is 0). A_ab is the mean of the two sides' areas.

    Parameters
    ----------
    fields : list of per-phase colour fields on ``grid`` (:func:`phase_colour_fields`)
    iso : float, the symmetric iso value
    contact : float, the other phase's field level that marks contact [1], default 0.2

    Returns dict pair label -> area, plus "fluid" (area of the all-particle surface).
    """
    from scipy.ndimage import map_coordinates

    from ..surface.marching import march, mesh_area

    n_phases = len(fields)
    side = {}
    for k, f in enumerate(fields):
        if f is None:
            continue
        m = march(f - np.float32(iso), grid)
        if m.n_triangles == 0:
            continue
        v = m.vertices[m.faces]  # (t, 3, 3)
        area = 0.5 * np.linalg.norm(np.cross(v[:, 1] - v[:, 0], v[:, 2] - v[:, 0]), axis=1)
        idx = ((v.mean(axis=1) - grid.origin) / grid.spacing).T
        for b, g in enumerate(fields):
            if g is None or b == k:
                continue
            other = map_coordinates(g, idx, order=1, mode="constant", cval=0.0)
            side[(k, b)] = float(area[other > contact].sum())
    out = {}
    for a, b in itertools.combinations(range(n_phases), 2):
        out[pair_label(a, b)] = 0.5 * (side.get((a, b), 0.0) + side.get((b, a), 0.0))
    present = [f for f in fields if f is not None]
    out["fluid"] = mesh_area(march(sum(present) - np.float32(iso), grid)) if present else 0.0
    return out


def pair_defects(inside, fluid, grid, *, free_surface_margin: float = 0.0, region=None, fractions=None) -> dict:
    """Gap and overlap volume of every phase pair [m^3].

    Parameters
    ----------
    inside : ndarray, shape (n_phases, nx, ny, nz), positive inside each phase
    fluid : ndarray, shape (nx, ny, nz), positive inside the fluid
    grid : Grid
    free_surface_margin : float [m]
    region : bool ndarray, optional
        :func:`~mpfluids.metrics.interface.deep_region` of ``fluid``, if already computed.
    fractions : tuple, optional
        :func:`~mpfluids.metrics.interface.defect_fractions` of ``inside`` and ``region``,
        if already computed.

    Returns
    -------
    dict pair label -> dict(gap_volume, overlap_volume). The gap volumes sum to the
    total gap of :func:`mpfluids.metrics.interface.interface_defects` (same margin).
    With three or more phases the nearest phases are found on every second sample.
    """
    from scipy.ndimage import distance_transform_edt

    inside = np.asarray(inside)
    n = inside.shape[0]
    if fractions is None:
        if region is None:
            region = deep_region(fluid, grid, free_surface_margin)
        fractions = defect_fractions(inside, fluid, region)
    gap, over = fractions
    out = {pair_label(a, b): dict(gap_volume=0.0, overlap_volume=0.0) for a, b in itertools.combinations(range(n), 2)}
    cv = grid.cell_volume
    for a, b in itertools.combinations(range(n), 2):
        out[pair_label(a, b)]["overlap_volume"] = cv * float(over[a, b])
    gi = np.nonzero(gap > 0)
    if len(gi[0]) == 0 or n < 2:
        return out
    if n == 2:
        out["0-1"]["gap_volume"] = cv * float(gap.sum(dtype=np.float64))
        return out
    # Attribute each (partial) gap sample to the two phases claiming the nearest samples.
    claimed = inside > 0
    weight = gap[gi].astype(np.float64)
    dist = np.empty((n, len(weight)), dtype=np.float32)
    coarse_idx = tuple(ix // 2 for ix in gi)
    for k in range(n):
        coarse = claimed[k][::2, ::2, ::2]
        dist[k] = distance_transform_edt(~coarse)[coarse_idx] if np.any(coarse) else np.inf
    nearest = np.argsort(dist, axis=0, kind="stable")[:2]
    a, b = np.minimum(nearest[0], nearest[1]), np.maximum(nearest[0], nearest[1])
    for i, j in itertools.combinations(range(n), 2):
        out[pair_label(i, j)]["gap_volume"] = cv * float(weight[(a == i) & (b == j)].sum())
    return out


def free_surface_displacement(inside, fluid, grid) -> dict:
    """Topmost-crossing height of the union of phases minus the reference's, per column [m].

    Returns dict(median=..., mean=..., columns=number of columns compared); nan without columns.
    """
    from .interface import column_crossings

    union = np.asarray(inside).max(axis=0)
    nz = grid.shape[2]
    z = grid.axis(2)
    zm = column_crossings(union.reshape(-1, nz), z)
    zr = column_crossings(np.asarray(fluid).reshape(-1, nz), z)
    ok = np.isfinite(zm) & np.isfinite(zr)
    if not np.any(ok):
        return dict(median=float("nan"), mean=float("nan"), columns=0)
    diff = zm[ok] - zr[ok]
    return dict(median=float(np.median(diff)), mean=float(np.mean(diff)), columns=int(ok.sum()))


def normal_roughness(vertices, faces) -> tuple[float, int]:
    """RMS angle between the vertex normals at the ends of every edge [deg], and the (approximate) edge count.

    Vertex normals are area-weighted sums of the adjacent face normals.
    """
    v = np.asarray(vertices, dtype=np.float64)
    f = np.asarray(faces, dtype=np.int64)
    if f.shape[0] == 0:
        return float("nan"), 0
    fn = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])  # 2 * area * unit normal
    vn = np.zeros_like(v)
    for c in range(3):
        np.add.at(vn, f[:, c], fn)
    norm = np.linalg.norm(vn, axis=1)
    norm[norm == 0] = 1.0
    vn /= norm[:, None]
    # Every half-edge once: an edge shared by two triangles counts twice, which weighs all
    # interior edges equally and needs no (slow) de-duplication.
    e0 = f.ravel()
    e1 = f[:, [1, 2, 0]].ravel()
    cos = np.clip(np.einsum("ij,ij->i", vn[e0], vn[e1]), -1.0, 1.0)
    ang = np.degrees(np.arccos(cos))
    return float(np.sqrt(np.mean(ang ** 2))), int(e0.shape[0] // 2)


def section_labels(inside, fluid, grid, *, axis: int = 1, position: float, free_surface_margin: float = 0.0,
                   region=None):
    """Labels of a grid slice for the cut-away: 0 outside, k + 1 phase k, gap, overlap, free shell.

    Parameters
    ----------
    axis : int, the slice's normal axis (1: an x-z section)
    position : float, the slice's coordinate along ``axis`` [m] (nearest grid plane)

    Returns
    -------
    labels : ndarray uint8, the 2-D slice (the remaining two axes in order)
    extent : (lo0, hi0, lo1, hi1) [m] of the slice's two axes.
    """
    inside = np.asarray(inside)
    ax = grid.axis(axis)
    i = int(np.clip(np.argmin(np.abs(ax - position)), 0, ax.size - 1))
    sl = [slice(None)] * 3
    sl[axis] = i
    claimed = inside[(slice(None),) + tuple(sl)] > 0
    fl = np.asarray(fluid) > 0
    deep = (deep_region(fluid, grid, free_surface_margin) if region is None else region)[tuple(sl)]
    fl = fl[tuple(sl)]
    claims = claimed.sum(axis=0)
    lab = np.zeros(claims.shape, dtype=np.uint8)
    for k in range(claimed.shape[0]):
        lab[(claims == 1) & claimed[k]] = k + 1
    lab[(claims == 0) & fl] = LABEL_FREE_SHELL
    lab[(claims == 0) & deep] = LABEL_GAP
    lab[claims >= 2] = LABEL_OVERLAP
    other = [a for a in range(3) if a != axis]
    ext = []
    for a in other:
        g = grid.axis(a)
        ext += [float(g[0]), float(g[-1])]
    return lab, tuple(ext)


def measure_extraction(frame, inside, grid, meshes, *, method: str, mass, free_surface_margin: float) -> dict:
    """All measures of one extraction.

    Parameters
    ----------
    frame : mpfluids.io.h5part.ParticleFrame
    inside : ndarray (n_phases, nx, ny, nz), the extraction's implicit functions
    grid : Grid
    meshes : list of (vertices, faces), one per phase
    method : str
    mass : array_like (n_phases,), particle masses [kg]
    free_surface_margin : float [m]

    Returns
    -------
    dict with "pairs" (list of rows per phase pair), "phases" (rows per phase), "surface"
    (one row), and "fluid" (the reference implicit function on ``grid``).
    """
    from ..surface.extract import default_iso
    from ..surface.marching import Mesh, mesh_volume

    d, h = frame.particle_diameter, frame.support_radius
    x, ph = frame.positions, frame.phase
    n_ph = frame.n_phases
    iso = default_iso("symmetric", particle_diameter=d, support_radius=h, cell_size=grid.spacing)
    fields = phase_colour_fields(x, ph, n_ph, grid, support_radius=h)
    # The all-particle field is the sum of the per-phase ones (same volumes): the
    # reference of mpfluids.metrics.interface.fluid_inside, without a second splat.
    fluid = sum(f for f in fields if f is not None) - np.float32(iso)
    areas = reference_interface_areas(fields, grid, iso=iso)
    del fields
    region = deep_region(fluid, grid, free_surface_margin)
    fractions = defect_fractions(inside, fluid, region)
    per_pair = pair_defects(inside, fluid, grid, region=region, fractions=fractions)
    total = dict(gap_volume=sum(p["gap_volume"] for p in per_pair.values()),
                 overlap_volume=grid.cell_volume * fractions[1][0, 0])
    names = frame.phase_names
    min_area = d * d  # below one particle cross-section the thickness is not meaningful
    pairs = []
    for a, b in itertools.combinations(range(n_ph), 2):
        lab = pair_label(a, b)
        A = areas[lab]
        g, o = per_pair[lab]["gap_volume"], per_pair[lab]["overlap_volume"]
        pairs.append(dict(pair=lab, phase_a=names[a], phase_b=names[b], interface_area=A, gap_volume=g,
                          overlap_volume=o,
                          gap_thickness_d=g / A / d if A > min_area else float("nan"),
                          overlap_thickness_d=o / A / d if A > min_area else float("nan")))
    A_all = sum(areas[pair_label(a, b)] for a, b in itertools.combinations(range(n_ph), 2))
    mass = np.atleast_1d(np.asarray(mass, dtype=np.float64))
    phases = []
    rough = []
    for k in range(n_ph):
        vk, fk = meshes[k]
        nk = int(np.count_nonzero(ph == k))
        particle_volume = nk * mass[k] / frame.rest_density[k]
        vol = mesh_volume(Mesh(np.asarray(vk, dtype=np.float64), np.asarray(fk, dtype=np.int64)))
        r, ne = normal_roughness(vk, fk)
        rough.append((r, ne))
        phases.append(dict(phase=k, phase_name=names[k], n_particles=nk, particle_volume=particle_volume,
                           mesh_volume=vol,
                           volume_error=vol / particle_volume - 1.0 if particle_volume > 0 else float("nan"),
                           roughness_deg=r, n_triangles=int(np.asarray(fk).shape[0])))
    fs = free_surface_displacement(inside, fluid, grid)
    ok = [(r, ne) for r, ne in rough if ne > 0]
    rms = float(np.sqrt(sum(r * r * ne for r, ne in ok) / sum(ne for _, ne in ok))) if ok else float("nan")
    surface = dict(method=method, time=frame.time, n_particles=int(x.shape[0]), gap_volume=total["gap_volume"],
                   overlap_volume=total["overlap_volume"], interface_area=A_all,
                   gap_thickness_d=total["gap_volume"] / A_all / d if A_all > min_area else float("nan"),
                   overlap_thickness_d=total["overlap_volume"] / A_all / d if A_all > min_area else float("nan"),
                   free_surface_median_d=fs["median"] / d, free_surface_mean_d=fs["mean"] / d,
                   fluid_area=areas["fluid"], roughness_deg=rms, cell_size=grid.spacing,
                   particle_diameter=d, support_radius=h, free_surface_margin=free_surface_margin)
    return dict(pairs=pairs, phases=phases, surface=surface, fluid=fluid, region=region)
