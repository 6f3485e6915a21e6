"""Body model, evaluation joints, vectorised kinematics and the footage plan, against references the test knows."""

import dataclasses
import os

import numpy as np
import pytest

from cyclic_motion.core.body import LIMB_SPECS, BodyModel, surface_samples
from cyclic_motion.core.bone_maps import presets
from cyclic_motion.core.errors import RetargetError, SequenceError
from cyclic_motion.core.footage_plan import plan_footage
from cyclic_motion.core.joints import JOINT_NAMES, evaluation_joints
from cyclic_motion.core.kinematics import Kinematics
from cyclic_motion.core.mocap_io import read_sequence
from cyclic_motion.core.retarget import BVH_TO_BLENDER as C
from cyclic_motion.core.skeleton import Skeleton, forward_kinematics, local_rotations
from cyclic_motion.core.textures import clutter_texture, limb_texture

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
MOCAP = os.path.join(REPO, "sample_scenes", "mocap")


@pytest.fixture(scope="module")
def walk():
    return read_sequence(os.path.join(MOCAP, "02_01.bvh"))


def random_poses(seq, n, seed=0, spread=0.4):
    rng = np.random.default_rng(seed)
    rows = rng.integers(0, seq.n_frames, n)
    return (seq.angles[rows] + rng.normal(0, spread, (n, seq.n_channels)), seq.root_position[rows],
            seq.root_rotation[rows] + rng.normal(0, spread, (n, 3)))


def reference_fk(seq, angles, root_pos, root_rot):
    s = dataclasses.replace(seq, angles=angles, root_position=root_pos, root_rotation=root_rot)
    G, P = forward_kinematics(seq.skeleton, local_rotations(seq.skeleton, s), root_pos)
    return C @ G, P @ C.T  # bone-to-world linear maps and world heads


@pytest.mark.parametrize("dtype, tol", [(np.float64, 1e-12), (np.float32, 2e-5)])
def test_kinematics_equals_the_reference_forward_kinematics(walk, dtype, tol):
    a, rp, rr = random_poses(walk, 50)
    G, P = reference_fk(walk, a, rp, rr)
    pose = Kinematics(walk.skeleton, walk.channels, walk.rotation_order, dtype=dtype)(a, rp, rr)
    assert pose.linear.dtype == dtype
    np.testing.assert_allclose(pose.positions(), P, atol=tol)
    np.testing.assert_allclose(pose.rotations(), G @ C.T, atol=tol)
    T = pose.transforms()
    np.testing.assert_allclose(T[..., :3, 3], P, atol=tol)
    np.testing.assert_allclose(T[..., 3, :], np.broadcast_to([0, 0, 0, 1], T.shape[:-2] + (4,)))


def test_kinematics_evaluates_only_the_chains_asked_for(walk):
    sk = walk.skeleton
    kin = Kinematics(sk, walk.channels, joints=["LeftFoot", "Head"])
    names = {sk.names[j] for j in kin.joints}
    assert names == {"Hips", "LHipJoint", "LeftUpLeg", "LeftLeg", "LeftFoot", "LowerBack", "Spine", "Spine1",
                     "Neck", "Neck1", "Head"}
    a, rp, rr = random_poses(walk, 7)
    full = Kinematics(sk, walk.channels)(a, rp, rr)
    part = kin(a, rp, rr)
    for j in kin.joints:
        np.testing.assert_allclose(part.origin[part.slot(j)], full.origin[full.slot(j)], atol=1e-6)


def test_surface_samples_lie_on_the_frustum_with_outward_unit_normals():
    radii = np.array([[0.08, 0.05], [0.04, 0.03]])
    L = 0.4
    p, n = surface_samples(radii, L, 200)
    u = p[:, 2] / L
    assert u.min() > 0 and u.max() < 1
    a = radii[0, 0] + (radii[1, 0] - radii[0, 0]) * u
    b = radii[0, 1] + (radii[1, 1] - radii[0, 1]) * u
    np.testing.assert_allclose((p[:, 0] / a) ** 2 + (p[:, 1] / b) ** 2, 1.0, atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(n, axis=1), 1.0, atol=1e-12)
    assert np.all(np.einsum("ij,ij->i", n[:, :2], p[:, :2]) > 0)  # outward
    # Orthogonal to the surface: the gradient of the implicit ellipse equation is a normal.
    grad = np.column_stack([2 * p[:, 0] / a**2, 2 * p[:, 1] / b**2,
                            -2 * (p[:, 0] ** 2 * (radii[1, 0] - radii[0, 0]) / a**3
                                  + p[:, 1] ** 2 * (radii[1, 1] - radii[0, 1]) / b**3) / L])
    grad /= np.linalg.norm(grad, axis=1, keepdims=True)
    np.testing.assert_allclose(n, grad, atol=1e-9)


