"""Two H5Part frame files hold the same frames bit for bit (the resume and determinism tests)."""

import h5py
import numpy as np


def frames_equal(a, b):
    with h5py.File(a) as fa, h5py.File(b) as fb:
        steps_a = sorted(k for k in fa if k.startswith("Step#"))
        assert steps_a == sorted(k for k in fb if k.startswith("Step#"))
        for step in steps_a:
            attrs_a, attrs_b = dict(fa[step].attrs), dict(fb[step].attrs)
            assert attrs_a.keys() == attrs_b.keys() and "TimeValue" in attrs_a, step
            for key, value in attrs_a.items():  # TimeValue, the simulator's Steps and MaxDensityError
                assert np.array_equal(value, attrs_b[key]), (step, key)
            for name in fa[step]:
                assert np.array_equal(fa[step][name][...], fb[step][name][...]), (step, name)
        return len(steps_a)
