"""Figures: the paper's panel layouts from a config, and what a panel shows (colours, glass, framing)."""

import colorsys
from pathlib import Path

import numpy as np
import pytest
import yaml
from scipy.ndimage import binary_erosion

from mpfluids.containers import Box, Cylinder, Goblet
from mpfluids.pipeline.plan import Plan
from mpfluids.render.paper import panel_grid
from mpfluids.render.plots import compose_grid
from mpfluids.render.scene import PanelRenderer, scene_view
from mpfluids.surface import Mesh

ROOT = Path(__file__).resolve().parents[2]
BLUE = (0.2, 0.4, 1.0)
RED = (0.85, 0.1, 0.15)


def sphere(centre, radius, n=48):
    """A UV sphere, faces counter-clockwise seen from outside."""
    th = np.linspace(0, np.pi, n + 1)[1:-1]
    ph = 2 * np.pi * np.arange(2 * n) / (2 * n)
    t, p = np.meshgrid(th, ph, indexing="ij")
    ring = np.column_stack([np.sin(t).ravel() * np.cos(p).ravel(), np.sin(t).ravel() * np.sin(p).ravel(),
                            np.cos(t).ravel()])
    v = np.vstack([ring, [[0, 0, 1], [0, 0, -1]]]) * radius + np.asarray(centre, float)
    m, top, bot = 2 * n, len(v) - 2, len(v) - 1
    faces = []
    for i in range(n - 2):
        for j in range(m):
            a, b = i * m + j, i * m + (j + 1) % m
            c, d = a + m, b + m
            faces += [(a, c, b), (b, c, d)]
    for j in range(m):
        faces.append((top, j, (j + 1) % m))
        faces.append((bot, (n - 2) * m + (j + 1) % m, (n - 2) * m + j))
    mesh = Mesh(v, np.array(faces, dtype=np.int64))
    # Outward winding, checked: the signed volume is positive.
    f = mesh.faces
    vol = np.einsum("ij,ij->i", v[f[:, 0]], np.cross(v[f[:, 1]], v[f[:, 2]])).sum() / 6
    assert vol > 0
    return mesh


def hue(rgb):
    return colorsys.rgb_to_hsv(*(np.asarray(rgb, float) / (255 if np.max(rgb) > 1 else 1)))[0]


def test_panel_grid_is_the_papers_layout_for_the_default_config():
    cfg = yaml.safe_load((ROOT / "config" / "config.yaml").read_text())
    plan = Plan(cfg, root=ROOT)
    times = {s: plan.scene(s)["extract_times"] for s in plan.scene_names()}
    # Figure 7: a column per method, (a) symmetric, (b) anisotropic, (c) the paper's; time runs down.
    lay = plan.figure("dam_break_2phase")
    g = panel_grid(lay["methods"], lay["frames"], times["dam_break_2phase"], rows=lay["rows"])
    assert len(g["cells"]) == len(times["dam_break_2phase"]) and len(g["cells"][0]) == len(cfg["methods"])
    assert [c[0] for c in g["cells"][0]] == cfg["methods"]
    assert g["col_labels"][0].startswith("(a) symmetric") and g["col_labels"][1].startswith("(b) anisotropic")
    assert g["col_labels"][2].startswith("(c) the paper's method")
    assert g["row_labels"] == [f"t = {t:.2f} s" for t in times["dam_break_2phase"]]
    # Figure 8: a row per method, (a) anisotropic, (b) the paper's; time runs left to right.
    lay = plan.figure("cylinder_3phase")
    g = panel_grid(lay["methods"], lay["frames"], times["cylinder_3phase"], rows=lay["rows"])
    assert g["row_labels"][0].startswith("(a) anisotropic") and g["row_labels"][1].startswith("(b) the paper's")
    assert [row[0][0] for row in g["cells"]] == lay["methods"]
    assert [f for _, f in g["cells"][0]] == lay["frames"]
    assert g["col_labels"] == [f"t = {t:.2f} s" for t in times["cylinder_3phase"]]


def test_panel_grid_follows_any_profile_and_refuses_a_bad_layout():
    g = panel_grid(["multiphase"], [0, 20], [0.0, 2.0], rows="methods")      # smoke: 1 method x 2 frames
    assert g["cells"] == [[("multiphase", 0), ("multiphase", 20)]]
    g = panel_grid(["a", "b"], [1, 2, 3, 4, 5], [0.1, 0.2, 0.3, 0.4, 0.5], rows="frames")  # 5 times
    assert np.shape(g["cells"])[:2] == (5, 2)
    with pytest.raises(ValueError, match="rows"):
        panel_grid(["a"], [1], [0.1], rows="columns")
    with pytest.raises(ValueError, match="times"):
        panel_grid(["a"], [1, 2], [0.1], rows="methods")


