"""Canonical joints through bone maps: presets (_L/_R, Mixamo, Rigify deform, CMU), detection by name
pattern, a user's JSON map kept with the skeleton, and the anatomy users (body model, evaluation
joints, the model's phase channel) on skeletons whose names are not CMU's. The truth: the same
skeleton under CMU names."""

import json

import numpy as np
import pytest

from cyclic_motion.core.body import BodyModel
from cyclic_motion.core.bone_maps import detect_bone_map, load_bone_map, presets
from cyclic_motion.core.bvh import parse_bvh, read_bvh
from cyclic_motion.core.errors import RetargetError
from cyclic_motion.core.joints import ANATOMY, canonical_names, evaluation_joints, with_bone_map
from cyclic_motion.core.kinematics import Kinematics
from cyclic_motion.core.model import CyclicMotionModel
from cyclic_motion.core.name_patterns import split_name
from cyclic_motion.core.skeleton import Skeleton
from tools.bvh_layouts import convert

#: CMU joint -> a name in other conventions (Unreal, 3ds Max Biped, Rigify deform with its ORG twins).
STYLES = {
    "unreal": {"Hips": "pelvis", "LowerBack": "spine_01", "Spine": "spine_02", "Spine1": "spine_03", "Neck": "neck_01",
               "Neck1": "neck_02", "Head": "head", "HipJoint": "hipjoint_{s}", "UpLeg": "thigh_{s}", "Leg": "calf_{s}",
               "Foot": "foot_{s}", "ToeBase": "ball_{s}", "Shoulder": "clavicle_{s}", "Arm": "upperarm_{s}",
               "ForeArm": "lowerarm_{s}", "Hand": "hand_{s}", "FingerBase": "palm_{s}", "HandIndex1": "index_01_{s}",
               "Thumb": "thumb_01_{s}"},
    "biped": {"Hips": "Bip01 Pelvis", "LowerBack": "Bip01 Spine", "Spine": "Bip01 Spine1", "Spine1": "Bip01 Spine2",
              "Neck": "Bip01 Neck", "Neck1": "Bip01 Neck1", "Head": "Bip01 Head", "HipJoint": "Bip01 {S} HipJoint",
              "UpLeg": "Bip01 {S} Thigh", "Leg": "Bip01 {S} Calf", "Foot": "Bip01 {S} Foot", "ToeBase": "Bip01 {S} Toe0",
              "Shoulder": "Bip01 {S} Clavicle", "Arm": "Bip01 {S} UpperArm", "ForeArm": "Bip01 {S} Forearm",
              "Hand": "Bip01 {S} Hand", "FingerBase": "Bip01 {S} Palm", "HandIndex1": "Bip01 {S} Finger1",
              "Thumb": "Bip01 {S} Finger0"},
}


def _cmu_part(name):
    for side in ("Left", "Right"):
        if name.startswith(side):
            return side, name[len(side):]
        if name[0] == side[0] and name[1:2].isupper() and name != "LowerBack":
            return side, name[1:]
    return None, name


def rename(skeleton, style):
    table = STYLES[style]
    out = []
    for n in skeleton.names:
        side, part = _cmu_part(n)
        out.append(table[part].format(s=side[0].lower() if side else "", S=side[0] if side else ""))
    return Skeleton(tuple(out), skeleton.parents, skeleton.offsets, skeleton.orders, skeleton.end_offsets)


@pytest.fixture(scope="module")
def walk(mocap_dir):
    return read_bvh(mocap_dir / "02_01.bvh")


def eval_positions(skeleton, seq, names_of):
    ev = evaluation_joints(skeleton)
    channels = [f"{names_of[c.split(':')[0]]}:{c.split(':')[1]}" for c in seq.channels]
    pose = Kinematics(skeleton, channels, joints=ev.joints, dtype=np.float64)(
        seq.angles[:20], seq.root_position[:20], seq.root_rotation[:20])
    return ev.positions(pose)


@pytest.mark.parametrize("style", sorted(STYLES))
def test_name_patterns_resolve_the_anatomy_of_other_conventions(walk, style):
    sk = walk.skeleton
    other = rename(sk, style)
    names_of = dict(zip(sk.names, other.names))
    found = canonical_names(other)
    # Biped's fingers are Finger0 (thumb), Finger1 (index)...: no index by name, the hand's end stands in.
    index = ("LeftHandIndex1",) if style == "unreal" else ()
    for canon in ANATOMY + ("Spine", "Spine1", "Neck1", "RightShoulder") + index:
        assert found[canon] == names_of[canon], canon
    np.testing.assert_allclose(eval_positions(other, walk, names_of), eval_positions(sk, walk, {n: n for n in sk.names}),
                               atol=1e-12)
    a, b = BodyModel(other), BodyModel(sk)
    same = [k for k, n in enumerate(b.names) if index or "lower_arm" not in n]
    np.testing.assert_allclose(a.local_points[same], b.local_points[same], atol=1e-12)


