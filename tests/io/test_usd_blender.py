"""Blender opens our USD mesh sequence as animated meshes (``mpfluids extract --usd``).

Blender's Python module ``bpy`` (PyPI ``bpy``, the ``blender`` extra) pins numpy < 2 and one
Python minor version, so it usually lives in an environment of its own. The test writes the
USD file here (usd-core) and imports it in Blender in a subprocess of the Python that
:func:`mpfluids.render.cycles.bpy_python` finds (``MPFLUIDS_BPY_PYTHON``, this interpreter if
it has ``bpy``, ``~/.cache/mpfluids/bpy-venv``, which ``.ci/run`` creates).

Without any of them it is skipped, saying so. Known answers: the meshes and frames written.
"""

from __future__ import annotations

import json
import os
import subprocess

import numpy as np
import pytest

from mpfluids.io.usd import write_usd_sequence
from mpfluids.render.cycles import BPY_INSTALL, bpy_python

#: Run inside Blender's Python: import the USD file, then per mesh object and frame the
#: evaluated mesh's vertex and face counts and the mean of its world-space vertices.
PROBE = r'''
import json, sys
import bpy

path, frames = sys.argv[1], json.loads(sys.argv[2])
bpy.ops.wm.read_factory_settings(use_empty=True)
result = bpy.ops.wm.usd_import(filepath=path)
scene = bpy.context.scene
out = dict(result=sorted(result), frame_start=scene.frame_start, frame_end=scene.frame_end, objects={})
for ob in scene.objects:
    info = dict(type=ob.type, modifiers=[m.type for m in ob.modifiers], frames={})
    if ob.type == "MESH":
        for k in frames:
            scene.frame_set(k)
            ev = ob.evaluated_get(bpy.context.evaluated_depsgraph_get())
            me = ev.to_mesh()
            co = [tuple(ev.matrix_world @ v.co) for v in me.vertices]
            info["frames"][str(k)] = dict(vertices=len(me.vertices), faces=len(me.polygons),
                                          centre=[sum(c[i] for c in co) / max(len(co), 1) for i in range(3)])
            ev.to_mesh_clear()
    out["objects"][ob.name] = info
print("MPFLUIDS-PROBE " + json.dumps(out))
'''

def _tetrahedron(offset):
    v = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], float) + offset
    return v, np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]])


def _octahedron(offset):
    v = np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]], float) + offset
    f = np.array([[0, 2, 4], [2, 1, 4], [1, 3, 4], [3, 0, 4], [2, 0, 5], [1, 2, 5], [3, 1, 5], [0, 3, 5]])
    return v, f


def _sequence():
    """Frames 4, 5, 6: a tetrahedron moving along x, and a mesh moving up whose topology changes."""
    frames = []
    for k in (4, 5, 6):
        heavy = _tetrahedron([0.5 * k, 0.0, 0.0])
        light = (_octahedron if k != 5 else _tetrahedron)([0.0, 0.3 * k, 2.0 + k])
        frames.append((k, {"heavy": (*heavy, None), "light": (*light, None)}))
    return frames


@pytest.mark.slow
@pytest.mark.parametrize("up_axis", ["Z", "Y"])
def test_blender_imports_each_phase_as_one_animated_mesh(tmp_path, up_axis):
    pytest.importorskip("pxr", reason="writing the USD file needs usd-core (the 'usd' or 'test' extra)")
    python = bpy_python()
    if python is None:
        pytest.skip(f"no Python with Blender's bpy; make it with: {BPY_INSTALL} (as .ci/run does)")
    frames = _sequence()
    usd = write_usd_sequence(tmp_path / "fluid.usdc", frames, phase_names=["heavy", "light"],
                             frames_per_second=10.0, up_axis=up_axis)
    probe = tmp_path / "probe.py"
    probe.write_text(PROBE)
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME")}
    run = subprocess.run([python, str(probe), str(usd), json.dumps([k for k, _ in frames])], capture_output=True,
                         text=True, timeout=600, env=env, cwd=tmp_path)
    lines = [ln for ln in run.stdout.splitlines() if ln.startswith("MPFLUIDS-PROBE ")]
    assert run.returncode == 0 and lines, f"Blender ({python}) failed:\n{run.stdout[-3000:]}\n{run.stderr[-3000:]}"
    seen = json.loads(lines[-1].split(" ", 1)[1])
    assert seen["result"] == ["FINISHED"]
    assert (seen["frame_start"], seen["frame_end"]) == (4, 6)
    animated = {name: ob for name, ob in seen["objects"].items()
                if ob["type"] == "MESH" and "MESH_SEQUENCE_CACHE" in ob["modifiers"]}
    assert sorted(animated) == ["heavy", "light"]
    for k, phases in frames:
        for name, (v, f, _) in phases.items():
            got = animated[name]["frames"][str(k)]
            assert (got["vertices"], got["faces"]) == (len(v), len(f)), (name, k)
            centre = v.mean(axis=0)
            if up_axis == "Y":  # Blender is z-up: a y-up stage is turned by +90 degrees about x
                centre = np.array([centre[0], -centre[2], centre[1]])
            np.testing.assert_allclose(got["centre"], centre, atol=1e-5, err_msg=f"{name} at frame {k}")
