"""Per-extraction measures -> tidy tables, the summary the report quotes, and a Dataset.

Pure: rows and DataFrames in, DataFrames out; :mod:`mpfluids.pipeline.measure` reads the
per-job files and writes the tables (``interface.csv`` per scene, method, frame, pair;
``surfaces.csv`` per scene, method, frame; ``phases.csv`` per scene, method, frame, phase;
``health.csv`` per scene, frame, phase; ``summary.csv``; ``metrics.nc``).
"""

from __future__ import annotations

import numpy as np
import pandas as pd
import xarray as xr

from .density_contrast import contrast_summary
from .health import ABOVE_SURFACE_D, LAYERED_WRONG_ORDER, SPRAY_NEIGHBOURS, first_impact_time, inflow_end_time, settle_time

__all__ = ["SUMMARY_QUANTITIES", "SWEEP_SCENES", "tidy_tables", "summarise", "sweep_summary", "metrics_dataset"]


def tidy_tables(docs) -> dict:
    """The tidy tables of a set of per-extraction measures.

    Parameters
    ----------
    docs : iterable of dict
        Per-extraction documents with ``surface`` (a row), ``pairs`` and ``phases``
        (lists of rows), each row keyed by scene, method and frame.

    Returns
    -------
    dict
        ``interface``, ``phases``, ``surfaces``: pandas.DataFrame sorted by their keys.
    """
    pairs, phases, surfaces = [], [], []
    for doc in docs:
        pairs += doc["pairs"]
        phases += doc["phases"]
        surfaces.append(doc["surface"])

    def table(rows, keys):
        return pd.DataFrame(rows).sort_values(keys).reset_index(drop=True)

    return dict(interface=table(pairs, ["scene", "method", "frame", "pair"]),
                phases=table(phases, ["scene", "method", "frame", "phase"]),
                surfaces=table(surfaces, ["scene", "method", "frame"]))


