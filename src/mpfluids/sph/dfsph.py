"""DFSPH (Bender & Koschier 2015, 2017) on the modified (number) density model.

The constraint acts on the number density delta_i = sum_j W_ij + delta_lattice sum_b V_b W_ib
(paper Eq. 7 with the Akinci boundary): rho'_i / rho0_k = delta_i / delta_lattice (Eqs. 8, 9),
so the solve is phase-agnostic and the density jump at an interface stays sharp; the phase
enters only through the mass in a = F / m. With pi_i = p_i V_i^2 = p_i / delta_i^2, the
pressure force is the one of the WCSPH path (Eq. 17 and the mirrored wall term):

    F_i = -sum_j (pi_i + pi_j) grad W_ij - c_b pi_i G^b_i,   G^b_i = delta_lattice sum_b V_b grad W_ib

(antisymmetric in i, j: momentum conserving; c_b = 2 as in :mod:`mpfluids.sph.forces`).

- Divergence solve (BK17 Algorithm 2), velocity level, unknown phi = pi dt >= 0:
  w_i = v_i - (1/m_i) [sum_j (phi_i + phi_j) grad W_ij + c_b phi_i G^b_i], and the rate
  Ddelta_i/Dt = sum_j (w_i - w_j) . grad W_ij + w_i . G^b_i is driven to <= 0 where particle
  i has at least 20 neighbours (fluid and boundary).
- Constant-density solve (BK17 Algorithm 3), position level, unknown psi = pi dt^2 >= 0:
  u_i = dt v*_i - (1/m_i) [sum_j (psi_i + psi_j) grad W_ij + c_b psi_i G^b_i] (v* after the
  non-pressure forces), the linearised delta_i(t + dt) = delta_i + sum_j (u_i - u_j) . grad W_ij
  + u_i . G^b_i is driven to <= delta_lattice; then x += u, v = u / dt.
- Both by relaxed Jacobi, kappa_i <- max(0, kappa_i + omega alpha_i r_i), with the exact
  diagonal of the multiphase system (BK17 Eq. 11 with unequal masses):
  1/alpha_i = (G^f_i + c_b G^b_i) . (G^f_i + G^b_i) / m_i + sum_j |grad W_ij|^2 / m_j,
  G^f_i = sum_j grad W_ij.

Each kernel writes only particle i with the neighbour list's order, and the reductions that
steer the iteration (max, sum) are numpy's over the arrays the kernels wrote (serial, fixed
order): bitwise the same with any thread count.
"""

from __future__ import annotations

import numba as nb

from ..neighbours import offset
from .density import PAIR_FASTMATH

__all__ = ["C_B", "OMEGA", "MIN_NEIGHBOURS"]

#: Wall pressure mirror factor (p_b = p_i, V_b' = V_i: the WCSPH force's 2).
C_B = 2.0
#: Jacobi relaxation (as SPlisHSPlasH and IISPH).
OMEGA = 0.5
#: Neighbours (fluid and boundary, i excluded) below which a particle gets no divergence source.
MIN_NEIGHBOURS = 20
#: 1/alpha below this fraction of its lattice value: an isolated particle, alpha = 0.
ALPHA_FLOOR = 1e-9


