"""DFSPH (Bender & Koschier 2015, 2017) on the modified (number) density model.

The constraint acts on the number density delta_i = sum_j W_ij + delta_lattice sum_b V_b W_ib
(paper Eq. 7 with the Akinci boundary): rho'_i / rho0_k = delta_i / delta_lattice (Eqs. 8, 9),
so the solve is phase-agnostic and the density jump at an interface stays sharp; the phase
enters only through the mass in a = F / m. With pi_i = p_i V_i^2 = p_i / delta_i^2, the
pressure force is the one of the WCSPH path (Eq. 17 and the mirrored wall term):

    F_i = -sum_j (pi_i + pi_j) grad W_ij - c_b pi_i G^b_i,   G^b_i = delta_lattice sum_b V_b grad W_ib

(antisymmetric in i, j: momentum conserving). The wall term has c_b = 1, not the WCSPH force's
mirror factor 2 (:mod:`mpfluids.sph.forces`): with 1 the force is the adjoint of the constraint
(the wall's share of delta_i), so the system A = B^T M^-1 B is symmetric positive semi-definite
and every diagonal 1/alpha_i is positive. With 2 the diagonal (G^f + 2 G^b) . (G^f + G^b) / m_i
is negative for a particle pressed into a wall (G^b between -G^f and -G^f / 2); its alpha was
floored to 0 and its compression never relieved: on the cylinder scene (scale 0.1) a yellow
particle (100 kg/m^3) under the 9x heavier blue held the density solve at its 100-iteration cap
for two steps, and the next step shot it off the floor at 358 m/s. The solve sets whatever
pressure holds the fluid off the wall, so c_b only scales the pressure next to it.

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
steer the iteration (max, sum) are serial loops in index order over the arrays the sweeps
wrote: bitwise the same with any thread count. A whole solve is one call (:func:`_solve`):
its parallel loops cost a thread wake-up each, some 20 ms apiece on a crowded 2-core machine,
so a step has as few of them as the data dependencies allow (two per Jacobi iteration).
"""

from __future__ import annotations

import numba as nb

from .density import PAIR_FASTMATH
from .verlet import boundary_pair_at, pair_at

__all__ = ["C_B", "OMEGA", "MIN_NEIGHBOURS"]

#: Wall pressure factor: 1, the force as the adjoint of the constraint (module docstring).
C_B = 1.0
#: Jacobi relaxation (as SPlisHSPlasH and IISPH).
OMEGA = 0.5
#: Neighbours (fluid and boundary, i excluded) below which a particle gets no divergence source.
MIN_NEIGHBOURS = 20
#: 1/alpha below this fraction of its lattice value: an isolated particle, alpha = 0.
ALPHA_FLOOR = 1e-9


