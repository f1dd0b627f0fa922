"""Figures: PyVista off-screen panels of the per-phase meshes (paper Figs 7 to 9), cut-aways
through the grid fields with gaps and overlaps painted, and matplotlib plots of the metrics.

Every panel of one scene uses the same camera (:func:`scene_camera`, from the container's
bounds) and the phase colours stored in the frame file (the scene file's ``color``).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

__all__ = ["scene_camera", "render_panel", "compose_grid", "section_figure", "plot_defects", "render_scene_figure",
           "render_sections_figure",
           "plot_health", "plot_density_contrast", "SECTION_COLOURS"]

#: Cut-away colours of the non-phase labels (see :mod:`mpfluids.metrics.surfaces`).
SECTION_COLOURS = {"outside": (1.0, 1.0, 1.0), "gap": (1.0, 0.0, 1.0), "overlap": (0.0, 0.0, 0.0),
                   "free_shell": (0.93, 0.82, 0.93)}


def scene_camera(lower, upper):
    """(position, focal point, view up) looking at the container from the front (-y), above and to the left."""
    lower, upper = np.asarray(lower, float), np.asarray(upper, float)
    centre = 0.5 * (lower + upper)
    size = float(np.linalg.norm(upper - lower))
    direction = np.array([-0.45, -1.0, 0.65])
    direction /= np.linalg.norm(direction)
    focal = centre.copy()
    focal[2] = lower[2] + 0.35 * (upper[2] - lower[2])
    return [tuple(focal + 1.15 * size * direction), tuple(focal), (0.0, 0.0, 1.0)]


def _polydata(vertices, faces):
    import pyvista as pv

    v = np.asarray(vertices, dtype=np.float64)
    f = np.asarray(faces, dtype=np.int64)
    cells = np.hstack([np.full((f.shape[0], 1), 3, dtype=np.int64), f]).ravel()
    return pv.PolyData(v, cells)


def container_mesh(container):
    """A translucent wall for a Cylinder or Goblet container (None for a box: its outline is drawn)."""
    import pyvista as pv

    from ..containers import Cylinder, Goblet

    if isinstance(container, Cylinder):
        return pv.Cylinder(center=(container.center[0], container.center[1], container.bottom + 0.5 * container.height),
                           direction=(0, 0, 1), radius=container.radius, height=container.height, resolution=72,
                           capping=False)
    if isinstance(container, Goblet):
        prof = np.asarray(container.profile, float)
        pts = np.column_stack([prof[:, 0], np.zeros(len(prof)), prof[:, 1]])
        line = pv.lines_from_points(pts)
        wall = line.extrude_rotate(resolution=72, capping=False)
        wall.points[:, 0] += container.center[0]
        wall.points[:, 1] += container.center[1]
        return wall
    return None


def render_panel(meshes, colours, out_png, *, lower, upper, window_size=(640, 480), title: str | None = None,
                 container=None):
    """Render one frame's phase meshes off-screen to a PNG.

    Parameters
    ----------
    meshes : list of (vertices (m, 3), faces (f, 3)), one per phase
    colours : array_like (n_phases, 3) in [0, 1]
    lower, upper : container bounds [m] (outline, floor and camera)
    """
    import pyvista as pv

    pv.OFF_SCREEN = True
    p = pv.Plotter(off_screen=True, window_size=list(window_size))
    p.set_background("white")
    lower, upper = np.asarray(lower, float), np.asarray(upper, float)
    box = pv.Box(bounds=(lower[0], upper[0], lower[1], upper[1], lower[2], upper[2]))
    p.add_mesh(box.outline(), color=(0.55, 0.55, 0.55), line_width=1.5)
    floor = pv.Plane(center=(0.5 * (lower[0] + upper[0]), 0.5 * (lower[1] + upper[1]), lower[2]),
                     direction=(0, 0, 1), i_size=upper[0] - lower[0], j_size=upper[1] - lower[1])
    wall = container_mesh(container) if container is not None else None
    if wall is None:
        p.add_mesh(floor, color=(0.85, 0.85, 0.85))
    else:
        p.add_mesh(wall, color=(0.6, 0.65, 0.7), opacity=0.18, smooth_shading=True)
    for (v, f), c in zip(meshes, colours):
        if np.asarray(f).shape[0] == 0:
            continue
        mesh = _polydata(v, f).compute_normals(auto_orient_normals=False, consistent_normals=False)
        p.add_mesh(mesh, color=tuple(float(x) for x in c), smooth_shading=True, specular=0.3)
    p.camera_position = scene_camera(lower, upper)
    # Frame the container (not the fluid), so every panel of a scene has the same view.
    p.reset_camera(bounds=(lower[0], upper[0], lower[1], upper[1], lower[2], upper[2]))
    p.camera.zoom(1.1)
    if title:
        p.add_text(title, font_size=10, color="black")
    out_png = Path(out_png)
    out_png.parent.mkdir(parents=True, exist_ok=True)
    p.screenshot(str(out_png))
    p.close()
    return out_png


def compose_grid(images, out_png, *, row_labels, col_labels, title: str = "", dpi: int = 110):
    """Tile PNGs (a list of rows of paths) into one labelled figure."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    nr, nc = len(images), len(images[0])
    fig, axes = plt.subplots(nr, nc, figsize=(3.2 * nc, 2.5 * nr + 0.5), squeeze=False)
    for i, row in enumerate(images):
        for j, path in enumerate(row):
            ax = axes[i][j]
            ax.imshow(plt.imread(str(path)))
            ax.set_xticks([])
            ax.set_yticks([])
            for s in ax.spines.values():
                s.set_visible(False)
            if i == 0:
                ax.set_title(col_labels[j], fontsize=10)
            if j == 0:
                ax.set_ylabel(row_labels[i], fontsize=10)
    if title:
        fig.suptitle(title, fontsize=11)
    return _save(plt, fig, out_png, dpi)