@nb.njit(cache=True, parallel=True, fastmath=PAIR_FASTMATH)
def _alpha_pass(n, x, phase, inv_mass, nbr, nbr_count, pair_g, bgrad, bx, bstart, bcand, h, delta_lattice, c_b,
                den_floor, alpha, active):
    """alpha_i (the inverse diagonal, 0 for an isolated particle) and the divergence activity flag.

    ``nbr``/``nbr_count``/``pair_g``/``bgrad``: the step's lists from ``_density_pass``
    (grad W_ij = pair_g x_ij, 0 for i itself); ``bcand[bstart[i]:bstart[i + 1]]`` the
    boundary candidates (counted within h for ``active``).
    """
    h2 = h * h
    for i in nb.prange(n):
        xi0 = x[i, 0]
        xi1 = x[i, 1]
        xi2 = x[i, 2]
        g0 = 0.0
        g1 = 0.0
        g2 = 0.0
        s2 = 0.0
        for a in range(nbr_count[i]):
            j = nbr[i, a]
            d0, d1, d2, r2 = offset(xi0, xi1, xi2, x, j)
            g = pair_g[i, a]
            g0 += g * d0
            g1 += g * d1
            g2 += g * d2
            s2 += (g * g * r2) * inv_mass[phase[j]]
        within = 0
        for a in range(bstart[i], bstart[i + 1]):
            if offset(xi0, xi1, xi2, bx, bcand[a])[3] < h2:
                within += 1
        b0 = delta_lattice * bgrad[i, 0]
        b1 = delta_lattice * bgrad[i, 1]
        b2 = delta_lattice * bgrad[i, 2]
        den = ((g0 + c_b * b0) * (g0 + b0) + (g1 + c_b * b1) * (g1 + b1) + (g2 + c_b * b2) * (g2 + b2)) \
            * inv_mass[phase[i]] + s2
        alpha[i] = 1.0 / den if den > den_floor else 0.0
        active[i] = 1 if nbr_count[i] - 1 + within >= MIN_NEIGHBOURS else 0


@nb.njit(cache=True, parallel=True, fastmath=PAIR_FASTMATH)
def _impulse_pass(n, x, phase, inv_mass, nbr, nbr_count, pair_g, bgrad, wall, kappa, base, scale, out):
    """out_i = scale base_i - (1/m_i) [sum_j (kappa_i + kappa_j) grad W_ij + wall kappa_i bgrad_i].

    ``wall`` = c_b delta_lattice. Divergence: kappa = phi, base = v, scale = 1 (out = w);
    density: kappa = psi, base = v*, scale = dt (out = u).
    """
    for i in nb.prange(n):
        xi0 = x[i, 0]
        xi1 = x[i, 1]
        xi2 = x[i, 2]
        ki = kappa[i]
        s0 = 0.0
        s1 = 0.0
        s2 = 0.0
        for a in range(nbr_count[i]):
            j = nbr[i, a]
            d0, d1, d2, r2 = offset(xi0, xi1, xi2, x, j)
            c = (ki + kappa[j]) * pair_g[i, a]
            s0 += c * d0
            s1 += c * d1
            s2 += c * d2
        c = wall * ki
        s0 += c * bgrad[i, 0]
        s1 += c * bgrad[i, 1]
        s2 += c * bgrad[i, 2]
        im = inv_mass[phase[i]]
        out[i, 0] = scale * base[i, 0] - im * s0
        out[i, 1] = scale * base[i, 1] - im * s1
        out[i, 2] = scale * base[i, 2] - im * s2


@nb.njit(cache=True, parallel=True, fastmath=PAIR_FASTMATH)
def _jacobi_pass(n, x, nbr, nbr_count, pair_g, bgrad, delta_lattice, delta, is_density, alpha, active, u, kappa,
                 kappa_next, omega, resid, lcp):
    """One relaxed Jacobi update from the residual of the current unknown.

    r_i = sum_j (u_i - u_j) . grad W_ij + u_i . G^b_i, plus delta_i - delta_lattice when
    ``density`` (the linearised compression at t + dt; u a displacement), else the rate
    (u a velocity; only ``active`` particles take part). kappa_next_i = max(0, kappa_i +
    omega alpha_i r_i). ``resid[i]`` receives r_i / delta_lattice (density) or
    max(r_i, 0) / delta_lattice for active particles and 0 for the others (divergence), whose
    max and sum steer the iteration. ``lcp[i]`` receives the complementarity residual
    |r_i| / delta_lattice where i is under pressure (kappa_i > 0) or compressed, else 0: the
    one-sided residual alone accepts a pressure field that pushes too hard.
    """
    inv_dl = 1.0 / delta_lattice
    for i in nb.prange(n):
        xi0 = x[i, 0]
        xi1 = x[i, 1]
        xi2 = x[i, 2]
        u0 = u[i, 0]
        u1 = u[i, 1]
        u2 = u[i, 2]
        r = 0.0
        for a in range(nbr_count[i]):
            j = nbr[i, a]
            d0, d1, d2, r2 = offset(xi0, xi1, xi2, x, j)
            r += pair_g[i, a] * ((u0 - u[j, 0]) * d0 + (u1 - u[j, 1]) * d1 + (u2 - u[j, 2]) * d2)
        r += delta_lattice * (u0 * bgrad[i, 0] + u1 * bgrad[i, 1] + u2 * bgrad[i, 2])
        if is_density:
            r += delta[i] - delta_lattice
            resid[i] = r * inv_dl
        elif active[i]:
            resid[i] = r * inv_dl if r > 0.0 else 0.0
        else:
            resid[i] = 0.0
            lcp[i] = 0.0
            kappa_next[i] = 0.0
            continue
        lcp[i] = abs(r) * inv_dl if (r > 0.0 or kappa[i] > 0.0) else 0.0
        k = kappa[i] + omega * alpha[i] * r
        kappa_next[i] = k if k > 0.0 else 0.0


