"""Particles too far apart for one grid: extracted as independent groups (mpfluids.surface.groups)."""

from __future__ import annotations

import itertools
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from mpfluids.surface import extract_surfaces, mesh_volume
from mpfluids.surface.attributes import field_normals, result_normals
from mpfluids.surface.groups import independent_groups

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "tests"))
import surface_cases as sc  # noqa: E402
from mesh_check import is_valid, mesh_defects  # noqa: E402

METHODS = ["partition", "symmetric", "anisotropic", "multiphase"]


def _separated(a, b, gap) -> bool:
    """Naive twin of the split's promise: along some axis every point of one set lies more
    than ``gap`` below every point of the other."""
    for k in range(3):
        if a[:, k].min() - b[:, k].max() > gap or b[:, k].min() - a[:, k].max() > gap:
            return True
    return False


def test_groups_are_a_partition_of_the_particles_each_fitting_and_pairwise_beyond_the_gap():
    rng = np.random.default_rng(5)
    # Five clouds, some far apart in one axis only, two close together (one group).
    centres = np.array([[0, 0, 0], [50, 0, 0], [50, 40, 0], [50, 40.5, 0], [-30, -30, 90.0]])
    x = np.concatenate([c + rng.uniform(0, 1, (200, 3)) for c in centres])
    x = x[rng.permutation(len(x))]

    def fits(lower, upper):
        return bool(np.all(upper - lower < 5.0))

    groups = independent_groups(x, min_gap=0.3, fits=fits, samples=lambda lo, hi: 0.0, split_above=np.inf)
    assert len(groups) == 4
    every = np.concatenate(groups)
    assert np.array_equal(np.sort(every), np.arange(len(x)))
    assert [int(g[0]) for g in groups] == sorted(int(g[0]) for g in groups)
    for g in groups:
        assert np.all(np.diff(g) > 0) and fits(x[g].min(axis=0), x[g].max(axis=0))
    for a, b in itertools.combinations(groups, 2):
        assert _separated(x[a], x[b], 0.3)


def test_a_set_that_does_not_fit_and_has_no_wide_enough_slab_is_refused_with_its_box():
    x = np.random.default_rng(1).uniform(0, 10, (500, 3))
    with pytest.raises(ValueError, match=r"no empty slab wider than 2 m .* does not fit: too big"):
        independent_groups(x, min_gap=2.0, fits=lambda lo, hi: False, samples=lambda lo, hi: 0.0,
                           split_above=np.inf, describe=lambda lo, hi: "too big")


def _far_apart():
    """The droplet lattice and a lone particle of phase 0 a hundred metres off in every axis:
    one grid over both at the default cell sizes would need over 150 GiB."""
    c = sc.droplet()
    lone = c.positions[:1] + 100.0
    return c, np.vstack([c.positions, lone]), np.concatenate([c.phase, [0]])


@pytest.mark.slow
@pytest.mark.filterwarnings("ignore:phase 1 has no particles")  # the lone particle alone
@pytest.mark.parametrize("method", METHODS)
def test_particles_too_far_apart_for_one_grid_give_each_group_the_meshes_it_gives_alone(method):
    c, x, ph = _far_apart()
    res = extract_surfaces(x, ph, c.rest_density, method=method, particle_diameter=c.d, support_radius=c.h)
    alone = extract_surfaces(c.positions, c.phase, c.rest_density, method=method, particle_diameter=c.d,
                             support_radius=c.h)
    lone = extract_surfaces(x[-1:], ph[-1:], c.rest_density, method=method, particle_diameter=c.d,
                            support_radius=c.h)
    assert len(res.parts) == 2 and res.grid is None and res.n_phases == 2
    for k in range(2):
        m, a, b = res.meshes[k], alone.meshes[k], lone.meshes[k]
        assert np.array_equal(m.vertices, np.concatenate([a.vertices, b.vertices]))
        assert np.array_equal(m.faces, np.concatenate([a.faces, b.faces + a.vertices.shape[0]]))
    # Every phase mesh of the whole frame is a valid mesh (MeshLab), the lone droplet too,
    # and the lone particle a closed droplet of about its own volume (partition: its particle's).
    assert all(is_valid(mesh_defects(m)) for m in res.meshes)
    vol = mesh_volume(res.parts[1].meshes[0]) / c.d ** 3
    assert (0.5 <= vol <= 2.0) if method == "partition" else vol > 0.5
    with pytest.raises(ValueError, match="independent groups"):
        res.inside  # noqa: B018 (one grid over them all is what did not fit)


