"""cyclic_motion.import_mocap against Blender's own BVH importer, retargeting,
round trips through actions, options, undo and bad input."""

import numpy as np
import pytest

import bpy

from cyclic_motion.blender.action_io import action_to_sequence
from cyclic_motion.blender.actions import channelbag_of, pose_curves, read_curve
from cyclic_motion.core.bvh import read_bvh
from cyclic_motion.core.npz_io import write_npz
from cyclic_motion.core.retarget import BVH_TO_BLENDER
from cyclic_motion.core.skeleton import forward_kinematics, local_rotations
from tools.bvh_layouts import convert


def world_heads(obj, frames):
    """(F, B, 3) world-space head of every pose bone at each scene frame, by Blender's evaluation."""
    scene = bpy.context.scene
    out = np.empty((len(frames), len(obj.pose.bones), 3))
    for i, f in enumerate(frames):
        scene.frame_set(int(f))
        mw = np.array(obj.matrix_world)
        heads = np.array([tuple(pb.head) for pb in obj.pose.bones])
        out[i] = heads @ mw[:3, :3].T + mw[:3, 3]
    return out


def import_ours(path, **kw):
    assert bpy.ops.cyclic_motion.import_mocap(filepath=str(path), **kw) == {"FINISHED"}
    return bpy.context.view_layer.objects.active


@pytest.mark.parametrize("name, step", [("07_01.bvh", 1), ("131_01.bvh", 5)])
def test_same_world_heads_as_blenders_importer(empty_scene, mocap_dir, name, step):
    path = mocap_dir / name
    ours = import_ours(path, units="CUSTOM", custom_scale=1.0, trim=False)
    bpy.ops.import_anim.bvh(filepath=str(path), global_scale=1.0)
    theirs = bpy.context.view_layer.objects.active
    assert theirs != ours and [b.name for b in theirs.pose.bones] == [b.name for b in ours.pose.bones]
    n = read_bvh(path, trim=False).n_frames
    frames = np.arange(1, n + 1, step)
    a, b = world_heads(theirs, frames), world_heads(ours, frames)
    # Within 1e-4 of the file's unit (CMU: ~5.6 micrometres); float32 keys limit us to ~1e-5.
    assert np.abs(a - b).max() < 1e-4
    # And both agree with the core's forward kinematics of the file.
    seq = read_bvh(path, scale=1.0, trim=False)
    _, P = forward_kinematics(seq.skeleton, local_rotations(seq.skeleton, seq), seq.root_position)
    assert np.abs(P[frames - 1] @ BVH_TO_BLENDER.T - b).max() < 1e-4


@pytest.mark.parametrize("layout, unit, offset_scale", [("lr", "cm", 1.0), ("lr", "cm", 0.7), ("mixamo", "cm", 1.0),
                                                         ("mixamo", "inch", 0.7)])
def test_other_layouts_same_world_heads_as_blenders_importer(empty_scene, mocap_dir, tmp_path, layout, unit, offset_scale):
    # Files written from CMU data in other libraries' layouts (tools/bvh_layouts.py): a static
    # joint_Root above Hips and six channels on every joint (lr), mixamorig: names and Z X Y
    # rotation channels (mixamo); OFFSETs at 0.7 of the position channels in two of them.
    path = tmp_path / f"{layout}.bvh"
    path.write_text(convert(mocap_dir / "07_01.bvh", layout, unit, offset_scale=offset_scale))
    ours = import_ours(path, units="CUSTOM", custom_scale=1.0, trim=False)
    bpy.ops.import_anim.bvh(filepath=str(path), global_scale=1.0)
    theirs = bpy.context.view_layer.objects.active
    names = [b.name for b in ours.pose.bones]
    theirs_names = [b.name for b in theirs.pose.bones]
    assert theirs_names[1:] == names if layout == "lr" else theirs_names == names  # ours without joint_Root
    common = [theirs_names.index(n) for n in names]
    frames = np.arange(1, read_bvh(path, trim=False).n_frames + 1, 7)
    a, b = world_heads(theirs, frames)[:, common], world_heads(ours, frames)
    assert np.abs(a - b).max() < 1e-4  # file units


