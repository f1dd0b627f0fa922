"""The result of one extraction: meshes and per-phase implicit functions on one grid (or,
for particles extracted in independent groups, one result per group in ``parts``)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..grid import Grid

__all__ = ["SurfaceResult"]


@dataclass
class SurfaceResult:
    """Meshes and fields of one extraction.

    Attributes
    ----------
    method : str
    grid : Grid or None
        The shared sampling grid; None where the particles were extracted in groups
        (``parts``).
    fields : list of SparseField, one per phase (empty with ``parts``)
        Per-phase implicit function on ``grid`` (:class:`~mpfluids.surface.sparse.SparseField`:
        blocks of 4^3 samples, stored where the function is exact, constant elsewhere),
        positive inside the phase, zero on its surface (``field - iso`` for the per-phase
        methods, the intersected signed field minus eps for ``multiphase``). A phase without
        particles is all negative.
        With ``narrow_band`` (the default) the values are exact only in the blocks that
        can hold a surface (and where no kernel reaches); elsewhere they are fill values
        of the right sign, so every sample is on the correct side and every surface
        crossing, hence every mesh, is that of the exact field.
    inside : ndarray, shape (n_phases, nx, ny, nz), float32
        ``fields`` as one dense array (built on first access, then kept).
    meshes : list of Mesh, one per phase (empty if ``compute_meshes=False``)
    params : dict
        Every parameter value used, defaults resolved.
    timings : dict
        Wall-clock seconds per stage: "volumes" (particle volumes, Eq. 9), "kernels"
        (volumes plus the kernel setup of the method), "fields" (splatting, the
        binary-tree combination), "marching", "total".
    stats : dict
        Per field, the narrow band's block fractions (see
        :func:`mpfluids.surface.narrowband.splat_narrow`); empty with ``narrow_band=False``.
        With ``parts``: ``{"groups": [each part's stats]}``.
    parts : list of SurfaceResult
        Empty, unless one grid over all particles would not fit the memory budget and they
        fell into groups with empty slabs between them that no kernel crosses
        (:mod:`mpfluids.surface.groups`): then one result per group, each with its own grid
        and fields (disjoint boxes), and ``meshes`` holds each phase's meshes of all parts
        one after the other (vertices and faces in the order of ``parts``).
    """

    method: str
    grid: Grid
    fields: list
    meshes: list
    params: dict
    timings: dict = field(default_factory=dict)
    stats: dict = field(default_factory=dict)
    parts: list = field(default_factory=list)
    _inside: np.ndarray | None = field(default=None, repr=False, compare=False)

    @property
    def inside(self) -> np.ndarray:
        if self.parts:
            raise ValueError(f"this extraction ran in {len(self.parts)} independent groups, each on a grid of its "
                             "own (one grid over all particles would not fit the memory budget): read each "
                             "group's grid and fields in .parts")
        if self._inside is None:
            inside = np.empty((len(self.fields),) + self.grid.shape, dtype=np.float32)
            for k, f in enumerate(self.fields):
                f.dense(out=inside[k])
            self._inside = inside
        return self._inside

    @property
    def n_phases(self) -> int:
        return self.parts[0].n_phases if self.parts else len(self.fields)

    def triangle_counts(self) -> list:
        return [m.n_triangles for m in self.meshes]