def test_a_sphere_shows_its_colour_in_the_middle_of_its_panel_without_blown_highlights():
    box = Box(lower=np.zeros(3), upper=np.array([6.0, 6.0, 6.0]))
    view = scene_view(box, height=200)
    focal = np.asarray(view.camera[1])
    with PanelRenderer(view, [BLUE]) as r:
        empty = r.render([Mesh.empty()])
        img = r.render([sphere(focal, 1.8)])
        again = r.render([sphere(focal, 1.8)])
    assert np.array_equal(img, again)                      # deterministic
    h, w, _ = img.shape
    assert (w, h) == view.window_size
    mid = img[h // 2 - 3:h // 2 + 4, w // 2 - 3:w // 2 + 4].reshape(-1, 3).mean(axis=0)
    assert abs(hue(mid) - hue(BLUE)) < 0.02
    assert colorsys.rgb_to_hsv(*(mid / 255))[1] > 0.5       # saturated: lit, not washed out
    # Highlights stay coloured: no white pixels on the sphere (the pixels it changes, less
    # the anti-aliased rim that blends into the background).
    changed = np.abs(img.astype(int) - empty.astype(int)).sum(axis=2) > 30
    disc = img[binary_erosion(changed, iterations=2)]
    assert len(disc) > 0.05 * h * w
    assert not np.any(disc.min(axis=1) > 235)


@pytest.mark.parametrize("container", [
    Cylinder(center=np.array([3.0, 3.0]), radius=3.0, bottom=0.0, height=8.0, closed=True),
    Goblet(profile=np.array([[0, 1.0], [1.5, 1.1], [2.6, 1.6], [3.4, 2.6], [3.8, 4.0], [3.9, 5.5], [3.8, 7.0]]),
           center=np.array([0.0, 0.0])),
], ids=["cylinder", "goblet"])
def test_glass_is_see_through_and_visible(container):
    view = scene_view(container, height=200)
    lo, hi = container.bounds()
    centre = 0.5 * (lo + hi)
    centre[2] = lo[2] + 0.45 * (hi[2] - lo[2])
    with PanelRenderer(view, [RED]) as r:
        empty = r.render([Mesh.empty()])
        full = r.render([sphere(centre, 0.3 * (hi[0] - lo[0]))])
    changed = np.abs(full.astype(int) - empty.astype(int)).sum(axis=2) > 60
    ys, xs = np.nonzero(changed)
    y, x = int(np.median(ys)), int(np.median(xs))
    # Behind the front glass the fluid's hue shows, only a little paler.
    px = full[y - 2:y + 3, x - 2:x + 3].reshape(-1, 3).mean(axis=0)
    assert abs(hue(px) - hue(RED)) < 0.03 or abs(hue(px) - hue(RED)) > 0.97
    assert colorsys.rgb_to_hsv(*(px / 255))[1] > 0.5
    # The glass itself shows: tinted but light where no fluid is behind it, with dark edge lines.
    glass = empty[np.abs(empty.astype(int) - 255).sum(axis=2) > 6]
    assert len(glass) > 0.2 * empty.shape[0] * empty.shape[1]
    assert np.median(glass.mean(axis=1)) > 190
    assert glass.mean(axis=1).min() < 150


@pytest.mark.parametrize("container", [
    Box(lower=np.zeros(3), upper=np.array([12.0, 6.0, 10.0])),
    Cylinder(center=np.array([3.0, 3.0]), radius=3.0, bottom=0.0, height=8.0, closed=True),
], ids=["box", "cylinder"])
def test_the_container_fills_its_panel_without_touching_the_edges(container):
    view = scene_view(container, height=160)
    with PanelRenderer(view, [BLUE]) as r:
        img = r.render([Mesh.empty()])
    ink = np.abs(img.astype(int) - 255).sum(axis=2) > 15
    assert not ink[[0, -1], :].any() and not ink[:, [0, -1]].any()   # nothing clipped
    ys, xs = np.nonzero(ink)
    h, w = ink.shape
    assert ys.max() - ys.min() > 0.8 * h and xs.max() - xs.min() > 0.8 * w   # and nothing wasted


def test_compose_grid_keeps_every_panel_at_its_pixel_size():
    panels = [[np.full((50, 40, 3), 255 * k // 6, np.uint8) for k in range(3 * i, 3 * i + 3)] for i in range(2)]
    fig = compose_grid(panels, row_labels=["(a) one", "(b) two"], col_labels=["t = 0", "t = 1", "t = 2"],
                       title="x", legend=[(BLUE, "blue"), (RED, "red")], dpi=100)
    w, h = fig.get_size_inches() * fig.dpi
    assert w > 3 * 40 and h > 2 * 50
    fig.canvas.draw()
    img = np.asarray(fig.canvas.buffer_rgba())[..., :3]
    for k in range(6):   # each panel's grey appears over its full 50 x 40 pixels
        assert (np.abs(img.astype(int) - 255 * k // 6).max(axis=2) == 0).sum() >= 50 * 40
    with pytest.raises(ValueError, match="labels"):
        compose_grid(panels, row_labels=["one"], col_labels=["t = 0", "t = 1", "t = 2"])
