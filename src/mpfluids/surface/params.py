"""The parameters of surface extraction and the methods they belong to.

:class:`ExtractParams` holds every knob of :func:`mpfluids.surface.extract_surfaces`, each
field a :func:`mpfluids.params.spec` (unit, allowed range, the methods that use it, help,
command-line flag). The library function, the CLI's flags and help and the checks of the
config's ``extract:`` keys all read them (:meth:`ExtractParams.from_mapping` refuses a
misspelt or out-of-range value, naming the key). :data:`METHODS` names the methods, with
each one's default cell size; :mod:`mpfluids.surface.extract` joins them to their code.
Only the standard library is imported: a command's parser is built from here at once.

The particle size and the kernel support (``particle_diameter``, ``support_radius``) are
not fields: they come with the particles.
"""

from __future__ import annotations

from dataclasses import dataclass

from ..params import Params, spec

__all__ = ["ExtractParams", "PARAM_SPECS", "CELL_FRACTION", "METHODS", "Method"]

#: Default cell size / particle diameter of the per-phase methods (marching cubes).
CELL_FRACTION = 0.25


@dataclass(frozen=True)
class Method:
    """A registered surface method (its code: :mod:`mpfluids.surface.extract`).

    Attributes
    ----------
    name : str
    description : str
        One line: what the method computes.
    paper : str
        The paper it comes from.
    cell_fraction : float
        Default cell size / particle diameter (``ExtractParams.cell_size`` None).
    """

    name: str
    description: str
    paper: str
    cell_fraction: float = CELL_FRACTION


#: The one registry of method names: config schema enum, CLI choices and test parametrisation.
METHODS = {m.name: m for m in (
    Method("symmetric", "one symmetric colour field per phase (Eq. 22), surface at iso",
           "Mueller, Charypar & Gross 2003, Particle-based fluid simulation for interactive applications"),
    Method("anisotropic", "one colour field per phase from anisotropic kernels over its own particles "
           "(Eqs. 24 to 32), surface at iso",
           "Yu & Turk 2013, Reconstructing surfaces of particle-based fluids using anisotropic kernels"),
    Method("multiphase", "all-phase anisotropic kernels (Eqs. 33 to 36) and the binary-tree signed colour field "
           "(section 6.2), surfaces at +-eps",
           "Wang et al. 2019, A unified multiple-phase fluids framework using asymmetric surface extraction and the modified density model (Symmetry)"),
    Method("partition", "the phases partition the fluid: arg-max labels of the per-phase colour fields inside the "
           "all-phase surface, multi-label contouring with shared interface vertices, volume-preserving smoothing",
           "this project (mpfluids); fields of Mueller et al. 2003", cell_fraction=0.5),
)}

_PER_PHASE = ("symmetric", "anisotropic")
_ANISO = ("anisotropic", "multiphase")
_CELL_DEFAULTS = "; ".join(
    [f"particle_diameter / {1 / CELL_FRACTION:g}"]
    + [f"{m.name}: / {1 / m.cell_fraction:g}" for m in METHODS.values() if m.cell_fraction != CELL_FRACTION])