@nb.njit(cache=True, parallel=True, fastmath=PAIR_FASTMATH)
def _alpha_pass(n, x, phase, inv_mass, nbr, nbr_count, pair_g, bgrad, bx, bstart, bcand, h, delta_lattice, c_b,
                den_floor, alpha, active, v, delta, pi_rho, pi_v, acc, t_acc, pressure, speed2, zero):
    """alpha_i (the inverse diagonal, 0 for an isolated particle) and the divergence activity flag.

    ``nbr``/``nbr_count``/``pair_g``/``bgrad``: the step's lists from ``_density_pass``
    (grad W_ij = pair_g x_ij, 0 for i itself); ``bcand[bstart[i]:bstart[i + 1]]`` the
    boundary candidates (counted within h for ``active``). In the same sweep (one parallel
    loop fewer a step): ``pressure`` as :func:`_mean_pressure_at` and ``speed2`` = |v_i|^2.
    ``zero``: zeros (n,).
    """
    h2 = h * h
    for i in nb.prange(n):
        xi = x[i, 0], x[i, 1], x[i, 2]
        g0, g1, g2 = _pair_sum(i, x, nbr, nbr_count, pair_g, 1.0, zero)  # G^f_i
        s2 = 0.0
        for a in range(nbr_count[i]):
            g = pair_g[i, a]
            j, _, _, _, r2 = pair_at(xi, x, nbr, i, a)
            s2 += (g * g * r2) * inv_mass[phase[j]]
        within = 0
        for a in range(bstart[i], bstart[i + 1]):
            if boundary_pair_at(xi, bx, bcand, a)[4] < h2:
                within += 1
        b0 = delta_lattice * bgrad[i, 0]
        b1 = delta_lattice * bgrad[i, 1]
        b2 = delta_lattice * bgrad[i, 2]
        den = ((g0 + c_b * b0) * (g0 + b0) + (g1 + c_b * b1) * (g1 + b1) + (g2 + c_b * b2) * (g2 + b2)) \
            * inv_mass[phase[i]] + s2
        alpha[i] = 1.0 / den if den > den_floor else 0.0
        active[i] = 1 if nbr_count[i] - 1 + within >= MIN_NEIGHBOURS else 0
        _mean_pressure_at(i, delta, pi_rho, pi_v, acc, t_acc, pressure)
        speed2[i] = v[i, 0] ** 2 + v[i, 1] ** 2 + v[i, 2] ** 2


@nb.njit(cache=True, inline="always", fastmath=PAIR_FASTMATH)
def _pair_sum(i, x, nbr, nbr_count, pair_g, wi, w):
    """sum_j (wi + w_j) grad W_ij over particle i's fluid neighbours, as three floats."""
    xi = x[i, 0], x[i, 1], x[i, 2]
    s0 = 0.0
    s1 = 0.0
    s2 = 0.0
    for a in range(nbr_count[i]):
        j, d0, d1, d2, _ = pair_at(xi, x, nbr, i, a)
        c = (wi + w[j]) * pair_g[i, a]
        s0 += c * d0
        s1 += c * d1
        s2 += c * d2
    return s0, s1, s2


@nb.njit(cache=True, inline="always", fastmath=PAIR_FASTMATH)
def _impulse_at(i, x, phase, inv_mass, nbr, nbr_count, pair_g, bgrad, wall, kappa, base, scale, out):
    """out_i of :func:`_impulse_pass` (one particle: the body every solve sweep shares)."""
    ki = kappa[i]
    s0, s1, s2 = _pair_sum(i, x, nbr, nbr_count, pair_g, ki, kappa)
    c = wall * ki
    s0 += c * bgrad[i, 0]
    s1 += c * bgrad[i, 1]
    s2 += c * bgrad[i, 2]
    im = inv_mass[phase[i]]
    out[i, 0] = scale * base[i, 0] - im * s0
    out[i, 1] = scale * base[i, 1] - im * s1
    out[i, 2] = scale * base[i, 2] - im * s2


@nb.njit(cache=True, parallel=True, fastmath=PAIR_FASTMATH)
def _impulse_pass(n, x, phase, inv_mass, nbr, nbr_count, pair_g, bgrad, wall, kappa, base, scale, out):
    """out_i = scale base_i - (1/m_i) [sum_j (kappa_i + kappa_j) grad W_ij + wall kappa_i bgrad_i].

    ``wall`` = c_b delta_lattice. Divergence: kappa = phi, base = v, scale = 1 (out = w);
    density: kappa = psi, base = v*, scale = dt (out = u).
    """
    for i in nb.prange(n):
        _impulse_at(i, x, phase, inv_mass, nbr, nbr_count, pair_g, bgrad, wall, kappa, base, scale, out)


