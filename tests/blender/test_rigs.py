"""Learn, Bake, Render Footage and Track in Blender on rigs that are not CMU's.

A Mixamo armature comes from Blender's own BVH importer (``import_anim.bvh``) on
Mixamo-convention files written from CMU walks (tools/bvh_layouts.py: ``mixamorig:``
names, six channels on every joint, centimetres, Z X Y rotations); a Rigify armature is
built with the deform bones of a generated Rigify rig (DEF- names, the limbs split into
twist segments, DEF-pelvis between the spine and each thigh) and given the walks by the
Retarget operator. The motion is CMU's in both, so each outcome is checked against the
same steps on CMU's own skeleton: the cycle lengths, the eigen-walk's stride, its feet,
the footage's truth and the tracker's error against that truth.
"""

import pathlib
import sys

import bpy
import numpy as np
import pytest

from cyclic_motion.blender.action_io import action_to_sequence, keys_fps
from cyclic_motion.blender.actions import channelbag_of, pose_curves
from cyclic_motion.blender.model_store import load_model, store_model
from cyclic_motion.core.bvh import read_bvh
from cyclic_motion.core.eigenwalk import repeat_cycle
from cyclic_motion.core.foot_lock import leg_lengths
from cyclic_motion.core.joints import evaluation_joints
from cyclic_motion.core.kinematics import Kinematics
from cyclic_motion.core.model import CyclicMotionModel
from cyclic_motion.core.retarget import BVH_TO_BLENDER
from cyclic_motion.core.root_travel import model_travel
from cyclic_motion.core.skate import foot_skate

ROOT = pathlib.Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "tools"))
from bvh_layouts import convert  # noqa: E402

WALKS = ("07_01", "07_02", "07_03")
HELD_OUT = "02_01"
FRAMES, PARTICLES, SEED = 8, 300, 0
STRIDE_TOL = 0.015  # relative: one motion on two skeletons
Q = 4  # components: fewer than the default's 5-6 for three walks, so that the FPCA takes seconds


@pytest.fixture(scope="module")
def cmu_model(mocap_dir):
    return CyclicMotionModel(n_components=Q).fit([read_bvh(mocap_dir / f"{w}.bvh") for w in WALKS])


@pytest.fixture(scope="module")
def train_skate(mocap_dir):
    return float(np.median([foot_skate(read_bvh(mocap_dir / f"{w}.bvh")).speed for w in WALKS]))


@pytest.fixture(scope="module")
def mixamo_files(tmp_path_factory, mocap_dir):
    out = tmp_path_factory.mktemp("mixamo")
    for w in WALKS + (HELD_OUT,):
        (out / f"{w}.bvh").write_text(convert(mocap_dir / f"{w}.bvh", "mixamo", "cm"))
    return out


def _stride(model, coeffs_sigma=()):
    """Horizontal root travel per cycle over the model skeleton's thigh + shin length."""
    c = np.zeros(model.n_components_)
    c[: len(coeffs_sigma)] = coeffs_sigma
    d = model_travel(model, c * model.sigma_).per_cycle
    return float(np.hypot(d[0], d[2]) / np.mean(leg_lengths(model.skeleton_)))


def _learn_on(holder, armatures):
    for o in bpy.data.objects:
        o.select_set(o in armatures)
    bpy.context.view_layer.objects.active = holder
    bpy.context.scene.cyclic_motion_learn.components = Q
    assert bpy.ops.cyclic_motion.learn_model() == {"FINISHED"}
    return load_model(holder)


def _bake_and_check(holder, model, cmu_model, train_skate):
    """Bake the mean walk: the feet stay planted and the stride is the CMU model's (the mean, not a
    component: two models' components need not agree in sign or order)."""
    w = holder.cyclic_motion_walk
    w.cycle_frames = 60
    assert bpy.ops.cyclic_motion.bake_eigenwalk() == {"FINISHED"}
    action = holder.animation_data.action
    assert "EigenWalk" in action.name
    seq, _ = action_to_sequence(holder, keys_fps(action, bpy.context.scene))
    np.testing.assert_allclose(seq.angles[-1], seq.angles[0], atol=1e-4)      # one closed cycle
    skate = foot_skate(repeat_cycle(seq, 4)).speed
    assert skate <= 1.5 * train_skate, (skate, train_skate)
    travel = seq.root_position[-1] - seq.root_position[0]
    stride = np.hypot(travel[0], travel[2]) / np.mean(leg_lengths(seq.skeleton))
    assert stride == pytest.approx(_stride(cmu_model), rel=STRIDE_TOL)
    return seq