def test_import_is_not_slower_per_key_path(empty_scene, mocap_dir):
    # The keys are written in bulk: every F-curve has one key per frame and linear interpolation.
    obj = import_ours(mocap_dir / "07_01.bvh")
    curves = pose_curves(channelbag_of(obj))
    assert len(curves) == 31
    fc = curves["LeftUpLeg"][("rotation_euler", 0)]
    assert len(fc.keyframe_points) == 316 and fc.keyframe_points[0].interpolation == "LINEAR"
    assert obj.pose.bones["LeftUpLeg"].rotation_mode == "XYZ"  # BVH "ZYX" is Blender's XYZ
    assert ("location", 0) in curves["Hips"] and ("location", 0) not in curves["LeftUpLeg"]


@pytest.mark.parametrize("name", ["07_12.bvh", "131_01.bvh", "09_01.bvh"])
def test_round_trip_file_sequence_action_sequence(empty_scene, mocap_dir, name):
    src = read_bvh(mocap_dir / name)
    obj = import_ours(mocap_dir / name)
    seq, frames = action_to_sequence(obj, src.fps)
    assert seq.channels == src.channels and seq.n_frames == src.n_frames
    np.testing.assert_array_equal(frames, 1 + np.arange(src.n_frames))
    # Rotations equal everywhere. Euler angles equal where they are well defined: keys are
    # float32 (7 digits), so an angle of 12 rad (131's spinning thumb) or one near gimbal lock
    # (1/cos of the middle angle amplifies any error) cannot come back to 1e-6.
    R1, R2 = local_rotations(src.skeleton, src), local_rotations(seq.skeleton, seq)
    assert np.abs(R1 - R2).max() < 1e-6
    checked = 0
    for bone in src.bones:
        idx, axes = src.bone_channels(bone)
        ok = (np.abs(np.cos(src.angles[:, idx[1]])) > 0.5) & (np.abs(src.angles[:, idx]) < 2 * np.pi).all(axis=1)
        assert np.abs(seq.angles[ok][:, idx] - src.angles[ok][:, idx]).max() < 1e-6, bone
        checked += ok.sum()
    assert checked > 0.95 * src.n_frames * len(src.bones)
    assert np.abs(seq.root_rotation - src.root_rotation).max() < 1e-6
    assert np.abs(seq.root_position - src.root_position).max() < 1e-5  # metres, float32 keys


def test_nan_gaps_survive_npz_action_npz(empty_scene, mocap_dir, tmp_path):
    src = read_bvh(mocap_dir / "07_01.bvh")
    i, _ = src.bone_channels("LeftLeg")
    src.angles[100:130, i] = np.nan  # a gap on the knee
    src.angles[200, src.bone_channels("RightForeArm")[0]] = np.nan
    write_npz(src, tmp_path / "gappy.npz")
    obj = import_ours(tmp_path / "gappy.npz")
    curves = pose_curves(channelbag_of(obj))
    knee_frames, _ = read_curve(curves["LeftLeg"][("rotation_euler", 0)])
    assert len(knee_frames) == src.n_frames - 30
    assert not np.isin(np.arange(101, 131), knee_frames).any()  # scene frame = row + 1
    seq, _ = action_to_sequence(obj, src.fps)
    np.testing.assert_array_equal(np.isnan(seq.angles), np.isnan(src.angles))
    ok = ~np.isnan(src.angles)
    assert np.abs(seq.angles[ok] - src.angles[ok]).max() < 1e-5
    # The gap is not filled silently: neighbouring bones keep all their keys.
    hip_frames, _ = read_curve(curves["LeftUpLeg"][("rotation_euler", 0)])
    assert len(hip_frames) == src.n_frames


