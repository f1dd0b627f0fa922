"""``mpfluids extract --fields`` then ``mpfluids measure`` on a foreign particle file with a
flat interface: the gaps and overlaps the surface tests know (symmetric leaves a void of
about d/4, multiphase none, neither overlaps). The metric counts grid samples of d/4, so
the symmetric void (one sample thick) is resolved to within about half a sample."""

import json

import pytest

import surface_cases as sc
from mpfluids.cli import main
from test_cli_extract import write_foreign


@pytest.fixture(scope="module")
def foreign(tmp_path_factory):
    path = tmp_path_factory.mktemp("measure") / "flat.h5"
    write_foreign(path, sc.flat_interface((16, 16, 12)))
    return path


@pytest.mark.parametrize("method, gap_range", [("symmetric", (0.1, 0.4)), ("multiphase", (0.0, 0.05))])
def test_measure_an_extraction_of_a_flat_interface(tmp_path, foreign, capsys, method, gap_range):
    meshes = tmp_path / method
    assert main(["extract", str(foreign), "--method", method, "--out", str(meshes), "--fields"]) == 0
    out = tmp_path / f"{method}.json"
    assert main(["measure", str(foreign), str(meshes), "--out", str(out)]) == 0
    doc = json.loads(out.read_text())
    s = doc["surface"]
    assert s["method"] == method and s["frame"] == 0 and s["scene"] == "flat"
    assert gap_range[0] <= s["gap_thickness_d"] <= gap_range[1]
    assert s["overlap_thickness_d"] == pytest.approx(0.0, abs=1e-3)
    (pair,) = doc["pairs"]
    assert pair["gap_thickness_d"] == pytest.approx(s["gap_thickness_d"])
    assert (tmp_path / f"{method}.section.npz").exists()
    assert f"method {method}: gap" in capsys.readouterr().out


def test_measure_needs_the_fields(tmp_path, foreign, capsys):
    meshes = tmp_path / "no_fields"
    assert main(["extract", str(foreign), "--method", "symmetric", "--out", str(meshes)]) == 0
    assert main(["measure", str(foreign), str(meshes), "--out", str(tmp_path / "m.json")]) == 2
    err = capsys.readouterr().err
    assert "fields.npz not found" in err and "--fields" in err
    assert not (tmp_path / "m.json").exists()


def test_measure_rejects_a_frame_out_of_range(tmp_path, foreign, capsys):
    meshes = tmp_path / "m"
    assert main(["extract", str(foreign), "--method", "symmetric", "--out", str(meshes), "--fields"]) == 0
    assert main(["measure", str(foreign), str(meshes), "--out", str(tmp_path / "m.json"), "--frame", "3"]) == 2
    assert "has frames 0 to 0" in capsys.readouterr().err


def test_render_an_extraction_to_a_png(tmp_path, foreign, capsys):
    import numpy as np
    from PIL import Image

    meshes = tmp_path / "r"
    assert main(["extract", str(foreign), "--method", "multiphase", "--out", str(meshes)]) == 0
    png = tmp_path / "r.png"
    assert main(["render", str(meshes), "--out", str(png), "--size", "320", "240", "--particles", str(foreign)]) == 0
    img = np.asarray(Image.open(png).convert("RGB"), dtype=float)
    assert img.shape == (240, 320, 3)
    # The two phases show in two different colours against the white background.
    coloured = img[np.abs(img - 255).sum(axis=2) > 60]
    assert len(coloured) > 0.05 * 320 * 240
    assert len(np.unique((coloured // 32).astype(int), axis=0)) >= 2
    assert "2 phase meshes" in capsys.readouterr().out
    assert main(["render", str(tmp_path / "nothing"), "--out", str(png)]) == 2