@dataclass(frozen=True, kw_only=True)
class ExtractParams(Params):
    """Every parameter of surface extraction, with units and allowed ranges.

    Attributes
    ----------
    cell_size : float or None
        Grid cell size [m], > 0; None: particle_diameter times the method's
        :attr:`Method.cell_fraction` (d / 4; ``partition``: d / 2).
    iso : float or None
        Iso value of the per-phase colour fields [1], 0 <= iso < 1 (the field is about 1
        inside); None: the value calibrated per method (:mod:`mpfluids.surface.iso`).
        Used by ``symmetric`` and ``anisotropic``.
    lambda_ : float
        Kernel-centre smoothing weight of Eq. 24 [1], in [0, 1].
    k_r : float
        Largest ratio of kernel axes sigma_1/sigma_k, Eq. 31 [1], >= 1.
    k_s : float or None
        Covariance scale of Eq. 31 [1/m^2], > 0; None: G = I/h in the bulk
        (:func:`mpfluids.surface.default_k_s`).
    k_n : float
        Sigma~ = k_n I for particles with few neighbours, Eq. 31 [1], > 0.
    n_eps : int
        Neighbour-count threshold N_eps of Eq. 31, >= 0.
    eps : float
        Level of the signed colour field of ``multiphase`` [1], 0 < eps <= 0.1.
    phase_order : tuple of int or None
        Order in which ``multiphase`` splits phases off (a permutation of the phases);
        None: by ascending rest density.
    narrow_band : bool
        Evaluate the kernel sums only in blocks that can hold a surface (same meshes).
    smoothing_iterations : int or None
        Laplacian smoothing steps of ``partition``, >= 0; None: 10 at cell size d/2.
    smoothing_weight : float
        Step size of ``partition``'s smoothing [1], in (0, 1].
    keep_to_grid : bool
        ``partition``: keep every vertex of the final mesh on its grid edge while smoothing
        and restoring the volumes, so that the meshes never self-intersect (on any frame);
        False: free vertices (smoother on lattices, folded in splash).
    relabel_rounds : int
        ``partition`` with ``keep_to_grid``: most rounds in which the samples that the freely
        smoothed surface has moved past change label before the final contour, >= 0 (they
        stop earlier once the labels settle).
    centre_smoothing : float
        ``partition``: lambda of its kernel centres (Eq. 24 over every phase) [1], in [0, 1];
        0: the original positions.
    memory_budget_gib : float
        Refuse, before allocating, a grid needing more memory [GiB], > 0.
    """

    cell_size: float | None = spec(None, unit="m", gt=0.0, help=f"grid cell size (default: {_CELL_DEFAULTS})")
    iso: float | None = spec(
        None, unit="1", ge=0.0, lt=1.0, methods=_PER_PHASE + ("partition",),
        help="iso value of the per-phase colour fields; for partition, of the all-phase field (default: calibrated)")
    lambda_: float = spec(0.9, unit="1", ge=0.0, le=1.0, methods=_ANISO, help="kernel-centre smoothing weight, Eq. 24")
    k_r: float = spec(4.0, unit="1", ge=1.0, methods=_ANISO, help="largest ratio of kernel axes, Eq. 31")
    k_s: float | None = spec(None, unit="1/m^2", gt=0.0, methods=_ANISO,
                             help="covariance scale, Eq. 31 (default: G = I/h in the bulk)")
    k_n: float = spec(0.5, unit="1", gt=0.0, methods=_ANISO,
                      help="Sigma~ = k_n I for particles with few neighbours, Eq. 31")
    n_eps: int = spec(25, unit="1", ge=0, methods=_ANISO, help="neighbour-count threshold N_eps, Eq. 31")
    eps: float = spec(0.01, unit="1", gt=0.0, le=0.1, methods=("multiphase",),
                      help="level of the signed colour field, section 6.2")
    phase_order: tuple[int, ...] | None = spec(
        None, unit="", methods=("multiphase",),
        help="binary-tree order, a permutation of the phase indices (default: ascending rest density)")
    narrow_band: bool = spec(True, unit="",
                             help="evaluate the fields only in blocks that can hold a surface (same meshes)")
    smoothing_iterations: int | None = spec(
        None, unit="1", ge=0, methods=("partition",),
        help="Laplacian steps on the union mesh, volumes restored after them (default: 10 at cell d/2, "
             "scaled with (d / 2 / cell)^2)")
    smoothing_weight: float = spec(0.75, unit="1", gt=0.0, le=1.0, methods=("partition",),
                                   help="step size of the Laplacian smoothing")
    keep_to_grid: bool = spec(
        True, unit="", methods=("partition",),
        help="keep every vertex on its grid edge while smoothing: never a self-intersecting mesh")
    relabel_rounds: int = spec(
        24, unit="1", ge=0, methods=("partition",),
        help="most rounds in which samples the freely smoothed surface has passed change label (with "
             "keep_to_grid; they stop once the labels settle)")
    centre_smoothing: float = spec(
        0.5, unit="1", ge=0.0, le=1.0, methods=("partition",),
        help="lambda of the kernel centres, Eq. 24 over every phase (0: the original positions)")
    memory_budget_gib: float = spec(8.0, unit="GiB", gt=0.0,
                                    help="refuse a grid needing more memory, before allocating it")


#: name -> :class:`mpfluids.params.Spec` (unit, help, flag, methods, range), in field order.
PARAM_SPECS = ExtractParams.specs()
