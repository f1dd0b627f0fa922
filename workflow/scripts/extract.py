"""Adapter: one H5Part frame -> phase_<k>.ply meshes + fields.npz (the grid fields) in a directory.

Particles lost from the container (outside by more than d/2; counted by the health
metrics) are left out, so that a leak cannot stretch the grid.
"""

from mpfluids.io.atomic import atomic_dir
from mpfluids.io.fields import save_fields
from mpfluids.io.mesh import write_ply
from mpfluids.pipeline.measure import read_frame_inside
from mpfluids.surface import extract_surfaces

sm = snakemake  # noqa: F821
with open(sm.log[0], "w") as log:
    frame, n_lost, _ = read_frame_inside(sm.input[0], int(sm.wildcards.frame))
    method = sm.wildcards.method
    res = extract_surfaces(frame.positions, frame.phase, frame.rest_density, method=method,
                           particle_diameter=frame.particle_diameter, support_radius=frame.support_radius,
                           **sm.params.options)
    with atomic_dir(sm.output[0]) as out:
        for k, mesh in enumerate(res.meshes):
            write_ply(out / f"phase_{k}.ply", mesh.vertices, mesh.faces,
                      comment=f"mpfluids method={method} phase={k} ({frame.phase_names[k]}) t={frame.time:g}")
        save_fields(out / "fields.npz", res.inside, res.grid, method=method, time=frame.time)
    print(f"{sm.input[0]} frame {sm.wildcards.frame} (t = {frame.time:g} s): {len(frame.positions)} particles "
          f"({n_lost} lost ones left out), method {method}, grid {res.grid.shape}, "
          f"triangles {res.triangle_counts()}, timings {res.timings}", file=log)