#: (quantity, description) of summary.csv; the report quotes only these.
SUMMARY_QUANTITIES = {
    "gap_thickness_d": "mean over frames of the total gap volume / interface area [d]",
    "overlap_thickness_d": "mean over frames of the total overlap volume / interface area [d]",
    "gap_thickness_max_d": "largest gap thickness of any frame [d]",
    "overlap_thickness_max_d": "largest overlap thickness of any frame [d]",
    "normal_noise_deg": "mean over frames of the RMS angle between vertex normals and their mean within h [deg]",
    "normal_noise_bulk_deg": "the same over the mesh pieces enclosing at least 50 d^3 (no droplets) [deg]",
    "droplet_area_share": "mean over frames of the droplets' share of the mesh area (pieces under 50 d^3) [1]",
    "droplet_sphericity": "mean over frames of the droplets' mean sphericity 36 pi V^2 / A^3 (1: a sphere) [1]",
    "self_intersecting_faces_max": "largest number of faces crossing another face of the same phase mesh, any frame",
    "invalid_edges_max": "largest number of open or non-manifold edges of the phase meshes, any frame",
    "free_surface_median_d": "mean over frames of the median free-surface displacement vs the reference [d]",
    "volume_error_max_abs": "largest abs(mesh volume / particle volume - 1) of any phase and frame [1]",
    "volume_error_min": "most negative mesh volume / particle volume - 1 of any phase and frame [1]",
    "volume_error_max": "most positive mesh volume / particle volume - 1 of any phase and frame [1]",
    "particles_lost_max": "largest number of particles outside the container in any frame",
    "wrong_order_final": "fraction of heavier-above-lighter particle pairs in the last frame [1]",
    "wrong_order_initial": "the same in the first frame with two or more phases present [1]",
    "layer_order_final": "1 if the phases' mean heights in the last frame are ordered by rest density, else 0",
    "settle_time": f"first time from which the wrong-order fraction stays below {LAYERED_WRONG_ORDER} to the last "
                   "frame [s] (n/a: never)",
    "end_time": "time of the last frame [s]",
    "particles_lost_final": "particles outside the container in the last frame",
    "first_impact_time": "time of the largest kinetic energy per unit mass (the first impact) [s]",
    "spray_max_after_impact": f"largest fraction of particles with fewer than {SPRAY_NEIGHBOURS} neighbours within h "
                              "(spray), from the first impact on [1]",
    "spray_max_time": "time of that largest spray fraction [s]",
    "spray_final": "spray fraction in the last frame [1]",
    "inflow_end_time": "first time from which the number of particles no longer changes (the emitters are done) [s]",
    "spray_max_after_inflow": "largest spray fraction from the first impact and the end of the inflow on [1]",
    "density_error_max": "largest per-phase max of rho/rho0 - 1 over all frames [1]",
    "density_error_mean_final": "largest per-phase mean of rho/rho0 - 1 in the last frame [1]",
    "density_error_p99_max": "largest per-phase 99th percentile of rho/rho0 - 1 over all frames [1]",
    "density_error_max_steps": "largest rho/rho0 - 1 of any particle at any time step (the simulator's record; "
                               "n/a for a file without it) [1]",
    "steps_final": "time steps taken to the last frame (the simulator's record; n/a for a file without it)",
    "kinetic_energy_final": "kinetic energy in the last frame [J]",
    "kinetic_energy_max": "largest kinetic energy of any frame [J]",
    "kinetic_energy_ratio_final": "kinetic energy in the last frame / its largest over the frames [1]",
    "above_surface_final": f"particles more than {ABOVE_SURFACE_D:g} d above the fill level (the flat free surface of "
                           "the particles' volume) in the last frame (n/a for a health table without it)",
    "interface_area_ratio_final": "largest liquid-liquid interface area / flat interface across the container, over "
                                  "the pairs adjacent in density, in the last extracted frame (n/a: none) [1]",
    "sweep_min_defect_d": "iso sweep: smallest gap + overlap over the swept iso values [d]",
    "sweep_best_iso": "iso sweep: the iso value giving that smallest gap + overlap [1]",
    "sweep_best_gap_d": "iso sweep: gap at that iso [d]",
    "sweep_best_overlap_d": "iso sweep: overlap at that iso [d]",
    "sweep_best_free_surface_d": "iso sweep: median free-surface displacement at that iso [d]",
    "sweep_default_iso": "iso sweep: the method's current default iso value [1]",
    "modified_max_error": "two-layer lattice 1000/200: largest abs(rho/rho0 - 1) within h of the interface, modified",
    "standard_max_error": "the same with the standard density",
}


def _largest_from(t, values, t0):
    """(time, value) of the largest finite value at t >= t0; (nan, nan) if none (or t0 is nan)."""
    ok = (t >= t0) & np.isfinite(values)
    if not np.any(ok):
        return float("nan"), float("nan")
    k = np.flatnonzero(ok)[np.argmax(values[ok])]
    return float(t[k]), float(values[k])


