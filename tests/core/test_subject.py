"""The person of another size and build: truth joints scale with S, the truth keeps the nominal skeleton."""

import os

import numpy as np
import pytest

from cyclic_motion.core.errors import CyclicMotionError
from cyclic_motion.core.footage_plan import plan_footage
from cyclic_motion.core.joints import evaluation_joints
from cyclic_motion.core.kinematics import Kinematics
from cyclic_motion.core.mocap_io import read_sequence
from cyclic_motion.core.outfits import BODIES, OUTFITS, check_body, skin_tree, stature, surface_regions_and_uvs
from cyclic_motion.core.retarget import BVH_TO_BLENDER
from cyclic_motion.core.subject import check_subject, root_scale, subject_proportions, subject_sequence
from cyclic_motion.core.textures import OUTFIT_KINDS, outfit_texture

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
WALK = os.path.join(REPO, "sample_scenes", "mocap", "02_01.bvh")


@pytest.fixture(scope="module")
def walk():
    return read_sequence(WALK)


def test_truth_joints_scale_with_the_subject_scale(walk):
    small, large = (plan_footage(walk, fps=30, frames=40, start=10, resolution=(160, 120), scale=s)
                    for s in (0.9, 1.1))
    rel = [p.joints - p.joints[:, :1] for p in (small, large)]  # about the pelvis
    np.testing.assert_allclose(rel[1], rel[0] * (1.1 / 0.9), atol=1e-9)
    # The whole walk scales about the file's origin, floor included: the feet stay on it.
    np.testing.assert_allclose(large.joints, small.joints * (1.1 / 0.9), atol=1e-9)
    assert large.floor == pytest.approx(small.floor * 1.1 / 0.9, abs=1e-9)
    # The nominal skeleton is the file's; the subject's is S times it.
    for p, s in ((small, 0.9), (large, 1.1)):
        np.testing.assert_array_equal(p.nominal_skeleton.offsets, walk.skeleton.offsets)
        np.testing.assert_allclose(p.sequence.skeleton.offsets, s * walk.skeleton.offsets)
        assert p.root_scale == pytest.approx(s)
    # The joints are those of the rendered person: its skeleton under the truth's motion.
    seq = large.sequence
    ev = evaluation_joints(seq.skeleton)
    kin = Kinematics(seq.skeleton, seq.channels, seq.rotation_order, joints=ev.joints, axes=BVH_TO_BLENDER,
                     dtype=np.float64)
    np.testing.assert_allclose(large.joints, ev.positions(kin.sequence(seq)), atol=1e-9)


def test_jittered_proportions_are_seeded_symmetric_and_in_range(walk):
    skel = walk.skeleton
    a = subject_proportions(skel, 0.1, np.random.default_rng(5))
    b = subject_proportions(skel, 0.1, np.random.default_rng(5))
    c = subject_proportions(skel, 0.1, np.random.default_rng(6))
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)
    assert np.all((a >= 0.9) & (a <= 1.1)) and (a != 1).sum() == 16  # 8 segments, both sides
    for left, right in (("LeftLeg", "RightLeg"), ("LeftForeArm", "RightForeArm"), ("LeftArm", "RightArm")):
        assert a[skel.index(left)] == a[skel.index(right)]
    # The root moves by S times the legs' length ratio: longer legs, longer steps.
    r = root_scale(skel, 1.05, a)
    thigh, shin = (np.linalg.norm(skel.offsets[skel.index(j)]) for j in ("LeftLeg", "LeftFoot"))
    ratio = (a[skel.index("LeftLeg")] * thigh + a[skel.index("LeftFoot")] * shin) / (thigh + shin)
    assert r == pytest.approx(1.05 * ratio, rel=2e-3)  # left and right legs differ by millimetres
    sub = subject_sequence(walk, 1.05, a)
    np.testing.assert_allclose(sub.root_position, walk.root_position * r)
    np.testing.assert_array_equal(sub.angles, walk.angles)
    assert subject_sequence(walk) is walk


