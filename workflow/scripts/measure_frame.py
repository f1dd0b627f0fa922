"""Adapter: one extraction directory + its frame -> measures JSON and cut-away labels."""

from mpfluids.metrics.tables import measure_frame_files

sm = snakemake  # noqa: F821
with open(sm.log[0], "w") as log:
    doc = measure_frame_files(sm.input.frames, sm.input.meshes, sm.output.json, sm.output.section,
                              scene=sm.wildcards.scene, method=sm.wildcards.method, frame=int(sm.wildcards.frame),
                              margin_factor=float(sm.params.margin_factor))
    print(doc["surface"], file=log)