def test_body_limbs_span_their_rest_joints_and_scale_with_the_skeleton(walk):
    sk = walk.skeleton
    body = BodyModel(sk, n_points=30)
    assert body.names == tuple(s.name for s in LIMB_SPECS) and len(body.limbs) == 12
    assert body.points.shape == body.normals.shape == (12, 30, 3)
    rest, tails = sk.rest_positions(), sk.rest_tails()
    thigh = body.limbs[body.names.index("left_thigh")]
    assert sk.names[thigh.joint] == "LeftUpLeg"
    knee = rest[sk.index("LeftLeg")] - rest[thigh.joint]
    np.testing.assert_allclose(thigh.to_bone(np.array([0, 0, thigh.length])), knee, atol=1e-12)
    head = body.limbs[body.names.index("head")]
    np.testing.assert_allclose(head.to_bone(np.array([0, 0, head.length])) + rest[head.joint],
                               tails[sk.index("Head")], atol=1e-12)
    big = Skeleton(sk.names, sk.parents, 2 * sk.offsets, sk.orders, 2 * sk.end_offsets, sk.unit_scale)
    body2 = BodyModel(big, n_points=30)
    np.testing.assert_allclose(body2.local_points, 2 * body.local_points, atol=1e-12)
    for lb in body.limbs:  # plausible human sizes for this ~1.5 m subject
        assert 0.02 < lb.radii.min() and lb.radii.max() < 0.2


def test_placed_points_follow_their_bone_rigidly(walk):
    body = BodyModel(walk.skeleton, n_points=25)
    a, rp, rr = random_poses(walk, 20, seed=3)
    G, P = reference_fk(walk, a, rp, rr)
    pose = Kinematics(walk.skeleton, walk.channels, joints=body.joints, dtype=np.float64)(a, rp, rr)
    pts, nrm = body.place(pose)
    for i, lb in enumerate(body.limbs):
        want = np.einsum("nij,sj->nsi", G[:, lb.joint], body.local_points[i]) + P[:, lb.joint, None]
        np.testing.assert_allclose(pts[:, i], want, atol=1e-10)
        np.testing.assert_allclose(nrm[:, i], np.einsum("nij,sj->nsi", G[:, lb.joint], body.local_normals[i]),
                                   atol=1e-10)
    ends = body.axes(pose)
    for i, lb in enumerate(body.limbs):
        start = G[:, lb.joint] @ lb.origin + P[:, lb.joint]
        np.testing.assert_allclose(ends[:, i, 0], start, atol=1e-10)
        np.testing.assert_allclose(np.linalg.norm(ends[:, i, 1] - ends[:, i, 0], axis=1), lb.length, atol=1e-10)
    R, t = np.linalg.qr(np.random.default_rng(1).normal(size=(3, 3)))[0], np.array([0.1, -0.2, 4.0])
    cam_pts, cam_nrm = body.place(pose, R, t)
    np.testing.assert_allclose(cam_pts, pts @ R.T + t, atol=1e-10)
    np.testing.assert_allclose(cam_nrm, nrm @ R.T, atol=1e-10)


def test_evaluation_joints_on_cmu_and_3dsmax_names(walk):
    sk = walk.skeleton
    ev = evaluation_joints(sk)
    assert ev.names == JOINT_NAMES and len(JOINT_NAMES) == 15
    a, rp, rr = random_poses(walk, 5)
    G, P = reference_fk(walk, a, rp, rr)
    pose = Kinematics(sk, walk.channels, joints=ev.joints, dtype=np.float64)(a, rp, rr)
    J = ev.positions(pose)
    np.testing.assert_allclose(J[:, JOINT_NAMES.index("pelvis")], rp @ C.T, atol=1e-12)
    np.testing.assert_allclose(J[:, JOINT_NAMES.index("left_knee")], P[:, sk.index("LeftLeg")], atol=1e-12)
    h = sk.index("Head")
    mid = P[:, h] + 0.5 * G[:, h] @ (sk.rest_tails()[h] - sk.rest_positions()[h])
    np.testing.assert_allclose(J[:, JOINT_NAMES.index("head")], mid, atol=1e-12)
    # The same skeleton with 3dsMax joint names resolves through the bone-map preset.
    to_max = presets()["cmu_3dsmax"].bones
    renamed = Skeleton(tuple(to_max[n] for n in sk.names), sk.parents, sk.offsets, sk.orders, sk.end_offsets)
    channels = [f"{to_max[c.split(':')[0]]}:{c.split(':')[1]}" for c in walk.channels]
    ev2 = evaluation_joints(renamed)
    pose2 = Kinematics(renamed, channels, joints=ev2.joints, dtype=np.float64)(a, rp, rr)
    np.testing.assert_allclose(ev2.positions(pose2), J, atol=1e-12)
    BodyModel(renamed)  # the limbs resolve too


