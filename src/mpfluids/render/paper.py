"""The paper's scenes in one table: what Tables 1 and 2 and section 7 give, and how its figures are laid out.

Read by the report (the paper's column of the scenes table) and by the workflow's plan
(the default panel layout of each scene's figure).
"""

from __future__ import annotations

__all__ = ["PAPER_SCENES", "figure_layout"]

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
