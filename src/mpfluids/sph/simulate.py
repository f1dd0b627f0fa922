"""The time loop: emit, sort by cell, density, forces, adaptive step, symplectic Euler, frames.

Every per-particle operation is a numba kernel over preallocated arrays (sized for the
fluid plus everything the emitters can add), so a step allocates nothing per particle.
Particles are re-sorted by cell every step with a stable counting sort, and each kernel
writes only its own particle with a fixed neighbour order: a rerun of the same scene
gives bitwise-identical frames, with any thread count.
"""

from __future__ import annotations

import math
import time as _time
from dataclasses import dataclass

import numba as nb
import numpy as np

from .. import __version__
from ..kernels import lattice_number_density
from ..neighbors import CellGrid, assign_cells, counting_sort
from ..scene import Scene
from .boundary import build_boundary
from .density import density_pass
from .emitter import Emitter
from .forces import colour_pass, force_pass, integrate, normal_pass, squared_norms
from .initial import fluid_particles

__all__ = ["Simulator", "SimulationError", "RunStats"]


class SimulationError(RuntimeError):
    """The simulation became unstable; the message names step, time, phase and particle."""


@nb.njit(cache=True, parallel=True)
def _gather(n, order, x, v, phase, ids, x2, v2, phase2, ids2):
    for s in nb.prange(n):
        i = order[s]
        x2[s, 0] = x[i, 0]
        x2[s, 1] = x[i, 1]
        x2[s, 2] = x[i, 2]
        v2[s, 0] = v[i, 0]
        v2[s, 1] = v[i, 1]
        v2[s, 2] = v[i, 2]
        phase2[s] = phase[i]
        ids2[s] = ids[i]


@dataclass
class RunStats:
    steps: int = 0
    particle_steps: int = 0
    wall_seconds: float = 0.0
    frames: int = 0

    @property
    def particle_steps_per_second(self) -> float:
        return self.particle_steps / self.wall_seconds if self.wall_seconds > 0 else 0.0