@pytest.mark.parametrize("arm_down", [0.0, 0.5])
def test_retarget_onto_mixamo_rig_keeps_world_bone_directions(mixamo_rig, direction_errors, data_counts, empty_scene, mocap_dir, arm_down):
    src = read_bvh(mocap_dir / "07_01.bvh").frames(0, 80)
    skel = src.skeleton
    rng = np.random.default_rng(5)
    obj, canon_parent, names = mixamo_rig(empty_scene, skel, rng.uniform(-3, 3, 40), arm_down)
    obj.select_set(True)
    empty_scene.view_layer.objects.active = obj
    before = data_counts()
    assert bpy.ops.cyclic_motion.import_mocap(filepath=str(mocap_dir / "07_01.bvh"), target="ACTIVE") == {"FINISHED"}
    assert data_counts()["actions"] == before["actions"] + 1 and data_counts()["objects"] == before["objects"]
    rows = np.arange(0, 80, 4)
    worst, checked = direction_errors(obj, canon_parent, names, skel, src, rows, rows + 1)
    assert worst < 1.0, worst
    assert checked >= 20 * 12


def test_import_onto_active_keeps_existing_action(empty_scene, mocap_dir):
    first = import_ours(mocap_dir / "07_01.bvh")
    old = first.animation_data.action
    assert bpy.ops.cyclic_motion.import_mocap(filepath=str(mocap_dir / "07_02.bvh"), target="ACTIVE") == {"FINISHED"}
    new = first.animation_data.action
    assert new != old and old.name in bpy.data.actions and old.use_fake_user
    assert len(pose_curves(channelbag_of(first))) == 31


def test_options_frame_start_fps_and_trim(empty_scene, mocap_dir):
    scene = bpy.context.scene
    scene.render.fps, scene.render.fps_base = 30, 1.0
    obj = import_ours(mocap_dir / "07_01.bvh", frame_start=10, fps_mode="RESAMPLE")
    frames, _ = read_curve(pose_curves(channelbag_of(obj))["Hips"][("location", 0)])
    assert frames[0] == 10 and len(frames) == (316 - 1) // 4 + 1
    obj = import_ours(mocap_dir / "07_01.bvh", fps_mode="SCENE", trim=False)
    assert scene.render.fps == 120
    frames, _ = read_curve(pose_curves(channelbag_of(obj))["Hips"][("location", 0)])
    assert len(frames) == 317 and scene.frame_end >= 317


def test_undo_removes_the_import(data_counts, empty_scene, mocap_dir):
    before = data_counts()
    bpy.ops.ed.undo_push(message="before import")
    import_ours(mocap_dir / "07_01.bvh")
    bpy.ops.ed.undo_push(message="after import")
    assert data_counts() != before
    bpy.ops.ed.undo()
    assert data_counts() == before


def test_reads_back_an_action_from_blenders_own_importer(empty_scene, mocap_dir):
    path = mocap_dir / "07_03.bvh"
    bpy.ops.import_anim.bvh(filepath=str(path), global_scale=1.0)
    obj = bpy.context.view_layer.objects.active
    src = read_bvh(path, scale=1.0, trim=False)
    seq, frames = action_to_sequence(obj, src.fps)
    assert seq.n_frames == src.n_frames
    # Blender's importer keys Euler curves in mode 'ZYX' for a BVH "ZYX" joint, so the
    # channels come back in that bone's order (X, Y, Z); the rotations are the file's.
    assert set(seq.channels) == set(src.channels)
    R1 = local_rotations(src.skeleton, src)
    R2 = local_rotations(seq.skeleton, seq)
    order = [seq.skeleton.index(n) for n in src.skeleton.names]
    assert np.abs(R1 - R2[:, order]).max() < 1e-6


