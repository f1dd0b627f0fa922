"""Number density, modified and standard density, Tait pressure (paper Eqs. 3, 4, 7-10).

- Number density (Eq. 7): delta_i = sum_j W_ij over fluid neighbours of every phase,
  i included, plus the boundary's (V_b / V0) W_ib.
- Modified density (Eq. 8): rho'_i = m_i delta_i; volume (Eq. 9) V_i = 1 / delta_i.
- Standard density (Eq. 3): rho_i = sum_j m_j W_ij, boundary as rho0_i V_b W_ib; V_i = m_i / rho_i.
- Tait (Eqs. 4, 10): p_i = B_k ((rho_i / rho0_k)^gamma - 1), B_k = rho0_k c_s^2 / gamma, with
  negative pressures clamped to zero (the usual WCSPH choice at a free surface).

The masses m_k = rho0_k / delta_lattice make a particle at rest lattice spacing have
rho' = rho0 exactly (docs/method.md, "Number density and the modified density").
"""

from __future__ import annotations

import numba as nb
import numpy as np

from ..kernels import cubic_pair, lattice_number_density
from ..neighbours import REACH, CellGrid, assign_cells, counting_sort
from ..parallel import sized_kernel
from ..particles import check_particle_arrays
from .verlet import NEIGHBOUR_SLOTS, CandidateLists, boundary_pair_at, boundary_near, pair_at

__all__ = ["densities_both"]

#: LLVM flags of the neighbour-pair passes: FMA contraction and x / y as x * (1 / y) where
#: y is loop-invariant (7-16% faster). Deterministic like any compiled code (the bits do not
#: depend on the thread count); no reassociation, so the sums keep the order of the lists,
#: and NaN/inf keep their meaning for the stability checks.
PAIR_FASTMATH = {"arcp", "contract"}

@nb.njit(cache=True, inline="always")
def _power(x, gamma):
    """x ** gamma, by three multiplications for the usual gamma = 7 (pow() took 7% of the density pass)."""
    if gamma == 7.0:
        x2 = x * x
        x3 = x2 * x
        return x3 * x3 * x
    return x ** gamma


@sized_kernel(cache=True, fastmath=PAIR_FASTMATH)
def _density_pass(n, x, phase, cand, cand_count, bx, bvol, bstart, bcand, h, mass, rest_density, tait_b, gamma,
                  delta_lattice, modified, delta, density, volume, pressure, bgrad, nbr, nbr_count, pair_g, mixed):
    """Fill delta, density (the model's), volume and clamped pressure of the first n particles,
    the boundary's kernel gradient sum, and the fluid neighbour list with its kernel
    gradients, which the later passes of the step reuse.

    Candidates come from the step's lists (:class:`mpfluids.sph.verlet.CandidateLists`):
    fluid ``cand[i, :cand_count[i]]`` and boundary ``bcand[bstart[i]:bstart[i + 1]]``,
    indices into ``x`` and ``bx``. ``bgrad[i]`` receives sum_b V_b grad W_ib [1/m], which
    the force pass scales by the particle's own pressure (the boundary term needs nothing
    else of the step).

    ``nbr[i, :nbr_count[i]]`` receives the fluid neighbours j with |x_ij| < h (i itself
    included), in the order of the candidates, and ``pair_g`` (float32, the shape of
    ``nbr``) their dW/dr / r (0 for r = 0, so grad W_ij = pair_g x_ij): each pair's kernel
    gradient is evaluated once a step. W_ij is not kept: only the colour of particles at an
    interface needs it again, and storing it for every pair cost more memory traffic than
    recomputing it there. ``nbr_count[i]`` counts them all, also beyond ``nbr.shape[1]``
    (then the caller must widen both and call again).
    ``mixed[i]`` (uint8) receives 1 where a fluid neighbour is of another phase than i: the
    colour and normal passes skip the neighbour sums where the result is known without
    them. Each iteration writes only particle i.
    """
    h2 = h * h
    stride = nbr.shape[1]
    for i in nb.prange(n):
        xi = x[i, 0], x[i, 1], x[i, 2]
        sum_w = 0.0
        sum_mw = 0.0
        count = 0
        ki = phase[i]
        other = 0
        for a in range(cand_count[i]):
            j, _, _, _, r2 = pair_at(xi, x, cand, i, a)
            if r2 < h2:
                w, g = cubic_pair(r2, h)
                kj = phase[j]
                sum_w += w
                sum_mw += mass[kj] * w
                if kj != ki:
                    other = 1
                if count < stride:
                    nbr[i, count] = j
                    pair_g[i, count] = g
                count += 1
        nbr_count[i] = count
        mixed[i] = other
        sum_bw = 0.0
        b0 = 0.0
        b1 = 0.0
        b2 = 0.0
        for a in range(bstart[i], bstart[i + 1]):
            b, d0, d1, d2, r2 = boundary_pair_at(xi, bx, bcand, a)
            if r2 < h2:
                w, g = cubic_pair(r2, h)
                sum_bw += bvol[b] * w
                if r2 > 0.0:
                    c = bvol[b] * g
                    b0 += c * d0
                    b1 += c * d1
                    b2 += c * d2
        bgrad[i, 0] = b0
        bgrad[i, 1] = b1
        bgrad[i, 2] = b2
        k = phase[i]
        dl = sum_w + delta_lattice * sum_bw
        delta[i] = dl
        if modified:
            rho = mass[k] * dl  # Eq. 8
        else:
            rho = sum_mw + mass[k] * delta_lattice * sum_bw  # Eq. 3, boundary mirrors rho0_i
        density[i] = rho
        volume[i] = mass[k] / rho
        p = tait_b[k] * (_power(rho / rest_density[k], gamma) - 1.0)
        pressure[i] = p if p > 0.0 else 0.0


