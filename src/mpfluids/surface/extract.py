"""Per-phase surface extraction: the public entry point and the method registry.

``extract_surfaces`` builds one shared :class:`~mpfluids.grid.Grid` over the
fluid's bounding box plus the largest kernel support, computes one implicit function per
phase on it (positive inside), and marches each into a closed mesh. The methods differ
only in the kernels and the field they splat:

- ``"symmetric"``: Mueller et al. 2003 colour field (Eq. 22), one field per phase from
  that phase's particles only, surface at ``iso``.
- ``"anisotropic"``: Yu & Turk 2013 kernels per phase (Eqs. 24 to 32), every neighbour
  sum over the phase's own particles, surface at ``iso``.
- ``"multiphase"``: the paper's method; the same kernels with neighbours of all phases
  (Eqs. 33 to 36) and the binary-tree signed colour field (section 6.2), surfaces at
  +eps / -eps.
"""

from __future__ import annotations

import functools
import math
import time
import warnings
from dataclasses import dataclass, field

import numpy as np

from . import calibration
from .anisotropic import anisotropic_kernels, default_k_s
from .binary_tree import binary_tree_fields
from .colour_field import isotropic_kernels, particle_volumes, splat_band, splat_sparse
from ..grid import Grid
from .marching import Mesh, march
from .narrowband import DEFAULT_BLOCK
from .sparse import SparseField

__all__ = ["SurfaceResult", "METHODS", "extract_surfaces", "default_iso", "default_phase_order"]


@dataclass
class SurfaceResult:
    """Meshes and fields of one extraction.

    Attributes
    ----------
    method : str
    grid : Grid
        The shared sampling grid.
    fields : list of SparseField, one per phase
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
    """

    method: str
    grid: Grid
    fields: list
    meshes: list
    params: dict
    timings: dict = field(default_factory=dict)
    stats: dict = field(default_factory=dict)
    _inside: np.ndarray | None = field(default=None, repr=False, compare=False)

    @property
    def inside(self) -> np.ndarray:
        if self._inside is None:
            inside = np.empty((len(self.fields),) + self.grid.shape, dtype=np.float32)
            for k, f in enumerate(self.fields):
                f.dense(out=inside[k])
            self._inside = inside
        return self._inside

    @property
    def n_phases(self) -> int:
        return len(self.fields)

    def triangle_counts(self) -> list:
        return [m.n_triangles for m in self.meshes]


def default_phase_order(rest_density) -> list:
    """Binary-tree order: phases by ascending rest density, ties by index (lightest split off first)."""
    rest_density = np.asarray(rest_density, dtype=np.float64)
    return [int(k) for k in np.lexsort((np.arange(rest_density.shape[0]), rest_density))]


@functools.lru_cache(maxsize=32)
def _calibrated_iso(method: str, ratio: float, cell_fraction: float, aniso: tuple) -> float:
    return calibration.calibrate_iso(method, support_ratio=ratio, cell_fraction=cell_fraction, **dict(aniso))


def default_iso(method: str, *, particle_diameter: float, support_radius: float, cell_size: float | None = None,
                **aniso) -> float:
    """The calibrated iso value of a per-phase method (see :mod:`mpfluids.surface.calibration`).

    The stored constants hold for h = 2d, cell size d/4 and the default anisotropy
    parameters; for any other combination the calibration is rerun (a few seconds, cached).
    """
    ratio = float(support_radius) / float(particle_diameter)
    cell_fraction = (0.25 if cell_size is None else float(cell_size) / float(particle_diameter))
    defaults = dict(lambda_=0.9, k_r=4.0, k_n=0.5, n_eps=25)
    k_s = aniso.get("k_s")
    aniso = {k: v for k, v in aniso.items() if k in defaults}
    if k_s is not None:
        # The calibration lattice has d = 1: pass k_s in units of 1/d^2.
        aniso["k_s"] = float(k_s) * float(particle_diameter) ** 2
    reference = math.isclose(ratio, 2.0, rel_tol=1e-9) and math.isclose(cell_fraction, 0.25, rel_tol=1e-9)
    if method == "symmetric" and reference:
        return calibration.ISO_SYMMETRIC
    if method == "anisotropic" and reference and k_s is None and all(
            aniso.get(k, v) == v for k, v in defaults.items()):
        return calibration.ISO_ANISOTROPIC
    if method not in ("symmetric", "anisotropic"):
        raise ValueError(f"only the per-phase methods have an iso value, got method={method!r}")
    key = tuple(sorted({**defaults, **aniso}.items())) if method == "anisotropic" else ()
    # (k_s is None in the key's absence: the calibration then uses its own default_k_s.)
    return _calibrated_iso(method, ratio, cell_fraction, key)