def test_split_name_reads_sides_and_parts():
    cases = {"LeftUpLeg": ("Left", "upleg"), "UpperLeg_L": ("Left", "upperleg"), "thigh.R": ("Right", "thigh"),
             "DEF-thigh.L.001": ("Left", "thigh"), "mixamorig:RightForeArm": ("Right", "forearm"),
             "LHipJoint": ("Left", "hipjoint"), "Bip01 R Calf": ("Right", "calf"), "LowerBack": (None, "lowerback"),
             "joint_Root": (None, "jointroot"), "HandLeft": ("Left", "hand")}
    for name, expected in cases.items():
        assert split_name(name) == expected, name


@pytest.mark.parametrize("layout, preset", [("lr", "lr_suffix"), ("mixamo", "mixamo")])
def test_library_layouts_resolve_and_learn_the_cmu_model(mocap_dir, layout, preset):
    # The _L/_R and Mixamo layouts of the same walks: the same body, joints and model as the CMU files.
    files = [mocap_dir / f"{n}.bvh" for n in ("07_01", "07_02", "07_03")]
    seqs = [parse_bvh(convert(f, layout, "cm"), path=f.name) for f in files]
    sk = seqs[0].skeleton
    assert detect_bone_map(sk.names)[0] == preset
    cmu = [read_bvh(f) for f in files]
    ref = CyclicMotionModel().fit(cmu)
    model = CyclicMotionModel().fit(seqs)
    assert model.channels_[model.alignment_.phase_channel] == canonical_names(sk)["LeftUpLeg"] + ":Xrotation"
    if layout == "lr":  # the same Euler channels: the same model
        np.testing.assert_allclose(model.periods_, ref.periods_)
        np.testing.assert_allclose(model.mean_coef_, ref.mean_coef_, atol=1e-9)
    else:  # Z X Y channels: other angles of the same rotations, the same cycles
        np.testing.assert_allclose(model.periods_, ref.periods_, atol=0.05)
    # The layouts keep CMU's extra joints (Neck1, the index finger), which the name patterns find.
    np.testing.assert_allclose(BodyModel(sk).local_points, BodyModel(cmu[0].skeleton).local_points, atol=1e-6)
    # With the preset alone (a real _L/_R skeleton has no upper neck or finger joints) the stand-ins apply:
    # the head starts halfway along the neck, the lower arm ends at the hand bone's end.
    body = BodyModel(sk, bone_map=presets()[preset])
    neck = sk.index(canonical_names(sk)["Neck"])
    head = body.limbs[body.names.index("head")]
    start = sk.rest_positions()[head.joint] + head.origin
    np.testing.assert_allclose(start, 0.5 * (sk.rest_positions()[neck] + sk.rest_tails()[neck]), atol=1e-12)


def test_rigify_deform_bones_win_over_their_org_twins(walk):
    sk = walk.skeleton
    rig = {"Hips": "spine", "LowerBack": "spine.001", "Spine": "spine.002", "Spine1": "spine.003", "Neck": "spine.004",
           "Neck1": "spine.005", "Head": "spine.006", "UpLeg": "thigh.{s}", "Leg": "shin.{s}", "Foot": "foot.{s}",
           "ToeBase": "toe.{s}", "Shoulder": "shoulder.{s}", "Arm": "upper_arm.{s}", "ForeArm": "forearm.{s}",
           "Hand": "hand.{s}", "HipJoint": "pelvis.{s}", "FingerBase": "palm.{s}", "HandIndex1": "f_index.01.{s}",
           "Thumb": "thumb.01.{s}"}
    names = []
    for n in sk.names:
        side, part = _cmu_part(n)
        names.append("DEF-" + rig[part].format(s=side[0] if side else ""))
    deform = Skeleton(tuple(names), sk.parents, sk.offsets, sk.orders, sk.end_offsets)
    found = canonical_names(deform)
    assert found["LeftUpLeg"] == "DEF-thigh.L" and found["Head"] == "DEF-spine.006"
    assert load_bone_map(detect_bone_map(names + ["ORG-thigh.L"])[1].path).resolve(names + ["ORG-thigh.L"])[
        "LeftUpLeg"] == "DEF-thigh.L"
    BodyModel(deform)


def test_unresolvable_names_list_every_missing_joint_and_a_json_map_fixes_them(walk, tmp_path):
    sk = walk.skeleton
    coded = Skeleton(tuple(f"j{k:02d}" for k in range(sk.n_joints)), sk.parents, sk.offsets, sk.orders, sk.end_offsets)
    with pytest.raises(RetargetError) as err:
        BodyModel(coded)
    text = str(err.value)
    for canon in ("LowerBack", "LeftUpLeg", "RightFoot", "Neck", "Head"):
        assert canon in text
    assert '{"bones": {' in text and "--bone-map" in text
    path = tmp_path / "map.json"
    path.write_text(json.dumps({"bones": {n: f"j{k:02d}" for k, n in enumerate(sk.names)}}))
    mapped = with_bone_map(coded, load_bone_map(path))
    body, ref = BodyModel(mapped), BodyModel(sk)
    np.testing.assert_allclose(body.local_points, ref.local_points)
    # The map travels with the skeleton (truth.npz, the model file).
    back = Skeleton.from_arrays(mapped.to_arrays())
    assert back.canonical == mapped.canonical and len(back.canonical) == sk.n_joints
    np.testing.assert_array_equal(evaluation_joints(back).joints, evaluation_joints(sk).joints)
