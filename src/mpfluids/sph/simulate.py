"""The time loop: emit, sort by cell, density, forces, adaptive step, symplectic Euler, frames.

Every per-particle operation is a numba kernel over preallocated arrays (sized for the
fluid plus everything the emitters can add), so a step allocates nothing per particle.
Particles are sorted by cell with a stable counting sort whenever the Verlet lists
(:mod:`mpfluids.sph.verlet`: candidates within h + skin) are rebuilt: when some particle
has moved half the skin since the last build, when particles were emitted, and at every
frame. Each step's density pass filters the candidates and stores each particle's fluid
neighbours with their kernel values, which the colour, normal and force passes of the
step reuse. Each kernel writes only its own particle with a fixed neighbour order: a
rerun of the same scene gives bitwise-identical frames, with any thread count, and since
a checkpoint is taken at a frame, where the lists are rebuilt anyway, a resumed run
repeats the uninterrupted one bit for bit.
"""

from __future__ import annotations

import hashlib
import json
import math
import time as _time
from dataclasses import dataclass

import numba as nb
import numpy as np

from .. import __version__
from ..kernels import kernel_gradient, lattice_number_density
from ..neighbours import REACH, CellGrid, assign_cells, counting_sort
from ..scene import Scene
from .boundary import build_boundary, keep_inside
from . import dfsph as _df
from .density import _density_pass
from .emitter import Emitter
from .forces import _colour_pass, _force_pass, _integrate, _normal_pass, _squared_norms
from .initial import fluid_particles
from .verlet import NEIGHBOUR_SLOTS, SKIN, CandidateLists, boundary_near

__all__ = ["Simulator", "SimulationError", "RunStats"]


#: Initial width of the per-particle neighbour list (int32 index and float32 dW/dr / r:
#: 384 B per particle).

#: Initial width of the per-particle Verlet list (int32: 256 B per particle); a lattice
#: particle has 57 sites within h + skin (h = 2d).
CANDIDATE_SLOTS = 64

#: Verlet skin of the dfsph solver (fraction of h). Its steps move the fastest particle
#: cfl d = 0.2 h, beyond any affordable half-skin, so its lists are rebuilt nearly every
#: step: a thin skin makes the build and the density pass's filtering cheaper.
DFSPH_SKIN = 0.02
#: Iterations of each DFSPH solve: at least one (each is two sweeps), at most this many
#: (then the step goes on; counted in RunStats.capped_solves).
DFSPH_MAX_ITERATIONS = 100
#: The density solve stops when the largest linearised compression is below this fraction
#: of the target (the realised compression differs from the linearisation).
DFSPH_SAFETY = 0.8
#: The density solve also stops only when the mean complementarity residual (|error| where
#: there is pressure or compression) is below this fraction of the target.
DFSPH_MEAN_FRACTION = 0.3
#: Warm starts: the density and the divergence solve start from these fractions of the
#: previous step's pressures (where the flow compresses). On the hydrostatic column 0.5
#: (SPlisHSPlasH's) took about twice the density iterations of 1.0 and sagged more.
DFSPH_WARM_START = 1.0
DFSPH_WARM_START_V = 1.0
#: Largest displacement of a DFSPH step, in particle diameters. The step's Courant bound
#: uses the velocity before the pressure solve, which an impact can raise within the step;
#: a step whose solved displacement goes beyond min(cfl, DFSPH_MAX_SHIFT) d is redone with a
#: shorter dt (the linearisation's error grows as the square of the shift: on the small
#: two-block dam break 0.029 d gave 0.02% beyond the prediction, 0.23 d 0.6%, 0.34 d 1%, 0.56 d
#: 20%; on the 20k one the largest realised error over 1 s was 1.9% at 0.15 d, 2.7% at 0.2 d).
#: The Courant bound itself is min(cfl, DFSPH_MAX_SHIFT) d / |v|_max.
DFSPH_MAX_SHIFT = 0.15
#: Tries of a DFSPH step before it goes on with the displacement it has.
DFSPH_TRIES = 4
#: Most position corrections of a DFSPH state whose realised compression is above the target
#: (:meth:`Simulator._correct_positions`).
DFSPH_CORRECTIONS = 3


class SimulationError(RuntimeError):
    """The simulation became unstable; the message names step, time, phase and particle."""


@nb.njit(cache=True)
def _gather(n, order, x, v, phase, ids, x2, v2, phase2, ids2):
    for s in range(n):  # serial: see forces._integrate
        i = order[s]
        x2[s, 0] = x[i, 0]
        x2[s, 1] = x[i, 1]
        x2[s, 2] = x[i, 2]
        v2[s, 0] = v[i, 0]
        v2[s, 1] = v[i, 1]
        v2[s, 2] = v[i, 2]
        phase2[s] = phase[i]
        ids2[s] = ids[i]


