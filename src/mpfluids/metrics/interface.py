"""Interface defects of per-phase reconstructions, measured on the shared grid.

"Inside the fluid" is one reconstruction of all particles as a single phase: the
symmetric colour field of every particle (Eq. 22) at the calibrated symmetric iso
value. On the grid of one extraction,

- gap volume = the part of the fluid claimed by no phase,
- overlap volume = the part claimed by two or more phases,

and thickness = volume / interface area [m]. "Claimed by phase k" is where phase k's
implicit function, interpolated trilinearly between the samples (as marching cubes
interpolates it along the edges), is positive: each sample stands for its cube of side
s (the spacing), and a sample whose 26 neighbours are claimed alike counts as a whole;
the others are split into SUBSAMPLES^3 points. Counting whole samples instead would make
a gap thinner than one spacing count as 0 or as a full spacing depending on where the
samples fall (a flat interface of an unjittered lattice lies exactly on a sample plane).

A method whose free surface lies inside the reference's (the anisotropic kernels pull it
in by about 0.75 d) would count that shell as gap; ``free_surface_margin`` excludes the
samples within that distance of the reference fluid's surface, so that the gap measures
the liquid-liquid interfaces and the free-surface offset is reported on its own
(:func:`surface_heights`). The default 0 is the literal definition. The interface
area is known analytically in the tests; :func:`interface_area_from_meshes` estimates it
from the meshes.
"""

from __future__ import annotations

import numba as nb
import numpy as np

__all__ = ["fluid_inside", "deep_region", "defect_fractions", "interface_defects", "interface_area_from_meshes",
           "column_crossings", "surface_heights", "SUBSAMPLES"]

#: Points per axis into which a sample's cube is split where its neighbours are claimed
#: differently (a resolution of spacing / 4 at an interface).
SUBSAMPLES = 4


def fluid_inside(positions, grid, *, particle_diameter: float, support_radius: float, iso: float | None = None):
    """Implicit function of the whole fluid (all particles as one phase) on ``grid``, positive inside.

    Parameters
    ----------
    positions : array_like, shape (n, 3)
        All particles [m].
    grid : mpfluids.grid.Grid
        The extraction's grid.
    particle_diameter, support_radius : float
        d and h [m].
    iso : float, optional
        Iso value [dimensionless]; default the calibrated symmetric one.

    Returns
    -------
    ndarray float32, shape ``grid.shape``: phi_all - iso.
    """
    from ..surface.colour_field import particle_volumes, symmetric_colour_field
    from ..surface.extract import default_iso

    if iso is None:
        iso = default_iso("symmetric", particle_diameter=particle_diameter, support_radius=support_radius,
                          cell_size=grid.spacing)
    f = symmetric_colour_field(grid, positions, particle_volumes(positions, support_radius), support_radius)
    f -= np.float32(iso)
    return f


def deep_region(fluid, grid, margin: float):
    """Samples inside the fluid (``fluid`` > 0) farther than ``margin`` [m] from its surface;
    the grid border counts as outside."""
    region = np.asarray(fluid) > 0
    if margin > 0:
        from scipy.ndimage import distance_transform_edt

        dist = distance_transform_edt(np.pad(region, 1))[1:-1, 1:-1, 1:-1] * grid.spacing
        region &= dist > margin
    return region


@nb.njit(cache=True, inline="always")
def _trilinear(f, i, j, k, ia, jb, kc, fu, fv, ft):
    """f between sample (i, j, k) and its neighbours (ia, jb, kc) toward a point at fractions
    (fu, fv, ft) of the spacing from the sample."""
    return ((1 - fu) * ((1 - fv) * ((1 - ft) * f[i, j, k] + ft * f[i, j, kc])
                        + fv * ((1 - ft) * f[i, jb, k] + ft * f[i, jb, kc]))
            + fu * ((1 - fv) * ((1 - ft) * f[ia, j, k] + ft * f[ia, j, kc])
                    + fv * ((1 - ft) * f[ia, jb, k] + ft * f[ia, jb, kc])))