def _check_particles(positions, phase, rest_density):
    """Validated float64 (n, 3) positions, int32 (n,) phases in 0 .. n_phases - 1, positive densities."""
    x, ph, rho0 = check_particle_arrays(positions, phase, rest_density)
    return x, ph.astype(np.int32), rho0


def _sorted_densities(x, phase, rest_density, d, h, boundary_positions, boundary_volumes, *, modified, tait_b,
                      gamma):
    """Cell-sort checked particles (and boundary) on cells of h / REACH and run :func:`_density_pass`.

    Returns a dict of the sorted state: ``order`` (sorted slot -> input index), ``x``,
    ``phase``, ``grid``, ``bx``, ``bv``, ``bcs``, ``mass``, ``delta_lattice`` and the
    pass's ``delta``, ``density``, ``volume``, ``pressure``, ``bgrad``, ``nbr``,
    ``nbr_count``, ``pair_g``, ``mixed``.
    """
    bxp = np.zeros((0, 3)) if boundary_positions is None else np.ascontiguousarray(boundary_positions, float)
    bv = np.zeros(0) if boundary_volumes is None else np.ascontiguousarray(boundary_volumes, float)
    if bxp.ndim != 2 or bxp.shape[1] != 3 or bv.shape != (bxp.shape[0],):
        raise ValueError(f"boundary_positions must be (nb, 3) and boundary_volumes (nb,), got {bxp.shape}, {bv.shape}")
    allp = np.vstack([x, bxp]) if len(bxp) else x
    grid = CellGrid.covering(allp.min(axis=0), allp.max(axis=0), h / REACH)
    order, cs = counting_sort(assign_cells(x, grid), grid)
    border, bcs = counting_sort(assign_cells(bxp, grid), grid) if len(bxp) else \
        (np.zeros(0, np.int64), np.zeros(grid.n_cells + 1, np.int64))
    dlat = lattice_number_density(d, h)
    n = len(x)
    st = dict(order=order, x=x[order], phase=phase[order], grid=grid, bx=bxp[border], bv=bv[border], bcs=bcs,
              mass=rest_density / dlat, delta_lattice=dlat)
    lists = CandidateLists(n, NEIGHBOUR_SLOTS)
    lists.build(n, st["x"], cs, grid, st["bx"], bcs, boundary_near(bcs, grid), h)
    st.update((k, np.empty(n)) for k in ("delta", "density", "volume", "pressure"))
    st["bgrad"] = np.empty((n, 3))
    st["nbr_count"] = np.empty(n, np.int32)
    slots = lists.fluid.shape[1]  # never fewer than the candidates
    st["nbr"] = np.empty((n, slots), np.int32)
    st["pair_g"] = np.empty((n, slots), np.float32)
    st["mixed"] = np.empty(n, np.uint8)
    _density_pass(n, st["x"], st["phase"], lists.fluid, lists.fluid_count, st["bx"], st["bv"], lists.boundary_start,
                  lists.boundary, h, st["mass"], rest_density, tait_b, gamma, dlat, modified, st["delta"],
                  st["density"], st["volume"], st["pressure"], st["bgrad"], st["nbr"], st["nbr_count"],
                  st["pair_g"], st["mixed"])
    return st


def densities_both(positions, phase, rest_density, *, particle_diameter, support_radius,
                   boundary_positions=None, boundary_volumes=None):
    """Modified (Eq. 8) and standard (Eq. 3) density of every particle, for Figure 2.

    Parameters
    ----------
    positions : array_like of float, shape (n, 3)
        Particle centres [m].
    phase : array_like of int, shape (n,)
        Phase index of each particle, 0 .. n_phases - 1.
    rest_density : array_like of float, shape (n_phases,)
        rho0 of each phase [kg/m^3]; the masses are rho0 / delta_lattice (Eq. 7).
    particle_diameter : float, keyword-only
        Lattice spacing d [m].
    support_radius : float, keyword-only
        Kernel support h [m].
    boundary_positions : array_like of float, shape (nb, 3), optional, keyword-only
        Akinci boundary particles [m].
    boundary_volumes : array_like of float, shape (nb,), optional, keyword-only
        Their volumes V_b [m^3] (:func:`mpfluids.sph.boundary.boundary_volumes`).

    Returns
    -------
    modified, standard : ndarray of float64, shape (n,)
        Densities [kg/m^3], in the input order.
    """
    x, phase, rest_density = _check_particles(positions, phase, rest_density)
    h, d = float(support_radius), float(particle_diameter)
    if not (h > 0 and d > 0):
        raise ValueError(f"particle_diameter and support_radius must be positive [m], got {d}, {h}")
    tait_b = np.ones_like(rest_density)  # pressures are not wanted here
    out = {}
    for model, flag in (("modified", True), ("standard", False)):
        st = _sorted_densities(x, phase, rest_density, d, h, boundary_positions, boundary_volumes, modified=flag,
                               tait_b=tait_b, gamma=7.0)
        res = np.empty(len(x))
        res[st["order"]] = st["density"]
        out[model] = res
    return out["modified"], out["standard"]