def test_a_grid_that_fits_but_is_mostly_empty_between_two_groups_is_cut_too():
    # 94 m between the droplet and a lone particle: one grid would fit the budget (2 GiB) but
    # hold 1e8 samples for one droplet.
    c = sc.droplet()
    x = np.vstack([c.positions, [[-50.0, 80.0, 3.0]]])
    ph = np.concatenate([c.phase, [0]])
    res = extract_surfaces(x, ph, c.rest_density, method="symmetric", particle_diameter=c.d, support_radius=c.h)
    assert len(res.parts) == 2
    assert max(p.grid.n_cells for p in res.parts) < 2e6
    # A frame that fits and is not mostly empty is extracted on one grid.
    one = extract_surfaces(c.positions, c.phase, c.rest_density, method="symmetric", particle_diameter=c.d,
                           support_radius=c.h)
    assert one.parts == [] and one.grid is not None


def test_field_normals_of_grouped_parts_are_each_parts_own():
    c, x, ph = _far_apart()
    res = extract_surfaces(x, ph, c.rest_density, method="symmetric", particle_diameter=c.d, support_radius=c.h)
    mesh = res.meshes[0]
    n = result_normals(res, 0, mesh.vertices, faces=mesh.faces)
    first = res.parts[0].meshes[0].vertices.shape[0]
    assert np.array_equal(n[:first], field_normals(res.parts[0].fields[0], mesh.vertices[:first]))
    assert np.array_equal(n[first:], field_normals(res.parts[1].fields[0], mesh.vertices[first:]))
    # Outward: the lone droplet's normals point away from its particle.
    out = np.einsum("ij,ij->i", n[first:], mesh.vertices[first:] - x[-1])
    assert np.all(out > 0)


@pytest.mark.slow
def test_the_command_extracts_a_frame_with_an_escaped_particle_and_refuses_fields_before_writing(tmp_path):
    from mpfluids.io.mesh import read_mesh

    c = sc.droplet()
    a = np.vstack([c.positions[c.phase == 0], [[100.0, 100.0, 100.0]]])
    b = c.positions[c.phase == 1]
    files = []
    for name, pts in (("a", a), ("b", b)):
        path = tmp_path / f"{name}.ply"
        head = f"ply\nformat ascii 1.0\nelement vertex {len(pts)}\nproperty float x\nproperty float y\n" \
               "property float z\nend_header\n"
        path.write_text(head + "\n".join(" ".join(f"{v:.9g}" for v in p) for p in pts) + "\n")
        files.append(f"{name}={path}")
    cmd = [sys.executable, "-m", "mpfluids.cli", "extract", *files, "--particle-radius", str(c.d / 2), "--quiet"]
    done = subprocess.run(cmd + ["--out", str(tmp_path / "meshes")], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert "warning" not in done.stderr
    verts = read_mesh(tmp_path / "meshes" / "a_0000.ply").vertices
    assert verts[:, 0].max() > 99.9  # the escaped particle's droplet is there, beside the rest
    refused = subprocess.run(cmd + ["--fields", "--out", str(tmp_path / "with_fields")], capture_output=True,
                             text=True)
    assert refused.returncode != 0
    assert "fields_0000.npz: not written" in refused.stderr and "memory_budget_gib = 8" in refused.stderr
    assert not list((tmp_path / "with_fields").glob("*.ply"))


@pytest.mark.parametrize("method", ["partition", "symmetric"])
def test_groups_whose_grids_overlap_are_extracted_together(method, monkeypatch):
    # Two droplets 1.5 h apart, cut there (the gap and the gain rule made small for the test):
    # their grids' margins overlap, so they are merged again, and the result is the extraction
    # of all particles on one grid, bit for bit.
    from mpfluids.surface import extract as ex
    from mpfluids.surface import groups

    c = sc.droplet()
    width = np.ptp(c.positions[:, 0])
    x = np.vstack([c.positions, c.positions + [width + 1.5 * c.h, 0.0, 0.0]])
    ph = np.concatenate([c.phase, c.phase])
    whole = extract_surfaces(x, ph, c.rest_density, method=method, particle_diameter=c.d, support_radius=c.h)
    assert whole.parts == []
    monkeypatch.setattr(ex, "GROUP_GAP_SUPPORTS", 1.0)
    monkeypatch.setattr(ex, "GROUP_GAP_CELLS", 0)
    monkeypatch.setattr(ex, "SPLIT_SAMPLES", 1.0)
    monkeypatch.setattr(groups, "SPLIT_GAIN", 0.0)
    assert len(ex._groups(x, 2, whole.params["cell_size"], c.h, 8.0)) == 2
    res = extract_surfaces(x, ph, c.rest_density, method=method, particle_diameter=c.d, support_radius=c.h)
    assert res.parts == [] and res.grid.shape == whole.grid.shape
    assert np.array_equal(res.grid.origin, whole.grid.origin)
    for m, w in zip(res.meshes, whole.meshes):
        assert np.array_equal(m.vertices, w.vertices) and np.array_equal(m.faces, w.faces)
