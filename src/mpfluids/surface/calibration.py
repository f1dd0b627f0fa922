"""Offline calibration of the per-phase methods' default iso values.

A fair comparison needs each baseline's surface where the particles' volume ends, not
where one iso value happens to put it. :func:`calibrate_iso` builds a resting cubic
lattice (spacing d, top layer at z_top, exact positions, one phase), extracts the
method's field on the usual grid, and bisects the iso value until the mean height of the
top free surface over the central columns (linear interpolation along z, as marching
cubes places its vertices) is z_top + d/2: half a spacing beyond the outermost centres,
so the enclosed volume per unit area equals the particles' n d^3.

The anisotropic baseline cannot reach that height: its centre smoothing (Eq. 24, lambda
= 0.9 over l = 2h) pulls the top layer about 0.9 d inwards and flattens its kernels to
about 0.4 h along the normal, so even the kernels' support ends about 0.7 d short of the
target. Its calibrated value is then the floor :data:`ISO_FLOOR`, the setting that
brings its free surface (and its interfaces) as far out as a non-degenerate level can:
the most favourable choice for the baseline.

The constants below were obtained with ``calibrate_iso("symmetric")`` and
``calibrate_iso("anisotropic")`` at the defaults (h = 2d, cell size d/4, lambda = 0.9,
k_r = 4, k_s = default_k_s, k_n = 0.5, N_eps = 25); ``tests/surface/test_surface_calibration.py``
recomputes them and checks the stored values.
"""

from __future__ import annotations

import numpy as np

from ..lattice import box_lattice
from .colour_field import covering_grid, particle_volumes
from .marching import column_crossings
from .methods import mueller2003, yu_turk2013
from .methods.yu_turk2013 import default_k_s
from .params import CELL_FRACTION, ExtractParams
from .splat import splat_sparse

__all__ = ["ISO_FLOOR", "ISO_SYMMETRIC", "ISO_ANISOTROPIC", "resting_lattice", "lattice_field", "calibrate_iso"]

#: Smallest iso value the calibration returns: the level the paper's method uses at its
#: free surface (eps = 0.01). Below it the surface sits on the last percent of the kernel
#: tails, where the field is flat and the surface noisy.
ISO_FLOOR = 0.01
#: Default iso value of ``symmetric`` (Eq. 22 field, about 1 in the bulk); h = 2d, cell d/4.
ISO_SYMMETRIC = 0.58583  # calibrate_iso("symmetric") = 0.585834
#: Default iso value of ``anisotropic`` (Eqs. 24 to 32); h = 2d, cell d/4, default k's.
ISO_ANISOTROPIC = 0.01  # calibrate_iso("anisotropic") hits ISO_FLOOR (target unreachable)


def resting_lattice(n_lateral: int = 24, n_layers: int = 10, particle_diameter: float = 1.0) -> np.ndarray:
    """Cubic lattice of particles at ((i, j, k) + 1/2) d (:func:`mpfluids.lattice.box_lattice`).

    Parameters
    ----------
    n_lateral, n_layers : int
        Particles along x and y, and along z.
    particle_diameter : float
        Spacing d [m].

    Returns
    -------
    ndarray, shape (n_lateral^2 n_layers, 3), float64 [m].
    """
    return box_lattice((n_lateral, n_lateral, n_layers), particle_diameter)


