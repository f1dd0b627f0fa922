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

from ..grid import Grid
from .calibration import ISO_ANISOTROPIC, ISO_FLOOR, ISO_SYMMETRIC
from .colour_field import particle_volumes, symmetric_colour_field
from .extract import METHODS, Method, SurfaceResult, default_phase_order, extract_surfaces
from .iso import default_iso
from .marching import Mesh, column_crossings, is_watertight, march, mesh_area, mesh_volume
from .methods.yu_turk2013 import default_k_s
from .params import PARAM_SPECS, ExtractParams
from .sparse import SparseField

__all__ = ["METHODS", "Method", "SurfaceResult", "ExtractParams", "PARAM_SPECS", "extract_surfaces", "default_iso",
           "default_phase_order", "default_k_s", "ISO_FLOOR", "ISO_SYMMETRIC", "ISO_ANISOTROPIC", "Grid", "Mesh",
           "SparseField", "march", "is_watertight", "mesh_area", "mesh_volume", "column_crossings",
           "particle_volumes", "symmetric_colour_field"]
