"""Matplotlib figures: labelled panel grids, cut-aways with gaps and overlaps painted, metric plots.

Every function returns a :class:`matplotlib.figure.Figure`; :mod:`mpfluids.pipeline.render`
writes it (:func:`mpfluids.pipeline.render.save_figure`).
"""

from __future__ import annotations

import textwrap

import matplotlib

matplotlib.use("Agg")  # off-screen: the pipeline runs without a display

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.patches import Patch  # noqa: E402

from ..metrics.defects import LABEL_FREE_SHELL, LABEL_GAP, LABEL_OVERLAP  # noqa: E402

__all__ = ["SECTION_COLOURS", "METHOD_STYLE", "compose_grid", "section_figure", "plot_defects", "plot_health",
           "plot_density_contrast", "plot_iso_sweep"]

#: Cut-away colours of the non-phase labels (see :mod:`mpfluids.metrics.defects`).
SECTION_COLOURS = {"outside": (1.0, 1.0, 1.0), "gap": (1.0, 0.0, 1.0), "overlap": (0.0, 0.0, 0.0),
                   "free_shell": (0.93, 0.82, 0.93)}

#: (colour, marker) of each method in the plots; others are drawn black with "x".
METHOD_STYLE = {"symmetric": ("tab:red", "o"), "anisotropic": ("tab:blue", "s"), "multiphase": ("tab:green", "^"),
                "partition": ("tab:purple", "D")}


def _label_grid(axes, row_labels, col_labels, *, fontsize: int, row_suffix: str = ""):
    """Column titles on the top row and row labels on the left column."""
    for j, lab in enumerate(col_labels):
        axes[0][j].set_title(lab, fontsize=fontsize)
    for i, lab in enumerate(row_labels):
        axes[i][0].set_ylabel(f"{lab}{row_suffix}", fontsize=fontsize)


def _layout(fig, dpi: int, rect=None):
    """Lay out at matplotlib's default dpi, then set the dpi the figure is saved at."""
    fig.tight_layout(rect=rect)
    fig.set_dpi(dpi)
    return fig


def _wrap(label: str, length_px: float, fontsize: float, dpi: float) -> str:
    """Break a label into lines that fit ``length_px`` at ``fontsize`` (0.55 em per character)."""
    chars = max(int(length_px / (0.55 * fontsize * dpi / 72.0)), 8)
    return textwrap.fill(label, width=chars, break_long_words=False)


def compose_grid(images, *, row_labels, col_labels, title: str = "", legend=None, dpi: int = 100,
                 fontsize: float = 11.0):
    """Tile equal-sized images into one labelled figure, each shown at its own pixel size.

    Parameters
    ----------
    images : list of rows of ndarrays, each (height, width, 3)
        RGB panels of one size (e.g. :class:`mpfluids.render.scene.PanelRenderer`).
    row_labels, col_labels : sequence of str
        Written left of each row (vertical) and above each column; long ones wrap.
    title : str
    legend : sequence of (colour, str), optional
        Colour swatches and their names in a row below the panels (e.g. the phases).
    dpi : int
        Figure resolution [dots per inch]: one image pixel is one figure pixel.
    fontsize : float
        Label size [pt].

    Returns
    -------
    matplotlib.figure.Figure
    """
    nr, nc = len(images), len(images[0])
    if len(row_labels) != nr or len(col_labels) != nc or any(len(row) != nc for row in images):
        raise ValueError(f"a {nr} x {nc} grid needs {nr} row and {nc} column labels, "
                         f"got {len(row_labels)} and {len(col_labels)}")
    ph, pw = (max(img.shape[k] for row in images for img in row) for k in (0, 1))
    line = 1.35 * fontsize / 72.0 * dpi                      # one text line [px]
    rows_txt = [_wrap(lab, ph, fontsize, dpi) for lab in row_labels]
    cols_txt = [_wrap(lab, pw, fontsize, dpi) for lab in col_labels]
    gap = 12.0                                               # between panels [px]
    left = gap + line * max(t.count("\n") + 1 for t in rows_txt) + gap
    head = gap + line * max(t.count("\n") + 1 for t in cols_txt) + gap
    top = (line * 1.3 + gap) if title else 0.0
    bottom = (line + 3 * gap) if legend else gap
    W = left + nc * pw + (nc - 1) * gap + gap
    H = top + head + nr * ph + (nr - 1) * gap + bottom
    fig = plt.figure(figsize=(W / dpi, H / dpi), dpi=dpi)
    for i, row in enumerate(images):
        for j, img in enumerate(row):
            x0 = left + j * (pw + gap)
            y0 = H - top - head - (i + 1) * ph - i * gap
            ax = fig.add_axes((x0 / W, y0 / H, pw / W, ph / H))
            ax.imshow(img, interpolation="nearest")
            ax.set_axis_off()
            if i == 0:
                fig.text((x0 + 0.5 * pw) / W, (H - top - 0.5 * head) / H, cols_txt[j], ha="center", va="center",
                         fontsize=fontsize)
            if j == 0:
                fig.text(0.5 * left / W, (y0 + 0.5 * ph) / H, rows_txt[i], ha="center", va="center",
                         rotation=90, fontsize=fontsize)
    if title:
        fig.text(0.5, 1 - 0.5 * top / H, title, ha="center", va="center", fontsize=fontsize + 1, weight="bold")
    if legend:
        handles = [Patch(facecolor=tuple(c), edgecolor="0.4", label=str(n)) for c, n in legend]
        fig.legend(handles=handles, loc="center", bbox_to_anchor=(0.5, 0.5 * bottom / H), ncol=len(handles),
                   fontsize=fontsize - 1, frameon=False)
    return fig


