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

Particles too far apart for one grid within ``memory_budget_gib`` (an escaped particle), or
whose one grid would be large and mostly empty between them, are extracted in independent
groups (:mod:`mpfluids.surface.groups`), each on a grid of its own: ``SurfaceResult.parts``.
"""

from __future__ import annotations

import time
import warnings
import numpy as np

from ..grid import bounding_box
from .colour_field import check_particles
from .groups import independent_groups
from .iso import default_iso
from .marching import Mesh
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


#: Narrowest empty slab between two groups that are extracted apart, in kernel supports h
#: (plus ``GROUP_GAP_CELLS`` cells): the neighbour searches reach 2h (kernel centres and
#: covariances) and the kernels about as far (:func:`_grid_need`), so that beyond 4h no
#: particle, kernel or grid of one group reaches another's.
GROUP_GAP_SUPPORTS = 4.0
GROUP_GAP_CELLS = 4
#: Samples (2^26, 256 MiB a float32 field) above which one grid that fits the budget is still
#: cut into groups where that saves most of its samples (:func:`~mpfluids.surface.groups.independent_groups`);
#: every grid of this project's scenes and test frames is smaller, so that they are extracted on one.
SPLIT_SAMPLES = float(2**26)


def _grid_need(lower, upper, n_phases, cell_size, support_radius):
    """Samples and bytes of one grid over the box [lower, upper] plus the widest kernel margin."""
    # The widest support any method uses: stretched anisotropic kernels reach about k_r / k_n
    # times less far than 2 h; two supports is a safe upper bound for the margin.
    margin = 2.0 * support_radius
    extent = np.asarray(upper) - np.asarray(lower) + 2 * margin
    samples = float(np.prod(np.floor(extent / cell_size) + 2))
    return extent, samples, samples * 4 * (n_phases + 3)  # float32 field per phase plus working arrays


def _over_budget(lower, upper, n_phases, cell_size, support_radius, budget_gib) -> str:
    """Why one grid over [lower, upper] does not fit ``budget_gib``; "" where it fits."""
    extent, samples, need = _grid_need(lower, upper, n_phases, cell_size, support_radius)
    if need <= budget_gib * 2**30:
        return ""
    return (f"cell_size {cell_size:g} m over a {extent[0]:.3g} x {extent[1]:.3g} x {extent[2]:.3g} m box would need a "
            f"grid of {samples:.3g} samples, about {need / 2**30:.3g} GiB, over memory_budget_gib = {budget_gib:g}; "
            "use a larger cell_size or raise the budget")


def _groups(x, n_phases, cell_size, support_radius, budget_gib) -> list:
    """:func:`~mpfluids.surface.groups.independent_groups` of the particles under the budget."""
    def why(lower, upper):
        return _over_budget(lower, upper, n_phases, cell_size, support_radius, budget_gib)

    return independent_groups(x, min_gap=GROUP_GAP_SUPPORTS * support_radius + GROUP_GAP_CELLS * cell_size,
                              fits=lambda lower, upper: not why(lower, upper),
                              samples=lambda lower, upper: _grid_need(lower, upper, n_phases, cell_size,
                                                                      support_radius)[1],
                              split_above=SPLIT_SAMPLES, describe=why)


def _boxes_overlap(parts) -> list:
    """Pairs (i, j), i < j, of parts whose grids' boxes overlap."""
    lo = np.array([p.grid.origin for p in parts])
    hi = np.array([p.grid.upper for p in parts])
    hit = np.all((lo[:, None, :] <= hi[None, :, :]) & (lo[None, :, :] <= hi[:, None, :]), axis=2)
    i, j = np.nonzero(np.triu(hit, 1))
    return list(zip(i.tolist(), j.tolist()))


