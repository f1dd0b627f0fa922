"""Yu & Turk 2013: anisotropic kernels (the paper's Eqs. 24 to 32; with all-phase neighbours, 33 to 36).

For every particle i, with neighbour radius l = 2h and weights
w_ij = 1 - (|x_i - x_j| / l)^3 inside l (Eq. 28):

- weighted mean xw_i = sum_j w_ij x_j / sum_j w_ij (Eq. 27),
- smoothed centre xbar_i = (1 - lambda) x_i + lambda xw_i (Eq. 24),
- covariance C_i = sum_j w_ij (x_j - xw_i)(x_j - xw_i)^T / sum_j w_ij (Eq. 26),
- C_i = R Sigma R^T with sigma_1 >= sigma_2 >= sigma_3 (Eq. 29),
- Sigma~ = k_s diag(sigma_1, max(sigma_2, sigma_1/k_r), max(sigma_3, sigma_1/k_r)) when the
  particle has more than N_eps neighbours, else k_n I (Eqs. 30, 31),
- G_i = (1/h) R Sigma~^-1 R^T (Eq. 32), kernel W(r, G) = det(G) P(|G r|) (Eq. 25).

``neighbours="same_phase"`` runs every sum over particles of the particle's own phase
(the per-phase baseline, Eqs. 24 to 32); ``"all_phases"`` runs them over neighbours of
every phase (the paper's Eqs. 33 to 36), so that a particle at a liquid-liquid
interface is an interior particle with a round kernel.

Choices where the paper is loose (docs/method.md, "`anisotropic`"): the neighbour
count N includes the particle itself; the smoothing of Eq. 24 is applied to every
particle, isolated or not; and the default k_s is the reciprocal of sigma_1 of a fully
surrounded particle of a cubic lattice (:func:`default_k_s`), which makes G = I/h in the
bulk (the paper's k_s = 1400 is that constant in its own, unstated, units).

The per-phase field from these kernels (Eq. 25) is the colour field of
:func:`mpfluids.surface.methods.mueller2003.fields` with G_j in place of I/h.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba as nb
import numpy as np

from ...grid import bounding_box
from ...neighbours import (REACH, CellGrid, assign_cells, counting_sort, gather_run, near_in_run, point_cell,
                           run_buffers, run_capacity, sorted_columns)
from ...parallel import GRAIN_PARTICLES, for_chunks
from ..colour_field import check_positions
from ..eigen3 import jacobi_eigen3
from ..params import ExtractParams
from ..result import SurfaceResult
from . import mueller2003
from .kernel_fields import extract_with

__all__ = ["AnisotropicKernels", "anisotropic_kernels", "smoothed_centres", "default_k_s", "NEIGHBOURS", "kernels", "extract"]

NEIGHBOURS = ("same_phase", "all_phases")


def default_k_s(particle_diameter: float, support_radius: float) -> float:
    """k_s [1/m^2] such that k_s sigma_1 = 1 for a fully surrounded particle of a cubic lattice.

    Parameters
    ----------
    particle_diameter : float
        Lattice spacing d [m], positive.
    support_radius : float
        h [m], positive; the neighbour radius is l = 2h.

    Returns
    -------
    float [1/m^2].

    sigma_1 is the largest eigenvalue of the weighted covariance (Eq. 26) of a particle
    of a cubic lattice of spacing ``particle_diameter`` with neighbour radius
    l = 2 ``support_radius``; by symmetry all three eigenvalues are equal. With this
    k_s, Sigma~ = I and G = I/h in the bulk (docs/method.md, "`anisotropic`": k_s sigma_1 about 1).

    For h = 2d this gives k_s d^2 = 0.4151 (k_s = 41.51 m^-2 at d = 0.1 m).
    """
    if not particle_diameter > 0 or not support_radius > 0:
        raise ValueError("particle_diameter and support_radius must be positive [m], "
                         f"got {particle_diameter!r}, {support_radius!r}")
    d, l = float(particle_diameter), 2.0 * float(support_radius)
    n = int(math.ceil(l / d)) + 1
    ax = np.arange(-n, n + 1) * d
    gx, gy, gz = np.meshgrid(ax, ax, ax, indexing="ij")
    r = np.sqrt(gx**2 + gy**2 + gz**2)
    w = np.where(r < l, 1.0 - (r / l) ** 3, 0.0)
    sigma = np.sum(w * gx**2) / np.sum(w)
    return float(1.0 / sigma)




@dataclass
class AnisotropicKernels:
    """Per-particle anisotropic kernels, in the caller's particle order.

    Attributes
    ----------
    centres : ndarray, shape (n, 3) [m]
        Smoothed kernel centres xbar_i (Eqs. 24, 33).
    G : ndarray, shape (n, 3, 3) [1/m]
        Kernel matrices (Eqs. 32, 36), symmetric positive definite.
    metric : ndarray, shape (n, 6) [1/m^2]
        Upper triangle (00, 01, 02, 11, 12, 22) of G^T G, for the splatting kernel.
    det : ndarray, shape (n,) [1/m^3]
        det(G).
    extent : ndarray, shape (n, 3) [m]
        Half extent of the support ellipsoid |G r| <= 1 along x, y, z.
    n_neighbours : ndarray of int64, shape (n,)
        N, the number of neighbours within l = 2h (the particle included).
    """

    centres: np.ndarray
    G: np.ndarray
    metric: np.ndarray
    det: np.ndarray
    extent: np.ndarray
    n_neighbours: np.ndarray


@nb.njit(cache=True, inline="always")
def _weighted_neighbours(i, x0, x1, x2, end, cell_start, origin, inv_cell, dims, l, run_c, m, g0, g1, g2, gx, r2,
                         near, w):
    """Particle i's neighbours within l by the gathered search of its cell (cells of l / REACH;
    the cell's candidates gathered into ``g*`` when i starts a new cell, ``run_c`` and ``m`` the
    cell and candidate count gathered last) and their weights 1 - (r/l)^3 (Eqs. 28, 35) into
    ``w``, in the order of the cell search. Returns ``(cnt, run_c, m)``: ``near[:cnt]`` indexes
    ``g*``."""
    xi0, xi1, xi2 = x0[i], x1[i], x2[i]
    cx, cy, cz = point_cell(xi0, xi1, xi2, origin, inv_cell, dims)
    c = cx + dims[0] * (cy + dims[1] * cz)
    if c != run_c:  # a run of one cell: its particles share the whole block
        run_c = c
        m = gather_run(x0, x1, x2, cell_start, origin, inv_cell, dims, i, end, cx, cy, cz, 1, REACH, l,
                       g0, g1, g2, gx, False)[0]
    cnt = near_in_run(xi0, xi1, xi2, cx, REACH, l, g0, g1, g2, gx, False, m, r2, near, w)
    for t in range(cnt):  # vectorised: the square roots and divisions of the weights
        q = math.sqrt(w[t]) / l
        w[t] = 1.0 - q * q * q
    return cnt, run_c, m


@nb.njit(cache=True, nogil=True)
def _kernels(beg, end, x0, x1, x2, dest, cell_start, origin, inv_cell, dims, h, lam, k_r, k_s, k_n, n_eps, cap,
             centres, gmat, metric, det, ext, nn):
    """Per particle i (cell-sorted ``x0, x1, x2``, cells of l / REACH): the weighted mean and
    covariance of its neighbours within l = 2h in one pass (Eqs. 26 to 28, 34, 35), by the
    gathered search of one cell's particles, then G; into row ``dest[i]`` of the outputs.

    The sums run over offsets d = x_j - x_i (which keeps them well conditioned) in the order
    of the cell search, the order of the row search they replaced (bit-identical)."""
    l = 2.0 * h
    g0, g1, g2, gx, r2, near, w = run_buffers(cap, False)  # untagged: the run is one cell
    a = np.empty((3, 3))
    r = np.empty((3, 3))
    run_c = -1
    m = 0
    for i in range(beg, end):  # of x0.shape[0], in chunks (for_chunks)
        cnt, run_c, m = _weighted_neighbours(i, x0, x1, x2, end, cell_start, origin, inv_cell, dims, l, run_c, m,
                                             g0, g1, g2, gx, r2, near, w)
        xi0, xi1, xi2 = x0[i], x1[i], x2[i]
        wk = w[:cnt]
        sw = 0.0
        m0 = 0.0
        m1 = 0.0
        m2 = 0.0
        s00 = 0.0
        s01 = 0.0
        s02 = 0.0
        s11 = 0.0
        s12 = 0.0
        s22 = 0.0
        for t in range(cnt):
            j = near[t]
            wt = wk[t]
            d0 = g0[j] - xi0
            d1 = g1[j] - xi1
            d2 = g2[j] - xi2
            sw += wt
            m0 += wt * d0
            m1 += wt * d1
            m2 += wt * d2
            s00 += wt * d0 * d0
            s01 += wt * d0 * d1
            s02 += wt * d0 * d2
            s11 += wt * d1 * d1
            s12 += wt * d1 * d2
            s22 += wt * d2 * d2
        m0 /= sw  # weighted mean offset (Eqs. 27, 33)
        m1 /= sw
        m2 /= sw
        # Weighted covariance about the weighted mean (Eqs. 26, 34).
        a[0, 0] = s00 / sw - m0 * m0
        a[0, 1] = s01 / sw - m0 * m1
        a[0, 2] = s02 / sw - m0 * m2
        a[1, 1] = s11 / sw - m1 * m1
        a[1, 2] = s12 / sw - m1 * m2
        a[2, 2] = s22 / sw - m2 * m2
        a[1, 0] = a[0, 1]
        a[2, 0] = a[0, 2]
        a[2, 1] = a[1, 2]
        jacobi_eigen3(a, r)  # Eq. 29
        # Order the eigenpairs so that sigma_1 >= sigma_2 >= sigma_3.
        i0, i1, i2 = 0, 1, 2
        if a[i0, i0] < a[i1, i1]:
            i0, i1 = i1, i0
        if a[i1, i1] < a[i2, i2]:
            i1, i2 = i2, i1
        if a[i0, i0] < a[i1, i1]:
            i0, i1 = i1, i0
        if cnt > n_eps:  # Eq. 31
            s1 = a[i0, i0]
            sg0 = k_s * s1
            sg1 = k_s * max(a[i1, i1], s1 / k_r)
            sg2 = k_s * max(a[i2, i2], s1 / k_r)
        else:
            sg0 = k_n
            sg1 = k_n
            sg2 = k_n
        o = dest[i]
        # G = (1/h) R Sigma~^-1 R^T (Eq. 32), M = G^T G, G^-1 = h R Sigma~ R^T.
        for p in range(3):
            for q in range(3):
                r0 = r[p, i0] * r[q, i0]
                r1 = r[p, i1] * r[q, i1]
                r2_ = r[p, i2] * r[q, i2]
                gmat[o, p, q] = (r0 / sg0 + r1 / sg1 + r2_ / sg2) / h
                if p <= q:
                    metric[o, p * 3 + q - (p * (p + 1)) // 2] = (r0 / (sg0 * sg0) + r1 / (sg1 * sg1)
                                                                  + r2_ / (sg2 * sg2)) / (h * h)
        det[o] = 1.0 / (h * h * h * sg0 * sg1 * sg2)
        for p in range(3):
            ext[o, p] = h * math.sqrt((r[p, i0] * sg0) ** 2 + (r[p, i1] * sg1) ** 2 + (r[p, i2] * sg2) ** 2)
        centres[o, 0] = xi0 + lam * m0  # Eq. 24: (1 - lambda) x_i + lambda xw_i
        centres[o, 1] = xi1 + lam * m1
        centres[o, 2] = xi2 + lam * m2
        nn[o] = cnt


def anisotropic_kernels(positions, phase, *, support_radius: float, particle_diameter: float | None = None,
                        neighbours: str = "same_phase", lambda_: float = ExtractParams.lambda_,
                        k_r: float = ExtractParams.k_r, k_s: float | None = ExtractParams.k_s,
                        k_n: float = ExtractParams.k_n, n_eps: int = ExtractParams.n_eps) -> AnisotropicKernels:
    """Smoothed centres and kernel matrices G of every particle (Eqs. 24 to 32; 33 to 36).

    Parameters
    ----------
    positions : array_like, shape (n, 3)
        Particle positions [m].
    phase : array_like of int, shape (n,)
        Phase index of each particle.
    support_radius : float
        Kernel support radius h [m]; the neighbour radius is l = 2h (Eq. 28).
    particle_diameter : float, optional
        Particle spacing d [m]; needed only when ``k_s`` is None.
    neighbours : {"same_phase", "all_phases"}
        Which neighbours enter the sums: the particle's own phase (Yu & Turk per
        phase) or every phase (the paper's Eqs. 33 to 36).
    lambda_ : float in [0, 1]
        Centre smoothing weight lambda of Eq. 24 [dimensionless], default 0.9.
    k_r : float >= 1
        Largest allowed ratio sigma_1 / sigma_k (Eq. 31) [dimensionless], default 4.
    k_s : float > 0, optional
        Covariance scale of Eq. 31 [1/m^2]; default :func:`default_k_s` (G = I/h in the bulk).
    k_n : float > 0
        Sigma~ = k_n I of particles with at most ``n_eps`` neighbours [dimensionless], default 0.5.
    n_eps : int >= 0
        Neighbour-count threshold N_eps of Eq. 31, default 25.

    Returns
    -------
    AnisotropicKernels
    """
    x = check_positions(positions)
    ph = np.ascontiguousarray(phase, dtype=np.int64)
    if ph.shape != (x.shape[0],):
        raise ValueError(f"phase must have shape ({x.shape[0]},), got {ph.shape}")
    if neighbours not in NEIGHBOURS:
        raise ValueError(f"neighbours must be one of {NEIGHBOURS}, got {neighbours!r}")
    if not support_radius > 0:
        raise ValueError(f"support_radius must be positive [m], got {support_radius!r}")
    if not 0.0 <= lambda_ <= 1.0:
        raise ValueError(f"lambda_ must lie in [0, 1], got {lambda_!r}")
    if not k_r >= 1.0:
        raise ValueError(f"k_r must be >= 1, got {k_r!r}")
    if k_s is None:
        if particle_diameter is None:
            raise ValueError("particle_diameter is needed to compute the default k_s")
        k_s = default_k_s(particle_diameter, support_radius)
    if not k_s > 0:
        raise ValueError(f"k_s must be positive [1/m^2], got {k_s!r}")
    if not k_n > 0:
        raise ValueError(f"k_n must be positive, got {k_n!r}")
    if int(n_eps) != n_eps or n_eps < 0:
        raise ValueError(f"n_eps must be a non-negative integer, got {n_eps!r}")
    n = x.shape[0]
    out = AnisotropicKernels(np.empty((n, 3)), np.empty((n, 3, 3)), np.empty((n, 6)), np.empty(n),
                             np.empty((n, 3)), np.empty(n, dtype=np.int64))
    if n == 0:
        return out
    h = float(support_radius)
    cg = CellGrid.covering(*bounding_box(x), 2.0 * h / REACH)
    # Same-phase neighbours: each phase's particles cell-sorted alone on the one grid. The
    # counting sort is stable, so a particle's same-phase neighbours come in the order of the
    # all-particle search (same sums), and its gathered candidates are its own phase's only.
    groups = [None] if neighbours == "all_phases" else [np.flatnonzero(ph == v) for v in np.unique(ph)]
    for idx in groups:
        xp = x if idx is None else x[idx]
        order, cell_start = counting_sort(assign_cells(xp, cg), cg)
        xt = sorted_columns(xp, order)  # cell-sorted, one contiguous array per axis
        for_chunks(_kernels, xp.shape[0], xt[0], xt[1], xt[2], order if idx is None else idx[order], cell_start,
                   cg.origin, 1.0 / cg.cell_size, cg.dims, h, float(lambda_), float(k_r), float(k_s), float(k_n),
                   int(n_eps), run_capacity(cell_start, cg, reach=REACH, run_cells=1), out.centres, out.G, out.metric,
                   out.det, out.extent, out.n_neighbours, grain=GRAIN_PARTICLES)
    return out


@nb.njit(cache=True, nogil=True)
def _smoothed_centres(beg, end, x0, x1, x2, order, cell_start, origin, inv_cell, dims, l, lam, cap, centres):
    """Eqs. 24, 27 alone: _kernels' weighted mean (the same sums in the same order), by the
    gathered search of one cell's particles (cells of l / REACH), into ``centres[order[i]]``."""
    g0, g1, g2, gx, r2, near, w = run_buffers(cap, False)  # untagged: the run is one cell
    run_c = -1
    m = 0
    for i in range(beg, end):  # of x0.shape[0], in chunks (for_chunks)
        k, run_c, m = _weighted_neighbours(i, x0, x1, x2, end, cell_start, origin, inv_cell, dims, l, run_c, m,
                                           g0, g1, g2, gx, r2, near, w)
        xi0, xi1, xi2 = x0[i], x1[i], x2[i]
        wk = w[:k]
        sw = 0.0
        m0 = 0.0
        m1 = 0.0
        m2 = 0.0
        for t in range(k):
            j = near[t]
            sw += wk[t]
            m0 += wk[t] * (g0[j] - xi0)
            m1 += wk[t] * (g1[j] - xi1)
            m2 += wk[t] * (g2[j] - xi2)
        o = order[i]
        centres[o, 0] = xi0 + lam * (m0 / sw)
        centres[o, 1] = xi1 + lam * (m1 / sw)
        centres[o, 2] = xi2 + lam * (m2 / sw)


def smoothed_centres(positions, *, support_radius: float, lambda_: float = ExtractParams.lambda_) -> np.ndarray:
    """Smoothed centres xbar_i = (1 - lambda) x_i + lambda xw_i over every particle (Eqs. 24, 27).

    The centres of :func:`anisotropic_kernels` with ``neighbours="all_phases"``, without its
    covariances: weights w_ij = 1 - (|x_i - x_j| / l)^3 within l = 2h.

    Parameters
    ----------
    positions : array_like, shape (n, 3)
        Particle positions [m] (every phase).
    support_radius : float
        h [m], positive.
    lambda_ : float in [0, 1]
        Smoothing weight [dimensionless].

    Returns
    -------
    ndarray float64, shape (n, 3) [m].
    """
    x = check_positions(positions)
    if not support_radius > 0:
        raise ValueError(f"support_radius must be positive [m], got {support_radius!r}")
    if not 0.0 <= lambda_ <= 1.0:
        raise ValueError(f"lambda_ must lie in [0, 1], got {lambda_!r}")
    n = x.shape[0]
    out = np.empty((n, 3))
    if n == 0:
        return out
    l = 2.0 * float(support_radius)
    cg = CellGrid.covering(*bounding_box(x), l / REACH)
    order, cell_start = counting_sort(assign_cells(x, cg), cg)
    xt = sorted_columns(x, order)  # cell-sorted, one contiguous array per axis
    for_chunks(_smoothed_centres, n, xt[0], xt[1], xt[2], order, cell_start, cg.origin, 1.0 / cg.cell_size, cg.dims,
               l, float(lambda_), run_capacity(cell_start, cg, reach=REACH, run_cells=1), out, grain=GRAIN_PARTICLES)
    return out


def kernels(positions, phase, p: dict, *, neighbours: str = "same_phase"):
    """Anisotropic kernel data of every particle (Eqs. 24 to 32; ``neighbours="all_phases"``: 33 to 36).

    Parameters
    ----------
    positions : ndarray, shape (n, 3), float64
        Particle positions [m].
    phase : ndarray of int64, shape (n,)
        Phase of each particle.
    p : dict
        Resolved parameters: support_radius [m], lambda_, k_r, k_s [1/m^2], k_n, n_eps.
    neighbours : {"same_phase", "all_phases"}
        Which neighbours enter the sums (see :func:`anisotropic_kernels`).

    Returns
    -------
    centres, metric, det, extent : ndarray, shapes (n, 3), (n, 6), (n,), (n, 3), float64
        Kernel data for :mod:`mpfluids.surface.splat` [m, 1/m^2, 1/m^3, m].
    """
    ak = anisotropic_kernels(positions, phase, support_radius=p["support_radius"], neighbours=neighbours,
                             lambda_=p["lambda_"], k_r=p["k_r"], k_s=p["k_s"], k_n=p["k_n"], n_eps=p["n_eps"])
    return ak.centres, ak.metric, ak.det, ak.extent


def extract(positions, phase, rest_density, p: dict, *, compute_meshes: bool = True) -> SurfaceResult:
    """The ``anisotropic`` method: these kernels over each phase's own particles, the colour
    field of :func:`.mueller2003.fields` (Eq. 25) per phase (protocol as :func:`.mueller2003.extract`)."""
    return extract_with("anisotropic", kernels, mueller2003.fields, positions, phase, rest_density, p,
                        compute_meshes=compute_meshes)
