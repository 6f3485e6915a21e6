"""The tracker's compiled forward kinematics is the numpy loop's arithmetic: bit-identical poses."""

import pathlib

import numpy as np
import pytest

from cyclic_motion.core.body import BodyModel
from cyclic_motion.core.kinematics import Kinematics
from cyclic_motion.core.mocap_io import read_sequence
from cyclic_motion.core.rotations import euler_to_matrix
from cyclic_motion.tracking.kernels import pose_chain

MOCAP = pathlib.Path(__file__).resolve().parents[2] / "sample_scenes" / "mocap"


@pytest.mark.parametrize("root", ["euler", "matrix", "none"])
@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_compiled_chain_equals_the_numpy_loop_on_random_poses(root, dtype):
    walk = read_sequence(MOCAP / "07_01.bvh")
    rng = np.random.default_rng(3)
    n = 257                                          # not a multiple of any vector width
    pick = rng.integers(0, walk.n_frames, n)
    angles = walk.angles[pick] + 0.5 * rng.standard_normal((n, walk.angles.shape[1]))
    body = BodyModel(walk.skeleton)
    kw = {"euler": {"root_rotation": walk.root_rotation[pick]},
          "matrix": {"root_matrix": euler_to_matrix(walk.root_rotation[pick], walk.rotation_order)},
          "none": {}}[root]
    args = dict(joints=body.joints, dtype=dtype)
    ref = Kinematics(walk.skeleton, walk.channels, walk.rotation_order, **args)(angles, walk.root_position[pick], **kw)
    got = Kinematics(walk.skeleton, walk.channels, walk.rotation_order, compiled=pose_chain, **args)(
        angles, walk.root_position[pick], **kw)
    assert got.joints == ref.joints and got.linear.dtype == dtype
    np.testing.assert_array_equal(got.linear, ref.linear)
    np.testing.assert_array_equal(got.origin, ref.origin)
    # Not a vacuous comparison: the poses differ from particle to particle and from the rest pose.
    assert np.ptp(got.origin[-1], axis=-1).min() > 0.01


def test_the_chain_lists_every_joint_below_the_root_after_its_parent():
    walk = read_sequence(MOCAP / "07_01.bvh")
    kin = Kinematics(walk.skeleton, walk.channels, walk.rotation_order)
    slots, parents, n_axes, axes, rows, offsets = kin.chain()
    assert sorted(slots.tolist()) == list(range(1, len(kin.joints)))
    seen = {0}
    for k, p in zip(slots, parents):
        assert p in seen
        seen.add(int(k))
    assert n_axes.sum() == len(kin._rows) and set(axes.ravel().tolist()) <= {0, 1, 2}


def test_compiled_small_groups_are_placed_as_place_points_places_them():
    from cyclic_motion.core.kinematics import place_points
    from cyclic_motion.tracking.kernels import place_small

    walk = read_sequence(MOCAP / "07_01.bvh")
    rng = np.random.default_rng(5)
    n = 131
    pick = rng.integers(0, walk.n_frames, n)
    body = BodyModel(walk.skeleton)
    kin = Kinematics(walk.skeleton, walk.channels, walk.rotation_order, joints=body.joints, compiled=pose_chain)
    pose = kin(walk.angles[pick] + 0.3 * rng.standard_normal((n, walk.angles.shape[1])), walk.root_position[pick],
               walk.root_rotation[pick])
    slots = rng.integers(0, len(kin.joints), 7)
    for points in (1, 2, 3):
        local = rng.standard_normal((7, points, 3)).astype(np.float32)
        out = np.empty((7, points, 3, n), np.float32)
        place_small(pose.linear, pose.origin, slots, local, True, out)
        np.testing.assert_array_equal(out, place_points(pose, slots, local))
        place_small(pose.linear, pose.origin, slots, local, False, out)
        ref = place_points(pose, slots, local, np.eye(3), None)         # directions: no origin
        np.testing.assert_array_equal(out, ref)


def test_the_feet_placed_by_the_compiled_loop_are_place_points_feet():
    # FootContact's feet through place_small (the tracker's) against place_points' matrix products:
    # the same points to float32 rounding (the products may fuse their multiply-adds).
    from cyclic_motion.core.foot_contact import FootContact
    from cyclic_motion.tracking.kernels import place_small

    walk = read_sequence(MOCAP / "07_01.bvh")
    rng = np.random.default_rng(8)
    n = 300
    pick = rng.integers(0, walk.n_frames, n)
    body = BodyModel(walk.skeleton, n_points=30)
    rotation = euler_to_matrix(walk.root_rotation[pick], walk.rotation_order)
    angles = walk.angles[pick].astype(np.float32)
    ref = FootContact(body, walk.channels, walk.rotation_order, compiled=pose_chain).points(angles, rotation)
    got = FootContact(body, walk.channels, walk.rotation_order, compiled=pose_chain,
                      place=place_small).points(angles, rotation)
    assert got.shape == ref.shape == (60, 3, n) and got.dtype == ref.dtype
    np.testing.assert_allclose(got, ref, rtol=0, atol=2e-6)
    assert np.ptp(got[:, 1], axis=-1).min() > 0.01          # feet that move from pose to pose


