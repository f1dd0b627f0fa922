#!/usr/bin/env python
# Our script (beside splishsplash_wcsph.py, whose scene it reuses), not the peer's code.
"""Headless SPlisHSPlasH DFSPH run of the two-phase dam break to a simulated time: time to solution.

Usage (threads via OMP_NUM_THREADS; LD_PRELOAD=libGLdispatch.so.0, see /work/shared/peers/README.md):
    OMP_NUM_THREADS=2 python splishsplash_dfsph.py --n 20000 --end 1.0 --max-error 1.0
Prints ``RESULT {json}``: wall and CPU time (all threads) from construction to the end of the run, steps, the
solver's iterations per step, and the largest density error max(rho/rho0) - 1 over every
particle after every step (read from the density field buffer, zero copy).

The scene is splishsplash_wcsph.make_scene's (the same blocks as benchmarks/bench_sph.py),
with DFSPH (simulationMethod 4), the CFL step (cflMethod 1, cflFactor and the step bounds
as given, SPlisHSPlasH's defaults 0.5, [1e-4, 5e-3] s), divergence solve on. MAX_ERROR and
MAX_ERROR_V are set through the API after initSimulation and read back (2.19 ignores some
nested scene values).
"""
import argparse
import json
import os
import tempfile
import time

import numpy as np

from splishsplash_wcsph import D, make_scene, sph


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=20000)
    ap.add_argument("--end", type=float, default=1.0, help="simulated time [s]")
    ap.add_argument("--max-error", type=float, default=1.0, help="DFSPH MAX_ERROR [percent, mean compression]")
    ap.add_argument("--max-error-v", type=float, default=0.1, help="DFSPH MAX_ERROR_V [percent]")
    ap.add_argument("--cfl-factor", type=float, default=0.5)
    ap.add_argument("--max-dt", type=float, default=0.005)
    ap.add_argument("--viscosity", type=float, default=0.01)
    ap.add_argument("--settle", type=float, default=0.1,
                    help="the largest error is also taken from this time on [s] (the start overlaps the walls)")
    ap.add_argument("--workdir", default=os.path.join(tempfile.gettempdir(), "perf_sph"))
    a = ap.parse_args()

    scene, dims = make_scene(a.n, 0, None, a.viscosity, gap=D)
    cfg = scene["Configuration"]
    cfg.update(simulationMethod=4, cflMethod=1, cflFactor=a.cfl_factor, cflMaxTimeStepSize=a.max_dt,
               timeStepSize=0.001)
    cfg.pop("WCSPH", None)
    cfg["DFSPH"] = {"maxError": a.max_error, "maxErrorV": a.max_error_v, "enableDivergenceSolver": True}
    tag = f"dfsph2ph_n{a.n}_e{a.max_error:g}_c{a.cfl_factor:g}"
    os.makedirs(a.workdir, exist_ok=True)
    scene_file = os.path.join(a.workdir, tag + ".json")
    with open(scene_file, "w") as f:
        json.dump(scene, f, indent=1)

    models = []
    worst = [0.0, 0.0]  # all steps; steps from t >= --settle
    per_step = []
    steps = [0]
    iters = [0, 0]

    stamps = []

    def cb():
        stamps.append(time.perf_counter())
        steps[0] += 1
        for fm, rho0 in models:
            rho = np.asarray(fm.getFieldBuffer("density"))[:fm.numActiveParticles()]
            e = float(rho.max()) / rho0 - 1.0
            if not e <= worst[0]:
                worst[0] = e
            if tm.getTime() >= a.settle and not e <= worst[1]:
                worst[1] = e
            per_step.append(e)
        iters[0] += ts.getValueInt(sph.TimeStepDFSPH.SOLVER_ITERATIONS)
        iters[1] += ts.getValueInt(sph.TimeStepDFSPH.SOLVER_ITERATIONS_V)

    t0, c0 = time.perf_counter(), time.process_time()
    base = sph.Exec.SimulatorBase()
    base.init(sceneFile=scene_file, useCache=True, outputDir=os.path.join(a.workdir, "out_" + tag),
              initialPause=False, useGui=False, stopAt=a.end)
    base.setTimeStepCB(cb)
    base.initSimulation()
    base.setValueFloat(base.STOP_AT, a.end)
    sim = sph.Simulation.getCurrent()
    tm = sph.TimeManager.getCurrent()
    ts = sim.getTimeStep()
    ts.setValueFloat(sph.TimeStepDFSPH.MAX_ERROR, a.max_error)
    ts.setValueFloat(sph.TimeStepDFSPH.MAX_ERROR_V, a.max_error_v)
    ts.setValueBool(sph.TimeStepDFSPH.USE_DIVERGENCE_SOLVER, True)
    sim.setValueFloat(sph.Simulation.CFL_FACTOR, a.cfl_factor)
    sim.setValueFloat(sph.Simulation.CFL_MAX_TIMESTEPSIZE, a.max_dt)
    used = {"max_error": ts.getValueFloat(sph.TimeStepDFSPH.MAX_ERROR),
            "max_error_v": ts.getValueFloat(sph.TimeStepDFSPH.MAX_ERROR_V),
            "simulation_method": sim.getValueInt(sph.Simulation.SIMULATION_METHOD),
            "cfl_method": sim.getValueInt(sph.Simulation.CFL_METHOD),
            "cfl_factor": sim.getValueFloat(sph.Simulation.CFL_FACTOR),
            "cfl_max_dt": sim.getValueFloat(sph.Simulation.CFL_MAX_TIMESTEPSIZE)}
    for i in range(sim.numberOfFluidModels()):
        fm = sim.getFluidModel(i)
        models.append((fm, fm.getDensity0()))
    base.runSimulation()
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    n = sum(fm.numActiveParticles() for fm, _ in models)
    # construction and deferred init (boundary sampling) up to the end of the first step
    first = {"init_and_first_step_s": round(stamps[0] - t0, 3) if stamps else None,
             "steps_after_first_s": round(stamps[-1] - stamps[0], 3) if stamps else None}
    base.cleanup()
    res = {"tool": "SPlisHSPlasH 2.19.0", "method": "DFSPH", "n_particles": n, "block_dims": dims,
           "threads": os.environ.get("OMP_NUM_THREADS", "default"), "end": a.end, "steps": steps[0],
           "wall_s": round(wall, 3), "cpu_s": round(cpu, 3), "density_iterations_per_step": round(iters[0] / max(steps[0], 1), 2),
           "divergence_iterations_per_step": round(iters[1] / max(steps[0], 1), 2),
           "max_density_error": round(worst[0], 5), "max_density_error_after_settle": round(worst[1], 5),
           "settle_s": a.settle,
           "max_density_error_per_step_first10": [round(e, 4) for e in per_step[:10]],
           "parameters_used": used, **first}
    print("RESULT " + json.dumps(res), flush=True)


if __name__ == "__main__":
    main()