def _grid_for(positions, centres, extent, cell_size) -> Grid:
    lower = np.minimum(positions.min(axis=0), centres.min(axis=0))
    upper = np.maximum(positions.max(axis=0), centres.max(axis=0))
    # One (the largest, possibly stretched) kernel support of margin plus one cell.
    return Grid.covering(lower, upper, cell_size, float(extent.max()) + cell_size)


def band_levels(iso: float) -> dict:
    """Narrow-band settings of a per-phase field (about 1 inside, >= 0) with surface at ``iso``.

    Blocks whose corners all reach iso + 0.65 (1 - iso) are filled with 1 (inside).
    """
    return dict(hi_level=float(iso), hi_thr=float(iso) + 0.65 * (1.0 - float(iso)), hi_fill=1.0)


def _per_phase(positions, phase, volumes, kernels, n_phases, p, stats):
    centres, metric, det, extent = kernels
    grid = _grid_for(positions, centres, extent, p["cell_size"])
    fields = []
    for k in range(n_phases):
        sel = phase == k
        if p["narrow_band"]:
            st = {}
            fields.append(splat_band(grid, centres[sel], metric[sel], det[sel], extent[sel], volumes[sel],
                                     offset=np.float32(p["iso"]), stats=st, sparse=True, **band_levels(p["iso"])))
            stats[f"phase_{k}"] = st
        else:
            fields.append(splat_sparse(grid, centres[sel], metric[sel], det[sel], extent[sel], volumes[sel],
                                       offset=np.float32(p["iso"])))
    return grid, fields


def _symmetric(positions, phase, volumes, n_phases, p, stats):
    """Mueller 2003 colour field per phase (Eq. 22)."""
    kernels = isotropic_kernels(positions, p["support_radius"])
    return kernels, lambda: _per_phase(positions, phase, volumes, kernels, n_phases, p, stats)


def _aniso_kernels(positions, phase, p, neighbours):
    ak = anisotropic_kernels(positions, phase, support_radius=p["support_radius"], neighbours=neighbours,
                             lambda_=p["lambda_"], k_r=p["k_r"], k_s=p["k_s"], k_n=p["k_n"], n_eps=p["n_eps"])
    return ak.centres, ak.metric, ak.det, ak.extent


def _anisotropic(positions, phase, volumes, n_phases, p, stats):
    """Yu & Turk 2013 kernels per phase (Eqs. 24 to 32)."""
    kernels = _aniso_kernels(positions, phase, p, "same_phase")
    return kernels, lambda: _per_phase(positions, phase, volumes, kernels, n_phases, p, stats)


def _multiphase(positions, phase, volumes, n_phases, p, stats):
    """All-phase kernels (Eqs. 33 to 36) and the binary-tree signed colour field (section 6.2, Eq. 37)."""
    kernels = _aniso_kernels(positions, phase, p, "all_phases")

    def fields():
        centres, metric, det, extent = kernels
        grid = _grid_for(positions, centres, extent, p["cell_size"])
        f = binary_tree_fields(grid, phase, centres, metric, det, extent, volumes, order=p["phase_order"],
                               eps=p["eps"], narrow_band=p["narrow_band"], stats=stats, sparse=True)
        B = next(iter(f.values())).block if f else DEFAULT_BLOCK
        return grid, [f.pop(k) if k in f else SparseField.constant(grid, B, -1.0) for k in range(n_phases)]

    return kernels, fields


METHODS = {"symmetric": _symmetric, "anisotropic": _anisotropic, "multiphase": _multiphase}