def _overlap_classes(n: int, pairs) -> list:
    """The classes of 0 .. n-1 joined by ``pairs`` (union-find), each ascending, by first member."""
    root = list(range(n))

    def find(a):
        while root[a] != a:
            a = root[a]
        return a

    for i, j in pairs:
        a, b = find(i), find(j)
        root[max(a, b)] = min(a, b)
    classes = {}
    for i in range(n):
        classes.setdefault(find(i), []).append(i)
    return list(classes.values())


def _extract_apart(x, ph, rest, p, groups, *, compute_meshes, budget_gib):
    """Every group extracted on its own grid; groups whose grids overlap (a kernel reached
    farther than the gap: extremely stretched anisotropic kernels) are merged and extracted
    again together, until no two grids overlap. Returns the parts, in the order of groups."""
    extract = EXTRACTORS[p["method"]]
    parts = [extract(x[g], ph[g], rest, p, compute_meshes=compute_meshes) for g in groups]
    while True:
        pairs = _boxes_overlap(parts)
        if not pairs:
            return parts
        new_groups, new_parts = [], []
        for members in _overlap_classes(len(groups), pairs):
            if len(members) == 1:
                new_groups.append(groups[members[0]])
                new_parts.append(parts[members[0]])
                continue
            g = np.sort(np.concatenate([groups[m] for m in members]))
            why = _over_budget(*bounding_box(x[g]), rest.shape[0], p["cell_size"], p["support_radius"], budget_gib)
            if why:
                raise ValueError(f"{g.shape[0]} particles whose kernels reach each other across an empty slab: {why}")
            new_groups.append(g)
            new_parts.append(extract(x[g], ph[g], rest, p, compute_meshes=compute_meshes))
        groups, parts = new_groups, new_parts


def _joined(parts, method: str, n_phases: int, compute_meshes: bool) -> SurfaceResult:
    """One result of the parts: each phase's meshes one after the other, the timings summed."""
    meshes = []
    if compute_meshes:
        for k in range(n_phases):
            pieces = [pt.meshes[k] for pt in parts]
            offsets = np.cumsum([0] + [m.vertices.shape[0] for m in pieces])
            meshes.append(Mesh(np.concatenate([m.vertices for m in pieces]),
                               np.concatenate([m.faces + o for m, o in zip(pieces, offsets)])))
    timings = {}
    for pt in parts:
        for key, v in pt.timings.items():
            timings[key] = timings.get(key, 0.0) + v
    return SurfaceResult(method=method, grid=None, fields=[], meshes=meshes, params=dict(parts[0].params),
                         timings=timings, stats={"groups": [pt.stats for pt in parts]}, parts=parts)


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

    Raises
    ------
    ValueError
        For bad particles or parameters, and where one grid over a set of particles would
        not fit ``memory_budget_gib`` and no empty slab wider than 4h + 4 cells runs through
        them (the message gives the box and the memory it would need).

    Notes
    -----
    Particles that one grid could not hold within ``memory_budget_gib`` (or more than
    ``SPLIT_SAMPLES`` samples of which the groups' grids would hold at most a quarter) are
    cut at empty slabs wider than ``GROUP_GAP_SUPPORTS`` h + ``GROUP_GAP_CELLS`` cells into
    independent groups, each extracted on a grid of its own: ``parts`` holds their results,
    ``meshes`` each phase's meshes of all parts one after the other, ``grid`` is None. No
    kernel or neighbour search reaches across such a slab, so each group's meshes are the
    ones the group alone gives.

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
    groups = _groups(x, n_phases, p["cell_size"], float(support_radius), params.memory_budget_gib)
    if len(groups) == 1:
        res = EXTRACTORS[method](x, ph, rest, p, compute_meshes=compute_meshes)
    else:
        parts = _extract_apart(x, ph, rest, p, groups, compute_meshes=compute_meshes,
                               budget_gib=params.memory_budget_gib)
        # (All merged back into one: the extraction of all particles together.)
        res = parts[0] if len(parts) == 1 else _joined(parts, method, n_phases, compute_meshes)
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
