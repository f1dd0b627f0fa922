"""Interface defects of per-phase reconstructions, measured on the shared grid.

"Inside the fluid" is one reconstruction of all particles as a single phase: the
symmetric colour field of every particle (Eq. 22) at the calibrated symmetric iso
value. On the grid of one extraction,

- gap volume = samples inside the fluid claimed by no phase,
- overlap volume = samples claimed by two or more phases,

each times the sample volume, and thickness = volume / interface area [m].

A method whose free surface lies inside the reference's (the anisotropic kernels pull it
in by about 0.75 d) would count that shell as gap; ``free_surface_margin`` excludes the
samples within that distance of the reference fluid's surface, so that the gap measures
the liquid-liquid interfaces and the free-surface offset is reported on its own
(:func:`surface_heights`). The default 0 is the literal definition. The interface
area is known analytically in the tests; :func:`interface_area_from_meshes` estimates it
from the meshes.
"""

from __future__ import annotations

import numpy as np

__all__ = ["fluid_inside", "interface_defects", "interface_area_from_meshes", "column_crossings",
           "surface_heights"]


def fluid_inside(positions, grid, *, particle_diameter: float, support_radius: float, iso: float | None = None):
    """Implicit function of the whole fluid (all particles as one phase) on ``grid``, positive inside.

    Parameters
    ----------
    positions : array_like, shape (n, 3)
        All particles [m].
    grid : mpfluids.surface.grid.Grid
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
    claims = np.zeros(grid.shape, dtype=np.uint8)
    for k in range(inside.shape[0]):
        claims += inside[k] > 0
    region = fluid > 0
    if free_surface_margin > 0:
        from scipy.ndimage import distance_transform_edt

        # Distance of each fluid sample to the nearest sample outside the fluid; the
        # padding makes the grid border count as outside.
        dist = distance_transform_edt(np.pad(region, 1))[1:-1, 1:-1, 1:-1] * grid.spacing
        region &= dist > free_surface_margin
    gap = grid.cell_volume * float(np.count_nonzero((claims == 0) & region))
    overlap = grid.cell_volume * float(np.count_nonzero(claims >= 2))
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
