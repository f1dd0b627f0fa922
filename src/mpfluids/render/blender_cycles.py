"""Run inside Blender's Python: ray-trace a figure's panels with Cycles on the CPU, from a JSON job.

This module is executed by the Python that has Blender's ``bpy`` (usually a venv of its own,
see :func:`mpfluids.render.cycles.bpy_python`), as a script::

    <bpy python> blender_cycles.py job.json

so it imports only the standard library, ``bpy`` and ``numpy``, never ``mpfluids``. The host
side (:mod:`mpfluids.render.cycles`) writes the job; everything here is in the job's units
(metres, z up, angles in degrees, colours sRGB in [0, 1]).

Job (JSON object)::

    resolution   [width, height] [pixels]
    samples      Cycles samples per pixel (adaptive sampling may stop earlier)
    denoise      bool: OpenImageDenoise on the final image (if the build has it)
    threads      CPU threads
    camera       {position, focal, up: [x, y, z] [m], view_angle: vertical field of view [deg]}
    phases       [{name, colour: [r, g, b]}], in phase order
    transmission the liquids' Principled BSDF transmission weight, in [0, 1]
    glass        [{vertices: [[x, y, z], ...], faces: [[i, j, k], ...]}]  open surfaces [m]
    glass_thickness  wall thickness given to them [m]
    ground       z of the ground plane [m]
    size         the container's size (diagonal of its bounds) [m]: ground and light scale
    methods      {method: USD file of that method's frames (``write_usd_sequence``)}
    panels       [{method, frame, out: PNG path}]

One scene for every panel: each method's USD file imported once (each phase one mesh
object, animated by its time samples), the other methods' objects hidden from the render,
``frame_set`` per panel. Prints one ``MPFLUIDS-PANEL {json}`` line per panel rendered
(method, frame, seconds: wall-clock, cpu_seconds: of every thread) and ``MPFLUIDS-DONE
{json}`` at the end (the denoiser used, every panel).

Looks: liquids a glossy Principled BSDF (IOR 1.33) in the phase colour, partly transmissive;
the container glass with a wall thickness (a Solidify modifier, applied, sharp at its rims),
IOR 1.5, faintly blue, transparent to shadow rays (light reaches the liquid through the glass
without caustics, which path tracing resolves only with many samples); a grey ground plane
under it (albedo 0.5); a sun with a soft angle
from above the camera's left and a uniform white world; the "Standard" view transform, so
that the phase colours come out as given.
"""

from __future__ import annotations

import json
import math
import sys
import time

import bpy
import numpy as np
from mathutils import Matrix

#: Sun: angular diameter [deg] (soft shadows), strength [W/m^2]; direction it comes from in
#: camera coordinates (right, up, towards the camera) before adding world-up. World: a
#: uniform white of this strength (the shadows' light). Ground albedo (linear), the liquids'
#: roughness, the glass's colour (multiplied in at each surface a ray crosses) and roughness.
SUN_ANGLE = 12.0
SUN_STRENGTH = 2.2
SUN_FROM = (-0.5, 0.0, 0.35)
WORLD_STRENGTH = 0.3
GROUND_COLOUR = (0.5, 0.5, 0.5)
LIQUID_ROUGHNESS = 0.12
GLASS_TINT = (0.94, 0.97, 1.0)
GLASS_ROUGHNESS = 0.02


def _linear(rgb):
    """sRGB display values -> Blender's linear scene colours (the sRGB transfer function)."""
    c = np.clip(np.asarray(rgb, dtype=float), 0.0, 1.0)
    lin = np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)
    return (*[float(x) for x in lin], 1.0)


def _unit(v):
    v = np.asarray(v, dtype=float)
    return v / np.linalg.norm(v)


def _camera(scene, cam, size):
    position, focal = np.asarray(cam["position"], float), np.asarray(cam["focal"], float)
    back = _unit(position - focal)                 # Blender's camera looks down its local -z
    right = _unit(np.cross(np.asarray(cam["up"], float), back))
    up = np.cross(back, right)
    data = bpy.data.cameras.new("camera")
    data.sensor_fit = "VERTICAL"
    data.angle_y = math.radians(float(cam["view_angle"]))
    data.clip_start = 1e-3 * size
    data.clip_end = 1e3 * size
    ob = bpy.data.objects.new("camera", data)
    m = np.eye(4)
    m[:3, 0], m[:3, 1], m[:3, 2], m[:3, 3] = right, up, back, position
    ob.matrix_world = Matrix(m.tolist())   # rows (a nested list assigned directly would be columns)
    scene.collection.objects.link(ob)
    scene.camera = ob
    return right, up, back


def _node_material(name):
    mat = bpy.data.materials.new(name)
    mat.use_nodes = True
    nodes = mat.node_tree.nodes
    for n in list(nodes):
        if n.type != "OUTPUT_MATERIAL":
            nodes.remove(n)
    return mat, nodes, mat.node_tree.links, next(n for n in nodes if n.type == "OUTPUT_MATERIAL")


