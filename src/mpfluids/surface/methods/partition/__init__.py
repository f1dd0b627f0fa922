"""The ``partition`` method: per-phase meshes that partition the fluid.

Its modules: :mod:`.multilabel` (multi-label marching tetrahedra and the grid constraints of
its vertices), :mod:`.smoothing` (the union mesh's volume-preserving smoothing),
:mod:`.morphology` (box dilation and connected regions of the sample labels).

Not in the paper; it is this project's answer to what the paper's figures ask for (no
voids and no overlaps at the interfaces, a free surface where the particles end).

1. **Fields.** phi_k(x) = sum_{j in phase k} V_j W(|x - xbar_j|, h), the symmetric colour
   field of each phase (Eq. 22, volumes V_j = 1/delta_j of the modified density, Eq. 9,
   over all phases), and the all-phase field F = sum_k phi_k. Round kernels at the smoothed
   centres xbar_j of Yu & Turk's Eq. 24 over every phase (``centre_smoothing`` = lambda,
   default 0.5: half-way to the weighted mean of the neighbours within 2h): the particles' own noise is
   averaged out before anything is contoured (in splash, sheets and crests come out flat
   where the original positions give a blob per particle). The inward shrink of a flat
   free surface that centre smoothing brings is taken back by the iso (step 2), the rest
   (edges, spray) by step 4, which gives every piece its particles' volume. Smoothing over all phases keeps an interface particle in place
   (it is surrounded), so interfaces do not move.
2. **Labels.** Each grid sample is air where F < iso, else the phase of largest phi_k.
   iso is calibrated as the symmetric method's is (:mod:`mpfluids.surface.calibration`, F
   being that method's field of all particles at the smoothed centres), so a flat free
   surface sits half a spacing beyond the outermost particles (0.17 at the defaults, where
   the original positions need 0.59).
3. **Contouring.** Multi-label marching tetrahedra (:mod:`mpfluids.surface.methods.partition.multilabel`):
   on an edge between two phases a and b, the one crossing point is the zero of
   phi_a - phi_b (linear along the edge); between a phase and air, the zero of F - iso.
   Both sides of every interface, and all three phases at a triple line, use the same
   vertices: no gap and no overlap by construction.
4. **Smoothing.** Laplacian steps on the union of all meshes, each shared vertex moved
   once, interface vertices within their interface and triple lines along themselves,
   then every piece of every phase (the pool, each droplet: a connected volume labelled k,
   :func:`volume_pieces`) given its particles' rest volume n_c d^3 by moving each
   interface along its normal (:mod:`mpfluids.surface.methods.partition.smoothing`): removes the
   particle-scale noise, the lattice terraces and the tetrahedra's facets without
   shrinking, and keeps every interface shared. Per piece, so no volume moves between a
   droplet and the pool; the rest volume, not the contour's, because in splash the
   normalised field (V_j = 1/delta_j) fills the space between spread particles: on this
   project's committed frames the first contour encloses 1.85 (dam break) and 2.24
   (cylinder) times the particles' volume, 1.05 times on the sheet, and the restored free
   surface lies 0.04-0.22 d (median) inside the hull of all particles
   (tests/surface/test_surface_realistic.py); on a lattice the two agree. (A volume round
   moves an interface at most a quarter cell, eight of them two cells: the relabel rounds
   of step 5 take the labels the rest of the way, 1.50 and 1.73 times in the second round,
   1.26 and 1.41 in the third.)
5. **A valid mesh that follows the smooth one.** Moving every piece in or out by that much
   folds sheets thinner than the move through themselves (free vertices: 2-6% of the
   faces of a splashing frame cross others). So the smoothed mesh only guides: every grid
   sample it has moved past takes the label of the side it is now on
   (:mod:`mpfluids.surface.methods.partition.relabel`), the labels are contoured again (only
   the blocks holding a changed sample: :func:`~mpfluids.surface.methods.partition.multilabel.multilabel_contour`), and
   once the labels have settled (at most ``relabel_rounds`` rounds, ``RELABEL_SETTLED``,
   ``RELABEL_SHRINK``, ``RELABEL_SETTLED_ROUNDS``) every
   vertex of the last contour is put where its
   grid edge meets the smoothed mesh's tangent plane, kept strictly between the edge's two
   samples (:class:`~mpfluids.surface.methods.partition.multilabel.GridConstraints`), given a
   few Laplacian steps and the volume rounds along the edges. The mesh then separates
   exactly the samples' labels, so it cannot fold, and it lies on the smooth surface
   wherever the labels agree with it.

The fields are evaluated in a narrow band (:func:`~mpfluids.surface.narrowband.splat_narrow`):
exact wherever a phase's field lies between ``BAND_LOW`` and ``BAND_HIGH``; blocks
provably below ``BAND_LOW`` hold 0 (they can neither win the arg-max nor decide F near
iso by more than BAND_LOW), blocks with all corners at or above ``BAND_HIGH`` hold 1
(that phase wins there: the others sum to about 1 - BAND_HIGH). Label changes and every
crossing point then fall in exact samples (the narrow band's assumption: a field does
not dip between block corners one particle spacing apart).

The per-phase implicit functions returned, psi_k = min(4 (F - iso), phi_k - max_{j != k} phi_j),
are positive exactly on the samples labelled k; between two phases psi_b = -psi_a, so
their trilinear interpolations (what the gap and overlap metrics use) partition the cells
as well. With ``keep_to_grid`` the samples at the ends of cut edges then carry the signed
distance along their edges to the final mesh's vertices
(:func:`~mpfluids.surface.methods.partition.relabel.fields_through`): psi crosses zero
where the mesh is, not where the last contour was.
"""