def _section_rgb(labels, colours):
    rgb = np.ones(labels.shape + (3,))
    for k, c in enumerate(colours):
        rgb[labels == k + 1] = c
    rgb[labels == LABEL_GAP] = SECTION_COLOURS["gap"]
    rgb[labels == LABEL_OVERLAP] = SECTION_COLOURS["overlap"]
    rgb[labels == LABEL_FREE_SHELL] = SECTION_COLOURS["free_shell"]
    return rgb


def section_figure(sections, *, row_labels, col_labels, title: str = "", dpi: int = 110):
    """Cut-aways (x-z sections of the grid fields): phase colours, gap magenta, overlap black.

    Parameters
    ----------
    sections : list of rows of mappings
        Each with ``labels`` (uint8 (n0, n1), :func:`mpfluids.metrics.defects.section_labels`),
        ``extent`` ((4,) [m]), ``colors`` ((n_phases, 3) RGB in [0, 1]) and ``names``
        ((n_phases,) str).
    row_labels, col_labels, title, dpi
        As in :func:`compose_grid`.

    Returns
    -------
    matplotlib.figure.Figure
    """
    nr, nc = len(sections), len(sections[0])
    ext = np.array([[d["extent"] for d in row] for row in sections]).reshape(-1, 4)
    x0, x1, z0, z1 = ext[:, 0].min(), ext[:, 1].max(), ext[:, 2].min(), ext[:, 3].max()
    aspect = (z1 - z0) / max(x1 - x0, 1e-9)
    height = nr * (3.4 * aspect + 0.45) + 1.1
    fig, axes = plt.subplots(nr, nc, figsize=(3.4 * nc + 0.6, height), squeeze=False)
    for i, row in enumerate(sections):
        for j, d in enumerate(row):
            ax = axes[i][j]
            rgb = _section_rgb(d["labels"], d["colors"])
            e = d["extent"]
            ax.imshow(np.transpose(rgb, (1, 0, 2)), origin="lower", extent=(e[0], e[1], e[2], e[3]),
                      interpolation="nearest")
            ax.set_xlim(x0, x1)
            ax.set_ylim(z0, z1)
            ax.tick_params(labelsize=7)
            if i == nr - 1:
                ax.set_xlabel("x [m]", fontsize=8)
    _label_grid(axes, row_labels, col_labels, fontsize=9, row_suffix="\nz [m]")
    d0 = sections[0][0]
    handles = [Patch(color=c, label=str(n)) for c, n in zip(d0["colors"], d0["names"])]
    handles += [Patch(color=SECTION_COLOURS["gap"], label="gap (void inside the fluid)"),
                Patch(color=SECTION_COLOURS["overlap"], label="overlap (two phases)"),
                Patch(color=SECTION_COLOURS["free_shell"], label="unclaimed within h of the free surface")]
    fig.legend(handles=handles, loc="lower center", ncol=min(len(handles), 3), fontsize=8, frameon=False)
    if title:
        fig.suptitle(title, fontsize=10)
    return _layout(fig, dpi, rect=(0, 0.65 / height, 1, 1 - 0.35 / height))


