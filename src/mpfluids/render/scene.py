"""PyVista off-screen panels of one frame's per-phase meshes (the paper's Figures 7 to 9).

Every panel of one scene shares one :class:`SceneView`: a camera framed on the container
(not on the fluid, so the panels are comparable), the panel's size in pixels, a key and a
fill light fixed to the camera, and the container drawn the same way in every panel: a
cylinder or goblet as glass (translucent, specular, with its silhouette and rim drawn as
lines so the fluid inside stays visible), a box as a pale floor and a faint outline.
Fluid meshes are drawn opaque in the phase colours of the frame file with vertex normals
(area-weighted, from the meshes' outward orientation) for smooth shading.
Panels are returned as images; :mod:`mpfluids.pipeline.render` writes them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pyvista as pv

from ..containers import Cylinder, Goblet
from ..surface import Mesh

__all__ = ["SceneView", "scene_view", "container_mesh", "polydata", "PanelRenderer", "render_panel"]

#: Viewing direction (from the focal point towards the camera, before normalising) per
#: container kind: the box from the front-left and above (both columns, the floor and the
#: layers in view); the cylinder and the goblet nearly level from the front, so that the
#: layers show through the glass and the rim is a narrow ellipse.
_DIRECTIONS = {"box": (-0.42, -1.0, 0.55), "cylinder": (-0.25, -1.0, 0.36), "goblet": (-0.2, -1.0, 0.3)}

_VIEW_ANGLE = 26.0        # vertical field of view [deg]
_MARGIN = 0.05            # fraction of the panel left free on each side of the container
#: Glass: tint, opacity facing the camera and at grazing view (a Fresnel-like rise towards
#: the silhouette, from the fixed camera), and its material.
_GLASS_TINT = (0.80, 0.87, 0.93)
_GLASS_OPACITY = (0.07, 0.45)
_GLASS = dict(ambient=0.25, diffuse=0.45, specular=0.9, specular_power=60.0)
_GLASS_EDGE = dict(color=(0.40, 0.45, 0.50), line_width=2.4)   # [pixels of the super-sampled image]
_FLUID = dict(ambient=0.22, diffuse=0.75, specular=0.2, specular_power=30.0)
#: (position in camera coordinates: camera at +z looking at the origin, +y up; intensity)
_LIGHTS = (((-1.0, 1.3, 1.6), 0.75),   # key: above left, in front
           ((0.8, -0.2, 1.2), 0.5),    # fill: right of the camera, nearly frontal
           ((0.0, 0.6, -1.0), 0.2))    # back: rim on the glass and the fluid's edges


@dataclass(frozen=True)
class SceneView:
    """Camera, panel size and container drawing shared by every panel of one scene.

    Attributes
    ----------
    camera : list
        [position, focal point, view up] [m].
    view_angle : float
        Vertical field of view [deg].
    window_size : (int, int)
        Panel width and height [pixels].
    kind : str
        "box", "cylinder", "goblet" or "bounds" (no container known: the meshes' box).
    lower, upper : ndarray, shape (3,)
        The container's bounds [m].
    glass : list of pyvista.PolyData
        The container's glass surfaces (empty for a box).
    """

    camera: list
    view_angle: float
    window_size: tuple
    kind: str
    lower: np.ndarray
    upper: np.ndarray
    glass: list


def _revolve(profile, center, *, resolution: int = 96) -> pv.PolyData:
    """Surface of revolution of (radius, height) points about the vertical axis through ``center``."""
    prof = np.asarray(profile, float)
    theta = 2 * np.pi * np.arange(resolution) / resolution
    r, z = prof[:, 0][:, None], prof[:, 1][:, None]
    pts = np.stack([center[0] + r * np.cos(theta), center[1] + r * np.sin(theta), z * np.ones_like(theta)],
                   axis=-1).reshape(-1, 3)
    n_p, n_t = prof.shape[0], resolution
    i, j = np.meshgrid(np.arange(n_p - 1), np.arange(n_t), indexing="ij")
    a = (i * n_t + j).ravel()
    b = (i * n_t + (j + 1) % n_t).ravel()
    c, d = a + n_t, b + n_t
    quads = np.column_stack([np.full(a.size, 4), a, b, d, c]).ravel()
    return pv.PolyData(pts, quads).clean(tolerance=1e-9).triangulate()


def container_mesh(container) -> list:
    """The glass of a Cylinder or Goblet container, slightly outside its inner wall.

    A goblet gets a stem and a foot below its bowl (drawn only: the simulation's container
    is the bowl).

    Parameters
    ----------
    container : mpfluids.containers container

    Returns
    -------
    list of pyvista.PolyData
        Empty for a box (drawn as floor and outline).
    """
    if isinstance(container, Cylinder):
        R = container.radius * 1.015
        z0, z1 = container.bottom, container.bottom + container.height
        return [_revolve([[0.0, z0], [R, z0], [R, z1]], container.center)]
    if isinstance(container, Goblet):
        prof = np.asarray(container.profile, float).copy()
        rmax = float(prof[:, 0].max())
        prof[:, 0] += 0.015 * rmax
        prof[0, 0] = 0.0
        z0, z1 = float(prof[0, 1]), float(prof[-1, 1])
        stem = max(z0, 0.3 * (z1 - z0))
        r_stem, r_foot = 0.06 * rmax, 0.5 * rmax
        bowl = _revolve(prof, container.center)
        foot = _revolve([[0.0, z0], [r_stem, z0 - 0.02 * stem], [r_stem, z0 - 0.85 * stem], [r_foot, z0 - 0.97 * stem],
                         [r_foot, z0 - stem], [0.0, z0 - stem]], container.center)
        return [bowl, foot]
    return []


def _glass_rgba(glass: pv.PolyData, eye) -> pv.PolyData:
    """The glass with per-vertex RGBA: clearer where it faces the eye, whiter towards its silhouette."""
    g = glass.compute_normals(point_normals=True, cell_normals=False, auto_orient_normals=False,
                              consistent_normals=True, split_vertices=False)
    to_eye = np.asarray(eye, float) - np.asarray(g.points)
    to_eye /= np.linalg.norm(to_eye, axis=1, keepdims=True)
    facing = np.abs(np.sum(np.asarray(g.point_data["Normals"]) * to_eye, axis=1))
    lo, hi = _GLASS_OPACITY
    alpha = lo + (hi - lo) * (1.0 - facing) ** 4
    rgba = np.empty((g.n_points, 4), dtype=np.uint8)
    rgba[:, :3] = np.round(255 * np.asarray(_GLASS_TINT))
    rgba[:, 3] = np.round(255 * alpha)
    g.point_data["rgba"] = rgba
    return g


def _basis(direction, up=(0.0, 0.0, 1.0)):
    back = np.asarray(direction, float) / np.linalg.norm(direction)
    right = np.cross(-back, up)
    right /= np.linalg.norm(right)
    return back, right, np.cross(right, -back)


def _fit(points, direction, *, view_angle: float, margin: float, aspect=None):
    """Focal point, distance and aspect (width / height) that frame ``points`` as tightly as the margin allows."""
    back, right, up = _basis(direction)
    ty = math.tan(math.radians(0.5 * view_angle)) * (1 - 2 * margin)
    focal = 0.5 * (points.min(axis=0) + points.max(axis=0))
    asp = 1.0 if aspect is None else aspect
    for _ in range(12):  # alternately: distance for the extents, recentre, re-measure the aspect
        rel = points - focal
        a, x, y = -rel @ back, rel @ right, rel @ up   # a: depth beyond the focal point
        dist = float(np.max(np.maximum(np.abs(x) / (ty * asp), np.abs(y) / ty) - a))
        z = dist + a
        px, py = x / z, y / z
        focal = focal + dist * (0.5 * (px.max() + px.min()) * right + 0.5 * (py.max() + py.min()) * up)
        if aspect is None:
            asp = float(np.clip((px.max() - px.min()) / (py.max() - py.min()), 0.5, 2.2))
    return focal, dist, asp


def scene_view(container=None, *, lower=None, upper=None, include=None, height: int = 360,
               window_size=None) -> SceneView:
    """The view every panel of a scene shares, from its container.

    Parameters
    ----------
    container : mpfluids.containers container, optional
        Box, Cylinder or Goblet; None: frame the box ``lower``-``upper`` from the front.
    lower, upper : array_like, shape (3,), optional
        Bounds [m]; default the container's.
    include : array_like, shape (n, 3), optional
        More points to keep in view [m] (e.g. the rims of a scene's emitters).
    height : int
        Panel height [pixels]; the width follows the container's shape on screen.
    window_size : (int, int), optional
        A fixed panel size instead (the container is framed inside it).

    Returns
    -------
    SceneView
    """
    if container is not None:
        b_lo, b_hi = container.bounds()
        lower = b_lo if lower is None else lower
        upper = b_hi if upper is None else upper
    if lower is None or upper is None:
        raise ValueError("scene_view: give a container or both lower and upper bounds")
    lower, upper = np.asarray(lower, float), np.asarray(upper, float)
    if lower.shape != (3,) or upper.shape != (3,) or not np.all(upper > lower):
        raise ValueError(f"scene_view: bounds must be (3,) with upper > lower, got {lower} and {upper}")
    glass = container_mesh(container) if container is not None else []
    kind = ("cylinder" if isinstance(container, Cylinder) else "goblet" if isinstance(container, Goblet)
            else "box" if container is not None else "bounds")
    if glass:
        points = np.concatenate([np.asarray(g.points) for g in glass])
    else:
        points = np.array([[x, y, z] for x in (lower[0], upper[0]) for y in (lower[1], upper[1])
                           for z in (lower[2], upper[2])])
    if include is not None and len(include):
        points = np.concatenate([points, np.asarray(include, float).reshape(-1, 3)])
    direction = np.asarray(_DIRECTIONS.get(kind, _DIRECTIONS["box"]), float)
    direction /= np.linalg.norm(direction)
    fixed = None if window_size is None else window_size[0] / window_size[1]
    focal, dist, aspect = _fit(points, direction, view_angle=_VIEW_ANGLE, margin=_MARGIN, aspect=fixed)
    if window_size is None:
        window_size = (2 * int(round(0.5 * height * aspect)), int(height))
    camera = [tuple(focal + dist * direction), tuple(focal), (0.0, 0.0, 1.0)]
    return SceneView(camera=camera, view_angle=_VIEW_ANGLE, window_size=tuple(int(v) for v in window_size),
                     kind=kind, lower=lower, upper=upper, glass=glass)


def polydata(mesh: Mesh) -> pv.PolyData:
    """The mesh as a PyVista triangle mesh (float64 points, the same faces and winding)."""
    v = np.asarray(mesh.vertices, dtype=np.float64)
    f = np.asarray(mesh.faces, dtype=np.int64)
    return pv.PolyData(v, np.hstack([np.full((f.shape[0], 1), 3, dtype=np.int64), f]).ravel())


def _polydata(mesh: Mesh) -> pv.PolyData:
    # Area-weighted vertex normals from the faces' outward winding (no re-orienting: the
    # extraction's orientation is the truth; VTK's filter is faster than numpy's add.at).
    return polydata(mesh).compute_normals(cell_normals=False, point_normals=True, split_vertices=False,
                                                 consistent_normals=False, auto_orient_normals=False)


class PanelRenderer:
    """One off-screen plotter for all panels of a scene: container, lights and camera set once.

    Parameters
    ----------
    view : SceneView
    colours : array_like, shape (n_phases, 3)
        Phase colours, RGB in [0, 1].

    Use as a context manager; :meth:`render` returns one panel per call.
    """

    def __init__(self, view: SceneView, colours):
        self.view = view
        self.colours = [tuple(float(c) for c in rgb) for rgb in np.asarray(colours, float)]
        pv.OFF_SCREEN = True
        p = pv.Plotter(off_screen=True, window_size=list(view.window_size), lighting="none")
        p.set_background("white")
        for pos, intensity in _LIGHTS:
            p.add_light(pv.Light(position=pos, focal_point=(0, 0, 0), light_type="camera light", intensity=intensity))
        lo, hi = view.lower, view.upper
        if view.glass:
            for g in view.glass:
                p.add_mesh(_glass_rgba(g, view.camera[0]), scalars="rgba", rgba=True, smooth_shading=True,
                           **_GLASS)
                p.add_silhouette(g, feature_angle=None, **_GLASS_EDGE)
                rims = g.extract_feature_edges(boundary_edges=True, feature_edges=False, manifold_edges=False,
                                               non_manifold_edges=False)
                if rims.n_points:
                    p.add_mesh(rims, lighting=False, **_GLASS_EDGE)
        else:
            size = float(np.linalg.norm(hi - lo))
            floor = pv.Plane(center=(0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1]), lo[2] - 2e-3 * size),
                             direction=(0, 0, 1), i_size=hi[0] - lo[0], j_size=hi[1] - lo[1])
            p.add_mesh(floor, color=(0.9, 0.9, 0.88), ambient=0.5, diffuse=0.5, specular=0.0)
            box = pv.Box(bounds=(lo[0], hi[0], lo[1], hi[1], lo[2], hi[2]))
            p.add_mesh(box.outline(), color=(0.68, 0.68, 0.68), line_width=1.6, lighting=False)
        # No depth peeling: Mesa's off-screen contexts draw nothing translucent with it; one
        # glass layer over opaque fluid blends correctly without.
        # Super-sampling: the glass's edge lines and the fluid's outlines without jaggies (FXAA
        # does not work in Mesa's off-screen contexts).
        p.enable_anti_aliasing("ssaa")
        p.camera_position = view.camera
        p.camera.view_angle = view.view_angle
        self._plotter = p

    def render(self, meshes, *, title: str | None = None, cull_back_faces: bool = False) -> np.ndarray:
        """One panel: the phase meshes over the scene's container.

        Parameters
        ----------
        meshes : sequence of mpfluids.surface.Mesh
            One per phase, in the order of the colours [m]; empty ones are skipped.
        title : str, optional
            Text in the panel's top left corner.
        cull_back_faces : bool
            Draw only the faces that face the camera. For meshes cut open by a box: one
            looks into the bodies, and where two phases share their interface faces (as
            partition's do) both lie in one place, so that the depth test picks between
            them pixel by pixel (a speckle of both colours); the face turned to the camera
            is the surface seen from that side.

        Returns
        -------
        uint8 ndarray, shape (height, width, 3)
        """
        if len(meshes) > len(self.colours):
            raise ValueError(f"{len(meshes)} meshes but {len(self.colours)} phase colours")
        p = self._plotter
        actors = []
        for mesh, c in zip(meshes, self.colours):
            if mesh.n_triangles == 0:
                continue
            actors.append(p.add_mesh(_polydata(mesh), color=c, smooth_shading=True, reset_camera=False,
                                     culling="back" if cull_back_faces else None, **_FLUID))
        if title:
            actors.append(p.add_text(title, font_size=10, color="black"))
        p.camera_position = self.view.camera
        p.camera.view_angle = self.view.view_angle
        p.reset_camera_clipping_range()
        image = np.asarray(p.screenshot(return_img=True))[..., :3].astype(np.uint8)
        for a in actors:
            p.remove_actor(a, render=False)
        return image

    def close(self):
        self._plotter.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def render_panel(meshes, colours, *, lower=None, upper=None, window_size=(640, 480), title: str | None = None,
                 container=None, include=None) -> np.ndarray:
    """Render one frame's phase meshes off-screen (one panel, see :class:`PanelRenderer`).

    Parameters
    ----------
    meshes : sequence of mpfluids.surface.Mesh
        One per phase [m]; empty ones are skipped.
    colours : array_like, shape (n_phases, 3)
        RGB in [0, 1].
    lower, upper : array_like, shape (3,), optional
        Bounds to frame [m]; default the container's.
    window_size : (int, int)
        Width and height [pixels].
    title : str, optional
    container : container, optional
        Its glass (cylinder, goblet) or floor and outline (box) are drawn.
    include : array_like, shape (n, 3), optional
        More points to keep in view [m] (:func:`scene_view`).

    Returns
    -------
    uint8 ndarray, shape (height, width, 3)
    """
    view = scene_view(container, lower=lower, upper=upper, include=include, window_size=window_size)
    with PanelRenderer(view, colours) as r:
        return r.render(meshes, title=title)