@nb.njit(cache=True, inline="always", fastmath=PAIR_FASTMATH)
def _residual_at(i, x, nbr, nbr_count, pair_g, bgrad, delta_lattice, u, uscale):
    """r_i = sum_j (u_i - u_j) . grad W_ij + u_i . G^b_i with u = uscale * the given field."""
    xi = x[i, 0], x[i, 1], x[i, 2]
    u0 = uscale * u[i, 0]
    u1 = uscale * u[i, 1]
    u2 = uscale * u[i, 2]
    r = 0.0
    for a in range(nbr_count[i]):
        j, d0, d1, d2, _ = pair_at(xi, x, nbr, i, a)
        r += pair_g[i, a] * ((u0 - uscale * u[j, 0]) * d0 + (u1 - uscale * u[j, 1]) * d1
                             + (u2 - uscale * u[j, 2]) * d2)
    return r + delta_lattice * (u0 * bgrad[i, 0] + u1 * bgrad[i, 1] + u2 * bgrad[i, 2])


@nb.njit(cache=True, inline="always", fastmath=PAIR_FASTMATH)
def _jacobi_at(i, x, nbr, nbr_count, pair_g, bgrad, delta_lattice, delta, is_density, alpha, active, u, kappa,
               kappa_next, omega, resid, lcp):
    """Particle i of :func:`_jacobi_pass`."""
    inv_dl = 1.0 / delta_lattice
    r = _residual_at(i, x, nbr, nbr_count, pair_g, bgrad, delta_lattice, u, 1.0)
    if is_density:
        r += delta[i] - delta_lattice
        resid[i] = r * inv_dl
    elif active[i]:
        resid[i] = r * inv_dl if r > 0.0 else 0.0
    else:
        resid[i] = 0.0
        lcp[i] = 0.0
        kappa_next[i] = 0.0
        return
    lcp[i] = abs(r) * inv_dl if (r > 0.0 or kappa[i] > 0.0) else 0.0
    k = kappa[i] + omega * alpha[i] * r
    kappa_next[i] = k if k > 0.0 else 0.0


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
    for i in nb.prange(n):
        _jacobi_at(i, x, nbr, nbr_count, pair_g, bgrad, delta_lattice, delta, is_density, alpha, active, u, kappa,
                   kappa_next, omega, resid, lcp)


@nb.njit(cache=True, parallel=True, fastmath=PAIR_FASTMATH)
def _solve(n, x, phase, inv_mass, nbr, nbr_count, pair_g, bgrad, delta_lattice, delta, is_density, alpha, active,
           base, scale, stored, warm, tol, mean_tol, max_iterations, kappa, kappa_next, out, resid, lcp):
    """A whole relaxed Jacobi solve (BK17 Algorithms 2 and 3), two sweeps an iteration.

    Starts from kappa_i = warm stored_i where the residual without pressure (of u = scale
    base) is compressive, else 0 (as SPlisHSPlasH: a warm start where nothing compresses
    would push apart what needs no pressure, and the one-sided stopping test would accept
    it); then :func:`_impulse_pass` and :func:`_jacobi_pass` until the density solve's
    largest residual is at most ``tol`` and its mean complementarity residual at most
    ``mean_tol`` (divergence: the mean residual at most ``tol``), or ``max_iterations``.
    The reductions are serial loops in index order: the same bits with any thread count.

    Returns
    -------
    iterations : int
    capped : bool
        Stopped at ``max_iterations``.
    flipped : bool
        The unknown that gave ``out`` is in ``kappa_next`` (the caller swaps the buffers).
    out_max2 : float
        max_i |out_i|^2 of the result.
    """
    wall = C_B * delta_lattice
    inv_dl = 1.0 / delta_lattice
    for i in nb.prange(n):  # the residual without pressure, and the warm start where it compresses
        r = _residual_at(i, x, nbr, nbr_count, pair_g, bgrad, delta_lattice, base, scale)
        if is_density:
            r += delta[i] - delta_lattice
        elif not active[i]:
            r = 0.0
        kappa[i] = warm * stored[i] if r * inv_dl > 0.0 else 0.0
    k = 0
    capped = False
    flipped = False
    while True:
        for i in nb.prange(n):
            _impulse_at(i, x, phase, inv_mass, nbr, nbr_count, pair_g, bgrad, wall, kappa, base, scale, out)
        for i in nb.prange(n):
            _jacobi_at(i, x, nbr, nbr_count, pair_g, bgrad, delta_lattice, delta, is_density, alpha, active, out,
                       kappa, kappa_next, OMEGA, resid, lcp)
        k += 1
        rmax = 0.0
        rsum = 0.0
        lsum = 0.0
        for i in range(n):  # serial: a fixed order
            ri = resid[i]
            if ri > rmax or ri != ri:  # NaN stays (and stops the solve: the time step check catches it)
                rmax = ri
            rsum += ri
            lsum += lcp[i]
        if is_density:
            done = not (rmax > tol or lsum / n > mean_tol)
        else:
            done = not rsum / n > tol
        if done:
            break
        if k >= max_iterations:
            capped = True
            break
        kappa, kappa_next = kappa_next, kappa
        flipped = not flipped
    out_max2 = 0.0
    for i in range(n):
        s = out[i, 0] * out[i, 0] + out[i, 1] * out[i, 1] + out[i, 2] * out[i, 2]
        if s > out_max2 or s != s:
            out_max2 = s
    return k, capped, flipped, out_max2