def _liquid(name, colour, transmission):
    mat, nodes, links, out = _node_material(f"liquid {name}")
    bsdf = nodes.new("ShaderNodeBsdfPrincipled")
    bsdf.inputs["Base Color"].default_value = _linear(colour)
    bsdf.inputs["Roughness"].default_value = LIQUID_ROUGHNESS
    bsdf.inputs["IOR"].default_value = 1.33
    bsdf.inputs["Transmission Weight"].default_value = float(transmission)
    links.new(bsdf.outputs["BSDF"], out.inputs["Surface"])
    return mat


def _glass():
    mat, nodes, links, out = _node_material("glass")
    glass = nodes.new("ShaderNodeBsdfGlass")
    glass.inputs["Color"].default_value = (*GLASS_TINT, 1.0)
    glass.inputs["Roughness"].default_value = GLASS_ROUGHNESS
    glass.inputs["IOR"].default_value = 1.5
    clear = nodes.new("ShaderNodeBsdfTransparent")
    clear.inputs["Color"].default_value = (*GLASS_TINT, 1.0)
    path = nodes.new("ShaderNodeLightPath")
    mix = nodes.new("ShaderNodeMixShader")
    links.new(path.outputs["Is Shadow Ray"], mix.inputs[0])
    links.new(glass.outputs["BSDF"], mix.inputs[1])
    links.new(clear.outputs["BSDF"], mix.inputs[2])
    links.new(mix.outputs["Shader"], out.inputs["Surface"])
    return mat


def _diffuse(name, colour, roughness=0.8):
    mat, nodes, links, out = _node_material(name)
    bsdf = nodes.new("ShaderNodeBsdfPrincipled")
    bsdf.inputs["Base Color"].default_value = (*colour, 1.0)
    bsdf.inputs["Roughness"].default_value = roughness
    links.new(bsdf.outputs["BSDF"], out.inputs["Surface"])
    return mat


def _mesh_object(scene, name, vertices, faces, material):
    v = np.asarray(vertices, dtype=np.float32).reshape(-1, 3)
    f = np.asarray(faces, dtype=np.int32).reshape(-1, 3)
    me = bpy.data.meshes.new(name)
    me.vertices.add(v.shape[0])
    me.vertices.foreach_set("co", v.ravel())
    me.loops.add(f.size)
    me.loops.foreach_set("vertex_index", f.ravel())
    me.polygons.add(f.shape[0])
    me.polygons.foreach_set("loop_start", np.arange(0, f.size, 3, dtype=np.int32))
    me.update()
    me.validate()
    me.shade_smooth()
    me.materials.append(material)
    ob = bpy.data.objects.new(name, me)
    scene.collection.objects.link(ob)
    return ob


def _thicken(ob, thickness):
    """Give a glass surface its wall: a closed shell ``thickness`` thick about it, smooth within a
    face's neighbours but sharp across edges over 30 degrees (the floor's rim, the wall's top), so
    that refraction follows the wall (shading normals averaged across the rim would tilt the
    whole wall's, and the thin shell would trap light by total internal reflection)."""
    solid = ob.modifiers.new("wall", "SOLIDIFY")
    solid.thickness = thickness
    solid.offset = 0.0
    solid.use_even_offset = True
    depsgraph = bpy.context.evaluated_depsgraph_get()
    shell = bpy.data.meshes.new_from_object(ob.evaluated_get(depsgraph))
    ob.modifiers.remove(solid)
    old, ob.data = ob.data, shell
    bpy.data.meshes.remove(old)
    shell.set_sharp_from_angle(angle=math.radians(30.0))


def _settings(scene, job):
    scene.render.engine = "CYCLES"
    cy = scene.cycles
    cy.device = "CPU"
    cy.samples = int(job["samples"])
    cy.use_adaptive_sampling = True
    cy.adaptive_threshold = 0.02
    cy.seed = 0
    # Enough bounces for camera -> glass wall (2 surfaces) -> liquid -> far wall and back.
    cy.max_bounces = 12
    cy.transmission_bounces = 12
    cy.transparent_max_bounces = 16
    cy.glossy_bounces = 4
    cy.diffuse_bounces = 2
    cy.caustics_reflective = False
    cy.caustics_refractive = False
    cy.blur_glossy = 1.0
    cy.sample_clamp_indirect = 10.0
    import _cycles  # Blender's own module: which denoisers this build has
    denoiser = "OPENIMAGEDENOISE" if job["denoise"] and getattr(_cycles, "with_openimagedenoise", False) else None
    cy.use_denoising = denoiser is not None
    if denoiser:
        cy.denoiser = denoiser
        cy.denoising_input_passes = "RGB_ALBEDO_NORMAL"
        cy.denoising_prefilter = "ACCURATE"
    scene.render.threads_mode = "FIXED"
    scene.render.threads = max(1, int(job["threads"]))
    scene.render.resolution_x, scene.render.resolution_y = (int(x) for x in job["resolution"])
    scene.render.resolution_percentage = 100
    scene.render.film_transparent = False
    scene.render.use_persistent_data = True
    scene.view_settings.view_transform = "Standard"
    scene.view_settings.look = "None"
    scene.render.image_settings.file_format = "PNG"
    scene.render.image_settings.color_mode = "RGB"
    scene.render.image_settings.color_depth = "8"
    return denoiser


