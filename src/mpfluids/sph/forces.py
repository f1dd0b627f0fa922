"""Pressure (Eq. 17), artificial viscosity (Eq. 6) and interfacial tension (Eqs. 18-21).

Pair forces are written so that F_ij = -F_ji (momentum conserving), with V = 1/delta in
the modified model (V = m/rho in the standard one):

- Pressure, modified (Eq. 17 with p'_{i,j} read as p'_i, Solenthaler & Pajarola 2008):
  F_i = -sum_j (p_i V_i^2 + p_j V_j^2) grad W_ij.  Standard (Eq. 5):
  F_i = -sum_j m_i m_j (p_i / rho_i^2 + p_j / rho_j^2) grad W_ij.
  Boundary b (Akinci 2012, pressure mirrored): F_i -= (V_b / V0) 2 p_i V_i^2 grad W_ib.
- Viscosity (Eq. 6, denominator |x_ij|^2 + 0.01 h^2, Monaghan):
  F_i = 2 (dim + 2) sum_j mu_ij V_i V_j (v_ij . x_ij) / (|x_ij|^2 + 0.01 h^2) grad W_ij,
  mu_ij the mean of the two phases' dynamic viscosities rho0_k nu_k.
- Interfacial tension: one indicator colour per phase k (c = 1 on phase k, else 0),
  Shepard-normalised (Eq. 19); normal n_k = sum_j V_j (c'_jk - c'_ik) grad W_ij (Eq. 20,
  whose extra W_ij factor we read as a typo: n = grad c); curvature
  kappa_k = -sum_j V_j (nhat_jk - nhat_ik) . grad W_ij / sum_j V_j W_ij (Eq. 21);
  F_i = (sigma / 2) V_i sum_k kappa_k n_k (Eq. 18). For two phases the halves from both
  indicators are equal (c'_1 = 1 - c'_0), so this is the single-colour form and only
  phase 0's normal and curvature are computed; for three or more every phase pair is
  treated alike. No tension where |n_k| < 0.1 / h (noise); the Shepard
  normalisation makes n vanish at a free surface.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from ..kernels import cubic_dw, cubic_w
from ..parallel import sized_kernel
from .density import PAIR_FASTMATH, _check_particles, _sorted_densities
from .verlet import boundary_pair_at, pair_at

__all__ = ["accelerations"]


@nb.njit(cache=True, inline="always")
def _independent_indicators(n_phases):
    """Indicators whose normals and curvatures are computed (two phases: one suffices)."""
    return 1 if n_phases == 2 else n_phases


@sized_kernel(cache=True, fastmath=PAIR_FASTMATH)
def _colour_pass(n, x, phase, volume, nbr, nbr_count, mixed, h, colour):
    """Shepard-normalised indicator colour per phase (Eq. 19): colour[i, k].

    ``nbr``/``nbr_count``/``mixed``: the step's fluid neighbour list and which particles
    have a neighbour of another phase (see ``_density_pass``). Where
    every neighbour is of i's own phase the colour is that phase's indicator exactly, with
    no sum (most particles of a layered flow).
    """
    n_phases = colour.shape[1]
    for i in nb.prange(n):
        for k in range(n_phases):
            colour[i, k] = 0.0
        if not mixed[i]:
            colour[i, phase[i]] = 1.0
            continue
        xi = x[i, 0], x[i, 1], x[i, 2]
        den = 0.0
        for a in range(nbr_count[i]):
            j, _, _, _, r2 = pair_at(xi, x, nbr, i, a)
            vw = volume[j] * cubic_w(math.sqrt(r2), h)
            den += vw
            colour[i, phase[j]] += vw
        for k in range(n_phases):
            colour[i, k] /= den


@sized_kernel(cache=True, fastmath=PAIR_FASTMATH)
def _normal_pass(n, x, volume, colour, nbr, nbr_count, pair_g, mixed, h, normal, nhat):
    """Colour gradient per phase (Eq. 20) and its unit vector (zero below 0.1 / h).

    With two phases only phase 0's is computed: the Shepard-normalised indicators sum to
    one, so phase 1's normal is minus phase 0's. ``pair_g``: the step's dW/dr / r per pair.
    Where neither i nor any neighbour is ``mixed``, every neighbour has i's indicator
    colour exactly (``_colour_pass``), so the gradient is zero without the sum.
    """
    n_phases = _independent_indicators(colour.shape[1])
    threshold = 0.1 / h
    for i in nb.prange(n):
        near = mixed[i] != 0
        a = 0
        while not near and a < nbr_count[i]:
            near = mixed[nbr[i, a]] != 0
            a += 1
        if not near:
            for k in range(n_phases):
                for c in range(3):
                    normal[i, k, c] = 0.0
                    nhat[i, k, c] = 0.0
            continue
        xi = x[i, 0], x[i, 1], x[i, 2]
        # One sweep of the list for all indicators (three or more phases accumulate in
        # normal[i], which stays in L1; a sweep per indicator repeated every gather).
        for k in range(n_phases):
            for c in range(3):
                normal[i, k, c] = 0.0
        for a in range(nbr_count[i]):
            j, d0, d1, d2, _ = pair_at(xi, x, nbr, i, a)
            vg = volume[j] * pair_g[i, a]
            for k in range(n_phases):
                dc = vg * (colour[j, k] - colour[i, k])
                normal[i, k, 0] += dc * d0
                normal[i, k, 1] += dc * d1
                normal[i, k, 2] += dc * d2
        for k in range(n_phases):
            n0 = normal[i, k, 0]
            n1 = normal[i, k, 1]
            n2 = normal[i, k, 2]
            mag = math.sqrt(n0 * n0 + n1 * n1 + n2 * n2)
            inv = 1.0 / mag if mag > threshold else 0.0
            nhat[i, k, 0] = n0 * inv
            nhat[i, k, 1] = n1 * inv
            nhat[i, k, 2] = n2 * inv


@sized_kernel(cache=True, fastmath=PAIR_FASTMATH)
def _force_pass(n, x, v, phase, volume, pressure, bgrad, nbr, nbr_count, pair_g, bx, bfriction, bstart, bcand, h, mass, dyn_viscosity, delta_lattice, modified, no_slip, sigma, normal, nhat, curvature, gravity,
                accel):
    """Acceleration of the first n particles: pressure, viscosity, boundary, tension, gravity.

    Fluid neighbours and their dW/dr / r come from the step's list (``nbr``/``nbr_count``/
    ``pair_g``, see ``_density_pass``; i itself has pair_g 0), the boundary's pressure
    force from ``bgrad`` (sum_b V_b grad W_ib). With ``no_slip``, Eq. 6 also runs over the
    boundary candidates ``bcand[bstart[i]:bstart[i + 1]]`` (points ``bx`` at rest) with
    ``bfriction`` as their volumes (0 on free-slip faces) and the particle's own mu.

    Tension is off when ``sigma == 0`` (then ``normal``, ``nhat``, ``curvature`` are not
    read and may be dummies); ``curvature[i, k]`` is computed where
    ``nhat[i, k]`` is not zero (0 elsewhere).
    """
    h2 = h * h
    eta2 = 0.01 * h2
    visc_factor = 2.0 * (3 + 2)
    tension = sigma > 0.0
    n_phases = _independent_indicators(curvature.shape[1])
    # Two phases: the second indicator's half of the force equals the first's.
    sigma_k = sigma if curvature.shape[1] == 2 else 0.5 * sigma
    for i in nb.prange(n):
        xi = x[i, 0], x[i, 1], x[i, 2]
        vi0 = v[i, 0]
        vi1 = v[i, 1]
        vi2 = v[i, 2]
        ki = phase[i]
        mi = mass[ki]
        mui = dyn_viscosity[ki]
        vi = volume[i]
        pvi = pressure[i] * vi * vi
        f0 = 0.0
        f1 = 0.0
        f2 = 0.0
        for a in range(nbr_count[i]):
            j, d0, d1, d2, r2 = pair_at(xi, x, nbr, i, a)
            g = pair_g[i, a]  # grad W_ij = g * x_ij; 0 for i itself
            kj = phase[j]
            vj = volume[j]
            pvj = pressure[j] * vj * vj
            if modified:
                cp = pvi + pvj  # Eq. 17
            else:
                mj = mass[kj]
                cp = pvi * mj / mi + pvj * mi / mj  # Eq. 5
            vd = (vi0 - v[j, 0]) * d0 + (vi1 - v[j, 1]) * d1 + (vi2 - v[j, 2]) * d2
            mu = 0.5 * (mui + dyn_viscosity[kj])
            cv = visc_factor * mu * vi * vj * vd / (r2 + eta2)  # Eq. 6
            c = (cv - cp) * g
            f0 += c * d0
            f1 += c * d1
            f2 += c * d2
        cb = -2.0 * delta_lattice * pvi  # boundary: p_b = p_i, V_b / V0 (Akinci)
        f0 += cb * bgrad[i, 0]
        f1 += cb * bgrad[i, 1]
        f2 += cb * bgrad[i, 2]
        if no_slip:
            w0 = 0.0
            w1 = 0.0
            w2 = 0.0
            for a in range(bstart[i], bstart[i + 1]):
                b, d0, d1, d2, r2 = boundary_pair_at(xi, bx, bcand, a)
                if r2 < h2 and r2 > 0.0 and bfriction[b] > 0.0:
                    r = math.sqrt(r2)
                    c = bfriction[b] * (vi0 * d0 + vi1 * d1 + vi2 * d2) / (r2 + eta2) * cubic_dw(r, h) / r
                    w0 += c * d0
                    w1 += c * d1
                    w2 += c * d2
            cw = visc_factor * mui * vi  # Eq. 6 with v_b = 0, mu_ib = mu_i
            f0 += cw * w0
            f1 += cw * w1
            f2 += cw * w2
        if tension:
            # Eq. 21's sum_j V_j (nhat_j - nhat_i) . grad W_ij for every indicator with an
            # interface here (the bulk has nhat = 0), in one sweep of the list: the nhat_i part
            # is one vector sum s for all of them, and so is the Shepard sum.
            interface = False
            for k in range(n_phases):
                curvature[i, k] = 0.0
                if nhat[i, k, 0] != 0.0 or nhat[i, k, 1] != 0.0 or nhat[i, k, 2] != 0.0:
                    interface = True
            if interface:
                shepard = 0.0
                s0 = 0.0
                s1 = 0.0
                s2 = 0.0
                for a in range(nbr_count[i]):
                    j, d0, d1, d2, r2 = pair_at(xi, x, nbr, i, a)
                    shepard += volume[j] * cubic_w(math.sqrt(r2), h)
                    vg = volume[j] * pair_g[i, a]
                    s0 += vg * d0
                    s1 += vg * d1
                    s2 += vg * d2
                    for k in range(n_phases):
                        curvature[i, k] += vg * (nhat[j, k, 0] * d0 + nhat[j, k, 1] * d1 + nhat[j, k, 2] * d2)
                for k in range(n_phases):
                    n0 = nhat[i, k, 0]
                    n1 = nhat[i, k, 1]
                    n2 = nhat[i, k, 2]
                    if n0 == 0.0 and n1 == 0.0 and n2 == 0.0:
                        curvature[i, k] = 0.0  # no interface of this indicator here
                        continue
                    kappa = -(curvature[i, k] - (n0 * s0 + n1 * s1 + n2 * s2))
                    curvature[i, k] = kappa
                    st = sigma_k * kappa / shepard * vi  # Eqs. 21 and 18, half per indicator
                    f0 += st * normal[i, k, 0]
                    f1 += st * normal[i, k, 1]
                    f2 += st * normal[i, k, 2]
        accel[i, 0] = f0 / mi + gravity[0]
        accel[i, 1] = f1 / mi + gravity[1]
        accel[i, 2] = f2 / mi + gravity[2]


# Serial: a pass of a few flops per particle, memory-bound, gains little from a second thread and
# compiled three times slower as a prange kernel (as the other per-particle updates of a step).
@nb.njit(cache=True)
def _integrate(n, x, v, accel, dt):
    """Symplectic Euler: v += dt a, then x += dt v with the new v."""
    for i in range(n):
        for c in range(3):
            vc = v[i, c] + dt * accel[i, c]
            v[i, c] = vc
            x[i, c] += dt * vc


@nb.njit(cache=True)
def _squared_norms(n, v, accel, speed2, accel2):
    """|v_i|^2 and |a_i|^2 into preallocated arrays (their maxima set the time step)."""
    for i in range(n):
        # x * x: x ** 2 compiles numba's integer-power loop (the same bits)
        speed2[i] = v[i, 0] * v[i, 0] + v[i, 1] * v[i, 1] + v[i, 2] * v[i, 2]
        accel2[i] = accel[i, 0] * accel[i, 0] + accel[i, 1] * accel[i, 1] + accel[i, 2] * accel[i, 2]


def accelerations(positions, velocities, phase, rest_density, kinematic_viscosity, *, particle_diameter,
                  support_radius, speed_of_sound, gamma=7.0, density_model="modified", interfacial_tension=0.0,
                  gravity=(0.0, 0.0, 0.0)):
    """Accelerations of free particles (no boundary) from one evaluation of a simulation step.

    Density (Eq. 8 modified or Eq. 3 standard), Tait pressure (Eqs. 4, 10), pressure force
    (Eq. 17 or Eq. 5), viscosity (Eq. 6), interfacial tension (Eqs. 18-21) and gravity, as
    :class:`mpfluids.sph.simulate.Simulator` computes them.

    Parameters
    ----------
    positions, velocities : array_like of float, shape (n, 3)
        Particle centres [m] and velocities [m/s].
    phase : array_like of int, shape (n,)
        Phase index of each particle, 0 .. n_phases - 1.
    rest_density, kinematic_viscosity : array_like of float, shape (n_phases,)
        rho0 [kg/m^3] and nu [m^2/s] of each phase.
    particle_diameter, support_radius : float, keyword-only
        Lattice spacing d and kernel support h [m].
    speed_of_sound : float, keyword-only
        c_s [m/s] of the Tait equation, B = rho0 c_s^2 / gamma.
    gamma : float, optional, keyword-only
        Tait exponent.
    density_model : {"modified", "standard"}, optional, keyword-only
    interfacial_tension : float, optional, keyword-only
        sigma [N/m]; 0 switches tension off.
    gravity : array_like of float, shape (3,), optional, keyword-only
        [m/s^2].

    Returns
    -------
    acceleration : ndarray of float64, shape (n, 3)
        [m/s^2], in the input order.
    pressure : ndarray of float64, shape (n,)
        Clamped Tait pressure [Pa].
    mass : ndarray of float64, shape (n,)
        Particle masses rho0 / delta_lattice [kg].
    """
    x, ph, rho0 = _check_particles(positions, phase, rest_density)
    v = np.ascontiguousarray(velocities, dtype=np.float64)
    nu = np.ascontiguousarray(kinematic_viscosity, dtype=np.float64)
    g = np.ascontiguousarray(gravity, dtype=np.float64)
    if v.shape != x.shape or nu.shape != rho0.shape or g.shape != (3,):
        raise ValueError(f"velocities must be {x.shape}, kinematic_viscosity {rho0.shape} and gravity (3,), "
                         f"got {v.shape}, {nu.shape}, {g.shape}")
    if density_model not in ("modified", "standard"):
        raise ValueError(f"density_model must be 'modified' or 'standard', got {density_model!r}")
    d, h, sigma = float(particle_diameter), float(support_radius), float(interfacial_tension)
    if not (d > 0 and h > 0 and speed_of_sound > 0 and sigma >= 0):
        raise ValueError("particle_diameter, support_radius and speed_of_sound must be positive, "
                         f"interfacial_tension >= 0; got {d}, {h}, {speed_of_sound}, {sigma}")
    modified = density_model == "modified"
    st = _sorted_densities(x, ph, rho0, d, h, None, None, modified=modified,
                           tait_b=rho0 * float(speed_of_sound) ** 2 / gamma, gamma=float(gamma))
    n, P = len(x), len(rho0)
    xs, ps, nbr, cnt = st["x"], st["phase"], st["nbr"], st["nbr_count"]
    colour = np.zeros((n, P))
    normal, nhat, curvature = np.zeros((n, P, 3)), np.zeros((n, P, 3)), np.zeros((n, P))
    pg = st["pair_g"]
    if sigma > 0:
        _colour_pass(n, xs, ps, st["volume"], nbr, cnt, st["mixed"], h, colour)
        _normal_pass(n, xs, st["volume"], colour, nbr, cnt, pg, st["mixed"], h, normal, nhat)
    a = np.empty((n, 3))
    none = np.zeros(0, np.int32)
    _force_pass(n, xs, v[st["order"]], ps, st["volume"], st["pressure"], st["bgrad"], nbr, cnt, pg,
                np.zeros((0, 3)), np.zeros(0), np.zeros(n + 1, np.int64), none, h, st["mass"], rho0 * nu,
                st["delta_lattice"], modified, False, sigma, normal, nhat, curvature, g, a)
    acc, p = np.empty_like(a), np.empty(n)
    acc[st["order"]], p[st["order"]] = a, st["pressure"]
    return acc, p, st["mass"][ph]