def test_mixamo_armature_learns_and_bakes_as_cmu(empty_scene, mixamo_files, cmu_model, train_skate):
    arms = []
    for w in WALKS:
        # the file's 120 fps as the scene's: one key per file frame, played at its own rate
        bpy.ops.import_anim.bvh(filepath=str(mixamo_files / f"{w}.bvh"), global_scale=0.01, update_scene_fps=True)
        arms.append(bpy.context.view_layer.objects.active)
    assert all(b.name.startswith("mixamorig:") for b in arms[0].pose.bones)
    model = _learn_on(arms[0], arms)
    assert model.n_components_ == Q
    # the same motion: the same cycle lengths (frames; Blender's importer keys the calibration
    # T-pose, which Learn trims as our reader does) and the planted foot's stride (Euler angles in
    # another order average a little differently; with the T-pose left in, 3-4 % off)
    np.testing.assert_allclose(model.periods_, cmu_model.periods_, rtol=0.01)
    assert _stride(model) == pytest.approx(_stride(cmu_model), rel=STRIDE_TOL)
    _bake_and_check(arms[0], model, cmu_model, train_skate)


# Rigify's deform bones: (bone, parent, canonical joint at the head, canonical joint at the tail
# or None for a tip, split into this many segments).
_SPINE = ["Hips", "LowerBack", "Spine", "Spine1", "Neck", "Neck1", "Head"]
RIGIFY = [(("DEF-spine" + (f".{k:03d}" if k else "")), ("DEF-spine" + (f".{k - 1:03d}" if k > 1 else ""))
           if k else None, j, _SPINE[k + 1] if k + 1 < len(_SPINE) else None, 1) for k, j in enumerate(_SPINE)]
for side, s in (("Left", "L"), ("Right", "R")):
    RIGIFY += [
        (f"DEF-pelvis.{s}", "DEF-spine", "Hips", f"{side}UpLeg", 1),
        (f"DEF-thigh.{s}", f"DEF-pelvis.{s}", f"{side}UpLeg", f"{side}Leg", 2),
        (f"DEF-shin.{s}", f"DEF-thigh.{s}.001", f"{side}Leg", f"{side}Foot", 2),
        (f"DEF-foot.{s}", f"DEF-shin.{s}.001", f"{side}Foot", f"{side}ToeBase", 1),
        (f"DEF-toe.{s}", f"DEF-foot.{s}", f"{side}ToeBase", None, 1),
        (f"DEF-shoulder.{s}", "DEF-spine.003", f"{side}Shoulder", f"{side}Arm", 1),
        (f"DEF-upper_arm.{s}", f"DEF-shoulder.{s}", f"{side}Arm", f"{side}ForeArm", 2),
        (f"DEF-forearm.{s}", f"DEF-upper_arm.{s}.001", f"{side}ForeArm", f"{side}Hand", 2),
        (f"DEF-hand.{s}", f"DEF-forearm.{s}.001", f"{side}Hand", None, 1),
    ]


def _build_rigify(context, skel, name="RigifyRig"):
    """An armature of Rigify deform bones on a CMU skeleton's joints (twist segments included)."""
    from mathutils import Vector

    heads = skel.rest_positions() @ BVH_TO_BLENDER.T
    arm = bpy.data.armatures.new(name)
    obj = bpy.data.objects.new(name, arm)
    context.collection.objects.link(obj)
    context.view_layer.objects.active = obj
    bpy.ops.object.mode_set(mode="EDIT")
    ebs = {}
    for bone, parent, joint, tip, parts in RIGIFY:
        a = heads[skel.index(joint)]
        if tip is not None:
            b = heads[skel.index(tip)]
        else:  # a tip bone points on along its parent
            j = skel.index(joint)
            b = a + 0.5 * (a - heads[skel.parents[j]])
        if np.linalg.norm(b - a) < 1e-3:
            b = a + np.array([0.0, 0.0, 0.05])
        for k in range(parts):
            eb = arm.edit_bones.new(bone + (f".{k:03d}" if k else ""))
            eb.head, eb.tail = Vector(a + (b - a) * k / parts), Vector(a + (b - a) * (k + 1) / parts)
            up = parent if k == 0 else bone + (f".{k - 1:03d}" if k > 1 else "")
            if up is not None:
                eb.parent = ebs[up]
            ebs[eb.name] = eb
    bpy.ops.object.mode_set(mode="OBJECT")
    return obj


def _retarget(source, target):
    for o in bpy.data.objects:
        o.select_set(o in (source, target))
    bpy.context.view_layer.objects.active = target
    assert bpy.ops.cyclic_motion.retarget() == {"FINISHED"}
    return target.animation_data.action


@pytest.fixture(scope="module")
def rigify_learnt(tmp_path_factory, mocap_dir, cmu_model):
    """The walks imported, retargeted onto Rigify armatures and learnt (Learn Model on their
    actions): the saved .blend (model on Rigify0) and the model."""
    bpy.ops.wm.read_factory_settings(use_empty=True)
    rigs = []
    for k, w in enumerate(WALKS):
        assert bpy.ops.cyclic_motion.import_mocap(filepath=str(mocap_dir / f"{w}.bvh")) == {"FINISHED"}
        src = bpy.context.view_layer.objects.active
        rigs.append(_build_rigify(bpy.context, cmu_model.skeleton_, f"Rigify{k}"))
        _retarget(src, rigs[-1])
    assert {b.name for b in rigs[0].pose.bones} >= {"DEF-thigh.L.001", "DEF-spine.006"}
    model = _learn_on(rigs[0], rigs)
    path = tmp_path_factory.mktemp("rigify") / "learnt.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(path))
    return path, model


