"""Per-phase surface extraction: the public entry point and the method registry.

``extract_surfaces`` builds one shared :class:`~mpfluids.grid.Grid` over the
fluid's bounding box plus the largest kernel support, computes one implicit function per
phase on it (positive inside), and marches each into a closed mesh. The methods
(:data:`METHODS`, one module per paper under :mod:`mpfluids.surface.methods`) differ only
in the kernels and the field they splat:

- ``"symmetric"``: Mueller et al. 2003 colour field (Eq. 22), one field per phase from
  that phase's particles only, surface at ``iso``.
- ``"anisotropic"``: Yu & Turk 2013 kernels per phase (Eqs. 24 to 32), every neighbour
  sum over the phase's own particles, surface at ``iso``.
- ``"multiphase"``: the paper's method; the same kernels with neighbours of all phases
  (Eqs. 33 to 36) and the binary-tree signed colour field (section 6.2), surfaces at
  +eps / -eps.
- ``"partition"``: this project's method (:mod:`mpfluids.surface.methods.partition`): the phases
  partition the fluid, adjacent meshes share their interface vertices, the free surface
  sits where the particles' volume ends. It contours its own labels.

Every parameter is a field of :class:`~mpfluids.surface.params.ExtractParams`.
"""

from __future__ import annotations

import time
import warnings
import numpy as np

from ..grid import bounding_box
from .colour_field import check_particles
from .iso import default_iso
from .methods import mueller2003, partition, wang2019, yu_turk2013
from .methods.yu_turk2013 import default_k_s
from .params import METHODS, ExtractParams, Method
from .result import SurfaceResult

__all__ = ["SurfaceResult", "Method", "METHODS", "EXTRACTORS", "extract_surfaces", "default_phase_order"]


def default_phase_order(rest_density) -> list:
    """Binary-tree order of ``multiphase``: lightest phase split off first.

    Parameters
    ----------
    rest_density : array_like, shape (n_phases,)
        Rest densities [kg/m^3].

    Returns
    -------
    list of int: phase indices by ascending rest density, ties by index.
    """
    rest_density = np.asarray(rest_density, dtype=np.float64)
    return [int(k) for k in np.lexsort((np.arange(rest_density.shape[0]), rest_density))]


#: Each method's code (one protocol): ``extract(positions, phase, rest_density, p, *,
#: compute_meshes)`` takes the checked particles (float64 (n, 3) [m], int64 (n,), float64
#: (n_phases,) [kg/m^3]) and the resolved parameters ``p`` (a dict of every
#: :class:`~mpfluids.surface.params.ExtractParams` value, defaults resolved) and returns a
#: :class:`~mpfluids.surface.result.SurfaceResult`. The names and defaults: :data:`METHODS`.
EXTRACTORS = {"symmetric": mueller2003.extract, "anisotropic": yu_turk2013.extract, "multiphase": wang2019.extract,
              "partition": partition.extract}


def _check_grid_budget(x, n_phases, cell_size, support_radius, budget_gib):
    """Estimate the grid over the particles' box plus the widest kernel margin, refuse if too big."""
    # The widest support any method uses: stretched anisotropic kernels reach about k_r / k_n
    # times less far than 2 h; two supports is a safe upper bound for the margin.
    margin = 2.0 * support_radius
    lower, upper = bounding_box(x)
    extent = upper - lower + 2 * margin
    samples = float(np.prod(np.floor(extent / cell_size) + 2))
    need = samples * 4 * (n_phases + 3)  # float32 field per phase plus working arrays
    if need > budget_gib * 2**30:
        raise ValueError(
            f"cell_size {cell_size:g} m over a {extent[0]:.3g} x {extent[1]:.3g} x {extent[2]:.3g} m box would need a grid "
            f"of {samples:.3g} samples, about {need / 2**30:.3g} GiB, over memory_budget_gib = {budget_gib:g}; "
            "use a larger cell_size or raise the budget")