from __future__ import annotations

import functools
import math
import time

import numba as nb
import numpy as np

from ... import calibration
from ...colour_field import check_particles, isotropic_kernels, particle_volumes
from ..yu_turk2013 import smoothed_centres
from ...marching import Mesh
from ...params import METHODS, ExtractParams
from ...narrowband import splat_narrow
from ...result import SurfaceResult
from ...sparse import SparseField
from ....grid import Grid, bounding_box
from ....neighbours import nearest_points
from ....parallel import GRAIN_ELEMENTS, beside, for_chunks
from .morphology import label_regions
from .relabel import fields_through, relabelled, swept_samples
from .multilabel import (KUHN_CONNECTIVITY, edge_samples, grid_constraints, multilabel_contour,
                         multilabel_triangles, stack_fields, weld)
from .smoothing import mesh_topology, phase_pieces, region_volumes, smooth_partition

__all__ = ["extract", "partition_surfaces", "CELL_FRACTION", "phase_meshes", "volume_pieces", "piece_volumes", "BAND_LOW", "BAND_HIGH",
           "ISO_HALF_CELL"]

#: Default cell size / particle diameter (the method registry's): the tetrahedra give about 3.5
#: times the triangles of marching cubes at one spacing, so d/2 meshes about as finely as the
#: other methods' d/4.
CELL_FRACTION = METHODS["partition"].cell_fraction
#: Calibrated iso of F at the default cell size d/2 (h = 2d) and centre smoothing 0.5:
#: ``calibration.calibrate_iso("symmetric", cell_fraction=0.5, centre_smoothing=0.5)`` (the
#: default ``ExtractParams.centre_smoothing``).
ISO_HALF_CELL = 0.16971
#: Iterations of the smoothing at cell size d/2; scaled by (d / 2 / cell_size)^2 otherwise.
SMOOTHING_ITERATIONS_HALF_CELL = 10
#: Steps of the junction vertices alone (triple lines along themselves) after every free Laplacian
#: step: the triple lines at the container wall and between the blobs of a mixing frame are the
#: roughest part of the committed cylinder's meshes (60-90% of its bulk normal noise, within h of
#: a triple line); 4 bring the report's cylinder frames from 22.7 to 22.0 deg (2: 22.0, 8: 22.3,
#: 16: 22.5: a line straighter than the sheets beside it kinks them); the lattices' normal errors
#: within 0.01 deg, the wave's RMS distance 0.2871 -> 0.2872 d. On the 256k two-phase block the
#: labels then settle in 5 rounds instead of 4 (with ``RELABEL_SHRINK``: 1.13x the whole process's
#: wall time, 1.16x its CPU time, paired medians at load 1-5).
JUNCTION_STEPS = 4
#: Grid-kept Laplacian steps after the fit to the freely smoothed mesh, at cell size d/2 (scaled
#: as the smoothing's): 4 bring the droplet lattice's normal error from 10.9 to 6.7 deg; 12 gain
#: 0.2 deg there and lose the wave's amplitude (RMS distance from it 0.291 -> 0.300 d).
KEPT_ITERATIONS_HALF_CELL = 4
#: Factor on F - iso in psi_k: inside the fluid (F - iso about 0.4) the air term then never
#: undercuts phi_k - phi_j (at most about 1), so psi_b = -psi_a across every interface.
AIR_SCALE = 4.0
#: Most volume rounds with ``keep_to_grid``: a vertex kept on its edge moves only along it and
#: stops at its ends, so each round gains less (8 rounds left a phase of the cylinder frame
#: 5.2% over its volume, 24 within 4.5%).
VOLUME_ROUNDS_KEPT = 24
#: Volume error [particle volumes d^3] below which a piece counts as restored, however small it is
#: (three phases at 256k: a 0.02 d^3 sliver 2e-3 of itself off its volume kept 8 rounds of every free
#: smoothing running, while every other piece was within 1e-4 after the second).
VOLUME_FLOOR = 1e-3
#: The relabel rounds stop once no more than this fraction of the contour's vertex count of
#: samples change label for the first time (the changes of that round are still contoured),
#: and no more than ``RELABEL_SHRINK`` of the previous round's.
#: Samples by the surface flip back and forth from round to round and are not counted: on a
#: settled block of 256k particles the first-time changes fall to 0.1% in five rounds, while
#: where phases mix at the particle scale they stay above it for ten rounds or more, and
#: every round smooths the interfaces further (bulk normal noise of the committed cylinder
#: frame: 53.9 deg after 3 rounds, 44.7 after 12; the wave's RMS distance unchanged).
RELABEL_SETTLED = 0.001
#: ... and the labels count as settled only while the first-time changes at least halve from
#: round to round: then the rounds left would change no more samples than the last one did
#: (a geometric series of ratio 1/2 or less), as on a settled block (ratios 0.2-0.5). Where
#: phases mix, the count falls below 0.1% but no longer shrinks (ratios 0.55 to 1.6,
#: the interfaces still moving), and the rounds go on to ``relabel_rounds``: the report's
#: cylinder frames at 15 and 50 (bulk normal noise 35.3 and 25.6 deg after 12 and 11
#: rounds, 34.2 and 24.5 after 24).
RELABEL_SHRINK = 0.5
#: ... or once the first-time changes have stayed at or below ``RELABEL_SETTLED`` this many
#: rounds in a row, halving or not: on the committed frames the rounds then ran 17 instead of
#: 24 (cylinder), 21 instead of 23 (dam break) and 7 instead of 19 (sheet), the bulk normal
#: noise 31.3, 24.4 and 8.0 deg against 32.7, 24.0 and 8.0, the lattices and the 256k block
#: as before (they settle by the halving rule first); 3 in a row: 18, 23 and 8 rounds.
RELABEL_SETTLED_ROUNDS = 2
#: Narrow-band levels of every phase field (see the module docstring).
BAND_LOW = 0.02
BAND_HIGH = 0.7


