"""Per-phase surface extraction (the paper's sections 5 and 6).

Public API: :func:`extract_surfaces` (its parameters :class:`ExtractParams`, the registry
:data:`METHODS`) returning a :class:`SurfaceResult` of one closed mesh per phase and the
per-phase implicit functions on one shared :class:`Grid`; and the pieces the measures use
(:func:`march`, :func:`particle_volumes`, :func:`symmetric_colour_field`,
:func:`column_crossings`, :func:`default_iso`, the mesh measures).

Modules, in the order they build on each other: ``params`` (ExtractParams), ``sparse``
(block-sparse fields), ``splat`` (the one splatting kernel), ``narrowband``,
``colour_field`` (particle volumes, per-phase fields), ``marching``, ``methods/`` (one
module per paper), ``calibration`` and ``iso`` (default iso values), ``extract`` (the
registry and the orchestration).
"""

from __future__ import annotations

import importlib

#: Public name -> the module that defines it. Imported on first use (PEP 562), so that
#: ``mpfluids.surface.params`` (the parameters and the method names, standard library only)
#: is read without the numerics: the CLI builds its parser from it in milliseconds, where
#: importing the kernels (numpy, numba) costs about 0.4 s.
_WHERE = {
    "Grid": "..grid", "ISO_ANISOTROPIC": ".calibration", "ISO_FLOOR": ".calibration", "ISO_SYMMETRIC": ".calibration",
    "particle_volumes": ".colour_field", "symmetric_colour_field": ".colour_field", "EXTRACTORS": ".extract",
    "SurfaceResult": ".extract", "default_phase_order": ".extract", "extract_surfaces": ".extract",
    "default_iso": ".iso", "Mesh": ".marching", "column_crossings": ".marching", "is_watertight": ".marching",
    "march": ".marching", "mesh_area": ".marching", "mesh_volume": ".marching", "default_k_s": ".methods.yu_turk2013",
    "METHODS": ".params", "Method": ".params", "PARAM_SPECS": ".params", "ExtractParams": ".params",
    "SparseField": ".sparse",
}

__all__ = ["METHODS", "Method", "SurfaceResult", "ExtractParams", "PARAM_SPECS", "extract_surfaces", "default_iso",
           "default_phase_order", "default_k_s", "ISO_FLOOR", "ISO_SYMMETRIC", "ISO_ANISOTROPIC", "Grid", "Mesh",
           "SparseField", "march", "is_watertight", "mesh_area", "mesh_volume", "column_crossings",
           "particle_volumes", "symmetric_colour_field", "EXTRACTORS"]


def __getattr__(name: str):
    if name not in _WHERE:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(_WHERE[name], __name__), name)
    globals()[name] = value  # once: later lookups find it as a plain module attribute
    return value


def __dir__():
    return sorted(set(globals()) | set(_WHERE))
