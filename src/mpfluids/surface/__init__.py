"""Per-phase surface extraction (the paper's sections 5 and 6).

Public API: :func:`extract_surfaces` (and the registry :data:`METHODS`) returning a
:class:`SurfaceResult` of one closed mesh per phase and the per-phase implicit
functions on one shared :class:`Grid`.
"""

from .extract import METHODS, SurfaceResult, default_iso, default_phase_order, extract_surfaces
from ..grid import Grid
from .marching import Mesh, is_watertight, mesh_area, mesh_volume

__all__ = ["METHODS", "SurfaceResult", "extract_surfaces", "default_iso", "default_phase_order", "Grid", "Mesh",
           "is_watertight", "mesh_area", "mesh_volume"]
