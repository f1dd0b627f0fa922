"""Stage ``extract``: one particle frame -> one closed mesh per phase (+ the grid fields).

:func:`extract_frame` is the one implementation of "frame -> mesh files": the workflow's
``extract`` rule (through :func:`extract_frame_files`, ``<dir>/phase_<k>.ply`` +
``fields.npz``) and ``mpfluids extract`` (through
:func:`mpfluids.pipeline.sequence.extract_sequence`, ``<out>/<phase>_<frame:04d>.<fmt>``)
both call it, with the same mesh writer and PLY header comment, so the two write
bitwise-identical meshes for the same frame and parameters. Particles lost from the
container (outside by more than d/2, or far beyond an open rim) are left out first: a
leaked particle would stretch the sampling grid to wherever it fell (the health metrics
count them).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path

from ..io.atomic import atomic_dir, atomic_file
from ..io.fields import save_fields
from ..io.formats import PARTICLE_ATTRIBUTES
from ..io.mesh import write_mesh
from ..io.particles import from_z_up
from ..metrics.health import drop_lost_particles
from ..surface import ExtractParams, extract_surfaces
from ..surface.colour_field import particle_volumes

# Imported where used, so that a plain extraction (the command's common case) starts without
# them: h5py (extract_frame_files), the normal and attribute kernels, the post-processing
# (scipy.sparse, and PyVista for decimation).

__all__ = ["surfaces_of_frame", "extract_frame", "FrameOutput", "extract_frame_files", "ExtractSummary",
           "mesh_comment"]



def surfaces_of_frame(frame, *, method: str, params: ExtractParams | None = None, container=None):
    """Extract every phase's surface of one frame, lost particles left out.

    Parameters
    ----------
    frame : mpfluids.io.frame.ParticleFrame
        Positions [m], phase indices, rest densities [kg/m^3], particle diameter and
        support radius [m].
    method : str
        A name of :data:`mpfluids.surface.METHODS`.
    params : ExtractParams, optional
        Extraction parameters (defaults when omitted).
    container : Container, optional
        Particles lost from it are dropped first (see :func:`mpfluids.metrics.health.drop_lost_particles`).

    Returns
    -------
    result : mpfluids.surface.SurfaceResult
    n_lost : int
    frame : ParticleFrame
        The frame that was extracted (without the lost particles).
    """
    frame, n_lost = drop_lost_particles(frame, container) if container is not None else (frame, 0)
    res = extract_surfaces(frame.positions, frame.phase, frame.rest_density, method=method,
                           particle_diameter=frame.particle_diameter, support_radius=frame.support_radius,
                           params=params or ExtractParams())
    return res, n_lost, frame


def mesh_comment(method: str, k: int, name: str, time: float) -> str:
    """The PLY header comment of phase ``k``'s mesh (one wording for the CLI and the workflow)."""
    return f"mpfluids method={method} phase={k} ({name}) t={time:g}"


def _input_axes(vectors, up: str):
    return vectors if up == "z" else from_z_up(vectors, up)  # z up: no copy


def _phase_attributes(frame, sel, verts, names, volumes, up):
    from ..surface.attributes import interpolate_attribute

    out = {}
    for name in names:
        values = getattr(frame, PARTICLE_ATTRIBUTES[name])
        a = interpolate_attribute(verts, frame.positions[sel], values[sel], support_radius=frame.support_radius,
                                  volumes=volumes[sel])
        out[name] = _input_axes(a, up) if a.ndim == 2 else a
    return out


@dataclass
class FrameOutput:
    """What :func:`extract_frame` wrote for one frame.

    Attributes
    ----------
    result : mpfluids.surface.SurfaceResult
        The extraction (meshes before post-processing, fields, grid, timings).
    frame : ParticleFrame
        The frame extracted (without the lost particles).
    n_lost : int
        Particles left out.
    phase_names : list of str
    files : list of Path
        One mesh file per phase.
    triangles : list of int
        Triangles per phase as written.
    volume_changes : list of float
        Relative volume change per phase of smoothing and decimation together (0 without them).
    """

    result: object
    frame: object
    n_lost: int
    phase_names: list
    files: list
    triangles: list = field(default_factory=list)
    volume_changes: list = field(default_factory=list)


