"""Scene files: YAML -> validated, frozen :class:`Scene`.

Validation happens in two layers, both before any simulation starts: the JSON schema in
``schemas/scene.schema.json`` (keys, types, ranges) and the checks in
:func:`check_semantics` (support radius above the diameter, fluid inside the container,
known phase names). Every failure raises :class:`SceneError` naming the file, the key
path, the value and what is allowed.
"""

from __future__ import annotations

import copy
import json
import math
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

import jsonschema
import numpy as np
import yaml

from .containers import make_container

__all__ = ["Scene", "SceneError", "load_scene", "scene_from_dict", "PhaseSpec", "EmitterSpec"]


class SceneError(ValueError):
    """A scene file that cannot be simulated; the message names file, key and allowed values."""


DEFAULT_COLOURS = [(0.2, 0.4, 1.0), (1.0, 0.8, 0.1), (0.9, 0.15, 0.1), (0.2, 0.8, 0.3), (0.7, 0.3, 0.9)]


@dataclass(frozen=True)
class PhaseSpec:
    """One fluid phase of a scene.

    Attributes
    ----------
    name : str
    rest_density : float
        rho0 [kg/m^3].
    viscosity : float
        Kinematic artificial viscosity nu [m^2/s] (Eq. 6 uses mu = rho0 nu).
    colour : tuple of 3 float
        RGB in [0, 1] (the scene file's ``color`` key).
    """

    name: str
    rest_density: float
    viscosity: float
    colour: tuple


@dataclass(frozen=True)
class EmitterSpec:
    """One particle source of a scene (see :mod:`mpfluids.sph.emitter`); units in the comments."""

    phase: int
    center: np.ndarray  # m
    normal: np.ndarray  # unit
    radius: float  # m
    speed: float  # m/s
    start: float  # s
    stop: float  # s (inf when unset)
    rate: float  # particles/s cap (inf when unset)
    max_particles: int  # total cap (large when unset)
    taper: int = 0  # the last this many particles leave through a narrowing disc (0: none)


@dataclass(frozen=True)
class Scene:
    """A validated scene. Lengths in m, densities in kg/m^3, times in s.

    ``particle_diameter`` and ``support_radius`` already include the ``scale`` factor.
    ``wall_friction`` is ``"free_slip"`` (default) or ``"no_slip"`` (physics.wall_friction);
    ``symmetry_faces`` names the box faces (``"x-"`` ... ``"z+"``) that stay free-slip
    (physics.symmetry_faces: a slab standing for a 2D flow).
    ``pressure_solver`` is ``"wcsph"`` (default, the paper's) or ``"dfsph"``
    (physics.pressure_solver); ``density_tolerance`` and ``divergence_tolerance`` are the
    DFSPH targets, read from physics.max_density_error (the largest compression
    max(rho/rho0 - 1), default 0.01) and physics.max_divergence_error (the mean compression
    rate times dt, default 0.001). They are not physics.limits.max_density_error, the abort
    bound on |rho/rho0 - 1| (``limits["max_density_error"]``).
    """

    name: str
    source_text: str
    particle_diameter: float
    support_radius: float
    scale: float
    seed: int
    jitter: float
    container: object
    phases: tuple
    fluid: tuple  # validated mappings, phase names resolved to indices under "phase_index"
    emitters: tuple
    gravity: np.ndarray
    speed_of_sound: float
    interfacial_tension: float
    wall_friction: str
    symmetry_faces: tuple
    cfl: float
    density_model: str
    gamma: float
    max_time_step: float
    end_time: float
    frame_interval: float
    limits: dict
    raw: dict = field(repr=False)
    pressure_solver: str = "wcsph"
    density_tolerance: float = 0.01
    divergence_tolerance: float = 0.001

    @property
    def n_phases(self) -> int:
        """Number of phases."""
        return len(self.phases)

    @property
    def rest_densities(self) -> np.ndarray:
        """rho0 of each phase, float64 (n_phases,) [kg/m^3]."""
        return np.array([p.rest_density for p in self.phases])


