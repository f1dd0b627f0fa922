"""Stage ``extract``: one particle frame -> one closed mesh per phase (+ the grid fields).

:func:`extract_frame_files` is what ``mpfluids extract`` and the workflow's ``extract``
rule both run, so the two write bitwise-identical files for the same frame and
parameters. Particles lost from the container (outside by more than d/2, or far beyond
an open rim) are left out first: a leaked particle would stretch the sampling grid to
wherever it fell (the health metrics count them).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

from ..io.atomic import atomic_dir
from ..io.fields import save_fields
from ..io.h5part import frame_count, read_container, read_frame
from ..io.mesh import write_ply
from ..metrics.health import drop_lost_particles
from ..surface import ExtractParams, extract_surfaces

__all__ = ["surfaces_of_frame", "extract_frame_files", "ExtractSummary", "mesh_comment"]


def surfaces_of_frame(frame, *, method: str, params: ExtractParams | None = None, container=None):
    """Extract every phase's surface of one frame, lost particles left out.

    Parameters
    ----------
    frame : mpfluids.io.h5part.ParticleFrame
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
               f"({self.n_lost} lost ones left out), method {self.method}, grid {nx}x{ny}x{nz} cells of "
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
    fr = read_frame(particles, frame)
    if particle_diameter or support_radius:
        fr = replace(fr, particle_diameter=float(particle_diameter or fr.particle_diameter),
                     support_radius=float(support_radius or fr.support_radius))
    container = read_container(particles) if drop_lost_particles else None
    res, n_lost, fr_used = surfaces_of_frame(fr, method=method, params=params, container=container)
    names = list(fr.phase_names or [f"phase_{k}" for k in range(res.n_phases)])
    out_dir = Path(out_dir)
    files = []
    with atomic_dir(out_dir) as tmp:
        for k, mesh in enumerate(res.meshes):
            write_ply(tmp / f"phase_{k}.ply", mesh.vertices, mesh.faces,
                      comment=mesh_comment(method, k, names[k], fr.time))
            files.append(out_dir / f"phase_{k}.ply")
        if write_fields:
            save_fields(tmp / "fields.npz", res.inside, res.grid, method=method, time=fr.time)
    n_frames = frame_count(particles)
    frame_index = (n_frames - 1) if frame is None else (frame + n_frames if frame < 0 else frame)
    return ExtractSummary(particles=str(particles), frame=frame_index, time=fr.time,
                          n_particles=int(fr_used.positions.shape[0]), n_lost=n_lost, method=method,
                          grid_shape=tuple(res.grid.shape), cell_size=float(res.grid.spacing),
                          triangles=res.triangle_counts(), phase_names=names, files=files,
                          timings=dict(res.timings))
