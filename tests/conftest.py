"""Shared fixtures: the shipped sample data (the tests read only the repository's own data)."""

import pathlib

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
MOCAP = ROOT / "sample_scenes" / "mocap"


@pytest.fixture(scope="session")
def mocap_dir():
    return MOCAP


@pytest.fixture(scope="session")
def walk_files():
    """The shipped CMU walks (subject 07 and 02)."""
    return sorted(MOCAP.glob("0[27]_*.bvh"))


@pytest.fixture(scope="session")
def footage_dir():
    """Held-out subject 02, 60 frames, 320x240, side view (sample_scenes/make_sample_footage.py)."""
    return ROOT / "sample_scenes" / "footage"


@pytest.fixture(scope="session")
def model_path(tmp_path_factory):
    """A model learnt from the shipped subject-07 walks through the command line."""
    from cyclic_motion.cli import main

    out = tmp_path_factory.mktemp("model") / "model07.npz"
    files = sorted(str(p) for p in MOCAP.glob("07_*.bvh"))
    assert main(["learn", *files, "--out", str(out)]) == 0
    return out


@pytest.fixture(scope="session")
def model(model_path):
    from cyclic_motion.core.model import CyclicMotionModel

    return CyclicMotionModel.load(model_path)