def _path_str(path) -> str:
    parts = []
    for p in path:
        parts.append(f"[{p}]" if isinstance(p, int) else (("." if parts else "") + str(p)))
    return "".join(parts) or "<root>"


_SCHEMA = json.loads(resources.files("mpfluids").joinpath("schemas/scene.schema.json").read_text())


def _schema_error_message(err: jsonschema.ValidationError, source: str, schema: dict) -> str:
    path = list(err.absolute_path)
    # A container or block failing oneOf: validate it against the branch its shape names,
    # so the message points at the wrong key rather than at "not valid under any".
    if err.validator == "oneOf" and isinstance(err.instance, dict):
        shape = err.instance.get("shape")
        if isinstance(shape, str) and shape in ("box", "cylinder", "goblet"):
            branch = {"$defs": schema["$defs"], "$ref": f"#/$defs/{shape}"}
            sub = next(iter(sorted(jsonschema.Draft202012Validator(branch).iter_errors(err.instance),
                                   key=lambda e: len(list(e.absolute_path)))), None)
            if sub is not None:
                return f"{source}: {_path_str(path + list(sub.absolute_path))}: {_detail(sub)}"
        allowed = [k for k in ("box", "cylinder", "goblet") if k in str(err.schema)]
        return f"{source}: {_path_str(path)}.shape: {shape!r} is not allowed here; allowed: {', '.join(allowed)}"
    return f"{source}: {_path_str(path)}: {_detail(err)}"


def _detail(err: jsonschema.ValidationError) -> str:
    if err.validator == "additionalProperties":
        allowed = sorted(err.schema.get("properties", {}))
        return f"{err.message}; allowed keys: {', '.join(allowed)}"
    return err.message


def load_scene(path, *, overrides: dict | None = None) -> Scene:
    """Load and validate a scene file.

    Parameters
    ----------
    path : str or Path
        YAML scene file.
    overrides : dict, optional
        Top-level keys replacing the file's (for example ``{"scale": 0.1}`` or
        ``{"time": {...}}``); validated like the file itself.

    Returns
    -------
    Scene

    Raises
    ------
    SceneError
        Naming the file, the key and the allowed values or range.
    """
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise SceneError(f"{path}: cannot read scene file ({exc.strerror})") from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise SceneError(f"{path}: not valid YAML: {exc}") from None
    if not isinstance(data, dict):
        raise SceneError(f"{path}: a scene file must be a mapping of keys, got {type(data).__name__}")
    if overrides:
        data = {**data, **copy.deepcopy(overrides)}
    return scene_from_dict(data, source=str(path), source_text=text)


def scene_from_dict(data: dict, *, source: str = "<scene>", source_text: str | None = None) -> Scene:
    """Validate a scene mapping (as read from YAML) and build the :class:`Scene`.

    Parameters
    ----------
    data : dict
        The scene's keys (see ``schemas/scene.schema.json``).
    source : str, optional, keyword-only
        Name used in error messages (a file name).
    source_text : str, optional, keyword-only
        The text the mapping came from (stored with the frames); default its YAML dump.

    Returns
    -------
    Scene
    """
    if not isinstance(data, dict):
        raise SceneError(f"{source}: a scene must be a mapping of keys, got {type(data).__name__}")
    data = _plain(data)
    bad = _first_non_finite(data)
    if bad is not None:
        raise SceneError(f"{source}: {_path_str(bad[0])}: {bad[1]!r} is not a finite number")
    validator = jsonschema.Draft202012Validator(_SCHEMA)
    errors = sorted(validator.iter_errors(data), key=lambda e: (len(list(e.absolute_path)), str(list(e.absolute_path))))
    if errors:
        raise SceneError(_schema_error_message(errors[0], source, validator.schema))
    if source_text is None:
        source_text = yaml.safe_dump(data, sort_keys=False)
    return _build(data, source, source_text)