@nb.njit(cache=True)
def _worst_density_error(n, density, phase, rest_density):
    """The particle of the largest |rho/rho0 - 1|, that error, and the largest compression rho/rho0 - 1."""
    worst = 0
    err_max = 0.0
    compression = -1.0
    for i in range(n):
        c = density[i] / rest_density[phase[i]] - 1.0
        compression = max(compression, c)
        e = abs(c)
        if not e <= err_max:  # NaN wins
            err_max = e
            worst = i
    return worst, err_max, compression


@dataclass
class RunStats:
    """Counters of one :meth:`Simulator.run`.

    Attributes
    ----------
    steps, particle_steps, frames : int
        Time steps, particle updates (sum of n over steps) and frames of this run.
    wall_seconds : float
        Wall time [s].
    list_builds : int
        Cell sorts and Verlet list builds of this run.
    max_compression : float
        Largest max_i(rho_i / rho0_i - 1) (number density over its lattice value) of the
        states the run's steps produced (the initial state is not counted).
    density_iterations, divergence_iterations, capped_solves, retried_steps : int
        dfsph only: Jacobi iterations of the constant-density and divergence solves,
        solves that stopped at the iteration cap, and steps redone with a shorter dt.
    corrections : int
        dfsph only: position corrections of states whose realised compression was above the
        target (:meth:`Simulator.prepare`).
    note : str
        What :func:`simulate_to_file` wants the user to know (e.g. a resume that found no
        checkpoint and started from t = 0), or "".
    """

    steps: int = 0
    particle_steps: int = 0
    wall_seconds: float = 0.0
    frames: int = 0
    list_builds: int = 0
    note: str = ""
    max_compression: float = 0.0
    density_iterations: int = 0
    divergence_iterations: int = 0
    capped_solves: int = 0
    retried_steps: int = 0
    corrections: int = 0

    @property
    def particle_steps_per_second(self) -> float:
        return self.particle_steps / self.wall_seconds if self.wall_seconds > 0 else 0.0