class Simulator:
    """Multiphase WCSPH with the modified density model (paper sections 3-4).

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

        x0, ph0 = fluid_particles(scene)
        self.emitters = [Emitter.from_spec(e, d) for e in scene.emitters]
        cap = len(x0) + sum(e.capacity(scene.end_time) for e in self.emitters)
        self.capacity = cap

        lo, hi = scene.container.bounds()
        for e in self.emitters:
            lo, hi = np.minimum(lo, e.sites.min(axis=0)), np.maximum(hi, e.sites.max(axis=0))
        if len(x0):
            lo, hi = np.minimum(lo, x0.min(axis=0)), np.maximum(hi, x0.max(axis=0))
        # Cells of h / 2 searched two cells deep: fewer candidate pairs than cells of h.
        self.reach = 2
        self.grid = CellGrid.covering(lo, hi, h / self.reach, margin_cells=2 * self.reach)
        self.boundary = build_boundary(scene.container, d, h, self.grid)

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
        self.tension = scene.interfacial_tension > 0
        pt = cap if self.tension else 1
        self.colour = np.zeros((pt, P), f8)
        self.shepard = np.zeros(pt, f8)
        self.normal = np.zeros((pt, P, 3), f8)
        self.nhat = np.zeros((pt, P, 3), f8)
        self.curvature = np.zeros((pt, P), f8)

        n0 = len(x0)
        self.x[:n0] = x0
        self.phase[:n0] = ph0
        self.ids[:n0] = np.arange(n0)
        self.n = n0
        self.next_id = n0
        self.t = 0.0
        self.step_count = 0
        self.last_dt = 0.0
        self.stats = RunStats()

    # -- one step, in pieces -------------------------------------------------------

    def _emit(self):
        for e in self.emitters:
            k = e.emit_into(self.t, self.x, self.v, self.phase, self.ids, self.n, self.next_id)
            self.n += k
            self.next_id += k

    def _sort(self):
        n, g = self.n, self.grid
        assign_cells(self.x, g, out=self._cell_of, n=n)
        counting_sort(self._cell_of, g, n=n, cell_start=self._cell_start, order=self._order)
        _gather(n, self._order, self.x, self.v, self.phase, self.ids, self._x2, self._v2, self._phase2, self._ids2)
        self.x, self._x2 = self._x2, self.x
        self.v, self._v2 = self._v2, self.v
        self.phase, self._phase2 = self._phase2, self.phase
        self.ids, self._ids2 = self._ids2, self.ids

    def _density(self):
        g, b = self.grid, self.boundary
        density_pass(self.n, self.x, self.phase, self._cell_start, b.positions, b.volumes, b.cell_start,
                     g.origin, 1.0 / g.cell_size, g.dims, self.reach, self.h, self.mass, self.rest_density, self.tait_b,
                     self.scene.gamma, self.delta_lattice, self.modified,
                     self.delta, self.density, self.volume, self.pressure)

    def _forces(self):
        g, b, n = self.grid, self.boundary, self.n
        sigma = self.scene.interfacial_tension
        if self.tension:
            colour_pass(n, self.x, self.phase, self.volume, self._cell_start, g.origin, 1.0 / g.cell_size, g.dims,
                        self.reach, self.h, self.colour, self.shepard)
            normal_pass(n, self.x, self.volume, self.colour, self._cell_start, g.origin, 1.0 / g.cell_size, g.dims,
                        self.reach, self.h, self.normal, self.nhat)
        force_pass(n, self.x, self.v, self.phase, self.volume, self.density, self.pressure, self._cell_start,
                   b.positions, b.volumes, b.cell_start, g.origin, 1.0 / g.cell_size, g.dims, self.reach, self.h, self.mass,
                   self.dyn_viscosity, self.delta_lattice, self.modified, sigma if self.tension else 0.0,
                   self.normal, self.nhat, self.shepard, self.curvature, self.scene.gravity, self.accel)

    def _time_step(self, limit: float) -> float:
        n = self.n
        squared_norms(n, self.v, self.accel, self._speed2, self._accel2)
        vmax = math.sqrt(self._speed2[:n].max()) if n else 0.0
        amax = math.sqrt(self._accel2[:n].max()) if n else 0.0
        if not (math.isfinite(vmax) and math.isfinite(amax)):
            self._fail("non-finite velocity or acceleration")
        sc = self.scene
        dt = sc.cfl * self.d / (sc.speed_of_sound + vmax)  # CFL (METHOD-NOTES, "Time step")
        if amax > 0:
            dt = min(dt, 0.25 * math.sqrt(self.d / amax))  # force criterion
        if self.max_kinematic_viscosity > 0:
            dt = min(dt, 0.125 * self.h**2 / self.max_kinematic_viscosity)  # viscous criterion
        return min(dt, sc.max_time_step, limit)

    def _fail(self, what: str):
        n = self.n
        bad = np.where(~np.isfinite(self._speed2[:n]) | ~np.isfinite(self._accel2[:n]))[0]
        i = int(bad[0]) if len(bad) else int(np.argmax(self._speed2[:n]))
        ph = self.scene.phases[self.phase[i]].name
        raise SimulationError(
            f"simulation unstable at step {self.step_count}, t = {self.t:.6g} s: {what}; worst particle id "
            f"{int(self.ids[i])} of phase {ph!r} at {np.round(self.x[i], 4).tolist()}")

    # -- public ----------------------------------------------------------------------

    def prepare(self):
        """Emit, sort and evaluate densities at the current time (no time advance)."""
        self._emit()
        self._sort()
        self._density()

    def advance(self, limit: float = math.inf) -> float:
        """One time step after :meth:`prepare`; ``limit`` caps dt [s]. Returns dt."""
        self._forces()
        dt = self._time_step(limit)
        integrate(self.n, self.x, self.v, self.accel, dt)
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
            "phase_colors": np.array([p.color for p in sc.phases]), "scene": sc.source_text,
            "scene_name": sc.name, "scale": sc.scale, "density_model": self.density_model,
            "mass": self.mass, "speed_of_sound": sc.speed_of_sound, "mpfluids_version": __version__,
        }

    def run(self, writer=None, *, end_time: float | None = None, progress: bool = False, on_frame=None) -> RunStats:
        """Run to ``end_time`` (default the scene's), writing a frame every frame interval.

        Frames are written at t = k * frame_interval (the step lands on them exactly)
        after densities are evaluated at that time; frame 0 is the initial state.
        """
        sc = self.scene
        end = sc.end_time if end_time is None else end_time
        interval = sc.frame_interval
        frame = int(round(self.t / interval)) if self.t > 0 else 0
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
                self.prepare()
                if self.t >= frame * interval - tol:
                    if writer is not None:
                        writer.write(self.t, self.fields_by_id())
                    if on_frame is not None:
                        on_frame(self, frame)
                    self.stats.frames += 1
                    frame += 1
                if self.t >= end - tol:
                    break
                t_before = self.t
                self.advance(limit=min(frame * interval, end) - self.t)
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
