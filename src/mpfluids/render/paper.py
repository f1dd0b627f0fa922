"""The paper's scenes in one table: what Tables 1 and 2 and section 7 give, and how its figures are laid out.

Read by the report (the paper's column of the scenes table) and by the workflow's plan
(the default panel layout of each scene's figure).
"""

from __future__ import annotations

__all__ = ["PAPER_SCENES", "METHOD_LABELS", "figure_layout", "panel_grid"]

#: Per paper scene: ``figure`` number and ``table`` (None: not in a table), particles per
#: phase, rest densities [kg/m^3], ``h`` and ``d`` [m], ``domain``; and the figure's layout:
#: ``rows`` "frames" (a row per frame, a column per method: Fig. 7) or "methods" (a row per
#: method), ``methods`` shown (None: all of the run's; Fig. 8 shows anisotropic and multiphase,
#: and this project's ``partition`` is shown beside them).
PAPER_SCENES = {
    "dam_break_2phase": dict(figure=7, table="Table 1", particles={"blue": 126000, "yellow": 126000},
                             densities={"blue": 200, "yellow": 1000}, h=0.2, d=0.1, domain="24 m cube",
                             rows="frames", methods=None),
    "cylinder_3phase": dict(figure=8, table="Table 2", particles={"red": 13325, "blue": 13325, "yellow": 13325},
                            densities={"red": 300, "blue": 900, "yellow": 100}, h=0.2, d=0.1,
                            domain="cylinder (size not given)", rows="methods",
                            methods=["anisotropic", "multiphase", "partition"]),
    "cocktail": dict(figure=9, table=None, particles={"yellow": 30005, "red": 109802},
                     densities={"yellow": 300, "red": 1000}, h=0.2, d=0.1, domain="goblet (size not given)",
                     rows="methods", methods=None),
}


#: Panel label of each method: what it is and whose it is; the paper's own method is
#: "multiphase" (its Figures 7c and 8b).
METHOD_LABELS = {"symmetric": "symmetric kernels (Müller et al. 2003)",
                 "anisotropic": "anisotropic kernels (Yu & Turk 2013)",
                 "multiphase": "the paper's method (Wang et al. 2019)",
                 "partition": "partition (this project)"}


def figure_layout(scene: str) -> dict:
    """Default layout of a scene's figure.

    Parameters
    ----------
    scene : str
        Scene name; a scene not in the paper gets a row per method and no figure number.

    Returns
    -------
    dict
        ``number`` (the paper's figure, or None), ``rows`` ("frames" or "methods") and,
        where the paper shows only some methods, ``methods``.
    """
    paper = PAPER_SCENES.get(scene)
    if paper is None:
        return dict(number=None, rows="methods")
    out = dict(number=paper["figure"], rows=paper["rows"])
    if paper["methods"] is not None:
        out["methods"] = list(paper["methods"])
    return out


def panel_grid(methods, frames, times, *, rows: str) -> dict:
    """Which panel goes where in a scene's figure, and the labels of its rows and columns.

    Methods are lettered (a), (b), ... in the order given, as the paper letters its
    figures' columns (Figure 7) and rows (Figure 8).

    Parameters
    ----------
    methods : sequence of str
        The methods shown, in order.
    frames : sequence of int
        The frames shown, in order.
    times : sequence of float
        Each frame's time [s], same length as ``frames``.
    rows : str
        "methods" (a row per method, time running left to right: Figures 8 and 9) or
        "frames" (a row per frame, time running down, a column per method: Figure 7).

    Returns
    -------
    dict
        ``cells``: list of rows, each a list of (method, frame); ``row_labels`` and
        ``col_labels``: lists of str; ``method_labels``: method -> its lettered label.

    Raises
    ------
    ValueError
        ``rows`` is neither value, ``times`` and ``frames`` differ in length, or no
        methods or frames are given.
    """
    methods, frames, times = list(methods), [int(f) for f in frames], [float(t) for t in times]
    if rows not in ("methods", "frames"):
        raise ValueError(f"rows must be 'methods' or 'frames', got {rows!r}")
    if len(times) != len(frames):
        raise ValueError(f"{len(frames)} frames but {len(times)} times")
    if not methods or not frames:
        raise ValueError(f"a figure needs at least one method and one frame, got {methods} and {frames}")
    mlab = {m: f"({chr(ord('a') + k)}) {METHOD_LABELS.get(m, m)}" for k, m in enumerate(methods)}
    tlab = [f"t = {t:.2f} s" for t in times]
    if rows == "methods":
        cells = [[(m, f) for f in frames] for m in methods]
        return dict(cells=cells, row_labels=[mlab[m] for m in methods], col_labels=tlab, method_labels=mlab)
    cells = [[(m, f) for m in methods] for f in frames]
    return dict(cells=cells, row_labels=tlab, col_labels=[mlab[m] for m in methods], method_labels=mlab)