@nb.njit(cache=True, nogil=True)
def _psi_blocks(beg, end, index, fill, data, B, blocks, iso, out):
    """out[k, t] = psi_k on the samples of block blocks[t] (from each phase's value there)."""
    n_ph = index.shape[0]
    for t in range(beg, end):  # of blocks.shape[0], in chunks (for_chunks)
        bx, by, bz = blocks[t, 0], blocks[t, 1], blocks[t, 2]
        v = np.empty(n_ph)
        for a in range(B):
            for b in range(B):
                for c in range(B):
                    s = 0.0
                    for q in range(n_ph):
                        r = index[q, bx, by, bz]
                        v[q] = fill[q, bx, by, bz] if r < 0 else data[r, a, b, c]
                        s += v[q]
                    for k in range(n_ph):
                        second = 0.0
                        for q in range(n_ph):
                            if q != k and v[q] > second:
                                second = v[q]
                        out[k, t, a, b, c] = min(AIR_SCALE * (s - iso), v[k] - second)


def _psi_fields(phi, iso: float) -> list:
    grid, B = phi[0].grid, phi[0].block
    index, fill, data = stack_fields(phi)
    stored = (index >= 0).any(axis=0)
    blocks = np.argwhere(stored).astype(np.int64)
    out = np.empty((len(phi), blocks.shape[0], B, B, B), dtype=np.float32)
    for_chunks(_psi_blocks, len(blocks), index, fill, data, B, blocks, float(iso), out)
    # Blocks no phase stores: psi from the fill values (one pass over the coarse grid of blocks).
    s = fill.sum(axis=0, dtype=np.float64)
    idx = np.full(stored.shape, -1, dtype=np.int32)
    idx[stored] = np.arange(blocks.shape[0], dtype=np.int32)
    fields = []
    for k in range(len(phi)):
        others = np.delete(fill, k, axis=0)
        second = np.maximum(others.max(axis=0), 0.0) if others.shape[0] else np.zeros(stored.shape)
        f_k = np.minimum(AIR_SCALE * (s - iso), fill[k] - second).astype(np.float32)
        fields.append(SparseField(grid, B, idx, f_k, out[k]))
    return fields


#: The 26 neighbours of a sample, nearest first (faces, edges, corners), in a fixed order.
_NEIGHBOUR_OFFSETS = [np.array(o) - 1 for o in sorted((o for o in np.ndindex(3, 3, 3) if o != (1, 1, 1)),
                                                      key=lambda o: (sum(abs(c - 1) for c in o), o))]


def nearest_samples(grid, positions):
    """Flat (C-order) index of every position's nearest grid sample (clipped to the grid), int64 shape (n,)."""
    nearest = np.clip(np.rint((positions - grid.origin) / grid.spacing).astype(np.int64), 0,
                      np.asarray(grid.shape) - 1)
    return np.ravel_multi_index(tuple(nearest.T), tuple(grid.shape))


@nb.njit(cache=True, nogil=True)
def _shell_regions(vertex_shell, lo, hi, inside, comp, region):
    """region[s] = the connected region (``comp``) of the sample on the phase's side of shell s's
    first edge point (in vertex order), -1 - s where that sample is in none (a tie of two
    fields: the shell stays a volume of its own); shells without an edge point keep 0."""
    seen = np.zeros(region.shape[0], dtype=np.bool_)
    for v in range(vertex_shell.shape[0]):
        s = vertex_shell[v]
        if s < 0 or lo[v] < 0 or seen[s]:
            continue
        seen[s] = True
        c = comp[lo[v]] if inside[lo[v]] else comp[hi[v]]
        region[s] = c if c > 0 else -1 - s


