"""The head row's hair allowance against rows whose costs the test knows."""

from types import SimpleNamespace

import numpy as np
import pytest

from cyclic_motion.tracking.options import TrackerOptions
from cyclic_motion.tracking.terms.rows import HeadRowTerm
from cyclic_motion.core.errors import TrackingError


class _Edges:
    def __init__(self, top):
        self._top = top

    def top(self, t):
        return self._top


def _measure(head, feet, t=1):
    head = np.asarray(head, float)
    return SimpleNamespace(t=t, extremes=(None, np.asarray(feet, float), head))


def test_hair_above_the_head_is_free_up_to_its_allowance_and_gaussian_beyond():
    sigma, edge, height = 2.0, 100.0, 200.0          # a body 200 px tall whose feet are on row 300
    term = HeadRowTerm(_Edges(edge), sigma, TrackerOptions(hair=0.03))
    heads = np.array([100.0, 103.0, 106.0, 110.0, 96.0])   # on the edge, in the hair, at its end, past it, above it
    got = term(_measure(heads, heads + height))
    allowance = 0.03 * height
    want = -0.5 * (np.array([0.0, 0.0, 0.0, 110.0 - edge - allowance, 96.0 - edge]) / sigma) ** 2
    np.testing.assert_allclose(got, want)
    # Without the allowance the row is the plain Gaussian about the edge.
    bald = HeadRowTerm(_Edges(edge), sigma, TrackerOptions(hair=0.0))
    np.testing.assert_allclose(bald(_measure(heads, heads + height)), -0.5 * ((heads - edge) / sigma) ** 2)
    # A frame without foreground says nothing.
    assert HeadRowTerm(_Edges(None), sigma, TrackerOptions())(_measure(heads, heads + height)) == 0.0


def test_a_hair_allowance_out_of_range_is_refused():
    for bad in (-0.01, 0.2):
        with pytest.raises(TrackingError, match="hair"):
            TrackerOptions(hair=bad).check()
