"""What partition's relabel rounds buy: its quality points at a given most number of rounds.

    python benchmarks/partition_rounds.py                  # rounds 0, 1, 2 and the default
    python benchmarks/partition_rounds.py --rounds 0 4 12  # others

Issue 22 asks for partition's speed and its quality at once; the rounds (contour, free
smoothing, relabel, again, until the labels settle) are most of its time, so this measures,
for every most number of rounds (``relabel_rounds``), the quality points the tests hold it
to (with the tests' own measures):

- on the lattices (``tests/surface_cases.py``): the normal error against the true surface of
  the droplet and the wave, beside symmetric's and anisotropic's (the test asks for at most
  0.7x symmetric's and at most anisotropic's), the wave's RMS vertex distance from its true
  surface beside free vertices' (at most that), gap + overlap [d] and the largest volume
  error of every case;
- on the committed splashing frames (``resources/frames``): bulk normal noise beside the
  smallest of the other methods' (at most that), whether every phase mesh is valid (MeshLab
  through ``tests/mesh_check.py``), and how many rounds ran.

Writes ``benchmarks/results/partition_rounds.json``. Takes some minutes (the frames' default
extractions run up to 24 rounds each).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "tests"))  # the cases, the frames and the checker live beside the tests
sys.path.insert(0, str(HERE.parent / "tests" / "surface"))
sys.path.insert(0, str(HERE))

import surface_cases as sc  # noqa: E402
from _machine import machine_info  # noqa: E402
from mesh_check import is_valid, mesh_defects  # noqa: E402
from realistic_frames import ALL, container, frame  # noqa: E402
from test_surface_partition import _distance_from_truth, defects, normal_error  # noqa: E402

from mpfluids.metrics.smoothness import combined_rms, phase_normal_noises  # noqa: E402
from mpfluids.surface.params import ExtractParams  # noqa: E402
from mpfluids.surface import extract_surfaces, mesh_volume  # noqa: E402

LATTICES = {"droplet": sc.droplet, "wavy": sc.wavy, "flat": sc.flat_interface, "three_layer": sc.three_layer}


def _extract(positions, phase, rest, d, h, method, **options):
    return extract_surfaces(positions, phase, rest, method=method, particle_diameter=d, support_radius=h, **options)


def _bulk_noise(fr, name, meshes) -> float:
    _, bulk = phase_normal_noises(meshes, particle_diameter=fr.particle_diameter, support_radius=fr.support_radius,
                                  samples=100_000, container=container(name))
    return round(float(combined_rms(bulk)), 2)


def references() -> dict:
    """The other methods' figures the quality points compare with."""
    out = {}
    for name in ("droplet", "wavy"):
        case = LATTICES[name]()
        for m in ("symmetric", "anisotropic"):
            res = _extract(case.positions, case.phase, case.rest_density, case.d, case.h, m)
            out[f"{name}_normal_error_{m}"] = round(normal_error(case, res.meshes[0]), 3)
    case = LATTICES["wavy"]()
    free = _extract(case.positions, case.phase, case.rest_density, case.d, case.h, "partition", keep_to_grid=False,
                    smoothing_iterations=12)
    out["wavy_rms_free_vertices"] = round(_distance_from_truth(case, free.meshes[0]), 4)
    for name in ALL:
        fr, _ = frame(name)
        noise = {m: _bulk_noise(fr, name, _extract(fr.positions, fr.phase, fr.rest_density, fr.particle_diameter,
                                                   fr.support_radius, m).meshes)
                 for m in ("symmetric", "anisotropic", "multiphase")}
        out[f"{name}_bulk_noise_best_other"] = min(noise.values())
    return out


def at_rounds(rounds: int) -> dict:
    row = {"relabel_rounds": rounds}
    for name, make in LATTICES.items():
        case = make()
        res = _extract(case.positions, case.phase, case.rest_density, case.d, case.h, "partition",
                       relabel_rounds=rounds)
        if name in ("droplet", "wavy"):
            row[f"{name}_normal_error"] = round(normal_error(case, res.meshes[0]), 3)
        if name == "wavy":
            row["wavy_rms"] = round(_distance_from_truth(case, res.meshes[0]), 4)
        m = defects(case, res)
        row[f"{name}_gap_plus_overlap"] = round(m["gap"] + m["overlap"], 5)
        row[f"{name}_volume_error"] = round(max(abs(mesh_volume(mesh) / case.particle_volume(k) - 1)
                                                for k, mesh in enumerate(res.meshes)), 4)
    for name in ALL:
        fr, _ = frame(name)
        res = _extract(fr.positions, fr.phase, fr.rest_density, fr.particle_diameter, fr.support_radius, "partition",
                       relabel_rounds=rounds)
        row[f"{name}_bulk_noise"] = _bulk_noise(fr, name, res.meshes)
        row[f"{name}_valid"] = all(is_valid(mesh_defects(mesh)) for mesh in res.meshes)
        row[f"{name}_rounds_run"] = len(res.stats.get("relabelled", []))
    return row


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--rounds", type=int, nargs="+", default=[0, 1, 2, ExtractParams.relabel_rounds])
    ap.add_argument("--out", default=str(HERE / "results" / "partition_rounds.json"))
    args = ap.parse_args(argv)
    ref = references()
    print("references:", json.dumps(ref), flush=True)
    rows = []
    for r in args.rounds:
        rows.append(at_rounds(r))
        print(json.dumps(rows[-1]), flush=True)
    Path(args.out).write_text(json.dumps(dict(machine=machine_info(), references=ref, rows=rows), indent=1) + "\n")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