@nb.njit(cache=True, nogil=True)
def _particle_pieces(beg, end, phase, k, nearest, comp, comp_piece, particle_piece):
    """particle_piece[i] = the piece of phase k's region holding particle i's nearest sample."""
    for i in range(beg, end):  # of the particles, in chunks (for_chunks)
        if phase[i] == k:
            particle_piece[i] = comp_piece[comp[nearest[i]]]


def volume_pieces(fields, vertex_keys, shells, shell_phase, vertex_shell, positions, phase, nearest=None):
    """Merge the closed shells of every phase's mesh into the connected volumes they bound.

    A phase's piece of fluid is bounded by one shell, or by several: a pool holding a drop of
    another phase has the drop's interface as an inner shell. The shells of one volume bound
    one connected region of samples labelled k (connected along the tetrahedra's edges).

    Parameters
    ----------
    fields : list of SparseField
        psi_k, positive exactly on the samples labelled k.
    vertex_keys : ndarray int64, shape (m,)
        From :func:`~mpfluids.surface.methods.partition.multilabel.weld`.
    shells : ndarray int64, shape (T, 2)
        ``regions`` of :func:`~mpfluids.surface.methods.partition.smoothing.phase_pieces` (air = n_shells).
    shell_phase : ndarray int64, shape (n_shells,)
    vertex_shell : ndarray int64, shape (n_phases, m)
    positions : ndarray float64, shape (n, 3) [m]
    phase : ndarray int, shape (n,)
    nearest : ndarray int64, shape (n,), optional
        :func:`nearest_samples` of the positions (the relabel rounds compute it once).

    Returns
    -------
    regions, piece_phase, vertex_piece: as :func:`~mpfluids.surface.methods.partition.smoothing.phase_pieces`,
    one piece per connected volume; particle_piece : ndarray int64, shape (n,), the piece
    holding each particle's nearest sample (or the nearest of its 26 neighbours that is of
    the particle's phase), -1 where none is.
    """
    n_shells = shell_phase.shape[0]
    lo, hi = edge_samples(vertex_keys, fields[0].grid.shape)
    shell_piece = np.arange(n_shells)
    particle_piece = np.full(positions.shape[0], -1, dtype=np.int64)
    grid = fields[0].grid
    if nearest is None:
        nearest = nearest_samples(grid, positions)
    offset = 0
    for k, f in enumerate(fields):
        mine = np.nonzero(shell_phase == k)[0]
        if mine.size == 0:
            continue
        inside = f.positive().ravel()
        comp, n_comp = label_regions(inside.reshape(f.grid.shape), structure=KUHN_CONNECTIVITY)
        comp = comp.ravel()
        region = np.zeros(n_shells, dtype=np.int64)
        _shell_regions(vertex_shell[k], lo, hi, inside, comp, region)
        # Renumber this phase's volumes 0.. in order of their first shell.
        _, first_shell, inv = np.unique(region[mine], return_index=True, return_inverse=True)
        order = np.argsort(first_shell, kind="stable")
        rank = np.empty_like(order)
        rank[order] = np.arange(order.size)
        shell_piece[mine] = offset + rank[inv]
        offset += order.size
        comp_piece = np.full(n_comp + 1, -1, dtype=np.int64)
        known = mine[region[mine] > 0]
        comp_piece[region[known]] = shell_piece[known]
        comp_piece[0] = -1
        for_chunks(_particle_pieces, positions.shape[0], phase, k, nearest, comp, comp_piece, particle_piece,
                   grain=GRAIN_ELEMENTS)
        sel = np.flatnonzero((phase == k) & (particle_piece < 0))
        # Where the nearest sample is another phase's (mixing at the particle scale): the
        # nearest of its 26 neighbours that is this phase's, in a fixed order.
        for o in _NEIGHBOUR_OFFSETS:
            miss = sel[particle_piece[sel] < 0]
            if miss.size == 0:
                break
            q = np.clip(np.stack(np.unravel_index(nearest[miss], grid.shape), axis=1) + o, 0,
                        np.asarray(grid.shape) - 1)
            particle_piece[miss] = comp_piece[comp[np.ravel_multi_index(tuple(q.T), tuple(grid.shape))]]
    lookup = np.append(shell_piece, offset)  # air stays air
    piece_phase = np.zeros(offset, dtype=np.int64)
    piece_phase[shell_piece] = shell_phase
    regions, vertex_piece = _pieces_of_shells(lookup, shells, vertex_shell)
    return regions, piece_phase, vertex_piece, particle_piece


