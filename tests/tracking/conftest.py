"""Fixtures of the tracking tests (the model and the footage are in tests/conftest.py)."""

import numpy as np
import pytest


@pytest.fixture(scope="session")
def truth(footage_dir):
    from cyclic_motion.core.truth import read_truth

    return read_truth(footage_dir)


def truth_state(pf, truth, t, shift=None):
    """Tracked angles, root (file axes) and root rotation of truth frame ``t``, shifted in world by ``shift`` (n, 3)."""
    from cyclic_motion.core.rotations import euler_to_matrix

    shift = np.zeros((1, 3)) if shift is None else np.atleast_2d(shift)
    channels = [str(c) for c in truth["channels"]]
    idx = [channels.index(c) for c in pf.channels]
    n = len(shift)
    angles = np.repeat(truth["angles"][t][idx][None], n, axis=0)
    # world = W file  ->  file = W^T world
    root = truth["root_position"][t][None] + shift @ truth["world_from_file"]
    rot = np.repeat(euler_to_matrix(truth["root_rotation"][t], "ZYX")[None], n, axis=0)
    return angles, root, rot


@pytest.fixture(scope="session")
def problem(footage_dir, model):
    from cyclic_motion.tracking.problem import load_problem

    return load_problem(footage_dir, model, n_frames=30)
