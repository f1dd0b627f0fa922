#!/usr/bin/env python
"""Produce the small SPlisHSPlasH export under this folder (run once; the output is committed).

Two fluid models, 'heavy' (1000 kg/m^3) and 'light' (500 kg/m^3), particle radius 0.05 m,
start as two side-by-side blocks in a closed tank and collapse into each other (WCSPH,
Akinci boundary particles, fixed step). SPlisHSPlasH writes its VTK legacy exporter's
files (``vtk/ParticleData_<model>_<frame>.vtk``) and its partio exporter's BGEO files
(``partio/ParticleData_<model>_<frame>.bgeo``), y up, with the particle attributes
velocity and density.

Usage (pySPlisHSPlasH 2.19 installed, the `bench` extra)::

    python tests/data/splishsplash/make_export.py

Writes ``scene.json`` (the scene given to SPlisHSPlasH), ``vtk/``, ``partio/`` and
``expected.json`` (particle counts per model and the tank's box, read from the simulator)
beside this script.
"""
import ctypes
import json
import os
import shutil
import sys
import tempfile
from pathlib import Path

try:  # pySPlisHSPlasH's bundled GL dispatch library clashes with the system one; load the system one first
    ctypes.CDLL("libGLdispatch.so.0", mode=ctypes.RTLD_GLOBAL)
except OSError:
    pass
import pysplishsplash as sph  # noqa: E402

HERE = Path(__file__).resolve().parent
RADIUS = 0.05
SPACING = 2 * RADIUS
DT = 1e-3
FPS = 25.0
N_EXPORTS = 5                 # SPlisHSPlasH exports at t = 0, 1/FPS, ..., numbered from 1
STOP_AT = (N_EXPORTS - 1) / FPS - 0.5 * DT
TANK = (3.0, 1.6, 1.2)        # x, y (up), z [m], centred on x = z = 0, floor at y = 0
BLOCK = (1.3, 1.0, 1.2)       # per fluid model [m]


def unit_box() -> str:
    """SPlisHSPlasH ships UnitBox.obj beside its `splash` script."""
    path = Path(sys.executable).parent / "data" / "models" / "UnitBox.obj"
    if not path.exists():
        sys.exit(f"{path} not found: is pySPlisHSPlasH installed in this interpreter?")
    return str(path)


def scene() -> dict:
    lx, ly, lz = TANK
    bx, by, bz = BLOCK
    z0 = -bz / 2
    return {
        "Configuration": {
            "particleRadius": RADIUS, "simulationMethod": 0, "gravitation": [0, -9.81, 0],
            "cflMethod": 0, "timeStepSize": DT, "boundaryHandlingMethod": 0, "enableZSort": False,
            "stopAt": STOP_AT, "dataExportFPS": FPS, "enableVTKExport": True, "enablePartioExport": True,
            "particleAttributes": "velocity;density",
        },
        "Materials": [
            {"id": "heavy", "density0": 1000.0, "viscosityMethod": 1, "viscosity": 0.01},
            {"id": "light", "density0": 500.0, "viscosityMethod": 1, "viscosity": 0.01},
        ],
        "RigidBodies": [{
            "geometryFile": unit_box(), "translation": [0, ly / 2, 0], "scale": [lx, ly, lz],
            "isDynamic": False, "isWall": True, "mapInvert": True, "mapThickness": 0.0,
            "mapResolution": [30, 20, 20]}],
        "FluidBlocks": [
            {"id": "heavy", "denseMode": 0, "start": [-lx / 2, 0.0, z0], "end": [-lx / 2 + bx, by, z0 + bz]},
            {"id": "light", "denseMode": 0, "start": [lx / 2 - bx, 0.0, z0], "end": [lx / 2, by, z0 + bz]},
        ],
    }


def main():
    sc = scene()
    work = Path(tempfile.mkdtemp(prefix="splishsplash_"))
    scene_file = work / "scene.json"
    scene_file.write_text(json.dumps(sc, indent=1))
    base = sph.Exec.SimulatorBase()
    base.init(sceneFile=str(scene_file), useCache=False, outputDir=str(work / "out"), initialPause=False,
              useGui=False, stopAt=STOP_AT)
    base.initSimulation()
    base.setValueFloat(base.STOP_AT, STOP_AT)  # reading the scene overwrites it
    sim = sph.Simulation.getCurrent()
    ts = sim.getTimeStep()
    ts.setValueFloat(sph.TimeStepWCSPH.STIFFNESS, 50000.0)
    ts.setValueFloat(sph.TimeStepWCSPH.EXPONENT, 7.0)
    counts = {sim.getFluidModel(i).getId(): sim.getFluidModel(i).numActiveParticles()
              for i in range(sim.numberOfFluidModels())}
    base.runSimulation()
    base.cleanup()
    for sub in ("vtk", "partio"):
        if (HERE / sub).exists():
            shutil.rmtree(HERE / sub)
        src = work / "out" / sub
        if src.exists():
            shutil.copytree(src, HERE / sub)
    sc["RigidBodies"][0]["geometryFile"] = "UnitBox.obj"  # (the installed copy's path is machine-specific)
    (HERE / "scene.json").write_text(json.dumps(sc, indent=1) + "\n")
    lx, ly, lz = TANK
    (HERE / "expected.json").write_text(json.dumps({
        "particles": counts, "particle_radius": RADIUS, "up": "y",
        "tank_lower": [-lx / 2, 0.0, -lz / 2], "tank_upper": [lx / 2, ly, lz / 2],
        "frames": sorted(int(p.stem.rsplit("_", 1)[1]) for p in (HERE / "vtk").glob("ParticleData_heavy_*.vtk")), "frame_interval": 1.0 / FPS, "tool": "pySPlisHSPlasH 2.19.0"}, indent=1) + "\n")
    shutil.rmtree(work)
    print(counts, sorted(p.name for p in HERE.glob("*/*")))


if __name__ == "__main__":
    main()
