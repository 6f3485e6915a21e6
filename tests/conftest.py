"""Shared fixtures: paths to the shipped sample data (the tests never read ../shared)."""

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