def test_compiled_sines_and_cosines_are_within_float32_rounding_of_the_exact_ones():
    from cyclic_motion.tracking.kernels import sincos

    rng = np.random.default_rng(4)
    angles = np.concatenate([rng.normal(0, 1.5, 4000), rng.uniform(-300, 300, 4000),
                             np.arange(-8, 8) * np.pi / 4]).astype(np.float32).reshape(2, -1)
    cos, sin = np.empty_like(angles), np.empty_like(angles)
    sincos(angles, cos, sin)
    exact = angles.astype(np.float64)
    assert np.abs(cos - np.cos(exact)).max() < 1.5e-7 and np.abs(sin - np.sin(exact)).max() < 1.5e-7
    # Every quadrant and both signs are met.
    assert (cos > 0.5).any() and (cos < -0.5).any() and (sin > 0.5).any() and (sin < -0.5).any()


def test_the_chain_with_compiled_trigonometry_is_the_numpy_chain_to_rounding():
    from cyclic_motion.tracking.kernels import sincos

    walk = read_sequence(MOCAP / "07_01.bvh")
    rng = np.random.default_rng(6)
    pick = rng.integers(0, walk.n_frames, 200)
    angles = walk.angles[pick] + 0.3 * rng.standard_normal((200, walk.angles.shape[1]))
    body = BodyModel(walk.skeleton)
    ref = Kinematics(walk.skeleton, walk.channels, walk.rotation_order, joints=body.joints,
                     compiled=pose_chain)(angles, walk.root_position[pick])
    got = Kinematics(walk.skeleton, walk.channels, walk.rotation_order, joints=body.joints,
                     compiled=pose_chain, trig=sincos)(angles, walk.root_position[pick])
    np.testing.assert_allclose(got.linear, ref.linear, atol=2e-6)
    np.testing.assert_allclose(got.origin, ref.origin, atol=2e-5)


def test_the_compiled_foot_contact_is_numpys_bit_for_bit():
    # FootContact.candidates and displacement_from through lowest_samples and planted_step (the
    # tracker's) against their numpy definitions, on the feet of walk poses jittered from frame to
    # frame, with equal heights (argmin's first), feet both within the clearance or one above it,
    # and a NaN sample (argmin's and argmax's first NaN).
    from cyclic_motion.core.foot_contact import STANCE_CLEARANCE, FootContact
    from cyclic_motion.tracking.kernels import lowest_samples, place_small, planted_step

    walk = read_sequence(MOCAP / "07_01.bvh")
    rng = np.random.default_rng(9)
    n = 700
    pick = rng.integers(0, walk.n_frames - 1, n)
    body = BodyModel(walk.skeleton, n_points=30)
    rotation = euler_to_matrix(walk.root_rotation[pick], walk.rotation_order)
    plain = FootContact(body, walk.channels, walk.rotation_order, compiled=pose_chain, place=place_small)
    fast = FootContact(body, walk.channels, walk.rotation_order, compiled=pose_chain, place=place_small,
                       lowest=lowest_samples, planted=planted_step)
    before = plain.points(walk.angles[pick].astype(np.float32), rotation)
    after = plain.points((walk.angles[pick + 1] + 0.02 * rng.standard_normal((n, walk.angles.shape[1])))
                         .astype(np.float32), rotation)
    before[3, 1, :20] = before[2, 1, :20]               # equal lowest heights: the first row wins
    before[5, 1, 20:25] = np.nan                        # NaN: argmin's first NaN
    before[35, 1, 25:30] = np.nan
    for points in (before, after):
        rows, low = plain.candidates(points)
        got_rows, got_low = fast.candidates(points)
        assert np.array_equal(got_rows, rows) and np.array_equal(got_low, low, equal_nan=True)
    cand = plain.candidates(before)
    ref = plain.displacement_from(cand, after, rotation)
    got = fast.displacement_from(cand, after, rotation)
    assert np.array_equal(got, ref, equal_nan=True)
    # The test meets both feet planted, and feet excluded by the clearance.
    height = cand[1][..., 1]
    apart = np.abs(height[0] - height[1]) > STANCE_CLEARANCE
    foot, _ = plain.stance(before, after, rotation)
    assert apart.any() and (~apart).any() and (foot == 0).any() and (foot == 1).any()
