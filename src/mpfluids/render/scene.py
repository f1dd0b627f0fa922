"""PyVista off-screen panels of one frame's per-phase meshes (the paper's Figures 7 to 9).

Every panel of one scene uses the same camera (:func:`scene_camera`, from the container's
bounds) and the phase colours stored in the frame file (the scene file's ``color``).
Panels are returned as images; :mod:`mpfluids.pipeline.render` writes them.
"""

from __future__ import annotations

import numpy as np
import pyvista as pv

from ..containers import Cylinder, Goblet
from ..surface import Mesh

__all__ = ["scene_camera", "container_mesh", "render_panel"]


def scene_camera(lower, upper) -> list:
    """Camera looking at the container from the front (-y), above and to the left.

    Parameters
    ----------
    lower, upper : array_like, shape (3,)
        Container bounds [m].

    Returns
    -------
    list
        [position, focal point, view up], each a 3-tuple [m] (view up: unit vector).
    """
    lower, upper = np.asarray(lower, float), np.asarray(upper, float)
    centre = 0.5 * (lower + upper)
    size = float(np.linalg.norm(upper - lower))
    direction = np.array([-0.45, -1.0, 0.65])
    direction /= np.linalg.norm(direction)
    focal = centre.copy()
    focal[2] = lower[2] + 0.35 * (upper[2] - lower[2])
    return [tuple(focal + 1.15 * size * direction), tuple(focal), (0.0, 0.0, 1.0)]


def _polydata(mesh: Mesh) -> pv.PolyData:
    v = np.asarray(mesh.vertices, dtype=np.float64)
    f = np.asarray(mesh.faces, dtype=np.int64)
    cells = np.hstack([np.full((f.shape[0], 1), 3, dtype=np.int64), f]).ravel()
    return pv.PolyData(v, cells)


def container_mesh(container):
    """A translucent wall for a Cylinder or Goblet container.

    Parameters
    ----------
    container : mpfluids.containers container

    Returns
    -------
    pyvista.PolyData or None
        None for a box (its outline is drawn).
    """
    if isinstance(container, Cylinder):
        return pv.Cylinder(center=(container.center[0], container.center[1], container.bottom + 0.5 * container.height),
                           direction=(0, 0, 1), radius=container.radius, height=container.height, resolution=72,
                           capping=False)
    if isinstance(container, Goblet):
        prof = np.asarray(container.profile, float)
        pts = np.column_stack([prof[:, 0], np.zeros(len(prof)), prof[:, 1]])
        wall = pv.lines_from_points(pts).extrude_rotate(resolution=72, capping=False)
        wall.points[:, 0] += container.center[0]
        wall.points[:, 1] += container.center[1]
        return wall
    return None


def render_panel(meshes, colours, *, lower, upper, window_size=(640, 480), title: str | None = None,
                 container=None) -> np.ndarray:
    """Render one frame's phase meshes off-screen.

    Parameters
    ----------
    meshes : sequence of mpfluids.surface.Mesh
        One per phase [m]; empty ones are skipped.
    colours : array_like, shape (n_phases, 3)
        RGB in [0, 1].
    lower, upper : array_like, shape (3,)
        Container bounds [m] (outline, floor and camera).
    window_size : (int, int)
        Width and height [pixels].
    title : str, optional
    container : container, optional
        Drawn as a translucent wall when it is a cylinder or goblet.

    Returns
    -------
    uint8 ndarray, shape (height, width, 3)
    """
    pv.OFF_SCREEN = True
    p = pv.Plotter(off_screen=True, window_size=list(window_size))
    p.set_background("white")
    lower, upper = np.asarray(lower, float), np.asarray(upper, float)
    box = pv.Box(bounds=(lower[0], upper[0], lower[1], upper[1], lower[2], upper[2]))
    p.add_mesh(box.outline(), color=(0.55, 0.55, 0.55), line_width=1.5)
    wall = container_mesh(container) if container is not None else None
    if wall is None:
        floor = pv.Plane(center=(0.5 * (lower[0] + upper[0]), 0.5 * (lower[1] + upper[1]), lower[2]),
                         direction=(0, 0, 1), i_size=upper[0] - lower[0], j_size=upper[1] - lower[1])
        p.add_mesh(floor, color=(0.85, 0.85, 0.85))
    else:
        p.add_mesh(wall, color=(0.6, 0.65, 0.7), opacity=0.18, smooth_shading=True)
    for mesh, c in zip(meshes, colours):
        if mesh.n_triangles == 0:
            continue
        poly = _polydata(mesh).compute_normals(auto_orient_normals=False, consistent_normals=False)
        p.add_mesh(poly, color=tuple(float(x) for x in c), smooth_shading=True, specular=0.3)
    p.camera_position = scene_camera(lower, upper)
    # Frame the container (not the fluid), so every panel of a scene has the same view.
    p.reset_camera(bounds=(lower[0], upper[0], lower[1], upper[1], lower[2], upper[2]))
    p.camera.zoom(1.1)
    if title:
        p.add_text(title, font_size=10, color="black")
    image = np.asarray(p.screenshot(return_img=True))[..., :3].astype(np.uint8)
    p.close()
    return image