BAD = {
    "truncated.bvh": (lambda good: good[: len(good) // 3], "truncated"),
    "count.bvh": (lambda good: good[:-1] + " 1.0\n", "values, the hierarchy has"),
    "nonnum.bvh": (lambda good: good[: good.rindex("\n", 0, -2)] + "\nx" + good[good.rindex("\n", 0, -2) + 2 :], "non-numeric"),
    "frames.bvh": (lambda good: good.replace("Frames: 317", "Frames: 400"), "truncated: 'Frames: 400'"),
    "channel.bvh": (lambda good: good.replace("Xrotation", "Qrotation", 1), "unknown channel 'Qrotation'"),
    "empty_motion.bvh": (lambda good: good[: good.index("Frames:")] + "Frames: 0\nFrame Time: .0083333\n", "empty MOTION"),
    "garbage.bvh": (None, "binary"),
}


@pytest.mark.parametrize("name", sorted(BAD))
def test_bad_files_report_and_leave_nothing(data_counts, empty_scene, mocap_dir, tmp_path, name):
    make, message = BAD[name]
    path = tmp_path / name
    if make is None:
        path.write_bytes(np.random.default_rng(0).integers(0, 256, 5000, dtype=np.uint8).tobytes())
    else:
        path.write_text(make((mocap_dir / "07_01.bvh").read_text()))
    before = data_counts()
    with pytest.raises(RuntimeError, match=message):
        bpy.ops.cyclic_motion.import_mocap(filepath=str(path))
    assert data_counts() == before


def test_missing_file_and_unmatched_armature(one_bone_armature, data_counts, empty_scene, mocap_dir, tmp_path):
    before = data_counts()
    with pytest.raises(RuntimeError, match="file not found"):
        bpy.ops.cyclic_motion.import_mocap(filepath=str(tmp_path / "nope.bvh"))
    assert data_counts() == before
    obj = one_bone_armature("Props")
    before = data_counts()
    with pytest.raises(RuntimeError, match="no bone of the target matches"):
        bpy.ops.cyclic_motion.import_mocap(filepath=str(mocap_dir / "07_01.bvh"), target="ACTIVE")
    assert data_counts() == before and obj.animation_data is None
    mesh_obj = bpy.data.objects.new("Empty", None)
    bpy.context.collection.objects.link(mesh_obj)
    bpy.context.view_layer.objects.active = mesh_obj
    with pytest.raises(RuntimeError, match="not an armature"):
        bpy.ops.cyclic_motion.import_mocap(filepath=str(mocap_dir / "07_01.bvh"), target="ACTIVE")


def test_npz_without_skeleton_needs_an_armature(data_counts, empty_scene, tmp_path):
    np.savez(tmp_path / "bare.npz", angles=np.zeros((5, 3)),
             channels=np.array(["LeftUpLeg:Zrotation", "LeftUpLeg:Yrotation", "LeftUpLeg:Xrotation"]), fps=30)
    before = data_counts()
    with pytest.raises(RuntimeError, match="has no skeleton"):
        bpy.ops.cyclic_motion.import_mocap(filepath=str(tmp_path / "bare.npz"))
    assert data_counts() == before


@pytest.mark.parametrize("simplify, gaps", [(0.0, "missing"), (1.0, "evaluate")])
def test_reads_back_an_action_from_blenders_fbx_importer(empty_scene, mocap_dir, tmp_path, simplify, gaps):
    # Our armature -> FBX (Blender's exporter) -> Blender's FBX importer -> sequence: the same
    # world joint positions. A simplified FBX has sparse keys: read it with gaps="evaluate".
    path = mocap_dir / "07_01.bvh"
    import_ours(path)
    bpy.ops.export_scene.fbx(filepath=str(tmp_path / "walk.fbx"), object_types={"ARMATURE"}, bake_anim=True,
                             add_leaf_bones=False, bake_anim_use_all_actions=False,
                             bake_anim_use_nla_strips=False, bake_anim_simplify_factor=simplify)
    bpy.ops.wm.read_factory_settings(use_empty=True)
    bpy.ops.import_scene.fbx(filepath=str(tmp_path / "walk.fbx"), automatic_bone_orientation=True)
    arm = next(o for o in bpy.data.objects if o.type == "ARMATURE")
    seq, frames = action_to_sequence(arm, 120.0, gaps=gaps)
    src = read_bvh(path)
    assert seq.n_frames == src.n_frames and not np.isnan(seq.angles).any()
    _, P = forward_kinematics(seq.skeleton, local_rotations(seq.skeleton, seq), seq.root_position)
    mw = np.array(arm.matrix_world)
    P = (P @ BVH_TO_BLENDER.T) @ mw[:3, :3].T + mw[:3, 3]
    _, Q = forward_kinematics(src.skeleton, local_rotations(src.skeleton, src), src.root_position)
    order = [seq.skeleton.index(n) for n in src.skeleton.names]
    tol = 1e-4 if simplify == 0 else 5e-3  # simplification is lossy by design
    assert np.abs(P[:, order] - Q @ BVH_TO_BLENDER.T).max() < tol
