"""Cycles panels: the config's render settings, finding Blender's Python, and one small ray-traced frame.

The render test runs Blender (``bpy``, the ``blender`` extra, in a venv of its own: see
:func:`mpfluids.render.cycles.bpy_python`) on three coloured drops in a glass box, at a few
tens of pixels and a few samples. Known answers: the phase colours given (each of three drops shows
with its hue), the glass's tint (Cycles' glass colour multiplies what is seen through it: bluer
inside the box's outline than outside), and the ground: grey and neutral outside the box,
with the layers' shadow on it. It is skipped only where no Python with bpy can be run.
"""

from __future__ import annotations

import colorsys
import math
import subprocess
from pathlib import Path

import numpy as np
import pytest
import yaml
from matplotlib.path import Path as Polygon
from scipy.spatial import ConvexHull

from mpfluids.containers import Box
from mpfluids.pipeline.render import render_cycles_panels
from mpfluids.render.cycles import ENGINES, CyclesError, RenderParams, box_glass, bpy_python, render_settings
from mpfluids.render.scene import scene_view
from mpfluids.surface import Mesh
from test_render import sphere

ROOT = Path(__file__).resolve().parents[2]
COLOURS = {"red": (0.85, 0.1, 0.15), "blue": (0.15, 0.35, 0.95), "yellow": (0.95, 0.8, 0.1)}


def test_the_schema_states_the_render_settings_of_the_dataclass():
    schema = yaml.safe_load((ROOT / "workflow" / "schemas" / "config.schema.yaml").read_text())
    props = schema["properties"]["render"]["properties"]
    assert props["engine"]["enum"] == list(ENGINES) and props["engine"]["default"] == ENGINES[0]
    specs = RenderParams.specs()
    assert sorted(props) == sorted(["engine", *specs])
    for name, s in specs.items():
        p = props[name]
        assert p["default"] == s.default, name
        assert p["type"] == {"int": "integer", "float": "number", "bool": "boolean"}[s.kind], name
        assert (p.get("minimum"), p.get("maximum")) == (s.ge, s.le), name
        assert p["description"], name


def test_render_settings_default_to_pyvista_and_name_a_bad_key():
    engine, params = render_settings(None, where="cfg: render")
    assert engine == "pyvista" and params == RenderParams()
    engine, params = render_settings({"engine": "cycles", "samples": 8, "panel_height": 120}, where="cfg: render")
    assert engine == "cycles" and (params.samples, params.panel_height, params.denoise) == (8, 120, True)
    with pytest.raises(ValueError, match=r"cfg: render: engine = 'povray': allowed pyvista, cycles"):
        render_settings({"engine": "povray"}, where="cfg: render")
    with pytest.raises(ValueError, match=r"cfg: render: unknown key\(s\) 'sample'.*did you mean 'samples'"):
        render_settings({"sample": 8}, where="cfg: render")
    with pytest.raises(ValueError, match=r"cfg: render: samples = 0: allowed an integer >= 1"):
        render_settings({"samples": 0}, where="cfg: render")


def test_bpy_python_takes_the_variable_then_this_python_then_the_venv(tmp_path, monkeypatch):
    monkeypatch.setenv("MPFLUIDS_BPY_PYTHON", "/opt/blender/python")
    assert bpy_python() == "/opt/blender/python"
    monkeypatch.delenv("MPFLUIDS_BPY_PYTHON")
    monkeypatch.setattr("importlib.util.find_spec", lambda name: None)   # this Python has no bpy
    monkeypatch.setenv("MPFLUIDS_BPY_VENV", str(tmp_path / "none"))
    assert bpy_python() is None
    (tmp_path / "venv" / "bin").mkdir(parents=True)
    (tmp_path / "venv" / "bin" / "python").write_text("")
    monkeypatch.setenv("MPFLUIDS_BPY_VENV", str(tmp_path / "venv"))
    assert bpy_python() == str(tmp_path / "venv" / "bin" / "python")


def test_without_bpy_cycles_says_which_key_and_how_to_install(monkeypatch):
    monkeypatch.setattr("mpfluids.render.cycles.bpy_python", lambda: None)
    view = scene_view(Box(lower=np.zeros(3), upper=np.ones(3)), height=32)
    with pytest.raises(CyclesError, match=r"render.engine: cycles needs .*bpy.*pip install.*render.engine: pyvista"):
        render_cycles_panels(view, [COLOURS["red"]], ["red"], {("m", 0): [Mesh.empty()]})