def test_rigify_armature_learns_and_bakes_as_cmu(rigify_learnt, cmu_model, train_skate):
    path, model = rigify_learnt
    np.testing.assert_allclose(model.periods_, cmu_model.periods_, atol=0.5)
    assert _stride(model) == pytest.approx(_stride(cmu_model), rel=STRIDE_TOL)
    bpy.ops.wm.open_mainfile(filepath=str(path))
    # Rigify's legs are two segments each, measured as one: the same legs, so Auto locked nothing
    rigs = [o for o in bpy.data.objects if o.name.startswith("Rigify")]
    assert len(rigs) == len(WALKS)
    for rig in rigs:
        assert all("GENERATED" not in {kp.type for fc in props.values() for kp in fc.keyframe_points}
                   for props in pose_curves(channelbag_of(rig)).values()), rig.name
    holder = bpy.data.objects["Rigify0"]
    bpy.context.view_layer.objects.active = holder
    _bake_and_check(holder, model, cmu_model, train_skate)


# ------------------------------------------------------------------ footage and tracking
def _render(mocap, out):
    assert bpy.ops.cyclic_motion.render_footage(mocap=str(mocap), output=str(out), width=320, height=240,
                                                frames=FRAMES, media="png") == {"FINISHED"}
    return np.load(out / "truth.npz")


@pytest.fixture(scope="module")
def footage(tmp_path_factory, mocap_dir, mixamo_files):
    """The held-out walk rendered from its CMU file and from its Mixamo-convention file."""
    bpy.ops.wm.read_factory_settings(use_empty=True)
    out = tmp_path_factory.mktemp("footage")
    return {k: (out / k, _render(path, out / k)) for k, path in
            (("cmu", mocap_dir / f"{HELD_OUT}.bvh"), ("mixamo", mixamo_files / f"{HELD_OUT}.bvh"))}


def _track(directory, model, armature=None):
    """Open a rendered scene.blend, put ``model`` on its armature (or on ``armature(scene)``), Track;
    the tracked joints' mean error against truth.npz (m)."""
    bpy.ops.wm.open_mainfile(filepath=str(directory / "scene.blend"))
    arm = next(o for o in bpy.data.objects if o.type == "ARMATURE")
    if armature is not None:
        arm = armature(arm)
    store_model(arm, model)
    s = bpy.context.scene.cyclic_motion_track
    strip = next(iter(bpy.context.scene.sequence_editor.strips_all))
    s.strip, s.armature, s.particles, s.seed, s.frames, s.overlay = strip.name, arm, PARTICLES, SEED, FRAMES, False
    s.find_walker = False   # from the armature's pose over the first frame (the footage's true pose)
    assert bpy.ops.cyclic_motion.track() == {"FINISHED"}
    seq, _ = action_to_sequence(arm, bpy.context.scene.render.fps)
    joints = evaluation_joints(seq.skeleton)
    kin = Kinematics(seq.skeleton, seq.channels, seq.rotation_order, joints=set(joints.joints.tolist()),
                     dtype=np.float64)
    ours = joints.positions(kin(seq.angles, seq.root_position, seq.root_rotation))
    truth = np.load(directory / "truth.npz")["joints"][:FRAMES]
    return float(np.linalg.norm(ours - truth, axis=2).mean())


@pytest.fixture(scope="module")
def cmu_error(footage, cmu_model):
    """The tracker's error on the CMU footage with the CMU armature and model (m)."""
    return _track(footage["cmu"][0], cmu_model)


def test_mixamo_footage_and_tracking(footage, mixamo_files, cmu_error):
    (_, cmu_truth), (mix_dir, mix_truth) = footage["cmu"], footage["mixamo"]
    # the footage's truth is the motion's, whatever the file's layout
    np.testing.assert_allclose(mix_truth["joints"], cmu_truth["joints"], atol=1e-3)
    from cyclic_motion.core.mocap_io import read_sequence

    mix_model = CyclicMotionModel(n_components=Q).fit([read_sequence(mixamo_files / f"{w}.bvh") for w in WALKS])
    err_cmu, err_mix = cmu_error, _track(mix_dir, mix_model)
    # started from the true pose, a few frames at a few hundred particles: the tracker's own
    # error on CMU's skeleton, and the same on Mixamo's
    assert err_cmu < 0.2, err_cmu   # a sanity bound; the comparison below is the test
    assert err_mix < 1.5 * err_cmu + 0.01, (err_mix, err_cmu)


def test_rigify_tracking(footage, rigify_learnt, cmu_error):
    """The footage's armature retargeted onto a Rigify rig (its pose over the first frame), tracked
    with the model learnt on Rigify armatures."""
    _, learnt = rigify_learnt

    def rigify(arm):
        seq, _ = action_to_sequence(arm, bpy.context.scene.render.fps)
        rig = _build_rigify(bpy.context, seq.skeleton)
        rig.matrix_world = arm.matrix_world
        _retarget(arm, rig)
        return rig

    err_rig = _track(footage["cmu"][0], learnt, rigify)
    assert err_rig < 1.5 * cmu_error + 0.01, (err_rig, cmu_error)