class Simulator:
    """Multiphase WCSPH with the modified density model (paper sections 3-4), or DFSPH.

    ``physics.pressure_solver: dfsph`` replaces the Tait pressure and the speed-of-sound
    step by Bender & Koschier's divergence-free and constant-density solves on the number
    density (:mod:`mpfluids.sph.dfsph`) with a step limited by the flow's own speed; the
    non-pressure forces, boundaries and emitters are the same code. Its ``pressure`` is the
    mean since the last frame of the pressure whose force (Eq. 17's form) the two solves
    applied: the sum over the steps of delta_i^2 (dt pi_rho_i + phi_i) (the density solve's
    pressure times the step, the divergence solve's impulse) over their time.

    Parameters
    ----------
    scene : Scene
        A validated scene (see :mod:`mpfluids.scene`).
    density_model : {"modified", "standard"}, optional
        Overrides the scene's ``physics.density_model``.

    State (struct of arrays, the first ``n`` rows active, cell-sorted): ``x`` (cap, 3) [m],
    ``v`` (cap, 3) [m/s], ``phase`` (cap,) int32, ``ids`` (cap,) int64, ``delta`` [1/m^3],
    ``density`` [kg/m^3], ``volume`` [m^3], ``pressure`` [Pa], ``accel`` [m/s^2].
    """

    def __init__(self, scene: Scene, *, density_model: str | None = None):
        self.scene = scene
        self.d = d = scene.particle_diameter
        self.h = h = scene.support_radius
        model = density_model or scene.density_model
        if model not in ("modified", "standard"):
            raise ValueError(f"density_model must be 'modified' or 'standard', got {model!r}")
        self.modified = model == "modified"
        self.density_model = model
        self.dfsph = scene.pressure_solver == "dfsph"
        if self.dfsph and not self.modified:
            raise ValueError("the dfsph pressure solver needs the modified density model (its constraint is on the "
                             "number density)")
        self.skin = DFSPH_SKIN if self.dfsph else SKIN

        x0, ph0 = fluid_particles(scene)
        self.emitters = [Emitter.from_spec(e, particle_diameter=d) for e in scene.emitters]
        cap = len(x0) + sum(e.capacity(scene.end_time) for e in self.emitters)
        self.capacity = cap

        lo, hi = scene.container.bounds()
        for e in self.emitters:
            lo, hi = np.minimum(lo, e.sites.min(axis=0)), np.maximum(hi, e.sites.max(axis=0))
        if len(x0):
            lo, hi = np.minimum(lo, x0.min(axis=0)), np.maximum(hi, x0.max(axis=0))
        # Cells of (h + skin) / REACH searched REACH cells deep: fewer candidates than cells of h + skin.
        self.list_radius = (1.0 + self.skin) * h
        self.grid = CellGrid.covering(lo, hi, self.list_radius / REACH, margin_cells=2 * REACH)
        self.no_slip = scene.wall_friction == "no_slip"
        self.boundary = build_boundary(scene.container, self.grid, particle_diameter=d, support_radius=h,
                                       no_slip=self.no_slip, symmetry_faces=scene.symmetry_faces)
        self._boundary_near = boundary_near(self.boundary.cell_start, self.grid)

        rho0 = scene.rest_densities
        self.rest_density = rho0
        self.delta_lattice = lattice_number_density(d, h)
        self.mass = rho0 / self.delta_lattice
        self.tait_b = rho0 * scene.speed_of_sound**2 / scene.gamma
        self.dyn_viscosity = rho0 * np.array([p.viscosity for p in scene.phases])
        self.max_kinematic_viscosity = max(p.viscosity for p in scene.phases)
        P = scene.n_phases

        f8 = np.float64
        self.x = np.zeros((cap, 3), f8)
        self.v = np.zeros((cap, 3), f8)
        self.phase = np.zeros(cap, np.int32)
        self.ids = np.zeros(cap, np.int64)
        self._x2, self._v2 = np.zeros((cap, 3), f8), np.zeros((cap, 3), f8)
        self._phase2, self._ids2 = np.zeros(cap, np.int32), np.zeros(cap, np.int64)
        self.accel = np.zeros((cap, 3), f8)
        self.delta, self.density, self.volume, self.pressure = (np.zeros(cap, f8) for _ in range(4))
        self._speed2, self._accel2 = np.zeros(cap, f8), np.zeros(cap, f8)
        self._cell_of = np.zeros(cap, np.int64)
        self._order = np.zeros(cap, np.int64)
        self._cell_start = np.zeros(self.grid.n_cells + 1, np.int64)
        # Fluid neighbour list and each pair's dW/dr / r (float32: relative error 6e-8 per
        # term), filled by the density pass and reused by the colour, normal and force passes
        # (each would otherwise repeat the search and the kernel). 48 slots hold a lattice's 27 neighbours
        # with room for compression; a step that needs more widens them once (then they stay wide).
        self._nbr_count = np.zeros(cap, np.int32)
        self._mixed = np.zeros(cap, np.uint8)  # a neighbour of another phase (density pass)
        self._widen_neighbour_list(NEIGHBOUR_SLOTS)
        self._lists = CandidateLists(cap, CANDIDATE_SLOTS)
        self._lists_valid = False
        self._bgrad = np.zeros((cap, 3), f8)
        self.tension = scene.interfacial_tension > 0
        pt = cap if self.tension else 1
        self.colour = np.zeros((pt, P), f8)
        self.normal = np.zeros((pt, P, 3), f8)
        self.nhat = np.zeros((pt, P, 3), f8)
        self.curvature = np.zeros((pt, P), f8)
        self._force_pressure = self.pressure
        if self.dfsph:
            self._inv_mass = 1.0 / self.mass
            self._alpha, self._tait, self._zero, self._resid, self._lcp = (np.zeros(cap, f8) for _ in range(5))
            # pi = p / delta^2 of the last step's solves (the warm starts, time-step free) and
            # the unknowns of the running solve with their Jacobi buffers.
            self._pi_rho, self._pi_v = np.zeros(cap, f8), np.zeros(cap, f8)
            self._kappa, self._kappa_next, self._phi = np.zeros(cap, f8), np.zeros(cap, f8), np.zeros(cap, f8)
            self._work3, self._zero3 = np.zeros((cap, 3), f8), np.zeros((cap, 3), f8)
            # the pressure [Pa] times dt summed over the steps since the last frame, and their time
            self._p_acc, self._t_acc = np.zeros(cap, f8), 0.0
            self._active = np.zeros(cap, np.uint8)
            self._force_pressure = self._zero
            # 1/alpha of a particle in the bulk lattice (of the lightest phase's mass scale):
            # below ALPHA_FLOOR of it a particle is isolated.
            k = np.arange(-3, 4) * d
            o = np.stack(np.meshgrid(k, k, k, indexing="ij"), axis=-1).reshape(-1, 3)
            grad2 = float(np.sum(kernel_gradient(o, h) ** 2))
            self._den_floor = _df.ALPHA_FLOOR * grad2 / float(self.mass.max())

        n0 = len(x0)
        self.x[:n0] = x0
        self.phase[:n0] = ph0
        self.ids[:n0] = np.arange(n0)
        self.n = n0
        self.next_id = n0
        self.t = 0.0
        self.step_count = 0
        self.next_frame = 0
        self.last_dt = 0.0
        # The largest rho/rho0 - 1 of the states since the last frame (a frame's MaxDensityError),
        # counted only for states of steps after that frame's: a resumed run re-evaluates the
        # checkpoint's state, which belongs to the frame before.
        self._frame_error = -math.inf
        self._frame_step = -1
        self._compression = -1.0
        # A step has moved the particles since the last prepare() (a restored state is not one).
        self._stepped = False
        self.stats = RunStats()
        lim = scene.limits
        self.max_density_error = lim["max_density_error"]
        if not self.modified and "max_density_error" not in scene.raw.get("physics", {}).get("limits", {}):
            # The standard density is off by up to the density ratio at an interface (Figure 2).
            self.max_density_error = max(self.max_density_error, float(rho0.max() / rho0.min()))
        self.max_speed = lim["max_speed"]
        self.min_time_step = lim["min_time_step"]

    # -- one step, in pieces -------------------------------------------------------

    def _widen_neighbour_list(self, slots: int):
        cap = self.capacity
        self._nbr = np.zeros((cap, slots), np.int32)
        self._pair_g = np.zeros((cap, slots), np.float32)

    def _emit(self):
        n_before = self.n
        for e in self.emitters:
            k = e.emit_into(self.t, self.x, self.v, self.phase, self.ids, self.n, self.next_id)
            self.n += k
            self.next_id += k
        if self.dfsph and self.n > n_before:
            self._pi_rho[n_before:self.n] = 0.0
            self._pi_v[n_before:self.n] = 0.0
            self._p_acc[n_before:self.n] = 0.0

    def _sort(self):
        n, g = self.n, self.grid
        assign_cells(self.x, g, out=self._cell_of, n=n)
        counting_sort(self._cell_of, g, n=n, cell_start=self._cell_start, order=self._order)
        _gather(n, self._order, self.x, self.v, self.phase, self.ids, self._x2, self._v2, self._phase2, self._ids2)
        self.x, self._x2 = self._x2, self.x
        self.v, self._v2 = self._v2, self.v
        self.phase, self._phase2 = self._phase2, self.phase
        self.ids, self._ids2 = self._ids2, self.ids
        if self.dfsph:  # the warm starts follow their particles (the Jacobi buffers are scratch here)
            _df._gather3(n, self._order, self._pi_rho, self._pi_v, self._p_acc, self._kappa, self._kappa_next,
                         self._phi)
            self._pi_rho, self._kappa = self._kappa, self._pi_rho
            self._pi_v, self._kappa_next = self._kappa_next, self._pi_v
            self._p_acc, self._phi = self._phi, self._p_acc

    def _density(self):
        b, n, lists = self.boundary, self.n, self._lists
        while True:
            _density_pass(n, self.x, self.phase, lists.fluid, lists.fluid_count, b.positions, b.volumes,
                          lists.boundary_start, lists.boundary, self.h, self.mass, self.rest_density, self.tait_b,
                          self.scene.gamma, self.delta_lattice, self.modified, self.delta, self.density, self.volume,
                          self._tait if self.dfsph else self.pressure, self._bgrad, self._nbr, self._nbr_count, self._pair_g, self._mixed)
            most = int(self._nbr_count[:n].max()) if n else 0
            if most <= self._nbr.shape[1]:
                break
            self._widen_neighbour_list(most + 16)  # rare: a strongly compressed cluster
        if self.n:
            worst, err, compression = _worst_density_error(self.n, self.density, self.phase, self.rest_density)
            if not err <= self.max_density_error:  # also catches NaN
                self._fail(f"density error {err:.3g} beyond the limit {self.max_density_error:g} "
                           "(physics.limits.max_density_error)", particle=worst)
            self._compression = compression
        if self.dfsph:
            _df._alpha_pass(n, self.x, self.phase, self._inv_mass, self._nbr, self._nbr_count, self._pair_g,
                            self._bgrad, b.positions, lists.boundary_start, lists.boundary, self.h, self.delta_lattice,
                            _df.C_B, self._den_floor, self._alpha, self._active, self.v, self.delta, self._pi_rho,
                            self._pi_v, self._p_acc, self._t_acc, self.pressure, self._speed2, self._zero)

    def _forces(self):
        n, b, lists = self.n, self.boundary, self._lists
        sigma = self.scene.interfacial_tension
        if self.tension:
            _colour_pass(n, self.x, self.phase, self.volume, self._nbr, self._nbr_count, self._mixed, self.h, self.colour)
            _normal_pass(n, self.x, self.volume, self.colour, self._nbr, self._nbr_count, self._pair_g, self._mixed,
                         self.h, self.normal, self.nhat)
        _force_pass(n, self.x, self.v, self.phase, self.volume, self._force_pressure, self._bgrad,
                    self._nbr, self._nbr_count, self._pair_g, b.positions, b.friction_volumes, lists.boundary_start,
                    lists.boundary, self.h, self.mass, self.dyn_viscosity, self.delta_lattice, self.modified,
                    self.no_slip, sigma if self.tension else 0.0,
                    self.normal, self.nhat, self.curvature, self.scene.gravity, self.accel)

    def _checked_speeds(self) -> tuple[float, float]:
        """The largest speed and acceleration of the fluid [m/s, m/s^2]; the run stops where
        either is not finite or the speed passes ``physics.limits.max_speed``."""
        n = self.n
        _squared_norms(n, self.v, self.accel, self._speed2, self._accel2)
        vmax = math.sqrt(self._speed2[:n].max()) if n else 0.0
        amax = math.sqrt(self._accel2[:n].max()) if n else 0.0
        if not (math.isfinite(vmax) and math.isfinite(amax)):
            self._fail("non-finite velocity or acceleration")
        if vmax > self.max_speed:
            self._fail(f"speed {vmax:.4g} m/s beyond the limit {self.max_speed:g} m/s (physics.limits.max_speed)",
                       particle=int(np.argmax(self._speed2[:n])))
        return vmax, amax

    def _time_step(self, limit: float) -> float:
        vmax, amax = self._checked_speeds()
        sc = self.scene
        dt = sc.cfl * self.d / (sc.speed_of_sound + vmax)  # CFL (docs/method.md, "Time step")
        if amax > 0:
            dt = min(dt, 0.25 * math.sqrt(self.d / amax))  # force criterion
        if self.max_kinematic_viscosity > 0:
            dt = min(dt, 0.125 * self.h**2 / self.max_kinematic_viscosity)  # viscous criterion
        if dt < self.min_time_step:
            self._fail(f"time step {dt:.3g} s collapsed below the floor {self.min_time_step:.3g} s "
                       "(physics.limits.min_time_step)", particle=int(np.argmax(self._accel2[:self.n])))
        return min(dt, sc.max_time_step, limit)

    # -- dfsph ------------------------------------------------------------------------

    def _step_caps(self) -> float:
        """The dfsph step's bounds that need no acceleration: viscous, capillary, max_time_step [s]."""
        sc = self.scene
        dt = sc.max_time_step
        if self.max_kinematic_viscosity > 0:
            dt = min(dt, 0.125 * self.h**2 / self.max_kinematic_viscosity)  # viscous criterion
        if self.tension:  # Brackbill's capillary condition (explicit tension)
            dt = min(dt, math.sqrt(float(self.rest_density.min()) * self.d**3 / (2 * math.pi * sc.interfacial_tension)))
        return dt

    def _reference_dt(self) -> float:
        """The divergence solve's time scale [s], from the state alone: cfl d / |v|_max and the
        force criterion for gravity, with the caps of :meth:`_step_caps` (no previous dt enters,
        so a step truncated to land on a frame changes nothing after it)."""
        n, sc = self.n, self.scene
        vmax = math.sqrt(self._speed2[:n].max())  # |v|^2 from the alpha pass of prepare()
        dt = self._step_caps()
        if vmax > 0:
            dt = min(dt, min(sc.cfl, DFSPH_MAX_SHIFT) * self.d / vmax)
        g = float(np.sqrt(np.sum(sc.gravity**2)))
        if g > 0:
            dt = min(dt, 0.25 * math.sqrt(self.d / g))
        if not math.isfinite(dt):  # at rest, no force: the WCSPH step
            dt = sc.cfl * self.d / sc.speed_of_sound
        return dt

    def _time_step_dfsph(self, limit: float) -> float:
        vmax, amax = self._checked_speeds()
        sc = self.scene
        dt = self._step_caps()
        shift = min(sc.cfl, DFSPH_MAX_SHIFT) * self.d
        if amax > 0:  # Courant on the flow's own speed after the kick: (vmax + amax dt) dt <= shift
            dt = min(dt, 2 * shift / (vmax + math.sqrt(vmax * vmax + 4 * amax * shift)))
        elif vmax > 0:
            dt = min(dt, shift / vmax)
        if amax > 0:
            dt = min(dt, 0.25 * math.sqrt(self.d / amax))  # force criterion (non-pressure forces)
        if not math.isfinite(dt):
            dt = sc.cfl * self.d / sc.speed_of_sound
        if dt < self.min_time_step:
            self._fail(f"time step {dt:.3g} s collapsed below the floor {self.min_time_step:.3g} s "
                       "(physics.limits.min_time_step)", particle=int(np.argmax(self._accel2[:self.n])))
        if dt < limit < 2 * dt:
            # Two equal steps to the frame rather than a full one and a sliver: a short step's
            # solve corrects the standing compression in little time, with a pressure as 1/dt^2.
            return 0.5 * limit
        return min(dt, limit)

    def _solve(self, stored, warm, base, scale, is_density, tol) -> tuple[int, float]:
        """Relaxed Jacobi from ``warm`` times the stored pi (:func:`mpfluids.sph.dfsph._solve`);
        the result (u or w) in ``_work3``, the unknown in ``_kappa``. Returns the iterations
        and max |result|^2."""
        k, capped, flipped, out_max2 = _df._solve(
            self.n, self.x, self.phase, self._inv_mass, self._nbr, self._nbr_count, self._pair_g, self._bgrad,
            self.delta_lattice, self.delta, is_density, self._alpha, self._active, base, scale, stored, warm, tol,
            DFSPH_MEAN_FRACTION * tol, DFSPH_MAX_ITERATIONS, self._kappa, self._kappa_next, self._work3,
            self._resid, self._lcp)
        if flipped:
            self._kappa, self._kappa_next = self._kappa_next, self._kappa
        if capped:
            self.stats.capped_solves += 1
        return k, out_max2

    def _advance_dfsph(self, limit: float) -> float:
        """One DFSPH step after :meth:`prepare` (BK17 Algorithm 1): divergence solve, non-pressure
        forces, dt, constant-density solve, x += u, v = u / dt."""
        n, sc = self.n, self.scene
        if n:
            dt_v = self._reference_dt()
            k, _ = self._solve(self._pi_v, DFSPH_WARM_START_V * dt_v, self.v, 1.0, False,
                               sc.divergence_tolerance / dt_v)
            self.stats.divergence_iterations += k
            self.v, self._work3 = self._work3, self.v  # v = w
            # the impulse phi (stored as phi / dt_v: an impulse against the divergence of about a step)
            self._kappa, self._phi = self._phi, self._kappa
        self._forces()
        dt = self._time_step_dfsph(limit)
        if n:
            vstar = self._v2  # v + dt a (_v2 is scratch between sorts); v stays for a retry
            shift2 = (min(sc.cfl, DFSPH_MAX_SHIFT) * self.d) ** 2  # the Courant bound's shift
            for attempt in range(DFSPH_TRIES):
                _df._kick(n, self.v, self.accel, dt, vstar)
                k, umax2 = self._solve(self._pi_rho, DFSPH_WARM_START * dt * dt, vstar, dt, True,
                                       DFSPH_SAFETY * sc.density_tolerance)
                self.stats.density_iterations += k
                if not umax2 > shift2 or dt <= self.min_time_step:
                    break
                _df._store(n, self._kappa, 1.0 / (dt * dt), self._pi_rho)  # the retry starts from this pressure
                dt = max(0.9 * dt * math.sqrt(shift2 / umax2), self.min_time_step)
                self.stats.retried_steps += 1
            _df._finish(n, self.x, self.v, self._work3, dt, self._kappa, self._phi, dt_v, self.delta, self._pi_rho,
                        self._pi_v, self._p_acc)
            self._t_acc += dt
        keep_inside(sc.container, n, self.x, self.v, particle_diameter=self.d)
        self.t += dt
        self.step_count += 1
        self.last_dt = dt
        self._stepped = True
        return dt

    def _fail(self, what: str, particle: int | None = None):
        n = self.n
        if particle is None:
            bad = np.where(~np.isfinite(self._speed2[:n]) | ~np.isfinite(self._accel2[:n]))[0]
            particle = int(bad[0]) if len(bad) else int(np.argmax(self._speed2[:n]))
        i = particle
        ph = self.scene.phases[self.phase[i]].name
        raise SimulationError(
            f"simulation unstable at step {self.step_count}, t = {self.t:.6g} s: {what}; worst particle id "
            f"{int(self.ids[i])} of phase {ph!r} at {np.round(self.x[i], 4).tolist()}")

    # -- public ----------------------------------------------------------------------

    def _build_lists(self):
        b = self.boundary
        self._lists.build(self.n, self.x, self._cell_start, self.grid, b.positions, b.cell_start, self._boundary_near,
                          self.list_radius)
        self._lists_valid = True
        self.stats.list_builds += 1

    def prepare(self, *, rebuild: bool = False):
        """Emit, (when due) sort and build the Verlet lists, and evaluate densities at the current time (no time advance).

        Parameters
        ----------
        rebuild : bool, optional, keyword-only
            Sort and build the lists even if they are still valid (:meth:`run` does at
            every frame, so that a run resumed from a frame's checkpoint repeats it).
        """
        n_before = self.n
        self._emit()
        self._update_lists(rebuild or self.n != n_before)
        self._density()
        if self.dfsph and self._stepped:
            # The solve bounds the linearised compression; where the realised one (a step's
            # second-order part, largest where light particles are pressed onto a wall) is
            # above the target, the positions are corrected at once (not in a state a resume
            # restores, which no step produced).
            for _ in range(DFSPH_CORRECTIONS):
                if not self._realised_compression() > self.scene.density_tolerance:
                    break
                self._correct_positions()
                self._update_lists(rebuild)
                self._density()
        self._stepped = False
        if self.n:
            if self.step_count > self._frame_step:
                self._frame_error = max(self._frame_error, self._compression)
            if self.step_count > 0:  # the realised largest compression of a state a step produced
                comp = self._realised_compression()
                if comp > self.stats.max_compression:
                    self.stats.max_compression = comp

    def _update_lists(self, rebuild: bool):
        """Sort and build the Verlet lists when ``rebuild``, when they are invalid or when a
        particle has moved beyond half the skin."""
        if (rebuild or not self._lists_valid
                or not self._lists.max_shift(self.n, self.x) <= 0.5 * (self.list_radius - self.h)):
            self._sort()
            self._build_lists()

    def _realised_compression(self) -> float:
        """max_i delta_i / delta_lattice - 1 of the current state (its densities evaluated)."""
        return float(self.delta[:self.n].max()) / self.delta_lattice - 1.0

    def _correct_positions(self):
        """A constant-density solve of the current state with no velocity (u = the pressure's
        displacement alone) and x += u: one Newton step on the realised compression. The
        velocities stay; the next step's divergence solve takes out what drives the
        compression. (Its pressure is not added to the frame's mean: it acts in no time.)"""
        n = self.n
        k, _ = self._solve(self._pi_rho, 0.0, self._zero3, 1.0, True, DFSPH_SAFETY * self.scene.density_tolerance)
        self.stats.density_iterations += k
        self.stats.corrections += 1
        _df._displace(n, self.x, self._work3)
        keep_inside(self.scene.container, n, self.x, self.v, particle_diameter=self.d)

    def advance(self, limit: float = math.inf) -> float:
        """One time step after :meth:`prepare`: forces (Eqs. 5/17, 6, 18-21), dt (CFL), symplectic Euler.

        Parameters
        ----------
        limit : float, optional
            Largest dt [s] (to land on a frame time).

        Returns
        -------
        float
            The step's dt [s].
        """
        if self.dfsph:
            return self._advance_dfsph(limit)
        self._forces()
        dt = self._time_step(limit)
        _integrate(self.n, self.x, self.v, self.accel, dt)
        keep_inside(self.scene.container, self.n, self.x, self.v, particle_diameter=self.d)
        self.t += dt
        self.step_count += 1
        self.last_dt = dt
        return dt

    def step(self) -> float:
        """prepare + advance."""
        self.prepare()
        return self.advance()

    def fields_by_id(self) -> dict:
        """The active particles' fields in id order (stable across frames), as 1-D arrays."""
        n = self.n
        inv = np.empty(n, np.int64)
        inv[self.ids[:n]] = np.arange(n)
        x, v = self.x[inv], self.v[inv]
        return {"x": x[:, 0].copy(), "y": x[:, 1].copy(), "z": x[:, 2].copy(),
                "vx": v[:, 0].copy(), "vy": v[:, 1].copy(), "vz": v[:, 2].copy(),
                "phase": self.phase[inv].copy(), "density": self.density[inv].copy(),
                "pressure": self.pressure[inv].copy(), "id": np.arange(n, dtype=np.int64)}

    def file_attributes(self) -> dict:
        sc = self.scene
        return {
            "particle_diameter": sc.particle_diameter, "support_radius": sc.support_radius,
            "rest_density": sc.rest_densities, "phase_names": [p.name for p in sc.phases],
            "phase_colors": np.array([p.colour for p in sc.phases]), "scene": sc.source_text,
            "scene_name": sc.name, "scale": sc.scale, "density_model": self.density_model,
            "mass": self.mass, "speed_of_sound": sc.speed_of_sound, "mpfluids_version": __version__,
            "pressure_solver": sc.pressure_solver,
            **({"max_density_error": sc.density_tolerance, "max_divergence_error": sc.divergence_tolerance}
               if self.dfsph else {}),
        }

    # -- checkpoints -------------------------------------------------------------------

    def fingerprint(self) -> str:
        """Hash of everything that decides the frames (scene text, scale, density model)."""
        sc = self.scene
        text = f"{sc.source_text}\n{sc.scale!r}\n{self.density_model}\n{json.dumps(sc.raw, sort_keys=True, default=str)}"
        return hashlib.sha256(text.encode()).hexdigest()

    def checkpoint_state(self) -> dict:
        """Everything needed to continue bitwise identically: the arrays in their
        cell-sorted memory order (the order decides every neighbour sum), time, counters,
        emitter state. Valid right after a frame (after :meth:`prepare`, before :meth:`advance`)."""
        n = self.n
        return {
            "x": self.x[:n].copy(), "v": self.v[:n].copy(), "phase": self.phase[:n].copy(), "ids": self.ids[:n].copy(),
            "t": np.float64(self.t), "step_count": np.int64(self.step_count), "next_frame": np.int64(self.next_frame),
            "next_id": np.int64(self.next_id), "emitted": np.array([e.emitted for e in self.emitters], np.int64),
            "emit_next_time": np.array([e.next_time for e in self.emitters], np.float64),
            "fingerprint": np.array(self.fingerprint()),
            # dfsph: the last step's pressures (the warm starts) decide the next step's iterations
            **({"pi_rho": self._pi_rho[:n].copy(), "pi_v": self._pi_v[:n].copy()} if self.dfsph else {}),
        }

    def restore_state(self, state, *, source: str = "checkpoint"):
        """Inverse of :meth:`checkpoint_state`; refuses a checkpoint of another scene."""
        if str(state["fingerprint"]) != self.fingerprint():
            raise SimulationError(f"{source}: was written for another scene or settings (scene text, scale or "
                                  "density model differ); cannot resume")
        n = int(state["x"].shape[0])
        if n > self.capacity:
            raise SimulationError(f"{source}: holds {n} particles, more than this scene's capacity {self.capacity}")
        self.x[:n], self.v[:n], self.phase[:n], self.ids[:n] = state["x"], state["v"], state["phase"], state["ids"]
        if self.dfsph:
            self._pi_rho[:n], self._pi_v[:n] = state["pi_rho"], state["pi_v"]
        self.n = n
        self.t = float(state["t"])
        self.step_count = int(state["step_count"])
        self.next_frame = int(state["next_frame"])
        self.next_id = int(state["next_id"])
        self._frame_error, self._frame_step = -math.inf, self.step_count
        self._lists_valid = False  # the positions changed under the lists
        self._stepped = False
        if self.dfsph:  # a checkpoint is of a frame: the pressure means start afresh (as after a frame)
            self._p_acc[:n] = 0.0
            self._t_acc = 0.0
        for e, emitted, nt in zip(self.emitters, state["emitted"], state["emit_next_time"]):
            e.emitted, e.next_time = int(emitted), float(nt)

    def run(self, writer=None, *, end_time: float | None = None, progress: bool = False, on_frame=None) -> RunStats:
        """Run to ``end_time`` (default the scene's), writing a frame every frame interval.

        Frames are written at t = k * frame_interval (the step lands on them exactly)
        after densities are evaluated at that time; frame 0 is the initial state.
        """
        sc = self.scene
        end = sc.end_time if end_time is None else end_time
        interval = sc.frame_interval
        tol = 1e-9 * interval
        bar = None
        if progress:
            from tqdm import tqdm
            bar = tqdm(total=round(end, 6), unit="s", mininterval=1.0, bar_format=(
                "{l_bar}{bar}| {n:.3f}/{total:.3f} s simulated [{elapsed}<{remaining}{postfix}]"))
        t_wall0 = _time.perf_counter()
        steps0 = self.step_count
        try:
            while True:
                frame_due = self.t >= self.next_frame * interval - tol
                self.prepare(rebuild=frame_due)
                if frame_due:
                    frame = self.next_frame
                    self.next_frame += 1
                    if writer is not None:
                        largest = self._frame_error if self._frame_error > -math.inf else math.nan  # no particles
                        writer.write(self.t, self.fields_by_id(), attrs={
                            "Steps": np.int64(self.step_count), "MaxDensityError": np.float64(largest)})
                    self._frame_error, self._frame_step = -math.inf, self.step_count
                    if on_frame is not None:
                        on_frame(self, frame)
                    self.stats.frames += 1
                    if self.dfsph:  # the frames' pressure is the mean over the steps since the last one
                        self._p_acc[:self.n] = 0.0
                        self._t_acc = 0.0
                if self.t >= end - tol:
                    break
                t_before = self.t
                self.advance(limit=min(self.next_frame * interval, end) - self.t)
                self.stats.particle_steps += self.n
                if bar is not None:
                    bar.update(self.t - t_before)
                    if self.step_count % 20 == 0:
                        el = _time.perf_counter() - t_wall0
                        bar.set_postfix_str(f"{(self.step_count - steps0) / el:.1f} steps/s, n={self.n}")
        finally:
            if bar is not None:
                bar.close()
            self.stats.steps += self.step_count - steps0
            self.stats.wall_seconds += _time.perf_counter() - t_wall0
        return self.stats
