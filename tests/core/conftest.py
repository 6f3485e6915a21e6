"""Fixtures of the core tests that need a model learnt from real walks."""

import pytest

from cyclic_motion.core.mocap_io import read_sequence
from cyclic_motion.core.model import CyclicMotionModel


@pytest.fixture(scope="session")
def walks07(mocap_dir):
    """The shipped subject-07 walks, read."""
    return [read_sequence(p) for p in sorted(mocap_dir.glob("07_*.bvh"))]


@pytest.fixture(scope="session")
def model07(walks07):
    """A model learnt from the shipped subject-07 walks (with their skeleton)."""
    return CyclicMotionModel().fit(walks07)