def extract_frame(frame, mesh_paths, *, method: str, params: ExtractParams | None = None, container=None,
                  fields_path=None, normals: bool = False, attributes=(), smooth_iterations: int = 0,
                  decimate: float | None = None, up: str = "z") -> FrameOutput:
    """One frame -> one mesh file per phase (any format of :data:`mpfluids.io.formats.MESH_FORMATS`).

    Each file is written atomically; the PLY header comment is :func:`mesh_comment`.

    Parameters
    ----------
    frame : ParticleFrame
        Positions [m] in our z-up frame, phases, rest densities, particle diameter and support radius [m].
    mesh_paths : callable or sequence of path
        ``mesh_paths(k, name) -> path`` for phase ``k`` named ``name``, or one path per phase.
    method : str
        A name of :data:`mpfluids.surface.METHODS`.
    params : ExtractParams, optional
    container : Container, optional
        Particles lost from it are left out.
    fields_path : path, optional
        Also write the per-phase implicit functions there (``.npz``, for ``mpfluids measure``).
    normals : bool
        Vertex normals from the field's gradient (outward).
    attributes : sequence of str
        Names of :data:`~mpfluids.io.formats.PARTICLE_ATTRIBUTES` interpolated onto the vertices (SPH, Shepard-normalised).
    smooth_iterations : int
        Volume-preserving Taubin smoothing iterations (0 = off).
    decimate : float in (0, 1), optional
        Fraction of triangles removed by quadric decimation.
    up : {"z", "y"}
        The input's up axis: vertices, normals and vector attributes are written in it.

    Returns
    -------
    FrameOutput
    """
    res, n_lost, frame = surfaces_of_frame(frame, method=method, params=params, container=container)
    if fields_path is not None and res.parts:
        # (Before any file of this frame is written.)
        raise ValueError(
            f"{fields_path}: not written: the frame at t = {frame.time:g} s was extracted in {len(res.parts)} "
            "independent groups of particles, each on a grid of its own, because one grid over them all would "
            f"need more than memory_budget_gib = {(params or ExtractParams()).memory_budget_gib:g}; the fields are "
            "written on one grid: leave out the fields, raise memory_budget_gib, or leave the far particles out")
    names = list(frame.phase_names or [f"phase_{k}" for k in range(res.n_phases)])
    paths = [Path(mesh_paths(k, n) if callable(mesh_paths) else mesh_paths[k]) for k, n in enumerate(names)]
    volumes = particle_volumes(frame.positions, frame.support_radius) if attributes else None
    out = FrameOutput(result=res, frame=frame, n_lost=int(n_lost), phase_names=names, files=paths)
    if smooth_iterations or decimate:
        from ..surface.postprocess import decimate_mesh, smooth_mesh
    if normals:
        from ..surface.attributes import result_normals
    for k, (name, mesh, path) in enumerate(zip(names, res.meshes, paths)):
        v, f = mesh.vertices, mesh.faces
        change = 0.0
        if smooth_iterations and f.shape[0]:
            v, c = smooth_mesh(v, f, iterations=smooth_iterations)
            change = (1 + change) * (1 + c) - 1
        if decimate and f.shape[0]:
            v, f, c = decimate_mesh(v, f, target_reduction=decimate)
            change = (1 + change) * (1 + c) - 1
        nrm = _input_axes(result_normals(res, k, v, faces=f), up) if normals else None
        sel = frame.phase == k
        attrs = _phase_attributes(frame, sel, v, attributes, volumes, up) \
            if attributes and v.shape[0] and sel.any() else None
        write_mesh(path, _input_axes(v, up), f, normals=nrm, attributes=attrs,
                   comment=mesh_comment(method, k, name, frame.time))
        out.triangles.append(int(f.shape[0]))
        out.volume_changes.append(float(change))
    if fields_path is not None:
        with atomic_file(fields_path) as tmp:
            save_fields(tmp, res.inside, res.grid, method=method, time=frame.time)
    return out


