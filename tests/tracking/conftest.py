"""Fixtures of the tracking tests: a model of subject 07 and the shipped footage of subject 02."""

import pathlib

import numpy as np
import pytest

from cyclic_motion.cli import main
from cyclic_motion.core.model import CyclicMotionModel

ROOT = pathlib.Path(__file__).resolve().parents[2]
FOOTAGE = ROOT / "sample_scenes" / "footage"


@pytest.fixture(scope="session")
def footage_dir():
    """Held-out subject 02, 60 frames, 320x240, side view (sample_scenes/make_sample_footage.py)."""
    return FOOTAGE


@pytest.fixture(scope="session")
def model_path(tmp_path_factory):
    """A model learnt from the shipped subject-07 walks through the command line."""
    out = tmp_path_factory.mktemp("model") / "model07.npz"
    files = sorted(str(p) for p in (ROOT / "sample_scenes" / "mocap").glob("07_*.bvh"))
    assert main(["learn", *files, "--out", str(out)]) == 0
    return out


@pytest.fixture(scope="session")
def model(model_path):
    return CyclicMotionModel.load(model_path)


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
    from cyclic_motion.tracking.inputs import load_problem

    return load_problem(footage_dir, model, n_frames=30)
