"""Adapter: one extraction directory + its frame -> measures JSON and cut-away labels."""

from mpfluids.parallel import set_threads
from mpfluids.pipeline.measure import measure_frame_files

sm = snakemake  # noqa: F821
set_threads(sm.threads)
with open(sm.log[0], "w") as log:
    doc = measure_frame_files(sm.input.frames, sm.input.meshes, sm.output.json, sm.output.section,
                              scene=sm.wildcards.scene, method=sm.wildcards.method, frame=int(sm.wildcards.frame),
                              params=sm.params.params)
    print(doc["surface"], file=log)