@nb.njit(cache=True, parallel=True)
def _warm_start(n, stored, factor, resid, kappa):
    """kappa_i = factor stored_i (the previous step's pi, scaled to this step's unknown) where
    the residual without pressure ``resid`` is compressive, else 0 (as SPlisHSPlasH: a warm
    start where nothing compresses would push apart what needs no pressure, and the
    one-sided stopping test would accept it)."""
    for i in nb.prange(n):
        kappa[i] = factor * stored[i] if resid[i] > 0.0 else 0.0


@nb.njit(cache=True, parallel=True)
def _store(n, kappa, factor, stored):
    """stored_i = factor kappa_i (the unknown back to pi = p / delta^2, time-step free)."""
    for i in nb.prange(n):
        stored[i] = factor * kappa[i]


@nb.njit(cache=True, parallel=True)
def _kick(n, v, accel, dt):
    """v += dt a (the non-pressure forces)."""
    for i in nb.prange(n):
        for c in range(3):
            v[i, c] += dt * accel[i, c]


@nb.njit(cache=True, parallel=True)
def _copy3(n, src, dst):
    for i in nb.prange(n):
        for c in range(3):
            dst[i, c] = src[i, c]


@nb.njit(cache=True, parallel=True)
def _move(n, x, v, u, dt):
    """x += u, v = u / dt."""
    inv = 1.0 / dt
    for i in nb.prange(n):
        for c in range(3):
            x[i, c] += u[i, c]
            v[i, c] = u[i, c] * inv


@nb.njit(cache=True, parallel=True)
def _accumulate_pressure(n, delta, pi_rho, pi_v, dt, acc):
    """acc_i += dt delta_i^2 (pi_rho_i + pi_v_i): the step's pressure [Pa] times its dt."""
    for i in nb.prange(n):
        acc[i] += dt * delta[i] * delta[i] * (pi_rho[i] + pi_v[i])


@nb.njit(cache=True, parallel=True)
def _mean_pressure(n, delta, pi_rho, pi_v, acc, t_acc, pressure):
    """pressure_i = acc_i / t_acc, the mean over the steps since the last frame (one step's
    pressure scatters with the correction of the standing compression, as 1/dt^2), or
    delta_i^2 (pi_rho_i + pi_v_i) of the last step when no step was accumulated."""
    for i in nb.prange(n):
        if t_acc > 0.0:
            pressure[i] = acc[i] / t_acc
        else:
            pressure[i] = delta[i] * delta[i] * (pi_rho[i] + pi_v[i])


@nb.njit(cache=True, parallel=True)
def _speed2(n, v, out):
    for i in nb.prange(n):
        out[i] = v[i, 0] ** 2 + v[i, 1] ** 2 + v[i, 2] ** 2


@nb.njit(cache=True, parallel=True)
def _gather_scalar(n, order, a, out):
    for s in nb.prange(n):
        out[s] = a[order[s]]