def extract_surfaces(positions, phase, rest_density, *, method: str, particle_diameter: float,
                     support_radius: float, params: ExtractParams | None = None, compute_meshes: bool = True,
                     **loose) -> SurfaceResult:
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
    method : str
        A key of :data:`METHODS`: "symmetric", "anisotropic", "multiphase" (see the module docstring).
    particle_diameter : float
        Particle diameter d [m], positive.
    support_radius : float
        Kernel support radius h [m], positive (the paper: h = 2d).
    params : ExtractParams, optional
        Every other parameter, with units and ranges (cell size, iso, the anisotropy
        constants, eps, phase order, narrow band, memory budget); default ``ExtractParams()``.
    compute_meshes : bool
        March the fields into meshes (default); False returns the fields only.
    **loose
        Fields of :class:`ExtractParams` as keywords (``cell_size=..., iso=...``), for
        callers that do not build the struct; they override ``params``. An unknown
        keyword is refused (ValueError naming it and the allowed ones).

    Warns
    -----
    UserWarning
        For a phase without particles (its mesh is empty) and for a phase whose particles
        give no surface (too few, or all within a fraction of a kernel support).

    Returns
    -------
    SurfaceResult
        One mesh per phase and the per-phase implicit functions on the shared grid;
        ``params`` holds every value used, defaults resolved.

    Notes
    -----
    With ``narrow_band`` (the default) the kernel sums are evaluated only in the blocks of
    the grid that can hold a surface (:mod:`mpfluids.surface.narrowband`): there ``inside``
    is exact, elsewhere it holds a fill value of the right sign; the meshes are the same.
    """
    t0 = time.perf_counter()
    if method not in METHODS:
        raise ValueError(f"method must be one of {sorted(METHODS)}, got {method!r}")
    if params is None:
        params = ExtractParams()
    elif not isinstance(params, ExtractParams):
        raise ValueError(f"params must be an ExtractParams, got {type(params).__name__}")
    if loose:
        params = ExtractParams.from_mapping({**params.as_dict(), **loose}, where="extract_surfaces")
    x, ph, rest = check_particles(positions, phase, rest_density, particle_diameter, support_radius)
    n_phases = rest.shape[0]
    p = _resolve(params, method, float(particle_diameter), float(support_radius), rest)
    _check_grid_budget(x, n_phases, p["cell_size"], support_radius, params.memory_budget_gib)
    res = EXTRACTORS[method](x, ph, rest, p, compute_meshes=compute_meshes)
    res.params = {**p, **res.params}
    res.timings["total"] = time.perf_counter() - t0
    _warn_empty(res.meshes, np.bincount(ph, minlength=n_phases))
    return res


def _warn_empty(meshes, counts):
    for k, mesh in enumerate(meshes):
        if counts[k] == 0:
            warnings.warn(f"phase {k} has no particles: its mesh is empty", stacklevel=3)
        elif mesh.n_triangles == 0:
            warnings.warn(f"phase {k} has {counts[k]} particles but no surface at this iso level (too few, or "
                          "packed within a fraction of a kernel support): its mesh is empty", stacklevel=3)


def _resolve(params: ExtractParams, method: str, d: float, h: float, rest) -> dict:
    """Every parameter's value for this extraction, defaults resolved (``SurfaceResult.params``)."""
    n_phases = rest.shape[0]
    cell_size = METHODS[method].cell_fraction * d if params.cell_size is None else float(params.cell_size)
    k_s = default_k_s(d, h) if params.k_s is None else float(params.k_s)
    if params.phase_order is None:
        phase_order = default_phase_order(rest)
    else:
        phase_order = [int(k) for k in params.phase_order]
        if sorted(phase_order) != list(range(n_phases)):
            raise ValueError(f"phase_order must be a permutation of 0..{n_phases - 1}, got {phase_order}")
    iso = params.iso
    if method in ("symmetric", "anisotropic") and iso is None:
        iso = default_iso(method, particle_diameter=d, support_radius=h, cell_size=cell_size,
                          lambda_=params.lambda_, k_r=params.k_r, k_n=params.k_n, n_eps=params.n_eps,
                          **({} if k_s == default_k_s(d, h) else {"k_s": k_s}))
    return dict(method=method, particle_diameter=d, support_radius=h, cell_size=cell_size,
                iso=None if iso is None else float(iso), lambda_=float(params.lambda_), k_r=float(params.k_r),
                k_s=k_s, k_n=float(params.k_n), n_eps=int(params.n_eps), eps=float(params.eps),
                phase_order=phase_order, narrow_band=bool(params.narrow_band),
                smoothing_iterations=params.smoothing_iterations, smoothing_weight=float(params.smoothing_weight),
                keep_to_grid=bool(params.keep_to_grid), relabel_rounds=int(params.relabel_rounds),
                centre_smoothing=float(params.centre_smoothing))