def _lights(scene, right, up, back):
    world = bpy.data.worlds.new("world")
    world.use_nodes = True
    bg = world.node_tree.nodes["Background"]
    bg.inputs["Color"].default_value = (1.0, 1.0, 1.0, 1.0)
    bg.inputs["Strength"].default_value = WORLD_STRENGTH
    scene.world = world
    sun = bpy.data.lights.new("sun", "SUN")
    sun.energy = SUN_STRENGTH
    sun.angle = math.radians(SUN_ANGLE)
    ob = bpy.data.objects.new("sun", sun)
    a, b, c = SUN_FROM
    towards_sun = _unit(a * right + b * up + c * back + np.array([0.0, 0.0, 1.0]))
    # A sun shines down its local -z: local z points towards the sun.
    z = towards_sun
    x = _unit(np.cross([0.0, 1.0, 0.0] if abs(z[1]) < 0.9 else [1.0, 0.0, 0.0], z))
    m = np.eye(4)
    m[:3, 0], m[:3, 1], m[:3, 2] = x, np.cross(z, x), z
    ob.matrix_world = Matrix(m.tolist())
    scene.collection.objects.link(ob)


def _import_method(scene, path, materials):
    """Import one method's USD file; its phase mesh objects (by phase name), animated by a mesh cache."""
    before = set(bpy.data.objects)
    result = bpy.ops.wm.usd_import(filepath=path)
    if "FINISHED" not in result:
        raise RuntimeError(f"USD import of {path} failed: {result}")
    objects = {}
    for ob in set(bpy.data.objects) - before:
        if ob.type != "MESH":
            continue
        cache = [m for m in ob.modifiers if m.type == "MESH_SEQUENCE_CACHE"]
        # One time sample (a close-up) imports as a static mesh, no cache modifier: the object is
        # named after its prim, with Blender's ".001" where an earlier method's has that name
        # (prim names hold no ".": _prim_name).
        prim = cache[0].object_path if cache else ob.name.split(".", 1)[0]
        name = prim.rstrip("/").rsplit("/", 1)[-1]
        mat = materials.get(name)
        if mat is None:
            raise RuntimeError(f"{path}: mesh {prim} is not one of the phases {sorted(materials)}")
        ob.data.materials.clear()
        ob.data.materials.append(mat)
        objects[name] = ob
    return objects


def _prim_name(name):
    # As mpfluids.io.usd names the phase prims: non-identifier characters become "_".
    clean = "".join(ch if ch.isalnum() or ch == "_" else "_" for ch in str(name))
    return clean if clean and not clean[0].isdigit() else "_" + clean


def run(job: dict) -> dict:
    """Render every panel of the job; returns {"denoiser": name or None, "panels": [...]}."""
    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    size = float(job["size"])
    denoiser = _settings(scene, job)
    right, up, back = _camera(scene, job["camera"], size)
    _lights(scene, right, up, back)
    glass = _glass()
    for k, surface in enumerate(job["glass"]):
        ob = _mesh_object(scene, f"glass {k}", surface["vertices"], surface["faces"], glass)
        if job["glass_thickness"] > 0:
            _thicken(ob, float(job["glass_thickness"]))
    c = np.asarray(job["camera"]["focal"], float)
    g = 50.0 * size
    ground_z = float(job["ground"])
    _mesh_object(scene, "ground", [[c[0] - g, c[1] - g, ground_z], [c[0] + g, c[1] - g, ground_z],
                                   [c[0] + g, c[1] + g, ground_z], [c[0] - g, c[1] + g, ground_z]],
                 [[0, 1, 2], [0, 2, 3]], _diffuse("ground", GROUND_COLOUR))
    materials = {_prim_name(p["name"]): _liquid(p["name"], p["colour"], job["transmission"]) for p in job["phases"]}
    methods = {m: _import_method(scene, path, materials) for m, path in job["methods"].items()}
    done = []
    for panel in job["panels"]:
        t0, c0 = time.perf_counter(), time.process_time()
        for m, objects in methods.items():
            for ob in objects.values():
                ob.hide_render = m != panel["method"]
        scene.frame_set(int(panel["frame"]))
        scene.render.filepath = panel["out"]
        bpy.ops.render.render(write_still=True)
        info = dict(method=panel["method"], frame=int(panel["frame"]), seconds=time.perf_counter() - t0,
                    cpu_seconds=time.process_time() - c0)
        print("MPFLUIDS-PANEL " + json.dumps(info), flush=True)
        done.append(info)
    out = dict(denoiser=denoiser, panels=done)
    print("MPFLUIDS-DONE " + json.dumps(out), flush=True)
    return out


if __name__ == "__main__":
    with open(sys.argv[1]) as fh:
        run(json.load(fh))