@nb.njit(cache=True, parallel=True)
def _defect_fractions(inside, fluid, mask, region, n_sub, gap, overlap_slab):
    n, nx, ny, nz = inside.shape
    w = 1.0 / (n_sub * n_sub * n_sub)
    for i in nb.prange(nx):
        for j in range(ny):
            for k in range(nz):
                m = mask[i, j, k]
                pure = True
                for a in range(max(i - 1, 0), min(i + 2, nx)):
                    for b in range(max(j - 1, 0), min(j + 2, ny)):
                        for c in range(max(k - 1, 0), min(k + 2, nz)):
                            if mask[a, b, c] != m:
                                pure = False
                if pure:
                    phases = m & ((1 << n) - 1)
                    if phases == 0:
                        if region[i, j, k] and m != 0:  # bit n: inside the fluid
                            gap[i, j, k] = 1.0
                    else:
                        m = phases
                        for p in range(n):
                            if (m >> p) & 1:
                                for q in range(p + 1, n):
                                    if (m >> q) & 1:
                                        overlap_slab[i, p, q] += 1.0
                        if m & (m - 1):  # two or more phases
                            overlap_slab[i, 0, 0] += 1.0
                    continue
                g = 0.0
                for u in range(n_sub):
                    ou = (u + 0.5) / n_sub - 0.5  # offset in spacings, within the sample's cube
                    ia = min(max(i + (1 if ou > 0 else -1), 0), nx - 1)
                    fu = abs(ou)
                    for v in range(n_sub):
                        ov = (v + 0.5) / n_sub - 0.5
                        jb = min(max(j + (1 if ov > 0 else -1), 0), ny - 1)
                        fv = abs(ov)
                        for t in range(n_sub):
                            ot = (t + 0.5) / n_sub - 0.5
                            kc = min(max(k + (1 if ot > 0 else -1), 0), nz - 1)
                            ft = abs(ot)
                            claims = 0
                            sub = 0
                            for p in range(n):
                                if _trilinear(inside[p], i, j, k, ia, jb, kc, fu, fv, ft) > 0.0:
                                    claims += 1
                                    sub |= 1 << p
                            if claims == 0:
                                if _trilinear(fluid, i, j, k, ia, jb, kc, fu, fv, ft) > 0.0:
                                    g += w
                            elif claims >= 2:
                                overlap_slab[i, 0, 0] += w
                                for p in range(n):
                                    if (sub >> p) & 1:
                                        for q in range(p + 1, n):
                                            if (sub >> q) & 1:
                                                overlap_slab[i, p, q] += w
                if region[i, j, k]:
                    gap[i, j, k] = g


def defect_fractions(inside, fluid, region, *, subsamples: int = SUBSAMPLES):
    """Per-sample gap fraction and the overlap volume per phase pair, in samples.

    Parameters
    ----------
    inside : ndarray, shape (n_phases, nx, ny, nz)
        Per-phase implicit functions, positive inside (at most 30 phases).
    fluid : ndarray, shape (nx, ny, nz)
        The whole fluid's implicit function, positive inside: a gap point must be inside it.
    region : bool ndarray, shape (nx, ny, nz)
        Where a gap counts (:func:`deep_region`).
    subsamples : int, keyword-only
        Points per axis of a sample's cube where its neighbours are claimed differently.

    Returns
    -------
    gap : ndarray float32, shape (nx, ny, nz)
        Fraction of each sample's cube inside the fluid and claimed by no phase (0 outside
        ``region``).
    overlap : ndarray float64, shape (n_phases, n_phases)
        ``overlap[a, b]`` (a < b): sample cubes claimed by both a and b; ``overlap[0, 0]``:
        claimed by two or more phases.
    """
    inside = np.ascontiguousarray(inside, dtype=np.float32)
    n = inside.shape[0]
    if n > 30:
        raise ValueError(f"at most 30 phases, got {n}")
    fluid = np.ascontiguousarray(fluid, dtype=np.float32)
    mask = (fluid > 0).astype(np.int32) << n
    for k in range(n):
        mask |= (inside[k] > 0).astype(np.int32) << k
    gap = np.zeros(inside.shape[1:], dtype=np.float32)
    slab = np.zeros((inside.shape[1], max(n, 1), max(n, 1)))
    _defect_fractions(inside, fluid, mask, np.ascontiguousarray(region, dtype=np.bool_), int(subsamples), gap, slab)
    return gap, slab.sum(axis=0)