@nb.njit(cache=True, parallel=True)
def _store(n, kappa, factor, stored):
    """stored_i = factor kappa_i (the unknown back to pi = p / delta^2, time-step free)."""
    for i in nb.prange(n):
        stored[i] = factor * kappa[i]


@nb.njit(cache=True, parallel=True)
def _kick(n, v, accel, dt, vstar):
    """vstar = v + dt a (the non-pressure forces; v kept for a retry of the step)."""
    for i in nb.prange(n):
        for c in range(3):
            vstar[i, c] = v[i, c] + dt * accel[i, c]


@nb.njit(cache=True, parallel=True)
def _displace(n, x, u):
    """x += u."""
    for i in nb.prange(n):
        for c in range(3):
            x[i, c] += u[i, c]


@nb.njit(cache=True, parallel=True)
def _finish(n, x, v, u, dt, psi, phi, dt_v, delta, pi_rho, pi_v, acc):
    """The end of a step in one sweep: pi_rho = psi / dt^2, pi_v = phi / dt_v (the warm starts,
    time-step free), x += u, v = u / dt, and acc_i += delta_i^2 (dt pi_rho_i + phi_i), the
    step's pressure impulse [Pa s]: the density solve's pressure over dt and the divergence
    solve's impulse itself (phi / dt_v is its pressure over dt_v, not over this step's dt)."""
    inv = 1.0 / dt
    f_rho = 1.0 / (dt * dt)
    f_v = 1.0 / dt_v
    for i in nb.prange(n):
        pr = f_rho * psi[i]
        pv = f_v * phi[i]
        pi_rho[i] = pr
        pi_v[i] = pv
        for c in range(3):
            x[i, c] += u[i, c]
            v[i, c] = u[i, c] * inv
        acc[i] += delta[i] * delta[i] * (dt * pr + phi[i])


@nb.njit(cache=True, inline="always")
def _mean_pressure_at(i, delta, pi_rho, pi_v, acc, t_acc, pressure):
    """pressure_i = acc_i / t_acc, the mean over the steps since the last frame (one step's
    pressure scatters with the correction of the standing compression, as 1/dt^2), or
    delta_i^2 (pi_rho_i + pi_v_i) of the last step when no step was accumulated."""
    if t_acc > 0.0:
        pressure[i] = acc[i] / t_acc
    else:
        pressure[i] = delta[i] * delta[i] * (pi_rho[i] + pi_v[i])


@nb.njit(cache=True, parallel=True)
def _gather3(n, order, a, b, c, a2, b2, c2):
    """a2, b2, c2 = a, b, c in the order ``order`` (the warm starts follow their particles)."""
    for s in nb.prange(n):
        i = order[s]
        a2[s] = a[i]
        b2[s] = b[i]
        c2[s] = c[i]
