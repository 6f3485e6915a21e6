"""Levelling a walk's capture floor before rendering (core/walk_level.py)."""

import os

import numpy as np
import pytest

from cyclic_motion.core.footage_plan import plan_footage
from cyclic_motion.core.kinematics import Kinematics
from cyclic_motion.core.mocap_io import read_sequence
from cyclic_motion.core.retarget import BVH_TO_BLENDER as C
from cyclic_motion.core.rotations import axis_rotation
from cyclic_motion.core.walk_level import MAX_TILT_DEG, floor_tilt, level_sequence, levelling

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
MOCAP = os.path.join(REPO, "sample_scenes", "mocap")


@pytest.fixture(scope="module")
def walk():
    return read_sequence(os.path.join(MOCAP, "02_01.bvh"))


def contacts(slope_deg, length=4.0, heading_deg=30.0, n=200, seed=0):
    """Per-frame lowest points of a straight walk over a floor sloping along it.

    The feet alternate 0.1 m either side of the line, and the right one's
    lowest point sits 1 cm higher (a toe against a heel): a sideways fit would
    read that as a tilt of about 3 degrees. Each point lifts off the floor by
    |N(0, 1 cm)|, as heel-to-toe roll and double support do.
    """
    rng = np.random.default_rng(seed)
    h = np.radians(heading_deg)
    d, side = np.array([np.cos(h), np.sin(h)]), np.array([-np.sin(h), np.cos(h)])
    along = np.linspace(-length / 2, length / 2, n)
    right = np.arange(n) % 30 < 15
    xy = along[:, None] * d + np.where(right, -0.1, 0.1)[:, None] * side
    z = np.tan(np.radians(slope_deg)) * along + 0.01 * right + np.abs(rng.normal(0.0, 0.01, n))
    return np.column_stack([xy, z]), d


def test_floor_tilt_recovers_a_slope_along_the_walk_and_none_across_it():
    p, d = contacts(0.6)
    normal, residual = floor_tilt(p)
    tilt = np.degrees(np.arccos(normal[2]))
    assert abs(tilt - 0.6) < 0.03
    # The normal leans back against the walk, not sideways.
    horizontal = normal[:2] / np.linalg.norm(normal[:2])
    assert horizontal @ d < -0.999
    # The fit runs along the contacts' lower envelope: most points lie just above it.
    assert np.median(residual) >= 0.0 and np.percentile(residual, 10) > -0.005


def test_levelling_turns_the_slope_away():
    p, _ = contacts(0.8)
    rotation, tilt, note = levelling(p)
    assert abs(tilt - 0.8) < 0.03 and note == f"levelled: the floor under the feet was tilted {tilt:.2f} deg"
    flat = p @ rotation.T
    normal, _ = floor_tilt(flat)
    assert np.degrees(np.arccos(normal[2])) < 0.01


def test_walks_on_the_spot_slopes_and_short_clips_are_left_as_they_are():
    p, _ = contacts(0.5, length=0.3)
    rotation, tilt, note = levelling(p)
    assert tilt == 0.0 and np.array_equal(rotation, np.eye(3)) and "too little ground" in note
    p, _ = contacts(MAX_TILT_DEG + 3.0)
    rotation, tilt, note = levelling(p)
    assert tilt == 0.0 and np.array_equal(rotation, np.eye(3)) and "8.0 deg" in note and "slope" in note
    assert floor_tilt(p[:2])[0] is None


def test_level_sequence_turns_the_walk_rigidly_and_keeps_its_curves(walk):
    world = axis_rotation("X", np.radians(2.0)) @ axis_rotation("Y", np.radians(-1.0))
    pivot = walk.root_position.mean(axis=0)
    out = level_sequence(walk, world, C, pivot)
    kin = Kinematics(walk.skeleton, walk.channels, walk.rotation_order, axes=C, dtype=np.float64)
    before = kin.sequence(walk).positions()        # (F, K, 3), world
    after = kin.sequence(out).positions()
    pivot_w = C @ pivot
    expected = (before - pivot_w) @ world.T + pivot_w
    np.testing.assert_allclose(after, expected, atol=1e-9)
    np.testing.assert_array_equal(out.angles, walk.angles)
    # The root's Euler curves move by about the tilt, not by branch flips or 2 pi.
    assert np.abs(out.root_rotation - walk.root_rotation).max() < np.radians(5.0)
    assert walk.root_position is not out.root_position


def test_plan_levels_the_cmu_walk(walk):
    """02_01's feet climb about 5 cm over the walk; the planned footage's do not."""
    plan = plan_footage(walk, fps=30)
    assert 0.5 < plan.tilt_deg < 1.5 and "levelled" in plan.levelling
    flat = plan.surface.reshape(plan.n_frames, -1, 3)
    lowest = flat[np.arange(plan.n_frames), flat[..., 2].argmin(axis=1)]
    normal, _ = floor_tilt(lowest)
    assert np.degrees(np.arccos(normal[2])) < 0.05
    # Contacts (the lower half of the lowest points) at the walk's start and end.
    third = plan.n_frames // 3
    ends = [np.sort(lowest[s, 2])[: third // 2].mean() for s in (slice(0, third), slice(-third, None))]
    assert abs(ends[1] - ends[0]) < 0.005
    # The truth is the levelled walk: its pelvis is the levelled root.
    np.testing.assert_allclose(plan.joints[:, 0], plan.sequence.root_position @ C.T, atol=1e-12)