def test_the_box_glass_is_open_at_the_top_and_wound_outwards():
    v, f = box_glass([0, 0, 0], [2, 1, 1])
    a, b, c = v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]
    n = np.cross(b - a, c - a)
    outward = (a + b + c) / 3 - v.mean(axis=0)
    assert np.all(np.einsum("ij,ij->i", n, outward) > 0)
    # 1.5% of each side outside the box: 2.06 x 1.03 x 1.03; a floor and four walls, no lid.
    assert 0.5 * np.linalg.norm(n, axis=1).sum() == pytest.approx(2.06 * 1.03 + 2 * 1.03 * (2.06 + 1.03))
    assert v[:, 2].max() == pytest.approx(1.015) and v[f][:, :, 2].mean(axis=1).max() < 1.015


def project(view, points):
    """Pixel (column, row from the top) of world points [m] in a SceneView's panel."""
    eye, focal, up = (np.asarray(x, float) for x in view.camera)
    back = (eye - focal) / np.linalg.norm(eye - focal)
    right = np.cross(up, back)
    right /= np.linalg.norm(right)
    true_up = np.cross(back, right)
    rel = np.asarray(points, float) - eye
    depth = -rel @ back
    w, h = view.window_size
    f = 0.5 * h / math.tan(math.radians(0.5 * view.view_angle))
    return np.column_stack([0.5 * w + f * (rel @ right) / depth, 0.5 * h - f * (rel @ true_up) / depth])


def _runnable_bpy():
    python = bpy_python()
    if python is None:
        return None, ("no Python with Blender's bpy (MPFLUIDS_BPY_PYTHON, this Python, ~/.cache/mpfluids/bpy-venv): "
                      "bpy pins numpy<2 and Python 3.11, so it lives in a venv of its own, which .ci/run makes")
    try:
        ok = subprocess.run([python, "-I", "-c", "import bpy"], capture_output=True, timeout=300).returncode == 0
    except (OSError, subprocess.TimeoutExpired) as exc:
        return None, f"{python} cannot be run: {exc}"
    return (python, "") if ok else (None, f"{python} cannot import bpy")