def interface_defects(inside, fluid, grid, *, interface_area: float | None = None,
                      free_surface_margin: float = 0.0) -> dict:
    """Gap and overlap volumes of per-phase implicit functions.

    Parameters
    ----------
    inside : ndarray, shape (n_phases, nx, ny, nz)
        Per-phase implicit functions on ``grid``, positive inside.
    fluid : ndarray, shape (nx, ny, nz)
        Implicit function of the whole fluid (:func:`fluid_inside`), positive inside.
    grid : Grid
    interface_area : float, optional
        Area of the liquid-liquid interfaces [m^2] (inside the measured region), to turn
        volumes into thicknesses.
    free_surface_margin : float
        Samples of the fluid closer than this to the fluid's surface are not counted as
        gap [m], non-negative; default 0.

    Returns
    -------
    dict with gap_volume, overlap_volume [m^3], and gap_thickness, overlap_thickness [m]
    (None without ``interface_area``).
    """
    inside = np.asarray(inside)
    if inside.ndim != 4 or inside.shape[1:] != grid.shape or fluid.shape != grid.shape:
        raise ValueError(f"inside must be (n_phases, *{grid.shape}) and fluid {grid.shape}, "
                         f"got {inside.shape} and {fluid.shape}")
    if not free_surface_margin >= 0:
        raise ValueError(f"free_surface_margin must be non-negative [m], got {free_surface_margin!r}")
    gap_frac, over = defect_fractions(inside, fluid, deep_region(fluid, grid, free_surface_margin))
    gap = grid.cell_volume * float(gap_frac.sum(dtype=np.float64))
    overlap = grid.cell_volume * float(over[0, 0])
    out = dict(gap_volume=gap, overlap_volume=overlap, gap_thickness=None, overlap_thickness=None)
    if interface_area is not None:
        if not interface_area > 0:
            raise ValueError(f"interface_area must be positive [m^2], got {interface_area!r}")
        out["gap_thickness"] = gap / interface_area
        out["overlap_thickness"] = overlap / interface_area
    return out


def interface_area_from_meshes(phase_meshes, fluid_mesh) -> float:
    """Estimated liquid-liquid interface area [m^2]: (sum of phase mesh areas - fluid mesh area) / 2.

    Every interface is covered by two phase meshes, the free surface by one phase mesh
    and by the all-fluid mesh. The free surfaces cancel only if the fluid mesh comes from
    the same kind of field and iso as the phase meshes (e.g. symmetric phase meshes and
    the :func:`fluid_inside` mesh); a method whose free surface is offset from the fluid
    mesh biases the estimate by that offset times the free-surface perimeter.
    """
    from ..surface.marching import mesh_area

    return max(0.0, 0.5 * (sum(mesh_area(m) for m in phase_meshes) - mesh_area(fluid_mesh)))


def column_crossings(columns, z) -> np.ndarray:
    """Height of the topmost zero crossing of each column of an implicit function [m].

    Parameters
    ----------
    columns : ndarray, shape (m, nz)
        Implicit function along z, positive inside.
    z : ndarray, shape (nz,)
        Sample heights [m].

    Returns
    -------
    ndarray, shape (m,): linear interpolation between the topmost inside sample and the
    one above it, as marching cubes places its vertices; NaN for columns with no inside sample.
    """
    columns = np.asarray(columns, dtype=np.float64)
    inside = columns > 0
    has = inside.any(axis=1)
    nz = columns.shape[1]
    top = nz - 1 - np.argmax(inside[:, ::-1], axis=1)
    above = np.minimum(top + 1, nz - 1)
    r = np.arange(columns.shape[0])
    f0, f1 = columns[r, top], columns[r, above]
    with np.errstate(invalid="ignore", divide="ignore"):
        t = np.where(above > top, f0 / (f0 - f1), 0.0)
    out = z[top] + t * (z[above] - z[top])
    return np.where(has, out, np.nan)


def surface_heights(inside, grid, *, xy_min, xy_max) -> np.ndarray:
    """Top free-surface height of every grid column whose (x, y) lies in [xy_min, xy_max] [m].

    Parameters
    ----------
    inside : ndarray, shape ``grid.shape``
        Implicit function, positive inside.
    grid : Grid
    xy_min, xy_max : array_like, shape (2,)
        Lateral window [m], away from the fluid's side walls.
    """
    xs, ys = grid.axis(0), grid.axis(1)
    ix = np.nonzero((xs >= xy_min[0]) & (xs <= xy_max[0]))[0]
    iy = np.nonzero((ys >= xy_min[1]) & (ys <= xy_max[1]))[0]
    if ix.size == 0 or iy.size == 0:
        raise ValueError("the lateral window holds no grid column")
    cols = np.asarray(inside)[ix[0]:ix[-1] + 1, iy[0]:iy[-1] + 1, :].reshape(-1, grid.shape[2])
    return column_crossings(cols, grid.axis(2))
