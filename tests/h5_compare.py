"""Two H5Part frame files hold the same frames bit for bit (the resume and determinism tests)."""

import h5py
import numpy as np


def frames_equal(a, b):
    with h5py.File(a) as fa, h5py.File(b) as fb:
        steps_a = sorted(k for k in fa if k.startswith("Step#"))
        assert steps_a == sorted(k for k in fb if k.startswith("Step#"))
        for step in steps_a:
            assert fa[step].attrs["TimeValue"] == fb[step].attrs["TimeValue"]
            for name in fa[step]:
                assert np.array_equal(fa[step][name][...], fb[step][name][...]), (step, name)
        return len(steps_a)