@pytest.mark.parametrize("scale, jitter, match", [(0.89, 0.0, "scale must be in"), (1.2, 0.0, "scale must be in"),
                                                  (float("nan"), 0.0, "scale"), (1.0, -0.01, "jitter"),
                                                  (1.0, 0.2, "jitter must be in")])
def test_bad_subject_options_are_refused(scale, jitter, match):
    with pytest.raises(CyclicMotionError, match=match):
        check_subject(scale, jitter)


def test_unknown_body_is_refused_by_name():
    with pytest.raises(CyclicMotionError, match="body must be one of cylinders, casual, dress, coat, got 'robot'"):
        check_body("robot")
    for name in BODIES:
        check_body(name)


def test_outfit_trees_cover_the_skeleton_and_label_every_face(walk):
    skel = walk.skeleton
    for fit in OUTFITS.values():
        tree = skin_tree(skel, fit)
        assert len(tree.edges) == len(tree.names) - 1  # one tree
        # The hair stands above the head's End Site; the shoes reach below the ankles.
        h = stature(skel)
        top = tree.points[:, 1] + tree.radii
        assert 0.8 * h < top.max() - (tree.points[:, 1] - tree.radii).min() < 1.1 * h
        # Points on the tree's own nodes belong to the node's region or its parent edge's.
        regions, uvs = surface_regions_and_uvs(tree, tree.points, [[i] for i in range(len(tree.names))])
        shoes = [i for i, n in enumerate(tree.names) if n.endswith("_toe")]
        assert all(regions[i] == "shoes" for i in shoes)
        assert all(np.isfinite(uv).all() for uv in uvs)


def test_outfit_textures_have_structure_and_differ_by_seed():
    for kind in OUTFIT_KINDS:
        a = outfit_texture(np.random.default_rng(1), kind, 64)
        b = outfit_texture(np.random.default_rng(2), kind, 64)
        assert a.shape == (64, 64, 3) and a.dtype == np.float32 and 0 <= a.min() and a.max() <= 1
        assert a.std(axis=(0, 1)).max() > 0.005  # not flat
        assert np.abs(a - b).mean() > 0.01
    with pytest.raises(ValueError, match="texture kind"):
        outfit_texture(np.random.default_rng(0), "fur")


def test_weights_are_kept_to_the_nearest_limb(walk):
    from cyclic_motion.core.outfits import restrict_weights

    skel = walk.skeleton
    tree = skin_tree(skel, OUTFITS["casual"])
    # A point on the chest's side and one on the left shin, with heat weights that leak across.
    chest = tree.points[tree.names.index("chest")] + [tree.radii[tree.names.index("chest")], 0.0, 0.0]
    shin = tree.points[tree.names.index("Left_shin")]
    heat = np.zeros((2, skel.n_joints))
    heat[0, skel.index("Spine1")], heat[0, skel.index("LeftHand")] = 0.6, 0.4   # a hand reaching the chest
    heat[1, skel.index("LeftLeg")], heat[1, skel.index("RightLeg")] = 0.7, 0.3  # the other shin
    w = restrict_weights(skel, tree, np.array([chest, shin]), heat)
    assert w[0, skel.index("LeftHand")] == 0 and w[0, skel.index("Spine1")] == pytest.approx(1.0)
    assert w[1, skel.index("RightLeg")] == 0 and w[1, skel.index("LeftLeg")] == pytest.approx(1.0)
    # No weight left: the vertex takes its edge's bone.
    assert restrict_weights(skel, tree, shin[None], np.zeros((1, skel.n_joints)))[0, skel.index("LeftLeg")] == 1


def test_a_rest_pose_with_the_arms_down_is_refused_for_clothed_bodies():
    i_pose = read_sequence(os.path.join(REPO, "sample_scenes", "mocap", "131_01.bvh")).skeleton
    with pytest.raises(CyclicMotionError, match="arms down.*use --body cylinders"):
        skin_tree(i_pose, OUTFITS["dress"])
