"""Wang et al. 2019: all-phase anisotropic kernels (Eqs. 33 to 36) and the binary-tree signed colour field (section 6.2).

The kernels are Yu & Turk's (:mod:`.yu_turk2013`) with every sum over neighbours of all
phases, so a particle at a liquid-liquid interface is an interior particle with a round
kernel.

Phases are split off one at a time in ``order``. At each node the split-off phase's
particles carry colour +1 and the particles of the phases still remaining -1, and

    S(x) = sum_j c_j V_j W(x - xbar_j, G'_j)                              (Eq. 37)

is interpolated from those particles only. The split-off phase's region is S > +eps,
the remaining phases' region S < -eps. The next node recomputes S from the remaining
phases alone, so on its own its field would spill into the phase split off before it:
each child region is intersected with its parent's (the minimum of the two implicit
functions, positive inside) before marching cubes (docs/method.md, "`multiphase`"; the paper does not
spell this out). The last phase takes the remaining region of the last node.
"""

from __future__ import annotations

import numpy as np

from ...grid import Grid
from ..narrowband import splat_narrow
from ..params import ExtractParams
from ..result import SurfaceResult
from ..sparse import SparseField
from ..splat import DEFAULT_BLOCK, splat_sparse
from . import yu_turk2013
from .kernel_fields import extract_with

__all__ = ["SIGNED_FILL", "signed_band_levels", "binary_tree_fields", "kernels", "fields", "extract"]


#: Fill value of S in the narrow band's filled blocks. S is about +-1 in the bulk (up to
#: about 15 at the corners of a block of fluid, where the flattened kernels' det(G) is
#: large), but near every surface the parent's function is about 0, far below this fill:
#: a filled node then never decides the intersection with its parent there, so the
#: meshes are those of the exact fields (the signs are right everywhere).
SIGNED_FILL = 4.0


def signed_band_levels(eps: float) -> dict:
    """Narrow-band settings of the signed field S (about +-1 inside, levels +-eps).

    Parameters
    ----------
    eps : float
        Level of the signed field [1].

    Returns
    -------
    dict of keyword arguments of :func:`~mpfluids.surface.narrowband.splat_narrow`: blocks whose
    corners all lie beyond +-0.5 are filled with +-:data:`SIGNED_FILL`.
    """
    return dict(hi_level=float(eps), hi_thr=0.5, hi_fill=SIGNED_FILL, lo_level=-float(eps), lo_thr=-0.5,
                lo_fill=-SIGNED_FILL)


