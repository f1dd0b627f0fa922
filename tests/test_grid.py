"""The shared grid helpers: the bounding box of a point set."""

import numpy as np

from mpfluids.grid import bounding_box


def test_bounding_box_is_the_coordinatewise_extremes(rng):
    x = rng.normal(size=(1000, 3)) * [1.0, 5.0, 0.1] + [0.0, -3.0, 7.0]
    lower, upper = bounding_box(x)
    for k in range(3):
        assert lower[k] == min(x[:, k]) and upper[k] == max(x[:, k])
    one = np.array([[1.0, -2.0, 3.0]])
    assert bounding_box(one)[0].tolist() == bounding_box(one)[1].tolist() == [1.0, -2.0, 3.0]
