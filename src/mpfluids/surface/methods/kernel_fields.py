"""The extraction the three kernel methods share: kernels, one field per phase, marching cubes.

``symmetric``, ``anisotropic`` and ``multiphase`` differ only in each particle's kernel
and in how the phases' fields are formed from the kernels; :func:`extract_with` runs the
rest the same way for all three: the particles' volumes (Eq. 9), the kernels, one grid
covering every kernel's support, the fields on it, and one closed mesh per phase.
"""

from __future__ import annotations

import time

from ..colour_field import covering_grid, particle_volumes
from ..marching import march
from ..result import SurfaceResult

__all__ = ["extract_with"]


def extract_with(method: str, kernels, fields, positions, phase, rest_density, p: dict, *,
                 compute_meshes: bool = True) -> SurfaceResult:
    """One method's extraction from its kernel and field steps.

    Parameters
    ----------
    method : str
        The method's name (recorded in the result).
    kernels : callable (positions, phase, p) -> (centres, metric, det, extent)
        Kernel data of every particle (:mod:`mpfluids.surface.splat`'s terms).
    fields : callable (grid, phase, kernels, volumes, n_phases, p, stats) -> list of SparseField
        One implicit function per phase, positive inside.
    positions : ndarray float64, shape (n, 3) [m]; phase : ndarray int64, shape (n,)
        Checked particles (:func:`~mpfluids.surface.colour_field.check_particles`).
    rest_density : ndarray float64, shape (n_phases,) [kg/m^3]
        Counts the phases.
    p : dict
        Resolved parameters (``SurfaceResult.params``); uses ``support_radius``,
        ``cell_size`` and what the two steps use.
    compute_meshes : bool
        March the fields (default); False returns the fields only.
    """
    t0 = time.perf_counter()
    timings, stats = {}, {}
    t = time.perf_counter()
    volumes = particle_volumes(positions, p["support_radius"])
    timings["volumes"] = time.perf_counter() - t
    t = time.perf_counter()
    kernel_data = kernels(positions, phase, p)
    timings["kernels"] = time.perf_counter() - t
    t = time.perf_counter()
    grid = covering_grid(positions, kernel_data[0], kernel_data[3], p["cell_size"])
    phase_fields = fields(grid, phase, kernel_data, volumes, len(rest_density), p, stats)
    timings["fields"] = time.perf_counter() - t
    t = time.perf_counter()
    meshes = [march(f) for f in phase_fields] if compute_meshes else []
    timings["marching"] = time.perf_counter() - t
    timings["total"] = time.perf_counter() - t0
    return SurfaceResult(method=method, grid=grid, fields=phase_fields, meshes=meshes, params=p, timings=timings,
                         stats=stats)