def _time_axis(ax):
    ax.set_xlabel("t [s]", fontsize=8)
    ax.grid(alpha=0.3)
    ax.tick_params(labelsize=7)


def _scene_rows(table, ncols: int, *, width: float, row_height: float):
    """A figure with a row of ``ncols`` axes per scene of ``table``; yields its rows too."""
    scenes = sorted(table.scene.unique())
    fig, axes = plt.subplots(len(scenes), ncols, figsize=(width, row_height * len(scenes) + 0.4), squeeze=False)
    return fig, axes, [(s, axes[i], table[table.scene == s]) for i, s in enumerate(scenes)]


def plot_defects(surfaces, *, dpi: int = 110):
    """Gap and overlap thickness [d] per method over time, one row per scene.

    Parameters
    ----------
    surfaces : pandas.DataFrame
        ``surfaces.csv``: scene, method, time [s], gap_thickness_d, overlap_thickness_d [d].
    dpi : int
        Figure resolution [dots per inch].

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig, axes, rows = _scene_rows(surfaces, 2, width=9, row_height=2.6)
    for s, row, g in rows:
        for ax, (q, lab) in zip(row, (("gap_thickness_d", "gap"), ("overlap_thickness_d", "overlap"))):
            for m, gm in g.groupby("method"):
                c, mk = METHOD_STYLE.get(m, ("k", "x"))
                gm = gm.sort_values("time")
                ax.plot(gm["time"], gm[q], marker=mk, color=c, label=m)
            ax.set_title(f"{s}: {lab}", fontsize=9)
            _time_axis(ax)
            ax.set_ylabel(f"{lab} volume / interface area [d]", fontsize=8)
            ax.set_ylim(bottom=0)
    axes[0][0].legend(fontsize=8)
    return _layout(fig, dpi)


def plot_health(health, *, dpi: int = 110):
    """Density error (mean, max) per phase, wrong-order fraction and kinetic energy over time, a row per scene.

    Parameters
    ----------
    health : pandas.DataFrame
        ``health.csv``: scene, frame, time [s], phase, phase_name, density_error_mean,
        density_error_max [1], wrong_order_fraction [1], kinetic_energy [J].
    dpi : int
        As in :func:`plot_defects`.

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig, _, rows = _scene_rows(health, 3, width=12, row_height=2.7)
    for s, row, g in rows:
        ax = row[0]
        for _, gp in g.groupby("phase"):
            gp = gp.sort_values("time")
            name = gp.phase_name.iloc[0]
            line, = ax.plot(gp["time"], gp["density_error_mean"], label=f"{name} mean")
            ax.plot(gp["time"], gp["density_error_max"], ls="--", color=line.get_color(), label=f"{name} max")
        ax.set_title(f"{s}: density error rho/rho0 - 1", fontsize=9)
        ax.legend(fontsize=6, ncol=2)
        f = g.groupby("frame").first().sort_values("time")
        row[1].plot(f["time"], f["wrong_order_fraction"], color="k")
        row[1].set_ylim(-0.03, 1.03)
        row[1].set_title(f"{s}: heavier-above-lighter pair fraction", fontsize=9)
        row[2].plot(f["time"], f["kinetic_energy"], color="tab:purple")
        row[2].set_title(f"{s}: kinetic energy [J]", fontsize=9)
        for ax in row:
            _time_axis(ax)
    return _layout(fig, dpi)