@dataclass
class ExtractSummary:
    """What :func:`extract_frame_files` did: for the command's and the rule's log."""

    particles: str
    frame: int
    time: float
    n_particles: int
    n_lost: int
    method: str
    grid_shape: tuple
    cell_size: float
    triangles: list
    phase_names: list
    files: list
    timings: dict

    def lines(self) -> list[str]:
        nx, ny, nz = self.grid_shape
        out = [f"{self.particles} frame {self.frame} (t = {self.time:g} s): {self.n_particles} particles "
               f"({self.n_lost} left out: outside the container, or above its open rim by more than a quarter "
               f"of its size), method {self.method}, grid {nx}x{ny}x{nz} cells of "
               f"{self.cell_size:g} m"]
        for k, (name, tri, path) in enumerate(zip(self.phase_names, self.triangles, self.files)):
            out.append(f"  phase {k} ({name}): {tri} triangles -> {path}")
        t = self.timings
        out.append(f"  time: {t.get('total', 0.0):.2f} s (kernels {t.get('kernels', 0.0):.2f}, fields "
                   f"{t.get('fields', 0.0):.2f}, marching {t.get('marching', 0.0):.2f})")
        return out


def extract_frame_files(particles, out_dir, *, frame: int | None = None, method: str,
                        params: ExtractParams | None = None, write_fields: bool = True,
                        drop_lost_particles: bool = True, particle_diameter: float | None = None,
                        support_radius: float | None = None) -> ExtractSummary:
    """One H5Part frame -> ``out_dir/phase_<k>.ply`` (+ ``fields.npz``), written atomically.

    Parameters
    ----------
    particles : path
        H5Part file (``mpfluids simulate`` output, or any file with ``Step#K`` groups).
    out_dir : path
        Directory created complete or not at all (its previous content is replaced).
    frame : int, optional
        Frame index, negative from the end; default the last frame.
    method : str
        A name of :data:`mpfluids.surface.METHODS`.
    params : ExtractParams, optional
    write_fields : bool
        Also write ``fields.npz`` (the per-phase implicit functions), which ``measure`` needs.
    drop_lost_particles : bool
        Leave out particles lost from the scene's container (when the file holds a scene).
    particle_diameter, support_radius : float, optional
        Override the file's values [m].

    Returns
    -------
    ExtractSummary
    """
    from ..io.h5part import frame_count, read_container, read_frame

    fr = read_frame(particles, frame)
    if particle_diameter or support_radius:
        fr = replace(fr, particle_diameter=float(particle_diameter or fr.particle_diameter),
                     support_radius=float(support_radius or fr.support_radius))
    container = read_container(particles) if drop_lost_particles else None
    out_dir = Path(out_dir)
    with atomic_dir(out_dir) as tmp:
        out = extract_frame(fr, lambda k, name: tmp / f"phase_{k}.ply", method=method, params=params,
                            container=container, fields_path=tmp / "fields.npz" if write_fields else None)
    res = out.result
    n_frames = frame_count(particles)
    frame_index = (n_frames - 1) if frame is None else (frame + n_frames if frame < 0 else frame)
    return ExtractSummary(particles=str(particles), frame=frame_index, time=fr.time,
                          n_particles=int(out.frame.positions.shape[0]), n_lost=out.n_lost, method=method,
                          grid_shape=tuple(res.grid.shape), cell_size=float(res.grid.spacing),
                          triangles=out.triangles, phase_names=out.phase_names,
                          files=[out_dir / p.name for p in out.files], timings=dict(res.timings))