def measures(view, img, box) -> dict:
    """What the render test checks, from an RGB panel in [0, 1] (h, w, 3) of ``box`` holding the COLOURS."""
    h, w, _ = img.shape
    hsv = np.array([colorsys.rgb_to_hsv(*px) for px in img.reshape(-1, 3)]).reshape(h, w, 3)
    fluid = np.zeros((h, w), bool)
    out = dict(shape=(w, h))
    for name, rgb in COLOURS.items():
        dh = np.abs(hsv[..., 0] - colorsys.rgb_to_hsv(*rgb)[0])
        mine = (np.minimum(dh, 1 - dh) < 0.05) & (hsv[..., 1] > 0.4)
        out[name] = mine.sum() / (h * w)
        fluid |= mine
    # The box's outline on screen (the hull of its projected corners), and what is outside it.
    lo, hi = box.bounds()
    xy = project(view, [[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
    hull = Polygon(xy[ConvexHull(xy).vertices])
    cols, rows = np.meshgrid(np.arange(w) + 0.5, np.arange(h) + 0.5)
    centres = np.column_stack([cols.ravel(), rows.ravel()])
    inside = hull.contains_points(centres, radius=-1.5).reshape(h, w) & ~fluid
    outside = ~hull.contains_points(centres, radius=1.5).reshape(h, w)
    out.update(inside=inside.mean(), outside=outside.mean())
    blue_red = img[..., 2] / np.maximum(img[..., 0], 1e-3)
    brightness = img.mean(axis=2)
    out["ground_blue_red"] = float(np.median(blue_red[outside]))
    out["ground_brightness"] = float(np.median(brightness[outside]))
    out["glass_tint"] = float(np.median(blue_red[inside]) / out["ground_blue_red"])
    out["shadow"] = float((brightness[~fluid] < 0.8 * out["ground_brightness"]).mean())
    return out


@pytest.mark.slow
def test_one_small_cycles_frame_shows_every_phase_the_glass_and_the_ground():
    python, why = _runnable_bpy()
    if python is None:
        pytest.skip(why)
    pytest.importorskip("pxr", reason="the meshes go to Blender as USD: needs usd-core (the 'usd' or 'test' extra)")
    box = Box(lower=np.zeros(3), upper=np.array([4.0, 3.0, 3.0]))
    view = scene_view(box, height=48)
    drops = [sphere(c, 0.7, n=16) for c in ([0.85, 1.9, 0.75], [2.0, 1.1, 0.75], [3.15, 1.9, 0.75])]
    out = render_cycles_panels(view, list(COLOURS.values()), list(COLOURS), {("m", 3): drops},
                               params=RenderParams(samples=8), threads=2)
    m = measures(view, out["images"][("m", 3)].astype(float) / 255, box)
    assert m["shape"] == view.window_size
    for name in COLOURS:                        # every phase shows, in its own hue
        assert m[name] >= 0.02, m
    assert m["inside"] > 0.05 and m["outside"] > 0.05, m
    # The ground, outside the box: neutral grey, lit by the sun: brighter than the white world
    # alone would show (strength 0.3: 0.58 in sRGB; without the ground 0.58 was measured, 0.69 with).
    assert 0.63 < m["ground_brightness"] < 0.97 and abs(m["ground_blue_red"] - 1) < 0.03, m
    # The glass: what is seen through it is tinted blue (its colour, applied at every surface
    # crossed; 1.08 measured, 1.00 without the glass).
    assert m["glass_tint"] > 1.04, m
    # Shadows: the drops keep the sun off part of the ground under and beside them (0.16 of the
    # pixels measured, 0.04 without the ground).
    assert m["shadow"] >= 0.08, m


@pytest.mark.slow
def test_closeups_by_cycles_render_each_patch_in_blender_and_show_the_lower_phase(tmp_path, monkeypatch):
    """Known answers: one Blender run per close-up patch (free surface, interface) with every
    method's panel square at ``panel_height``; the interface patch shows only the heavier
    phase's mesh, so its hue is in that row, and the free-surface row shows the light phase's."""
    python, why = _runnable_bpy()
    if python is None:
        pytest.skip(why)
    pytest.importorskip("pxr", reason="the meshes go to Blender as USD: needs usd-core (the 'usd' or 'test' extra)")
    from mpfluids.io.h5part import read_frame
    from mpfluids.io.mesh import write_ply
    from mpfluids.pipeline import render as pipeline_render
    from mpfluids.surface import extract_surfaces

    h5 = ROOT / "resources" / "frames" / "dam_break_2phase.h5"
    fr = read_frame(h5, 0)
    res = extract_surfaces(fr.positions, fr.phase, fr.rest_density, method="symmetric",
                           particle_diameter=fr.particle_diameter, support_radius=fr.support_radius)
    for k, mesh in enumerate(res.meshes):
        write_ply(tmp_path / "symmetric" / f"phase_{k}.ply", mesh.vertices, mesh.faces)
    calls = []
    real = pipeline_render.render_cycles_panels

    def spy(view, colours, names, meshes, **kw):
        out = real(view, colours, names, meshes, **kw)
        calls.append((view, sorted(meshes), {key: img.shape for key, img in out["images"].items()}, out["images"]))
        return out

    monkeypatch.setattr(pipeline_render, "render_cycles_panels", spy)
    png = pipeline_render.render_closeup_figure(h5, {"symmetric": tmp_path / "symmetric"}, methods=["symmetric"],
                                                frame=0, out_png=tmp_path / "closeups.png", title="test",
                                                engine="cycles", params=RenderParams(samples=4, panel_height=40),
                                                threads=2)
    assert png.exists()
    assert [c[1] for c in calls] == [[("symmetric", 0)], [("symmetric", 0)]]   # two patches, one Blender run each
    assert all(c[2] == {("symmetric", 0): (40, 40, 3)} and c[0].kind == "bounds" for c in calls)

    def share(img, rgb):
        hsv = np.array([colorsys.rgb_to_hsv(*px) for px in img.reshape(-1, 3) / 255.0])
        dh = np.abs(hsv[:, 0] - colorsys.rgb_to_hsv(*rgb)[0])
        return float(((np.minimum(dh, 1 - dh) < 0.06) & (hsv[:, 1] > 0.3)).mean())

    blue, yellow = fr.phase_colours
    free, interface = (c[3][("symmetric", 0)] for c in calls)
    assert share(interface, yellow) > 0.05 and share(interface, blue) < 0.01, (share(interface, yellow),
                                                                              share(interface, blue))
    assert share(free, blue) > 0.05, share(free, blue)
