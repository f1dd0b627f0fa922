"""Container cross-sections and volumes against closed-form solids (box, cylinder, cone frustum)."""

import math

import numpy as np
import pytest

from mpfluids.containers import Box, Cylinder, Goblet


def test_box_cross_section_and_volume():
    box = Box(np.array([1.0, 2.0, 0.5]), np.array([4.0, 4.0, 3.5]))  # floor 3 x 2 m
    z = np.array([0.0, 0.5, 1.5, 3.5, 5.0])
    assert box.cross_section_area(z) == pytest.approx([0.0, 6.0, 6.0, 6.0, 0.0])
    assert box.volume_below(z) == pytest.approx([0.0, 0.0, 6.0, 18.0, 18.0])  # the lid caps it
    open_box = Box(box.lower, box.upper, closed=False)
    assert open_box.volume_below(np.array([5.0])) == pytest.approx([27.0])  # the walls go on up


def test_cylinder_cross_section_and_volume():
    c = Cylinder(np.array([3.0, 3.0]), 2.0, 1.0, 4.0)
    z = np.array([0.5, 1.0, 2.0, 5.0, 6.0])
    assert c.cross_section_area(z) == pytest.approx([0.0, 4 * math.pi, 4 * math.pi, 4 * math.pi, 0.0])
    assert c.volume_below(z) == pytest.approx([0.0, 0.0, 4 * math.pi, 16 * math.pi, 16 * math.pi])


def test_goblet_volume_is_the_frustum_below_the_level():
    # a flat floor of radius 1 at z = 0, then a wall widening linearly to radius 2 at z = 1 (the rim)
    g = Goblet(np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 1.0]]), np.zeros(2))
    frustum = lambda h, r0, r1: math.pi * h * (r0 * r0 + r0 * r1 + r1 * r1) / 3
    z = np.array([-0.5, 0.0, 0.5, 1.0, 1.5])
    assert g.cross_section_area(z) == pytest.approx([0.0, math.pi, math.pi * 2.25, 4 * math.pi, 4 * math.pi])
    expected = [0.0, 0.0, frustum(0.5, 1.0, 1.5), frustum(1.0, 1.0, 2.0), frustum(1.0, 1.0, 2.0) + 0.5 * 4 * math.pi]
    assert g.volume_below(z) == pytest.approx(expected)