def _section_rgb(labels, colours):
    from ..metrics.surfaces import LABEL_FREE_SHELL, LABEL_GAP, LABEL_OVERLAP

    rgb = np.ones(labels.shape + (3,))
    for k, c in enumerate(colours):
        rgb[labels == k + 1] = c
    rgb[labels == LABEL_GAP] = SECTION_COLOURS["gap"]
    rgb[labels == LABEL_OVERLAP] = SECTION_COLOURS["overlap"]
    rgb[labels == LABEL_FREE_SHELL] = SECTION_COLOURS["free_shell"]
    return rgb


def section_figure(sections, out_png, *, row_labels, col_labels, title: str = "", dpi: int = 110):
    """Cut-aways (x-z sections of the grid fields): phase colours, gap magenta, overlap black.

    Parameters
    ----------
    sections : list of rows of ``*.section.npz`` paths (labels, extent, colours, names)
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Patch

    nr, nc = len(sections), len(sections[0])
    data = [[np.load(p) for p in row] for row in sections]
    ext = np.array([[d["extent"] for d in row] for row in data]).reshape(-1, 4)
    x0, x1, z0, z1 = ext[:, 0].min(), ext[:, 1].max(), ext[:, 2].min(), ext[:, 3].max()
    aspect = (z1 - z0) / max(x1 - x0, 1e-9)
    height = nr * (3.4 * aspect + 0.45) + 1.1
    fig, axes = plt.subplots(nr, nc, figsize=(3.4 * nc + 0.6, height), squeeze=False)
    for i, row in enumerate(data):
        for j, d in enumerate(row):
            ax = axes[i][j]
            rgb = _section_rgb(d["labels"], d["colors"])
            e = d["extent"]
            ax.imshow(np.transpose(rgb, (1, 0, 2)), origin="lower", extent=(e[0], e[1], e[2], e[3]),
                      interpolation="nearest")
            ax.set_xlim(x0, x1)
            ax.set_ylim(z0, z1)
            ax.tick_params(labelsize=7)
            if i == 0:
                ax.set_title(col_labels[j], fontsize=9)
            if j == 0:
                ax.set_ylabel(f"{row_labels[i]}\nz [m]", fontsize=9)
            if i == nr - 1:
                ax.set_xlabel("x [m]", fontsize=8)
    d0 = data[0][0]
    handles = [Patch(color=c, label=str(n)) for c, n in zip(d0["colors"], d0["names"])]
    handles += [Patch(color=SECTION_COLOURS["gap"], label="gap (void inside the fluid)"),
                Patch(color=SECTION_COLOURS["overlap"], label="overlap (two phases)"),
                Patch(color=SECTION_COLOURS["free_shell"], label="unclaimed within h of the free surface")]
    fig.legend(handles=handles, loc="lower center", ncol=min(len(handles), 3), fontsize=8, frameon=False)
    if title:
        fig.suptitle(title, fontsize=10)
    return _save(plt, fig, out_png, dpi, rect=(0, 0.65 / height, 1, 1 - 0.35 / height))


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


METHOD_STYLE = {"symmetric": ("tab:red", "o"), "anisotropic": ("tab:blue", "s"), "multiphase": ("tab:green", "^")}


def _time_axis(ax):
    ax.set_xlabel("t [s]", fontsize=8)
    ax.grid(alpha=0.3)
    ax.tick_params(labelsize=7)


def _save(plt, fig, out_png, dpi, rect=None):
    """Lay out, write and close a matplotlib figure; returns its path."""
    fig.tight_layout(rect=rect)
    fig.savefig(out_png, dpi=dpi)
    plt.close(fig)
    return Path(out_png)


def plot_defects(surfaces, out_png, *, dpi: int = 110):
    """Gap and overlap thickness [d] per method over time, one row per scene."""
    plt = _plt()
    scenes = sorted(surfaces.scene.unique())
    fig, axes = plt.subplots(len(scenes), 2, figsize=(9, 2.6 * len(scenes) + 0.4), squeeze=False)
    for i, s in enumerate(scenes):
        g = surfaces[surfaces.scene == s]
        for j, (q, lab) in enumerate((("gap_thickness_d", "gap"), ("overlap_thickness_d", "overlap"))):
            ax = axes[i][j]
            for m, gm in g.groupby("method"):
                c, mk = METHOD_STYLE.get(m, ("k", "x"))
                gm = gm.sort_values("time")
                ax.plot(gm["time"], gm[q], marker=mk, color=c, label=m)
            ax.set_title(f"{s}: {lab}", fontsize=9)
            _time_axis(ax)
            ax.set_ylabel(f"{lab} volume / interface area [d]", fontsize=8)
            ax.set_ylim(bottom=0)
    axes[0][0].legend(fontsize=8)
    return _save(plt, fig, out_png, dpi)


def plot_health(health, out_png, *, dpi: int = 110):
    """Density error (mean, max) per phase, wrong-order fraction and kinetic energy over time, a row per scene."""
    plt = _plt()
    scenes = sorted(health.scene.unique())
    fig, axes = plt.subplots(len(scenes), 3, figsize=(12, 2.7 * len(scenes) + 0.4), squeeze=False)
    for i, s in enumerate(scenes):
        g = health[health.scene == s]
        ax = axes[i][0]
        for p, gp in g.groupby("phase"):
            gp = gp.sort_values("time")
            l, = ax.plot(gp["time"], gp["density_error_mean"], label=f"{gp.phase_name.iloc[0]} mean")
            ax.plot(gp["time"], gp["density_error_max"], ls="--", color=l.get_color(), label=f"{gp.phase_name.iloc[0]} max")
        ax.set_title(f"{s}: density error rho/rho0 - 1", fontsize=9)
        ax.legend(fontsize=6, ncol=2)
        f = g.groupby("frame").first().sort_values("time")
        axes[i][1].plot(f["time"], f["wrong_order_fraction"], color="k")
        axes[i][1].set_ylim(-0.03, 1.03)
        axes[i][1].set_title(f"{s}: heavier-above-lighter pair fraction", fontsize=9)
        axes[i][2].plot(f["time"], f["kinetic_energy"], color="tab:purple")
        axes[i][2].set_title(f"{s}: kinetic energy [J]", fontsize=9)
        for ax in axes[i]:
            _time_axis(ax)
    return _save(plt, fig, out_png, dpi)


def plot_density_contrast(profile, out_png, *, dpi: int = 110):
    """Layer-mean density across a 1000/200 interface, standard vs modified (paper Figure 2)."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6, 3.6))
    ax.step(profile["z_rel"], profile["rest_density"], where="mid", color="0.6", lw=3, alpha=0.6, label="rest density")
    for k, (ph, g) in enumerate(profile.groupby("phase")):  # no line drawn across the interface
        ax.plot(g["z_rel"], g["standard"], "o-", color="tab:red", label="standard (Eq. 3)" if k == 0 else None)
        ax.plot(g["z_rel"], g["modified"], "s--", color="tab:blue", mfc="none", ms=8,
                label="modified (Eq. 8)" if k == 0 else None)
    ax.axvline(0, color="k", lw=0.8)
    ax.set_xlabel("distance from the interface [d]")
    ax.set_ylabel("layer-mean density [kg/m^3]")
    ax.set_title("Density across a 1000/200 interface (lattice, h = 2d)", fontsize=10)
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    return _save(plt, fig, out_png, dpi)