def _check_grid_budget(x, n_phases, cell_size, support_radius, k_n, budget_gib):
    """Estimate the grid over the particles' box plus the widest kernel margin, refuse if too big."""
    if not budget_gib > 0:
        raise ValueError(f"memory_budget_gib must be positive, got {budget_gib!r}")
    # The widest support any method uses: stretched anisotropic kernels reach about k_r / k_n
    # times less far than 2 h; two supports is a safe upper bound for the margin.
    margin = 2.0 * support_radius
    extent = x.max(axis=0) - x.min(axis=0) + 2 * margin
    samples = float(np.prod(np.floor(extent / cell_size) + 2))
    need = samples * 4 * (n_phases + 3)  # float32 field per phase plus working arrays
    if need > budget_gib * 2**30:
        raise ValueError(
            f"cell_size {cell_size:g} m over a {extent[0]:.3g} x {extent[1]:.3g} x {extent[2]:.3g} m box would need a grid "
            f"of {samples:.3g} samples, about {need / 2**30:.3g} GiB, over memory_budget_gib = {budget_gib:g}; "
            "use a larger cell_size or raise the budget")


def extract_surfaces(positions, phase, rest_density, *, method: str, particle_diameter: float,
                     support_radius: float, cell_size: float | None = None, iso: float | None = None,
                     lambda_: float = 0.9, k_r: float = 4.0, k_s: float | None = None, k_n: float = 0.5,
                     n_eps: int = 25, eps: float = 0.01, phase_order=None,
                     compute_meshes: bool = True, narrow_band: bool = True,
                     memory_budget_gib: float = 8.0) -> SurfaceResult:
    """Extract one closed surface per phase from multiphase particles.

    Parameters
    ----------
    positions : array_like, shape (n, 3)
        Particle positions [m].
    phase : array_like of int, shape (n,)
        Phase of each particle, in ``0 .. len(rest_density) - 1``.
    rest_density : array_like, shape (n_phases,)
        Rest density of each phase [kg/m^3]; sets the number of phases and the default
        binary-tree order.
    method : {"symmetric", "anisotropic", "multiphase"}
        See the module docstring.
    particle_diameter : float
        Particle spacing d [m], positive.
    support_radius : float
        Kernel support radius h [m], positive (the paper: h = 2d).
    cell_size : float, optional
        Marching-cubes cell size [m]; default d/4 (half the particle radius).
    iso : float, optional
        Iso value of the per-phase colour fields [dimensionless; the field is about 1
        inside the fluid]; default the calibrated value of the method
        (:data:`~mpfluids.surface.calibration.ISO_SYMMETRIC`,
        :data:`~mpfluids.surface.calibration.ISO_ANISOTROPIC`). Not used by ``multiphase``.
    lambda_ : float in [0, 1]
        Kernel-centre smoothing weight of Eq. 24 [dimensionless], default 0.9.
    k_r : float >= 1
        Largest ratio of kernel axes sigma_1/sigma_k, Eq. 31 [dimensionless], default 4.
    k_s : float, optional
        Covariance scale of Eq. 31 [1/m^2]; default such that G = I/h in the bulk
        (:func:`~mpfluids.surface.anisotropic.default_k_s`, 0.4151/d^2 for h = 2d).
    k_n : float > 0
        Sigma~ = k_n I for particles with few neighbours, Eq. 31 [dimensionless], default 0.5.
    n_eps : int >= 0
        Neighbour-count threshold N_eps of Eq. 31, default 25.
    eps : float in (0, 0.1]
        Level of the signed colour field for ``multiphase`` [dimensionless], default 0.01.
    phase_order : sequence of int, optional
        Order in which ``multiphase`` splits phases off; default by ascending rest density.
    compute_meshes : bool
        March the fields into meshes (default); False returns the fields only.
    narrow_band : bool
        Evaluate the kernel sums only in the blocks of the grid that can hold a surface
        (default; :mod:`mpfluids.surface.narrowband`): there ``inside`` is exact, elsewhere
        it holds a fill value of the right sign (1 - iso inside a per-phase field, -iso
        where no kernel reaches; +-4 - eps for the signed field). The meshes are the same.
        False evaluates the fields exactly on every sample (the calibration needs that).
    memory_budget_gib : float
        Refuse, before allocating, a grid whose float32 fields would need more [GiB]
        (default 8): a too small ``cell_size`` gives an error with the estimated size
        instead of an out-of-memory kill.

    Warns
    -----
    UserWarning
        For a phase without particles (its mesh is empty) and for a phase whose particles
        give no surface (too few, or all within a fraction of a kernel support).

    Returns
    -------
    SurfaceResult
        One mesh per phase and the per-phase implicit functions on the shared grid.
    """
    t0 = time.perf_counter()
    if method not in METHODS:
        raise ValueError(f"method must be one of {sorted(METHODS)}, got {method!r}")
    x = np.ascontiguousarray(positions, dtype=np.float64)
    if x.ndim != 2 or x.shape[1] != 3 or x.shape[0] == 0:
        raise ValueError(f"positions must have shape (n, 3) with n >= 1, got {x.shape}")
    if not np.all(np.isfinite(x)):
        raise ValueError("positions must be finite")
    rest = np.atleast_1d(np.asarray(rest_density, dtype=np.float64))
    n_phases = rest.shape[0]
    ph = np.asarray(phase)
    if ph.shape != (x.shape[0],) or not np.issubdtype(ph.dtype, np.integer):
        raise ValueError(f"phase must be an integer array of shape ({x.shape[0]},), got {ph.dtype} {ph.shape}")
    if ph.min() < 0 or ph.max() >= n_phases:
        raise ValueError(f"phase values must lie in [0, {n_phases - 1}] (one per rest_density), "
                         f"got [{ph.min()}, {ph.max()}]")
    ph = ph.astype(np.int64)
    if not particle_diameter > 0:
        raise ValueError(f"particle_diameter must be positive [m], got {particle_diameter!r}")
    if not support_radius > 0:
        raise ValueError(f"support_radius must be positive [m], got {support_radius!r}")
    if cell_size is None:
        cell_size = 0.25 * particle_diameter
    if not cell_size > 0:
        raise ValueError(f"cell_size must be positive [m], got {cell_size!r}")
    if not 0.0 < eps <= 0.1:
        raise ValueError(f"eps must lie in (0, 0.1], got {eps!r}")
    if k_s is None:
        k_s = default_k_s(particle_diameter, support_radius)
    if phase_order is None:
        phase_order = default_phase_order(rest)
    else:
        phase_order = [int(k) for k in phase_order]
        if sorted(phase_order) != list(range(n_phases)):
            raise ValueError(f"phase_order must be a permutation of 0..{n_phases - 1}, got {phase_order}")
    if method in ("symmetric", "anisotropic"):
        if iso is None:
            iso = default_iso(method, particle_diameter=particle_diameter, support_radius=support_radius,
                              cell_size=cell_size, lambda_=lambda_, k_r=k_r, k_n=k_n, n_eps=n_eps,
                              **({} if k_s == default_k_s(particle_diameter, support_radius) else {"k_s": k_s}))
        if not 0.0 <= iso < 1.0:
            raise ValueError(f"iso must lie in [0, 1) (the field is about 1 inside), got {iso!r}")
    p = dict(method=method, particle_diameter=float(particle_diameter), support_radius=float(support_radius),
             cell_size=float(cell_size), iso=None if iso is None else float(iso), lambda_=float(lambda_),
             k_r=float(k_r), k_s=float(k_s), k_n=float(k_n), n_eps=int(n_eps), eps=float(eps),
             phase_order=phase_order, narrow_band=bool(narrow_band))
    _check_grid_budget(x, n_phases, cell_size, support_radius, k_n, memory_budget_gib)
    timings = {}
    stats = {}
    t = time.perf_counter()
    volumes = particle_volumes(x, support_radius)
    timings["volumes"] = time.perf_counter() - t
    kernels, fields = METHODS[method](x, ph, volumes, n_phases, p, stats)
    timings["kernels"] = time.perf_counter() - t
    t = time.perf_counter()
    grid, phase_fields = fields()
    timings["fields"] = time.perf_counter() - t
    t = time.perf_counter()
    meshes = [march(f) for f in phase_fields] if compute_meshes else []
    timings["marching"] = time.perf_counter() - t
    timings["total"] = time.perf_counter() - t0
    counts = np.bincount(ph, minlength=n_phases)
    for k, mesh in enumerate(meshes):
        if counts[k] == 0:
            warnings.warn(f"phase {k} has no particles: its mesh is empty", stacklevel=2)
        elif mesh.n_triangles == 0:
            warnings.warn(f"phase {k} has {counts[k]} particles but no surface at this iso level (too few, or "
                          "packed within a fraction of a kernel support): its mesh is empty", stacklevel=2)
    return SurfaceResult(method=method, grid=grid, fields=phase_fields, meshes=meshes, params=p, timings=timings,
                         stats=stats)
