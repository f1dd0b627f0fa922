"""File-level measure stage: per-job measures -> tidy CSV tables, an xarray Dataset and a summary.

Pipeline files (under ``results/measure/``):

- ``frames/{scene}/{method}/{frame}.json``: :func:`measure_frame_files` (one extraction),
  with ``{frame}.section.npz`` (the cut-away labels).
- ``health/{scene}.csv``: :func:`mpfluids.metrics.simulation.health_table`.
- ``density_contrast.csv``: :func:`mpfluids.metrics.density_contrast.density_profile`.
- :func:`combine` -> ``interface.csv`` (scene, method, frame, pair), ``surfaces.csv``
  (scene, method, frame), ``phases.csv`` (scene, method, frame, phase), ``health.csv``
  (scene, frame, phase), ``summary.csv`` (scene, method, quantity, value: the numbers the
  report quotes) and ``metrics.nc`` (dimensions scene, method, frame, pair; plus the
  health variables over scene, step, phase).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

__all__ = ["measure_frame_files", "write_health", "write_density_contrast", "combine", "summarise",
           "scene_container", "SUMMARY_QUANTITIES"]


def scene_container(h5path):
    """The container of the scene stored in an H5Part file written by ``mpfluids simulate``
    (None for a particle file without a scene)."""
    import h5py
    import yaml

    from ..containers import make_container

    with h5py.File(h5path, "r") as f:
        if "scene" not in f.attrs:
            return None
        text = f.attrs["scene"]
    if isinstance(text, bytes):
        text = text.decode()
    return make_container(yaml.safe_load(text)["container"])


def _clean(obj):
    if isinstance(obj, dict):
        return {k: _clean(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_clean(v) for v in obj]
    if isinstance(obj, (np.floating, float)):
        return None if not math.isfinite(float(obj)) else float(obj)
    if isinstance(obj, np.integer):
        return int(obj)
    return obj


def measure_frame_files(h5path, extract_dir, out_json, out_section, *, scene: str, method: str, frame: int,
                        margin_factor: float = 1.0) -> dict:
    """Measure one extraction directory (``phase_<k>.ply`` + ``fields.npz``) against its frame.

    The free-surface margin is ``margin_factor`` * h. Both outputs are written atomically.
    """
    import h5py

    from ..io.atomic import atomic_file
    from ..io.fields import load_fields
    from ..io.h5part import read_frame
    from ..io.mesh import read_ply
    from .surfaces import measure_extraction, section_labels

    from .simulation import keep_inside

    container = scene_container(h5path)
    fr, n_lost = read_frame(h5path, frame), 0
    if container is not None:
        fr, n_lost = keep_inside(fr, container)
    with h5py.File(h5path, "r") as f:
        mass = f.attrs.get("mass")
    if mass is None:  # a foreign file: the masses mpfluids simulate would give (rho0 / lattice number density)
        from ..kernels import lattice_number_density

        mass = np.asarray(fr.rest_density, float) / lattice_number_density(fr.particle_diameter, fr.support_radius)
    mass = np.atleast_1d(np.asarray(mass, dtype=np.float64))
    inside, grid, _ = load_fields(Path(extract_dir) / "fields.npz")
    meshes = [read_ply(Path(extract_dir) / f"phase_{k}.ply") for k in range(fr.n_phases)]
    margin = margin_factor * fr.support_radius
    m = measure_extraction(fr, inside, grid, meshes, method=method, mass=mass, free_surface_margin=margin)
    m["surface"]["particles_dropped"] = n_lost
    lo, hi = container.bounds() if container is not None else (fr.positions.min(axis=0), fr.positions.max(axis=0))
    y_mid = 0.5 * (float(np.asarray(lo)[1]) + float(np.asarray(hi)[1]))
    labels, extent = section_labels(inside, m["fluid"], grid, axis=1, position=y_mid, free_surface_margin=margin,
                                    region=m["region"])
    key = dict(scene=scene, method=method, frame=int(frame))
    doc = dict(key=key, surface={**key, **m["surface"]},
               pairs=[{**key, "time": fr.time, **r} for r in m["pairs"]],
               phases=[{**key, "time": fr.time, **r} for r in m["phases"]])
    with atomic_file(out_json) as tmp:
        Path(tmp).write_text(json.dumps(_clean(doc), indent=1))
    with atomic_file(out_section) as tmp:
        np.savez_compressed(tmp, labels=labels, extent=np.asarray(extent), y=np.float64(y_mid),
                            colors=np.asarray(fr.phase_colors if fr.phase_colors is not None else
                                              np.full((fr.n_phases, 3), 0.5)),
                            names=np.asarray(fr.phase_names), time=np.float64(fr.time))
    return doc


def write_health(h5path, out_csv, *, scene: str):
    """Health of every frame (:func:`~mpfluids.metrics.simulation.health_table`) -> CSV, atomically."""
    from ..io.atomic import atomic_file
    from .simulation import health_table

    df = health_table(h5path, scene_container(h5path))
    df.insert(0, "scene", scene)
    with atomic_file(out_csv) as tmp:
        df.to_csv(tmp, index=False)
    return df


def write_density_contrast(out_csv, *, rest_density=(1000.0, 200.0)):
    from ..io.atomic import atomic_file
    from .density_contrast import density_profile

    df = density_profile(rest_density=rest_density)
    with atomic_file(out_csv) as tmp:
        df.to_csv(tmp, index=False)
    return df


#: (quantity, description) of summary.csv; the report quotes only these.
SUMMARY_QUANTITIES = {
    "gap_thickness_d": "mean over frames of the total gap volume / interface area [d]",
    "overlap_thickness_d": "mean over frames of the total overlap volume / interface area [d]",
    "gap_thickness_max_d": "largest gap thickness of any frame [d]",
    "overlap_thickness_max_d": "largest overlap thickness of any frame [d]",
    "roughness_deg": "mean over frames of the RMS vertex-normal angle across mesh edges [deg]",
    "free_surface_median_d": "mean over frames of the median free-surface displacement vs the reference [d]",
    "volume_error_max_abs": "largest abs(mesh volume / particle volume - 1) of any phase and frame [1]",
    "particles_lost_max": "largest number of particles outside the container in any frame",
    "wrong_order_final": "fraction of heavier-above-lighter particle pairs in the last frame [1]",
    "wrong_order_initial": "the same in the first frame with two or more phases present [1]",
    "layer_order_final": "1 if the phases' mean heights in the last frame are ordered by rest density, else 0",
    "density_error_max": "largest per-phase max of rho/rho0 - 1 over all frames [1]",
    "density_error_mean_final": "largest per-phase mean of rho/rho0 - 1 in the last frame [1]",
    "kinetic_energy_final": "kinetic energy in the last frame [J]",
    "kinetic_energy_max": "largest kinetic energy of any frame [J]",
    "modified_max_error": "two-layer lattice 1000/200: largest abs(rho/rho0 - 1) within h of the interface, modified",
    "standard_max_error": "the same with the standard density",
}


def summarise(surfaces, phases, health, contrast):
    """Per (scene, method) summary quantities (long table: scene, method, quantity, value)."""
    import pandas as pd

    from .density_contrast import contrast_summary

    rows = []
    for (scene, method), g in surfaces.groupby(["scene", "method"], sort=True):
        for q in ("gap_thickness_d", "overlap_thickness_d", "roughness_deg", "free_surface_median_d"):
            rows.append((scene, method, q, float(g[q].mean())))
        rows.append((scene, method, "gap_thickness_max_d", float(g["gap_thickness_d"].max())))
        rows.append((scene, method, "overlap_thickness_max_d", float(g["overlap_thickness_d"].max())))
        p = phases[(phases.scene == scene) & (phases.method == method)]
        rows.append((scene, method, "volume_error_max_abs", float(np.abs(p["volume_error"]).max())))
    for scene, g in health.groupby("scene", sort=True):
        per_frame = g.groupby("frame").first()
        rows.append((scene, "", "particles_lost_max", float(per_frame["particles_lost"].max())))
        last = per_frame.index.max()
        rows.append((scene, "", "wrong_order_final", float(per_frame.loc[last, "wrong_order_fraction"])))
        valid = per_frame["wrong_order_fraction"].dropna()
        rows.append((scene, "", "wrong_order_initial", float(valid.iloc[0]) if len(valid) else float("nan")))
        gl = g[g.frame == last].dropna(subset=["mean_height"])
        # bottom to top: rest densities must decrease
        order_ok = bool(np.all(np.diff(gl.sort_values("mean_height")["rest_density"].to_numpy()) < 0))
        rows.append((scene, "", "layer_order_final", float(order_ok)))
        rows.append((scene, "", "density_error_max", float(g["density_error_max"].max())))
        rows.append((scene, "", "density_error_mean_final", float(g[g.frame == last]["density_error_mean"].max())))
        rows.append((scene, "", "kinetic_energy_final", float(per_frame.loc[last, "kinetic_energy"])))
        rows.append((scene, "", "kinetic_energy_max", float(per_frame["kinetic_energy"].max())))
    cs = contrast_summary(contrast)
    rows.append(("density_contrast", "", "modified_max_error", cs["modified_max_error"]))
    rows.append(("density_contrast", "", "standard_max_error", cs["standard_max_error"]))
    return pd.DataFrame(rows, columns=["scene", "method", "quantity", "value"])


def _dataset(interface, surfaces, health):
    import xarray as xr

    pair_vars = ["gap_volume", "overlap_volume", "interface_area", "gap_thickness_d", "overlap_thickness_d"]
    ds_pair = interface.set_index(["scene", "method", "frame", "pair"])[pair_vars].to_xarray()
    surf_vars = ["time", "gap_volume", "overlap_volume", "gap_thickness_d", "overlap_thickness_d",
                 "free_surface_median_d", "free_surface_mean_d", "roughness_deg"]
    ds_surf = surfaces.set_index(["scene", "method", "frame"])[surf_vars].to_xarray()
    ds_surf = ds_surf.rename({v: f"total_{v}" for v in surf_vars if v != "time"})
    h = health.rename(columns={"frame": "step"})
    ds_h = h.set_index(["scene", "step", "phase"])[["density_error_mean", "density_error_max", "n_particles",
                                                     "mean_height"]].to_xarray()
    hs = h.groupby(["scene", "step"]).first()[["time", "particles_lost", "kinetic_energy",
                                                "wrong_order_fraction"]].to_xarray()
    hs = hs.rename({"time": "step_time"})
    ds = xr.merge([ds_pair, ds_surf, ds_h, hs], join="outer", compat="no_conflicts")
    ds.attrs["description"] = "mpfluids metrics: interface defects per (scene, method, frame, pair); health per (scene, step, phase)"
    for v, u in (("gap_volume", "m^3"), ("overlap_volume", "m^3"), ("interface_area", "m^2"),
                 ("gap_thickness_d", "particle diameters"), ("overlap_thickness_d", "particle diameters"),
                 ("kinetic_energy", "J"), ("step_time", "s"), ("time", "s"), ("roughness_deg", "deg")):
        for name in (v, f"total_{v}"):
            if name in ds:
                ds[name].attrs["units"] = u
    return ds


def combine(frame_jsons, health_csvs, contrast_csv, out_dir) -> dict:
    """Tidy tables, summary and netCDF from the per-job files; returns the DataFrames."""
    import pandas as pd

    from ..io.atomic import atomic_file

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    pairs, phases, surfaces = [], [], []
    for p in frame_jsons:
        doc = json.loads(Path(p).read_text())
        pairs += doc["pairs"]
        phases += doc["phases"]
        surfaces.append(doc["surface"])
    interface = pd.DataFrame(pairs).sort_values(["scene", "method", "frame", "pair"]).reset_index(drop=True)
    phases = pd.DataFrame(phases).sort_values(["scene", "method", "frame", "phase"]).reset_index(drop=True)
    surfaces = pd.DataFrame(surfaces).sort_values(["scene", "method", "frame"]).reset_index(drop=True)
    health = pd.concat([pd.read_csv(p) for p in health_csvs], ignore_index=True)
    contrast = pd.read_csv(contrast_csv)
    summary = summarise(surfaces, phases, health, contrast)
    tables = dict(interface=interface, phases=phases, surfaces=surfaces, health=health, summary=summary)
    for name, df in tables.items():
        with atomic_file(out_dir / f"{name}.csv") as tmp:
            df.to_csv(tmp, index=False)
    ds = _dataset(interface, surfaces, health)
    with atomic_file(out_dir / "metrics.nc") as tmp:
        ds.to_netcdf(tmp, engine="h5netcdf")
    tables["dataset"] = ds
    return tables