def summarise(surfaces, phases, health, contrast, interface=None) -> pd.DataFrame:
    """The summary quantities (:data:`SUMMARY_QUANTITIES`) per scene and method.

    Parameters
    ----------
    surfaces, phases, health : pandas.DataFrame
        The tidy tables of :func:`tidy_tables` and the health rows (a ``scene`` and a
        ``frame`` column beside those of :func:`mpfluids.metrics.health.frame_health`).
    contrast : pandas.DataFrame
        :func:`mpfluids.metrics.density_contrast.density_profile`.
    interface : pandas.DataFrame, optional
        The ``interface`` tidy table; with its ``interface_area_ratio`` column
        (:func:`mpfluids.pipeline.measure.measure_frame_files`) it gives
        ``interface_area_ratio_final``.

    Returns
    -------
    pandas.DataFrame
        Long table: scene, method ("" for per-scene quantities), quantity, value.
    """
    rows = []
    for (scene, method), g in surfaces.groupby(["scene", "method"], sort=True):
        for q in ("gap_thickness_d", "overlap_thickness_d", "normal_noise_deg", "normal_noise_bulk_deg",
                  "free_surface_median_d"):
            rows.append((scene, method, q, float(g[q].mean())))
        for q in ("droplet_area_share", "droplet_sphericity"):
            if q in g:
                rows.append((scene, method, q, float(g[q].mean())))  # NaN where no frame has droplets
        rows.append((scene, method, "self_intersecting_faces_max", float(g["self_intersecting_faces"].max())))
        rows.append((scene, method, "invalid_edges_max", float(g["invalid_edges"].max())))
        rows.append((scene, method, "gap_thickness_max_d", float(g["gap_thickness_d"].max())))
        rows.append((scene, method, "overlap_thickness_max_d", float(g["overlap_thickness_d"].max())))
        p = phases[(phases.scene == scene) & (phases.method == method)]
        rows.append((scene, method, "volume_error_max_abs", float(np.abs(p["volume_error"]).max())))
        rows.append((scene, method, "volume_error_min", float(p["volume_error"].min())))
        rows.append((scene, method, "volume_error_max", float(p["volume_error"].max())))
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
        t = per_frame["time"].to_numpy()
        rows.append((scene, "", "settle_time", settle_time(t, per_frame["wrong_order_fraction"].to_numpy())))
        rows.append((scene, "", "end_time", float(t[-1])))
        rows.append((scene, "", "particles_lost_final", float(per_frame.loc[last, "particles_lost"])))
        t_imp = first_impact_time(t, per_frame["specific_kinetic_energy"].to_numpy())
        t_in = inflow_end_time(t, g.groupby("frame")["n_particles"].sum().to_numpy())
        worst, spray_max = _largest_from(t, per_frame["spray_fraction"].to_numpy(), t_imp)
        rows.append((scene, "", "first_impact_time", t_imp))
        rows.append((scene, "", "spray_max_after_impact", spray_max))
        rows.append((scene, "", "spray_max_time", worst))
        rows.append((scene, "", "inflow_end_time", t_in))
        rows.append((scene, "", "spray_max_after_inflow", _largest_from(t, per_frame["spray_fraction"].to_numpy(),
                                                                         max(t_imp, t_in))[1]))
        rows.append((scene, "", "spray_final", float(per_frame.loc[last, "spray_fraction"])))
        rows.append((scene, "", "density_error_max", float(g["density_error_max"].max())))
        rows.append((scene, "", "density_error_mean_final", float(g[g.frame == last]["density_error_mean"].max())))
        rows.append((scene, "", "density_error_p99_max", float(g["density_error_p99"].max())))
        # (NaN-skipping max: all NaN -- a file without the record -- gives NaN.)
        rows.append((scene, "", "density_error_max_steps", float(g["step_density_error_max"].max())))
        rows.append((scene, "", "steps_final", float(per_frame.loc[last, "steps"])))
        rows.append((scene, "", "kinetic_energy_final", float(per_frame.loc[last, "kinetic_energy"])))
        ke_max = float(per_frame["kinetic_energy"].max())
        rows.append((scene, "", "kinetic_energy_max", ke_max))
        rows.append((scene, "", "kinetic_energy_ratio_final",
                     float(per_frame.loc[last, "kinetic_energy"]) / ke_max if ke_max > 0 else float("nan")))
        rows.append((scene, "", "above_surface_final",
                     float(per_frame.loc[last, "above_surface"]) if "above_surface" in per_frame else float("nan")))
    if interface is not None and "interface_area_ratio" in interface:
        for scene, g in interface.groupby("scene", sort=True):
            last = g[g.frame == g.frame.max()]["interface_area_ratio"].dropna()
            # every method's rows carry the same reference area (the symmetric surfaces on one grid)
            rows.append((scene, "", "interface_area_ratio_final", float(last.max()) if len(last) else float("nan")))
    cs = contrast_summary(contrast)
    rows.append(("density_contrast", "", "modified_max_error", cs["modified_max_error"]))
    rows.append(("density_contrast", "", "standard_max_error", cs["standard_max_error"]))
    return pd.DataFrame(rows, columns=["scene", "method", "quantity", "value"])


