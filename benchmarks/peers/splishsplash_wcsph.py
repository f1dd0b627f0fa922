#!/usr/bin/env python
# Copied from the team's shared/peers/bench_splishsplash.py (our script, not the peer's code).
"""Headless SPlisHSPlasH WCSPH two-phase dam-break benchmark (one configuration per process).

Usage (in an environment with pySPlisHSPlasH installed; threads via OMP_NUM_THREADS):
    OMP_NUM_THREADS=2 python bench_splishsplash.py --n 20000 --steps 300
Prints one JSON line with the timing figures (and appends it to --out if given).

Scene: rectangular tank (UnitBox.obj scaled, inverted volume map = fluid inside),
heavy block (rho0=1000) at -x end, light block (rho0=200) at +x end, each holding
n/2 particles on a regular grid with spacing 2r = 0.1 (denseMode 0).
Fixed time step (cflMethod 0, timeStepSize 5e-4), WCSPH (simulationMethod 0),
cubic spline kernel, Akinci et al. 2012 boundary particles (boundaryHandlingMethod 0)
unless --boundary 2 (Bender et al. 2019 volume maps; unstable here, see README).
"""
import argparse
import ctypes
import json
import os
import sys
import tempfile
import time

# Work-around: the pySPlisHSPlasH 2.19.0 wheel segfaults on import on this machine
# (bundled libGLdispatch vs system libGLX: __glDispatchInit jumps to NULL).
# Loading the system libGLdispatch globally first avoids it (same as LD_PRELOAD).
try:
    ctypes.CDLL("libGLdispatch.so.0", mode=ctypes.RTLD_GLOBAL)
except OSError:
    pass
import pysplishsplash as sph  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.dirname(HERE))
from _blocks import block_dims  # noqa: E402  (the same blocks as bench_sph.py)
VENV_BIN = os.path.dirname(sys.executable)
UNITBOX = os.path.join(VENV_BIN, "data", "models", "UnitBox.obj")

R = 0.05          # particle radius
D = 2 * R         # spacing