def render_scene_figure(h5path, extract_dirs, *, methods, frames, rows: str, out_png, panels_dir, title: str):
    """All panels of one scene (same camera, the scene's phase colours) and their labelled grid.

    Parameters
    ----------
    h5path : the scene's H5Part file (phase colours, names, frame times)
    extract_dirs : dict (method, frame) -> directory with phase_<k>.ply
    methods, frames : the panels' methods and frame indices
    rows : "methods" (one row per method, a column per frame) or "frames" (a row per frame,
        one column per method)
    """
    import h5py

    from ..io.h5part import frame_times
    from ..io.mesh import read_ply
    from ..metrics.tables import scene_container

    with h5py.File(h5path, "r") as f:
        colours = np.asarray(f.attrs["phase_colors"], dtype=float)
        n_ph = colours.shape[0]
    times = frame_times(h5path)
    container = scene_container(h5path)
    lower, upper = (np.asarray(b, float) for b in container.bounds())
    panels_dir = Path(panels_dir)
    panels_dir.mkdir(parents=True, exist_ok=True)
    png = {}
    for m in methods:
        for fr in frames:
            d = Path(extract_dirs[(m, fr)])
            meshes = [read_ply(d / f"phase_{k}.ply") for k in range(n_ph)]
            png[(m, fr)] = render_panel(meshes, colours, panels_dir / f"{m}_{fr}.png", lower=lower, upper=upper,
                                        container=container)
    flabels = [f"t = {times[fr]:.2f} s" for fr in frames]
    if rows == "methods":
        grid = [[png[(m, fr)] for fr in frames] for m in methods]
        row_labels, col_labels = list(methods), flabels
    else:
        grid = [[png[(m, fr)] for m in methods] for fr in frames]
        row_labels, col_labels = flabels, list(methods)
    return compose_grid(grid, out_png, row_labels=row_labels, col_labels=col_labels, title=title)


def render_sections_figure(sections, *, methods, frames, out_png, title: str):
    """Cut-aways of one scene: a row per method, a column per frame."""
    times = [float(np.load(sections[(methods[0], fr)])["time"]) for fr in frames]
    grid = [[sections[(m, fr)] for fr in frames] for m in methods]
    return section_figure(grid, out_png, row_labels=list(methods), col_labels=[f"t = {t:.2f} s" for t in times],
                          title=title)