#: Summary "scene" of each iso-sweep case (:func:`sweep_summary`).
SWEEP_SCENES = {"lattice": "iso_sweep_lattice", "frame": "iso_sweep_frame"}


def sweep_summary(sweep) -> pd.DataFrame:
    """The iso-sweep quantities of :data:`SUMMARY_QUANTITIES` per case and method.

    Parameters
    ----------
    sweep : pandas.DataFrame
        ``iso_sweep.csv`` (:func:`mpfluids.pipeline.measure.write_iso_sweep`): case,
        method, iso, gap_d, overlap_d, free_surface_d, default_iso, best.

    Returns
    -------
    pandas.DataFrame
        Long table: scene (:data:`SWEEP_SCENES` of the case), method, quantity, value.
    """
    rows = []
    for (case, method), g in sweep.groupby(["case", "method"], sort=True):
        scene = SWEEP_SCENES.get(case, f"iso_sweep_{case}")
        total = g["gap_d"] + g["overlap_d"]
        b = g.loc[total.idxmin()]
        rows += [(scene, method, "sweep_min_defect_d", float(total.min())), (scene, method, "sweep_best_iso", float(b.iso)),
                 (scene, method, "sweep_best_gap_d", float(b.gap_d)),
                 (scene, method, "sweep_best_overlap_d", float(b.overlap_d)),
                 (scene, method, "sweep_best_free_surface_d", float(b.free_surface_d)),
                 (scene, method, "sweep_default_iso", float(g.default_iso.iloc[0]))]
    return pd.DataFrame(rows, columns=["scene", "method", "quantity", "value"])


def metrics_dataset(interface, surfaces, health) -> xr.Dataset:
    """The tidy tables as one labelled Dataset (units in the variables' attributes).

    Parameters
    ----------
    interface, surfaces, health : pandas.DataFrame
        As in :func:`summarise`.

    Returns
    -------
    xarray.Dataset
        Dimensions scene, method, frame, pair (interface defects; ``total_*`` over pairs)
        and scene, step, phase (health).
    """
    pair_vars = ["gap_volume", "overlap_volume", "interface_area", "gap_thickness_d", "overlap_thickness_d"]
    ds_pair = interface.set_index(["scene", "method", "frame", "pair"])[pair_vars].to_xarray()
    surf_vars = ["time", "gap_volume", "overlap_volume", "gap_thickness_d", "overlap_thickness_d",
                 "free_surface_median_d", "free_surface_mean_d", "normal_noise_deg", "normal_noise_bulk_deg",
                 "self_intersecting_faces"]
    ds_surf = surfaces.set_index(["scene", "method", "frame"])[surf_vars].to_xarray()
    ds_surf = ds_surf.rename({v: f"total_{v}" for v in surf_vars if v != "time"})
    h = health.rename(columns={"frame": "step"})
    ds_h = h.set_index(["scene", "step", "phase"])[["density_error_mean", "density_error_max", "density_error_p99",
                                                     "n_particles", "mean_height", "phase_spray_fraction"]].to_xarray()
    hs = h.groupby(["scene", "step"]).first()[["time", "particles_lost", "kinetic_energy",
                                                "wrong_order_fraction", "spray_fraction", "steps",
                                                "step_density_error_max"]].to_xarray()
    hs = hs.rename({"time": "step_time"})
    ds = xr.merge([ds_pair, ds_surf, ds_h, hs], join="outer", compat="no_conflicts")
    ds.attrs["description"] = "mpfluids metrics: interface defects per (scene, method, frame, pair); health per (scene, step, phase)"
    for v, u in (("gap_volume", "m^3"), ("overlap_volume", "m^3"), ("interface_area", "m^2"),
                 ("gap_thickness_d", "particle diameters"), ("overlap_thickness_d", "particle diameters"),
                 ("kinetic_energy", "J"), ("step_time", "s"), ("time", "s"), ("normal_noise_deg", "deg"),
                 ("normal_noise_bulk_deg", "deg")):
        for name in (v, f"total_{v}"):
            if name in ds:
                ds[name].attrs["units"] = u
    return ds