def test_missing_joint_is_a_clear_error(walk):
    sk = walk.skeleton
    dropped = set()
    for j, n in enumerate(sk.names):  # the right side and everything below it
        if n.startswith("Right") or int(sk.parents[j]) in dropped:
            dropped.add(j)
    keep = [j for j in range(sk.n_joints) if j not in dropped]
    index = {j: k for k, j in enumerate(keep)}
    small = Skeleton(tuple(sk.names[j] for j in keep), [index.get(int(sk.parents[j]), -1) if j else -1 for j in keep],
                     sk.offsets[keep], tuple(sk.orders[j] for j in keep), sk.end_offsets[keep])
    with pytest.raises(RetargetError, match="RightArm"):
        evaluation_joints(small)
    # One error listing every canonical joint that did not resolve, and how to give a map.
    with pytest.raises(RetargetError) as err:
        BodyModel(small)
    message = str(err.value)
    for canonical in ("RightArm", "RightForeArm", "RightHand", "RightUpLeg", "RightLeg", "RightFoot", "RightToeBase"):
        assert canonical in message.split("(needed by")[0]
    assert "needed by the body model" in message and '{"bones": {"RightArm"' in message and "--bone-map" in message


def test_textures_are_seeded_and_distinct_per_limb():
    a = limb_texture(np.random.default_rng(5), 0, 64)
    b = limb_texture(np.random.default_rng(5), 0, 64)
    c = limb_texture(np.random.default_rng(5), 1, 64)
    np.testing.assert_array_equal(a, b)
    assert a.shape == (64, 64, 3) and a.dtype == np.float32 and 0 <= a.min() and a.max() <= 1
    assert np.abs(a.mean(axis=(0, 1)) - c.mean(axis=(0, 1))).max() > 0.05  # another hue
    assert a.std() > 0.1  # texture, not a flat colour
    for kind in ("wall", "floor", "object"):
        t = clutter_texture(np.random.default_rng(2), 32, kind)
        assert t.shape == (32, 32, 3) and t.std() > 0.02


def test_plan_frames_the_whole_walk_large_enough(walk):
    plan = plan_footage(walk, fps=30, resolution=(640, 480))
    assert plan.n_frames == 86 and plan.joints.shape == (86, 15, 3)
    uv, depth = plan.camera.project(plan.surface)
    assert plan.camera.in_frame(uv, depth).all()
    v = uv[..., 1].reshape(86, -1)
    heights = v.max(axis=1) - v.min(axis=1)
    assert heights.min() / 480 >= 0.4 and plan.framing.min_height_fraction >= 0.4
    np.testing.assert_allclose(plan.source_times, np.arange(86) / 30)
    # The truth joints are forward kinematics of the resampled frames.
    np.testing.assert_allclose(plan.joints[:, 0], plan.sequence.root_position @ C.T, atol=1e-12)
    # The floor is at the lowest vertex of the rendered meshes, below every surface sample.
    kin = Kinematics(plan.sequence.skeleton, plan.sequence.channels, plan.sequence.rotation_order, dtype=np.float64)
    pose = kin.sequence(plan.sequence)
    lowest = min(
        (np.einsum("ijf,vj->fvi", pose.linear[pose.slot(lb.joint)], plan.body.mesh(k)[0])
         + pose.origin[pose.slot(lb.joint)].T[:, None])[..., 2].min() for k, lb in enumerate(plan.body.limbs))
    assert abs(plan.floor - lowest) < 1e-9 and plan.floor < plan.surface[..., 2].min() - 1e-3


def test_plan_rejects_bad_frame_ranges(walk):
    with pytest.raises(SequenceError, match="outside"):
        plan_footage(walk, start=86)
    with pytest.raises(SequenceError, match="need 100"):
        plan_footage(walk, frames=90, start=10)
    with pytest.raises(SequenceError, match="at least 1"):
        plan_footage(walk, frames=0)
    sub = plan_footage(walk, frames=5, start=20)
    np.testing.assert_allclose(sub.source_times, (20 + np.arange(5)) / 30)


def test_plan_of_a_walk_on_the_spot_uses_the_walkers_facing(walk):
    plan = plan_footage(walk, frames=1, start=40)
    j = plan.joints[0]
    left = j[JOINT_NAMES.index("left_hip")] - j[JOINT_NAMES.index("right_hip")]
    to_cam = plan.camera.centre - j[0]
    # Azimuth 90: the camera on the walker's left, looking at its side.
    assert plan.framing.azimuth == 90.0
    cos = left[:2] @ to_cam[:2] / np.linalg.norm(left[:2]) / np.linalg.norm(to_cam[:2])
    assert cos > 0.95
