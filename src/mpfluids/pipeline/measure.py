"""The measure stage, file to file: particle frames, extraction directories -> measures, tables.

Files (under ``results/measure/``):

- ``frames/{scene}/{method}/{frame}.json`` and ``{frame}.section.npz``:
  :func:`measure_frame_files` (one extraction; the cut-away labels);
- ``health/{scene}.csv``: :func:`write_health`;
- ``density_contrast.csv``: :func:`write_density_contrast`;
- ``iso_sweep.csv``: :func:`write_iso_sweep` (the baselines' gap and overlap against iso);
- :func:`combine` -> ``interface.csv``, ``surfaces.csv``, ``phases.csv``, ``health.csv``,
  ``summary.csv`` (the numbers the report quotes) and ``metrics.nc``
  (:mod:`mpfluids.metrics.summary`).

Every output is written atomically.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import h5py
import numpy as np
import pandas as pd

from ..io.atomic import atomic_file
from ..io.fields import load_fields
from ..io.h5part import frame_count, read_container, read_frame
from ..io.mesh import read_ply
from ..kernels import lattice_number_density
from ..metrics.defects import pair_label, section_labels
from ..metrics.density_contrast import density_profile
from ..metrics.extraction import measure_extraction
from ..metrics.health import frame_health, drop_lost_particles, flat_interfaces
from ..metrics.iso_sweep import SWEEP_METHODS, best_iso, flat_lattice, iso_sweep, sweep_isos
from ..metrics.params import MeasureParams
from ..metrics.summary import metrics_dataset, summarise, sweep_summary, tidy_tables
from ..surface import Mesh, default_iso

__all__ = ["particle_masses", "read_frame_inside", "read_phase_meshes", "measure_frame_files",
           "health_table", "write_health", "write_density_contrast", "SWEEP_ISOS", "write_iso_sweep", "combine"]


def particle_masses(h5path, frame) -> np.ndarray:
    """Particle mass of each phase [kg], float64 shape (n_phases,).

    From the file's ``mass`` attribute; for a foreign file without one, the masses
    ``mpfluids simulate`` would give (rho0 / lattice number density).

    Parameters
    ----------
    h5path : path-like
    frame : mpfluids.io.frame.ParticleFrame
        A frame of that file (rest densities, d and h).

    Returns
    -------
    float64 ndarray, shape (n_phases,)
        [kg].
    """
    with h5py.File(h5path, "r") as f:
        mass = f.attrs.get("mass")
    if mass is None:
        mass = np.asarray(frame.rest_density, float) / lattice_number_density(frame.particle_diameter,
                                                                              frame.support_radius)
    return np.atleast_1d(np.asarray(mass, dtype=np.float64))


def read_frame_inside(h5path, frame: int):
    """One frame without the particles lost from the scene's container.

    Parameters
    ----------
    h5path : path-like
        H5Part file.
    frame : int
        Frame index.

    Returns
    -------
    frame : mpfluids.io.frame.ParticleFrame
    n_lost : int
        Particles left out (:func:`mpfluids.metrics.health.drop_lost_particles`); 0 without a scene.
    container : container or None
        The scene's (:func:`mpfluids.io.h5part.read_container`).
    """
    container = read_container(h5path)
    fr = read_frame(h5path, frame)
    if container is None:
        return fr, 0, None
    fr, n_lost = drop_lost_particles(fr, container)
    return fr, n_lost, container


def read_phase_meshes(extract_dir, n_phases: int) -> list:
    """``phase_<k>.ply`` of an extraction directory, k = 0 .. n_phases - 1, as Meshes.

    Parameters
    ----------
    extract_dir : path-like
    n_phases : int

    Returns
    -------
    list of mpfluids.surface.Mesh
        Vertices float64 (m, 3) [m], faces int64 (f, 3).
    """
    out = []
    for k in range(n_phases):
        v, f = read_ply(Path(extract_dir) / f"phase_{k}.ply")
        out.append(Mesh(np.asarray(v, dtype=np.float64), np.asarray(f, dtype=np.int64)))
    return out


def _clean(obj):
    """JSON-ready: numpy scalars to Python, NaN and inf to None."""
    if isinstance(obj, dict):
        return {k: _clean(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_clean(v) for v in obj]
    if isinstance(obj, (np.floating, float)):
        return None if not math.isfinite(float(obj)) else float(obj)
    if isinstance(obj, np.integer):
        return int(obj)
    return obj


def _add_flat_areas(pairs, frame, container):
    """Beside each pair's interface area, that of a flat interface across the container where the
    layered state puts it (``flat_area`` [m^2], ``interface_height`` [m]; nan for a pair that is not
    adjacent in density, or without a container) and their ratio (issue 24: an emulsion has many
    times the flat area)."""
    flat = {}
    if container is not None and frame.positions.shape[0]:
        for a, b, z in flat_interfaces(frame.positions[:, 2], frame.phase, frame.rest_density):
            flat[pair_label(a, b)] = (z, float(container.cross_section_area(np.array([z]))[0]))
    for r in pairs:
        z, area = flat.get(r["pair"], (np.nan, np.nan))
        r["interface_height"] = z
        r["flat_area"] = area
        r["interface_area_ratio"] = r["interface_area"] / area if area > 0 else np.nan


def measure_frame_files(h5path, extract_dir, out_json, out_section, *, scene: str, method: str, frame: int,
                        params: MeasureParams = MeasureParams()) -> dict:
    """Measure one extraction directory (``phase_<k>.ply`` + ``fields.npz``) against its frame.

    Particles lost from the container are left out, as the extract stage leaves them out.
    The cut-away is the grid plane nearest the container's middle in y.

    Parameters
    ----------
    h5path : path-like
        The H5Part file the extraction came from.
    extract_dir : path-like
        The extraction directory.
    out_json, out_section : path-like
        Measures (JSON: ``key``, ``surface``, ``pairs``, ``phases``) and cut-away labels (.npz).
    scene, method : str
        Stored in every row.
    frame : int
        Frame index in ``h5path``.
    params : MeasureParams

    Returns
    -------
    dict
        The JSON document.
    """
    fr, n_lost, container = read_frame_inside(h5path, frame)
    mass = particle_masses(h5path, fr)
    inside, grid, _ = load_fields(Path(extract_dir) / "fields.npz")
    meshes = read_phase_meshes(extract_dir, fr.n_phases)
    m = measure_extraction(fr, inside, grid, meshes, method=method, mass=mass, params=params, container=container)
    m["surface"]["particles_dropped"] = n_lost
    _add_flat_areas(m["pairs"], fr, container)
    lo, hi = container.bounds() if container is not None else (fr.positions.min(axis=0), fr.positions.max(axis=0))
    y_mid = 0.5 * (float(np.asarray(lo)[1]) + float(np.asarray(hi)[1]))
    labels, extent = section_labels(inside, m["fluid"], grid, axis=1, position=y_mid, region=m["region"])
    key = dict(scene=scene, method=method, frame=int(frame))
    doc = dict(key=key, surface={**key, **m["surface"]},
               pairs=[{**key, "time": fr.time, **r} for r in m["pairs"]],
               phases=[{**key, "time": fr.time, **r} for r in m["phases"]])
    with atomic_file(out_json) as tmp:
        Path(tmp).write_text(json.dumps(_clean(doc), indent=1))
    colours = fr.phase_colours if fr.phase_colours is not None else np.full((fr.n_phases, 3), 0.5)
    with atomic_file(out_section) as tmp:
        np.savez_compressed(tmp, labels=labels, extent=np.asarray(extent), y=np.float64(y_mid),
                            colors=np.asarray(colours), names=np.asarray(fr.phase_names), time=np.float64(fr.time))
    return doc


def health_table(h5path, container=None) -> pd.DataFrame:
    """Health of every frame of an H5Part file (:func:`mpfluids.metrics.health.frame_health`).

    Parameters
    ----------
    h5path : path-like
        H5Part file written by ``mpfluids simulate`` (with the ``mass`` attribute).
    container : container, optional
        Default: the scene's (:func:`mpfluids.io.h5part.read_container`).

    Returns
    -------
    pandas.DataFrame
        A row per (frame, phase): frame and the columns of ``frame_health``.
    """
    with h5py.File(h5path, "r") as f:
        mass = np.atleast_1d(np.asarray(f.attrs["mass"], dtype=np.float64))
    if container is None:
        container = read_container(h5path)
    rows = [dict(frame=k, **r) for k in range(frame_count(h5path))
            for r in frame_health(read_frame(h5path, k), container, mass)]
    return pd.DataFrame(rows)


def write_health(h5path, out_csv, *, scene: str) -> pd.DataFrame:
    """:func:`health_table` with a ``scene`` column -> CSV.

    Parameters
    ----------
    h5path, out_csv : path-like
    scene : str
        Stored in the first column.

    Returns
    -------
    pandas.DataFrame
        The table written.
    """
    df = health_table(h5path)
    df.insert(0, "scene", scene)
    with atomic_file(out_csv) as tmp:
        df.to_csv(tmp, index=False)
    return df


def write_density_contrast(out_csv, *, rest_density=(1000.0, 200.0)) -> pd.DataFrame:
    """The two-layer lattice's density profile (paper Figure 2) -> CSV; returns the table.

    Parameters
    ----------
    out_csv : path-like
    rest_density : (float, float)
        (heavy, light) [kg/m^3].

    Returns
    -------
    pandas.DataFrame
        The table written.
    """
    df = density_profile(rest_density=rest_density)
    with atomic_file(out_csv) as tmp:
        df.to_csv(tmp, index=False)
    return df


#: Iso values of the pipeline's sweep: log-spaced over the whole range, denser where the
#: symmetric field of two touching phases crosses (about 0.5 at the interface).
SWEEP_ISOS = np.unique(np.round(np.concatenate([sweep_isos(11), np.linspace(0.46, 0.58, 4)]), 4))


def write_iso_sweep(frame_h5, out_csv, *, methods=SWEEP_METHODS, isos=SWEEP_ISOS, free_surface_margin: float = 1.0,
                    lattice_counts=(16, 16, 12)) -> pd.DataFrame:
    """Iso sweep of the per-phase baselines on the flat lattice interface and on one realistic frame -> CSV.

    Parameters
    ----------
    frame_h5 : path-like
        An H5Part file with a two- or more-phase frame (its first frame is used; particles
        outside the stored container are left out).
    out_csv : path-like
    methods : sequence of str
        Of :data:`mpfluids.metrics.iso_sweep.SWEEP_METHODS`.
    isos : array_like
        Iso values [1].
    free_surface_margin : float
        [support radii h], as the measure stage's.
    lattice_counts : sequence of 3 int
        Sites of the flat lattice (:func:`mpfluids.metrics.iso_sweep.flat_lattice`, d = 0.1 m, h = 2d).

    Returns
    -------
    pandas.DataFrame
        case ("lattice" or "frame"), case_name, method, iso, gap_d, overlap_d, free_surface_d,
        interface_area, default_iso (the surface stage's current default), best (the rule's choice).
    """
    d_l = 0.1
    pos, ph, area = flat_lattice(lattice_counts, particle_diameter=d_l)
    fr, _, _ = read_frame_inside(frame_h5, 0)
    cases = [("lattice", f"flat lattice {'x'.join(str(c) for c in lattice_counts)}, jitter 0.1 d", pos, ph,
              np.array([1000.0, 200.0]), d_l, 2 * d_l, area),
             ("frame", f"{Path(frame_h5).stem} t = {fr.time:.2f} s", fr.positions, fr.phase, fr.rest_density,
              fr.particle_diameter, fr.support_radius, None)]
    rows = []
    for case, name, x, p, rest, d, h, a in cases:
        for m in methods:
            sweep = iso_sweep(x, p, rest, method=m, particle_diameter=d, support_radius=h, isos=isos,
                              free_surface_margin=free_surface_margin * h, interface_area=a)
            best = best_iso(sweep)["iso"]
            iso0 = default_iso(m, particle_diameter=d, support_radius=h)
            rows += [dict(case=case, case_name=name, method=m, **r, default_iso=iso0, best=r["iso"] == best)
                     for r in sweep]
    df = pd.DataFrame(rows)
    with atomic_file(out_csv) as tmp:
        df.to_csv(tmp, index=False)
    return df


def combine(frame_jsons, health_csvs, contrast_csv, out_dir, *, sweep_csv=None) -> dict:
    """Tidy tables, summary and netCDF from the per-job files.

    Parameters
    ----------
    frame_jsons : iterable of path-like
        :func:`measure_frame_files` documents.
    health_csvs : iterable of path-like
        :func:`write_health` tables.
    contrast_csv : path-like
        :func:`write_density_contrast` table.
    out_dir : path-like
        Where ``{interface,phases,surfaces,health,summary}.csv`` and ``metrics.nc`` go.
    sweep_csv : path-like, optional
        :func:`write_iso_sweep` table; its minima join the summary
        (:func:`mpfluids.metrics.summary.sweep_summary`).

    Returns
    -------
    dict
        Those tables as DataFrames, and ``dataset`` (xarray.Dataset).
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    tables = tidy_tables(json.loads(Path(p).read_text()) for p in frame_jsons)
    tables["health"] = pd.concat([pd.read_csv(p) for p in health_csvs], ignore_index=True)
    tables["summary"] = summarise(tables["surfaces"], tables["phases"], tables["health"], pd.read_csv(contrast_csv),
                                   tables["interface"])
    if sweep_csv is not None:
        tables["summary"] = pd.concat([tables["summary"], sweep_summary(pd.read_csv(sweep_csv))], ignore_index=True)
    for name, df in tables.items():
        with atomic_file(out_dir / f"{name}.csv") as tmp:
            df.to_csv(tmp, index=False)
    ds = metrics_dataset(tables["interface"], tables["surfaces"], tables["health"])
    with atomic_file(out_dir / "metrics.nc") as tmp:
        ds.to_netcdf(tmp, engine="h5netcdf")
    tables["dataset"] = ds
    return tables