@nb.njit(cache=True, nogil=True)
def _shell_lookup(beg, end, lookup, shells, vertex_shell, regions, vertex_piece):
    """Rows [beg, end) of ``regions`` (lookup of ``shells``) and columns of ``vertex_piece``
    (lookup of ``vertex_shell``, -1 where that is -1)."""
    for i in range(beg, end):  # of max(triangles, vertices), in chunks (for_chunks)
        if i < shells.shape[0]:
            regions[i, 0] = lookup[shells[i, 0]]
            regions[i, 1] = lookup[shells[i, 1]]
        if i < vertex_shell.shape[1]:
            for k in range(vertex_shell.shape[0]):
                s = vertex_shell[k, i]
                vertex_piece[k, i] = lookup[s] if s >= 0 else -1


def _pieces_of_shells(lookup, shells, vertex_shell):
    """``lookup[shells]`` and ``np.where(vertex_shell >= 0, lookup[vertex_shell], -1)`` in one
    parallel pass (the numpy expressions took five passes over the whole mesh, every round)."""
    lookup = np.ascontiguousarray(lookup, dtype=np.int64)
    shells = np.ascontiguousarray(shells, dtype=np.int64)
    vertex_shell = np.ascontiguousarray(vertex_shell, dtype=np.int64)
    if shells.size and not 0 <= shells.min() <= shells.max() < lookup.shape[0]:
        raise ValueError("shells must index lookup")
    regions = np.empty_like(shells)
    vertex_piece = np.empty_like(vertex_shell)
    for_chunks(_shell_lookup, max(shells.shape[0], vertex_shell.shape[1]), lookup, shells, vertex_shell, regions,
               vertex_piece, grain=GRAIN_ELEMENTS)
    return regions, vertex_piece


def piece_volumes(vertices, vertex_piece, n_pieces: int, positions, phase, particle_piece, particle_volume: float):
    """Particle volume of every piece of the phase meshes [m^3]: its particles times their volume.

    A particle of phase k belongs to the piece holding its nearest sample
    (``particle_piece``) or, where that sample is of another phase (phases mixed at the
    particle scale), to the piece of phase k whose mesh vertex lies nearest to it; a phase
    without a mesh has no pieces.

    Parameters
    ----------
    vertices : ndarray float64, shape (m, 3) [m]
    vertex_piece : ndarray int64, shape (n_phases, m)
        From :func:`~mpfluids.surface.methods.partition.smoothing.phase_pieces`.
    n_pieces : int
    positions : ndarray float64, shape (n, 3) [m]
    phase : ndarray int, shape (n,)
    particle_piece : ndarray int64, shape (n,)
        From :func:`volume_pieces` (-1: not known).
    particle_volume : float
        Rest volume of one particle [m^3].

    Returns
    -------
    ndarray float64, shape (n_pieces,)
    """
    count = np.bincount(particle_piece[particle_piece >= 0], minlength=n_pieces)[:n_pieces]
    for k in range(vertex_piece.shape[0]):
        on = np.nonzero(vertex_piece[k] >= 0)[0]
        mine = positions[(phase == k) & (particle_piece < 0)]
        if on.size == 0 or mine.shape[0] == 0:
            continue
        nearest, _ = nearest_points(vertices[on], mine)
        count += np.bincount(vertex_piece[k, on[nearest]], minlength=n_pieces)
    return count * float(particle_volume)


@nb.njit(cache=True, nogil=True)
def _phase_faces(beg, end, faces, pairs, start, out, used, new):
    """Phases [beg, end) of :func:`phase_meshes`: phase k's triangles in triangle order, facing
    out of it, into out[start[k]:start[k + 1]], numbered by the vertices they use (``new[k]``,
    ascending; ``used[k]``: which)."""
    for k in range(beg, end):  # of the phases, in chunks (for_chunks)
        j = start[k]
        for t in range(faces.shape[0]):
            if pairs[t, 0] == k:
                out[j, 0], out[j, 1], out[j, 2] = faces[t, 0], faces[t, 1], faces[t, 2]
            elif pairs[t, 1] == k:
                out[j, 0], out[j, 1], out[j, 2] = faces[t, 0], faces[t, 2], faces[t, 1]
            else:
                continue
            for r in range(3):
                used[k, faces[t, r]] = True
            j += 1
        count = 0
        for v in range(used.shape[1]):
            new[k, v] = count
            if used[k, v]:
                count += 1
        for i in range(start[k], start[k + 1]):
            for r in range(3):
                out[i, r] = new[k, out[i, r]]


def phase_meshes(vertices, faces, pairs, n_phases: int) -> list:
    """One mesh per phase from the union mesh: the triangles that border phase k, facing out of it.

    Parameters
    ----------
    vertices : ndarray float64, shape (m, 3) [m]
    faces : ndarray int64, shape (T, 3)
    pairs : ndarray int64, shape (T, 2)
        Labels each triangle separates (normal from pairs[:, 0] to pairs[:, 1]; air = n_phases).

    Returns
    -------
    list of Mesh; the vertex coordinates are copies of the shared ones (bitwise equal).
    """
    faces = np.ascontiguousarray(faces, dtype=np.int64)
    pairs = np.ascontiguousarray(pairs, dtype=np.int64)
    # (A triangle borders two labels, so at most two phases.)
    count = np.bincount(pairs[pairs < n_phases], minlength=n_phases)[:n_phases]
    start = np.concatenate(([0], np.cumsum(count))).astype(np.int64)
    out = np.empty((int(start[-1]), 3), dtype=np.int64)
    used = np.zeros((n_phases, vertices.shape[0]), dtype=np.bool_)
    new = np.empty((n_phases, vertices.shape[0]), dtype=np.int64)
    for_chunks(_phase_faces, n_phases, faces, pairs, start, out, used, new)
    return [Mesh(vertices[used[k]], out[start[k]:start[k + 1]]) if count[k] else Mesh.empty()
            for k in range(n_phases)]


