"""Bone maps and the retargeting math (without Blender)."""

import numpy as np
import pytest

from cyclic_motion.core.bone_maps import BoneMap, correspondence, detect_bone_map, load_bone_map, presets, save_bone_map
from cyclic_motion.core.bvh import read_bvh
from cyclic_motion.core.errors import RetargetError
from cyclic_motion.core.retarget import BVH_TO_BLENDER, RigRest, pose_from_basis, retarget, source_world_pose
from cyclic_motion.core.rotations import axis_rotation, rotation_between


def test_presets_ship_and_detect(mocap_dir):
    ps = presets()
    assert {"cmu_motionbuilder", "cmu_3dsmax", "mixamo", "rigify"} <= set(ps)
    cmu = read_bvh(mocap_dir / "07_01.bvh").skeleton.names
    max3 = read_bvh(mocap_dir / "131_01.bvh").skeleton.names
    assert detect_bone_map(cmu)[0] == "cmu_motionbuilder"
    assert detect_bone_map(max3)[0] == "cmu_3dsmax"
    mixamo = ["mixamorig1:Hips", "mixamorig1:Spine", "mixamorig1:LeftUpLeg", "mixamorig1:LeftLeg"]
    assert detect_bone_map(mixamo)[0] == "mixamo"
    assert detect_bone_map(["DEF-thigh.L", "DEF-shin.L", "DEF-spine"])[0] == "rigify"


def test_3dsmax_names_map_by_role_not_by_spelling(mocap_dir):
    # 131's "LeftShoulder" is the upper arm (CMU "LeftArm"); its "Neck" is CMU's "Neck1".
    cmu = read_bvh(mocap_dir / "07_01.bvh").skeleton.names
    max3 = read_bvh(mocap_dir / "131_01.bvh").skeleton.names
    m = correspondence(max3, cmu)  # target CMU bone -> source 131 joint
    assert m["LeftArm"] == "LeftShoulder" and m["LeftShoulder"] == "LeftCollar"
    assert m["Neck1"] == "Neck" and m["LeftUpLeg"] == "LeftHip"
    assert len(m) == 31


def test_correspondence_refuses_unrelated_rigs():
    with pytest.raises(RetargetError, match="no bone of the target matches"):
        correspondence(["Hips", "LeftUpLeg"], ["Bone", "Bone.001"])


def test_bone_map_file_round_trip_and_errors(tmp_path):
    bm = BoneMap("mine", {"Hips": "pelvis", "LeftUpLeg": "thigh_l"})
    save_bone_map(bm, tmp_path / "m.json")
    back = load_bone_map(tmp_path / "m.json")
    assert back.bones == bm.bones and back.name == "mine"
    (tmp_path / "bad.json").write_text("{not json")
    with pytest.raises(RetargetError, match="not a JSON bone map"):
        load_bone_map(tmp_path / "bad.json")
    (tmp_path / "dup.json").write_text('{"bones": {"A": "x", "B": "x"}}')
    with pytest.raises(RetargetError, match="mapped twice"):
        load_bone_map(tmp_path / "dup.json")


def _rig_from_skeleton(skel, rolls, arm_down=0.0):
    """A Blender-like rig on a skeleton: bone Y along the bone, a given roll per bone.

    With ``arm_down`` the upper arms' rest direction is lowered (an A-pose)."""
    C = BVH_TO_BLENDER
    heads = skel.rest_positions() @ C.T
    tails = skel.rest_tails() @ C.T
    names = skel.names
    if arm_down:
        for side, sgn in (("Left", 1), ("Right", -1)):
            a = names.index(side + "Arm")
            R = axis_rotation("Y", -sgn * arm_down)
            # rotate the whole arm chain about the shoulder joint
            chain = [a] + [j for j in range(len(names)) if _descends(skel, j, a)]
            for j in chain:
                if j != a:
                    heads[j] = heads[a] + R @ (heads[j] - heads[a])
                tails[j] = heads[a] + R @ (tails[j] - heads[a])
    M = np.tile(np.eye(4), (len(names), 1, 1))
    for j in range(len(names)):
        y = tails[j] - heads[j]
        base = rotation_between([0, 1, 0], y)
        M[j, :3, :3] = base @ axis_rotation("Y", rolls[j])
        M[j, :3, 3] = heads[j]
    return RigRest(names, skel.parents.copy(), M, tails)


def _descends(skel, j, a):
    p = skel.parents[j]
    while p >= 0:
        if p == a:
            return True
        p = skel.parents[p]
    return False


@pytest.mark.parametrize("arm_down", [0.0, 0.6])
def test_retarget_keeps_world_bone_directions(mocap_dir, arm_down):
    seq = read_bvh(mocap_dir / "07_01.bvh").frames(0, 60)
    skel = seq.skeleton
    rng = np.random.default_rng(3)
    rig = _rig_from_skeleton(skel, rng.uniform(-np.pi, np.pi, skel.n_joints), arm_down)
    G, P, rest = source_world_pose(skel, seq)
    tails = skel.rest_tails() @ BVH_TO_BLENDER.T
    mapping = {j: j for j in range(skel.n_joints)}
    basis, pose = retarget(rig, mapping, G, P[:, 0], rest, skel.parents, tails)
    np.testing.assert_allclose(pose_from_basis(rig, basis), pose, atol=1e-9)
    # Every bone with one child: target segment direction == source segment direction.
    for j in range(skel.n_joints):
        kids = skel.children(j)
        if len(kids) != 1:
            continue
        k = kids[0]
        src = P[:, k] - P[:, j]
        tgt = pose[:, k, :3, 3] - pose[:, j, :3, 3]
        angle = np.arctan2(np.linalg.norm(np.cross(src, tgt), axis=1), np.sum(src * tgt, 1))
        assert np.degrees(angle).max() < 1e-6, skel.names[j]
    np.testing.assert_allclose(pose[:, 0, :3, 3], P[:, 0], atol=1e-12)