def lattice_field(positions, method: str, *, particle_diameter: float, support_radius: float, cell_size: float,
                  centre_smoothing: float = 0.0, **aniso):
    """The exact per-phase field of ``method`` for one phase of particles (no iso subtracted).

    Parameters
    ----------
    positions : ndarray, shape (n, 3)
        Particle positions [m], one phase.
    method : {"symmetric", "anisotropic"}
    particle_diameter, support_radius, cell_size : float
        d, h and the grid spacing [m].
    centre_smoothing : float in [0, 1]
        ``symmetric`` only: its round kernels at Yu & Turk's smoothed centres with this lambda
        (:func:`~mpfluids.surface.methods.yu_turk2013.smoothed_centres`), the field of
        ``partition``; default 0, the original positions.
    **aniso
        lambda_, k_r, k_s [1/m^2], k_n, n_eps for ``anisotropic`` (see :class:`ExtractParams`).

    Returns
    -------
    field : ndarray of float32, shape ``grid.shape`` [1], about 1 inside.
    grid : Grid
    """
    if method not in ("symmetric", "anisotropic"):
        raise ValueError(f"method must be 'symmetric' or 'anisotropic', got {method!r}")
    params = ExtractParams.from_mapping(aniso, where="calibration")
    unused = set(aniso) - {"lambda_", "k_r", "k_s", "k_n", "n_eps"}
    if unused:
        raise ValueError(f"calibration: only lambda_, k_r, k_s, k_n, n_eps apply, got {sorted(unused)}")
    x = np.ascontiguousarray(positions, dtype=np.float64)
    phase = np.zeros(len(x), dtype=np.int64)
    k_s = default_k_s(particle_diameter, support_radius) if params.k_s is None else params.k_s
    p = dict(support_radius=float(support_radius), lambda_=float(params.lambda_), k_r=float(params.k_r),
             k_s=float(k_s), k_n=float(params.k_n), n_eps=int(params.n_eps))
    model = mueller2003 if method == "symmetric" else yu_turk2013
    centres, metric, det, extent = model.kernels(x, phase, p)
    if centre_smoothing:
        if method != "symmetric":
            raise ValueError("centre_smoothing applies to the symmetric field only")
        centres = yu_turk2013.smoothed_centres(x, support_radius=float(support_radius), lambda_=float(centre_smoothing))
    grid = covering_grid(x, centres, extent, float(cell_size))
    volumes = particle_volumes(x, support_radius)
    return splat_sparse(grid, centres, metric, det, extent, volumes).dense(), grid


def calibrate_iso(method: str, *, support_ratio: float = 2.0, cell_fraction: float = CELL_FRACTION, n_lateral: int = 24,
                  n_layers: int = 10, tol: float = 1e-6, centre_smoothing: float = 0.0, **aniso) -> float:
    """Iso value putting the flat free surface of a resting lattice half a spacing beyond its top layer.

    Parameters
    ----------
    method : {"symmetric", "anisotropic"}
    support_ratio : float
        h / d [dimensionless], default 2.
    cell_fraction : float
        Grid cell size / d [dimensionless], default 1/4.
    n_lateral, n_layers : int
        Lattice size in particles; the central columns used lie more than 2h + d from the side walls.
    tol : float
        Bisection tolerance on the iso value.
    centre_smoothing : float
        As for :func:`lattice_field`.
    **aniso
        lambda_, k_r, k_s [1/d^2], k_n, n_eps for ``anisotropic`` (see :class:`ExtractParams`).

    Returns
    -------
    float, the iso value [dimensionless].
    """
    if method not in ("symmetric", "anisotropic"):
        raise ValueError(f"method must be 'symmetric' or 'anisotropic', got {method!r}")
    d = 1.0
    h = support_ratio * d
    x = resting_lattice(n_lateral, n_layers, d)
    field, g = lattice_field(x, method, particle_diameter=d, support_radius=h, cell_size=cell_fraction * d,
                             centre_smoothing=centre_smoothing, **aniso)
    wall = 2.0 * h + d
    if n_lateral * d - 2 * wall < d:
        raise ValueError(f"n_lateral={n_lateral} leaves no central column for h/d={support_ratio}")
    xs, ys = g.axis(0), g.axis(1)
    ix = np.nonzero((xs >= wall) & (xs <= n_lateral * d - wall))[0]
    iy = np.nonzero((ys >= wall) & (ys <= n_lateral * d - wall))[0]
    # Only the upper half of the columns: the bottom free surface must not interfere.
    kz = np.nonzero(g.axis(2) >= 0.5 * n_layers * d)[0]
    cols = field[np.ix_(ix, iy, kz)].reshape(-1, kz.size).astype(np.float64)
    z = g.axis(2)[kz]
    target = n_layers * d  # top centres at (n_layers - 1/2) d, plus d/2
    def mean_height(iso):
        return np.nanmean(column_crossings(cols - iso, z))

    if mean_height(ISO_FLOOR) < target:
        # Not reachable: the method's surface stays inside the target for every iso.
        return ISO_FLOOR
    lo, hi = ISO_FLOOR, 0.999
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        # Higher iso -> lower surface.
        if mean_height(mid) > target:
            lo = mid
        else:
            hi = mid
    return float(0.5 * (lo + hi))