@functools.lru_cache(maxsize=16)
def _calibrated(ratio: float, cell_fraction: float, centre_smoothing: float) -> float:
    return calibration.calibrate_iso("symmetric", support_ratio=ratio, cell_fraction=cell_fraction,
                                     centre_smoothing=centre_smoothing)


def _default_iso(particle_diameter: float, support_radius: float, cell_size: float, centre_smoothing: float) -> float:
    """The iso putting a resting lattice's flat free surface half a spacing beyond its top
    centres (F is the symmetric method's field of all particles at the smoothed centres)."""
    ratio = support_radius / particle_diameter
    cell_fraction = cell_size / particle_diameter
    if math.isclose(ratio, 2.0, rel_tol=1e-9):
        if math.isclose(cell_fraction, METHODS["symmetric"].cell_fraction, rel_tol=1e-9) and centre_smoothing == 0.0:
            return calibration.ISO_SYMMETRIC
        if math.isclose(cell_fraction, CELL_FRACTION, rel_tol=1e-9) and centre_smoothing == ExtractParams.centre_smoothing:
            return ISO_HALF_CELL
    return _calibrated(round(ratio, 12), round(cell_fraction, 12), float(centre_smoothing))


def partition_surfaces(positions, phase, rest_density, *, particle_diameter: float, support_radius: float,
                       cell_size: float | None = None, iso: float | None = None,
                       smoothing_iterations: int | None = None, smoothing_weight: float | None = None,
                       keep_to_grid: bool = True, relabel_rounds: int | None = None, centre_smoothing: float | None = None,
                       compute_meshes: bool = True) -> SurfaceResult:
    """Per-phase meshes that partition the fluid: shared interfaces, free surface where the particles end.

    Parameters
    ----------
    positions, phase, rest_density, particle_diameter, support_radius
        As for :func:`mpfluids.surface.extract_surfaces` (the rest densities only count the
        phases: the method does not use their values).
    cell_size : float, optional
        Grid spacing [m]; default d/2: the tetrahedra give about 3.5 times the triangles of
        marching cubes at the same spacing, so d/2 meshes about as finely as the other
        methods' d/4, and the volume, free-surface and normal accuracy hold there
        (tests/surface/test_surface_partition.py).
    iso : float in (0, 1), optional
        Level of the all-phase colour field F where the fluid ends [dimensionless]; default
        calibrated for the smoothed centres (a flat free surface at the outermost particles
        + d/2).
    smoothing_iterations : int >= 0, optional
        Laplacian steps on the union mesh, each phase's volume restored after them
        (:func:`~mpfluids.surface.methods.partition.smoothing.smooth_partition`); 0 leaves the contour.
        Default 10 (d / 2 / cell_size)^2, the same smoothing length (it grows as
        sqrt(iterations * weight) cells) at every cell size: with the default weight it damps
        wavelengths up to about 3 d (the lattice terraces) and flattens a wave of 12 d by
        about 20%.
    smoothing_weight : float in (0, 1]
        Step size of the Laplacian steps; default ``ExtractParams``' (0.75).
    keep_to_grid : bool
        Keep every vertex of the final mesh on its grid edge
        (:class:`~mpfluids.surface.methods.partition.multilabel.GridConstraints`): the meshes
        cannot self-intersect. Default True. False: the freely smoothed mesh itself
        (vertices anywhere: smooth, but the volume step folds thin sheets and spray, 2-6% of
        the faces of a splashing frame; tests/surface/test_mesh_validity.py).
    relabel_rounds : int >= 0, optional
        With ``keep_to_grid``: most rounds before the final contour in which the mesh is
        smoothed with free vertices and every sample it has moved past takes the label of
        the side it is now on (:mod:`~mpfluids.surface.methods.partition.relabel`), so that
        the final, grid-kept contour follows the smooth surface instead of the colour
        field's terraces. The rounds stop once the labels have settled (at most
        ``RELABEL_SETTLED`` of the vertex count of samples change for the first time, and at
        most ``RELABEL_SHRINK`` of the previous round's, or at most ``RELABEL_SETTLED`` for
        ``RELABEL_SETTLED_ROUNDS`` rounds in a row). Default ``ExtractParams``' (24).
    centre_smoothing : float in [0, 1], optional
        lambda of the kernel centres xbar_j = (1 - lambda) x_j + lambda xw_j (Yu & Turk's
        Eq. 24, xw_j the weighted mean of every particle within 2h) [dimensionless]; 0: the
        original positions. Default ``ExtractParams``' (0.5; docs/method.md): 1 is smoother on the committed
        frames, but its calibrated iso (0.012) lies below the narrow band's BAND_LOW.
    compute_meshes : bool
        Contour the labels (default); False returns the fields only.

    Returns
    -------
    SurfaceResult
        ``grid``, ``fields`` (psi_k, positive inside phase k: the contour before smoothing),
        ``meshes`` (one closed, outward-facing mesh per phase, interface vertices shared,
        each connected piece enclosing its particles' volume n_c d^3), ``params``,
        ``timings``, ``stats`` (``pieces``: connected volumes whose volume was restored).
    """
    t0 = time.perf_counter()
    x, ph, rest = check_particles(positions, phase, rest_density, particle_diameter, support_radius)
    n_phases = rest.shape[0]
    cell_size = CELL_FRACTION * particle_diameter if cell_size is None else cell_size
    if smoothing_weight is None:
        smoothing_weight = ExtractParams.smoothing_weight
    if centre_smoothing is None:
        centre_smoothing = ExtractParams.centre_smoothing
    if relabel_rounds is None:
        relabel_rounds = ExtractParams.relabel_rounds
    if not cell_size > 0:
        raise ValueError(f"cell_size must be positive [m], got {cell_size!r}")
    cells_per_half_d = (0.5 * particle_diameter / cell_size) ** 2
    if smoothing_iterations is None:
        smoothing_iterations = int(round(SMOOTHING_ITERATIONS_HALF_CELL * cells_per_half_d))
    kept_iterations = max(1, int(round(KEPT_ITERATIONS_HALF_CELL * cells_per_half_d)))
    specs = ExtractParams.specs()
    relabel_rounds = specs["relabel_rounds"].check(relabel_rounds, where="partition_surfaces")
    centre_smoothing = specs["centre_smoothing"].check(centre_smoothing, where="partition_surfaces")
    smoothing_weight = specs["smoothing_weight"].check(smoothing_weight, where="partition_surfaces")
    if iso is None:
        iso = _default_iso(float(particle_diameter), float(support_radius), float(cell_size), float(centre_smoothing))
    if not 0.0 < iso < 1.0:
        raise ValueError(f"iso must lie in (0, 1) (F is about 1 inside the fluid), got {iso!r}")
    params = dict(method="partition", particle_diameter=float(particle_diameter),
                  support_radius=float(support_radius), cell_size=float(cell_size), iso=float(iso),
                  smoothing_iterations=int(smoothing_iterations), smoothing_weight=float(smoothing_weight),
                  keep_to_grid=bool(keep_to_grid), relabel_rounds=int(relabel_rounds),
                  centre_smoothing=float(centre_smoothing), band_low=BAND_LOW, band_high=BAND_HIGH)
    timings, stats = {}, {}
    t = time.perf_counter()
    volumes = particle_volumes(x, support_radius)
    timings["volumes"] = time.perf_counter() - t
    c, metric, det, extent = isotropic_kernels(x, support_radius)
    if centre_smoothing > 0:
        # (Convex combinations of the particles: the centres stay inside their bounding box.)
        c = smoothed_centres(x, support_radius=float(support_radius), lambda_=float(centre_smoothing))
    timings["kernels"] = time.perf_counter() - t
    t = time.perf_counter()
    grid = Grid.covering(*bounding_box(x), float(cell_size), float(support_radius) + float(cell_size))
    phi = []
    for k in range(n_phases):
        sel = ph == k
        st = {}
        phi.append(splat_narrow(grid, c[sel], metric[sel], det[sel], extent[sel], volumes[sel], hi_level=BAND_LOW,
                              hi_thr=BAND_HIGH, hi_fill=1.0, sparse=True, stats=st))
        stats[f"phase_{k}"] = st
    fields = _psi_fields(phi, float(iso))
    timings["fields"] = time.perf_counter() - t
    meshes = []
    if compute_meshes:
        rounds = int(relabel_rounds) if keep_to_grid else 0
        stats["relabelled"], stats["relabelled_first_time"], stats["relabel_vertices"] = [], [], []
        ever_changed = np.zeros(int(np.prod(grid.shape)), dtype=bool)  # by sample
        settled = False
        last_first_time = np.inf  # (the first round has no ratio: its count alone decides)
        rounds_below = 0  # (consecutive rounds at or below RELABEL_SETTLED)
        contour, changed = None, None
        nearest = nearest_samples(grid, x)
        volume_floor = VOLUME_FLOOR * float(particle_diameter) ** 3
        for r in range(rounds + 1):
            t = time.perf_counter()
            # After a relabel round only the blocks holding a changed sample are contoured again.
            contour = multilabel_contour(phi, iso=float(iso), previous=contour, changed=changed)
            pairs = contour.pairs
            vertices, faces, vertex_keys = weld(contour.keys, contour.coords, return_keys=True)
            timings["marching"] = timings.get("marching", 0.0) + time.perf_counter() - t
            t = time.perf_counter()
            if r:
                fields = _psi_fields(phi, float(iso))
            # (Shared by the grid-kept smoothing of the last contour; made in a thread of its own
            # beside the pieces, which it does not depend on.)
            topology = (beside(mesh_topology, faces, pairs, vertices.shape[0])
                        if smoothing_iterations > 0 and faces.shape[0] else None)
            regions, piece_phase, vertex_piece, particle_piece = volume_pieces(
                fields, vertex_keys, *phase_pieces(faces, pairs, vertices.shape[0], n_phases), x, ph, nearest)
            target = piece_volumes(vertices, vertex_piece, piece_phase.shape[0], x, ph, particle_piece,
                                   float(particle_diameter) ** 3)
            # A piece no particle is nearest to (a sliver where phases mix) keeps its contour volume.
            empty = target == 0
            if empty.any():
                target[empty] = region_volumes(vertices, faces, regions, piece_phase.shape[0], only=empty)[empty]
            topology = topology.result() if topology is not None else None
            smoothed = smooth_partition(
                vertices, faces, pairs, n_phases, iterations=smoothing_iterations, weight=smoothing_weight,
                max_step=0.25 * float(cell_size), regions=regions, target=target, volume_rounds=8,
                volume_floor=volume_floor, topology=topology, junction_steps=JUNCTION_STEPS)
            timings["smoothing"] = timings.get("smoothing", 0.0) + time.perf_counter() - t
            if r < rounds and not settled:
                # The labels follow the freely smoothed surface; the next contour is kept to the grid.
                t = time.perf_counter()
                samples, labels = swept_samples(phi, float(iso), vertex_keys, smoothed, grid)
                relabelled_phi, changed = relabelled(phi, float(iso), samples, labels)
                # Samples by the surface flip back and forth from round to round: only a sample
                # changing for the first time shows that the labels are still moving.
                first_time = changed[~ever_changed[changed]]
                ever_changed[changed] = True
                stats["relabelled"].append(int(changed.size))
                stats["relabelled_first_time"].append(int(first_time.size))
                stats["relabel_vertices"].append(int(vertices.shape[0]))
                timings["relabel"] = timings.get("relabel", 0.0) + time.perf_counter() - t
                # Once the labels have settled, the next contour is the final one.
                below = first_time.size <= RELABEL_SETTLED * vertices.shape[0]
                rounds_below = rounds_below + 1 if below else 0
                settled = below and (first_time.size <= RELABEL_SHRINK * last_first_time
                                     or rounds_below >= RELABEL_SETTLED_ROUNDS)
                last_first_time = first_time.size
                if changed.size:
                    phi = relabelled_phi
                    continue
            if keep_to_grid and smoothing_iterations > 0:
                # The grid-kept mesh nearest the smooth one, then a few Laplacian steps against
                # the facets that the fit leaves where edges run nearly along the surface.
                t = time.perf_counter()
                smoothed = smooth_partition(
                    vertices, faces, pairs, n_phases, iterations=kept_iterations, weight=smoothing_weight,
                    max_step=0.25 * float(cell_size), regions=regions, target=target,
                    volume_floor=volume_floor,
                    volume_rounds=VOLUME_ROUNDS_KEPT, constraints=grid_constraints(vertices, vertex_keys, grid),
                    surface=smoothed, topology=topology)
                timings["smoothing"] += time.perf_counter() - t
                # psi as the metrics read it: crossing zero at the mesh's vertices.
                fields = fields_through(fields, smoothed, vertex_keys, grid)
            vertices = smoothed
            break
        stats["pieces"] = int(piece_phase.shape[0])
        t = time.perf_counter()
        meshes = phase_meshes(vertices, faces, pairs, n_phases)
        timings["meshes"] = time.perf_counter() - t
        stats["union_mesh"] = dict(vertices=int(vertices.shape[0]), triangles=int(faces.shape[0]))
    timings["total"] = time.perf_counter() - t0
    return SurfaceResult(method="partition", grid=grid, fields=fields, meshes=meshes, params=params,
                         timings=timings, stats=stats)


def extract(positions, phase, rest_density, p: dict, *, compute_meshes: bool = True) -> SurfaceResult:
    """The ``partition`` method in the methods' protocol (checked particles and the resolved
    parameters in, a SurfaceResult out): :func:`partition_surfaces` with ``p``'s values (its
    own defaults where they are None)."""
    return partition_surfaces(positions, phase, rest_density, particle_diameter=p["particle_diameter"],
                              support_radius=p["support_radius"], cell_size=p["cell_size"], iso=p["iso"],
                              smoothing_iterations=p["smoothing_iterations"], smoothing_weight=p["smoothing_weight"],
                              keep_to_grid=p["keep_to_grid"], relabel_rounds=p["relabel_rounds"],
                              centre_smoothing=p["centre_smoothing"], compute_meshes=compute_meshes)