def _plain(obj):
    """numpy scalars and arrays -> Python numbers and lists, so schema and YAML see plain data."""
    if isinstance(obj, dict):
        return {k: _plain(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_plain(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _plain(obj.tolist())
    if isinstance(obj, np.generic):
        return obj.item()
    return obj


def _first_non_finite(obj, path=()):
    """(key path, value) of the first NaN or infinity, or None (JSON schema ranges let NaN pass)."""
    if isinstance(obj, float) and not math.isfinite(obj):
        return list(path), obj
    if isinstance(obj, dict):
        items = obj.items()
    elif isinstance(obj, list):
        items = enumerate(obj)
    else:
        return None
    for k, v in items:
        hit = _first_non_finite(v, path + (k,))
        if hit is not None:
            return hit
    return None


# Bytes per fluid particle of the solver's state (measured, rounded up), per boundary
# particle, per cell of the neighbour grid.
_BYTES_PER_PARTICLE, _BYTES_PER_BOUNDARY, _BYTES_PER_CELL = 600, 64, 8
# Extra bytes per fluid particle of the dfsph solver (alpha, two warm starts, two Jacobi
# buffers, the velocity/displacement buffer, residual, zero pressure, activity flag).
_BYTES_PER_PARTICLE_DFSPH = 96


def estimate_memory(scene: "Scene") -> dict:
    """Particle counts and bytes a simulation of ``scene`` would allocate, without allocating.

    Parameters
    ----------
    scene : Scene

    Returns
    -------
    dict
        ``fluid_particles``, ``boundary_particles``, ``cells`` (float counts) and ``bytes``.
    """
    # Extreme sizes give inf (or NaN), which the caller refuses: no numpy warnings on the way.
    with np.errstate(over="ignore", divide="ignore", invalid="ignore"):
        d, h = scene.particle_diameter, scene.support_radius
        n_fluid = 0.0
        for b in scene.fluid:
            if b["shape"] == "box":
                n_fluid += float(np.prod(np.floor((np.asarray(b["max"]) - np.asarray(b["min"])) / d + 1e-6)))
            else:
                rd = b["radius"] / d  # products, not powers: an overflow gives inf (refused by the caller), not an error
                n_fluid += math.pi * rd * rd * float(np.floor(b["height"] / d + 1e-6))  # (math.floor(inf) raises)
        for e in scene.emitters:
            rd = e.radius / d
            sites = max(math.pi * rd * rd, 1.0)
            layers = max(min(e.stop, scene.end_time) - e.start, 0.0) * e.speed / d + 1
            n_fluid += min(e.max_particles, sites * layers)
        lo, hi = scene.container.bounds()
        ext = hi - lo + 2 * d
        area = 2 * (ext[0] * ext[1] + ext[1] * ext[2] + ext[0] * ext[2])
        n_boundary = area / (d * d)
        n_cells = float(np.prod(np.ceil(ext / (0.5 * h)) + 8))
        per_particle = _BYTES_PER_PARTICLE + (_BYTES_PER_PARTICLE_DFSPH if scene.pressure_solver == "dfsph" else 0)
        total = n_fluid * per_particle + n_boundary * _BYTES_PER_BOUNDARY + n_cells * _BYTES_PER_CELL
    return {"fluid_particles": n_fluid, "boundary_particles": n_boundary, "cells": n_cells, "bytes": total}


def _require(cond: bool, source: str, key: str, msg: str):
    if not cond:
        raise SceneError(f"{source}: {key}: {msg}")


def _build(data: dict, source: str, source_text: str) -> Scene:
    scale = float(data.get("scale", 1.0))
    factor = scale ** (-1.0 / 3.0)  # fewer particles -> larger spacing
    d0 = float(data["particle_diameter"])
    h0 = float(data.get("support_radius", 2.0 * d0))
    _require(h0 > d0, source, "support_radius",
             f"{h0} must be greater than particle_diameter {d0} (the default is 2 * particle_diameter)")
    d, h = d0 * factor, h0 * factor

    names = [p["name"] for p in data["phases"]]
    for k, name in enumerate(names):
        _require(names.index(name) == k, source, f"phases[{k}].name", f"{name!r} is used twice; phase names must be unique")
    phases = tuple(
        PhaseSpec(p["name"], float(p["rest_density"]), float(p.get("viscosity", 0.01)),
                  tuple(float(c) for c in p.get("color", DEFAULT_COLOURS[k % len(DEFAULT_COLOURS)])))
        for k, p in enumerate(data["phases"]))

    def phase_index(name, key):
        _require(name in names, source, key, f"unknown phase {name!r}; the phases are {', '.join(map(repr, names))}")
        return names.index(name)

    try:
        container = make_container(data["container"])
    except ValueError as exc:
        raise SceneError(f"{source}: container: {exc}") from None
    _check_container(data["container"], source)

    fluid = []
    for k, block in enumerate(data.get("fluid", []) or []):
        key = f"fluid[{k}]"
        _require("phase" in block, source, f"{key}.phase", "every fluid block needs a phase name")
        b = dict(block)
        b["phase_index"] = phase_index(block["phase"], f"{key}.phase")
        if b["shape"] == "box":
            lo, hi = np.asarray(b["min"], float), np.asarray(b["max"], float)
            _require(bool(np.all(hi - lo >= d * (1 - 1e-9))), source, key,
                     f"min {list(lo)} and max {list(hi)} must be at least one particle diameter ({d:g} m) apart on every axis")
            corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
        else:
            c, r, z0, H = np.asarray(b["center"], float), float(b["radius"]), float(b["bottom"]), float(b["height"])
            ang = np.linspace(0, 2 * np.pi, 16, endpoint=False)
            ring = np.column_stack([c[0] + r * np.cos(ang), c[1] + r * np.sin(ang)])
            corners = np.vstack([np.column_stack([ring, np.full(16, z)]) for z in (z0, z0 + H)])
        # Lattice sites sit d/2 inside a block's faces, so test them, not the corners themselves.
        centre = corners.mean(axis=0)
        inner = corners + (centre - corners) * np.minimum(1.0, 0.5 * d / np.maximum(np.linalg.norm(centre - corners, axis=1, keepdims=True), 1e-12))
        inside = container.contains(inner, tol=1e-6 * d)
        if not np.all(inside):
            raise SceneError(f"{source}: {key}: reaches outside the container ({data['container']['shape']}); "
                             f"e.g. point {np.round(inner[~inside][0], 4).tolist()} is outside")
        fluid.append(b)

    emitters = []
    for k, e in enumerate(data.get("emitters", []) or []):
        key = f"emitters[{k}]"
        n = np.asarray(e["normal"], float)
        _require(np.linalg.norm(n) > 0, source, f"{key}.normal", "must be a non-zero vector")
        stop = float(e.get("stop", math.inf))
        _require(stop > float(e["start"]), source, f"{key}.stop", f"{stop} must be after start {e['start']}")
        _require(float(e["radius"]) >= d, source, f"{key}.radius",
                 f"{e['radius']} must be at least one particle diameter ({d:g} m)")
        max_p = e.get("max_particles")
        emitters.append(EmitterSpec(
            phase=phase_index(e["phase"], f"{key}.phase"), center=np.asarray(e["center"], float),
            normal=n / np.linalg.norm(n), radius=float(e["radius"]), speed=float(e["speed"]),
            start=float(e["start"]), stop=stop, rate=float(e.get("rate", math.inf)) * scale,
            max_particles=max(int(round(max_p * scale)), 1) if max_p is not None else 2**62,
            taper=int(round(int(e.get("taper", 0)) * scale))))
        _require(math.isfinite(stop) or max_p is not None, source, key, "needs a stop time or max_particles")
        _require(int(e.get("taper", 0)) == 0 or (max_p is not None and int(e["taper"]) <= max_p), source,
                 f"{key}.taper", "needs max_particles and must not exceed it")

    _require(bool(fluid) or bool(emitters), source, "fluid", "the scene has no fluid blocks and no emitters")
    phys, time = data["physics"], data["time"]
    symmetry = tuple(phys.get("symmetry_faces", ()))
    _require(not symmetry or data["container"]["shape"] == "box", source, "physics.symmetry_faces",
             f"only a box container has faces; this container is a {data['container']['shape']}")
    solver = str(phys.get("pressure_solver", "wcsph"))
    for key in ("max_density_error", "max_divergence_error"):
        _require(solver == "dfsph" or key not in phys, source, f"physics.{key}",
                 "is a target of the dfsph solver (physics.pressure_solver: dfsph); the wcsph solver has none "
                 "(its abort bound is physics.limits.max_density_error)")
    _require(solver == "wcsph" or phys.get("density_model", "modified") == "modified", source,
             "physics.density_model", "the dfsph solver needs the modified density (its constraint is on the number "
             "density; the standard density is off by up to the density ratio at an interface)")
    budget_gib = float(data.get("memory_budget_gib", 16.0))
    _require(float(time["frame_interval"]) <= float(time["end"]), source, "time.frame_interval",
             f"{time['frame_interval']} must not exceed time.end {time['end']}")
    scene = Scene(
        name=str(data.get("name", Path(source).stem)), source_text=source_text,
        particle_diameter=d, support_radius=h, scale=scale, seed=int(data.get("seed", 0)),
        jitter=float(data.get("jitter", 0.0)), container=container, phases=phases, fluid=tuple(fluid),
        emitters=tuple(emitters), gravity=np.asarray(phys.get("gravity", [0.0, 0.0, -9.81]), float),
        speed_of_sound=float(phys["speed_of_sound"]), interfacial_tension=float(phys.get("interfacial_tension", 0.0)),
        wall_friction=str(phys.get("wall_friction", "free_slip")), symmetry_faces=symmetry,
        cfl=float(phys.get("cfl", 0.4)), density_model=str(phys.get("density_model", "modified")),
        gamma=float(phys.get("gamma", 7.0)), max_time_step=float(phys.get("max_time_step", math.inf)),
        end_time=float(time["end"]), frame_interval=float(time["frame_interval"]),
        limits=_limits(phys.get("limits", {}), d, float(phys["speed_of_sound"]), float(phys.get("cfl", 0.4))), raw=data,
        pressure_solver=solver, density_tolerance=float(phys.get("max_density_error", 0.01)),
        divergence_tolerance=float(phys.get("max_divergence_error", 0.001)))
    need = estimate_memory(scene)
    if not need["bytes"] <= budget_gib * 2**30:  # NaN (inf / inf at extreme sizes) refused too
        raise SceneError(
            f"{source}: particle_diameter: {d:g} m (after scale {scale:g}) would need about {need['bytes'] / 2**30:.3g} GiB "
            f"({need['fluid_particles']:.3g} fluid and {need['boundary_particles']:.3g} boundary particles, "
            f"{need['cells']:.3g} grid cells), over memory_budget_gib = {budget_gib:g}; use a larger diameter or a "
            "smaller scale, or raise memory_budget_gib")
    return scene


def _limits(spec: dict, d: float, c: float, cfl: float) -> dict:
    """Instability bounds; defaults far outside any healthy weakly compressible run."""
    return {
        "max_density_error": float(spec.get("max_density_error", 1.0)),
        "max_speed": float(spec.get("max_speed", 3.0 * c)),
        "min_time_step": float(spec.get("min_time_step", 1e-4 * cfl * d / c)),
    }


def _check_container(spec: dict, source: str):
    shape = spec["shape"]
    if shape == "box":
        lo, hi = np.asarray(spec["min"], float), np.asarray(spec["max"], float)
        _require(bool(np.all(hi > lo)), source, "container.max", f"{list(hi)} must exceed container.min {list(lo)} on every axis")
    elif shape == "goblet":
        prof = np.asarray(spec["profile"], float)
        _require(bool(np.all(prof[:, 0] >= 0)), source, "container.profile", "radii must be non-negative")
        _require(prof[0, 0] == 0, source, "container.profile[0]", f"must start on the axis (radius 0), got radius {prof[0, 0]}")
        _require(bool(np.all(np.diff(prof[:, 1]) >= 0)), source, "container.profile", "heights must be non-decreasing from bottom to rim")
        _require(prof[-1, 1] > prof[0, 1], source, "container.profile", "the rim must be above the bottom")