def make_scene(n_total, boundary=2, kernel=None, viscosity=0.01, stiffness=50000.0,
               exponent=7.0, dt=5e-4, rho_heavy=1000.0, rho_light=200.0, gap=R):
    """SPlisHSPlasH scene (dict for its JSON scene format) of the benchmark's two dam-break blocks.

    Parameters
    ----------
    n_total : int
        Fluid particles, both blocks (:func:`block_dims` per block).
    boundary, kernel : int, optional
        SPlisHSPlasH boundary handling and kernel method codes.
    viscosity : float
        Kinematic viscosity [m^2/s].
    stiffness, exponent : float
        WCSPH stiffness [Pa] and exponent.
    dt : float
        Fixed time step [s].
    rho_heavy, rho_light : float
        Rest densities [kg/m^3].
    gap : float
        Distance of the first particle from the wall [m].

    Returns
    -------
    scene : dict
    dims : tuple of 3 int
        Particles per block along x, y (up), z.
    """
    nx, ny, nz = block_dims(n_total // 2)
    # FluidBlocks place round(L/D)-1 particles per axis, first one at min + D.
    # Shift block min by gap-D so that the first particle sits `gap` from the wall.
    bw, bh, bd = (nx + 1) * D, (ny + 1) * D, (nz + 1) * D
    Lx = 3.0 * nx * D                    # tank length (3x block width)
    Ly = 1.5 * ny * D                    # tank height (1.5x block height)
    Lz = (nz - 1) * D + 2 * gap          # tank depth: blocks fill it, `gap` to both walls
    x0, z0 = -Lx / 2, -Lz / 2
    s = gap - D
    cfg = {
        "particleRadius": R,
        "simulationMethod": 0,            # WCSPH
        "gravitation": [0, -9.81, 0],
        "cflMethod": 0,                   # no CFL: fixed time step
        "timeStepSize": dt,
        "boundaryHandlingMethod": boundary,
        "enableZSort": True,
        "WCSPH": {"stiffness": stiffness, "exponent": exponent},
    }
    if kernel is not None:
        cfg["kernel"] = kernel
        cfg["gradKernel"] = kernel
    mats = []
    for mid, rho in (("heavy", rho_heavy), ("light", rho_light)):
        m = {"id": mid, "density0": rho, "colorMapType": 1}
        if viscosity > 0:
            m["viscosityMethod"] = 1      # "Standard" viscosity (XSPH-like artificial visc.)
            m["Standard viscosity"] = {"viscosity": viscosity}
        else:
            m["viscosityMethod"] = 0
        mats.append(m)
    box = {
        "geometryFile": UNITBOX,
        "translation": [0, Ly / 2, 0],
        "scale": [Lx, Ly, Lz],
        "isDynamic": False,
        "isWall": True,
        "mapInvert": True,
        "mapThickness": 0.0,
        "mapResolution": [40, 30, 20],
    }
    blocks = [
        {"id": "heavy", "denseMode": 0,
         "start": [x0 + s, s, z0 + s], "end": [x0 + s + bw, s + bh, z0 + s + bd]},
        {"id": "light", "denseMode": 0,
         "start": [-x0 - s - bw, s, z0 + s], "end": [-x0 - s, s + bh, z0 + s + bd]},
    ]
    scene = {"Configuration": cfg, "Materials": mats, "RigidBodies": [box], "FluidBlocks": blocks}
    return scene, (nx, ny, nz)


def main():
    """Command line (``--help``): time the scene's steps, print ``RESULT {json}``."""
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=20000, help="total fluid particles (2 blocks)")
    ap.add_argument("--steps", type=int, default=200, help="timed steps")
    ap.add_argument("--warmup", type=int, default=10, help="untimed first steps")
    ap.add_argument("--boundary", type=int, default=0, help="0 Akinci2012 particles, 2 Bender2019 volume maps")
    ap.add_argument("--kernel", type=int, default=None,
                    help="kernel enum (0 cubic, 4 precomputed cubic; default = SPlisHSPlasH default for 3D)")
    ap.add_argument("--viscosity", type=float, default=0.01)
    ap.add_argument("--dt", type=float, default=5e-4)
    ap.add_argument("--stiffness", type=float, default=50000.0)
    ap.add_argument("--exponent", type=float, default=7.0)
    ap.add_argument("--gap", type=float, default=D, help="distance of outermost particles from the walls")
    ap.add_argument("--workdir", default=os.path.join(tempfile.gettempdir(), "perf_sph"))
    ap.add_argument("--out", default=None, help="append JSON line here")
    a = ap.parse_args()

    scene, dims = make_scene(a.n, a.boundary, a.kernel, a.viscosity, a.stiffness, a.exponent,
                             dt=a.dt, gap=a.gap)
    tag = f"wcsph2ph_n{a.n}_b{a.boundary}_k{a.kernel}_v{a.viscosity}_s{a.stiffness:g}_e{a.exponent:g}_g{a.gap:g}"
    os.makedirs(a.workdir, exist_ok=True)
    scene_file = os.path.join(a.workdir, tag + ".json")
    with open(scene_file, "w") as f:
        json.dump(scene, f, indent=1)

    nsteps_total = a.warmup + a.steps
    stop_at = (nsteps_total - 0.5) * a.dt      # stops after nsteps_total steps

    stamps = []

    def cb():
        stamps.append(time.perf_counter())

    t0 = time.perf_counter()
    base = sph.Exec.SimulatorBase()
    base.init(sceneFile=scene_file, useCache=True, outputDir=os.path.join(a.workdir, "out_" + tag),
              initialPause=False, useGui=False, stopAt=stop_at)
    base.setTimeStepCB(cb)
    base.initSimulation()                       # reads scene parameters (overwrites stopAt)
    base.setValueFloat(base.STOP_AT, stop_at)   # so set it afterwards
    sim = sph.Simulation.getCurrent()
    # 2.19 ignores the scene file's nested "WCSPH" block: set the parameters here, read them back
    ts = sim.getTimeStep()
    ts.setValueFloat(sph.TimeStepWCSPH.STIFFNESS, a.stiffness)
    ts.setValueFloat(sph.TimeStepWCSPH.EXPONENT, a.exponent)
    stiffness_used = ts.getValueFloat(sph.TimeStepWCSPH.STIFFNESS)
    t_init = time.perf_counter() - t0
    counts = [sim.getFluidModel(i).numActiveParticles() for i in range(sim.numberOfFluidModels())]
    ids = [sim.getFluidModel(i).getId() for i in range(sim.numberOfFluidModels())]
    rho0 = [sim.getFluidModel(i).getDensity0() for i in range(sim.numberOfFluidModels())]
    kernel_method = sim.getValueInt(sph.Simulation.KERNEL_METHOD)
    t1 = time.perf_counter()
    base.runSimulation()          # deferredInit (boundary maps) + headless loop until stopAt
    t_run = time.perf_counter() - t1
    tm = sph.TimeManager.getCurrent()
    sim_time = tm.getTime()
    dt_used = tm.getTimeStepSize()
    # sanity: positions finite, fraction of particles still inside tank
    import numpy as np
    ok = True
    ymax = vmax = rhomax = 0.0
    for i in range(sim.numberOfFluidModels()):
        fm = sim.getFluidModel(i)
        idx = range(0, fm.numActiveParticles(), 7)
        pos = np.array([fm.getPosition(j) for j in idx])
        vel = np.array([fm.getVelocity(j) for j in idx])
        rho = np.array([fm.getDensity(j) for j in idx]) / fm.getDensity0()
        ok &= bool(np.isfinite(pos).all())
        ymax = max(ymax, float(pos[:, 1].max()))
        vmax = max(vmax, float(np.linalg.norm(vel, axis=1).max()))
        rhomax = max(rhomax, float(rho.max()))
    base.cleanup()

    st = np.diff(np.array(stamps))          # per-step wall time (step k-1 end -> step k end)
    timed = st[a.warmup - 1:] if a.warmup >= 1 else st
    n = sum(counts)
    mean = float(timed.mean())
    res = {
        "tool": "SPlisHSPlasH " + "2.19.0", "method": "WCSPH", "tag": tag,
        "threads": os.environ.get("OMP_NUM_THREADS", "default"),
        "n_particles": n, "per_phase": dict(zip(ids, counts)), "rho0": dict(zip(ids, rho0)),
        "block_dims": dims, "boundary": a.boundary, "kernel_method_enum": kernel_method,
        "dt": dt_used, "steps_done": len(stamps), "timed_steps": int(timed.size),
        "sim_time": sim_time, "init_s": round(t_init, 3), "run_s": round(t_run, 3),
        "step_ms_mean": round(1e3 * mean, 3), "step_ms_median": round(1e3 * float(np.median(timed)), 3),
        "step_ms_min": round(1e3 * float(timed.min()), 3), "step_ms_max": round(1e3 * float(timed.max()), 3),
        "particle_steps_per_s": round(n / mean), "stiffness_used": stiffness_used, "finite": ok, "ymax_sample": round(ymax, 3),
        "vmax_sample": round(vmax, 3), "rho_rel_max_sample": round(rhomax, 4),
    }
    line = json.dumps(res)
    print("RESULT " + line, flush=True)
    if a.out:
        with open(a.out, "a") as f:
            f.write(line + "\n")


if __name__ == "__main__":
    main()