def binary_tree_fields(grid: Grid, phase, centres, metric, det, extent, volumes, *, order, eps: float = ExtractParams.eps,
                       narrow_band: bool = False, stats: dict | None = None, sparse: bool = False):
    """Inside functions of every phase from the binary-tree signed colour field (section 6.2).

    Parameters
    ----------
    grid : Grid
    phase : array_like of int, shape (n,)
        Phase index of each particle.
    centres, metric, det, extent : arrays, shapes (n, 3), (n, 6), (n,), (n, 3)
        Kernel data of every particle (see :func:`mpfluids.surface.splat.splat`);
        the paper uses the all-phase anisotropic kernels (Eqs. 33 to 36).
    volumes : array_like, shape (n,)
        m_j / rho_j = 1 / delta_j [m^3].
    order : sequence of int
        Phase indices in the order they are split off, each phase once; phases not
        listed get no region.
    eps : float in (0, 0.1]
        Iso level: a phase's surface is S = +eps, the remaining phases' S = -eps
        [dimensionless, the field is about 1 inside], default 0.01.
    narrow_band : bool
        Evaluate S exactly only in the blocks that can hold the level +eps or -eps
        (:mod:`mpfluids.surface.narrowband`; :func:`signed_band_levels`), fill S with
        +-:data:`SIGNED_FILL` in the blocks clearly inside the split-off or the remaining phases. Default False:
        exact everywhere.
    stats : dict, optional
        Filled with the narrow band's block fractions per node.
    sparse : bool
        Return :class:`~mpfluids.surface.sparse.SparseField` values instead of dense arrays
        (the same samples; the intersections with the parents are taken block by block).

    Returns
    -------
    dict {phase index: ndarray float32 of ``grid.shape`` (or SparseField)}
        f_k, positive inside phase k, zero on its surface.
    """
    if not 0.0 < eps <= 0.1:
        raise ValueError(f"eps must lie in (0, 0.1] (the paper: 0 < eps < 0.1), got {eps!r}")
    order = [int(k) for k in order]
    if len(set(order)) != len(order):
        raise ValueError(f"order lists a phase twice: {order}")
    phase = np.asarray(phase)
    volumes = np.asarray(volumes, dtype=np.float64)

    def field(sel, weights, levels, node):
        if narrow_band:
            st = {}
            f = splat_narrow(grid, centres[sel], metric[sel], det[sel], extent[sel], weights, stats=st, sparse=True,
                             **levels)
            if stats is not None:
                stats[f"node_{node}"] = st
            return f
        return splat_sparse(grid, centres[sel], metric[sel], det[sel], extent[sel], weights)

    out: dict = {}
    parent = None  # implicit function of the region the remaining phases share
    for node, k in enumerate(order):
        rest = order[node + 1:]
        if not rest:
            # The last phase takes its parent's "remaining" region (the whole fluid if alone).
            if parent is None:
                sel = phase == k
                f = field(sel, volumes[sel], dict(hi_level=float(eps), hi_thr=0.5, hi_fill=SIGNED_FILL), node)
                f -= np.float32(eps)
                parent = f
            out[k] = parent
            break
        sel = np.isin(phase, [k] + rest)
        colour = np.where(phase[sel] == k, 1.0, -1.0)
        s = field(sel, colour * volumes[sel], signed_band_levels(eps), node)
        f_rest = -s
        f_k = s
        f_k -= np.float32(eps)
        f_rest -= np.float32(eps)
        del s
        if parent is not None:
            f_k = f_k.minimum(parent)
            f_rest = f_rest.minimum(parent)
        out[k] = f_k
        parent = f_rest
    if not sparse:
        out = {k: v.dense() for k, v in out.items()}
    return out


def kernels(positions, phase, p: dict):
    """All-phase anisotropic kernels of every particle (Eqs. 33 to 36).

    :func:`.yu_turk2013.kernels` (same arguments and result) with ``neighbours="all_phases"``.
    """
    return yu_turk2013.kernels(positions, phase, p, neighbours="all_phases")


def fields(grid: Grid, phase, kernels, volumes, n_phases: int, p: dict, stats: dict) -> list:
    """Every phase's inside function from the binary tree (section 6.2, Eq. 37).

    The registry's ``fields`` step: :func:`binary_tree_fields` on ``kernels`` = (centres,
    metric, det, extent) with ``p["phase_order"]``, ``p["eps"]`` and ``p["narrow_band"]``;
    returns a list of SparseField, one per phase (a phase outside the order is all -1).
    """
    centres, metric, det, extent = kernels
    f = binary_tree_fields(grid, phase, centres, metric, det, extent, volumes, order=p["phase_order"],
                           eps=p["eps"], narrow_band=p["narrow_band"], stats=stats, sparse=True)
    B = next(iter(f.values())).block if f else DEFAULT_BLOCK
    return [f.pop(k) if k in f else SparseField.constant(grid, B, -1.0) for k in range(n_phases)]


def extract(positions, phase, rest_density, p: dict, *, compute_meshes: bool = True) -> SurfaceResult:
    """The ``multiphase`` method, the paper's (protocol as :func:`.mueller2003.extract`)."""
    return extract_with("multiphase", kernels, fields, positions, phase, rest_density, p,
                        compute_meshes=compute_meshes)
