"""Rule ``extract``: one H5Part frame -> phase_<k>.ply + fields.npz (the same function as `mpfluids extract`)."""

from mpfluids.parallel import set_threads
from mpfluids.startup import start_numba_target
from mpfluids.pipeline.extract import extract_frame_files

sm = snakemake  # noqa: F821
set_threads(sm.threads)
start_numba_target()  # this process runs only our kernels
with open(sm.log[0], "w") as log:
    summary = extract_frame_files(sm.input[0], sm.output[0], frame=int(sm.wildcards.frame), method=sm.wildcards.method,
                                  params=sm.params.params)
    print("\n".join(summary.lines()), file=log)