def plot_density_contrast(profile, *, dpi: int = 110):
    """Layer-mean density across a 1000/200 interface, standard vs modified (paper Figure 2).

    Parameters
    ----------
    profile : pandas.DataFrame
        :func:`mpfluids.metrics.density_contrast.density_profile`.
    dpi : int
        As in :func:`plot_defects`.

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig, ax = plt.subplots(figsize=(6, 3.6))
    ax.step(profile["z_rel"], profile["rest_density"], where="mid", color="0.6", lw=3, alpha=0.6, label="rest density")
    for k, (_, g) in enumerate(profile.groupby("phase")):  # no line drawn across the interface
        ax.plot(g["z_rel"], g["standard"], "o-", color="tab:red", label="standard (Eq. 3)" if k == 0 else None)
        ax.plot(g["z_rel"], g["modified"], "s--", color="tab:blue", mfc="none", ms=8,
                label="modified (Eq. 8)" if k == 0 else None)
    ax.axvline(0, color="k", lw=0.8)
    ax.set_xlabel("distance from the interface [d]")
    ax.set_ylabel("layer-mean density [kg/m^3]")
    ax.set_title("Density across a 1000/200 interface (lattice, h = 2d)", fontsize=10)
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    return _layout(fig, dpi)


def plot_iso_sweep(sweep, *, threshold: float = 0.05, dpi: int = 110):
    """Gap and overlap [d] of the per-phase baselines against their iso: lattice and realistic frame.

    Parameters
    ----------
    sweep : pandas.DataFrame
        ``iso_sweep.csv`` (:func:`mpfluids.pipeline.measure.write_iso_sweep`): case,
        case_name, method, iso, gap_d, overlap_d [d], default_iso, best.
    dpi : int
        As in :func:`plot_defects`.

    threshold : float
        The claims' "closed" level [d], drawn as a grey line.

    Returns
    -------
    matplotlib.figure.Figure
        One panel per case; gap solid, overlap dashed (symlog axis: linear below 0.01 d);
        the method's current default iso a dotted vertical line, the iso minimising gap +
        overlap a filled marker on the sum.
    """
    cases = list(dict.fromkeys(sweep["case"]))
    fig, axes = plt.subplots(1, len(cases), figsize=(5.4 * len(cases), 5.2), squeeze=False)
    for ax, case in zip(axes[0], cases):
        g = sweep[sweep.case == case]
        for m, gm in g.groupby("method", sort=False):
            c, mk = METHOD_STYLE.get(m, ("k", "x"))
            gm = gm.sort_values("iso")
            ax.plot(gm["iso"], gm["gap_d"], "-", color=c, label=f"{m}: gap")
            ax.plot(gm["iso"], gm["overlap_d"], "--", color=c, label=f"{m}: overlap")
            ax.axvline(float(gm["default_iso"].iloc[0]), color=c, ls=":", lw=1.2)
            b = gm[gm["best"]].iloc[0]
            ax.plot([b["iso"]], [b["gap_d"] + b["overlap_d"]], marker=mk, color=c, ms=8, ls="none",
                    label=f"{m}: min gap + overlap {b['gap_d'] + b['overlap_d']:.3g} d at iso {b['iso']:.3g}")
        ax.axhline(threshold, color="0.5", lw=0.8)
        ax.text(0.011, threshold * 1.15, f"{threshold:g} d", fontsize=7, color="0.4")
        ax.set_xscale("log")
        ax.set_yscale("symlog", linthresh=0.01)
        ax.set_xlabel("iso value [1] (dotted: current default)", fontsize=8)
        ax.set_ylabel("volume / interface area [d]", fontsize=8)
        ax.set_title(str(g["case_name"].iloc[0]), fontsize=9)
        ax.set_ylim(bottom=0)
        ax.grid(alpha=0.3, which="both")
        ax.tick_params(labelsize=7)
        ax.legend(fontsize=6.5, loc="upper center", bbox_to_anchor=(0.5, -0.16), ncol=2, frameon=False)
    fig.suptitle("Gap and overlap of the per-phase baselines against their iso value", fontsize=10)
    return _layout(fig, dpi)
